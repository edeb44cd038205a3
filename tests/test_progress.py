"""Progress of long runs: simulate reports every control period exactly once, also when it stops early."""

from __future__ import annotations

import io

import numpy as np
import pytest

from conftest import get_robot
from parallel_ctc.control import CTC, ControllerConfig, Reference
from parallel_ctc.errors import InvalidInputError, SingularityError
from parallel_ctc.planning import paper_trajectory
from parallel_ctc.progress import Progress
from parallel_ctc.simulation import simulate


class Counter:
    def __init__(self):
        self.calls, self.total = 0, 0

    def update(self, n=1):
        self.calls += 1
        self.total += n


@pytest.fixture(scope="module")
def short_run():
    robot = get_robot("fivebar")
    js = paper_trajectory(robot).sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
    return robot, js, ControllerConfig.critically_damped(robot.n, 40.0)


def test_simulate_reports_every_period(short_run):
    robot, js, cfg = short_run
    c = Counter()
    res = simulate(robot, CTC(robot, Reference.from_joint_trajectory(js), cfg), js, duration=0.25, progress=c)
    assert len(res.time) == 251 and c.total == 251
    assert c.calls == 3  # 100 + 100 + the last 51: not once per period


class StopsAt(CTC):
    def step(self, t, q_a, qd_a):
        if t >= 0.1205:
            raise SingularityError("stopped on purpose")
        return super().step(t, q_a, qd_a)


def test_progress_completes_when_the_run_stops_early(short_run):
    robot, js, cfg = short_run
    c = Counter()
    res = simulate(robot, StopsAt(robot, Reference.from_joint_trajectory(js), cfg), js, duration=0.25, progress=c)
    assert res.failure and "stopped on purpose" in res.failure
    assert c.total == 251  # the bar reaches its end


def test_bad_progress_object(short_run):
    robot, js, cfg = short_run
    with pytest.raises(InvalidInputError, match="progress needs an update"):
        simulate(robot, CTC(robot, Reference.from_joint_trajectory(js), cfg), js, duration=0.01, progress=42)


def test_plain_lines_off_a_terminal_and_long_runs_only():
    from parallel_ctc.cli.runs import _note_long_run

    assert _note_long_run(0.8, 4) is None  # 3.2 s simulated: no note, no progress
    p = _note_long_run(12.0, 1, "simulate", 1e-3)
    assert isinstance(p, Progress) and p.total == 12001 and p.bar is None  # pytest's stderr is no terminal
    s = io.StringIO()
    p = Progress(10, "simulate", stream=s, unit="period", every=3600.0)
    p.update(4)
    assert s.getvalue() == ""  # not yet 'every' seconds
    p.update(6)
    assert s.getvalue().startswith("simulate: 10/10 done") and "periods/s" in s.getvalue()
