"""The simulated plant (rigid and compliant closures, friction, encoders) and the run summary."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc.dynamics import inverse_dynamics, state_from_platform
from parallel_ctc.errors import InvalidInputError
from parallel_ctc.experiments import DEMO_PLANT, paper_experiment
from parallel_ctc.simulation import Plant, PlantConfig

from conftest import synthetic_result


Y_S = float(np.sqrt(0.09**2 - (0.09 - 0.059) ** 2))


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


# ------------------------------------------------------------------------------ plant
def _energy(plant):
    d = plant.model.createData()
    M = pin.crba(plant.model, d, plant.q)
    M = np.triu(M) + np.triu(M, 1).T
    return 0.5 * plant.v @ M @ plant.v


def test_plant_energy_conserved_without_friction_and_drift_bounded(fivebar):
    cfg = PlantConfig(inertia_scale=1.0, friction_scale=0.0, armature=1e-9)
    plant = Plant(fivebar, cfg)
    d = fivebar.create_data()
    q0 = pc.inverse_geometry(fivebar, d, [0.01, 0.13])
    v0, _ = state_from_platform(fivebar, d, q0, [0.3, -0.2], [0.0, 0.0])
    plant.reset(q0, v0)
    E0 = _energy(plant)
    for _ in range(200):  # 0.2 s of free motion
        plant.step(np.zeros(2))
    E1 = _energy(plant)
    assert abs(E1 - E0) < 2e-3 * E0, (E0, E1)
    assert plant.max_residual < 1e-5
    np.testing.assert_allclose(pc.closure_residual(fivebar, d, plant.q), 0.0, atol=1e-12)


def test_rigid_plant_agrees_with_reduced_model_integration(fivebar):
    """Away from singularities the plant (constrained tree dynamics, 0.1 ms semi-implicit Euler)
    matches an independent integration of the reduced model M(q_a) qdd_a + c = tau (17) by
    scipy's RK45, for piecewise-constant torques (frictionless robot)."""
    from scipy.integrate import solve_ivp

    from parallel_ctc.dynamics import general_model

    plant = Plant(fivebar, PlantConfig(inertia_scale=1.0, friction_scale=0.0, torque_limit=(1e3, 1e3)))
    d = fivebar.create_data()
    q0 = pc.inverse_geometry(fivebar, d, [0.0, 0.13])
    plant.reset(q0)
    taus = [np.array([0.2 * np.sin(3 * k), -0.15 * np.cos(2 * k)]) for k in range(100)]
    for tau in taus:
        plant.step(tau)

    state = {"q": q0.copy()}

    def rhs(t, y, tau):
        qa, qda = y[:2], y[2:]
        state["q"] = pc.forward_geometry(fivebar, d, qa, state["q"])
        gm = general_model(fivebar, d, state["q"], qda)
        c = gm.c - gm.W.T @ (fivebar.model.friction * np.sign(gm.v))
        return np.concatenate([qda, np.linalg.solve(gm.M, tau - c)])

    y = np.concatenate([q0[fivebar.idx_qa], np.zeros(2)])
    for k, tau in enumerate(taus):
        sol = solve_ivp(rhs, (0, 1e-3), y, args=(tau,), rtol=1e-10, atol=1e-12)
        y = sol.y[:, -1]
    np.testing.assert_allclose(plant.q[fivebar.idx_qa], y[:2], atol=2e-5)
    np.testing.assert_allclose(plant.v[fivebar.idx_a], y[2:], atol=2e-3 * np.max(np.abs(y[2:])))


