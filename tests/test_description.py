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


def test_each_documented_error_is_raised_by_a_real_bad_input_and_caught_as_its_builtin():
    # (H5) every class of parallel_ctc.errors comes out of a real bad input, and an
    # `except <builtin>` written without knowing the package catches it
    from parallel_ctc.control import ControllerConfig
    from parallel_ctc.dynamics import general_model
    from parallel_ctc.planning import find_singularity_on_line

    cases = [
        (ValueError, pc.DescriptionError, lambda: load("malformed.yaml")),
        (FileNotFoundError, pc.RobotNotFoundError, lambda: pc.load_robot("fivebars")),
        (KeyError, pc.UnknownNameError, lambda: load("unknown_joint.yaml")),
        (ValueError, pc.MobilityError, lambda: load("rank_deficient.yaml")),
        (ValueError, pc.InvalidInputError, lambda: ControllerConfig(kp=(float("nan"),), kv=(1.0,))),
        (RuntimeError, pc.ConvergenceError, lambda: pc.inverse_geometry(five, data, [5.0, 5.0])),
    ]
    five = pc.load_robot("fivebar")
    data = five.create_data()
    for builtin, cls, fn in cases:
        with pytest.raises(builtin) as info:
            fn()
        assert type(info.value) is cls, (cls, type(info.value))
    # the exact Type-2 point found by the package's own search: the general model is undefined there
    x_s = find_singularity_on_line(five, data, [0.0, 0.084], [0.0, 1.0])
    q_s = pc.inverse_geometry(five, data, x_s)
    with pytest.raises(ArithmeticError) as info:
        general_model(five, data, q_s, qd_a=np.zeros(2))
    assert type(info.value) is pc.SingularityError
    assert issubclass(pc.ConvergenceError, pc.ClosureError)  # ClosureError is the documented catch-all of solves


def test_unknown_builtin_name_lists_the_builtins():
    with pytest.raises(pc.RobotNotFoundError, match=r"unknown robot 'fivebars'.*3rrr, delta, fivebar, gough_stewart"):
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


# ------------------------------------------------------------------------ strict YAML
OK = (DATA / "ok_fivebar.yaml").read_text().replace("urdf: fivebar_tree.urdf", f"urdf: {DATA / 'fivebar_tree.urdf'}")


def write(tmp_path, text, name="r.yaml"):
    p = tmp_path / name
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return p


def edited(old, new):
    assert old in OK, old
    return OK.replace(old, new)


