"""The MuJoCo plant (parallel_ctc.mujoco_plant): Plant's interface, the same logs, the (27) crossing."""

from __future__ import annotations

import sys
from dataclasses import asdict, replace

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.errors import InvalidInputError, MissingDependencyError
from parallel_ctc.experiments import DEMO_PLANT, paper_experiment
from parallel_ctc.simulation import Plant, PlantConfig


def test_without_mujoco_one_line_install_hint(monkeypatch, capsys):
    from parallel_ctc import mjcf
    from parallel_ctc.cli import main

    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    with pytest.raises(MissingDependencyError, match=r"pip install"):
        mjcf.require_mujoco()
    assert main(["demo", "fivebar", "--plant", "mujoco"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install" in err[0] and "mujoco" in err[0]
    # the Pinocchio plant needs no mujoco, and argparse no longer takes --plant for --plant-friction
    assert main(["demo", "fivebar", "--plant", "mujoc"]) == 2
    assert "invalid choice" in capsys.readouterr().err


mujoco = pytest.importorskip("mujoco")

from parallel_ctc.mujoco_plant import MujocoConfig, MujocoPlant, as_mujoco_config  # noqa: E402


def test_config_checks_and_conversion():
    cfg = as_mujoco_config(replace(DEMO_PLANT, passive_friction=0.3, encoder_resolution=1e-4))
    assert isinstance(cfg, MujocoConfig) and isinstance(cfg, PlantConfig)
    base = asdict(replace(DEMO_PLANT, passive_friction=0.3, encoder_resolution=1e-4))
    assert {k: v for k, v in asdict(cfg).items() if k in base} == base
    assert as_mujoco_config(cfg, dt=5e-5).dt == 5e-5 and as_mujoco_config(cfg).solref == cfg.solref
    with pytest.raises(InvalidInputError, match="closure_stiffness"):
        MujocoConfig(closure_stiffness=1e6)
    with pytest.raises(InvalidInputError, match="below 2 time steps"):
        MujocoConfig(dt=1e-4, solref=(1e-4, 1.0))
    with pytest.raises(InvalidInputError, match="integrator"):
        MujocoConfig(integrator="leapfrog")
    with pytest.raises(InvalidInputError, match="as_mujoco_config"):
        as_mujoco_config({"dt": 1e-4})
    robot = pc.load_robot("fivebar")
    plant = cfg.make_plant(robot)
    assert isinstance(plant, MujocoPlant) and isinstance(plant, Plant) and plant.soft_closures
    assert plant.mj_model.opt.timestep == cfg.dt and plant.nsub == 10


def test_closure_forces_match_the_rigid_plant():
    """Same state, same torques, one control period: MuJoCo's closure forces in the package's rows
    (least squares on K^T) equal the rigid Pinocchio plant's (sign convention and mapping), to 2 %."""
    robot = pc.load_robot("fivebar")
    cfg = replace(DEMO_PLANT, inertia_scale=1.0, friction_scale=0.0)
    a, b = Plant(robot, cfg), MujocoPlant(robot, as_mujoco_config(cfg))
    tau = np.array([1.5, -0.7])
    for p in (a, b):
        p.reset(robot.q_ref)
        p.step(tau)
    la, lb = a.closure_forces(), b.closure_forces()
    assert np.linalg.norm(la) > 1.0
    assert np.linalg.norm(la - lb) < 0.02 * np.linalg.norm(la)
    assert np.abs(a.q - b.q).max() < 1e-5  # the same motion over 1 ms
    assert b.max_residual < 1e-8  # the loop gap of the soft closures
    # the leg forces the passive friction reads (MuJoCo's equality rows) are the logged ones
    norms = [np.linalg.norm(lb[rows]) for rows in robot.closure_rows]
    assert np.allclose(b._closure_force_norms(), norms, rtol=1e-6, atol=1e-9)


def test_encoder_model_is_the_plants():
    robot = pc.load_robot("fivebar")
    res = 2 * np.pi / 2**16
    plant = MujocoPlant(robot, as_mujoco_config(replace(DEMO_PLANT, encoder_resolution=res, encoder_noise=1e-5, seed=3)))
    q1, _ = plant.measure()
    plant.step(np.array([1.0, 1.0]))
    q2, qd2 = plant.measure()
    assert np.allclose(q2 / res, np.round(q2 / res), atol=1e-6) and np.allclose(qd2, (q2 - q1) / 1e-3)
    ref = Plant(robot, replace(DEMO_PLANT, encoder_resolution=res, encoder_noise=1e-5, seed=3))
    qr, _ = ref.measure()
    assert np.array_equal(qr, q1)  # the same noise stream from the same seed at the same state


@pytest.mark.slow
def test_overconstraint_free_crossing_on_mujoco_crosses_and_returns():
    """The paper's crossing with the law (27) against MuJoCo: both crossings, back at P0, logs
    shaped as the Pinocchio plant's (column by column)."""
    robot = pc.load_robot("fivebar")
    plan, js, res = paper_experiment(robot, plant=as_mujoco_config(DEMO_PLANT), controllers=["overconstraint_free"])
    r = res["overconstraint_free"]
    s = r.summary(r.meta["targets"])
    assert s["failure"] is None and s["assembly_modes"] == [-1, 1, -1] == s["desired_assembly_modes"]
    assert s["crossed"] and s["returned"]
    assert s["max_torque"] < 8.0 and s["saturated_steps"] == 0  # no saturation, as on the rigid plant (5.08 N m)
    assert s["max_closure_residual"] < 1e-7  # soft closures: a physical gap, below 0.1 um here
    assert r.meta["plant_class"] == "MujocoPlant" and r.meta["plant"]["integrator"] == "RK4"
    _, _, rigid = paper_experiment(robot, plant=DEMO_PLANT, controllers=["overconstraint_free"])
    p = rigid["overconstraint_free"]
    for key in ("time", "q", "q_a", "tau_applied", "delta", "sigma", "closure_force", "internal_force", "platform"):
        assert getattr(r, key).shape == getattr(p, key).shape, key
    assert set(s) == set(p.summary(p.meta["targets"]))
    # the two plants agree on the motion to a few milliradians (the motor friction models differ)
    assert np.abs(r.q_a - p.q_a).max() < 2e-2


def test_campaign_engine_runs_on_mujoco():
    """The campaign engine with a MujocoConfig base plant: the draws modify it and stay on MuJoCo."""
    from parallel_ctc.campaign import InlineEngine, Perturbation, run_campaign

    res = run_campaign("fivebar", controllers=["overconstraint_free"], runs=1, seed=4,
                       perturbation=Perturbation(mass_spread=0.05), engine=InlineEngine(),
                       base_plant=as_mujoco_config(PlantConfig(inertia_scale=1.0, friction_scale=1.0)), progress=False)
    (run,) = res.runs
    assert run["failure"] is None and run["crossed"] and run["returned"]
    with pytest.raises(InvalidInputError, match="closure_stiffness"):  # an elastic draw is refused, by name
        replace(as_mujoco_config(DEMO_PLANT), closure_stiffness=1e6)