@pytest.mark.slow
def test_overconstraint_blocks_the_robot_with_load_dependent_joint_friction(fivebar):
    """docs/experiments.md: with passive-joint friction mu r |F| (mu = 0.5, r = 10 mm) and the
    1.6 s trajectory, (27) crosses twice and returns while (27) + (I - G) eta with the paper's
    eta = [-2, 2] N m stays blocked next to the singularity."""
    plant = replace(DEMO_PLANT, passive_friction=0.5, pin_radius=0.01)
    _, _, free = paper_experiment(fivebar, controllers=["overconstraint_free"], duration=1.6, plant=plant)
    s = free["overconstraint_free"].summary(free["overconstraint_free"].meta["targets"])
    assert s["crossed"] and s["returned"] and s["assembly_modes"] == [-1, 1, -1], s
    _, _, eta = paper_experiment(fivebar, controllers=["overconstraint_eta"], duration=1.6, plant=plant)
    res = eta["overconstraint_eta"]
    s = res.summary(res.meta["targets"])
    assert not s["crossed"] and not s["returned"], s
    # blocked: the error grows. With the former planner the run also saturated (> 900 steps); on the
    # spline planner's path it stops inside |delta| < eps, where G removes the PD command, at
    # 2.4 N m without saturation (docs/experiments.md), so saturation is not asserted
    assert s["max_error_deg"] > 10.0 and s["assembly_modes"] == [-1, 1], s
    # blocked next to the singular line (within 1 cm of it after 0.8 s)
    late = res.time > 0.8
    assert np.all(np.abs(res.platform[late, 1] - Y_S) < 0.01)


def test_encoder_quantisation_and_noise(fivebar):
    res_rad = 2 * np.pi / 2**16
    plant = Plant(fivebar, PlantConfig(encoder_resolution=res_rad, encoder_noise=1e-5, seed=3))
    d = fivebar.create_data()
    q0 = pc.inverse_geometry(fivebar, d, [0.0, 0.13])
    v0, _ = state_from_platform(fivebar, d, q0, [0.0, -0.3], [0.0, 0.0])
    plant.reset(q0, v0)
    q_prev, _ = plant.measure()
    plant.step(np.zeros(2))
    q_a, qd_a = plant.measure()
    np.testing.assert_allclose(q_a / res_rad, np.round(q_a / res_rad), atol=1e-9)  # on the encoder grid
    np.testing.assert_allclose(qd_a, (q_a - q_prev) / 1e-3, atol=1e-12)  # velocities by differences
    assert np.max(np.abs(q_a - plant.q[fivebar.idx_qa])) < res_rad + 6e-5  # within a count + noise


def test_compliant_closures_agree_with_the_rigid_plant_when_stiff(fivebar):
    d = fivebar.create_data()
    q0 = pc.inverse_geometry(fivebar, d, [0.01, 0.13])
    v0, _ = state_from_platform(fivebar, d, q0, [0.3, -0.2], [0.0, 0.0])
    taus = [np.array([0.2 * np.sin(3 * k), -0.15 * np.cos(2 * k)]) for k in range(100)]
    finals = {}
    for k in (None, 1e8):
        plant = Plant(fivebar, PlantConfig(closure_stiffness=k, closure_damping=0.0 if k is None else 2e3))
        plant.reset(q0, v0)
        for tau in taus:
            plant.step(tau)
        finals[k] = (plant.q.copy(), plant.max_residual)
    np.testing.assert_allclose(finals[1e8][0], finals[None][0], atol=2e-4)
    assert finals[1e8][1] < 1e-6  # deflection of a 1e8 N/m closure under ~1 N


def test_compliant_closures_deflect_by_load_over_stiffness_under_gravity():
    """Gough-Stewart held at rest against gravity by the torques of (6): the elastic closures
    carry the same static forces as the rigid ones and deflect by |lambda| / k."""
    robot = pc.load_robot("gough_stewart")
    d = robot.create_data()
    q0 = robot.q_ref
    zero = np.zeros(robot.model.nv)
    tau = inverse_dynamics(robot, d, q0, zero, zero)
    k = 1e6
    loads = {}
    for stiff in (None, k):
        cfg = PlantConfig(inertia_scale=1.0, friction_scale=1.0, closure_stiffness=stiff, closure_damping=0.0 if stiff is None else 2e4,
                          torque_limit=(1e4,) * 6)
        plant = Plant(robot, cfg)
        plant.reset(q0)
        for _ in range(100):
            plant.step(tau)
        loads[stiff] = plant.closure_forces()
        if stiff is not None:
            phi = pc.closure_residual(robot, d, plant.q)
    np.testing.assert_allclose(loads[k], loads[None], rtol=0.02, atol=0.5)
    np.testing.assert_allclose(np.abs(phi), np.abs(loads[k]) / k, rtol=0.05, atol=1e-7)


