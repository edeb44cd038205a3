"""``parallel-ctc export ROBOT --native FILE``: the self-contained robot file of the C++ API.

The file (parallel_ctc/hotpath/native/robot_file.py) holds the robot's Pinocchio model, closures,
actuated joints, the controller and estimator settings and the robot's experiment (reference,
plant, outcome criteria); ``parallel_ctc::Robot::load`` reads it in C++ with no Python
(docs/native-backend.md, "The C++ API"). Writing it needs no native build.
"""

from __future__ import annotations

from .common import check_output_file


def add_arguments(p):
    """(no options of its own)"""


def export(robot, path, args) -> int:
    from ..errors import InvalidInputError
    from ..hotpath.native.robot_file import FORMAT_VERSION, export_native

    out = check_output_file(path, flag="--native")
    try:
        export_native(robot, out)
    except NotImplementedError as exc:
        raise InvalidInputError(f"--native: robot '{robot.name}' is not covered by the C++ API: {exc}") from None
    print(f"wrote {out} (robot file format {FORMAT_VERSION}: {robot.n} actuators, {len(robot.closures)} closures)")
    print(f"  C++: parallel_ctc::Robot::load(\"{out}\"); build against $(parallel-ctc native-prefix)")
    return 0
