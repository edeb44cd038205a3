# Test fixture: the built-in five-bar as SDF (fivebar.sdf); same reference, thresholds and workspace.
sdf: fivebar.sdf
name: fivebar_sdf
actuated: [q1, q2]
platform: {frame: effector, coordinates: [x, y]}
reference:
  platform: [0.0, 0.15]
  characteristic_length: 0.09
singularity: {eps: 0.03, alpha: 4.0}
workspace: {lower: [-0.2, -0.2], upper: [0.2, 0.2]}
