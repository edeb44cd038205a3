"""The engines a campaign's runs go to: they only schedule (the records do not depend on them).

:class:`DaskEngine`: ``dask.distributed``, a LocalCluster of K single-threaded processes or an
existing scheduler; :class:`InlineEngine`: one run after the other in this process. Both take
``(args, kwargs)`` tasks and yield ``(i, result, retried, error)``; a task that fails on the
engine (a worker lost) is retried once.
"""

from __future__ import annotations

import os

from ..errors import InvalidInputError
from ..validation import bounded_repr, check_in_range, check_int
from .run import _bounded

__all__ = ["BLAS_ENV", "DaskEngine", "InlineEngine"]

#: environment of every worker process: one BLAS/OpenMP thread (the engine gives each worker one core),
#: and Dask's statistical profiler off: it samples the task thread's stack every 10 ms under the GIL,
#: which slowed these Python-heavy runs on a worker: one (27) paper run took 1.09-1.48 s on a
#: one-thread worker with it on, 0.81-0.85 s with it off, 0.95-1.04 s in the client process
BLAS_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1",
            "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}


class InlineEngine:
    """Runs the tasks one after the other in this process (debugging, and the engine-overhead
    baseline of benchmarks/bench_campaign.py). Same interface as :class:`DaskEngine`."""

    kind = "inline"
    scheduler = None
    workers = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def describe(self) -> dict:
        return {"kind": self.kind, "scheduler": None, "workers": 1}

    def share(self, value):
        return value

    def warm(self, fn, *args):
        """Call fn(*args) once here (the workers' one-off set-up, e.g. loading the robot)."""
        fn(*args)

    def map(self, fn, tasks, shared=(), progress=None):
        """Yield (i, result, retried, error) for each task i = (args, kwargs): fn(*shared, *args, **kwargs)."""
        for i, (args, kwargs) in enumerate(tasks):
            try:
                out, err = fn(*shared, *args, **kwargs), None
            except Exception as exc:  # noqa: BLE001 - reported per task
                out, err = None, _bounded(f"{type(exc).__name__}: {exc}")
            if progress:
                progress.update()
            yield i, out, False, err


class DaskEngine:
    """``dask.distributed`` engine: a LocalCluster of ``workers`` processes with one thread each
    (default: the machine's cores), or the existing cluster at ``scheduler`` (``tcp://HOST:PORT``).

    Workers of a LocalCluster start with :data:`BLAS_ENV` (one BLAS thread each, Dask's profiler off);
    start the workers of your own cluster the same way (``OPENBLAS_NUM_THREADS=1
    DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False dask worker ... --nthreads 1``).
    A task that fails on the engine (worker lost, KilledWorker) is resubmitted once.
    ``timeout`` s bounds the connection to the scheduler.
    """

    kind = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None, *, timeout: float = 30.0):
        try:
            import distributed  # noqa: F401
        except ImportError as exc:  # pragma: no cover - a hard dependency
            raise InvalidInputError(f"the campaign engine needs dask.distributed ({exc}); "
                                    "pip install 'dask[distributed]'") from None
        if scheduler is not None and workers is not None:
            raise InvalidInputError("give either workers (a LocalCluster) or scheduler (an existing cluster), not both")
        if scheduler is not None:
            if not isinstance(scheduler, str) or not scheduler or len(scheduler) > 200 or any(c.isspace() for c in scheduler):
                raise InvalidInputError(f"scheduler = {bounded_repr(scheduler)}: expected an address such as "
                                        "tcp://127.0.0.1:8786 (what 'dask scheduler' prints)")
        self.workers = None if workers is None else check_int("workers", workers, 1, 1024,
                                                               fix="a number of worker processes, 1 to 1024")
        self.scheduler = scheduler
        self.timeout = check_in_range("timeout", timeout, 0.0, 3600.0, lo_open=True, fix="seconds")
        self.client = self.cluster = None

    def __enter__(self):
        import dask  # dask is imported when a cluster starts: an InlineEngine campaign and the workers never need it
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            try:
                self.client = Client(self.scheduler, timeout=self.timeout)
            except (OSError, TimeoutError) as exc:
                raise InvalidInputError(f"scheduler '{self.scheduler[:120]}': cannot connect within {self.timeout:g} s "
                                        f"({_bounded(exc, 160)}); start one with 'dask scheduler' or check the address") from None
            self.workers = len(self.client.scheduler_info().get("workers", {}))
            return self
        n = self.workers or os.cpu_count() or 1
        self.workers = n
        saved = {k: os.environ.get(k) for k in BLAS_ENV}
        os.environ.update(BLAS_ENV)  # inherited by the worker processes spawned below
        try:
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,  # we retry once ourselves
                                  "distributed.worker.profile.enabled": False}):
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address="127.0.0.1:0", host="127.0.0.1", silence_logs=50)
                self.client = Client(self.cluster, timeout=self.timeout)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        return self

    def __exit__(self, *exc):
        for obj in (self.client, self.cluster):
            if obj is not None:
                try:
                    obj.close()
                except Exception:  # pragma: no cover - best effort at shutdown
                    pass
        self.client = self.cluster = None
        return False

    def describe(self) -> dict:
        addr = self.scheduler
        if addr is None and self.cluster is not None:
            addr = self.cluster.scheduler_address
        return {"kind": self.kind, "scheduler": addr, "workers": self.workers}

    def share(self, value):
        """Ship ``value`` once to every worker; pass the result as a task argument."""
        return self.client.scatter(value, broadcast=True, hash=False)

    def warm(self, fn, *args):
        """Call fn(*args) once on every worker (their one-off set-up: imports, loading the robot),
        so that it is counted as the engine's start-up and not as the first runs' time."""
        self.client.run(fn, *args)

    def map(self, fn, tasks, shared=(), progress=None):
        from distributed import as_completed

        futures = {}
        for i, (args, kwargs) in enumerate(tasks):
            futures[self.client.submit(fn, *shared, *args, pure=False, **kwargs)] = (i, False)
        ac = as_completed(list(futures))
        for fut in ac:
            i, retried = futures.pop(fut)
            if fut.status == "finished":
                out, err = fut.result(), None
            else:
                try:
                    exc = fut.exception()
                except Exception as e:  # cancelled futures raise here
                    exc = e
                if not retried:  # a worker lost or a task error on the engine: once more
                    args, kwargs = tasks[i]
                    again = self.client.submit(fn, *shared, *args, pure=False, **kwargs)
                    futures[again] = (i, True)
                    ac.add(again)
                    continue
                out, err = None, _bounded(f"{type(exc).__name__}: {exc}")
            if progress:
                progress.update()
            yield i, out, retried, err
