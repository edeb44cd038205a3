# Five-bar whose leg 1 is a rod between two RX-RY-RZ ball chains, welded to leg 2's end body.
urdf: rod_leg.urdf
actuated: [q1, q2]
platform: {frame: end_2, coordinates: [x, y]}
closures:
  - {name: weld, frames: [tip_1, end_2], kind: frame}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, q2: 1.74, a_z: -4.7303981634, d2: 1.8, e2: -3.94}
  characteristic_length: 0.09
