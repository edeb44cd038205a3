# Five-bar whose leg 1 distal is a rod on an RX-RY-RZ elbow ball: no joint keeps a part of the spin everywhere.
urdf: rod_elbow_fivebar.urdf
actuated: [q1, q2]
platform: {joints: [x, y]}
closures:
  - {name: C1, frames: [tip_1, platform], kind: point}
  - {name: C2, frames: [tip_2, platform], kind: point, rows: [x, y]}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, q2: 1.74, a_z: -2.5853981634, d2: 1.8}
  characteristic_length: 0.09
