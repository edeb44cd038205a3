"""Platform estimator under quantised and noisy encoders.

Closed-loop runs over several crossings of the five-bar's Type-2 point: outside the singular
band the estimated assembly mode must be the plant's in every control period, and the
platform estimate error must stay within a few times what the encoder resolution implies.
"""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.control import ControllerConfig, PlatformEstimator, Reference, make_controller
from parallel_ctc.errors import InvalidInputError
from parallel_ctc.experiments import DEMO_PLANT, demo_config
from parallel_ctc.geometry import solve_closure
from parallel_ctc.kinematics import analyze
from parallel_ctc.planning import plan_crossing, reference_instance
from parallel_ctc.simulation import simulate

Y_S = float(np.sqrt(0.09**2 - (0.09 - 0.059) ** 2))

_spec = importlib.util.spec_from_file_location(
    "estimator_study", Path(__file__).resolve().parent.parent / "scripts" / "estimator_study.py")
_estimator_study = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_estimator_study)


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


def multi_crossing(robot, cycles, period=10.0 / 12):
    """P0 -> Pf -> P0 ``cycles`` times, ``period`` s each, two crossings per cycle (as scripts/estimator_study.py)."""
    spec = reference_instance()["trajectory"]
    P0, Ps, Pf = (np.asarray(spec[k], dtype=float) for k in ("P0", "Ps", "Pf"))
    T = period
    wps = [(0.0, P0, "rest")]
    for c in range(cycles):
        t0 = c * T
        wps += [(t0 + 0.25 * T, P0, "rest"), (t0 + 0.375 * T, Ps, "cross"), (t0 + 0.5 * T, Pf, "rest"),
                (t0 + 0.625 * T, Ps, "cross"), (t0 + 0.75 * T, P0, "rest")]
    wps.append((cycles * T, P0, "rest"))
    plan = plan_crossing(robot, wps, criterion="acceleration")
    return plan, plan.sample(np.arange(0.0, cycles * T + 1e-9, 1e-3))


@pytest.fixture(scope="module")
def three_cycles(fivebar):
    return multi_crossing(fivebar, 3)


# the earlier predictor (Newton from q_k (+) (q_k (-) q_{k-1})): the tests must catch it. One
# implementation, shared with the study script that prints the before/after table.
FiniteDifferenceEstimator = _estimator_study.FiniteDifferenceEstimator


def closed_loop(robot, js, bits, noise, seed, controller="overconstraint_free", estimator=None):
    plant = replace(DEMO_PLANT, encoder_resolution=2 * np.pi / 2**bits, encoder_noise=noise, seed=seed)
    ctrl = make_controller(controller, robot, Reference.from_joint_trajectory(js), demo_config(robot), q0=js.q[0])
    if estimator is not None:
        ctrl.estimator = estimator(robot, js.q[0], eps=ctrl.eps, alpha=ctrl.alpha, attenuate=ctrl.uses_simplified)
    return simulate(robot, ctrl, js, config=plant)


def resolution_bound(robot, res, quantum):
    """Per period outside the band: quantum x ||J_inv^-1(q_true)||_2 (m), the error a one-quantum
    error of every encoder produces through the linearised FGM; NaN inside the band."""
    d = robot.create_data()
    band = res.summary()["estimator_band"]
    out = np.full(len(res.time), np.nan)
    for k in np.flatnonzero(np.abs(res.delta) >= band):
        out[k] = quantum * np.linalg.norm(np.linalg.inv(analyze(robot, d, res.q[k]).J_inv), 2)
    return out


@pytest.mark.slow  # three_cycles: a 15 s plan
@pytest.mark.parametrize("bits, noise, seed", [(12, 5e-5, 1), (16, 2e-5, 1), (16, 5e-5, 2), (20, 5e-5, 3)])
def test_estimated_mode_is_the_plants_outside_the_band_over_six_crossings(fivebar, three_cycles, bits, noise, seed):
    plan, js = three_cycles
    res = closed_loop(fivebar, js, bits, noise, seed)
    s = res.summary()
    assert res.failure is None
    assert s["estimator_mode_mismatch_steps"] == 0
    assert s["plant_crossed"] and s["crossed"]
    assert len(s["assembly_modes"]) == 7  # 6 crossings
    # the summary's figures are what the log says (independent recomputation)
    err = np.linalg.norm(res.platform_estimated - res.platform, axis=1)
    assert s["max_estimate_error"] == pytest.approx(err.max())
    outside = np.abs(res.delta) >= s["estimator_band"]
    assert np.all(res.assembly_mode[outside] == res.assembly_mode_estimated[outside])
    # error within a few encoder quanta (resolution + 3 sigma of noise) through J_inv^-1
    bound = resolution_bound(fivebar, res, 2 * np.pi / 2**bits + 3 * noise)
    ratio = np.nanmax(err[outside] / bound[outside])
    assert ratio < 3.0, ratio
    # in the band the two branches are closer than the encoders resolve: larger, still bounded
    # (sqrt(quantum / c) with c ~ 60 rad/m^2 at the fold: 5 mm at 12 bits; observed 0.2-2.3 mm)
    assert err.max() < 5e-3


