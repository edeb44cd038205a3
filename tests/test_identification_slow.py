"""The closing note's claims on the five-bar (issue 21), on simulated logs: slow (about a minute).

The true robot: every body's mass and inertia and every motor's friction scaled by its own factor in
[0.7, 1.3], 16-bit encoders, 1 % torque noise (identification.simulated); 10 s at 1 kHz along an
optimised excitation (identification) and another one (validation). scripts/identification_validation.py
prints the same figures for the five-bar, the 3-RRR and the 6-UPS.
"""

from __future__ import annotations

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.identification import identify, plan_excitation, validate, write_identified
from parallel_ctc.identification.regressor import parameter_set
from parallel_ctc.identification.simulated import simulated_log, true_plant_config, true_robot
from parallel_ctc.logs import log_from_result
from parallel_ctc.simulation import PlantConfig

from conftest import get_robot

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def fivebar_case():
    robot = get_robot("fivebar")
    cfg = true_plant_config(robot, spread=0.3, bits=16, seed=0)
    ts = np.arange(0.0, 10.0 + 1e-9, 1e-3)
    ex_id = plan_excitation(robot, duration=10.0, period=1.0, max_evaluations=150, seed=0)
    ex_va = plan_excitation(robot, duration=10.0, period=1.0, max_evaluations=150, seed=1, base=ex_id.base)
    log_id, res_id = simulated_log(robot, ex_id.plan.sample(ts), cfg, seed=0)
    log_va, res_va = simulated_log(robot, ex_va.plan.sample(ts), cfg, seed=1)
    assert res_id.failure is None and res_va.failure is None
    ident = identify(robot, log_id, validation_log=log_va, essential=10.0)
    return robot, true_robot(robot, cfg), ident, res_va


def test_identified_base_parameters_are_within_three_sigma_of_the_true_ones(fivebar_case):
    robot, truth, ident, _ = fivebar_case
    base, est = ident.base, ident.estimate
    assert base.names == ("zz:proximal_1", "zz:proximal_2", "m:platform", "fs:q1", "fs:q2", "fv:q1", "fv:q2")
    true_beta = base.from_standard(parameter_set(truth).nominal)
    free = est.free
    assert free[:5].all()  # the paper's (28) set is essential; the viscous terms (0 in the plant) may be fixed
    sigma = est.rel_std[free] / 100.0 * np.abs(est.beta[free])
    z = (est.beta[free] - true_beta[free]) / sigma
    assert np.all(np.abs(z) <= 3.0), dict(zip(np.array(base.names)[free], z))
    np.testing.assert_allclose(est.beta[:5], true_beta[:5], rtol=0.03)


def test_validation_torque_is_within_two_percent_of_the_true_torque(fivebar_case):
    """On the validation log's states, the identified model's torque against the true model's (the
    parameters' error alone: 16-bit encoders differentiated twice put a floor of about 2.6 % under the
    comparison with the measured torque, reached by the true parameters too)."""
    robot, truth, ident, res_va = fivebar_case
    log = log_from_result(robot, res_va)
    mine = validate(robot, ident.base, ident.estimate.beta, log)
    true = validate(robot, ident.base, ident.base.from_standard(parameter_set(truth).nominal), log)
    err = np.sqrt(np.mean((mine.predicted - true.predicted) ** 2, axis=0))
    assert np.all(100.0 * err / np.sqrt(np.mean(true.predicted ** 2, axis=0)) < 2.0)
    # against the measured torque the identified model is as good as the true one, within 20 %
    assert np.all(mine.relative_rms_moving < 1.2 * true.relative_rms_moving + 0.2)


def test_controller_27_on_the_identified_model_crosses_and_returns(fivebar_case, tmp_path):
    robot, truth, ident, _ = fivebar_case
    _, yaml = write_identified(robot, ident.base.params, ident.estimate.pi, tmp_path)
    robot_id = pc.load_robot(yaml)
    plan = pc.paper_trajectory(robot_id)
    js = plan.sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
    ctrl = pc.make_controller("overconstraint_free", robot_id, pc.Reference.from_joint_trajectory(js),
                              pc.ControllerConfig.critically_damped(robot_id.n, omega=40.0))
    res = pc.simulate(truth, ctrl, js, config=PlantConfig(inertia_scale=1.0, friction_scale=1.0))
    s = res.summary()
    assert res.failure is None and s["crossed"] and list(s["assembly_modes"]) == [-1, 1, -1]
