# The 6-UPS reference crossing (robots/gough_stewart/reference.yaml): a trajectory file
# (docs/trajectory-format.md), x = (x, y, z, roll, pitch, yaw) in m and rad. The issue's crossing:
# a yaw rotation at z = 0.7 m from 1.2 rad through the Type-2 singularity at yaw = 90 deg to 1.9 rad,
# then held at rest for 0.5 s (so that `returned` measures where the platform settles).
criterion: wrench
waypoints:
  - {t: 0.0, x: [0.0, 0.0, 0.7, 0.0, 0.0, 1.2], kind: rest}
  - {t: 0.75, x: [0.0, 0.0, 0.7, 0.0, 0.0, 1.5708], kind: cross}
  - {t: 1.5, x: [0.0, 0.0, 0.7, 0.0, 0.0, 1.9], kind: rest}
  - {t: 2.0, x: [0.0, 0.0, 0.7, 0.0, 0.0, 1.9], kind: rest}
