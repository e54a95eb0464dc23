"""``--backend`` and ``--scheduler``: where a verb's jobs run (:mod:`humanlike.parallel`).

Shared by ``humanlike compare`` and ``humanlike op3 train``; imports only click.
"""

from __future__ import annotations

import click

__all__ = ["backend_options", "check_scheduler"]


def backend_options(f):
    """Add ``--backend {local,dask}`` and ``--scheduler ADDRESS|local`` to a command."""
    f = click.option(
        "--scheduler",
        default=None,
        metavar="ADDRESS|local",
        help="With --backend dask: a Dask scheduler address (tcp://host:8786), or local "
        "(the default) for a LocalCluster of --jobs worker processes on this machine.",
    )(f)
    return click.option(
        "--backend",
        default="local",
        show_default=True,
        type=click.Choice(["local", "dask"]),
        help="Where the jobs run: a local process pool, or a Dask cluster (needs the "
        "[cluster] extra; docs/cluster.md).",
    )(f)


def check_scheduler(backend: str, scheduler: str | None) -> str | None:
    """``scheduler``, refused where ``backend`` is not ``dask`` (it would be ignored)."""
    if scheduler is not None and backend != "dask":
        raise click.BadParameter(
            f"expected --backend dask with a scheduler, got --backend {backend}",
            param_hint="--scheduler",
        )
    return scheduler
