"""Planning, controllers, plant and the paper's experiment (issue: crossing Type-2 singularities)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc.control import ControllerConfig, Reference, make_controller
from parallel_ctc.dynamics import inverse_dynamics, state_from_platform
from parallel_ctc.errors import InvalidInputError, SingularityError
from parallel_ctc.experiments import DEMO_PLANT, paper_experiment
from parallel_ctc.planning import paper_trajectory, plan_crossing
from parallel_ctc.simulation import Plant, PlantConfig, simulate

Y_S = float(np.sqrt(0.09**2 - (0.09 - 0.059) ** 2))


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


@pytest.fixture(scope="module")
def paper(fivebar):
    plan = paper_trajectory(fivebar)
    js = plan.sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
    return plan, js


# ------------------------------------------------------------------------------ planner
def test_planner_boundary_conditions_and_c4(paper):
    plan, _ = paper
    tr = plan.trajectory
    for w in plan.waypoints:
        left = tr.evaluate(w.t - 1e-9, order=4)
        right = tr.evaluate(w.t + 1e-9, order=4)
        assert np.all(np.abs(left - right) <= 1e-4 * np.array([1, 1, 10, 1e3, 1e5])[:, None]), (w, left - right)
        np.testing.assert_allclose(tr.evaluate(w.t, 0)[0], w.x, atol=1e-12)
        # zero to round-off on the scale of each derivative (m/s^k; the snap of this plan reaches ~1e5 m/s^4)
        atol = 1e-9 * np.array([1.0, 1e2, 1e4, 1e6])[:, None]
        if w.kind == "rest":
            assert np.all(np.abs(tr.evaluate(w.t, 4)[1:]) <= atol), (w, tr.evaluate(w.t, 4)[1:])
        else:  # crossing: xdd, jerk, snap zero (w_p = m_R xdd and its two derivatives)
            assert np.all(np.abs(tr.evaluate(w.t, 4)[2:]) <= atol[1:]), (w, tr.evaluate(w.t, 4)[2:])
            assert abs(w.x[1] - Y_S) < 1e-9  # snapped onto the exact Type-2 point
    assert plan.crossing_times == [0.3, 0.5]
    # the path stays between Pf and P0 (no overshoot to the workspace boundary)
    X = tr.evaluate(np.linspace(0, 0.8, 2001), 0)[:, 0]
    assert X[:, 1].max() <= 0.15 + 1e-9 and X[:, 1].min() >= 0.02 - 1e-9
    assert np.max(np.abs(X[:, 0])) < 1e-12


def test_planner_criterion_and_derivatives_vanish_at_crossings(fivebar, paper):
    plan, js = paper
    scale = np.array([1.0, 1e2, 1e4]) * 0.51 * plan.info["peak_acceleration"]  # N, N/s, N/s^2
    for t in plan.crossing_times:
        phi = plan.criterion_at(t)
        assert np.all(np.abs(phi) < 1e-6 * scale), phi
    # the criterion along the plan is m_R ydd (t_s along y): nonzero away from the crossings
    i = np.argmin(np.abs(js.time - 0.25))
    assert abs(js.criterion[i]) > 1.0


def test_planned_actuated_trajectory_is_consistent(fivebar, paper):
    _, js = paper
    d = fivebar.create_data()
    for k in range(0, len(js.time), 37):
        q = pc.forward_geometry(fivebar, d, js.q_a[k], js.q[k])
        np.testing.assert_allclose(fivebar.platform_coordinates(q), js.x[k], atol=1e-10)
    # qd_a is the time derivative of q_a, qdd_a that of qd_a (central differences, 1 ms)
    dt = js.time[1] - js.time[0]
    np.testing.assert_allclose((js.q_a[2:] - js.q_a[:-2]) / (2 * dt), js.qd_a[1:-1], atol=2e-3 * np.abs(js.qd_a).max())
    np.testing.assert_allclose((js.qd_a[2:] - js.qd_a[:-2]) / (2 * dt), js.qdd_a[1:-1], atol=2e-2 * np.abs(js.qdd_a).max())
    # smooth and bounded through the singularity, and the assembly mode flips twice
    assert np.all(np.isfinite(js.qdd_a)) and np.abs(js.qdd_a).max() < 1e4
    assert [s for s in _rle(np.sign(js.delta))] == [-1, 1, -1]


def _rle(seq):
    out = []
    for s in seq:
        if s != 0 and (not out or out[-1] != s):
            out.append(int(s))
    return out


def test_planner_rejects_bad_waypoints(fivebar):
    with pytest.raises(InvalidInputError, match="starts and ends at rest"):
        plan_crossing(fivebar, [(0, [0, 0.15], "cross"), (1, [0, 0.02], "rest")])
    with pytest.raises(InvalidInputError, match="kind"):
        plan_crossing(fivebar, [(0, [0, 0.15], "rest"), (1, [0, 0.02], "stop")])
    with pytest.raises(InvalidInputError, match="increase"):
        plan_crossing(fivebar, [(0, [0, 0.15], "rest"), (0, [0, 0.02], "rest")])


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


# ------------------------------------------------------------------------------ controllers
def test_pd_sign_convention_gives_prescribed_error_decay(fivebar):
    """Nominal model, no saturation, initial error e0: e(t) follows e'' + kv e' + kp e = 0."""
    x0 = np.array([0.0, 0.13])
    plan = plan_crossing(fivebar, [(0.0, x0, "rest"), (0.5, x0, "rest")])
    js = plan.sample(np.arange(0, 0.5 + 1e-9, 1e-3))
    omega = 20.0
    cfg = ControllerConfig.critically_damped(2, omega)
    ctrl = make_controller("overconstraint_free", fivebar, Reference.from_joint_trajectory(js), cfg)
    plant = Plant(fivebar, PlantConfig(inertia_scale=1.0, friction_scale=1.0, torque_limit=(1e3, 1e3)))
    d = fivebar.create_data()
    e0 = np.array([0.01, -0.008])
    q_start = pc.forward_geometry(fivebar, d, js.q_a[0] + e0, js.q[0])
    js.q[0] = q_start
    ctrl.estimator.reset(q_start)
    plant.reset(q_start)
    ts, es = [], []
    for k in range(300):
        t = k * 1e-3
        qa, qda = plant.measure()
        es.append(qa - js.q_a[0])
        ts.append(t)
        plant.step(ctrl.step(t, qa, qda))
    ts, es = np.array(ts), np.array(es)
    expected = e0[None, :] * ((1 + omega * ts) * np.exp(-omega * ts))[:, None]
    assert np.max(np.abs(es - expected)) < 0.06 * np.max(np.abs(e0)), np.max(np.abs(es - expected))
    assert np.max(np.abs(es[-1])) < 0.02 * np.max(np.abs(e0))


