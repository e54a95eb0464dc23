"""Where the robot descriptions of ``robots/<name>/`` are found, installed or in a checkout."""

from __future__ import annotations

from pathlib import Path

from humanlike.exceptions import RobotModelError

__all__ = ["robots_dir", "robot_dir"]


def robots_dir() -> Path:
    """The folder holding ``<name>/<name>.urdf``: packaged as ``humanlike/_robots`` in a wheel,
    ``robots/`` at the repository root in a checkout or an editable install.
    """
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "_robots", here.parent / "robots"):
        if candidate.is_dir():
            return candidate
    raise RobotModelError(
        f"robot descriptions not found: expected {here / '_robots'} (installed) or "
        f"{here.parent / 'robots'} (checkout); reinstall humanlike"
    )


def robot_dir(name: str) -> Path:
    """The folder of one robot description."""
    d = robots_dir() / name
    if not d.is_dir():
        raise RobotModelError(f"robot description folder {d} is missing; reinstall humanlike")
    return d
