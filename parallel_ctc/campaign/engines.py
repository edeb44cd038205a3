"""The engines a campaign's runs go to: they only schedule (the records do not depend on them).

:class:`DaskEngine`: ``dask.distributed``, a LocalCluster of K single-threaded processes or an
existing scheduler; :class:`InlineEngine`: one run after the other in this process. Both take
``(args, kwargs)`` tasks and yield ``(i, result, retried, error)``. A worker lost mid-task is
Dask's to survive: its tasks (and any shared value it held) are recomputed on the remaining
workers (``distributed.scheduler.allowed-failures`` = :data:`ALLOWED_FAILURES`); a task that still
fails on the engine is resubmitted once more, then recorded with its error. A cluster that dies
(the scheduler lost) raises :class:`ClusterLostError` with the results finished so far.
"""

from __future__ import annotations

import logging
import os
import re
import warnings

from ..errors import ClusterLostError, InvalidInputError
from ..validation import bounded_repr, check_in_range, check_int
from .run import _bounded

__all__ = ["ALLOWED_FAILURES", "BLAS_ENV", "ClusterLostError", "DaskEngine", "InlineEngine", "check_scheduler_address"]

#: environment of every worker process: one BLAS/OpenMP thread (the engine gives each worker one core),
#: and Dask's statistical profiler off: it samples the task thread's stack every 10 ms under the GIL,
#: which slowed these Python-heavy runs on a worker: one (27) paper run took 1.09-1.48 s on a
#: one-thread worker with it on, 0.81-0.85 s with it off, 0.95-1.04 s in the client process
BLAS_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1",
            "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}


#: how many workers may die while running one task before Dask gives it up (KilledWorker): a lost
#: worker's tasks are rescheduled on the others that many times (a task that kills every worker it
#: runs on is stopped there, and recorded as failed after one resubmission of our own)
ALLOWED_FAILURES = 3

_HOST_PORT = re.compile(r"(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]{0,251}[A-Za-z0-9])?):([0-9]{1,5})")


def check_scheduler_address(address) -> str:
    """``address`` checked as a Dask scheduler address, ``tcp://HOST:PORT`` (or ``HOST:PORT``, tcp
    implied); returned as ``tcp://HOST:PORT``. InvalidInputError naming the address and what is
    expected otherwise: another scheme (``tls://`` needs certificates the engine does not take,
    ``ucx://`` a backend, ``http://`` is the dashboard's), no port, a port outside 1-65535."""
    expected = "expected tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786 (what 'dask scheduler' prints)"
    if not isinstance(address, str) or not address or len(address) > 200 or any(c.isspace() or not c.isprintable()
                                                                                  for c in address):
        raise InvalidInputError(f"scheduler = {bounded_repr(address)}: {expected}")
    shown = address[:120]
    scheme, sep, loc = address.rpartition("://")
    scheme = scheme.lower() if sep else "tcp"
    if scheme != "tcp":
        why = {"tls": "a tls:// scheduler needs certificates, which the campaign engine does not take",
               "ucx": "ucx:// needs the UCX backend (ucxx), which the campaign engine does not use",
               "http": "http:// is the dashboard's address, not the scheduler's",
               "https": "https:// is the dashboard's address, not the scheduler's",
               "inproc": "inproc:// is in-process only"}.get(scheme, f"the scheme '{bounded_repr(scheme)[1:-1]}' is not supported")
        raise InvalidInputError(f"scheduler '{shown}': {why}; {expected}")
    m = _HOST_PORT.fullmatch(loc)
    if m is None or not 1 <= int(m.group(1)) <= 65535:
        raise InvalidInputError(f"scheduler '{shown}': not a host and port (1-65535); {expected}")
    return f"tcp://{loc}"


def _quiet_dask_logs() -> dict:
    """Set Dask's loggers (``distributed`` and those below it that have their own level) to
    CRITICAL; returns their previous levels, to restore."""
    names = ["distributed"] + [n for n in list(logging.root.manager.loggerDict) if n.startswith("distributed.")]
    saved = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)
    return saved


def _keep(value):
    """The identity: a shared value made a task, so that Dask recomputes it if the worker holding it dies."""
    return value