@pytest.mark.slow  # three_cycles: a 15 s plan
def test_the_finite_difference_predictor_loses_the_branch_and_the_summary_says_so(fivebar, three_cycles):
    """The same closed loop with the estimator as it was before: it follows the wrong branch out of
    the band, and the summary no longer reports a crossing although the plant crossed."""
    plan, js = three_cycles
    res = closed_loop(fivebar, js, 12, 5e-5, 1, estimator=FiniteDifferenceEstimator)
    s = res.summary()
    assert s["estimator_mode_mismatch_steps"] > 0
    assert s["max_estimate_error"] > 0.02  # the wrong assembly mode is centimetres away
    assert s["plant_crossed"] and not s["crossed"]


@pytest.mark.slow  # three_cycles: a 15 s plan
def test_summary_counts_mismatches_outside_the_band_only(fivebar, three_cycles):
    plan, js = three_cycles
    res = closed_loop(fivebar, js, 20, 0.0, 0)
    s = res.summary()
    assert s["estimator_mode_mismatch_steps"] == 0 and s["crossed"]
    band = s["estimator_band"]
    assert band == pytest.approx(fivebar.alpha * fivebar.eps)
    inside = np.flatnonzero(np.abs(res.delta) < band)
    outside = np.flatnonzero(np.abs(res.delta) >= band)
    res.assembly_mode_estimated[inside[:5]] *= -1
    assert res.summary()["estimator_mode_mismatch_steps"] == 0
    res.assembly_mode_estimated[outside[[10, 500, 900]]] *= -1
    s = res.summary()
    assert s["estimator_mode_mismatch_steps"] == 3
    assert s["plant_crossed"] and not s["crossed"] and not s["returned"]


@pytest.mark.slow  # three_cycles: a 15 s plan
def test_open_loop_dead_reckoning_through_the_band_with_coarse_encoders(fivebar, three_cycles):
    """Fed the planned q_a quantised at 12 bits and velocities from their differences, the
    estimator keeps the planned side in every period outside the band, including the
    periods right after each crossing."""
    plan, js = three_cycles
    quantum = 2 * np.pi / 2**12
    est = PlatformEstimator(fivebar, js.q[0])
    band = fivebar.alpha * fivebar.eps
    prev = js.q_a[0]
    modes = []
    for k, t in enumerate(js.time):
        qa = np.round(js.q_a[k] / quantum) * quantum
        qd = (qa - prev) / 1e-3 if k else np.zeros(2)
        prev = qa
        q, v, kin = est.estimate(qa, qd, js.xd[k], t)
        modes.append(kin.assembly_mode)
    modes = np.array(modes)
    outside = np.abs(js.delta) >= band
    np.testing.assert_array_equal(modes[outside], np.sign(js.delta[outside]))


def test_newton_keeps_the_side_of_its_guess_near_the_fold(fivebar):
    """The branch choice rests on this: at fixed q_a near the fold, the FGM by Newton from a guess
    whose passive joints agree with its platform position converges to the solution on the
    guess's side of the Type-2 point (here two solutions 2 mm apart). With the passive joints of
    the other branch it need not: the estimator moves them with the platform (first order)."""
    d = fivebar.create_data()
    ys = 0.0844929
    q_plus = pc.inverse_geometry(fivebar, d, [0.0, ys + 1e-3])
    q_minus = pc.inverse_geometry(fivebar, d, [0.0, ys - 1e-3])
    np.testing.assert_allclose(q_plus[fivebar.idx_qa], q_minus[fivebar.idx_qa], atol=2e-6)  # the fold
    mode = {+1: analyze(fivebar, d, q_plus).assembly_mode, -1: analyze(fivebar, d, q_minus).assembly_mode}
    assert mode[+1] == -mode[-1]
    for off in (+2e-4, -2e-4, +5e-4, -5e-4, +3e-3, -3e-3):
        expect = int(np.sign(off))
        guess = pc.inverse_geometry(fivebar, d, [0.0, ys + off], q_plus if off > 0 else q_minus)
        guess[fivebar.idx_qa] = q_plus[fivebar.idx_qa]
        q = solve_closure(fivebar, d, guess, "passive_platform", tol=1e-12)
        assert np.sign(q[fivebar.idx_qx][1] - ys) == expect, off
        assert analyze(fivebar, d, q).assembly_mode == mode[expect]
    # the trap the estimator avoids: platform beyond the fold, passive joints of the near branch
    guess = q_plus.copy()
    guess[fivebar.idx_qx] = [0.0, ys - 5e-4]
    q = solve_closure(fivebar, d, guess, "passive_platform", tol=1e-12)
    assert analyze(fivebar, d, q).assembly_mode == mode[+1]


