# The DexTAR five-bar in Gepetto's example-parallel-robots convention (closed_loop, type,
# name_mot): one 3d loop between the two leg tips. The planar loop's z row vanishes
# identically and is dropped at load time; the platform point is a virtual platform on
# frame tip_1.
closed_loop: [[tip_1, tip_2]]
type: ['3D']
name_mot: [q1, q2]
urdf: fivebar_legs.urdf
platform: {frame: tip_1, coordinates: [x, y]}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, d1: -1.8, q2: 1.74, d2: 1.8}
  characteristic_length: 0.09
