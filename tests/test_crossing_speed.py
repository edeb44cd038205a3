"""The crossing speed is reported per unit (kinematics.platform_speed): m/s over the translational
platform coordinates, rad/s over the angles, never one norm over both. One function feeds the
`simulate`/`demo` crossings (cli.runs.crossing_info) and the campaign's plans (SampledPlan).

The 6-UPS reference crossing is a yaw rotation at constant height: its translational speed is ~0
and its angular rate is the yaw rate, checked here against a central difference of the planned
yaw; the five-bar has no angle (no angular rate); a mixed robot reports both.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parallel_ctc import load_robot
from parallel_ctc.campaign import sample_plans
from parallel_ctc.cli.campaign import plan_line
from parallel_ctc.cli.runs import crossing_info, crossing_lines
from parallel_ctc.errors import InvalidInputError
from parallel_ctc.kinematics import platform_speed
from parallel_ctc.planning import paper_trajectory

from conftest import reference_case

GS_TRAJ = Path(__file__).resolve().parents[1] / "robots" / "gough_stewart" / "crossing.yaml"


def _gs():
    """The 6-UPS and its plan of GS_TRAJ: the reference crossing's (shared with test_spatial_crossings),
    which plans that file with every limit checked, as load_trajectory_file does."""
    robot, ref, plan, _ = reference_case("gough_stewart")
    # the same file (the installed package's copy when not installed in place)
    assert ref.trajectory_path.read_bytes() == GS_TRAJ.read_bytes() and not ref.waive_limits
    return robot, plan


def _central_difference(traj, t, h=1e-5):
    return (traj.evaluate(t + h, 0)[0] - traj.evaluate(t - h, 0)[0]) / (2 * h)


def test_platform_speed_splits_metres_from_radians():
    gs, rrr, fb = load_robot("gough_stewart"), load_robot("3rrr"), load_robot("fivebar")
    # mixed robots: both parts, each the norm of its own components (3-4-5 triangles)
    assert platform_speed(rrr, [0.3, 0.4, 2.0]) == pytest.approx((0.5, 2.0), rel=1e-15)
    assert platform_speed(gs, [0.0, 0.3, 0.4, 0.6, 0.0, 0.8]) == pytest.approx((0.5, 1.0), rel=1e-15)
    # a pure rotation has no linear speed, a pure translation no angular rate on a mixed robot: 0, not None
    assert platform_speed(gs, [0, 0, 0, 0, 0, -2.0]) == (0.0, 2.0)
    assert platform_speed(rrr, [1.0, 0.0, 0.0]) == (1.0, 0.0)
    # the five-bar has no angle: no angular rate at all
    assert platform_speed(fb, [0.3, -0.4]) == (pytest.approx(0.5, rel=1e-15), None)


@pytest.mark.parametrize("xd, what", [([1.0, 2.0, 3.0], "3 values"), ([1.0, float("nan")], "nan"), ("fast", "str")])
def test_platform_speed_refuses_bad_velocities(xd, what):
    with pytest.raises(InvalidInputError, match="xd") as e:
        platform_speed(load_robot("fivebar"), xd)
    assert "platform velocity" in str(e.value), (what, str(e.value))


@pytest.mark.slow  # the 6-UPS reference plan (shared), then the campaign plans the same file again
def test_six_ups_yaw_crossing_is_reported_in_rad_per_s():
    robot, plan = _gs()
    (c,) = crossing_info(robot, plan)
    t = c["t"]
    v = _central_difference(plan.trajectory, t)  # independent of the planner's own crossing_velocity
    assert abs(v[5]) > 1.0  # the crossing is a yaw rotation ...
    assert np.all(np.abs(v[:5]) < 1e-2)  # ... at a nearly fixed position and tilt
    assert c["angular_rate_rad_s"] == pytest.approx(float(np.linalg.norm(v[3:])), rel=1e-6)
    assert c["speed_m_s"] == pytest.approx(float(np.linalg.norm(v[:3])), rel=1e-4, abs=1e-9)
    assert c["speed_m_s"] < 1e-2 < 1.0 < c["angular_rate_rad_s"]
    (line,) = crossing_lines(robot, plan)
    assert "(m, m, m, rad, rad, rad)" in line
    lin = float(line.split("crossing speed ")[1].split(" m/s")[0])
    ang = float(line.split("angular rate ")[1].split(" rad/s")[0])
    assert lin == pytest.approx(c["speed_m_s"], rel=1e-3) and ang == pytest.approx(c["angular_rate_rad_s"], rel=1e-3)

    # the campaign's plan (the file planned again): the same two numbers, printed with their units
    (sp,) = sample_plans(robot, trajectory=str(GS_TRAJ))
    p = sp.describe(robot)
    assert p["crossing_speed_m_s"] == pytest.approx([c["speed_m_s"]], rel=1e-6)
    assert p["crossing_angular_rate_rad_s"] == pytest.approx([c["angular_rate_rad_s"]], rel=1e-9)
    assert p["coordinate_units"] == ["m", "m", "m", "rad", "rad", "rad"]
    out = plan_line(p)
    assert f"speed {c['speed_m_s']:.3f} m/s" in out and f"angular rate {c['angular_rate_rad_s']:.3f} rad/s" in out
    assert "(m, m, m, rad, rad, rad)" in out


def test_five_bar_crossing_is_reported_in_m_per_s_only():
    robot = load_robot("fivebar")
    plan = paper_trajectory(robot)
    info = crossing_info(robot, plan)
    assert [c["t"] for c in info] == [0.3, 0.5]
    for c in info:
        v = _central_difference(plan.trajectory, c["t"])
        assert c["speed_m_s"] == pytest.approx(math.hypot(*v), rel=1e-6) and 1.0 < c["speed_m_s"] < 1.5
        assert c["angular_rate_rad_s"] is None
    for line in crossing_lines(robot, plan):
        assert line.endswith(" m/s") and "rad/s" not in line and "angular" not in line
    (sp,) = sample_plans(robot)
    p = sp.describe(robot)
    assert p["crossing_speed_m_s"] == pytest.approx([c["speed_m_s"] for c in info], rel=1e-12)
    assert p["crossing_angular_rate_rad_s"] == [None, None]
    out = plan_line(p)
    assert out.endswith(" m/s") and "(m, m)" in out and "rad" not in out
