"""Controllers: sign conventions, behaviour at the exact Type-2 singularity, the transition function."""

from __future__ import annotations

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.control import ControllerConfig, Reference, make_controller
from parallel_ctc.errors import InvalidInputError, SingularityError
from parallel_ctc.planning import plan_crossing
from parallel_ctc.simulation import Plant, PlantConfig

Y_S = float(np.sqrt(0.09**2 - (0.09 - 0.059) ** 2))


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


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


@pytest.mark.parametrize("name", ["ctc", "overconstraint_free"])
def test_non_finite_time_or_input_is_an_invalid_input_naming_it(fivebar, paper, name):
    """A non-finite t (s) is bad input, not a singularity: every public entry of the controller,
    its estimator and its reference says which argument is wrong."""
    import math

    _, js = paper
    ctrl = make_controller(name, fivebar, Reference.from_joint_trajectory(js), ControllerConfig.critically_damped(2),
                           q0=js.q[0])
    qa, qda = js.q_a[0], js.qd_a[0]
    cases = [(lambda: ctrl.step(math.nan, qa, qda), "t = nan"), (lambda: ctrl.step(math.inf, qa, qda), "t = inf"),
             (lambda: ctrl.step("0.1", qa, qda), "t = '0.1'"),
             (lambda: ctrl.reference.at(math.nan), "t = nan"),
             (lambda: ctrl.estimator.estimate(qa, [math.nan, 0.0], js.xd[0], 0.0), "qd_a"),
             (lambda: ctrl.estimator.estimate(qa, qda, js.xd[0][:1], 0.0), "xd_des"),
             (lambda: ctrl.estimator.estimate(qa, qda, js.xd[0], math.nan), "time t must be finite, got nan"),
             (lambda: ctrl.sigma(math.nan), "delta = nan")]
    for call, needle in cases:
        with pytest.raises(InvalidInputError) as e:
            call()
        assert needle in str(e.value) and not isinstance(e.value, SingularityError), (needle, str(e.value))
    tau = ctrl.step(0.0, qa, qda)  # the controller is still usable
    assert np.all(np.isfinite(tau))


def test_general_model_inside_the_band_is_flagged_and_counted(fivebar, paper):
    """CTC 1e-9 m from the Type-2 point returns the finite but unbounded torque of (17): the step flags
    it (last["degenerate_model"]: the general model used with |delta| < eps) and a run's summary counts
    such periods; the multi-model law at the same state uses (21) only and is not flagged."""
    from dataclasses import replace

    from conftest import synthetic_result

    _, js = paper
    d = fivebar.create_data()
    q = pc.inverse_geometry(fivebar, d, [0.0, Y_S + 1e-9])
    far = pc.inverse_geometry(fivebar, d, [0.0, 0.13])
    out = {}
    for name in ("ctc", "multi_model"):
        ctrl = make_controller(name, fivebar, Reference.from_joint_trajectory(js), ControllerConfig.critically_damped(2),
                               q0=js.q[0])
        assert ctrl.degenerate_model is False  # before any step
        for label, qq in (("near", q), ("far", far)):
            ctrl.estimator.reset(qq)
            tau = ctrl.step(0.3, qq[fivebar.idx_qa], np.zeros(2))
            last = ctrl.last
            assert np.all(np.isfinite(tau))
            assert last["degenerate_model"] == ctrl.degenerate_model == ctrl.is_degenerate(last["sigma"], last["delta"])
            assert last["degenerate_model"] == (last["sigma"] < 1.0 and abs(last["delta"]) < ctrl.eps)
            out[name, label] = (last["degenerate_model"], float(np.max(np.abs(tau))), abs(last["delta"]))
    assert out["ctc", "near"][0] and out["ctc", "near"][2] < fivebar.eps
    assert out["ctc", "near"][1] > 1e3 * 8.0  # far beyond the DexTAR's 8 N m: not a usable command
    assert not out["ctc", "far"][0] and not out["multi_model", "near"][0] and not out["multi_model", "far"][0]
    # the summary counts the periods with sigma < 1 and |delta_estimated| < eps (here 3 of 6)
    res = synthetic_result(2, [False, False], np.zeros((6, 2)))
    res = replace(res, sigma=np.array([0.0, 0.0, 0.5, 1.0, 1.0, 0.2]),
                  delta_estimated=np.array([0.5, 0.01, -0.01, 0.01, 0.001, -0.029]), meta=res.meta | {"eps": 0.03})
    assert res.summary()["degenerate_model_steps"] == res.degenerate_model_steps() == 3