@pytest.mark.parametrize("name", ["multi_model", "overconstraint_free", "overconstraint_eta"])
def test_no_nan_at_the_exact_singularity(fivebar, paper, name):
    plan, js = paper
    k = int(np.argmin(np.abs(js.time - 0.3)))
    ctrl = make_controller(name, fivebar, Reference.from_joint_trajectory(js), ControllerConfig.critically_damped(2, 40.0, eta=(-2.0, 2.0)))
    # the estimator one control period before, on the plan (its prediction starts from q, v and t)
    ctrl.estimator.reset(js.q[k - 1], js.v[k - 1])
    ctrl.estimator.t_last = float(js.time[k - 1])
    tau = ctrl.step(js.time[k], js.q_a[k], js.qd_a[k])
    assert np.all(np.isfinite(tau)) and np.max(np.abs(tau)) < 20
    assert ctrl.last["sigma"] == 1.0
    # the estimate crossed to the other branch by continuity
    assert abs(ctrl.last["delta"]) < 0.03


def test_ctc_is_undefined_at_the_exact_singularity_and_bad_input_raises(fivebar, paper):
    plan, js = paper
    ref = Reference.from_joint_trajectory(js)
    ctrl = make_controller("ctc", fivebar, ref, ControllerConfig.critically_damped(2, 40.0))
    d = fivebar.create_data()
    q_s = pc.inverse_geometry(fivebar, d, [0.0, Y_S])
    ctrl.estimator.reset(q_s)
    with pytest.raises(SingularityError):
        ctrl.step(0.3, q_s[fivebar.idx_qa], np.zeros(2))
    with pytest.raises(InvalidInputError, match="non-finite"):
        ctrl.step(0.0, [np.nan, 1.0], [0.0, 0.0])
    with pytest.raises(InvalidInputError, match="positive"):
        make_controller("ctc", fivebar, ref, ControllerConfig(kp=(-1.0, 1.0), kv=(1.0, 1.0)))
    with pytest.raises(InvalidInputError, match="unknown controller"):
        make_controller("pid", fivebar, ref, ControllerConfig.critically_damped(2))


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