STRICT = [
    # (id, text, message fragments)
    ("nested_closure_key", edited("kind: point, rows: [x, y]}\n  - {name: C2", "knd: frame, rows: [x, y]}\n  - {name: C2"),
     ["unknown keys ['knd'] in closure #1", "valid keys: ['frames', 'kind', 'name', 'rows']"]),
    ("nested_platform_key", edited("joints: [x, y]", "joints: [x, y]\n  frames: tip_1"),
     ["unknown keys ['frames'] in 'platform'", "['coordinates', 'frame', 'joints']"]),
    ("nested_reference_key", edited("characteristic_length: 0.09", "characteristic_lenght: 0.09"),
     ["unknown keys ['characteristic_lenght'] in 'reference'", "'characteristic_length'"]),
    ("nested_singularity_key", OK + "singularity: {eps: 0.02, alfa: 4}\n",
     ["unknown keys ['alfa'] in 'singularity'", "['alpha', 'eps']"]),
    ("nested_workspace_key", OK + "workspace: {low: [0, 0], upper: [1, 1]}\n",
     ["unknown keys ['low'] in 'workspace'", "['lower', 'upper']"]),
    ("duplicate_top_key", OK + "actuated: [q2, q1]\n", ["duplicate key 'actuated'", "first given on line 4", "keep only one"]),
    ("duplicate_nested_key", edited("characteristic_length: 0.09", "characteristic_length: 0.09\n  platform: [0, 0.1]"),
     ["line 14: duplicate key 'platform'", "first given on line 11"]),
    ("alias", OK + "description: &a hello\nname: *a\n", ["anchors (&a)", "not accepted", "write the value out"]),
    ("alias_bomb", "a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
     "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]\n", ["anchors (&a)"]),
    ("not_utf8", OK.encode() + "description: caf\u00e9\n".encode("latin-1"), ["not UTF-8 text", "byte 0xe9", "save the file as UTF-8"]),
    ("binary", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ["binary file (NUL bytes)"]),
    ("not_a_mapping", "- a\n- b\n", ["must be a YAML mapping, got list"]),
    ("limits_zero", OK + "actuator_limits: [8, 0]\n", ["actuator_limits", "every limit must be > 0"]),
    ("limits_negative", OK + "actuator_limits: [-8, 8]\n", ["actuator_limits", "> 0"]),
    ("limits_nan", OK + "actuator_limits: [.nan, 8]\n", ["actuator_limits", "finite values"]),
    ("limits_length", OK + "actuator_limits: [8, 8, 8]\n", ["actuator_limits", "expected 2 values (got 3)"]),
    ("limits_text", OK + "actuator_limits: [8, lots]\n", ["actuator_limits", "a vector of numbers"]),
    ("limits_bool", OK + "actuator_limits: [8, yes]\n", ["actuator_limits", "a vector of numbers"]),
    ("eps_zero", OK + "singularity: {eps: 0}\n", ["singularity.eps = 0", "a number > 0"]),
    ("eps_nan", OK + "singularity: {eps: .nan}\n", ["singularity.eps = nan", "finite"]),
    ("eps_text", OK + "singularity: {eps: small}\n", ["singularity.eps = 'small'", "a real number"]),
    ("alpha_one", OK + "singularity: {alpha: 1.0}\n", ["singularity.alpha = 1.0", "a number in (1, inf)"]),
    ("eps_alpha_product", OK + "singularity: {eps: 0.5, alpha: 3}\n", ["eps * alpha = 1.5 must be < 1"]),
    ("length_negative", edited("characteristic_length: 0.09", "characteristic_length: -0.09"),
     ["reference.characteristic_length = -0.09", "a number > 0"]),
    ("workspace_order", OK + "workspace: {lower: [0, 0.2], upper: [0.1, 0.1]}\n",
     ["workspace.lower[1] = 0.2 is not below workspace.upper[1] = 0.1"]),
    ("workspace_half", OK + "workspace: {lower: [0, 0]}\n", ["needs both 'lower' and 'upper'"]),
    ("workspace_inf", OK + "workspace: {lower: [-.inf, 0], upper: [1, 1]}\n", ["workspace.lower", "finite values"]),
    ("reference_nan", edited("platform: [0.0, 0.15]", "platform: [.nan, 0.15]"), ["reference.platform", "finite values"]),
    ("reference_length", edited("platform: [0.0, 0.15]", "platform: [0.0, 0.15, 0.0]"),
     ["reference.platform", "expected 2 values (got 3)"]),
    ("seed_text", edited("q1: 1.4,", "q1: up,"), ["reference.seed.q1 = 'up'", "a real number"]),
    ("seed_inf", edited("q1: 1.4,", "q1: .inf,"), ["reference.seed.q1 = inf", "finite"]),
    ("section_not_mapping", OK + "singularity: 0.02\n", ["'singularity' must be a mapping", "got float"]),
    ("kind_typo", edited("kind: point, rows: [x, y]}\n  - {name: C2", "kind: pont, rows: [x, y]}\n  - {name: C2"),
     ["closure #1 kind 'pont' is not one of point, frame"]),
    ("huge_key", OK + ("k" * 1000) + ": 1\n", ["unknown keys ['kkkkkkkk", "valid keys"]),
    # an ANSI escape sequence in a name reached the terminal raw (clear screen, set the title)
    ("ansi_name", edited("name: ok_fivebar", 'name: "five\\e[2Jbar"'), ["'name' 'five\\x1b[2Jbar' holds the control character '\\x1b'",
                                                    "printable"]),
]


