"""A comparison resumes after an interruption from the fits it had finished (issue 11).

:func:`humanlike.learning.evaluation.run_jobs` keeps every finished fit in the output folder's
``.compare-cache`` (one JSON record per job, written atomically, named by a digest of the job,
the data and the version); a rerun with the same arguments runs only the jobs missing there.
The slow test kills a real ``humanlike compare --quick`` process with SIGKILL midway, resumes
it, and compares with an uninterrupted run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from humanlike.datasets import default_demonstrations, group_folds
from humanlike.learning import evaluation as ev

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def small():
    return [d.select(slice(0, 200)) for d in default_demonstrations(0)]


def _jobs(small, epochs=1):
    folds = group_folds(small, "trajectory", None)[:3]
    return ev.make_jobs(
        ["ffnn"], folds, 1, config={"max_epochs": epochs, "hidden": 3, "base": "none"}
    )


def _key(r):
    return (r["model"], r["fold"], r["run"])


def test_run_jobs_writes_every_fit_and_reruns_only_the_missing_ones(small, tmp_path, monkeypatch):
    jobs = _jobs(small)
    cache = tmp_path / ev.CACHE_DIR
    first = ev.run_jobs(jobs, small, 1, progress=False, cache_dir=cache)
    files = sorted(cache.iterdir())
    assert len(files) == len(jobs) and all(f.suffix == ".json" for f in files)
    data_key = ev.demos_key(small)
    names = {f"{ev.job_key(j, data_key)}.json" for j in jobs}
    assert {f.name for f in files} == names

    ran: list[tuple] = []
    real = ev._run_job

    def counting(demos, job):
        ran.append(_key(job))
        return real(demos, job)

    monkeypatch.setattr(ev, "_run_job", counting)
    (cache / f"{ev.job_key(jobs[1], data_key)}.json").unlink()  # one fit lost
    (cache / f"{ev.job_key(jobs[2], data_key)}.json").write_text("{not json")  # one unreadable
    again = ev.run_jobs(jobs, small, 1, progress=False, cache_dir=cache)
    assert sorted(ran) == sorted([_key(jobs[1]), _key(jobs[2])])  # only those recomputed
    by_key = {_key(r): r for r in json.loads(json.dumps(first))}
    for r in again:
        want = by_key[_key(r)]
        if _key(r) == _key(jobs[0]):  # from the cache: every number as it was
            assert r == want
        else:  # recomputed: the same fit (the timings aside)
            for k in ("rmse", "mae", "max_error", "groups", "preds", "n_params", "psi_center"):
                assert r[k] == want[k], k


def test_another_job_or_other_data_do_not_reuse_a_record(small, tmp_path):
    jobs = _jobs(small)
    key = ev.demos_key(small)
    assert ev.job_key(jobs[0], key) != ev.job_key(jobs[1], key)
    other = [d.select(slice(0, 199)) for d in small]
    assert ev.demos_key(other) != key
    changed = dict(jobs[0], config=dict(jobs[0]["config"], max_epochs=2))
    assert ev.job_key(changed, key) != ev.job_key(jobs[0], key)
    # a record under the right name but of another job is not taken
    cache = tmp_path / "c"
    cache.mkdir()
    path = cache / f"{ev.job_key(jobs[0], key)}.json"
    path.write_text(json.dumps({"model": "ffnn", "fold": 2, "run": 0, "rmse": 0.0}))
    assert ev._cached_record(path, jobs[0]) is None


def test_run_comparison_removes_its_cache_once_the_report_is_written(small, tmp_path):
    out = tmp_path / "report"
    ev.run_comparison(
        small[:3], models=["ffnn"], quick=True, out_dir=out, n_jobs=1, progress=False,
        plots=False, config={"hidden": 3, "max_epochs": 1}, use_orientation=False,
    )  # fmt: skip
    assert sorted(p.name for p in out.iterdir()) == ["report.md", "results.csv", "results.json"]


# ---------------------------------------------------------------------- a real interruption
_TIMING_KEYS = ("wall_s", "n_jobs", "machine", "predict_us", "train_s", "total_s")


def _numbers(res: dict) -> dict:
    """results.json without what a rerun measures anew (times, the machine)."""
    if isinstance(res, dict):
        return {k: _numbers(v) for k, v in res.items() if not k.startswith(_TIMING_KEYS)}
    return res


def _compare(out: Path) -> list[str]:
    return [
        sys.executable, "-m", "humanlike.cli", "compare", "--quick", "--models", "ffnn,cfnn",
        "--folds", "3", "--jobs", "1", "--out", str(out),
    ]  # fmt: skip


def _env() -> dict[str, str]:
    return dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")


@pytest.mark.slow
def test_a_killed_compare_resumes_to_the_uninterrupted_results(tmp_path):
    full = tmp_path / "full"
    subprocess.run(_compare(full), check=True, env=_env(), capture_output=True, timeout=900)
    n_jobs = 2 * 3  # two models, three folds, one run
    out = tmp_path / "resumed"
    proc = subprocess.Popen(
        _compare(out), env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    cache = out / ev.CACHE_DIR
    deadline = time.monotonic() + 900
    while time.monotonic() < deadline and proc.poll() is None:
        if cache.is_dir() and len(list(cache.glob("[!.]*.json"))) >= 2:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL  # killed midway, not finished
    kept = {}
    for f in cache.glob("[!.]*.json"):  # the records (a kill may leave a .<name>.tmp file)
        r = json.loads(f.read_text())  # whole: written to a temporary file, then renamed
        kept[(r["model"], r["fold"], r["run"])] = r
    assert 2 <= len(kept) < n_jobs
    assert not (out / "results.json").exists()

    done = subprocess.run(
        _compare(out), check=True, env=_env(), capture_output=True, text=True, timeout=900
    )
    assert f"resuming from {cache}: {len(kept)} of {n_jobs} fits done" in done.stderr
    assert not cache.exists()
    a = json.loads((full / "results.json").read_text())
    b = json.loads((out / "results.json").read_text())
    assert _numbers(b) == _numbers(a)
    # the kept fits were not recomputed: their measured training times are in the CSV
    lines = (out / "results.csv").read_text().splitlines()
    cols = lines[0].split(",")
    rows = [dict(zip(cols, line.split(","), strict=True)) for line in lines[1:]]
    for (model, fold, run), r in kept.items():
        row = next(
            x
            for x in rows
            if x["model"] == model and x["fold"] == str(fold) and x["run"] == str(run)
        )
        assert row["train_s"] == f"{r['train_s']:.6g}"