def test_criterion_along_matches_the_sampled_plan(fivebar, paper):
    from parallel_ctc.dynamics import criterion_along

    _, js = paper
    sl = slice(280, 320, 3)
    crit = criterion_along(fivebar, fivebar.create_data(), js.q[sl], js.v[sl], js.a[sl])
    np.testing.assert_allclose(crit, js.criterion[sl], atol=1e-12)
    # with the point-mass platform the criterion is m_R ydd (t_s = (0, 1))
    np.testing.assert_allclose(crit, 0.51 * js.xdd[sl, 1], atol=1e-9)
    with pytest.raises(InvalidInputError, match="same number"):
        criterion_along(fivebar, fivebar.create_data(), js.q[:3], js.v[:2], js.a[:3])


def test_custom_sigma_function_is_used_and_checked(fivebar, paper):
    _, js = paper
    ref = Reference.from_joint_trajectory(js)
    hard = ControllerConfig.critically_damped(2, 40.0, sigma=lambda d, e, a: 1.0 if abs(d) < 2 * e else 0.0)
    ctrl = make_controller("multi_model", fivebar, ref, hard)
    assert ctrl.sigma(0.05) == 1.0 and ctrl.sigma(0.07) == 0.0
    bad = make_controller("multi_model", fivebar, ref, ControllerConfig.critically_damped(2, 40.0, sigma=lambda d, e, a: 2.0))
    with pytest.raises(InvalidInputError, match=r"\[0, 1\]"):
        bad.sigma(0.0)
    # CTC never switches, whatever the function
    assert make_controller("ctc", fivebar, ref, hard).sigma(0.0) == 0.0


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


def test_estimator_takes_the_closest_configuration_beyond_the_fold(fivebar):
    """Measured q_a just outside the image of the FGM at the Type-2 point (the fold) have no
    exact solution: the estimator returns the closest configuration, flags its residual, and
    refuses grossly inconsistent encoders with a clear error."""
    from parallel_ctc.control import PlatformEstimator
    from parallel_ctc.errors import ClosureError

    d = fivebar.create_data()
    q_s = pc.inverse_geometry(fivebar, d, [0.0, Y_S])
    n = np.array([1.0, -1.0]) / np.sqrt(2.0)  # null(J_inv^T): the direction the aligned links lock
    residuals = []
    for sign in (1.0, -1.0):
        est = PlatformEstimator(fivebar, q_s)
        q, v, kin = est.estimate(q_s[fivebar.idx_qa] + sign * 2e-4 * n, np.zeros(2), np.zeros(2))
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
        residuals.append(est.residual)
    assert max(residuals) > 1e-7  # one side of the fold has no exact solution
    assert min(residuals) == 0.0  # the other has (two close solutions)
    est = PlatformEstimator(fivebar, q_s, accept_residual=1e-5)
    with pytest.raises(ClosureError, match="inconsistent with the rigid closure model"):
        sign = 1.0 if residuals[0] > 0 else -1.0
        est.estimate(q_s[fivebar.idx_qa] + sign * 2e-3 * n, np.zeros(2), np.zeros(2))


def test_general_model_is_not_evaluated_where_sigma_is_one(fivebar, paper, monkeypatch):
    # the controller step runs on the robot's hot-path kernels: spy on the Python kernels' general model (17)
    fivebar = pc.load_robot("fivebar", backend="python")
    kernels = fivebar.kernels
    plan, js = paper
    k = int(np.argmin(np.abs(js.time - 0.3)))
    calls = []
    real = kernels.general_model

    def spy(*a, **kw):
        calls.append(1)
        return real(*a, **kw)

    monkeypatch.setattr(kernels, "general_model", spy)
    ctrl = make_controller("overconstraint_free", fivebar, Reference.from_joint_trajectory(js),
                           ControllerConfig.critically_damped(2, 40.0))
    ctrl.estimator.reset(js.q[k - 1], js.v[k - 1])
    ctrl.estimator.t_last = float(js.time[k - 1])
    ctrl.step(js.time[k], js.q_a[k], js.qd_a[k])
    assert ctrl.last["sigma"] == 1.0 and calls == []
    ctrl.estimator.reset(js.q[99], js.v[99])
    ctrl.estimator.t_last = float(js.time[99])
    ctrl.step(js.time[100], js.q_a[100], js.qd_a[100])  # far from the singularity
    assert ctrl.last["sigma"] == 0.0 and calls == [1]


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
