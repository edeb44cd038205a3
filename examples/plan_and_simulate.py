"""Plan a crossing of the five-bar's Type-2 singularity and simulate it under control law (27).

Shows ``plan_crossing`` (waypoints: rest - cross - rest; the crossing point is snapped onto the
exact singular point, and the non-degeneracy criterion (9) holds there), sampling the plan on
the 1 ms control grid, the overconstraint-free controller (27) and ``simulate`` on the default
plant (true inertias +5 %, motor friction -10 %, saturation at 8 N m). The platform goes from
P0 = (0, 0.15) m through the singular line to Pf = (0, 0.02) m: one assembly-mode change.
Takes about 10 s.  Run: ``python examples/plan_and_simulate.py``
"""

import numpy as np

import parallel_ctc as pc

robot = pc.load_robot("fivebar")
waypoints = [(0.0, [0.0, 0.15], "rest"),
             (0.4, [0.0, 0.085], "cross"),    # near the locus: snapped onto it
             (0.6, [0.0, 0.02], "rest")]
plan = pc.plan_crossing(robot, waypoints, criterion="acceleration")
t_c = plan.crossing_times[0]
print(f"planned crossing at t={t_c:.2f} s, point {np.round(plan.info['crossing_points'][0], 7).tolist()} m, "
      f"speed {np.linalg.norm(plan.info['crossing_velocity'][0]):.3f} m/s")
print(f"criterion (9) t_s^T w_p and its two derivatives there: {np.abs(plan.criterion_at(t_c)).max():.1e}")

js = plan.sample(np.arange(0.0, 0.6 + 1e-9, 1e-3))  # desired states on the control grid
config = pc.ControllerConfig.critically_damped(robot.n, omega=40.0)
ctrl = pc.make_controller("overconstraint_free", robot, pc.Reference.from_joint_trajectory(js), config)
res = pc.simulate(robot, ctrl, js, config=pc.PlantConfig())

s = res.summary()
print(f"crossed={s['crossed']} assembly_modes={s['assembly_modes']} "
      f"max_error={s['max_error']:.4f} {s['max_error_unit']} max_torque={s['max_torque']:.2f} {s['effort_unit']}")
