# The reference crossing of the Delta (robots/urdf/delta.*): what `parallel-ctc demo delta` runs
# (parallel_ctc.experiments.load_reference).
#
# The Delta's Type-2 locus lies only at the edge of its reach: with the arms within their
# published limits (-5 to 80 deg) the platform cannot reach it (the circumradius of the three
# points E_i - r u_i is at most 0.318 m there, the rods are 0.368 m long). The crossing below has
# arm 1 near -85 deg and arms 2 and 3 up to about 141 deg: a crossing of the model, beyond what the
# Omnid delta's arms can do, so the planner's joint-position check is waived (velocities and
# torques are still checked).
robot: delta
title: "Delta: along x at z = 0.12 m through the Type-2 point x = 0.3657 m (edge of reach) and back"
trajectory: crossing.yaml      # the waypoints, a trajectory file beside this one
control:
  period: 0.001                # s
  torque_limit: [10, 10, 10]   # N m, the motors' limit (the robot's actuator_limits)
  eta: [2.5, -2.5, 2.5]        # N m, the overconstraint of (27) + (I - G) eta (1/4 of the limit, as the paper's 2 of 8 N m)
  omega: 40                    # rad/s, kp = omega^2, kv = 2 omega (eq. 19)
  platform_wrench: keep        # (24)/(27) keep J_inv^{T+} w_p (eq. 13): the platform's weight (5.9 N) is not zero
                               # in the band, only its component along t_s = (0, 1, 0); dropping it ((21)/(25))
                               # left a 2.8 deg band error (0.30 deg kept; docs/experiments.md);
                               # `demo delta --platform-wrench drop` runs the paper's (21)/(25)
plant:                         # the simulated true robot: the five-bar demo's plant (no passive-joint friction
                               # unless --plant-friction is given)
  inertia_scale: 1.05          # true inertias +5 %
  friction_scale: 0.90         # true joint friction -10 % (the model has none on this robot)
  dt: 0.0001                   # s, integration step (1 ms zero-order hold)
planner:
  waive_limits: [position]     # the arms leave -5..80 deg (see above)
study:
  durations: [1.0, 1.5, 2.0]   # s, the crossing-time study of docs/experiments.md
