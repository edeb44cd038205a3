"""Analyse a pose of the five-bar: the matrices A, B, J_inv, the proximity metric delta and t_s.

Shows: ``load_robot`` -> ``create_data`` -> ``inverse_geometry`` -> ``analyze`` at a regular pose
and at the exact Type-2 point of the DexTAR five-bar (the paper's reference robot), and the
assembly modes (all forward-geometry solutions) of one actuated configuration.
Takes about 2 s.  Run: ``python examples/analyse_pose.py``
"""

import numpy as np

import parallel_ctc as pc

robot = pc.load_robot("fivebar")
data = robot.create_data()

# a regular pose: P0 of the paper's trajectory
q = pc.inverse_geometry(robot, data, [0.0, 0.15])
rep = pc.analyze(robot, data, q)
print(f"P0: singularity={rep.singularity} delta={rep.delta:.4f} assembly_mode={rep.assembly_mode}")
print("A =", np.round(rep.A, 4).tolist(), " B =", np.round(rep.B, 4).tolist())  # A xd + B qd_a = 0 (eq. 3)
print("J_inv =", np.round(rep.J_inv, 4).tolist())  # qd_a = J_inv xd

# the exact Type-2 point on the y axis: y = sqrt(l^2 - (l - a/2)^2)
y_s = (0.09**2 - 0.031**2) ** 0.5
q_s = pc.inverse_geometry(robot, data, [0.0, y_s])
rep_s = pc.analyze(robot, data, q_s)
print(f"type-2 point: singularity={rep_s.singularity} |delta|={abs(rep_s.delta):.1e} "
      f"t_s={np.round(rep_s.t_s, 6) + 0.0}")

# every platform position reachable with the actuated joints of P0 (the assembly modes)
modes = pc.assembly_modes(robot, data, q[robot.idx_qa])
print(f"assembly modes at q_a(P0): {len(modes)}, labels {sorted(pc.assembly_mode(robot, data, m) for m in modes)}")
