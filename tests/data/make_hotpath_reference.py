"""Write tests/data/hotpath_reference.npz: inputs and results of the hot paths computed by a base commit.

    python tests/data/make_hotpath_reference.py [--base 3c807c6] [--worktree /tmp/pctc_base]

The base commit (the package before the hot-path layer) is imported from a git worktree as
``pctc_base`` (benchmarks/bench_python_core.py: load_base). For each built-in robot, at regular and
near-singular closed states: the FGM from perturbed actuated coordinates, analyze's report, tau (6),
the general (17) and simplified (21) models with G; for the five-bar, the 0.8 s paper experiment of
(27) (torques and true configurations), and 30 plant periods under a fixed torque sequence.
tests/test_hotpath.py feeds the same inputs to this checkout and compares.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = ("fivebar", "3rrr", "gough_stewart", "delta")
REPORT = ("K_a", "K_d", "K_x", "N", "A", "B", "J_inv", "t_s", "singular_values")
SCALARS = ("delta", "beta", "cond_A", "cond_B", "cond_J")


def states(pkg, robot, data, rng):
    """Closed states (q, v, a, xdd): random regular ones and, for the five-bar, near Type 2."""
    import importlib

    dyn = importlib.import_module(pkg.__name__ + ".dynamics")
    x0 = robot.platform_coordinates(robot.q_ref)
    scale = np.where(robot.platform_is_rotation, 0.02, 0.02 * robot.characteristic_length)
    xs = [x0 + rng.uniform(-1, 1, robot.n) * scale for _ in range(4)]
    if robot.name == "fivebar":  # around the Type-2 point (0, 0.0844926032): |delta| in the switching band
        xs += [np.array([0.0, 0.0844926032 + dy]) for dy in (2e-3, 5e-4, -1e-3)]
    out = []
    for x in xs:
        q = pkg.inverse_geometry(robot, data, x)
        v, a = dyn.state_from_platform(robot, data, q, rng.normal(0, 0.1, robot.n), rng.normal(0, 0.5, robot.n))
        out.append((q, v, a, rng.normal(0, 0.3, robot.n)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="3c807c6")
    ap.add_argument("--worktree", default="/tmp/pctc_base")
    ap.add_argument("--out", default=str(Path(__file__).with_name("hotpath_reference.npz")))
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_python_core import load_base

    pkg, head = load_base(args.base, Path(args.worktree))
    import importlib

    dyn = importlib.import_module("pctc_base.dynamics")
    ctl = importlib.import_module("pctc_base.control")
    sim = importlib.import_module("pctc_base.simulation")
    ex = importlib.import_module("pctc_base.experiments")
    pl = importlib.import_module("pctc_base.planning")
    rec = {"base": np.array(head)}
    for name in ROBOTS:
        robot = pkg.load_robot(name)
        data = robot.create_data()
        rng = np.random.default_rng(20240611)
        for k, (q, v, a, xdd) in enumerate(states(pkg, robot, data, rng)):
            key = f"{name}/{k}/"
            qa = robot.actuated(q) + rng.normal(0, 2e-3, robot.n)
            rec[key + "q"], rec[key + "v"], rec[key + "a"], rec[key + "xdd"], rec[key + "qa"] = q, v, a, xdd, qa
            rec[key + "fgm"] = pkg.forward_geometry(robot, data, qa, q)
            kin = pkg.analyze(robot, data, q)
            for f in REPORT:
                rec[key + f] = getattr(kin, f)
            rec[key + "scalars"] = np.array([getattr(kin, f) for f in SCALARS])
            rec[key + "status"] = np.array(kin.singularity)
            rec[key + "tau6"] = dyn.inverse_dynamics(robot, data, q, v, a)
            terms = dyn.tree_terms(robot, data, q, v)
            gm = dyn.general_model(robot, data, q, v=v, kin=kin, terms=terms)
            sm = dyn.simplified_model(robot, data, q, v, xdd, kin=kin, terms=terms)
            rec[key + "M"], rec[key + "c"], rec[key + "Mq"], rec[key + "cq"] = gm.M, gm.c, sm.M_q, sm.c_q
            rec[key + "G"] = dyn.projector_G(robot, kin)
        # plant: 30 periods from the reference at rest under a fixed torque sequence
        plant = sim.Plant(robot, sim.PlantConfig(), q0=robot.q_ref)
        taus = np.random.default_rng(7).normal(0, 0.2, (30, robot.n))
        Q = []
        for tau in taus:
            plant.step(tau)
            Q.append(np.concatenate([plant.q, plant.v]))
        rec[f"{name}/plant_tau"], rec[f"{name}/plant_qv"] = taus, np.array(Q)
    # the five-bar's paper experiment of (27)
    robot = pkg.load_robot("fivebar")
    plan = pl.paper_trajectory(robot)
    js = plan.sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
    c = ctl.make_controller("overconstraint_free", robot, ctl.Reference.from_joint_trajectory(js),
                            ex.demo_config(robot), q0=js.q[0])
    res = sim.simulate(robot, c, js, config=ex.DEMO_PLANT)
    rec["paper/q"], rec["paper/tau"] = res.q, res.tau_commanded
    rec["paper/delta"], rec["paper/internal"] = res.delta, res.internal_force
    for f in ("time", "x", "xd", "xdd", "q", "v", "a", "q_a", "qd_a", "qdd_a", "delta", "criterion"):
        rec["paper/js_" + f] = getattr(js, f)  # the plan itself (the test does not re-plan)
    np.savez_compressed(args.out, **rec)
    print(f"wrote {args.out} from {head}: {len(rec)} arrays")


if __name__ == "__main__":
    main()
