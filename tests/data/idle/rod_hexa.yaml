# Six-DoF leg (6-RUS): cranks driving rods with ball joints as three revolutes; six idle rod spins.
urdf: rod_hexa.urdf
actuated: [m1, m2, m3, m4, m5, m6]
platform: {joints: [platform_joint]}
closures:
  - {name: S1, frames: [tip_1, p1], kind: point}
  - {name: S2, frames: [tip_2, p2], kind: point}
  - {name: S3, frames: [tip_3, p3], kind: point}
  - {name: S4, frames: [tip_4, p4], kind: point}
  - {name: S5, frames: [tip_5, p5], kind: point}
  - {name: S6, frames: [tip_6, p6], kind: point}
reference:
  platform: [0.0, 0.0, 0.22, 0.0, 0.0, 0.0]
  seed: {m1: 0.4, m2: 0.4, m3: 0.4, m4: 0.4, m5: 0.4, m6: 0.4}
  characteristic_length: 0.2
