# The reference crossing of the 6-UPS Gough-Stewart (robots/urdf/gough_stewart.*): what
# `parallel-ctc demo gough_stewart` runs (parallel_ctc.experiments.load_reference).
robot: gough_stewart
title: "6-UPS Gough-Stewart: yaw 1.2 -> 1.9 rad at z = 0.7 m through the Type-2 singularity at yaw = 90 deg, then at rest"
trajectory: crossing.yaml      # the waypoints, a trajectory file beside this one
control:
  period: 0.001                # s
  torque_limit: [2000, 2000, 2000, 2000, 2000, 2000]   # N, the legs' force limits (the robot's actuator_limits)
  eta: [500, -500, 500, -500, 500, -500]               # N, the overconstraint of (27) + (I - G) eta (1/4 of the limit, as the paper's 2 of 8 N m)
  omega: 40                    # rad/s, kp = omega^2, kv = 2 omega (eq. 19)
  platform_wrench: keep        # (24)/(27) keep J_inv^{T+} w_p (eq. 13): the platform's weight (about 206 N) is
                               # not zero at this crossing, only its component along t_s (docs/control.md);
                               # `demo gough_stewart --platform-wrench drop` runs the paper's (21)/(25)
plant:                         # the simulated true robot: the five-bar demo's plant (no passive-joint friction
                               # unless --plant-friction is given)
  inertia_scale: 1.05          # true inertias +5 %
  friction_scale: 0.90         # true joint friction -10 % (the model has none on this robot)
  dt: 0.0001                   # s, integration step (1 ms zero-order hold)
study:
  durations: [1.5, 2.0, 3.0, 4.0]   # s, the crossing-time study of docs/experiments.md (the hold scales too)
