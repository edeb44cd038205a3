"""Add a robot from a URDF tree and a closure YAML, then load, check and analyse it.

Shows the description format (docs/robot-format.md): the example copies the five-bar's URDF
(the virtual tree: two legs from the base and the platform on its own x, y slider joints) into a
temporary folder, writes the closure YAML beside it (actuated joints, platform joints, the two
point closures, a reference pose, the singularity thresholds), loads it with ``load_robot`` and
prints what was understood. Takes about 2 s.  Run: ``python examples/add_robot.py``
"""

import shutil
import tempfile
from pathlib import Path

import parallel_ctc as pc

CLOSURES = """\
name: my_fivebar
urdf: my_fivebar.urdf
actuated: [q1, q2]               # motors, in q_a order
platform: {joints: [x, y]}       # the platform body's joints: coordinates x = (x, y)
closures:                        # each leg tip must meet the platform
  - {name: C1, frames: [tip_1, platform], kind: point, rows: [x, y]}
  - {name: C2, frames: [tip_2, platform], kind: point, rows: [x, y]}
reference:
  platform: [0.0, 0.15]          # closed by the inverse geometry at load time
  seed: {q1: 1.4, d1: -1.8, q2: 1.74, d2: 1.8}   # picks the working mode
  characteristic_length: 0.09    # L (m) of the dimensionless delta
singularity: {eps: 0.03, alpha: 4.0}
actuator_limits: [8, 8]          # N m
workspace: {lower: [-0.2, -0.2], upper: [0.2, 0.2]}
"""

with tempfile.TemporaryDirectory() as tmp:
    folder = Path(tmp)
    shutil.copy(pc.load_robot("fivebar").urdf_path, folder / "my_fivebar.urdf")
    (folder / "my_fivebar.yaml").write_text(CLOSURES)

    robot = pc.load_robot(folder / "my_fivebar.yaml")   # or the .urdf, or the folder
    data = robot.create_data()
    print(f"loaded {robot.name}: n={robot.n} actuated={robot.actuated_joints} "
          f"closure rows={robot.nc} passive={robot.passive_joints}")
    residual = pc.closure_residual(robot, data, robot.q_ref)
    print(f"reference closed: max |Phi| = {abs(residual).max():.1e} m")
    rep = pc.analyze(robot, data, robot.q_ref)
    print(f"reference: singularity={rep.singularity} delta={rep.delta:.4f} assembly_mode={rep.assembly_mode}")
