# a planar loop keeping its out-of-plane z row: 6 rows for m + n = 4
name: ok_fivebar
urdf: fivebar_tree.urdf
actuated: [q1, q2]
platform:
  joints: [x, y]
closures:
  - {name: C1, frames: [tip_1, platform], kind: point, rows: [x, y, z]}
  - {name: C2, frames: [tip_2, platform], kind: point, rows: [x, y, z]}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, d1: -1.8, q2: 1.74, d2: 1.8}
  characteristic_length: 0.09