def test_estimator_rejects_bad_time_and_reset_state(fivebar):
    q0 = fivebar.q_ref
    est = PlatformEstimator(fivebar, q0)
    with pytest.raises(InvalidInputError, match="time t must be finite, got nan"):
        est.estimate(q0[fivebar.idx_qa], np.zeros(2), np.zeros(2), float("nan"))
    with pytest.raises(InvalidInputError, match=r"v0 6, got shapes \(6,\) and \(2,\)"):
        est.reset(q0, np.zeros(2))
    with pytest.raises(InvalidInputError, match="q0 and v0 must be finite"):
        est.reset(np.full(fivebar.model.nq, np.inf))
    with pytest.raises(InvalidInputError, match=r"bias_time = -1.0: expected a finite time > 0 s"):
        PlatformEstimator(fivebar, q0, bias_time=-1.0)


@pytest.mark.slow  # three_cycles: a 15 s plan
def test_prediction_uses_the_measured_velocity_not_estimate_differences(fivebar, three_cycles):
    """Far from the singularity the next Newton guess is q (+) dt v with v from the measured qd_a:
    after one step at a known velocity, the tracked velocity is exactly J_inv^-1 qd_a."""
    plan, js = three_cycles
    far = np.abs(js.delta) > 3 * fivebar.alpha * fivebar.eps
    k = int(np.argmax(np.where(far, np.abs(js.xd[:, 1]), 0.0)))  # fastest period far from the singularity
    assert abs(js.xd[k, 1]) > 0.3
    est = PlatformEstimator(fivebar, js.q[k])
    q, v, kin = est.estimate(js.q_a[k], js.qd_a[k], js.xd[k], js.time[k])
    np.testing.assert_allclose(v[fivebar.idx_x], np.linalg.solve(kin.J_inv, js.qd_a[k]), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(est.v_track, v, atol=1e-12)
    np.testing.assert_allclose(v, js.v[k], rtol=1e-6, atol=1e-8)


@pytest.fixture(scope="module")
def six_cycles(fivebar):
    return multi_crossing(fivebar, 6)


@pytest.mark.slow
@pytest.mark.parametrize("bits, noise", [(12, 2e-5), (14, 5e-5)])
def test_long_run_twelve_crossings(fivebar, six_cycles, bits, noise):
    plan, js = six_cycles
    res = closed_loop(fivebar, js, bits, noise, 7)
    s = res.summary()
    assert res.failure is None and s["crossed"] and len(s["assembly_modes"]) == 13
    assert s["estimator_mode_mismatch_steps"] == 0


@pytest.mark.slow  # three_cycles: a 15 s plan
def test_controller_config_unchanged_api(fivebar, three_cycles):
    """Controller.step passes its time to the estimator (dt from consecutive calls)."""
    plan, js = three_cycles
    ctrl = make_controller("multi_model", fivebar, Reference.from_joint_trajectory(js),
                           ControllerConfig.critically_damped(2, 40.0), q0=js.q[0])
    ctrl.step(js.time[0], js.q_a[0], js.qd_a[0])
    ctrl.step(js.time[3], js.q_a[3], js.qd_a[3])
    assert ctrl.estimator.t_last == js.time[3]


@pytest.mark.parametrize("name", pc.builtin_robots())
def test_estimator_follows_a_smooth_motion_on_every_robot(name):
    """Generic code path (planar, prismatic, free-flyer platforms): fed exact encoders along a
    straight platform motion away from singularities, the estimate is the true pose and velocity."""
    from parallel_ctc.dynamics import state_from_platform

    robot = pc.load_robot(name)
    d = robot.create_data()
    x0 = robot.platform_coordinates(robot.q_ref)
    ts = np.arange(0.0, 0.03, 1e-3)
    xd = np.linspace(0.5, 1.0, robot.n) * 0.2  # m/s or rad/s
    X = x0[None] + ts[:, None] * xd[None]
    Q = pc.continuation(robot, d, X, robot.q_ref, kind="igm")
    est = PlatformEstimator(robot, Q[0])
    for k, t in enumerate(ts):
        v_true, _ = state_from_platform(robot, d, Q[k], xd, np.zeros(robot.n))
        q, v, kin = est.estimate(Q[k][robot.idx_qa], v_true[robot.idx_a], xd, t)
        np.testing.assert_allclose(robot.platform_coordinates(q), X[k], atol=1e-8)
        np.testing.assert_allclose(v, v_true, atol=1e-6)
    assert est.t_last == ts[-1]


def _elastic_run(robot, k, name="overconstraint_free", eta=(0.0, 0.0), band_scale=None):
    from parallel_ctc.experiments import PAPER_TARGETS
    from parallel_ctc.planning import paper_trajectory

    m_R = float(reference_instance()["identified_model"]["m_R"]["value"])
    plant = replace(DEMO_PLANT, closure_stiffness=k, closure_damping=2 * 0.5 * float(np.sqrt(k * m_R)))
    plan = paper_trajectory(robot, duration=0.8)
    js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, 1e-3))
    ctrl = make_controller(name, robot, Reference.from_joint_trajectory(js), demo_config(robot, eta=eta), q0=js.q[0])
    if band_scale is not None:
        ctrl.estimator.band_scale = band_scale
    res = simulate(robot, ctrl, js, config=plant, targets=PAPER_TARGETS(0.8))
    return res, res.summary(res.meta["targets"])


