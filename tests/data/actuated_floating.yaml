# actuated joint is a 6-DoF floating joint
name: ok_fivebar
urdf: planar_slider.urdf
actuated: [float]
platform:
  joints: [x, y]
closures:
  - {name: C1, frames: [tip_1, platform], kind: point, rows: [x, y]}
  - {name: C2, frames: [tip_2, platform], kind: point, rows: [x, y]}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, d1: -1.8, q2: 1.74, d2: 1.8}
  characteristic_length: 0.09