def test_plant_refuses_a_non_finite_or_open_initial_configuration(fivebar):
    """Plant(q0=...) and reset(q0): NaN -> InvalidInputError, an open q0 -> ClosureError naming
    the residual; an elastic plant may start deflected when told (closure_tol=None) and runs."""
    from parallel_ctc.errors import ClosureError

    bad = fivebar.q_ref.copy()
    bad[2] = np.nan
    with pytest.raises(InvalidInputError, match="plant initial configuration q0.*NaN"):
        Plant(fivebar, PlantConfig(), q0=bad)
    dv = np.zeros(fivebar.model.nv)
    dv[fivebar.idx_d] = 1e-3
    q_open = pin.integrate(fivebar.model, fivebar.q_ref, dv)
    with pytest.raises(ClosureError, match=r"plant initial configuration q0 is not closed: closure residual [0-9.e+-]+ m"):
        Plant(fivebar, PlantConfig(), q0=q_open)
    plant = Plant(fivebar, PlantConfig())
    for q0 in (bad, q_open):
        with pytest.raises((InvalidInputError, ClosureError), match="plant initial configuration q0"):
            plant.reset(q0)
    with pytest.raises(InvalidInputError, match="plant initial velocity v0"):
        plant.reset(fivebar.q_ref, np.full(fivebar.model.nv, np.inf))
    elastic = Plant(fivebar, PlantConfig(closure_stiffness=1e5, closure_damping=50.0))
    elastic.reset(q_open, closure_tol=None)
    r0 = float(np.max(np.abs(pc.closure_residual(fivebar, fivebar.create_data(), elastic.q))))
    for _ in range(20):
        elastic.step(np.zeros(2))
    assert np.all(np.isfinite(elastic.q)) and elastic.max_residual >= 0.5 * r0


# ------------------------------------------------------------------ units

def test_summary_units_follow_the_actuator_type():
    err = np.array([[0.0, 0.0], [0.002, -0.003], [0.001, 0.0]])
    pri = synthetic_result(2, [True, True], err).summary()
    assert pri["max_error"] == pytest.approx(0.003) and pri["max_error_unit"] == "m"
    assert pri["max_error_m"] == pytest.approx(0.003) and pri["max_error_rad"] is None
    assert pri["max_error_deg"] is None  # never degrees of metres
    assert pri["effort_unit"] == "N"
    rev = synthetic_result(2, [False, False], err).summary()
    assert rev["max_error_unit"] == "rad" and rev["max_error_m"] is None and rev["effort_unit"] == "N m"
    assert rev["max_error_deg"] == pytest.approx(math.degrees(0.003))
    mixed = synthetic_result(2, [False, True], err).summary()  # 2 mrad on the revolute joint, 3 mm on the prismatic one
    assert mixed["max_error_rad"] == pytest.approx(0.002) and mixed["max_error_m"] == pytest.approx(0.003)
    assert mixed["max_error_deg"] == pytest.approx(math.degrees(0.002))
    assert mixed["max_error_unit"] == "rad|m" and mixed["effort_unit"] == "N m|N"


def test_real_prismatic_robot_records_its_actuator_type():
    gs = pc.load_robot("gough_stewart")
    assert np.all(gs.actuated_is_prismatic)  # the 6-UPS: units m and N
