"""Faults of a campaign's Dask engine (issue 24): a worker killed mid-campaign (its tasks and the
shared plans it held are recomputed on the other worker, the records equal the in-process run's),
the scheduler killed (exit status 4, the finished runs kept and marked incomplete), addresses that
are not a Dask scheduler's (one line, exit 2) and workers capped at the number of runs."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from parallel_ctc.campaign import RUN_KEYS, ClusterLostError, DaskEngine, InlineEngine, Perturbation, run_campaign
from parallel_ctc.cli import main
from parallel_ctc.errors import InvalidInputError
from parallel_ctc.progress import Progress

BIN = Path(sys.executable).parent
#: the CLI's default spreads, the paper's path in 0.4 s
PERT = Perturbation(mass_spread=0.1, inertia_spread=0.1, motor_friction_spread=0.1, passive_friction=(0.0, 0.1),
                    encoder_noise=1e-5, durations=(0.4,))
CONTROLLERS = ["ctc", "overconstraint_free"]


def _inline(runs, seed):
    return run_campaign("fivebar", controllers=CONTROLLERS, runs=runs, seed=seed, perturbation=PERT,
                        engine=InlineEngine(), progress=False)


def _assert_same(records, reference):
    """Field by field: the records of a faulted campaign equal the in-process run's (same seed)."""
    ref = {(r["index"], r["controller"]): r for r in reference}
    for r in records:
        want = ref[(r["index"], r["controller"])]
        for k in RUN_KEYS:
            assert r[k] == want[k], (k, r, want)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ------------------------------------------------------------------------------ a worker lost
class _KillHolder(Progress):
    """SIGKILLs a worker process that runs tasks and holds the shared plans twice: at the ``after``-th
    record, then, two records later at least, once a single worker holds them (the worker
    restarted after the first kill has no copy of scattered data: the case where the plans were
    lost with the second) or with four runs left."""

    def __init__(self, engine, after, total):
        super().__init__(total, "faults", enabled=False)
        self.engine, self.after, self.killed = engine, after, []

    def update(self, n=1):
        super().update(n)
        if self.done < self.after or len(self.killed) == 2 or (self.killed and self.done < self.killed[0][0] + 2):
            return
        c = self.engine.client
        holders = set().union(*c.who_has(self.engine.shared[-1]).values())
        busy = {w: keys for w, keys in c.processing().items() if keys}
        victims = sorted(holders & set(busy))
        if not victims and self.killed and self.done >= self.total - 4:
            victims = sorted(busy)  # no holder busy near the end: a worker lost mid-task all the same
        if victims and (not self.killed or len(holders) == 1 or self.done >= self.total - 4):
            self.killed.append((self.done, victims[0], busy[victims[0]]))
            os.kill(c.run(os.getpid)[victims[0]], signal.SIGKILL)


class _Recording(DaskEngine):
    def share(self, value):
        fut = super().share(value)
        self.shared = getattr(self, "shared", []) + [fut]
        return fut


@pytest.mark.slow
def test_a_worker_killed_mid_campaign_changes_no_record():
    runs = 16
    for attempt in range(3):  # the kills are timed on the campaign's progress: a fast run may end before the second
        eng = _Recording(workers=2)
        prog = _KillHolder(eng, 2, runs * len(CONTROLLERS))
        res = run_campaign("fivebar", controllers=CONTROLLERS, runs=runs, seed=5, perturbation=PERT, engine=eng,
                           progress=prog)
        if len(prog.killed) == 2:
            break
    assert len(prog.killed) == 2 and all(k[2] for k in prog.killed), prog.killed  # each killed worker ran tasks
    assert res.complete and res.engine_failures() == 0
    assert [(r["index"], r["controller"]) for r in res.runs] == [(i, c) for i in range(runs) for c in CONTROLLERS]
    assert all(r["failure"] is None or not r["failure"].startswith("engine:") for r in res.runs)
    _assert_same(res.runs, _inline(runs, 5).runs)


