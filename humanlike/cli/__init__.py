"""The ``humanlike`` command line: ``humanlike <verb> --help`` for each verb.

One module per verb group (:mod:`.learning`: ``compare``, ``fit``; :mod:`.simulate`; :mod:`.eeg`;
:mod:`.op3`; :mod:`.nav`; :mod:`.demo`), each a thin layer of options over library functions.
They are imported only when their verb runs, so that ``humanlike robots`` does not pay for torch.

**Errors.** Every verb runs under one handler (:class:`_LazyGroup`): a
:class:`~humanlike.HumanlikeError` raised anywhere below becomes one line on stderr,
``Error: <message>``, and exit code 2, the code click gives a bad option (a bad option's value
is refused by click itself, also with exit code 2). A verb checks its output location before it
starts computing (:mod:`humanlike._io`); when it fails after that, the output folders the check
created are removed again if they are still empty.
"""

from __future__ import annotations

import importlib
import json

import click

__all__ = ["main", "HumanlikeCliError", "EXIT_BAD_INPUT"]

# verb -> (module, attribute), imported on first use.
_LAZY_COMMANDS = {
    "compare": ("humanlike.cli.learning", "compare"),
    "fit": ("humanlike.cli.learning", "fit"),
    "simulate": ("humanlike.cli.simulate", "simulate"),
    "op3": ("humanlike.cli.op3", "op3"),
    "nav": ("humanlike.cli.nav", "nav"),
    "demo": ("humanlike.cli.demo", "demo"),
    "eeg": ("humanlike.cli.eeg", "eeg"),
    "imitate": ("humanlike.cli.imitation", "imitate_deprecated"),  # hidden: nav imitate
}


EXIT_BAD_INPUT = 2
"""Exit code of a refused input: a HumanlikeError, or a bad option (click's own code)."""


class HumanlikeCliError(click.ClickException):
    """A :class:`~humanlike.HumanlikeError` as a one-line CLI error with exit code 2."""

    exit_code = EXIT_BAD_INPUT

    def __init__(self, exc: Exception) -> None:
        super().__init__(" ".join(str(exc).split()) or type(exc).__name__)


class _LazyGroup(click.Group):
    """The verbs, imported on first use, each run under the one error handler."""

    def invoke(self, ctx: click.Context) -> object:
        from humanlike._io import forget_created_dirs, remove_created_empty_dirs
        from humanlike.exceptions import HumanlikeError

        forget_created_dirs()
        try:
            return super().invoke(ctx)
        except HumanlikeError as exc:
            remove_created_empty_dirs()
            raise HumanlikeCliError(exc) from exc
        except click.exceptions.Exit as exc:
            if exc.exit_code:
                remove_created_empty_dirs()
            raise
        except BaseException:  # a bug or Ctrl-C: still no empty folders left behind
            remove_created_empty_dirs()
            raise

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
