"""Simulated identification experiments: the log a true robot (a perturbed plant) writes along an
excitation trajectory, and the true base parameters to compare an estimate with.

The true robot is the nominal one with every body's mass and rotational inertia and every motor's
friction scaled by its own factor drawn uniformly in ``[1 - spread, 1 + spread]``
(:class:`~parallel_ctc.simulation.PlantConfig` ``mass_scales``, ``inertia_scales``,
``motor_friction_scales``), read through quantised encoders: ``bits`` per turn of the motor, so the
quantum is ``2 pi / 2^bits`` rad on a revolute actuator and ``lead / 2^bits`` m on a prismatic one
driven by a screw of ``lead`` m per turn (default 0.01 m: 1.5e-7 m at 16 bits; the same number as
the revolute quantum, 9.6e-5 m, would be a 96 um linear scale, and on the slow 6-UPS excitation its
noise differentiated twice is 30 % of the torque); its log carries the applied torques plus a
Gaussian noise of ``torque_noise`` times each joint's peak torque.
"""

from __future__ import annotations

import numpy as np

from ..control import ControllerConfig, Reference, make_controller
from ..logs import RunLog, log_from_result
from ..simulation import PlantConfig, body_names, perturbed_model, simulate

__all__ = ["true_plant_config", "simulated_log", "true_robot"]


def true_plant_config(robot, *, spread=0.3, bits=16, lead=0.01, seed=0) -> PlantConfig:
    """A :class:`PlantConfig` of a true robot perturbed by +-``spread`` per body and motor (module docstring)."""
    rng = np.random.default_rng(seed)
    quantum = None
    if bits is not None:
        quantum = (lead if bool(np.all(robot.actuated_is_prismatic)) else 2 * np.pi) / 2 ** bits
    nb = len(body_names(robot))
    return PlantConfig(inertia_scale=1.0, friction_scale=1.0,
                       mass_scales=tuple(rng.uniform(1 - spread, 1 + spread, nb)),
                       inertia_scales=tuple(rng.uniform(1 - spread, 1 + spread, nb)),
                       motor_friction_scales=tuple(rng.uniform(1 - spread, 1 + spread, robot.n)),
                       encoder_resolution=quantum, seed=seed)


def true_robot(robot, config: PlantConfig):
    """The robot on the plant's true model (its perturbed inertias and friction)."""
    return robot.with_model(perturbed_model(robot, config=config))


def simulated_log(robot, trajectory, config: PlantConfig, *, torque_noise=0.01, seed=0, omega=40.0):
    """(log, result): the computed-torque controller (on the nominal model, gain ``omega`` rad/s) tracks the
    :class:`~parallel_ctc.planning.JointTrajectory` on the plant ``config``; the log (a :class:`RunLog`) holds
    the measured positions and the applied torques plus noise (module docstring). ``result.failure`` set
    means the run stopped early."""
    ctrl = make_controller("ctc", robot, Reference.from_joint_trajectory(trajectory),
                           ControllerConfig.critically_damped(robot.n, omega=omega))
    res = simulate(robot, ctrl, trajectory, config=config)
    log = log_from_result(robot, res)
    rng = np.random.default_rng(seed + 7919)
    tau = log.tau + rng.normal(0.0, 1.0, log.tau.shape) * (torque_noise * np.max(np.abs(log.tau), axis=0))
    return RunLog(t=log.t, joints=log.joints, q=log.q, tau=tau, qd=log.qd, units=log.units), res
