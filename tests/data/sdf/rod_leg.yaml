# Test fixture: the rod-driven leg of rod_leg.sdf; the platform is the foot point in the xz plane.
sdf: rod_leg.sdf
actuated: [hip_motor, knee_motor]
platform: {frame: foot, coordinates: [x, z]}
reference:
  characteristic_length: 0.3
