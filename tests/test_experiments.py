"""The paper's experiment and a 3-RRR crossing, end to end (plan, control, plant)."""

from __future__ import annotations

from pathlib import Path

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


@pytest.mark.parametrize("old,new,match", [
    ("torque_limit: [2000,", "torque_limit: [true,", r"control\.torque_limit: entry #1 is True, not a number"),
    ("torque_limit: [2000,", "torque_limit: ['2000',", r"control\.torque_limit: entry #1 is '2000', not a number"),
    ("  eta: [500, -500, 500, -500, 500, -500]", "", r"control has no 'eta'"),
    ("period: 0.001", "period: abc", r"control\.period = 'abc': expected a real number"),
    ("  omega: 40", "  omega: 40\n  omega: 50", r"duplicate key 'omega'"),
])
def test_reference_file_values_are_numbers_or_a_clear_error(tmp_path, monkeypatch, old, new, match):
    """A reference file's numbers are YAML numbers: `true` (numpy's 1.0) and '2000' (a string) are
    refused by name, as a missing key, a non-number or a duplicate key are."""
    import shutil

    from parallel_ctc import experiments

    root = tmp_path / "robots"
    shutil.copytree(Path(experiments.robots_dir()), root)
    ref = root / "gough_stewart" / "reference.yaml"
    text = ref.read_text()
    assert old in text
    ref.write_text(text.replace(old, new))
    monkeypatch.setattr(experiments, "robots_dir", lambda: root)
    with pytest.raises(pc.DescriptionError, match=r"reference file 'gough_stewart/reference\.yaml': .*" + match):
        experiments.load_reference("gough_stewart")


def test_a_bad_crossing_file_beside_a_reference_is_named(tmp_path, monkeypatch):
    """An error in the trajectory file a reference names is reported against that file (it named
    the reference file)."""
    import shutil

    from parallel_ctc import experiments

    root = tmp_path / "robots"
    shutil.copytree(Path(experiments.robots_dir()), root)
    cross = root / "gough_stewart" / "crossing.yaml"
    cross.write_text(cross.read_text().replace("t: 0.0", "t: abc", 1))
    monkeypatch.setattr(experiments, "robots_dir", lambda: root)
    with pytest.raises(pc.DescriptionError, match=r"^trajectory file 'gough_stewart/crossing\.yaml': waypoint #1 t = 'abc'"):
        experiments.load_reference("gough_stewart")
