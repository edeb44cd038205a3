# Five-bar whose cut revolute is duplicated (e1, e2) and welded; both end bodies turn about it with inertia.
urdf: weld_inertia_fivebar.urdf
actuated: [q1, q2]
platform: {frame: end_1, coordinates: [x, y]}
closures:
  - {name: weld, frames: [end_1, end_2], kind: frame, rows: [x, y, rz]}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, q2: 1.74, d1: -1.8, d2: 1.8, e2: -3.94}
  characteristic_length: 0.09
