"""Where the robot descriptions of ``robots/<name>/`` are found, installed or in a checkout."""

from __future__ import annotations

from pathlib import Path

from humanlike.exceptions import RobotModelError

__all__ = ["example_robot_data_path", "robots_dir", "robot_dir"]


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


def example_robot_data_path(relative: str) -> Path:
    """A file of the installed ``example-robot-data`` package (its ``robots/`` share folder).

    The pip package (a cmeel wheel) installs its models under
    ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``; its Python module
    ``example_robot_data`` (when present) knows the same folder through ``getModelPath``.

    Args:
        relative: Path below ``robots/``, e.g. ``"panda_description/urdf/panda.urdf"``.

    Raises:
        RobotModelError: The package is not installed or lacks the file.
    """
    try:
        import example_robot_data  # the package's optional Python module

        p = Path(example_robot_data.getModelPath(relative)) / relative
        if p.is_file():
            return p
    except Exception:  # module missing or its lookup failed: look in the share folders
        pass
    import sys

    for prefix in {sys.prefix, sys.base_prefix}:
        for site in Path(prefix).glob("lib/python*/site-packages"):
            p = site / "cmeel.prefix/share/example-robot-data/robots" / relative
            if p.is_file():
                return p
    raise RobotModelError(
        f"example-robot-data's {relative} not found; expected the pip package "
        "'example-robot-data' (pip install example-robot-data)"
    )
