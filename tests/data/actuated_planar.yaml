# actuated joint is a 3-DoF planar joint
name: ok_fivebar
urdf: planar_slider.urdf
actuated: [slide]
platform:
  joints: [x, y]
closures:
  - {name: C1, frames: [tip_1, platform], kind: point, rows: [x, y]}
  - {name: C2, frames: [tip_2, platform], kind: point, rows: [x, y]}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, d1: -1.8, q2: 1.74, d2: 1.8}
  characteristic_length: 0.09