def _suspicious(keys, dask_scheduler=None):
    """On the scheduler: how many of ``keys`` were running on a worker that died (recomputed)."""
    tasks = dask_scheduler.tasks
    return sum(1 for k in keys if k in tasks and getattr(tasks[k], "suspicious", 0) > 0)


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
            import distributed
        except ImportError as exc:  # pragma: no cover - a hard dependency
            raise InvalidInputError(f"the campaign engine needs dask.distributed ({exc}); "
                                    "pip install 'dask[distributed]'") from None
        del distributed  # imported to check it is installed; the cluster starts in __enter__
        if scheduler is not None and workers is not None:
            raise InvalidInputError("give either workers (a LocalCluster) or scheduler (an existing cluster), not both")
        if scheduler is not None:
            check_scheduler_address(scheduler)
        self.workers = None if workers is None else check_int("workers", workers, 1, 1024,
                                                               fix="a number of worker processes, 1 to 1024")
        self.scheduler = scheduler
        self.timeout = check_in_range("timeout", timeout, 0.0, 3600.0, lo_open=True, fix="seconds")
        self.client = self.cluster = None
        self.lost = False
        self._shared = {}
        self._counting = True  # the scheduler answers _recomputed

    def cap(self, tasks: int):
        """Start no more local workers than ``tasks`` (the campaign's runs): a worker with nothing
        to run only costs memory. Says so (a warning) when it lowers an explicit ``workers``."""
        n = self.workers or os.cpu_count() or 1
        if self.scheduler is None and n > tasks >= 1:
            if self.workers is not None:
                warnings.warn(f"{self.workers} workers asked for {tasks} run{'' if tasks == 1 else 's'}: "
                              f"starting {tasks} (a worker per run at most)", stacklevel=2)
            self.workers = int(tasks)

    def __enter__(self):
        import dask  # dask is imported when a cluster starts: an InlineEngine campaign and the workers never need it
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            addr = check_scheduler_address(self.scheduler)
            # Dask's client logs its lost connections with tracebacks: the campaign says it in one line
            self._log_levels = _quiet_dask_logs()
            try:
                with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
                    self.client = Client(addr, timeout=self.timeout)
            except (OSError, TimeoutError) as exc:
                self.__exit__(None, None, None)  # the log level back
                raise InvalidInputError(f"scheduler '{self.scheduler[:120]}': cannot connect within {self.timeout:g} s "
                                        f"({_bounded(exc, 160)}); start one with 'dask scheduler' or check the address") from None
            except Exception as exc:  # noqa: BLE001 - e.g. a server that answers garbage (MemoryError, ValueError)
                self.__exit__(None, None, None)
                raise InvalidInputError(f"scheduler '{self.scheduler[:120]}': what answers there is not a Dask scheduler "
                                        f"({type(exc).__name__}: {_bounded(exc, 120)}); expected the address "
                                        "'dask scheduler' prints, tcp://HOST:PORT") from None
            self.workers = len(self.client.scheduler_info().get("workers", {}))
            return self
        n = self.workers or os.cpu_count() or 1
        self.workers = n
        saved = {k: os.environ.get(k) for k in BLAS_ENV}
        os.environ.update(BLAS_ENV)  # inherited by the worker processes spawned below
        try:
            for attempt in (1, 2):  # a worker process killed while the cluster starts: once more
                try:
                    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES,  # lost workers' tasks rerun
                                          "distributed.worker.profile.enabled": False}):
                        self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                    dashboard_address="127.0.0.1:0", host="127.0.0.1", silence_logs=50)
                        self.client = Client(self.cluster, timeout=self.timeout)
                    break
                except Exception as exc:  # noqa: BLE001 - RuntimeError "Nanny failed to start", ...
                    self.__exit__(None, None, None)
                    if attempt == 2:
                        raise ClusterLostError(f"the local Dask cluster of {n} worker{'' if n == 1 else 's'} did not "
                                               f"start, twice ({type(exc).__name__}: {_bounded(exc, 120)})") from None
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
        self._shared = {}
        for name, level in (getattr(self, "_log_levels", None) or {}).items():
            logging.getLogger(name).setLevel(level)
        self._log_levels = None
        return False

    def describe(self) -> dict:
        addr = self.scheduler
        if addr is None and self.cluster is not None:
            addr = self.cluster.scheduler_address
        return {"kind": self.kind, "scheduler": addr, "workers": self.workers}

    def share(self, value):
        """``value`` as a Dask future to pass as a task argument: a task that returns it (not scattered
        data), so that the scheduler can recompute it on another worker if the one holding it dies."""
        fut = self.client.submit(_keep, value, pure=False)
        self._shared[fut.key] = value  # kept here too, to share it anew if Dask loses it
        return fut

    def warm(self, fn, *args):
        """Call fn(*args) once on every worker (their one-off set-up: imports, loading the robot),
        so that it is counted as the engine's start-up and not as the first runs' time."""
        from distributed.comm import CommClosedError

        answers = self.client.run(fn, *args, on_error="return")
        errors = [e for e in answers.values() if isinstance(e, BaseException)]
        for e in errors:
            if not isinstance(e, CommClosedError):  # fn's own error (the robot cannot be loaded there)
                raise e
        if errors and len(errors) == len(answers):  # every worker lost while setting up
            raise ClusterLostError(f"the Dask cluster's {len(errors)} worker(s) died while loading the robot")
        # a worker lost here is restarted by its nanny (or not): it loads the robot with its first run

    def map(self, fn, tasks, shared=(), progress=None):
        """Yield (i, result, retried, error) for each task i = (args, kwargs): fn(*shared, *args, **kwargs).

        ``retried``: the task ran again after an engine failure (its worker lost, recomputed by Dask,
        or resubmitted once by us after KilledWorker); ``error`` set (result None) only when it failed
        on the engine twice. Raises :class:`ClusterLostError` (with the results so far) when the
        cluster dies (the client loses its scheduler)."""
        from distributed import as_completed

        tasks = list(tasks)
        futures, results = {}, {}
        for i, (args, kwargs) in enumerate(tasks):
            futures[self.client.submit(fn, *shared, *args, pure=False, **kwargs)] = (i, False)
        ac = as_completed(list(futures))
        for fut in ac:
            i, retried = futures.pop(fut)
            out = err = None
            try:
                out = fut.result()  # a finished future whose worker died since is recomputed: result() waits
            except Exception as exc:  # noqa: BLE001 - an error on the engine (KilledWorker, cancelled, lost)
                if self._cluster_lost():
                    self.lost = True
                    raise ClusterLostError(
                        f"the Dask cluster died (scheduler {self.describe()['scheduler']} lost: {type(exc).__name__})",
                        results, len(tasks)) from None
                if not retried:  # a task error on the engine: once more, with the shared values re-shared
                    args, kwargs = tasks[i]
                    again = self.client.submit(fn, *self._reshared(shared), *args, pure=False, **kwargs)
                    futures[again] = (i, True)
                    ac.add(again)
                    continue
                err = _bounded(f"{type(exc).__name__}: {exc}")
            if not retried:
                retried = self._recomputed(fut)
            results[i] = out
            if progress:
                progress.update()
            yield i, out, retried, err

    def _cluster_lost(self) -> bool:
        """The client has lost its scheduler (reconnecting, or closed after failing to)."""
        return self.client is None or self.client.status != "running"

    def _reshared(self, shared):
        """``shared`` with its futures that Dask could not keep (erred, cancelled) made anew."""
        from distributed import Future

        out = []
        for v in shared:
            if isinstance(v, Future) and v.key in self._shared and v.status in ("error", "cancelled", "lost"):
                v = self.share(self._shared[v.key])
            out.append(v)
        return out

    def _recomputed(self, fut) -> bool:
        """Whether the scheduler ran ``fut``'s task again after a worker died (best effort: False
        when the scheduler does not answer)."""
        if not self._counting:
            return False
        try:  # one round trip (0.8 ms on a LocalCluster), against about a second per run
            return bool(self.client.run_on_scheduler(_suspicious, [fut.key]))
        except Exception:  # noqa: BLE001 - a count, not a result (e.g. parallel_ctc not installed on the scheduler)
            self._counting = False  # not asked again
            return False
