# The DexTAR five-bar legs (no platform body) closed tip to tip; the platform coordinates
# (x, y) of frame tip_1 are provided by a virtual platform added at load time.
name: virtual_platform_fivebar
urdf: fivebar_legs.urdf
actuated: [q1, q2]
platform: {frame: tip_1, coordinates: [x, y]}
closures:
  - {name: C, frames: [tip_1, tip_2], kind: point, rows: [x, y]}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, d1: -1.8, q2: 1.74, d2: 1.8}
  characteristic_length: 0.09
