"""parallel_ctc: modelling and controlling parallel robots through Type-2 singularities.

Built on Pinocchio; equation numbers are those of "Controlling Parallel Robots during Singular
Assembly Mode Changing". The whole pipeline is here, one import away::

    import parallel_ctc as pc

    robot = pc.load_robot("fivebar")                 # URDF tree + closure YAML (description)
    data = robot.create_data()                        # scratch + the hot-path kernels (backend=)
    q = pc.inverse_geometry(robot, data, x)           # geometry: IGM, FGM, assembly modes
    rep = pc.analyze(robot, data, q)                  # kinematics: A, B, J_inv, delta, t_s (eq. 3, 7)
    plan = pc.paper_trajectory(robot)                 # planning: criterion (9) at the crossings
    js = plan.sample(times)
    ctrl = pc.make_controller("overconstraint_free", robot, pc.Reference.from_joint_trajectory(js),
                              pc.ControllerConfig.critically_damped(robot.n))   # control: (20)-(27)
    res = pc.simulate(robot, ctrl, js)                # simulation: the closed loop on the plant
    rep = pc.replay_log(robot, pc.read_log("run.csv", robot))  # logs in: a recorded run through the estimator
    camp = pc.run_campaign(robot="fivebar", runs=8)   # campaign: Monte Carlo on Dask (imported lazily)

Algorithms follow Pinocchio's convention ``algo(robot, data, ...)``. The subpackages hold the rest:
:mod:`~parallel_ctc.description`, :mod:`~parallel_ctc.geometry`, :mod:`~parallel_ctc.kinematics`,
:mod:`~parallel_ctc.dynamics`, :mod:`~parallel_ctc.planning`, :mod:`~parallel_ctc.control`,
:mod:`~parallel_ctc.simulation`, :mod:`~parallel_ctc.campaign`, :mod:`~parallel_ctc.viz`.
"""

from . import errors
from .control import CONTROLLERS, ControllerConfig, Reference, make_controller
from .description import IdleMotion, ParallelRobot, RobotData, builtin_robots, load_robot
from .dynamics import criterion, general_model, inverse_dynamics, projector_G, simplified_model, wrenches
from .errors import *  # noqa: F401,F403
from .geometry import (
    assembly_mode,
    assembly_modes,
    closure_jacobian,
    closure_residual,
    continuation,
    forward_geometry,
    inverse_geometry,
    working_mode,
    working_modes,
)
from .hotpath import BACKENDS
from .kinematics import KinematicsReport, analyze
from .logs import RunLog, read_log, write_log
from .planning import CrossingPlan, JointTrajectory, Waypoint, paper_trajectory, plan_crossing
from .simulation import Plant, PlantConfig, SimulationResult, simulate
from .replay import ReplayResult, replay_log
from .streaming import Estimate, StreamingEstimator

#: names imported on first use (the campaign needs Dask, slow to import)
_LAZY = {"run_campaign": "campaign", "Perturbation": "campaign", "CampaignResult": "campaign"}

__all__ = [
    # description
    "IdleMotion", "ParallelRobot", "RobotData", "builtin_robots", "load_robot", "BACKENDS",
    # geometry and kinematics
    "assembly_mode", "assembly_modes", "closure_jacobian", "closure_residual", "continuation", "forward_geometry",
    "inverse_geometry", "working_mode", "working_modes", "KinematicsReport", "analyze",
    # dynamics
    "criterion", "general_model", "inverse_dynamics", "projector_G", "simplified_model", "wrenches",
    # planning, control, simulation, campaign
    "CrossingPlan", "JointTrajectory", "Waypoint", "paper_trajectory", "plan_crossing",
    "CONTROLLERS", "ControllerConfig", "Reference", "make_controller",
    "Plant", "PlantConfig", "SimulationResult", "simulate",
    # logs in: the estimator over recorded encoders, streaming and offline
    "Estimate", "StreamingEstimator", "replay_log", "ReplayResult",
    # run logs (real or simulated)
    "RunLog", "read_log", "write_log",
    "run_campaign", "Perturbation", "CampaignResult",
] + errors.__all__

__version__ = "0.1.0"


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'parallel_ctc' has no attribute {name!r}")
