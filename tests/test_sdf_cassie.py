"""The built-in cassie_leg: the left leg of example-robot-data's cassie_v2.sdf read by the SDF importer, against
the same leg written as URDF + closures (tests/data/sdf/make_cassie_urdf.py, plain XML and numpy) and against
plain Pinocchio. Skips without example-robot-data (pip install "parallel_ctc[robots]"), except the tests of
what happens without it."""

from __future__ import annotations

import importlib.util
import warnings
from importlib import metadata

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc.cli import main
from parallel_ctc.description import sdf_sidecar
from parallel_ctc.description.sdf_read import read_sdf
from parallel_ctc.dynamics import general_model
from parallel_ctc.errors import DescriptionError, MissingDependencyError

from conftest import DATA

SDF = DATA / "sdf"
try:
    metadata.distribution("example-robot-data")
    HAVE_ERD = True
except metadata.PackageNotFoundError:
    HAVE_ERD = False
needs_erd = pytest.mark.skipif(not HAVE_ERD, reason='example-robot-data is not installed (pip install "parallel_ctc[robots]")')


def _generator():
    spec = importlib.util.spec_from_file_location("make_cassie_urdf", SDF / "make_cassie_urdf.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_ROBOTS: dict = {}


def _robots(yaml="cassie_leg.yaml"):
    """(the built-in cassie_leg, the same leg from the URDF and the closure file ``yaml``), loaded once."""
    if "sdf" not in _ROBOTS:
        _ROBOTS["sdf"] = pc.load_robot("cassie_leg")
    if yaml not in _ROBOTS:
        _ROBOTS[yaml] = pc.load_robot(SDF / yaml)
    return _ROBOTS["sdf"], _ROBOTS[yaml]


def _maps(a, b):
    """(q indices, v indices) of b's coordinates in a's order (joints matched by name)."""
    iq, iv = [], []
    for i in range(1, a.model.njoints):
        jb = b.model.joints[b.model.getJointId(a.model.names[i])]
        iq += range(jb.idx_q, jb.idx_q + jb.nq)
        iv += range(jb.idx_v, jb.idx_v + jb.nv)
    return np.array(iq), np.array(iv)


def _samples(robot, k=3, seed=5):
    """The reference and k closed configurations at random motor angles near it (0.1 rad)."""
    rng, data = np.random.default_rng(seed), robot.create_data()
    out = [robot.q_ref]
    for _ in range(k):
        qa = robot.q_ref[robot.idx_qa] + rng.uniform(-0.1, 0.1, robot.n)
        out.append(pc.forward_geometry(robot, data, qa, assembly_mode=None, guess=robot.q_ref))
    return out


def _toe_singularity(robot, data):
    """(a configuration with the toe at -0.944 rad, |delta| ~ 0.01: near_type2; the Type-1 singularity near it,
    toe ~ -0.916 rad, by bisection on the sign of delta): there the motors can spin the foot about its x axis
    without moving the platform coordinates (its origin and the direction of that axis)."""
    qa = robot.q_ref[robot.idx_qa].copy()

    def at(toe, guess):
        qa[4] = toe
        q = pc.forward_geometry(robot, data, qa, assembly_mode=None, guess=guess)
        return q, pc.analyze(robot, data, q).delta

    lo, hi = -0.944, -0.778
    near, d_lo = at(lo, robot.q_ref)
    q_lo = near
    assert d_lo > 0 > at(hi, near)[1]
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        q_mid, d_mid = at(mid, q_lo)
        if d_mid > 0:
            lo, q_lo = mid, q_mid
        else:
            hi = mid
    return near, q_lo


@needs_erd
def test_cassie_leg_loads_as_five_motors_and_two_loops():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no idle motion to lock, nothing left out
        robot = pc.load_robot("cassie_leg")
    assert robot.actuated_joints == ("left-roll-op", "left-yaw-op", "left-pitch-op", "left-knee-op", "left-foot-op")
    assert [(c.name, c.kind, c.rows) for c in robot.closures] == [
        ("left-pitch-rod-joint", "point", (0, 1, 2)), ("left-plantar-foot-joint", "point", (0, 1, 2)),
        ("virtual_platform", "frame", (0, 1, 2, 4, 5))]
    assert (robot.n, robot.m, robot.nc) == (5, 6, 11) and not robot.idle_motions
    assert not {"left-knee-shin-joint", "left-tarsus-spring-joint"} & set(robot.model.names)  # springs rigid
    assert robot.urdf_path.name == "cassie_v2.sdf" and "cmeel.prefix" in str(robot.urdf_path)
    kin = pc.analyze(robot, robot.create_data(), robot.q_ref)
    assert kin.singularity == "none" and 0.1 < kin.delta < 0.3
    lo, hi = robot.position_limits("left-foot-op")
    assert (lo, hi) == (-2.4435, -0.6109) and lo < robot.q_ref[robot.model.joints[robot.joint_id("left-foot-op")].idx_q] < hi


@needs_erd
def test_whole_cassie_v2_spanning_tree():
    """All of cassie_v2.sdf (23 links, 26 joints): the four cuts are its four ball joints."""
    raw = read_sdf(_generator().sdf_path())
    assert raw.base == "pelvis" and raw.reversed == [] and len(raw.tree_joints) == 22
    assert raw.cuts == ["left-pitch-rod-joint", "right-pitch-rod-joint", "right-plantar-foot-joint",
                        "left-plantar-foot-joint"]  # document order
    assert all(c["kind"] == "point" for c in raw.closures)


@needs_erd
def test_urdf_cross_check_fixture_is_up_to_date():
    gen = _generator()
    urdf, yaml = gen.build(gen.sdf_path())
    assert (SDF / "cassie_leg.urdf").read_text() == urdf and (SDF / "cassie_leg.yaml").read_text() == yaml
    assert (SDF / "cassie_leg_gepetto.yaml").read_text() == gen.gepetto_yaml(yaml)


@needs_erd
@pytest.mark.parametrize("yaml", ["cassie_leg.yaml", "cassie_leg_gepetto.yaml"])
def test_cassie_leg_agrees_with_the_urdf_closure_description(yaml):
    """K, J_inv, delta, the Type-1/Type-2 statuses, the tree's mass matrix and the general model (17), against
    the URDF in this package's closure keys and in Gepetto's."""
    s, u = _robots(yaml)
    iq, iv = _maps(s, u)
    assert (u.n, u.m, u.nc) == (s.n, s.m, s.nc) and u.actuated_joints == s.actuated_joints
    assert np.abs(s.q_ref - u.q_ref[iq]).max() < 1e-10
    ds, du = s.create_data(), u.create_data()
    ps, pu = s.model.createData(), u.model.createData()
    rng = np.random.default_rng(2)
    zero = pc.forward_geometry(s, ds, np.zeros(5), assembly_mode=None, guess=pin.neutral(s.model))
    assert np.abs(zero[:-5]).max() < 1e-9  # the SDF's zero pose is closed (its loops are drawn closed)
    near, single = _toe_singularity(s, ds)
    assert pc.analyze(s, ds, near).singularity == "near_type2" and pc.analyze(s, ds, single).type1
    for q in _samples(s) + [zero, near, single]:
        qu = q.copy()
        qu_full = pin.neutral(u.model)
        qu_full[iq] = qu
        assert np.abs(pc.closure_residual(u, du, qu_full) - pc.closure_residual(s, ds, q)).max() < 1e-12
        Ks, Ku = pc.closure_jacobian(s, ds, q), pc.closure_jacobian(u, du, qu_full)
        assert np.abs(Ks - Ku[:, iv]).max() < 1e-12
        k1, k2 = pc.analyze(s, ds, q), pc.analyze(u, du, qu_full)
        assert (k1.singularity, k1.type1, k1.type2, k1.leg) == (k2.singularity, k2.type1, k2.type2, k2.leg)
        assert abs(k1.delta - k2.delta) < 1e-12 and abs(k1.beta - k2.beta) < 1e-10
        if not k1.type1:
            assert np.abs(k1.J_inv - k2.J_inv).max() < 1e-9 * np.abs(k1.J_inv).max()
        Ms, Mu = pin.crba(s.model, ps, q), pin.crba(u.model, pu, qu_full)
        Ms, Mu = np.triu(Ms) + np.triu(Ms, 1).T, np.triu(Mu) + np.triu(Mu, 1).T
        assert np.abs(Ms - Mu[np.ix_(iv, iv)]).max() < 1e-12
        if not (k1.type1 or k1.type2):
            qd_a = rng.normal(size=5)
            g1, g2 = general_model(s, ds, q, qd_a), general_model(u, du, qu_full, qd_a)
            assert np.abs(g1.M - g2.M).max() < 1e-9 * np.abs(g1.M).max()
            assert np.abs(g1.c - g2.c).max() < 1e-9 * max(1.0, np.abs(g1.c).max())


@needs_erd
def test_cassie_leg_against_plain_pinocchio():
    """The link frames at zero joint values are the SDF's declared poses (both models, the URDF one parsed by
    Pinocchio alone); J_inv is the finite-difference derivative of the inverse geometry."""
    import xml.etree.ElementTree as ET

    gen = _generator()
    declared = {l.get("name"): gen.pose(l) for l in ET.parse(gen.sdf_path()).getroot().find("model").findall("link")}
    raw = read_sdf(gen.sdf_path(), links=gen.LINKS, rigid=gen.RIGID, tilting_hinges=list(gen.TILTING))
    plain = pin.buildModelFromUrdf(str(SDF / "cassie_leg.urdf"))
    for model in (raw.model, plain):
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        for name in gen.LINKS:
            M = data.oMf[model.getFrameId(name, pin.FrameType.BODY)]
            assert np.abs(M.homogeneous - declared[name]).max() < 1e-12, name
    s, _ = _robots()
    data = s.create_data()
    q = _samples(s, 1)[1]
    kin = pc.analyze(s, data, q)
    x, h = s.platform_coordinates(q), 1e-6
    cols = []
    for k in range(5):
        e = np.zeros(5)
        e[k] = h
        qp, qm = (pc.inverse_geometry(s, data, x + sign * e, guess=q) for sign in (1, -1))
        cols.append((qp[s.idx_qa] - qm[s.idx_qa]) / (2 * h))
    assert np.abs(np.column_stack(cols) - kin.J_inv).max() < 1e-6 * np.abs(kin.J_inv).max()


@needs_erd
def test_cassie_v1_gearbox_joints_are_refused(tmp_path):
    (tmp_path / "cassie_v1.yaml").write_text(
        "sdf: {package: example-robot-data, path: robots/cassie_description/robots/cassie.sdf}\n"
        "actuated: [left-roll-op]\nplatform: {frame: left-foot, coordinates: [x]}\n")
    with pytest.raises(DescriptionError, match="cassie.sdf: <joint name='left-roll-joint'> has type 'gearbox'"):
        pc.load_robot(tmp_path / "cassie_v1.yaml")


@needs_erd
def test_cli_check_cassie_leg(capsys):
    assert main(["check", "cassie_leg"]) == 0
    out = capsys.readouterr().out
    assert "robot cassie_leg: 5 DoF" in out and "mobility: nv - rank(K) = 16 - 11 = 5" in out


def test_without_example_robot_data_the_error_says_how_to_install(monkeypatch, capsys):
    def absent(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(sdf_sidecar.metadata, "distribution", absent)
    assert "cassie_leg" in pc.builtin_robots(optional=True) and "cassie_leg" not in pc.builtin_robots()
    with pytest.raises(MissingDependencyError, match=r'example-robot-data.*not installed: pip install "parallel_ctc\[robots\]"'):
        pc.load_robot("cassie_leg")
    rc = main(["check", "cassie_leg"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and 'pip install "parallel_ctc[robots]"' in err