# ------------------------------------------------------------------------------ the cluster lost
@pytest.mark.slow
def test_a_killed_scheduler_fails_the_campaign_and_keeps_the_finished_runs(tmp_path, capfd, monkeypatch):
    import parallel_ctc.campaign.driver as driver

    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    log = open(tmp_path / "cluster.log", "w")
    sched = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], stdout=log, stderr=subprocess.STDOUT, env=env, cwd=tmp_path)
    worker = subprocess.Popen([str(BIN / "dask"), "worker", addr, "--nworkers", "1", "--nthreads", "1",
                               "--no-dashboard"], stdout=log, stderr=subprocess.STDOUT, env=env, cwd=tmp_path)

    class KillScheduler(Progress):
        def update(self, n=1):
            super().update(n)
            if self.done == 2:
                sched.kill()
                sched.wait(timeout=30)

    monkeypatch.setattr(driver, "Progress", KillScheduler)
    try:
        from distributed import Client

        with Client(addr, timeout=600) as c:
            c.wait_for_workers(1, timeout=600)
        out = tmp_path / "out"
        status = main(["campaign", "fivebar", "--runs", "4", "--controllers", *CONTROLLERS, "--durations", "0.4",
                       "--seed", "7", "--mass-spread", "0.1", "--passive-friction", "0", "0.1", "--encoder-noise",
                       "1e-5", "--scheduler", addr, "--connect-timeout", "2", "--out", str(out), "--quiet"])
    finally:
        for p in (worker, sched):
            p.kill()
            p.wait(timeout=30)
        log.close()
    cap = capfd.readouterr()  # the file descriptors: Dask's own log handlers write there
    assert status == 4
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "the Dask cluster died" in err[0] and "of 8 runs had finished" in err[0], cap.err
    assert "kept, marked incomplete" in err[0] and "incomplete: the cluster died" in cap.out
    doc = json.loads((out / "campaign.json").read_text())
    assert doc["complete"] is False and doc["runs_expected"] == 8
    assert 2 <= len(doc["runs"]) < 8 and f"{len(doc['runs'])} of 8 runs had finished" in err[0]
    _assert_same(doc["runs"], _inline(4, 7).runs)
    assert not list(out.glob(".parallel-ctc-*"))


def test_a_lost_cluster_carries_the_partial_campaign(monkeypatch):
    """The driver turns the engine's ClusterLostError into a partial CampaignResult (finished runs
    only, in task order, ``complete`` False), raised with the error."""

    class Dies(InlineEngine):
        def map(self, fn, tasks, shared=(), progress=None):
            tasks = list(tasks)
            done = {}
            for i in (2, 0):
                args, kwargs = tasks[i]
                done[i] = fn(*shared, *args, **kwargs)
                yield i, done[i], False, None
            raise ClusterLostError("the Dask cluster died (test)", done, len(tasks))

    with pytest.raises(ClusterLostError, match="cluster died") as info:
        run_campaign("fivebar", controllers=CONTROLLERS, runs=2, seed=3, perturbation=PERT, engine=Dies(),
                     progress=False)
    res = info.value.result
    assert not res.complete and res.expected_runs == 4
    assert [(r["index"], r["controller"]) for r in res.runs] == [(0, "ctc"), (1, "ctc")]
    doc = res.to_json()
    assert doc["complete"] is False and doc["runs_expected"] == 4 and doc["summary"]["ctc"]["runs"] == 2
    assert "complete" not in _inline(1, 3).to_json()  # a whole campaign: the contract, unchanged


def test_a_run_lost_on_the_engine_fails_the_command(monkeypatch, capsys):
    import parallel_ctc.campaign as campaign

    class LosesOne(InlineEngine):
        kind = "dask"

        def __init__(self, **kw):
            pass

        def map(self, fn, tasks, shared=(), progress=None):
            for i, out, again, err in super().map(fn, tasks, shared, progress):
                yield (i, None, True, "KilledWorker: the worker died twice") if i == 0 else (i, out, again, err)

    monkeypatch.setattr(campaign, "DaskEngine", LosesOne)
    assert main(["campaign", "fivebar", "--runs", "1", "--controllers", "ctc", "overconstraint_free", "--durations",
                 "0.4", "--quiet", "--json"]) == 4
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert doc["runs"][0]["failure"] == "engine: KilledWorker: the worker died twice"
    assert doc["summary"]["ctc"]["crossed_and_returned"] == 0
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "1 of 2 runs failed on the engine" in err[0]


def test_a_study_whose_cluster_dies_exits_4_not_2(monkeypatch, capsys):
    """A dead cluster is the engine's failure, not bad input: `study` exits 4 (it exited 2), one line."""
    import parallel_ctc.campaign as campaign

    class Dies(InlineEngine):
        kind = "dask"

        def __init__(self, **kw):
            pass

        def map(self, fn, tasks, shared=(), progress=None):
            raise ClusterLostError("the Dask cluster died (test): scheduler lost", {}, len(list(tasks)))
            yield  # a generator, as the engines' map

    monkeypatch.setattr(campaign, "DaskEngine", Dies)
    assert main(["study", "overconstraint", "--durations", "0.8", "--frictions", "0.0", "--json"]) == 4
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cluster died" in err[0] and err[0].startswith("parallel-ctc study: error:")


