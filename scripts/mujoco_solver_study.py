"""How the MuJoCo plant's time step and closure solref were chosen (docs/mujoco.md).

Two measurements per setting (time step dt, closure time constant solref[0], damping ratio 1,
solimp impedance 0.9999, RK4 unless said):

A. passive motion of the exported five-bar (no torque, no friction), 0.3 s from (0, 0.14) m at
   (0.3, 0.2) m/s, against the general model (17) integrated by DOP853 at rtol 1e-10 (the
   package's own dynamics): the largest motor-angle error (rad) and loop gap (m);
B. the paper's run with the overconstraint-free law (27) (0.8 s, demo plant: inertia +5 %,
   friction -10 %, +-8 N m): max torque, max tracking error, peak internal force, the loop gap,
   and the largest motor-angle difference from the Pinocchio plant at a 10 us step (its
   semi-implicit Euler converged: 1e-4 -> 1e-5 s changes it by 7e-4 rad);
C. the same run without motor friction (controller model and both plants): what is left of the
   difference between the two plants once the friction models are out of the comparison.

Usage: python scripts/mujoco_solver_study.py [--markdown]  (about 1 minute)

SETTINGS lists the settings; the package's defaults are the 1e-4 s / 5e-4 s RK4 row.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

import parallel_ctc as pc
from parallel_ctc import mjcf
from parallel_ctc.description import ParallelRobot
from parallel_ctc.dynamics import general_model, state_from_platform
from parallel_ctc.experiments import DEMO_PLANT, paper_experiment
from parallel_ctc.geometry import close_actuated, inverse_geometry
from parallel_ctc.mujoco_plant import as_mujoco_config

#: (dt s, solref time constant s, integrator)
SETTINGS = [
    (1e-4, 2e-2, "RK4"),  # MuJoCo's default time constant
    (1e-4, 1e-3, "RK4"),
    (1e-4, 5e-4, "RK4"),
    (1e-4, 2e-4, "RK4"),
    (1e-4, 2e-4, "Euler"),
    (5e-5, 2e-4, "RK4"),
    (5e-5, 1e-4, "RK4"),
    (2e-5, 2e-4, "RK4"),
    (2e-5, 4e-5, "RK4"),
]


def frictionless(robot):
    import pinocchio as pin

    model = pin.Model(robot.model)
    model.friction = np.zeros(model.nv)
    model.damping = np.zeros(model.nv)
    out = ParallelRobot(robot.name, model, robot.closures, robot.actuated_joints, robot.platform_joints,
                        options=robot.options, visual_model=robot.visual_model)
    out.q_ref = robot.q_ref
    return out


def passive_reference(robot, q0, qd_a0, times):
    from scipy.integrate import solve_ivp

    data = robot.create_data()
    last = [q0.copy()]

    def rhs(t, y):
        qa, qda = y[: robot.n], y[robot.n :]
        q = close_actuated(robot, data, qa, last[0], tol=1e-13)
        last[0] = q
        g = general_model(robot, data, q, qda, closure_tol=None)
        return np.concatenate([qda, np.linalg.solve(g.M, -g.c)])

    sol = solve_ivp(rhs, (times[0], times[-1]), np.concatenate([q0[robot.idx_qa], qd_a0]), method="DOP853",
                    t_eval=times, rtol=1e-10, atol=1e-12)
    return sol.y[: robot.n].T


def passive_error(robot, q0, v0, times, ref, dt, tc, integrator):
    import mujoco

    m = mujoco.MjModel.from_xml_string(mjcf.export_mjcf(robot, solref=(tc, 1.0), timestep=dt, integrator=integrator))
    d = mujoco.MjData(m)
    jmap = mjcf.mjcf_joint_map(robot, m)
    d.qpos[:], d.qvel[:] = mjcf.pin_to_mujoco(jmap, q0, v0, m.nq, m.nv)
    err = gap = 0.0
    t0 = time.perf_counter()
    for k in range(1, len(times)):
        mujoco.mj_step(m, d, nstep=int(round((times[k] - times[k - 1]) / dt)))
        q = mjcf.mujoco_to_pin(jmap, d.qpos, d.qvel, robot.model.nq, robot.model.nv)[0]
        err = max(err, float(np.abs(q[robot.idx_qa] - ref[k]).max()))
        gap = max(gap, float(np.abs(pc.closure_residual(robot, robot.create_data(), q)).max()))
    return err, gap, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    robot = pc.load_robot("fivebar")
    free = frictionless(robot)
    data = free.create_data()
    q0 = inverse_geometry(free, data, np.array([0.0, 0.14]), guess=free.q_ref)
    v0, _ = state_from_platform(free, data, q0, np.array([0.3, 0.2]), np.zeros(2))
    times = np.linspace(0.0, 0.3, 31)
    ref = passive_reference(free, q0, v0[free.idx_a], times)

    _, _, res = paper_experiment(robot, plant=replace(DEMO_PLANT, dt=1e-5), controllers=["overconstraint_free"])
    fine = res["overconstraint_free"]
    rows = []
    for dt, tc, integ in SETTINGS:
        e_p, gap_p, t_p = passive_error(free, q0, v0, times, ref, dt, tc, integ)
        cfg = as_mujoco_config(DEMO_PLANT, dt=dt, solref=(tc, 1.0), integrator=integ)
        t0 = time.perf_counter()
        _, _, res = paper_experiment(robot, plant=cfg, controllers=["overconstraint_free"])
        t_run = time.perf_counter() - t0
        r = res["overconstraint_free"]
        s = r.summary(r.meta["targets"])
        n = min(len(r.time), len(fine.time))
        rows.append({
            "dt (s)": f"{dt:g}", "solref (s)": f"{tc:g}", "integrator": integ,
            "A: q_a error (rad)": f"{e_p:.1e}", "A: loop gap (m)": f"{gap_p:.1e}", "A: time (s)": f"{t_p:.2f}",
            "B: crossed, returned": f"{s['crossed']}, {s['returned']}", "B: max torque (N m)": f"{s['max_torque']:.3g}",
            "B: max error (deg)": f"{s['max_error_deg']:.3g}", "B: peak internal force (N)": f"{s['peak_internal_force']:.3g}",
            "B: loop gap (m)": f"{s['max_closure_residual']:.1e}",
            "B: q_a - Pinocchio 10 us (rad)": f"{np.abs(r.q_a[:n] - fine.q_a[:n]).max():.1e}",
            "B: time (s)": f"{t_run:.1f}",
        })
        if not args.markdown:
            print(rows[-1], flush=True)
    s = fine.summary(fine.meta["targets"])
    print(f"Pinocchio plant at 10 us: max torque {s['max_torque']:.3g} N m, max error {s['max_error_deg']:.3g} deg, "
          f"peak internal force {s['peak_internal_force']:.3g} N")
    # C: no motor friction anywhere (the controller's model included)
    _, _, a = paper_experiment(free, plant=replace(DEMO_PLANT, dt=1e-5), controllers=["overconstraint_free"])
    _, _, b = paper_experiment(free, plant=as_mujoco_config(DEMO_PLANT), controllers=["overconstraint_free"])
    a, b = a["overconstraint_free"], b["overconstraint_free"]
    print(f"C: without motor friction, MuJoCo (defaults) vs Pinocchio at 10 us: q_a differ by "
          f"{np.abs(a.q_a - b.q_a).max():.1e} rad")
    keys = list(rows[0])
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for r in rows:
        print("| " + " | ".join(r[k] for k in keys) + " |")


if __name__ == "__main__":
    main()
