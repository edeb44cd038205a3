# The Delta reference crossing (robots/delta/reference.yaml): a trajectory file
# (docs/trajectory-format.md), x = platform centre (x, y, z) in m. The path runs along x at
# z = 0.12 m in the plane y = 0, through the Type-2 point at the edge of reach (x = 0.3657 m),
# to a rest point beyond it and back, crossing twice (as the paper's five-bar trajectory).
criterion: auto
waypoints:
  - {t: 0.0, x: [0.32, 0.0, 0.12], kind: rest}
  - {t: 0.375, x: [0.3525, 0.0, 0.12], kind: cross}
  - {t: 0.5, x: [0.385, 0.0, 0.12], kind: rest}
  - {t: 0.625, x: [0.3525, 0.0, 0.12], kind: cross}
  - {t: 1.0, x: [0.32, 0.0, 0.12], kind: rest}
