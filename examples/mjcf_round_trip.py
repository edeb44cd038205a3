"""Export a robot to MuJoCo's MJCF and read it back as a ParallelRobot (needs the mujoco extra).

Shows ``export_mjcf`` (the tree as bodies and joints, each loop closure as a ``connect``
equality, the motors as actuators, and a YAML sidecar beside the file with the platform,
reference pose and singularity thresholds) and ``load_robot("robot.xml")`` (the import), then
checks that both robots give the same J_inv at the reference pose. Without ``mujoco``
(``pip install ".[mujoco]"``) it says so and exits with status 0. Takes about 3 s.
Run: ``python examples/mjcf_round_trip.py``
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import parallel_ctc as pc

try:
    import mujoco
except ImportError:
    print("skipped: mujoco is not installed (pip install \".[mujoco]\")")
    sys.exit(0)

from parallel_ctc.mjcf import export_mjcf

robot = pc.load_robot("fivebar")
with tempfile.TemporaryDirectory() as tmp:
    path = Path(tmp) / "fivebar.xml"
    export_mjcf(robot, path)                       # fivebar.xml + fivebar.yaml (the sidecar)
    mj = mujoco.MjModel.from_xml_path(str(path))   # MuJoCo itself reads the file
    print(f"exported {path.name}: {mj.nbody - 1} bodies, {mj.neq} closures, {mj.nu} actuators")

    back = pc.load_robot(path)                     # the import
    data, data_back = robot.create_data(), back.create_data()
    J = pc.analyze(robot, data, robot.q_ref).J_inv
    J_back = pc.analyze(back, data_back, back.q_ref).J_inv
    print(f"imported {back.name}: n={back.n} actuated={back.actuated_joints} "
          f"max |J_inv - J_inv(import)| = {np.abs(J - J_back).max():.1e}")
