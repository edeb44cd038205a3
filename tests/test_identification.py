"""Dynamic identification (issue 21): the closed-loop regressor, base parameters, estimation, the writer."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc import dynamics as dy
from parallel_ctc.errors import InvalidInputError, SingularityError
from parallel_ctc.identification import (FilterConfig, base_parameters, closed_loop_regressor, estimate, filter_log,
                                         identified_model, observations, parameter_set, random_states, write_identified)
from parallel_ctc.identification.regressor import INERTIAL_NAMES

from conftest import get_robot, random_closed_configs

ROBOTS = ["fivebar", "3rrr", "delta", "gough_stewart"]


def _with_random_friction(robot, rng):
    m = pin.Model(robot.model)
    m.friction = rng.uniform(0.05, 0.5, m.nv)
    m.damping = rng.uniform(0.0, 0.2, m.nv)
    fr, dm = m.friction.copy(), m.damping.copy()
    fr[robot.idx_x] = dm[robot.idx_x] = 0.0  # platform coordinates are no joints of the real robot
    m.friction, m.damping = fr, dm
    return robot.with_model(m)


def _state(robot, data, q, rng):
    return dy.state_from_platform(robot, data, q, 0.5 * rng.standard_normal(robot.n), rng.standard_normal(robot.n))


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("bodies,passive", [("massive", False), ("all", True)])
def test_regressor_times_parameters_is_the_inverse_dynamics(name, bodies, passive):
    rng = np.random.default_rng(5)
    robot = _with_random_friction(get_robot(name), rng)
    data = robot.create_data()
    params = parameter_set(robot, bodies=bodies, passive_friction=passive)
    assert params.size == 10 * len(params.bodies) + 2 * len(params.friction_dofs)
    for q in random_closed_configs(robot, 3, seed=11):
        v, a = _state(robot, data, q, rng)
        Y, known = closed_loop_regressor(robot, data, q, v, a, params)
        tau = pc.inverse_dynamics(robot, data, q, v, a)
        assert Y.shape == (robot.n, params.size)
        np.testing.assert_allclose(Y @ params.nominal + known, tau, rtol=0, atol=1e-10 * (1 + np.abs(tau).max()))
        if bodies == "all" and passive:
            assert not np.any(known)  # every body and every friction coefficient is a column


@pytest.mark.parametrize("name", ["fivebar", "3rrr"])
def test_regressor_round_trip_through_pinocchio_constrained_dynamics(name):
    """Torques -> pin.constraintDynamics (closures as rigid constraints) -> accelerations -> Y pi = torques."""
    rng = np.random.default_rng(2)
    robot = get_robot(name)
    model = pin.Model(robot.model)
    model.armature = np.where(np.diag(pin.crba(model, model.createData(), robot.q_ref)) < 1e-12, 1e-7, 0.0)
    model.friction = np.zeros(model.nv)  # constraintDynamics knows no joint friction
    robot = robot.with_model(model)
    data = robot.create_data()
    params = parameter_set(robot, bodies="all")
    cms, cds = dy.pinocchio_constraints(robot, model)
    pdata = model.createData()
    pin.initConstraintDynamics(model, pdata, cms, cds)
    prox = pin.ProximalSettings(1e-14, 1e-12, 50)
    for q in random_closed_configs(robot, 2, seed=3):
        v, _ = _state(robot, data, q, rng)
        tau = rng.uniform(-1, 1, robot.n)
        f = np.zeros(model.nv)
        f[robot.idx_a] = tau
        a = pin.constraintDynamics(model, pdata, q, v, f, cms, cds, prox)
        # the armature of the massless joints (Pinocchio needs a positive-definite tree) is part of the tree forces
        Y, known = closed_loop_regressor(robot, data, q, v, a, params)
        S = pc.identification.actuation_map(robot, pc.analyze(robot, data, q))
        np.testing.assert_allclose(Y @ params.nominal + known + S @ (model.armature * a), tau, atol=1e-7)


def test_regressor_is_undefined_at_a_type2_singularity():
    robot = get_robot("fivebar")
    data = robot.create_data()
    q = pc.inverse_geometry(robot, data, [0.0, (0.09 ** 2 - 0.031 ** 2) ** 0.5])
    v = np.zeros(robot.model.nv)
    with pytest.raises(SingularityError, match="undefined at a type2"):
        closed_loop_regressor(robot, data, q, v, v, parameter_set(robot))


def test_parameter_names_follow_pinocchio_order_and_the_links():
    robot = get_robot("fivebar")
    params = parameter_set(robot, friction=("coulomb",))
    assert [p.split(":")[0] for p in params.names[:10]] == list(INERTIAL_NAMES)
    assert params.names[9] == "zz:proximal_1"
    assert params.nominal[params.index("zz:proximal_1")] == pytest.approx(0.0137)
    assert params.nominal[params.index("m:platform")] == pytest.approx(0.51)
    assert params.nominal[params.index("fs:q2")] == pytest.approx(0.37)
    assert params.units[params.index("fs:q1")] == "N m"
    with pytest.raises(InvalidInputError, match="unknown friction law 'dry'"):
        parameter_set(robot, friction=("dry",))
    with pytest.raises(InvalidInputError, match="unknown bodies.*proximal_1"):
        parameter_set(robot, bodies=["elbow"])


def test_fivebar_with_massless_distal_links_reduces_to_the_papers_set():
    """(28): tau = diag(zz1R, zz2R) qdd + fs sign(qd) + m_R J_inv^-T xdd."""
    robot = get_robot("fivebar")
    base = base_parameters(robot, parameter_set(robot, friction=("coulomb",)))
    assert base.names == ("zz:proximal_1", "zz:proximal_2", "m:platform", "fs:q1", "fs:q2")
    assert base.rank == 5
    assert "m:proximal_1" in base.unidentifiable and "mx:proximal_2" in base.unidentifiable


def test_fivebar_distal_mass_regroups_with_the_squared_proximal_length():
    """Every body identified: the distal mass at the elbow joins zz of the proximal link with l^2 = 0.0081 m^2."""
    robot = get_robot("fivebar")
    base = base_parameters(robot, parameter_set(robot, bodies="all", friction=()))
    assert base.names[0].startswith("zz:proximal_1 + ")
    k = base.K[0, base.params.index("m:distal_1")]
    assert k == pytest.approx(0.09 ** 2, rel=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_base_parameters_reproduce_the_torques_at_new_states(name):
    robot = get_robot(name)
    data = robot.create_data()
    params = parameter_set(robot, bodies="all")
    base = base_parameters(robot, params, seed=1)
    rng = np.random.default_rng(9)
    pi = params.nominal + rng.normal(0.0, 0.1, params.size) * (np.abs(params.nominal) + 1e-3)
    beta = base.from_standard(pi)
    np.testing.assert_allclose(base.from_standard(base.to_standard(beta)), beta, rtol=1e-12, atol=1e-14)
    for q, v, a in random_states(robot, data, 3, seed=42):
        Y, _ = closed_loop_regressor(robot, data, q, v, a, params)
        np.testing.assert_allclose(base.columns(Y) @ beta, Y @ pi, atol=1e-8 * (1 + np.abs(Y @ pi).max()))
    # the rank does not depend on the sample: another seed finds the same count
    assert base_parameters(robot, params, seed=7).rank == base.rank


def test_filter_differentiates_a_sinusoid():
    t = np.arange(0.0, 4.0, 1e-3)
    q = np.column_stack([0.3 * np.sin(2 * np.pi * t), 0.1 * np.cos(3 * t)])
    cfg = FilterConfig(cutoff=20.0, torque_lag=0.0)
    tk, qf, qd, qdd, tau, sgn, slow = filter_log(t, q, q.copy(), cfg)
    assert np.all(np.diff(tk) == pytest.approx(0.02))  # decimation 1000 / (2.5 x 20) = 20
    w = 2 * np.pi
    np.testing.assert_allclose(qd[:, 0], 0.3 * w * np.cos(w * tk), atol=2e-3)
    np.testing.assert_allclose(qdd[:, 0], -0.3 * w ** 2 * np.sin(w * tk), atol=5e-2)
    np.testing.assert_allclose(tau, qf, atol=1e-12)  # the torques go through the same filter
    with pytest.raises(InvalidInputError, match="not below 0.4 x the sampling rate"):
        filter_log(t, q, q, FilterConfig(cutoff=450.0))
    with pytest.raises(InvalidInputError, match="not uniformly sampled"):
        filter_log(np.r_[t[:10], t[10:] + 0.5], q, q, cfg)


def _synthetic_log(robot, plan, duration, pi_model):
    """(t, q_a, tau) of the exact model ``pi_model`` along ``plan`` at 1 kHz (no simulation, no noise)."""
    rt = robot.with_model(pi_model)
    data = rt.create_data()
    t = np.arange(0.0, duration + 1e-9, 1e-3)
    js = plan.sample(t)
    tau = np.array([pc.inverse_dynamics(rt, data, q, v, a) for q, v, a in zip(js.q, js.v, js.a)])
    return t, js.q_a, tau


@pytest.fixture(scope="module")
def fivebar_excitation():
    robot = get_robot("fivebar")
    return robot, pc.identification.plan_excitation(robot, duration=4.0, period=1.0, max_evaluations=40,
                                                    friction=("coulomb",))


def test_estimation_recovers_the_parameters_of_an_exact_model(fivebar_excitation):
    robot, ex = fivebar_excitation
    params = ex.base.params
    true = params.nominal * np.r_[np.full(params.size - 2, 1.2), 0.8, 1.1]
    model = identified_model(robot, params, true)
    t, qa, tau = _synthetic_log(robot, ex.plan, 4.0, model)
    obs = observations(robot, t, qa, tau, params, config=FilterConfig(torque_lag=0.0))
    est = estimate(ex.base, obs)
    np.testing.assert_allclose(est.beta, ex.base.from_standard(true), rtol=3e-3)
    assert est.n_samples + est.excluded_singular == est.n_total
    assert len(obs.y) + est.excluded_slow == robot.n * est.n_samples  # equations of slow joints left out
    assert est.excluded_slow > 0  # the start and end at rest, the reversals
    assert np.all(est.rel_std < 1.0)


def test_a_log_that_does_not_excite_names_the_parameters(fivebar_excitation):
    robot, ex = fivebar_excitation
    t = np.arange(0.0, 2.0, 1e-3)
    # only q1 moves: the columns of zz2 and fs2 (qdd2 = 0, sign(qd2) = 0) vanish
    qa = np.tile(robot.actuated(robot.q_ref), (len(t), 1)) + 1e-3 * np.sin(2 * np.pi * t)[:, None] * [1, 0]
    tau = np.ones_like(qa)
    obs = observations(robot, t, qa, tau, ex.base.params, config=FilterConfig(min_speed=0.0))
    with pytest.raises(InvalidInputError, match="does not excite 2 base parameter.*zz:proximal_2, fs:q2") as info:
        estimate(ex.base, obs)
    assert "plan_excitation" in str(info.value)


def test_too_few_samples_is_refused(fivebar_excitation):
    robot, ex = fivebar_excitation
    t = np.arange(0.0, 0.1, 1e-3)
    qa = np.tile(robot.actuated(robot.q_ref), (len(t), 1))
    with pytest.raises(InvalidInputError, match=r"too short: 100 samples .* leave 0 after the filter's edges"):
        observations(robot, t, qa, np.zeros_like(qa), ex.base.params)
    t = np.arange(0.0, 2.0, 1e-3)
    qa = np.tile(robot.actuated(robot.q_ref), (len(t), 1))
    obs = observations(robot, t, qa, np.zeros_like(qa), ex.base.params, config=FilterConfig(min_speed=0.0))
    obs.t, obs.mask, obs.tau = obs.t[:2], obs.mask[:2], obs.tau[:2]  # two samples: four equations
    obs.W, obs.y = obs.W[:4], obs.y[:4]
    with pytest.raises(InvalidInputError, match=r"2 usable samples \(4 equations.* for 5 base parameters"):
        estimate(ex.base, obs)


def test_excitation_reports_the_condition_number_of_its_trajectory(fivebar_excitation):
    robot, ex = fivebar_excitation
    assert ex.initial_feasible and ex.condition_number <= ex.initial_condition_number
    assert ex.margins["min_abs_delta"] >= robot.alpha * robot.eps
    assert ex.margins["min_beta"] >= 0.15
    # recomputed from the plan: the same figure on the same samples
    cost_ts = np.linspace(0.0, 2.0, 62)[1:-1]
    js = ex.plan.sample(cost_ts)
    data = robot.create_data()
    W = np.vstack([closed_loop_regressor(robot, data, q, v, a, ex.base.params)[0] for q, v, a in zip(js.q, js.v, js.a)])
    assert pc.identification.normalized_condition(ex.base.columns(W)) == pytest.approx(ex.condition_number, rel=1e-6)
    assert np.min(np.abs(js.delta)) >= robot.alpha * robot.eps


@pytest.mark.parametrize("name", ROBOTS)
def test_identified_model_files_load_and_reproduce_the_identified_dynamics(name, tmp_path):
    robot = get_robot(name)
    params = parameter_set(robot)
    rng = np.random.default_rng(4)
    pi = params.nominal.copy()
    for b in range(len(params.bodies)):
        pi[10 * b:10 * b + 10] *= rng.uniform(0.7, 1.3)  # a uniform scale keeps a body physical
    pi[10 * len(params.bodies):] = rng.uniform(0.0, 0.4, params.size - 10 * len(params.bodies))
    urdf, yaml = write_identified(robot, params, pi, tmp_path)
    assert urdf.name == f"{name}_identified.urdf" and yaml.name == f"{name}_identified.yaml"
    loaded = pc.load_robot(yaml)
    assert loaded.name == f"{name}_identified"
    expected = robot.with_model(identified_model(robot, params, pi))
    d1, d2 = expected.create_data(), loaded.create_data()
    for q in random_closed_configs(robot, 2, seed=8):
        v, a = _state(robot, d1, q, rng)
        t1 = pc.inverse_dynamics(expected, d1, q, v, a)
        np.testing.assert_allclose(pc.inverse_dynamics(loaded, d2, q, v, a), t1, rtol=1e-9, atol=1e-11)


def test_idle_keep_is_refused_and_idle_lock_identifies():
    """A rod spinning between two ball joints: locked (the default) the regressor is (6); kept, refused."""
    from test_idle_keep import load

    locked = load("rod_leg", "lock")
    data = locked.create_data()
    params = parameter_set(locked, bodies="all")
    rng = np.random.default_rng(1)
    for q in random_closed_configs(locked, 2, seed=2):
        v, a = _state(locked, data, q, rng)
        Y, known = closed_loop_regressor(locked, data, q, v, a, params)
        np.testing.assert_allclose(Y @ params.nominal + known, pc.inverse_dynamics(locked, data, q, v, a), atol=1e-9)
    with pytest.raises(InvalidInputError, match="idle: keep.*identify it with idle: lock"):
        parameter_set(load("rod_leg", "keep"))


def test_samples_in_the_type2_band_are_excluded_and_counted(paper):
    """The paper's crossing at 1 kHz, no decimation: the samples with |delta| < eps are left out, the
    assembly mode is followed through the crossing (the kept states after it are in the other mode)."""
    robot = get_robot("fivebar")
    _, js = paper
    params = parameter_set(robot, friction=("coulomb",))
    cfg = FilterConfig(decimation=1, min_speed=0.0, torque_lag=0.0)
    obs = observations(robot, js.time, js.q_a, np.zeros_like(js.q_a), params, config=cfg)
    assert obs.excluded_singular > 0 and len(obs.t) + obs.excluded_singular == obs.n_total
    data = robot.create_data()
    deltas = np.array([pc.analyze(robot, data, q).delta for q in obs.q])
    assert np.all(np.abs(deltas) >= robot.eps)
    planned = np.interp(obs.t, js.time, js.delta)
    assert np.all(np.sign(deltas) == np.sign(planned))  # the plan's mode at every kept sample
    assert len(np.unique(np.sign(deltas))) == 2


def test_a_negative_friction_is_written_as_zero_and_said(tmp_path):
    robot = get_robot("fivebar")
    params = parameter_set(robot)
    pi = params.nominal.copy()
    pi[params.index("fv:q2")] = -0.01  # a frictionless joint identified slightly negative
    with pytest.warns(UserWarning, match=r"fv:q2 = -0.01 N m s/rad written as 0"):
        _, yaml = write_identified(robot, params, pi, tmp_path)
    loaded = pc.load_robot(yaml)
    assert loaded.model.damping[loaded.idx_a[1]] == 0.0
    assert loaded.model.friction[loaded.idx_a[1]] == pytest.approx(0.37)
