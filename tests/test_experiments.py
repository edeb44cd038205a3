"""The paper's experiment and a 3-RRR crossing, end to end (plan, control, plant)."""

from __future__ import annotations

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.control import ControllerConfig, Reference, make_controller
from parallel_ctc.experiments import paper_experiment
from parallel_ctc.planning import plan_crossing
from parallel_ctc.simulation import PlantConfig, simulate


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


# ------------------------------------------------------------------------------ experiment
@pytest.mark.slow
def test_paper_experiment_outcomes_as_documented(fivebar, paper):
    """docs/experiments.md: in the documented rigid plant every controller crosses twice and returns."""
    plan, js = paper
    _, _, runs = paper_experiment(fivebar, plan=plan, reference=js)
    for name, res in runs.items():
        s = res.summary(res.meta["targets"])
        assert s["failure"] is None, (name, s)
        assert s["assembly_modes"] == [-1, 1, -1], (name, s)
        assert s["crossed"] and s["returned"], (name, s)
        assert s["max_closure_residual"] < 1e-5
    # CTC alone saturates near the singularity; the multi-model laws stay below 8 N m
    assert runs["ctc"].summary()["saturated_steps"] > 0
    for name in ("multi_model", "overconstraint_free", "overconstraint_eta"):
        assert runs[name].summary()["saturated_steps"] == 0


@pytest.mark.slow
def test_3rrr_crossing_with_overconstraint_free_control():
    robot = pc.load_robot("3rrr")
    plan = plan_crossing(robot, [(0.0, [0, 0, 0.3], "rest"), (0.6, [0, 0, 0.64], "cross"), (1.2, [0, 0, 0.95], "rest")])
    assert plan.criterion_mode == "wrench"  # massive legs: c_x != 0, so (9) is enforced on t_s^T w_p
    phi = plan.criterion_at(0.6)
    assert np.all(np.abs(phi) < np.array([1e-9, 1e-7, 1e-4])), phi
    js = plan.sample(np.arange(0, 1.2 + 1e-9, 1e-3))
    ctrl = make_controller("overconstraint_free", robot, Reference.from_joint_trajectory(js), ControllerConfig.critically_damped(3, 40.0))
    res = simulate(robot, ctrl, js, config=PlantConfig(), targets=[(1.2, [0, 0, 0.95])])
    s = res.summary(res.meta["targets"])
    assert s["crossed"] and s["returned"] and s["assembly_modes"] == [-1, 1], s
    assert np.max(res.sigma) == 1.0  # the simplified model was used through the singularity