@pytest.mark.parametrize("k", [3e5, 1e5])
def test_elastic_closure_plant_keeps_the_branch(fivebar, k):
    """Elastic closures (k N/m, damping ratio 0.5, as ``parallel-ctc study overconstraint
    --stiffnesses``), paper trajectory 0.8 s, (27): the encoders are not on the rigid closure
    model; the rigid FGM of the measured q_a stays |delta| ~ 0.08-0.10 from the fold while the
    plant crosses it, so the encoders never show the crossing. With band_scale = 1 (the
    controller's band) the estimate stayed on the starting branch (477 periods at 3e5 N/m, 180
    at 1e5); the estimator's wider band (default 3) dead-reckons through: 0 mismatched periods."""
    _, s = _elastic_run(fivebar, k)
    assert s["plant_crossed"] and s["assembly_modes"] == [-1, 1, -1], s
    assert s["estimator_mode_mismatch_steps"] == 0 and s["crossed"] and s["returned"], s
    assert s["max_estimate_error_outside_band"] < 0.01, s  # m; the other branch is ~0.14 m away
    # On the former planner's path (degree-9 segments, 0.2 s dwell) the same run with the
    # controller's band (band_scale = 1) lost the branch (477 / 180 mismatched periods). On the
    # spline planner's path it keeps it too (0 measured, with or without the dwell), so the
    # path no longer tells the two bands apart and that contrast is not asserted here any more.


def _beyond_the_fold(robot, h):
    """(q_s, t_s, q_a): the five-bar's exact Type-2 configuration q_s at (0, y_s) m, its t_s (2,),
    and the actuated positions q_a(q_s) + h w (rad), w the unit normal of the FGM's image at the
    fold (w = B^T u, u^T A = 0, eq. 3: every qd_a = J_inv xd is orthogonal to it), on the side the
    reachable set does not cover (checked by the callers)."""
    from parallel_ctc.geometry import inverse_geometry

    d = robot.create_data()
    y_s = np.sqrt(0.09**2 - 0.031**2)  # distal links aligned (docs/experiments.md)
    q_s = inverse_geometry(robot, d, [0.0, y_s], guess=robot.q_ref)
    rep = analyze(robot, d, q_s)
    assert rep.singularity == "type2" and abs(rep.delta) < 1e-9, rep.singularity
    u = np.linalg.svd(rep.A)[0][:, -1]
    w = rep.B.T @ u
    w /= np.linalg.norm(w)
    if w[0] < 0:  # the side beyond the fold for this robot (the other closes, see the test)
        w = -w
    return q_s, rep.t_s, q_s[robot.idx_qa] + h * w


