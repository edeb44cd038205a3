# The left leg of Agility Robotics' Cassie, read from example-robot-data's cassie_v2.sdf
# (pip install "parallel_ctc[robots]"); see README.md beside this file and docs/robot-format.md
# ("SDF import"). The pelvis (the model's first link) is fixed to the world at its pose.
name: cassie_leg
sdf: {package: example-robot-data, path: robots/cassie_description/robots/cassie_v2.sdf}
links: [pelvis, left-hip-roll, left-hip-yaw, left-hip-pitch, left-achilles-rod, left-knee, left-shin,
        left-tarsus, left-heel-spring, left-foot-crank, left-plantar-rod, left-foot]
# the shin and heel springs (spring_stiffness 1500 and 1250 N m/rad) held rigid at their rest angle 0
rigid: [left-knee-shin-joint, left-tarsus-spring-joint]
# the hinge end of each rod also tilts (about the normal to the hinge and the rod), so that each rod
# constrains a distance only, as a rod with two ball ends: with the springs rigid, the SDF's achilles
# loop of three hinges (one tilted 4.3 deg) and a ball cannot move, and its plantar loop of parallel
# hinges and a ball keeps a redundant out-of-plane row
tilting_hinges: [left-achilles-spring-joint, left-crank-rod-joint]
# the 5 motors (hip roll, yaw, pitch, knee, toe), in this order
actuated: [left-roll-op, left-yaw-op, left-pitch-op, left-knee-op, left-foot-op]
# the foot: its origin (m) and the direction of its x axis (ry, rz: Ry(ry) Rz(rz), rad); the spin
# about that axis follows from the mechanism
platform: {frame: left-foot, coordinates: [x, y, z, ry, rz]}
reference:
  # knee bent 1 rad, toe at -1.5 rad (inside the SDF's limits; the SDF's zero pose has the toe at 0,
  # outside them, where the plantar four-bar's two assembly branches meet)
  seed: {left-pitch-op: 0.3, left-knee-op: -1.0, left-shin-tarsus-joint: 1.0, left-achilles-spring-joint: -1.0,
         left-foot-op: -1.5, left-tarsus-crank-joint: -1.5, left-crank-rod-joint: 1.5}
  characteristic_length: 0.3
