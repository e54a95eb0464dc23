"""Independent jobs farmed out: a local process pool (the default) or a Dask cluster.

:func:`map_jobs` runs ``fn(shared, job)`` for every job and hands each result back to the
caller as soon as it is there (``on_done``), in the calling process; the caller keeps what it
needs (a resume cache, a progress bar). Where a job runs does not change what it returns:

* each job gets a seed derived from its identity (:func:`job_seed` of its name), with which the
  global generators of NumPy and torch are seeded just before it starts, so a job that draws
  from them draws the same numbers on any worker, whatever ran there before (Python's
  ``random`` is seeded too, but a Dask worker's own threads draw from it: jobs should not);
* each job runs with ``threads`` torch and BLAS threads (default 1: the jobs, not the threads,
  use the cores; BLAS through ``threadpoolctl`` where it is installed, and the ``*_NUM_THREADS``
  variables Dask's nanny sets before a worker starts);
* a worker process runs one job at a time (a lock), so a Dask worker with several threads
  cannot interleave two jobs' global state;
* jobs return plain data (numbers, lists, dicts, arrays): nothing that lives on the worker.

Backends (:class:`Backend`):

* ``"local"``: ``workers`` processes of a :class:`concurrent.futures.ProcessPoolExecutor`
  (forked where the platform can, so ``shared`` is inherited, not copied); ``workers=1`` runs
  the jobs in the calling process, one after the other.
* ``"dask"``: ``scheduler`` is the address of a running Dask scheduler (``tcp://host:8786``),
  ``"local"`` for a :class:`distributed.LocalCluster` of ``workers`` processes started for the
  call, or a :class:`distributed.Client` the caller made (from ``dask-jobqueue``, say; it is
  not closed here). ``shared`` is sent once to every worker, as a worker plugin that the
  scheduler also installs on workers that join or restart during the call (not
  ``Client.scatter``: see :func:`_run_dask`); a job whose worker dies is run again on another
  one by the scheduler (up to its ``distributed.scheduler.allowed-failures``, 3 by default).
  Needs the ``cluster`` extra
  (``pip install "humanlike[cluster]"``) here and on every worker, with the same humanlike.

Errors: a job that raises does not stop the others; once every job has ended,
:class:`JobError` names each failed job with its error, after ``on_done`` has seen every result
that came back. An unreachable scheduler or workers that cannot import humanlike raise
:class:`SchedulerError` before any job is sent.

This module imports only the standard library and the exceptions; torch, NumPy and
``distributed`` are used where they are loaded or needed.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import random
import sys
import threading
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager, suppress
from dataclasses import dataclass, replace
from typing import Any

from humanlike._version import __version__
from humanlike.exceptions import HumanlikeError, InvalidInputError

__all__ = [
    "BACKENDS",
    "Backend",
    "JobError",
    "ParallelError",
    "SchedulerError",
    "job_seed",
    "map_jobs",
]

BACKENDS = ("local", "dask")
"""The kinds of :class:`Backend`."""

_SEED_BITS = 32  # NumPy's legacy global generator takes seeds below 2**32


class ParallelError(HumanlikeError):
    """Jobs could not be run or some failed: :class:`SchedulerError`, :class:`JobError`."""


class SchedulerError(ParallelError):
    """The Dask scheduler cannot be reached, has no workers, or its workers cannot run humanlike."""


class JobError(ParallelError):
    """Jobs raised. ``errors`` maps each failed job's name to its error text; ``done`` counts
    the jobs that finished (their results went to ``on_done`` before this was raised).
    """

    def __init__(self, message: str, errors: dict[str, str], done: int) -> None:
        super().__init__(message)
        self.errors = errors
        self.done = done


@dataclass(frozen=True)
class Backend:
    """Where :func:`map_jobs` runs the jobs.

    Attributes:
        kind: ``"local"`` (process pool) or ``"dask"``.
        workers: Processes of the pool or of a Dask ``LocalCluster`` (None: the CPU cores).
            Ignored for a Dask scheduler address: that cluster has the workers it has.
        scheduler: For ``"dask"``: a scheduler address, ``"local"`` (the default) or a
            ``distributed.Client``.
        threads: torch and BLAS threads per job (None: leave them as they are).
        connect_timeout: Seconds to wait for the scheduler and its first worker [s].
    """

    kind: str = "local"
    workers: int | None = None
    scheduler: Any = None
    threads: int | None = 1
    connect_timeout: float = 10.0

    def __post_init__(self) -> None:
        if self.kind not in BACKENDS:
            raise InvalidInputError(f"Expected backend among {BACKENDS}, got {self.kind!r}")
        if self.workers is not None and (isinstance(self.workers, bool) or self.workers < 1):
            raise InvalidInputError(f"Expected workers >= 1 or None, got {self.workers!r}")
        if self.threads is not None and (isinstance(self.threads, bool) or self.threads < 1):
            raise InvalidInputError(f"Expected threads >= 1 or None, got {self.threads!r}")
        if self.kind == "local" and self.scheduler is not None:
            raise InvalidInputError(
                f"Expected no scheduler for the local backend, got {self.scheduler!r}; "
                "use backend 'dask' with a scheduler"
            )
        if not self.connect_timeout > 0:
            raise InvalidInputError(
                f"Expected connect_timeout > 0 [s], got {self.connect_timeout!r}"
            )

    def n_workers(self) -> int:
        """The processes a local pool or ``LocalCluster`` starts."""
        return int(self.workers or os.cpu_count() or 1)

    @contextmanager
    def session(self) -> Iterator[Backend]:
        """This backend held open across several :func:`map_jobs` calls.

        A Dask backend connects (or starts its ``LocalCluster``) once and yields a backend on
        that ``distributed.Client``, closed when the block ends; any other backend (and a Dask
        backend that already has a ``Client``) is yielded as it is. For callers that farm out
        jobs in stages (the comparison: comfort priors first, then the models), so that a stage
        does not pay a cluster start.

        Raises:
            SchedulerError: As :func:`map_jobs`, at the start of the block.
        """
        if self.kind != "dask":
            yield self
            return
        client, cluster, close = _connect(self)
        try:
            yield self if client is self.scheduler else replace(self, scheduler=client)
        finally:
            if close:
                client.close()
            if cluster is not None:
                cluster.close()

    def describe(self) -> str:
        """One line for reports: ``"local, 2 processes"``, ``"dask, tcp://...:8786"``."""
        if self.kind == "local":
            n = self.n_workers()
            return f"local, {n} process{'es' if n > 1 else ''}"
        sched = self.scheduler if self.scheduler is not None else "local"
        if sched == "local":
            return f"dask, LocalCluster of {self.n_workers()} workers"
        if isinstance(sched, str):
            return f"dask, {sched}"
        address = getattr(sched, "scheduler", None)
        return f"dask, {getattr(address, 'address', None) or 'a distributed.Client'}"


def job_seed(name: str) -> int:
    """A seed in ``[0, 2**32)`` from a job's identity (its name, e.g. ``"dcnn/fold 2/run 0"``).

    The same name gives the same seed in every process and on every machine (a BLAKE2b digest,
    not Python's salted ``hash``).
    """
    digest = hashlib.blake2b(json.dumps(str(name)).encode(), digest_size=8).digest()
    return int.from_bytes(digest, "little") % (1 << _SEED_BITS)


# ---------------------------------------------------------------------- worker side
_JOB_LOCK = threading.Lock()  # one job at a time per process: the global state is per process
_POOL_SHARED: Any = None
_BLAS_PINNED: list[int | None] = [None]  # the BLAS limit this process set last (inspecting the
# loaded libraries takes milliseconds: once per process and value, not once per job)


def _pin_threads(threads: int | None) -> None:
    if threads is None:
        return
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != threads:
        torch.set_num_threads(threads)
    if _BLAS_PINNED[0] == threads:
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # BLAS keeps the *_NUM_THREADS its process started with
        return
    threadpool_limits(limits=threads)
    _BLAS_PINNED[0] = threads


def _seed_globals(seed: int) -> None:
    random.seed(seed)
    np = sys.modules.get("numpy")
    if np is not None:
        np.random.seed(seed)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.manual_seed(seed)


def _call(fn: Callable[[Any, Any], Any], shared: Any, job: Any, seed: int, threads: int | None):
    """Run one job where it landed: pinned threads, seeded generators, one job at a time."""
    with _JOB_LOCK:
        _pin_threads(threads)
        _seed_globals(seed)
        return fn(shared, job)


def _init_pool(shared: Any) -> None:
    global _POOL_SHARED
    _POOL_SHARED = shared


def _pool_call(fn: Callable[[Any, Any], Any], job: Any, seed: int, threads: int | None):
    return _call(fn, _POOL_SHARED, job, seed, threads)


def _dask_call(
    fn: Callable[[Any, Any], Any], plugin: str | None, job: Any, seed: int, threads: int | None
):
    """:func:`_call` on a Dask worker, ``shared`` taken from this worker's plugin ``plugin``."""
    shared = None
    if plugin is not None:
        from distributed import get_worker

        held: Any = get_worker().plugins.get(plugin)
        if held is None:  # the scheduler installs it on a worker before sending it jobs
            raise SchedulerError(
                f"Expected the jobs' shared data on this worker (plugin {plugin!r}), got none"
            )
        shared = held.shared
    return _call(fn, shared, job, seed, threads)


def _shared_plugin(shared: Any) -> Any:
    """A Dask worker plugin that holds ``shared`` (on every worker it is installed on)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class SharedData(WorkerPlugin):  # here, so that importing this module needs no distributed
        def __init__(self, shared: Any) -> None:  # (pickled by value, with cloudpickle)
            self.shared = shared

    return SharedData(shared)


@contextmanager
def _caller_state_kept() -> Iterator[None]:
    """Jobs run in the calling process leave its generators and thread counts as they were."""
    np = sys.modules.get("numpy")
    torch = sys.modules.get("torch")
    py_state = random.getstate()
    np_state = np.random.get_state() if np is not None else None
    torch_state = torch.get_rng_state() if torch is not None else None
    torch_threads = torch.get_num_threads() if torch is not None else None
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        blas = None
    else:
        blas = [(i.get("user_api"), i.get("num_threads")) for i in threadpool_info()]
    try:
        yield
    finally:
        random.setstate(py_state)
        if np_state is not None and np is not None:
            np.random.set_state(np_state)
        torch = sys.modules.get("torch")
        if torch is not None and torch_state is not None:
            torch.set_rng_state(torch_state)
        if blas:
            from threadpoolctl import threadpool_limits

            for api, n in blas:
                if api and n:
                    threadpool_limits(limits=n, user_api=api)
            _BLAS_PINNED[0] = None
        # torch's threads last: a limit per API applies to every library of that API, so an
        # OpenMP runtime other than torch's, restored above, would also set torch's
        if torch is not None and torch_threads is not None:
            torch.set_num_threads(torch_threads)


# ---------------------------------------------------------------------- driver
def map_jobs(
    fn: Callable[[Any, Any], Any],
    jobs: Sequence[Any],
    shared: Any = None,
    *,
    backend: Backend | None = None,
    names: Sequence[str] | None = None,
    on_done: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """Run ``fn(shared, job)`` for every job on ``backend``; the results in job order.

    Args:
        fn: A module-level function (workers import it by name), returning plain data.
        jobs: The jobs (picklable), one call each.
        shared: What every job reads (data): inherited by forked pool workers, sent once to
            each Dask worker.
        backend: Where to run (default: a local pool over the CPU cores, one thread a job).
        names: One name per job, its identity: it gives the job's seed (:func:`job_seed`) and
            names it in errors (default ``"job 0"``, ``"job 1"``, ...).
        on_done: Called in this process with ``(index, result)`` as each job finishes, in
            completion order (before :class:`JobError` is raised for others that failed).

    Returns:
        ``fn``'s result for every job, in the order of ``jobs``.

    Raises:
        InvalidInputError: ``names`` does not give one distinct name per job.
        SchedulerError: The Dask scheduler is unreachable, has no worker within
            ``connect_timeout``, or its workers cannot import this humanlike.
        JobError: Some jobs raised (all the others ran to their end).
    """
    backend = backend or Backend()
    names = [f"job {i}" for i in range(len(jobs))] if names is None else [str(n) for n in names]
    if len(names) != len(jobs) or len(set(names)) != len(names):
        raise InvalidInputError(
            f"Expected {len(jobs)} distinct job names, got {len(names)} "
            f"({len(set(names))} distinct)"
        )
    results: list[Any] = [None] * len(jobs)
    errors: dict[str, str] = {}
    first: list[BaseException] = []

    def finished(i: int, res: Any) -> None:
        results[i] = res
        if on_done is not None:
            on_done(i, res)

    def failed(i: int, exc: BaseException) -> None:
        errors[names[i]] = f"{type(exc).__name__}: {exc}"
        if not first:
            first.append(exc)

    seeds = [job_seed(n) for n in names]
    if not jobs:
        return results
    if backend.kind == "dask":
        _run_dask(fn, jobs, shared, backend, names, seeds, finished, failed)
    elif backend.n_workers() == 1 or len(jobs) == 1:
        with _caller_state_kept():
            for i, job in enumerate(jobs):
                try:
                    res = _call(fn, shared, job, seeds[i], backend.threads)
                except Exception as exc:  # reported with the others once every job has run
                    failed(i, exc)
                else:
                    finished(i, res)
    else:
        # fork where available: no re-import of the caller's __main__ (scripts without a main
        # guard work), no second torch start-up, and `shared` is inherited, not pickled
        method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
        with ProcessPoolExecutor(
            min(backend.n_workers(), len(jobs)),
            mp_context=mp.get_context(method),
            initializer=_init_pool,
            initargs=(shared,),
        ) as pool:
            futs = {
                pool.submit(_pool_call, fn, job, seeds[i], backend.threads): i
                for i, job in enumerate(jobs)
            }
            for fut in as_completed(futs):
                i = futs[fut]
                error = fut.exception()
                if error is not None:
                    failed(i, error)
                else:
                    finished(i, fut.result())
    if errors:
        done = len(jobs) - len(errors)
        listed = "; ".join(f"{n}: {e}" for n, e in list(errors.items())[:5])
        more = f" (and {len(errors) - 5} more)" if len(errors) > 5 else ""
        raise JobError(
            f"Expected every job to finish, got {len(errors)} of {len(jobs)} failed: "
            f"{listed}{more}; the results of the {done} finished jobs were kept",
            errors,
            done,
        ) from first[0]
    return results


def _connect(backend: Backend) -> tuple[Any, Any, bool]:
    """``(client, cluster or None, whether to close the client)`` for a Dask backend."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise SchedulerError(
            "Expected the Dask distributed package for backend 'dask', got "
            f'{type(exc).__name__}: {exc}; install it with pip install "humanlike[cluster]"'
        ) from None
    sched = backend.scheduler if backend.scheduler is not None else "local"
    if isinstance(sched, Client):
        return sched, None, False
    if sched == "local":
        import dask

        # Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which makes glibc hand
        # every freed block above 64 kB back to the system at once: NumPy code that allocates
        # large temporaries then page-faults them in anew each time. The workers of this
        # short-lived cluster keep glibc's default.
        with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
            cluster = LocalCluster(
                n_workers=backend.n_workers(),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
        return Client(cluster), cluster, True
    if not isinstance(sched, str):
        raise InvalidInputError(
            "Expected a scheduler address, 'local' or a distributed.Client, got "
            f"{type(sched).__name__}"
        )
    try:
        client = Client(sched, timeout=backend.connect_timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(
            f"Expected a Dask scheduler at {sched!r}, got no answer within "
            f"{backend.connect_timeout:g} s ({type(exc).__name__}: {exc}); start one with "
            "`dask scheduler`, or use --scheduler local"
        ) from None
    return client, None, True


def _check_workers(client: Any, timeout: float) -> None:
    """Every worker imports this humanlike (a probe sent by value: it needs no humanlike)."""

    def probe() -> str:
        # the installation is what is probed, so the package itself is imported by name (not a
        # dependency of this module: a static import would put the top package below it);
        # importing humanlike._version alone would pass on a worker whose humanlike is broken
        # but whose humanlike._version module is still loaded
        import importlib

        return str(importlib.import_module("humanlike").__version__)

    try:
        client.wait_for_workers(1, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(
            f"Expected at least one Dask worker, got none within {timeout:g} s "
            f"({type(exc).__name__}); start workers with `dask worker ADDRESS --nthreads 1`"
        ) from None
    answers = client.run(probe, on_error="return")
    bad = {w: a for w, a in answers.items() if isinstance(a, BaseException) or a != __version__}
    if bad:
        shown = "; ".join(
            f"{w}: {type(a).__name__}: {a}" if isinstance(a, BaseException) else f"{w}: {a}"
            for w, a in sorted(bad.items())[:3]
        )
        raise SchedulerError(
            f"Expected every Dask worker to import humanlike {__version__}, got {len(bad)} of "
            f"{len(answers)} that do not ({shown}); install the same humanlike and its "
            "[cluster] extra on the workers"
        )


def _run_dask(
    fn: Callable[[Any, Any], Any],
    jobs: Sequence[Any],
    shared: Any,
    backend: Backend,
    names: list[str],
    seeds: list[int],
    finished: Callable[[int, Any], None],
    failed: Callable[[int, BaseException], None],
) -> None:
    """The jobs on a Dask cluster; ``shared`` goes to the workers as a worker plugin.

    Not ``Client.scatter(shared, broadcast=True)``: the scheduler's Active Memory Manager (on by
    default) drops the copies of scattered data that no waiting job needs, down to one once the
    jobs still to run sit on one worker, and scattered data cannot be recomputed, so the death
    of that worker cancelled every job still to run ("cancelled for reason: already
    forgotten") instead of running the dead worker's job again elsewhere. The scheduler keeps
    a plugin (as bytes) and installs it on every worker, one that joins or restarts during the
    call included, before that worker gets a job.
    """
    from distributed import as_completed as dask_completed

    with backend.session() as live:
        client = live.scheduler
        _check_workers(client, backend.connect_timeout)
        token = uuid.uuid4().hex[:8]
        plugin = None if shared is None else f"humanlike-shared-{token}"
        if plugin is not None:
            client.register_plugin(_shared_plugin(shared), name=plugin)
        try:
            futs = [
                client.submit(
                    _dask_call,
                    fn,
                    plugin,
                    job,
                    seeds[i],
                    backend.threads,
                    key=f"humanlike-{token}-{i}",
                )
                for i, job in enumerate(jobs)
            ]
            index = {f.key: i for i, f in enumerate(futs)}
            for fut in dask_completed(futs):
                i = index[fut.key]
                try:
                    res = fut.result()
                except Exception as exc:  # the job's own error, or KilledWorker after retries
                    failed(i, exc)
                else:
                    finished(i, res)
                fut.release()
        finally:
            if plugin is not None:
                with suppress(OSError, TimeoutError):  # a scheduler gone takes it with it
                    client.unregister_worker_plugin(plugin)
