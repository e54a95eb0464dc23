"""Speed-up of the comparison's fits with more workers: local process pool and Dask LocalCluster.

Run: ``python benchmarks/parallel_speedup.py [--repeats 3] [--workers 1,2] [--backends
local,dask] [--models dcnn,ffnn,cfnn,lstm] [--runs 1] [--full] [--baseline REV]``; ``--quick`` (a
check that it runs, numbers not worth quoting; 100 s of wall time at load 6, most of it the
Dask clusters' start) times 4 small FFNN fits once; ``--full`` times the
fits of a full comparison (``humanlike compare`` without ``--quick``: the models' own epochs;
``--runs 10`` for its default seeds) instead of the quick ones.

The work is the fits of ``humanlike compare --quick`` on the embedded synthetic data (``--models``
x 5 folds x ``--runs`` seeds, :func:`humanlike.learning.evaluation.run_jobs`, one torch thread
a fit, after the comfort prior of each fold's training set, a job of its own), the part of a
comparison that is farmed out; the baselines and the report, computed in the calling process
afterwards, are not in it. Every setting starts with no remembered prior in this process
(``clear_base_priors``): forked pool workers would otherwise inherit the fits of the setting
before, and the timings would depend on their order. Prints the wall-time median over ``--repeats``
for each backend and worker count, and the ratio to one worker of the same backend. The repeats
of all settings are interleaved, so a change in the machine's load hits them alike; the load
average is printed before and after. With ``--baseline REV`` the same fits also run through
``run_jobs`` of ``humanlike/learning/evaluation.py`` as it was at git revision ``REV`` (before
humanlike.parallel, ``3fd9df5``), on the local pool, to check that the default did not get
slower (ratio new / old).

Ideal scaling: the fits are independent, so N workers need ``max(T / N, t_max)`` plus a start-up
(the longest single fit ``t_max``; a Dask ``LocalCluster`` adds its start and one torch import
and kernel load per worker, a few seconds). On a machine with fewer free cores than workers the
workers share them and the ratio falls towards 1.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from humanlike.datasets import default_demonstrations, group_folds
from humanlike.learning import evaluation as ev
from humanlike.learning.training import clear_base_priors
from humanlike.parallel import Backend

ROOT = Path(__file__).resolve().parents[1]


def _old_evaluation(rev: str):
    """``humanlike.learning.evaluation`` as it was at git revision ``rev``, as a module."""
    proc = subprocess.run(
        ["git", "-C", str(ROOT), "show", f"{rev}:humanlike/learning/evaluation.py"],
        capture_output=True, text=True,
    )  # fmt: skip
    if proc.returncode:
        raise SystemExit(f"--baseline {rev}: git could not show it: {proc.stderr.strip()}")
    src = proc.stdout
    name = "humanlike.learning._evaluation_baseline"
    path = Path(tempfile.mkdtemp()) / "evaluation_baseline.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # forked workers find its functions by this name
    spec.loader.exec_module(mod)
    return mod


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", default="1,2", help="comma list of worker counts")
    ap.add_argument("--backends", default="local,dask", help="comma list: local, dask")
    ap.add_argument("--runs", type=int, default=1, help="seeds per (model, fold)")
    ap.add_argument("--models", default="dcnn,ffnn,cfnn,lstm", help="comma list of models")
    ap.add_argument("--baseline", default=None, metavar="REV", help="also time run_jobs at REV")
    ap.add_argument("--quick", action="store_true", help="4 small fits, once: a smoke run")
    ap.add_argument("--full", action="store_true", help="a full comparison's fits (own epochs)")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", category=UserWarning)
    torch.set_num_threads(1)
    try:
        workers = [int(w) for w in args.workers.split(",")]
    except ValueError:
        ap.error(f"--workers: expected worker counts like 1,2, got {args.workers!r}")
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    if min(workers) < 1 or args.repeats < 1 or args.runs < 1:
        ap.error("--workers, --repeats and --runs: expected positive integers")
    if not backends or set(backends) - {"local", "dask"}:
        ap.error(f"--backends: expected some of local, dask, got {args.backends!r}")
    if not models or set(models) - set(ev.MODEL_KINDS):
        ap.error(f"--models: expected some of {', '.join(ev.MODEL_KINDS)}, got {args.models!r}")
    demos = default_demonstrations(0)
    if args.quick:
        demos = [d.select(slice(0, 300)) for d in demos]
        folds = group_folds(demos, "trajectory", None)[:4]
        jobs = ev.make_jobs(["ffnn"], folds, 1, config={"max_epochs": 1, "base": "none"})
        args.repeats, workers = 1, [1, 2]
    else:
        folds = group_folds(demos, "trajectory", None)
        jobs = ev.make_jobs(models, folds, args.runs, quick=not args.full)
    settings: list[tuple[str, int]] = [(b, w) for b in backends for w in workers]
    old = _old_evaluation(args.baseline) if args.baseline else None
    if old is not None:
        settings += [("baseline", w) for w in workers]
    print(f"{len(jobs)} fits; {os.cpu_count()} cores; load average before: {_load()}", flush=True)
    ev.run_jobs(jobs[:1], demos, 1, progress=False)  # compile/load the kernels once here
    times: dict[tuple[str, int], list[float]] = {s: [] for s in settings}
    for _ in range(args.repeats):
        for kind, w in settings:
            clear_base_priors()
            t = time.perf_counter()
            if kind == "baseline":
                assert old is not None
                old.run_jobs(jobs, demos, w, progress=False)
            elif kind == "dask":  # a LocalCluster of w workers, started and closed in the time
                ev.run_jobs(jobs, demos, w, progress=False,
                            backend=Backend("dask", workers=w, scheduler="local"))  # fmt: skip
            else:
                ev.run_jobs(jobs, demos, w, progress=False, backend=Backend(workers=w))
            times[(kind, w)].append(time.perf_counter() - t)
            print(f"  {kind} x{w}: {times[(kind, w)][-1]:.1f} s (load {_load()})", flush=True)
    print(f"load average after: {_load()}")
    print(f"{'backend':<10} {'workers':>7} {'median [s]':>11} {'vs 1 worker':>12}  all [s]")
    for kind, w in settings:
        med = float(np.median(times[(kind, w)]))
        one = times.get((kind, 1))
        ratio = f"{float(np.median(one)) / med:.2f}x" if one else "-"
        runs = ", ".join(f"{x:.1f}" for x in times[(kind, w)])
        print(f"{kind:<10} {w:>7} {med:>11.2f} {ratio:>12}  {runs}")
    if old is not None and "local" in backends:
        for w in workers:
            new = float(np.median(times[("local", w)]))
            base = float(np.median(times[("baseline", w)]))
            print(f"local pool, {w} worker(s): new / {args.baseline} = {new / base:.3f}")


if __name__ == "__main__":
    main()
