"""The plans a campaign runs: one per crossing duration, computed once by the driver and sampled
on the control grid (:class:`SampledPlan`, picklable), so that a worker only simulates."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..kinematics import platform_speed
from ..paper import PAPER_TARGETS
from ..planning import paper_trajectory, plan_crossing
from ..trajectory_file import load_trajectory_file

__all__ = ["SampledPlan", "sample_plans"]


@dataclass
class SampledPlan:
    """A plan sampled on the control grid, what a worker needs (picklable, no Pinocchio objects).

    ``trajectory``: :class:`~parallel_ctc.planning.JointTrajectory`; ``targets``: [(t s, x)] rest
    points the platform must reach; ``duration`` s; ``crossing_points`` (m and rad); per crossing,
    ``crossing_speed_m_s`` the translational speed (m/s) and ``crossing_angular_rate_rad_s`` the
    angular rate (rad/s) of the planned crossing velocity (:func:`~parallel_ctc.kinematics.platform_speed`;
    None where the platform has no such coordinate).
    """

    duration: float
    trajectory: object
    targets: list
    crossing_points: list = field(default_factory=list)
    crossing_speed_m_s: list = field(default_factory=list)
    crossing_angular_rate_rad_s: list = field(default_factory=list)

    def describe(self, robot) -> dict:
        """The plan's entry of ``CampaignResult.plans``: ``duration`` (s), ``crossing_points``,
        ``coordinate_units`` ("m" or "rad" per platform coordinate), ``crossing_speed_m_s`` (m/s)
        and ``crossing_angular_rate_rad_s`` (rad/s), one value per crossing."""
        return {"duration": self.duration, "crossing_points": self.crossing_points,
                "coordinate_units": ["rad" if r else "m" for r in robot.platform_is_rotation],
                "crossing_speed_m_s": self.crossing_speed_m_s,
                "crossing_angular_rate_rad_s": self.crossing_angular_rate_rad_s}


def _scaled_plan(robot, plan, duration):
    T = float(plan.trajectory.times[-1])
    if abs(duration - T) <= 1e-12 * max(1.0, T):
        return plan
    s = duration / T
    wps = [(w.t * s, np.asarray(w.x), w.kind) for w in plan.waypoints]
    return plan_crossing(robot, wps, criterion=plan.criterion_mode if plan.criterion_mode in
                         ("acceleration", "wrench") else "auto")


def sample_plans(robot, *, durations=None, trajectory=None, control_period=1e-3) -> list:
    """One :class:`SampledPlan` per duration: the paper's trajectory (``trajectory=None``, five-bar)
    or a trajectory file (docs/trajectory-format.md) with its times scaled to each duration."""
    out = []
    if trajectory is None:
        for T in (durations or (0.8,)):
            plan = paper_trajectory(robot, duration=T)
            out.append((plan, PAPER_TARGETS(T)))
    else:
        base = load_trajectory_file(robot, trajectory)
        for T in (durations or (float(base.trajectory.times[-1]),)):
            plan = _scaled_plan(robot, base, T)
            out.append((plan, [(float(w.t), np.asarray(w.x).tolist()) for w in plan.waypoints if w.kind == "rest"]))
    plans = []
    for plan, targets in out:
        T = float(plan.trajectory.times[-1])
        js = plan.sample(np.arange(0.0, T + 1e-9, control_period))
        speeds = [platform_speed(robot, v) for v in plan.info.get("crossing_velocity", [])]
        plans.append(SampledPlan(duration=T, trajectory=js, targets=targets,
                                 crossing_points=[np.asarray(p).tolist() for p in plan.info.get("crossing_points", [])],
                                 crossing_speed_m_s=[lin for lin, _ in speeds],
                                 crossing_angular_rate_rad_s=[ang for _, ang in speeds]))
    return plans
