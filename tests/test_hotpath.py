"""The hot-path layer: the lean Python kernels give the results of the package before it.

tests/data/hotpath_reference.npz holds inputs and results computed by commit 3c807c6 (the last one
before parallel_ctc.hotpath; tests/data/make_hotpath_reference.py wrote it): the FGM, analyze's
report, tau (6), the models (17) and (21), G, 30 plant periods per robot and the five-bar's 0.8 s
paper experiment of (27). The same inputs go through this checkout on the Python backend.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc import dynamics as dy
from parallel_ctc.errors import InvalidInputError

REF = np.load(Path(__file__).with_name("data") / "hotpath_reference.npz")
ROBOTS = ("fivebar", "3rrr", "gough_stewart", "delta")
REPORT = ("K_a", "K_d", "K_x", "N", "A", "B", "J_inv", "t_s", "singular_values")
SCALARS = ("delta", "beta", "cond_A", "cond_B", "cond_J")


@pytest.fixture(scope="module")
def robots():
    return {name: pc.load_robot(name, backend="python") for name in ROBOTS}


def close(a, b, rtol):
    """max |a - b| <= rtol max(|b|, 1) (entrywise scale of the reference array)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1.0)
    err = float(np.max(np.abs(a - b))) if b.size else 0.0
    assert err <= rtol * scale, (err, scale)


def _states(name):
    k = 0
    while f"{name}/{k}/q" in REF:
        yield f"{name}/{k}/"
        k += 1


@pytest.mark.parametrize("name", ROBOTS)
def test_kernels_give_the_results_of_the_base_commit(robots, name):
    """FGM, analyze, tau (6), (17), (21) and G at regular and near-singular states, to 1e-12."""
    r = robots[name]
    d = r.create_data()
    assert r.backend == "python"
    statuses = set()
    for key in _states(name):
        q, v, a, xdd, qa = (REF[key + f] for f in ("q", "v", "a", "xdd", "qa"))
        close(pc.forward_geometry(r, d, qa, q), REF[key + "fgm"], 1e-12)
        kin = pc.analyze(r, d, q)
        assert kin.singularity == str(REF[key + "status"])
        statuses.add(kin.singularity)
        for f in REPORT:
            close(getattr(kin, f), REF[key + f], 1e-12)
        close([getattr(kin, f) for f in SCALARS], REF[key + "scalars"], 1e-12)
        close(dy.inverse_dynamics(r, d, q, v, a), REF[key + "tau6"], 1e-12)
        terms = dy.tree_terms(r, d, q, v)
        gm = dy.general_model(r, d, q, v=v, kin=kin, terms=terms)
        sm = dy.simplified_model(r, d, q, v, xdd, kin=kin, terms=terms)
        close(gm.M, REF[key + "M"], 1e-12)
        close(gm.c, REF[key + "c"], 1e-12)
        close(sm.M_q, REF[key + "Mq"], 1e-12)
        close(sm.c_q, REF[key + "cq"], 1e-12)
        close(dy.projector_G(r, kin), REF[key + "G"], 1e-12)
    if name == "fivebar":  # the reference covers the switching band: G is not I there
        assert {"none", "near_type2"} <= statuses
        assert any(np.abs(REF[k + "G"] - np.eye(2)).max() > 1e-3 for k in _states(name))


@pytest.mark.parametrize("name", ROBOTS)
def test_plant_periods_give_the_states_of_the_base_commit(robots, name):
    """30 control periods (300 steps of constrained dynamics + projections) from rest, to 1e-12."""
    from parallel_ctc.simulation import Plant, PlantConfig

    r = robots[name]
    plant = Plant(r, PlantConfig(), q0=r.q_ref)
    out = []
    for tau in REF[f"{name}/plant_tau"]:
        plant.step(tau)
        out.append(np.concatenate([plant.q, plant.v]))
    close(np.array(out), REF[f"{name}/plant_qv"], 1e-12)


def test_paper_experiment_gives_the_trajectories_of_the_base_commit(robots):
    """The 0.8 s run of (27) on the rigid demo plant (801 control periods through two Type-2
    crossings): same true configurations and torques as the base commit to 1e-10 (measured: 0,
    the kernels repeat the base commit's floating-point operations), same logged delta and
    overconstraint force (computed after the run from the logged states now)."""
    from parallel_ctc.control import Reference, make_controller
    from parallel_ctc.experiments import DEMO_PLANT, demo_config
    from parallel_ctc.planning import JointTrajectory
    from parallel_ctc.simulation import simulate

    r = robots["fivebar"]
    js = JointTrajectory(**{f: REF["paper/js_" + f] for f in ("time", "x", "xd", "xdd", "q", "v", "a", "q_a",
                                                               "qd_a", "qdd_a", "delta", "criterion")})
    ctrl = make_controller("overconstraint_free", r, Reference.from_joint_trajectory(js), demo_config(r), q0=js.q[0])
    res = simulate(r, ctrl, js, config=DEMO_PLANT)
    assert res.failure is None and len(res.time) == len(REF["paper/q"])
    close(res.q, REF["paper/q"], 1e-10)
    close(res.tau_commanded, REF["paper/tau"], 1e-10)
    close(res.delta, REF["paper/delta"], 1e-10)
    close(res.internal_force, REF["paper/internal"], 1e-8)
    assert res.mode_sequence() == [-1, 1, -1]


