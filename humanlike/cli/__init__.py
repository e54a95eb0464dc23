"""The ``humanlike`` command line: ``humanlike <verb> --help`` for each verb.

One module per verb group (:mod:`.learning`: ``compare``, ``fit``; :mod:`.simulate`;
:mod:`.op3`; :mod:`.demo`), each a thin layer of options over library functions. They are
imported only when their verb runs, so that ``humanlike robots`` does not pay for torch.
"""

from __future__ import annotations

import importlib
import json

import click

__all__ = ["main"]

# verb -> (module, attribute), imported on first use.
_LAZY_COMMANDS = {
    "compare": ("humanlike.cli.learning", "compare"),
    "fit": ("humanlike.cli.learning", "fit"),
    "simulate": ("humanlike.cli.simulate", "simulate"),
    "op3": ("humanlike.cli.op3", "op3"),
    "demo": ("humanlike.cli.demo", "demo"),
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(super().list_commands(ctx)) | set(_LAZY_COMMANDS))

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name in _LAZY_COMMANDS:
            module, attr = _LAZY_COMMANDS[name]
            return getattr(importlib.import_module(module), attr)
        return super().get_command(ctx, name)


@click.group(cls=_LazyGroup)
@click.version_option(package_name="humanlike")
def main() -> None:
    """Human-like control of redundant robot arms."""


@main.command()
@click.option("--json", "as_json", is_flag=True, help="Print machine-readable JSON.")
def robots(as_json: bool) -> None:
    """List the robot models that load_robot() knows."""
    from humanlike.robots import available_robots, robot_info

    infos = [robot_info(name) for name in available_robots()]
    if as_json:
        click.echo(json.dumps(infos, indent=2))
        return
    for info in infos:
        click.echo(f"{info['name']:<18} {info['dof']} DoF  {info['description']}")
