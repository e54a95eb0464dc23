"""The ``humanlike`` command line: ``humanlike <verb> --help`` for each verb."""

from __future__ import annotations

import importlib
import json

import click

from humanlike.kinematics.registry import module_exists as _module_exists

__all__ = ["main"]

# Sub-command groups that live with their subsystem, imported only when used so that
# ``humanlike robots`` does not pay for torch.
_LAZY_COMMANDS = {
    "compare": ("humanlike.learning.cli", "compare"),
    "fit": ("humanlike.learning.cli", "fit"),
    "simulate": ("humanlike.control.cli", "simulate"),
    "op3": ("humanlike.op3.cli", "op3"),
    "demo": ("humanlike.demo", "demo"),
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        names = set(super().list_commands(ctx))
        for name, (module, _) in _LAZY_COMMANDS.items():
            if _module_exists(module):
                names.add(name)
        return sorted(names)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name in _LAZY_COMMANDS:
            module, attr = _LAZY_COMMANDS[name]
            try:
                return getattr(importlib.import_module(module), attr)
            except ModuleNotFoundError as exc:
                if exc.name == module:
                    return None
                raise
        return super().get_command(ctx, name)


@click.group(cls=_LazyGroup)
@click.version_option(package_name="humanlike")
def main() -> None:
    """Human-like control of redundant robot arms."""


@main.command()
@click.option("--json", "as_json", is_flag=True, help="Print machine-readable JSON.")
def robots(as_json: bool) -> None:
    """List the robot models that load_robot() knows."""
    from humanlike.kinematics import available_robots, robot_info

    infos = [robot_info(name) for name in available_robots()]
    if as_json:
        click.echo(json.dumps(infos, indent=2))
        return
    for info in infos:
        click.echo(f"{info['name']:<18} {info['dof']} DoF  {info['description']}")


if __name__ == "__main__":  # pragma: no cover
    main()