def test_the_layer_imports_nothing_above_it():
    from test_layers import GRAPH

    for mod, deps in GRAPH.items():
        if mod.startswith("parallel_ctc.hotpath"):
            above = sorted(d for d in deps if not d.startswith("parallel_ctc.hotpath"))
            assert above == [], f"{mod} imports {above}"
    assert any(d.startswith("parallel_ctc.hotpath") for d in GRAPH["parallel_ctc.kinematics"])  # the graph is read


def test_backend_selection_and_its_errors(monkeypatch):
    import parallel_ctc.hotpath as hp

    r = pc.load_robot("fivebar", backend="python")
    assert r.backend == "python" and r.backend_reason == "" and r.python_kernels is r.kernels
    with pytest.raises(InvalidInputError, match="backend"):
        pc.load_robot("fivebar", backend="fast")
    # no native kernels: auto falls back with the reason, native refuses with it
    monkeypatch.setattr(hp, "_native_loaded", (None, "native backend not built (test)"))
    auto = pc.load_robot("fivebar")
    assert auto.backend == "python" and auto.backend_reason == "native backend not built (test)"
    with pytest.raises(InvalidInputError, match="not built \\(test\\)"):
        pc.load_robot("fivebar", backend="native")
    assert auto.with_backend("python").backend == "python"


def test_the_backend_belongs_to_the_data():
    """create_data(backend=...) gives data whose kernels every algorithm uses; the robot itself never
    changes: with_backend / with_model give new robots, use_backend / model_changed are deprecated
    aliases of them (they return the new robot and leave the old one as it was)."""
    r = pc.load_robot("fivebar", backend="python")
    d = r.create_data()
    assert d.backend == "python" and d.kernels is r.kernels and r.workspace(d) is d.ws
    x = r.platform_coordinates(r.q_ref) + np.array([0.004, -0.003])
    auto = r.with_backend("auto")
    assert r.backend == "python" and auto.model is r.model
    da = auto.create_data()
    assert da.kernels is auto.kernels and da.backend == auto.backend
    q_py, q_auto = pc.inverse_geometry(r, d, x), pc.inverse_geometry(r, r.create_data(backend="auto"), x)
    np.testing.assert_allclose(q_py, q_auto, atol=1e-12)
    assert pc.analyze(r, d, q_py).delta == pytest.approx(pc.analyze(auto, da, q_py).delta, abs=1e-12)
    with pytest.raises(InvalidInputError, match="backend"):
        r.create_data(backend="fast")
    with pytest.warns(DeprecationWarning, match="with_backend"):
        other = r.use_backend("auto")
    assert r.backend == "python" and other is not r and other.kernels is auto.kernels
    # an edited model: a new robot whose kernels see it (the mass moves the gravity torque), the old unchanged
    model = pin.Model(r.model)
    jid = model.getJointId(r.actuated_joints[0])
    model.inertias[jid] = pin.Inertia(2.0 * model.inertias[jid].mass, model.inertias[jid].lever, model.inertias[jid].inertia)
    heavy = r.with_model(model)
    assert heavy.model is model and r.model is not model and heavy.kernels is not r.kernels
    with pytest.warns(DeprecationWarning, match="with_model"):
        assert r.model_changed().model is r.model
    with pytest.raises(InvalidInputError, match="other joints"):
        r.with_model(pin.buildSampleModelHumanoid())


def test_a_controller_and_plant_loop_allocates_nothing_per_step(robots):
    """tracemalloc: after a warm-up, 1500 more periods of the (27) step + plant period leave the
    traced memory where it was (within 64 kB: interpreter caches), i.e. no per-step growth."""
    from parallel_ctc.control import Reference, make_controller
    from parallel_ctc.experiments import DEMO_PLANT, demo_config
    from parallel_ctc.planning import JointTrajectory
    from parallel_ctc.simulation import Plant

    r = robots["fivebar"]
    js = JointTrajectory(**{f: REF["paper/js_" + f] for f in ("time", "x", "xd", "xdd", "q", "v", "a", "q_a",
                                                               "qd_a", "qdd_a", "delta", "criterion")})
    ctrl = make_controller("overconstraint_free", r, Reference.from_joint_trajectory(js), demo_config(r), q0=js.q[0])
    plant = Plant(r, DEMO_PLANT, q0=js.q[0])

    def run(steps):
        for k in range(steps):
            kk = k % len(js.time)
            if kk == 0:
                plant.reset(js.q[0])
                ctrl.reset(js.q[0])
            q_a, qd_a = plant.measure()
            tau, _ = plant.saturate(ctrl.step(js.time[kk], q_a, qd_a))
            plant.step(tau)

    run(300)
    tracemalloc.start()
    run(200)
    before = tracemalloc.get_traced_memory()[0]
    run(1500)
    after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    assert after - before < 64 * 1024, after - before
