"""parallel_ctc: modelling and controlling parallel robots through Type-2 singularities.

Built on Pinocchio. A robot is a URDF tree plus loop-closure constraints
(:func:`load_robot`); :mod:`parallel_ctc.geometry` closes it, :mod:`parallel_ctc.kinematics`
gives A, B, J_inv and the singularity report (eq. 3, 7 of Bouzid/Briot et al.,
"Controlling Parallel Robots during Singular Assembly Mode Changing").
"""

from .description import IdleMotion, ParallelRobot, RobotData, builtin_robots, load_robot
from . import errors
from .errors import *  # noqa: F401,F403
from .geometry import (
    assembly_modes,
    closure_jacobian,
    closure_residual,
    continuation,
    inverse_geometry,
    working_mode,
    working_modes,
)
from .kinematics import KinematicsReport, analyze, assembly_mode, forward_geometry

__all__ = [
    "IdleMotion", "ParallelRobot", "RobotData", "builtin_robots", "load_robot",
    "assembly_modes", "closure_jacobian", "closure_residual", "continuation", "forward_geometry",
    "inverse_geometry", "working_mode", "working_modes", "KinematicsReport", "analyze", "assembly_mode",
] + errors.__all__

__version__ = "0.1.0"