# ------------------------------------------------------------------------------ addresses
def test_scheduler_addresses_that_are_not_a_dask_scheduler(capsys):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    junk_port = srv.getsockname()[1]

    def serve():  # answers every connection with bytes that are no Dask message
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            try:
                conn.sendall(b"\xff" * 64 + b"HTTP/1.0 200 OK\r\n\r\njunk" * 50)
                time.sleep(0.3)
            except OSError:
                pass
            conn.close()

    threading.Thread(target=serve, daemon=True).start()
    cases = [("%%%", "not a host and port"), ("http://127.0.0.1:8787", "http:// is the dashboard's address"),
             ("tls://127.0.0.1:8786", "tls:// scheduler needs certificates"),
             ("ucx://127.0.0.1:8786", "ucx:// needs the UCX backend"), ("tcp://127.0.0.1:0", "not a host and port"),
             ("tcp://127.0.0.1:65536", "not a host and port"), ("tcp://:8786", "not a host and port"),
             (f"tcp://127.0.0.1:{junk_port}", "is not a Dask scheduler")]
    try:
        for addr, text in cases:
            assert main(["campaign", "fivebar", "--runs", "1", "--scheduler", addr, "--connect-timeout", "5",
                         "--quiet"]) == 2, addr
            err = capsys.readouterr().err.strip()
            assert len(err.splitlines()) == 1 and f"scheduler '{addr}'" in err and text in err, err
            assert "tcp://HOST:PORT" in err, err
    finally:
        srv.close()
    with pytest.raises(InvalidInputError, match="scheduler = 42"):
        DaskEngine(scheduler=42)


# ------------------------------------------------------------------------------ workers
def test_local_workers_are_capped_at_the_number_of_runs():
    eng = DaskEngine(workers=6)
    with pytest.warns(UserWarning, match="6 workers asked for 2 runs: starting 2"):
        eng.cap(2)
    assert eng.workers == 2
    eng = DaskEngine(workers=2)
    eng.cap(8)
    assert eng.workers == 2  # fewer workers than runs: unchanged
    remote = DaskEngine(scheduler="tcp://127.0.0.1:8786")
    remote.cap(1)
    assert remote.workers is None  # an existing cluster's workers are its own

    class Spy(InlineEngine):
        def cap(self, n):
            self.capped = n

    spy = Spy()
    run_campaign("fivebar", controllers=["ctc"], runs=1, seed=0, perturbation=PERT, engine=spy, progress=False)
    assert spy.capped == 1  # the driver caps at its number of runs (draws x controllers)


# ------------------------------------------------------------------------------ lost while starting
def test_a_worker_lost_while_the_engine_starts(monkeypatch):
    """A worker process killed while the LocalCluster starts: started once more, then the cluster is
    lost (ClusterLostError, exit 4), not an internal error; a worker lost while loading the robot
    is left to its nanny, the robot's own load error is raised."""
    import distributed
    from distributed.comm import CommClosedError

    def never(*a, **kw):
        raise RuntimeError("Nanny failed to start.")

    calls = []

    def counted(*a, **kw):
        calls.append(1)
        never()

    monkeypatch.setattr(distributed, "LocalCluster", counted)
    with pytest.raises(ClusterLostError, match=r"local Dask cluster of 2 workers did not start, twice \(RuntimeError"):
        with DaskEngine(workers=2):
            pass
    assert len(calls) == 2

    class Client:
        def __init__(self, answers):
            self.answers = answers

        def run(self, fn, *args, on_error="raise"):
            assert on_error == "return"
            return self.answers

    eng = DaskEngine(workers=2)
    eng.client = Client({"a": CommClosedError("lost"), "b": "robot"})
    eng.warm(print)  # one worker lost: its nanny restarts it, it loads the robot with its first run
    eng.client = Client({"a": CommClosedError("lost"), "b": CommClosedError("lost")})
    with pytest.raises(ClusterLostError, match="2 worker"):
        eng.warm(print)
    eng.client = Client({"a": FileNotFoundError(2, "No such file", "/x/robot.yaml"), "b": "robot"})
    with pytest.raises(FileNotFoundError):
        eng.warm(print)
    assert main(["campaign", "fivebar", "--runs", "1", "--workers", "2", "--quiet"]) == 4
