"""Every reported number with its unit: the run summary (final error, returned, closure and
estimator keys), the planner's peaks, the query commands' text and JSON, the help strings."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from parallel_ctc.simulation import SimulationResult

ROT3 = [False, False, True]  # a planar platform (x m, y m, theta rad), the 3-RPR / 3-RRR


def planar_result(final_error, rot=ROT3, meta=None, N=40, path_error=None):
    """A run of N periods that follows a planned crossing (delta -1 then +1), the platform ``path_error``
    (n,) off the origin (default on it) and ``final_error`` (n,) off it at the end."""
    n = len(final_error)
    platform = np.zeros((N, n))
    if path_error is not None:
        platform[:] = path_error
    platform[-1] = final_error
    delta = np.where(np.arange(N) < N // 2, -1.0, 1.0)
    z = np.zeros((N, n))
    m = {"desired_delta": delta, "control_period": 1e-3}
    if rot is not None:
        m["platform_is_rotation"] = list(rot)
    m.update(meta or {})
    return SimulationResult(
        robot_name="test", controller="ctc", time=np.arange(N) * 1e-3, q=z, q_a=z, qd_a=z, q_a_desired=z,
        qd_a_desired=z, error=z, platform=platform, platform_desired=np.zeros((N, n)), tau_commanded=z, tau_applied=z,
        sigma=np.zeros(N), delta=delta, delta_estimated=delta, assembly_mode=np.sign(delta).astype(int),
        assembly_mode_estimated=np.sign(delta).astype(int), closure_force=np.ones(N), internal_force=np.zeros(N),
        closure_residual=np.zeros(N), saturated=np.zeros(N, bool), meta=m)


# ------------------------------------------------------------------------------ final error, returned
def test_final_error_is_split_into_metres_and_radians():
    # the failed 3-RPR run of the issue: (0.015 m, -0.025 m, -1.404 rad) was reported as 1.4048 "m"
    s = planar_result([0.015, -0.025, -1.404]).summary()
    assert s["final_error_m"] == pytest.approx(math.hypot(0.015, 0.025), rel=1e-12)
    assert s["final_error_rad"] == pytest.approx(1.404, rel=1e-12)
    assert s["crossed"] and not s["returned"]


def test_returned_tests_positions_in_metres_and_angles_in_radians_apart():
    # 1.5 mm and 1.5 mrad: each within its 2 mm / 2 mrad tolerance (their joint norm, 2.1e-3, is not)
    res = planar_result([1.5e-3, 0.0, 1.5e-3])
    assert res.summary()["returned"]
    assert not res.summary(angle_tolerance=1e-3)["returned"]  # the angle is tested against its own tolerance
    assert not res.summary(tolerance=1e-3)["returned"]  # and the position against its own
    # an angle error is not a length: 3 mrad fails the angle test whatever the position tolerance
    assert not planar_result([0.0, 0.0, 3e-3]).summary(tolerance=1.0)["returned"]
    assert planar_result([0.0, 0.0, 3e-3]).summary(angle_tolerance=5e-3)["returned"]


def test_reached_targets_test_each_coordinate_type_against_its_tolerance():
    res = planar_result([0.0, 0.0, 0.0], path_error=[1.5e-3, 0.0, 1.5e-3])
    target = [(0.010, [0.0, 0.0, 0.0])]  # the rows within 20 ms of 10 ms are all 1.5 mm and 1.5 mrad off
    assert res.summary(target)["reached_targets"] == [True]
    assert res.summary(target, angle_tolerance=1e-3)["reached_targets"] == [False]


def test_platform_without_angles_has_no_final_error_rad_and_old_logs_say_so():
    s = planar_result([3e-4, 4e-4], rot=[False, False]).summary()
    assert s["final_error_m"] == pytest.approx(5e-4) and s["final_error_rad"] is None and s["returned"]
    # a log from before platform_is_rotation was recorded: every coordinate counted as a length, as before
    old = planar_result([0.015, -0.025, -1.404], rot=None)
    assert old.platform_is_rotation.tolist() == [False] * 3
    s = old.summary()
    assert s["final_error_m"] == pytest.approx(np.linalg.norm([0.015, -0.025, -1.404])) and s["final_error_rad"] is None


def test_summary_unit_keys_for_closure_and_estimator_figures():
    s = planar_result([0.0, 0.0, 0.0], meta={"closure_row_is_rotation": [False] * 4}).summary()
    assert (s["closure_force_unit"], s["closure_residual_unit"], s["max_estimate_residual_unit"]) == ("N", "m", "m")
    assert "dimensionless" in s["estimator_band_unit"] and s["max_estimate_error_unit"] == "m"
    # a weld closure (frame rows rx ry rz): moments in N m and angular gaps in rad beside the forces and gaps
    s = planar_result([0.0, 0.0, 0.0], meta={"closure_row_is_rotation": [False, False, True]}).summary()
    assert (s["closure_force_unit"], s["closure_residual_unit"]) == ("N|N m", "m|rad")
    s = planar_result([0.0, 0.0, 0.0], meta={"closure_row_is_rotation": [True, True]}).summary()
    assert (s["closure_force_unit"], s["closure_residual_unit"]) == ("N m", "rad")


def test_estimate_error_split_by_coordinate_type():
    res = planar_result([0.0, 0.0, 0.0])
    res.platform_estimated = res.platform.copy()
    res.platform_estimated[3] += [3e-3, 4e-3, 0.2]  # 5 mm and 0.2 rad off, outside the band
    s = res.summary()
    assert s["max_estimate_error"] == pytest.approx(5e-3) and s["max_estimate_error_rad"] == pytest.approx(0.2)
    assert s["max_estimate_error_outside_band"] == pytest.approx(5e-3)
    assert s["max_estimate_error_outside_band_rad"] == pytest.approx(0.2)
    # a spherical platform (angles only): no estimate error in metres (it was 0, a norm over nothing)
    sph = planar_result([0.0, 0.0, 0.0], rot=[True] * 3)
    sph.platform_estimated = sph.platform + 0.1
    s = sph.summary()
    assert s["max_estimate_error"] is None and s["max_estimate_error_rad"] == pytest.approx(0.1 * math.sqrt(3))


def test_a_run_records_what_its_units_are_read_from(fivebar, paper):
    from parallel_ctc.control import ControllerConfig, Reference, make_controller
    from parallel_ctc.simulation import PlantConfig, simulate

    _, js = paper
    ctrl = make_controller("overconstraint_free", fivebar, Reference.from_joint_trajectory(js),
                           ControllerConfig.critically_damped(2, 40.0))
    res = simulate(fivebar, ctrl, js, config=PlantConfig(), duration=0.01)
    assert res.meta["platform_is_rotation"] == [False, False]
    assert res.meta["closure_row_is_rotation"] == [False] * 4  # two point closures, rows x y: N and m
    s = res.summary()
    assert s["final_error_rad"] is None and s["final_error_m"] == pytest.approx(
        np.linalg.norm(res.platform[-1] - res.platform_desired[-1]))
    assert (s["closure_force_unit"], s["closure_residual_unit"]) == ("N", "m")


# ------------------------------------------------------------------------------ planner peaks
def test_peak_figures_split_translation_and_rotation():
    from parallel_ctc.planning.verify import peak_figures

    XD = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, -7.0]])
    XDD = np.array([[0.0, 1.0, 2.0], [6.0, 8.0, 0.0]])
    f = peak_figures(SimpleNamespace(platform_is_rotation=np.array(ROT3)), XD, XDD)
    assert f["peak_speed_m_s"] == 5.0 and f["peak_angular_rate_rad_s"] == 7.0
    assert f["peak_acceleration_m_s2"] == 10.0 and f["peak_angular_acceleration_rad_s2"] == 2.0
    assert "peak_speed" not in f and "peak_acceleration" not in f  # no norm over m and rad together
    f = peak_figures(SimpleNamespace(platform_is_rotation=np.array([False, False])), XD[:, :2], XDD[:, :2])
    assert f["peak_speed"] == f["peak_speed_m_s"] == 5.0 and f["peak_speed_unit"] == "m/s"
    assert f["peak_acceleration"] == 10.0 and f["peak_acceleration_unit"] == "m/s^2"
    assert f["peak_angular_rate_rad_s"] is None
    f = peak_figures(SimpleNamespace(platform_is_rotation=np.array([True, True])), XD[:, :2], XDD[:, :2])
    assert f["peak_speed"] == 5.0 and f["peak_speed_unit"] == "rad/s" and f["peak_speed_m_s"] is None


def test_plan_info_peaks_of_a_rotation_crossing_are_in_rad(rrr):
    from parallel_ctc.planning import plan_crossing

    plan = plan_crossing(rrr, [(0.0, [0, 0, 0.3], "rest"), (0.6, [0, 0, 0.64], "cross"), (1.2, [0, 0, 0.95], "rest")])
    info = plan.info
    tt = np.linspace(0.0, 1.2, 4001)
    X = plan.trajectory.evaluate(tt, order=2)
    assert info["peak_angular_rate_rad_s"] == pytest.approx(np.max(np.abs(X[:, 1, 2])), rel=1e-12)
    assert info["peak_speed_m_s"] < 1e-9  # a pure rotation of the platform
    assert "peak_speed" not in info and "peak_acceleration" not in info
    # the printed line names each unit
    from parallel_ctc.cli.runs import peak_keys, peak_text

    txt = peak_text(info)
    assert "rad/s," in txt and "rad/s^2" in txt and " m/s" in txt and "m and rad" not in txt
    assert set(peak_keys(info)) == {"peak_speed_m_s", "peak_acceleration_m_s2", "peak_angular_rate_rad_s",
                                    "peak_angular_acceleration_rad_s2"}


def test_plan_info_peaks_of_the_paper_path_keep_peak_speed_in_m_s(paper):
    plan, _ = paper
    info = plan.info
    assert info["peak_speed"] == info["peak_speed_m_s"] and info["peak_speed_unit"] == "m/s"
    assert info["peak_acceleration"] == info["peak_acceleration_m_s2"] and info["peak_angular_rate_rad_s"] is None


# ------------------------------------------------------------------------------ help strings
def _help(capsys, *argv):
    from parallel_ctc.cli import main

    with pytest.raises(SystemExit):
        main([*argv, "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_help_strings_that_depend_on_the_actuator_type_say_so(capsys):
    eta = _help(capsys, "simulate")
    assert "N m on a revolute actuator, N on a prismatic one" in eta and "eta (N m)" not in eta
    noise = _help(capsys, "campaign")
    assert "encoder noise, added to q_a (rad on a revolute motor, m on a prismatic one)" in noise
    modes = _help(capsys, "modes")
    assert "rad on a revolute actuator, m on a prismatic one" in modes


def test_plant_config_encoder_units_per_actuator_type():
    from parallel_ctc.simulation import PlantConfig

    doc = " ".join(PlantConfig.__doc__.split())
    assert "in rad on a revolute actuator and in m on a prismatic one" in doc


# ------------------------------------------------------------------------------ kinematics, dynamics, modes
def _run(capsys, *argv):
    from parallel_ctc.cli import main

    code = main(list(argv))
    return code, capsys.readouterr().out


def test_kinematics_text_and_json_carry_units(capsys):
    code, out = _run(capsys, "kinematics", "3rrr", "--platform", "0", "0", "0.3")
    assert code == 0
    assert "platform: [0.  0.  0.3] (m, m, rad)" in out and "actuated:" in out and "(rad, rad, rad)" in out
    assert "J_inv: (every entry in rad/m" not in out  # 3-RRR: rad/m towards x, y and rad/rad towards theta
    assert "rad/rad" in out and "delta:" in out and "(dimensionless)" in out
    code, out = _run(capsys, "kinematics", "3rrr", "--platform", "0", "0", "0.3", "--json")
    u = json.loads(out)["units"]
    assert u["platform"] == ["m", "m", "rad"] and u["actuated"] == ["rad"] * 3
    assert u["J_inv"][0] == ["rad/m", "rad/m", "rad/rad"] and u["q"] == ["rad"] * 6 + ["m", "m", "rad"]


def test_dynamics_text_and_json_carry_units(capsys):
    argv = ["dynamics", "3rrr", "--platform", "0", "0", "0.3", "--platform-velocity", "0", "0", "1",
            "--platform-acceleration", "0", "0", "0"]
    code, out = _run(capsys, *argv)
    assert code == 0
    assert "(N m, N m, N m)" in out and "w_p:" in out and "(N, N, N m)" in out and "rad/s^2" in out
    assert "criterion t_s^T w_p (9):" in out and out.split("criterion t_s^T w_p (9):")[1].split()[1] == "N"
    u = json.loads(_run(capsys, *argv, "--json")[1])["units"]
    assert u["tau"] == ["N m"] * 3 and u["w_p"] == ["N", "N", "N m"] and u["actuated_velocity"] == ["rad/s"] * 3


def test_dynamics_units_on_prismatic_actuators(capsys):
    from parallel_ctc.cli.queries import dynamics_units

    robot = SimpleNamespace(platform_is_rotation=np.array([False, False, True]), actuated_is_prismatic=np.array([True] * 3))
    u = dynamics_units(robot, t_s=[0.0, 0.6, 0.8])
    assert u["tau"] == ["N"] * 3 and u["actuated"] == ["m"] * 3 and u["M"][0][0] == "N/(m/s^2)"
    assert u["criterion"] == "N|N m"  # t_s mixes a length and an angle direction
    assert dynamics_units(robot, t_s=[0.0, 0.0, 1.0])["criterion"] == "N m"


def test_modes_text_and_json_carry_units(capsys):
    code, out = _run(capsys, "modes", "fivebar", "--actuated", "1.9", "1.2")
    assert code == 0 and "(rad, rad)" in out and "platform in (m, m)" in out
    d = json.loads(_run(capsys, "modes", "fivebar", "--actuated", "1.9", "1.2", "--json")[1])
    assert d["units"]["platform"] == ["m", "m"] and d["units"]["actuated"] == ["rad", "rad"]