@pytest.mark.parametrize("backend", ["python", "native"])
def test_measured_q_a_beyond_the_fold_least_squares_and_the_tracked_side(backend):
    """One 16-bit encoder count (2 pi / 2^16 rad) beyond the fold at the five-bar's Type-2 point:
    no closed configuration exists for the measured q_a, the estimator falls back to the
    least-squares closure (residual > 0, below accept_residual), its estimate reaches the same
    optimum as scipy's least_squares on Phi over the passive and platform coordinates, and the
    assembly mode it reports is the tracked pose's side, not the rounding sign of delta at the fold
    (the same q_a from either side gives either mode). Past accept_residual: a ClosureError."""
    from scipy.optimize import least_squares

    from parallel_ctc.errors import ClosureError
    from parallel_ctc.geometry import closure_residual, inverse_geometry, least_squares_closure

    try:
        robot = pc.load_robot("fivebar", backend=backend)
        robot.kernels  # noqa: B018 - the native backend may not be built (conftest says why)
    except InvalidInputError as exc:
        pytest.skip(str(exc))
    d = robot.create_data()
    count = 2 * np.pi / 2**16
    q_s, t_s, q_a = _beyond_the_fold(robot, count)
    free = np.setdiff1d(np.arange(robot.model.nq), robot.idx_qa)

    def phi(z, qa):
        q = q_s.copy()
        q[robot.idx_qa], q[free] = qa, z
        return closure_residual(robot, d, q)

    opt = least_squares(phi, q_s[free], args=(q_a,), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    best = float(opt.fun @ opt.fun)
    assert best > 1e-14, "q_a closes: not beyond the fold"
    # the mirror point inside the reachable set closes exactly (the fold is between them)
    inside = least_squares(phi, q_s[free], args=(2 * q_s[robot.idx_qa] - q_a,), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert float(inside.fun @ inside.fun) < 1e-24
    # no closed configuration from any start on either side of the fold either
    for off in (-5e-3, 0.0, 5e-3):
        g = q_s.copy()
        g[robot.idx_qa] = q_a
        g[robot.idx_qx] += off * t_s
        _, r = least_squares_closure(robot, d, g)
        assert r > 0.5 * np.max(np.abs(opt.fun)), off

    modes = {}
    for side in (1, -1):  # the tracked pose: a closed configuration 2 mm along +-t_s from the fold
        q0 = inverse_geometry(robot, d, robot.platform_coordinates(q_s) + side * 2e-3 * t_s, guess=q_s)
        mode0 = analyze(robot, d, q0).assembly_mode
        est = PlatformEstimator(robot, q0)
        q, _, kin = est.estimate(q_a, np.zeros(robot.n), np.zeros(robot.n))
        assert 0.0 < est.residual < est.accept_residual
        np.testing.assert_array_equal(q[robot.idx_qa], q_a)  # the measurement is kept, the rest is fitted
        ph = closure_residual(robot, d, q)
        assert float(ph @ ph) == pytest.approx(best, rel=1e-6)  # the least-squares optimum, ...
        assert est.residual == pytest.approx(float(np.max(np.abs(ph))), rel=1e-12)  # ... reported in max-norm
        assert abs(kin.delta) < 1e-6  # the closest configuration is at the fold
        track = analyze(robot, d, est.q_track, closure_tol=None).assembly_mode
        assert est.assembly_mode == track == mode0 != 0
        modes[side] = (est.assembly_mode, q)
    assert modes[1][0] == -modes[-1][0]  # same q_a, same fold point: the mode is the tracked side's
    np.testing.assert_allclose(robot.platform_coordinates(modes[1][1]), robot.platform_coordinates(modes[-1][1]),
                               atol=1e-6)

    # further beyond the fold the residual grows (linearly, ~6e-2 m per rad); past accept_residual
    # (1e-3 m) the measurement is refused with the reason and the accepted value
    _, _, far = _beyond_the_fold(robot, 0.02)
    est = PlatformEstimator(robot, q_s)
    with pytest.raises(ClosureError, match=r"m from any closed configuration .*accepted: 1\.0e-03 m.*"
                                           r"inconsistent with the rigid closure model"):
        est.estimate(far, np.zeros(robot.n), np.zeros(robot.n))
    assert est.residual > est.accept_residual


def test_band_scale_is_checked(fivebar):
    for bad in (0.5, float("nan"), "wide", float("inf")):
        with pytest.raises(InvalidInputError, match=r"band_scale = .*factor >= 1"):
            PlatformEstimator(fivebar, fivebar.q_ref, band_scale=bad)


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