@pytest.mark.parametrize("text,fragments", [c[1:] for c in STRICT], ids=[c[0] for c in STRICT])
def test_strict_yaml(tmp_path, text, fragments):
    with pytest.raises(pc.DescriptionError) as info:
        pc.load_robot(write(tmp_path, text))
    msg = str(info.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in message: {msg}"
    assert msg.startswith("r.yaml: ")
    assert len(msg) < 600  # bounded: never the whole bad value


def test_huge_values_are_not_echoed(tmp_path):
    with pytest.raises(pc.DescriptionError) as info:
        pc.load_robot(write(tmp_path, OK + "actuator_limits: [" + ", ".join(["1"] * 5000) + "]\n"))
    assert "actuator_limits" in str(info.value) and len(str(info.value)) < 400


def test_file_size_is_capped(tmp_path):
    from parallel_ctc._yaml import MAX_BYTES

    with pytest.raises(pc.DescriptionError, match="too large for a closure file"):
        pc.load_robot(write(tmp_path, OK + "#" * (MAX_BYTES + 1) + "\n"))


def test_a_valid_file_still_loads_with_every_optional_key(tmp_path):
    text = OK + ("singularity: {eps: 0.03, alpha: 4.0}\nactuator_limits: [8, 6]\n"
                 "workspace: {lower: [-0.2, -0.2], upper: [0.2, 0.2]}\nidle: lock\ndescription: ok\n")
    r = pc.load_robot(write(tmp_path, text))
    assert (r.eps, r.alpha) == (0.03, 4.0)
    assert_allclose(r.actuator_limits, [8, 6])
    assert_allclose(r.workspace_lower, [-0.2, -0.2])


def test_robot_yaml_takes_its_folder_name(tmp_path):
    d = tmp_path / "my_five_bar"
    d.mkdir()
    write(d, OK.replace("name: ok_fivebar\n", ""), name="robot.yaml")
    assert pc.load_robot(d).name == "my_five_bar"
    write(tmp_path, OK.replace("name: ok_fivebar\n", ""), name="other.yaml")
    assert pc.load_robot(tmp_path / "other.yaml").name == "other"


# ------------------------------------------------------------------------ one strict YAML reader
READER_CASES = [
    # (id, bytes, fragments common to both readers)
    ("duplicate", b"a: 1\nb: 2\na: 3\n", ["line 3: duplicate key 'a' (first given on line 1)", "keep only one"]),
    ("anchor", b"a: &x 1\nb: *x\n", ["line 1: YAML anchors (&x)", "not accepted"]),
    ("alias_only", b"b: *x\n", ["line 1: YAML aliases (*x)", "not accepted"]),
    ("python_tag", b"a: !!python/object/apply:os.system [ls]\n", ["malformed YAML", "python/object", "fix the syntax"]),
    ("list_key", b"? [1, 2]\n: 3\n", ["line 1: a mapping key must be a plain value, got [1, 2]"]),
    ("latin1", b"a: caf\xe9\n", ["not UTF-8 text (byte 0xe9 at offset 6)"]),
    ("nul", b"a: 1\x00\n", ["binary file (NUL bytes)"]),
]


@pytest.mark.parametrize("blob,fragments", [c[1:] for c in READER_CASES], ids=[c[0] for c in READER_CASES])
def test_one_strict_reader_for_descriptions_and_trajectory_files(tmp_path, blob, fragments):
    # the same checks and message bodies; only the exception class and the file's label differ
    from parallel_ctc._yaml import read_yaml
    from parallel_ctc._yaml import load_yaml_file

    f = write(tmp_path, blob, name="f.yaml")
    with pytest.raises(pc.DescriptionError) as desc:
        read_yaml(f)
    with pytest.raises(pc.InvalidInputError) as traj:
        load_yaml_file(f, "trajectory file")
    assert not isinstance(desc.value, pc.InvalidInputError) and not isinstance(traj.value, pc.DescriptionError)
    d, t = str(desc.value), str(traj.value)
    assert d.startswith("f.yaml: ") and t.startswith(f"trajectory file '{f}': ")
    assert d.split(": ", 1)[1].replace("closure file", "X") == t.split(": ", 1)[1].replace("trajectory file", "X").replace(
        "docs/trajectory-format.md", "docs/robot-format.md")
    for frag in fragments:
        assert frag in d and frag in t, (frag, d, t)


def test_the_strict_reader_reads_yaml12_floats_and_plain_documents(tmp_path):
    from parallel_ctc._yaml import read_yaml

    f = write(tmp_path, "a: 1e4\nb: [-2.5E-3, '3e-2', 1e]\nc: {d: .inf}\n", name="f.yaml")
    assert read_yaml(f) == {"a": 1e4, "b": [-2.5e-3, "3e-2", "1e"], "c": {"d": float("inf")}}


def test_a_control_character_in_a_urdf_name_is_refused(tmp_path):
    """A joint named with an escape sequence in the URDF (what `check` prints) is refused by name."""
    urdf = (DATA / "fivebar_tree.urdf").read_text()
    assert 'name="d1"' in urdf
    (tmp_path / "tree.urdf").write_text(urdf.replace('name="d1"', 'name="d1&#27;]0;pwned&#7;"'))
    yaml = OK.replace(f"urdf: {DATA / 'fivebar_tree.urdf'}", "urdf: tree.urdf")
    with pytest.raises(pc.DescriptionError, match=r"joint or frame name 'd1\\x1b\]0;pwned\\x07' holds the control"):
        pc.load_robot(write(tmp_path, yaml))
