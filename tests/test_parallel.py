"""Jobs farmed out by :mod:`humanlike.parallel`, on the real engines: a local process pool and a
Dask ``LocalCluster`` of worker processes started here (one per module: start-up takes seconds).

What must hold: results do not depend on where a job ran (seeds from the job's name, pinned
threads), a job that raises is named and the others are kept, a worker killed midway has its
job run again elsewhere, and a scheduler or workers that cannot be used are refused before any
job is sent. ``humanlike compare`` on the cluster gives the local backend's numbers bit for bit.
"""

from __future__ import annotations

import glob
import json
import os
import random
import signal
import socket
import sys
import threading
import time

import numpy as np
import pytest
import torch

from humanlike.datasets import default_demonstrations, group_folds
from humanlike.exceptions import InvalidInputError
from humanlike.learning import evaluation as ev
from humanlike.parallel import Backend, JobError, SchedulerError, job_seed, map_jobs

distributed = pytest.importorskip("distributed")  # the [cluster] extra, in [test] too
dask = pytest.importorskip("dask")  # distributed's own dependency

torch.set_num_threads(1)
N_WORKERS = 2
RESTART_S = 300  # [s] the most a killed worker's restart may take (a limit, not a timing)


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of worker processes, one thread each, and a client on it.

    A LocalCluster closes for good the nanny of a worker that has not come back within
    ``distributed.deploy.lost-worker-timeout`` (15 s) of its death; a nanny's restart of a
    killed worker can take longer on a loaded machine, so the tests that kill one give it more.
    """
    with dask.config.set({"distributed.deploy.lost-worker-timeout": f"{RESTART_S}s"}):
        lc = distributed.LocalCluster(
            n_workers=N_WORKERS, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = distributed.Client(lc)
        yield lc, client
        client.close()
        lc.close()


# ---------------------------------------------------------------------- jobs (module level:
# the workers import them by name)
def draws(shared, job):
    """What a job sees of its process: the global generators and the thread count."""
    return {
        "job": job,
        "shared": shared,
        "numpy": np.random.random(3).tolist(),
        "torch": torch.rand(2).tolist(),
        "threads": torch.get_num_threads(),
        "pid": os.getpid(),
    }


def fails_on_two(shared, job):
    if job == 2:
        raise ValueError("job two is broken")
    return job * shared


def dies_once(marker, job):
    """Kills its own worker process (SIGKILL, no clean-up) the first time job 1 runs, at the
    worst moment for what the jobs share: once the other five jobs are done (or 10 s have
    passed) and the scheduler's memory manager has had a cycle (2 s) to drop the copies of the
    shared data that no waiting job needs, so that only the dying worker would hold them."""
    if job == 1 and not os.path.exists(marker):
        deadline = time.monotonic() + 10
        while len(glob.glob(f"{marker}.done*")) < 5 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(2.5)
        with open(marker, "w") as f:
            f.write(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    open(f"{marker}.done{job}", "w").close()
    return {"job": job, "pid": os.getpid()}


def _hide_humanlike():
    sys.modules["_humanlike_hidden"] = sys.modules.pop("humanlike", None)
    sys.modules["humanlike"] = None  # `import humanlike` raises ImportError, as when not installed


def _show_humanlike():
    saved = sys.modules.pop("_humanlike_hidden")
    if saved is None:
        sys.modules.pop("humanlike")
    else:
        sys.modules["humanlike"] = saved


def _plain(r):
    return {k: v for k, v in r.items() if k != "pid"}


def environ(shared, name):
    return os.environ.get(name)


def python_random(shared, job):
    return random.random()


# ---------------------------------------------------------------------- the backends
def test_job_seed_is_a_digest_of_the_name_and_differs_between_jobs():
    import hashlib

    want = int.from_bytes(hashlib.blake2b(b'"dcnn/fold 2/run 0"', digest_size=8).digest(), "little")
    assert job_seed("dcnn/fold 2/run 0") == want % 2**32
    seeds = {job_seed(f"ffnn/fold {f}/run {r}") for f in range(5) for r in range(10)}
    assert len(seeds) == 50 and all(0 <= s < 2**32 for s in seeds)


def test_a_job_sees_the_same_generators_and_threads_on_every_backend(cluster):
    _, client = cluster
    jobs = list(range(8))
    names = [f"draw {j}" for j in jobs]
    torch.set_num_threads(2)
    state = np.random.get_state()
    inline = map_jobs(draws, jobs, "data", backend=Backend(workers=1), names=names)
    # the caller's generators and threads are left as they were
    assert torch.get_num_threads() == 2
    assert np.array_equal(np.random.get_state()[1], state[1])
    torch.set_num_threads(1)
    pool = map_jobs(draws, jobs, "data", backend=Backend(workers=2), names=names)
    dask = map_jobs(draws, jobs, "data", backend=Backend("dask", scheduler=client), names=names)
    assert [_plain(r) for r in pool] == [_plain(r) for r in inline]
    assert [_plain(r) for r in dask] == [_plain(r) for r in inline]
    assert [r["job"] for r in dask] == jobs and all(r["threads"] == 1 for r in dask)
    assert len({r["pid"] for r in dask}) > 1  # spread over the workers
    assert len({r["numpy"][0] for r in inline}) == len(jobs)  # a seed per job
    # the seed follows the name, not the position or what ran before in the process
    again = map_jobs(draws, jobs[::-1], "data", backend=Backend(workers=1), names=names[::-1])
    assert [_plain(r) for r in again[::-1]] == [_plain(r) for r in inline]
    # Python's `random` is seeded too where the caller's process runs the jobs (a Dask
    # worker's own threads draw from it: jobs draw from NumPy or torch generators)
    first = map_jobs(python_random, jobs, backend=Backend(workers=1), names=names)
    assert map_jobs(python_random, jobs, backend=Backend(workers=2), names=names) == first


@pytest.mark.parametrize("where", ["inline", "pool", "dask"])
def test_a_job_that_raises_is_named_and_the_others_are_kept(where, cluster):
    backend = {
        "inline": Backend(workers=1),
        "pool": Backend(workers=2),
        "dask": Backend("dask", scheduler=cluster[1]),
    }[where]
    seen = {}
    with pytest.raises(JobError) as info:
        map_jobs(
            fails_on_two, [0, 1, 2, 3], 10, backend=backend,
            names=["a", "b", "c", "d"], on_done=seen.__setitem__,
        )  # fmt: skip
    assert str(info.value) == (
        "Expected every job to finish, got 1 of 4 failed: c: ValueError: job two is broken; "
        "the results of the 3 finished jobs were kept"
    )
    assert info.value.errors == {"c": "ValueError: job two is broken"} and info.value.done == 3
    assert seen == {0: 0, 1: 10, 3: 30}


def test_an_unreachable_scheduler_is_refused_with_its_address():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free once closed: nothing listens there
    address = f"tcp://127.0.0.1:{port}"
    with pytest.raises(SchedulerError, match=f"^Expected a Dask scheduler at '{address}', got no "
                       "answer within 1 s"):  # fmt: skip
        map_jobs(draws, [1], backend=Backend("dask", scheduler=address, connect_timeout=1))


def test_workers_that_cannot_import_humanlike_are_refused_before_any_job(cluster):
    _, client = cluster
    client.run(_hide_humanlike)
    try:
        with pytest.raises(SchedulerError) as info:
            map_jobs(draws, [1], backend=Backend("dask", scheduler=client))
    finally:
        client.run(_show_humanlike)
    msg = str(info.value)
    assert msg.startswith("Expected every Dask worker to import humanlike ")
    assert f"got {N_WORKERS} of {N_WORKERS} that do not" in msg and "ModuleNotFoundError" in msg
    assert msg.endswith("install the same humanlike and its [cluster] extra on the workers")


def test_bad_backends_and_names_are_refused():
    with pytest.raises(InvalidInputError, match=r"^Expected backend among \('local', 'dask'\), "
                       "got 'ray'$"):  # fmt: skip
        Backend("ray")
    with pytest.raises(InvalidInputError, match="^Expected workers >= 1 or None, got 0$"):
        Backend(workers=0)
    with pytest.raises(InvalidInputError, match="^Expected no scheduler for the local backend"):
        Backend(scheduler="tcp://x:1")
    with pytest.raises(InvalidInputError, match="^Expected 2 distinct job names, got 2 .1 dis"):
        map_jobs(draws, [1, 2], names=["a", "a"])


# ---------------------------------------------------------------------- compare on the cluster
@pytest.fixture(scope="module")
def small():
    return [d.select(slice(0, 200)) for d in default_demonstrations(0)]


_TIMING_KEYS = ("wall_s", "n_jobs", "machine", "predict_us", "train_s", "total_s", "backend")


def _numbers(res):
    """A result without what a run measures anew (times, the machine, the backend)."""
    if isinstance(res, dict):
        return {k: _numbers(v) for k, v in res.items() if not k.startswith(_TIMING_KEYS)}
    if isinstance(res, list):
        return [_numbers(v) for v in res]
    return res


def _compare(data, out, **kw):
    """A small comparison: 2 models x 3 folds, 1 epoch, no prior (its fits take seconds)."""
    return ev.run_comparison(
        data[:3], models=["ffnn", "lstm"], quick=True, out_dir=out, progress=False,
        plots=False, config={"hidden": 3, "max_epochs": 1, "base": "none"},
        use_orientation=False, **kw,
    )  # fmt: skip


def test_compare_on_the_cluster_gives_the_local_numbers_bit_for_bit(cluster, small, tmp_path):
    lc, _ = cluster
    local = _compare(small, tmp_path / "local", n_jobs=1)
    dask = _compare(small, tmp_path / "dask", backend="dask", scheduler=lc.scheduler_address)
    assert local["backend"] == "local, 1 process"
    assert dask["backend"] == f"dask, {lc.scheduler_address}"
    assert _numbers(dask) == _numbers(local)  # every fit, metric and prediction, exactly
    a = json.loads((tmp_path / "local" / "results.json").read_text())
    b = json.loads((tmp_path / "dask" / "results.json").read_text())
    assert _numbers(a) == _numbers(b)
    assert not (tmp_path / "dask" / ev.CACHE_DIR).exists()


def test_cli_compare_on_the_cluster(cluster, small, tmp_path):
    from click.testing import CliRunner

    from humanlike.cli import main
    from humanlike.datasets import write_arm_csv

    lc, _ = cluster
    data = tmp_path / "data"
    data.mkdir()
    for d in small[:3]:
        write_arm_csv(d, data / f"{d.name}.csv")
    args = [
        "compare", "--data", str(data), "--down", "0,0,-1", "--models", "ffnn", "--quick",
        "--position-only", "--set", "hidden=3", "--set", "max_epochs=1", "--set", "base=none",
        "--no-progress",
    ]  # fmt: skip
    res = CliRunner().invoke(
        main, [*args, "--backend", "dask", "--scheduler", lc.scheduler_address,
               "--out", str(tmp_path / "dask")],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    local = CliRunner().invoke(main, [*args, "--jobs", "1", "--out", str(tmp_path / "local")])
    assert local.exit_code == 0, local.output
    a = json.loads((tmp_path / "local" / "results.json").read_text())
    b = json.loads((tmp_path / "dask" / "results.json").read_text())
    assert b["backend"] == f"dask, {lc.scheduler_address}" and _numbers(a) == _numbers(b)
    assert "; local, 1 process, 1 torch thread a fit" in (tmp_path / "local/report.md").read_text()
    assert (
        f"dask, {lc.scheduler_address}, 1 torch thread a fit"
        in (tmp_path / "dask" / "report.md").read_text()
    )
    bad = CliRunner().invoke(main, [*args, "--scheduler", "tcp://x:1", "--out", str(tmp_path)])
    assert bad.exit_code == 2
    assert "expected --backend dask with a scheduler, got --backend local" in bad.output


def test_compare_resumes_from_the_cache_of_another_backend(cluster, small, tmp_path):
    """Fits cached by a local run are taken by a Dask run (the cache lives with the caller)."""
    _, client = cluster
    folds = group_folds(small, "trajectory", None)[:3]
    jobs = ev.make_jobs(["ffnn"], folds, 2, config={"max_epochs": 1, "hidden": 3, "base": "none"})
    cache = tmp_path / ev.CACHE_DIR
    first = ev.run_jobs(jobs[:3], small, 1, progress=False, cache_dir=cache)
    ran = []
    backend = Backend("dask", scheduler=client)
    real = distributed.Client.submit

    def counting(self, fn, *args, **kw):
        ran.append(args[2])
        return real(self, fn, *args, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(distributed.Client, "submit", counting)
        every = ev.run_jobs(jobs, small, 1, progress=False, cache_dir=cache, backend=backend)
    assert [ev.job_name(j) for j in ran] == [ev.job_name(j) for j in jobs[3:]]
    assert every[:3] == json.loads(json.dumps(first))
    alone = ev.run_jobs(jobs[3:], small, 1, progress=False)
    for a, b in zip(every[3:], alone, strict=True):
        assert _numbers(a) == _numbers(b)


def test_each_training_sets_prior_is_fitted_once_as_a_job_and_sent_with_the_models(cluster, small):
    """Residual models on a cluster: one prior job per fold (not one fit per worker and fold),
    the caller keeps the priors (its baselines reuse them), and the numbers are the local ones.
    """
    from humanlike.learning.training import cached_base_prior, clear_base_priors

    _, client = cluster
    folds = group_folds(small, "trajectory", None)[:2]
    jobs = ev.make_jobs(["ffnn", "cfnn"], folds, 1, config={"max_epochs": 1, "hidden": 3})
    sent = []
    real = distributed.Client.submit

    def counting(self, fn, *args, **kw):
        sent.append(args[0].__name__)
        return real(self, fn, *args, **kw)

    clear_base_priors()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(distributed.Client, "submit", counting)
        dask = ev.run_jobs(
            jobs, small, 1, progress=False, backend=Backend("dask", scheduler=client)
        )
    assert sorted(sent) == ["_fit_base_job"] * 2 + ["_run_job"] * 4
    assert all(cached_base_prior([small[i] for i in f.train]) is not None for f in folds)
    clear_base_priors()
    local = ev.run_jobs(jobs, small, 1, progress=False)
    assert [_numbers(r) for r in dask] == [_numbers(r) for r in local]


def test_a_worker_killed_midway_has_its_job_run_again_and_the_run_completes(cluster, tmp_path):
    """Job 1 kills its worker. Before the shared data went out as a worker plugin (it was
    scattered), the scheduler dropped its copy on the other worker and the jobs left were
    cancelled ("already forgotten") instead of run again: at random, and every time once
    ``dies_once`` waited for that moment."""
    _, client = cluster
    client.wait_for_workers(N_WORKERS, timeout=RESTART_S)  # both, whatever was killed before
    marker = str(tmp_path / "killed")
    pids = set(client.run(os.getpid).values())
    assert len(pids) == N_WORKERS
    out = map_jobs(dies_once, list(range(6)), marker, backend=Backend("dask", scheduler=client))
    assert [r["job"] for r in out] == list(range(6))
    killed = int(open(marker).read())
    assert killed in pids and out[1]["pid"] != killed  # job 1 finished on another process
    client.wait_for_workers(N_WORKERS, timeout=RESTART_S)  # the nanny restarts the killed worker
    assert killed not in set(client.run(os.getpid).values())


@pytest.mark.slow
def test_compare_completes_when_a_worker_is_killed_midway(cluster, small, tmp_path):
    """A worker process busy with a fit is killed (SIGKILL) from outside; the fit is run
    again on another worker and the results are those of the local backend."""
    lc, client = cluster
    client.wait_for_workers(N_WORKERS, timeout=RESTART_S)
    pids = client.run(os.getpid)
    result = {}

    def run():
        result["dask"] = _compare(
            small, tmp_path / "dask", backend="dask", scheduler=lc.scheduler_address
        )

    thread = threading.Thread(target=run)
    thread.start()
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and thread.is_alive():
        busy = [w for w, tasks in client.processing().items() if tasks and w in pids]
        if busy:
            killed = pids[busy[0]]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.01)
    thread.join(timeout=300)
    assert killed is not None, "no worker was seen busy"
    assert "dask" in result
    local = _compare(small, tmp_path / "local", n_jobs=1)
    assert _numbers(result["dask"]) == _numbers(local)


# ---------------------------------------------------------------------- op3 train on the cluster
_OP3_RUN_KEYS = ("train_s", "test_s", "load_avg", "backend", "torch_threads", "config")


def _op3_numbers(res):
    if isinstance(res, dict):
        return {k: _op3_numbers(v) for k, v in res.items() if not k.startswith(_OP3_RUN_KEYS)}
    return res


@pytest.mark.slow  # renders images and starts torch in every worker: ~40 s at load 8
def test_op3_train_one_job_per_model_on_the_cluster_equals_the_local_run(cluster, tmp_path):
    from humanlike.op3.models import load_model
    from humanlike.op3.train import predict, preset, run_training

    _, client = cluster
    cfg = preset("quick", models=(1, 4), epochs=1, n_images=10, n_test_images=4,
                 progress=False, threads=1)  # fmt: skip
    local = run_training(cfg, tmp_path / "local")
    (tmp_path / "dask").mkdir()
    (tmp_path / "local" / "data").rename(tmp_path / "dask" / "data")  # rendered once
    dask = run_training(cfg, tmp_path / "dask", backend=Backend("dask", scheduler=client))
    assert local["backend"] == "local, 1 process" and dask["backend"].startswith("dask, tcp://")
    assert list(dask["models"]) == ["1", "4"]
    assert _op3_numbers(dask) == _op3_numbers(local)  # losses and test predictions, exactly
    images = np.zeros((2, 160, 288, 3), dtype=np.uint8) + 100
    for m in (1, 4):  # the weights gathered from the workers are the local run's
        a, _ = load_model(tmp_path / "local" / "models" / f"model{m}_roll.safetensors")
        b, _ = load_model(tmp_path / "dask" / "models" / f"model{m}_roll.safetensors")
        assert np.array_equal(predict(a, images), predict(b, images))


def test_a_session_starts_one_local_cluster_for_several_calls():
    local = Backend(workers=2)
    with local.session() as same:
        assert same is local
    with Backend("dask", workers=1, scheduler="local").session() as live:
        assert isinstance(live.scheduler, distributed.Client)
        first = map_jobs(draws, [0, 1], 5, backend=live)
        again = map_jobs(draws, [0, 1], 5, backend=live)
        assert {r["pid"] for r in first} == {r["pid"] for r in again}  # the same worker
        # glibc's default, not the nanny's MALLOC_TRIM_THRESHOLD_ (see humanlike.parallel)
        assert map_jobs(environ, ["MALLOC_TRIM_THRESHOLD_"], backend=live) == [
            os.environ.get("MALLOC_TRIM_THRESHOLD_")
        ]
        client = live.scheduler
    assert client.status == "closed"


def test_the_callers_torch_threads_survive_a_second_openmp_runtime():
    """Jobs run inline restore torch's thread count last (a per-API OpenMP limit restored
    after it would also set torch's runtime; seen as an order-dependent failure)."""
    pytest.importorskip("sklearn")  # its wheel brings a second libgomp
    import sklearn.utils  # noqa: F401
    from threadpoolctl import ThreadpoolController

    omp = ThreadpoolController().select(user_api="openmp").lib_controllers
    others = [c for c in omp if "torch" not in c.filepath]
    if len(omp) < 2 or not others:
        pytest.skip("only one OpenMP runtime loaded")
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        for c in others:
            c.set_num_threads(1)
        map_jobs(draws, [0, 1], "data", backend=Backend(workers=1))
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
