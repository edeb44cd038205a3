"""Robot descriptions: loading, the Gepetto convention, the virtual platform, and every
validation error (exception type and message), from the small files under tests/data/."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import parallel_ctc as pc
from conftest import DATA


def load(name):
    return pc.load_robot(DATA / name)


def test_builtin_robots_by_name():
    assert set(pc.builtin_robots()) >= {"fivebar", "3rrr", "gough_stewart"}
    r = pc.load_robot("fivebar")
    assert r.actuated_joints == ("q1", "q2") and r.platform_joints == ("x", "y")
    assert (r.n, r.m, r.nc) == (2, 2, 4)


def test_load_by_urdf_path_finds_the_yaml_beside_it():
    r = pc.load_robot(pc.description.robots_dir() / "urdf" / "3rrr.urdf")
    assert r.name == "3rrr" and (r.n, r.m, r.nc) == (3, 3, 6)


def test_sizes_of_the_gough_stewart():
    r = pc.load_robot("gough_stewart")
    assert (r.n, r.m, r.nc) == (6, 12, 18) and r.free_flyer


def test_valid_template_loads():
    r = load("ok_fivebar.yaml")
    assert_allclose(r.platform_coordinates(r.q_ref), [0.0, 0.15], atol=1e-12)


# ------------------------------------------------------------------------ validation errors
CASES = [
    # file, exception type, message fragments
    ("no_such_file.yaml", pc.RobotNotFoundError, ["no_such_file.yaml", "does not exist"]),
    ("missing_urdf.yaml", pc.RobotNotFoundError, ["no_such_robot.urdf", "does not exist", "fix the 'urdf' key"]),
    ("malformed.yaml", pc.DescriptionError, ["malformed.yaml", "malformed YAML", "line 4", "fix the syntax"]),
    ("unknown_key.yaml", pc.DescriptionError, ["unknown keys ['actuators']", "valid keys", "'actuated'"]),
    ("unknown_joint.yaml", pc.UnknownNameError, ["unknown joint 'q3'", "valid joints", "'q1'", "'d2'", "'y'"]),
    ("unknown_frame.yaml", pc.UnknownNameError, ["unknown frame 'platfrom'", "valid frames", "'platform'", "'tip_2'"]),
    ("actuated_planar.yaml", pc.DescriptionError, ["'slide'", "JointModelPlanar with 3 DoF", "must be 1-DoF", "split a planar"]),
    ("actuated_floating.yaml", pc.DescriptionError, ["'float'", "JointModelFreeFlyer with 6 DoF", "must be 1-DoF"]),
    ("duplicate_closure.yaml", pc.DescriptionError, ["duplicate closure", "'platform'", "'tip_1'", "remove one"]),
    ("self_closure.yaml", pc.DescriptionError, ["closure #2", "ties frame 'tip_2' to itself"]),
    ("bad_row.yaml", pc.DescriptionError, ["row 'w'", "valid rows: ['x', 'y', 'z']"]),
    ("redundant_rows.yaml", pc.MobilityError, ["6 rows", "m + n = 2 + 2 = 4", "remove redundant rows", "[x, y]"]),
    ("rank_deficient.yaml", pc.MobilityError, ["4 rows but rank 3", "1 row(s) are redundant", "rows [x, y]"]),
    ("mobility_mismatch.yaml", pc.MobilityError, ["1 actuated joints but 2 platform velocity coordinates", "as many actuators"]),
    ("unreachable_reference.yaml", pc.ClosureError, ["cannot be closed", "residual", "reachable reference.platform"]),
]


@pytest.mark.parametrize("fname,exc,fragments", CASES, ids=[c[0] for c in CASES])
def test_validation_error(fname, exc, fragments):
    with pytest.raises(exc) as info:
        load(fname)
    msg = str(info.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in message: {msg}"
    assert isinstance(info.value, pc.ParallelCtcError)


def test_every_bad_file_in_tests_data_is_exercised():
    used = {c[0] for c in CASES}
    good = {"ok_fivebar.yaml", "gepetto_fivebar.yaml", "virtual_platform_fivebar.yaml"}
    assert {p.name for p in DATA.glob("*.yaml")} == (used - {"no_such_file.yaml"}) | good


def test_errors_inherit_the_matching_builtins():
    assert issubclass(pc.DescriptionError, ValueError)
    assert issubclass(pc.RobotNotFoundError, FileNotFoundError)
    assert issubclass(pc.UnknownNameError, KeyError)
    assert issubclass(pc.MobilityError, pc.DescriptionError)
    assert issubclass(pc.ConvergenceError, pc.ClosureError)
    assert issubclass(pc.ClosureError, RuntimeError)
    assert issubclass(pc.InvalidInputError, ValueError)


def test_unknown_builtin_name_lists_the_builtins():
    with pytest.raises(pc.RobotNotFoundError, match=r"unknown robot 'fivebars'.*3rrr, fivebar, gough_stewart"):
        pc.load_robot("fivebars")


def test_unknown_name_error_reads_as_written():
    with pytest.raises(pc.UnknownNameError) as info:
        load("unknown_joint.yaml")
    assert not str(info.value).startswith(('"', "'"))


def test_joint_id_lists_valid_joints():
    r = pc.load_robot("fivebar")
    with pytest.raises(pc.UnknownNameError, match=r"no joint 'q9'; valid joints: \['d1'"):
        r.joint_id("q9")


@pytest.mark.parametrize("bad", [[0.1], [0.1, np.inf]])
def test_set_platform_and_set_actuated_validate(bad):
    r = pc.load_robot("fivebar")
    with pytest.raises(pc.InvalidInputError, match="platform coordinates"):
        r.set_platform(r.q_ref, bad)
    with pytest.raises(pc.InvalidInputError, match="actuated"):
        r.set_actuated(r.q_ref, bad)


# ------------------------------------------------------------------------ other conventions
def _J_at(robot, x):
    data = robot.create_data()
    q = pc.inverse_geometry(robot, data, x)
    return pc.analyze(robot, data, q).J_inv, q


@pytest.mark.parametrize("fname", ["gepetto_fivebar.yaml", "virtual_platform_fivebar.yaml"])
def test_other_conventions_give_the_builtin_J_inv(fname):
    r = load(fname)
    ref = pc.load_robot("fivebar")
    assert (r.n, r.m, r.nc) == (2, 2, 4)
    assert r.actuated_joints == ("q1", "q2")
    assert r.platform_joints == ("virtual_platform_x", "virtual_platform_y")
    for x in ([0.0, 0.15], [0.02, 0.12], [-0.03, 0.10]):
        J, q = _J_at(r, x)
        J_ref, q_ref = _J_at(ref, x)
        assert_allclose(r.actuated(q), ref.actuated(q_ref), atol=1e-10)
        assert_allclose(J, J_ref, rtol=1e-10, atol=1e-12)


def test_gepetto_planar_loop_keeps_the_in_plane_rows():
    r = load("gepetto_fivebar.yaml")
    loop = r.closures[0]
    assert (loop.frame1, loop.frame2, loop.kind, loop.rows) == ("tip_1", "tip_2", "point", (0, 1))
    assert r.closures[1].name == "virtual_platform"


def test_virtual_platform_type2_point():
    r = load("virtual_platform_fivebar.yaml")
    data = r.create_data()
    y_s = float(np.sqrt(0.09**2 - (0.09 - 0.059) ** 2))
    rep = pc.analyze(r, data, pc.inverse_geometry(r, data, [0.0, y_s]))
    assert rep.singularity == "type2"
    assert_allclose(rep.t_s, [0.0, 1.0], atol=1e-9)


def test_check_false_skips_the_reference():
    r = pc.load_robot(DATA / "unreachable_reference.yaml", check=False)
    assert r.q_ref is None
