"""MJCF export (parallel_ctc.mjcf): the exported file loads in MuJoCo and is the package's model.

Mass matrix, bias forces and passive motion of the exported model are compared with the
package's own Pinocchio tree and with its general model (17) integrated to 1e-10, on the four
built-in robots. Tolerances are stated at each assertion.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

import parallel_ctc as pc  # noqa: E402
from parallel_ctc import mjcf  # noqa: E402
from parallel_ctc.description import Closure, ParallelRobot  # noqa: E402
from parallel_ctc.dynamics import general_model, state_from_platform  # noqa: E402
from parallel_ctc.errors import DescriptionError, InvalidInputError  # noqa: E402
from parallel_ctc.geometry import close_actuated, inverse_geometry  # noqa: E402

ROBOTS = ["fivebar", "3rrr", "gough_stewart", "delta"]


def _load(robot, **kw):
    m = mujoco.MjModel.from_xml_string(mjcf.export_mjcf(robot, **kw))
    return m, mujoco.MjData(m), mjcf.mjcf_joint_map(robot, m)


def _full_mass(m, d):
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M


@pytest.mark.parametrize("name", ROBOTS)
def test_exported_mass_matrix_and_bias_equal_the_tree(name):
    robot = pc.load_robot(name)
    m, d, jmap = _load(robot)
    assert m.neq == len(robot.closures) and m.nu == robot.n
    rng = np.random.default_rng(3)
    pdata = robot.model.createData()
    for _ in range(3):
        q = pin.integrate(robot.model, robot.q_ref, rng.uniform(-0.4, 0.4, robot.model.nv))
        v = rng.normal(size=robot.model.nv)
        qpos, qvel = mjcf.pin_to_mujoco(jmap, q, v, m.nq, m.nv)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        T = mjcf.velocity_map(jmap, q, m.nv, robot.model.nv)
        Mm = _full_mass(m, d)
        Mp = pin.crba(robot.model, pdata, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        # kinetic energy: M_pin = T^T M_mj T; the only difference is MuJoCo's lower bounds on the
        # massless bodies (MIN_MASS kg at lever arms below 1 m, MIN_INERTIA kg m^2)
        assert np.abs(T.T @ Mm @ T - Mp).max() <= 10 * (mjcf.MIN_MASS + mjcf.MIN_INERTIA)
        # bias forces: h_pin = T^T (bias_mj + M_mj Tdot v) (qvel = T v, so qacc = T a + Tdot v)
        h = 1e-7
        Tdot_v = (mjcf.velocity_map(jmap, pin.integrate(robot.model, q, h * v), m.nv, robot.model.nv) @ v
                  - T @ v) / h
        hp = pin.rnea(robot.model, pdata, q, v, np.zeros(robot.model.nv))
        hm = T.T @ (d.qfrc_bias + Mm @ Tdot_v)
        assert np.abs(hm - hp).max() <= 1e-6 * max(1.0, np.abs(hp).max())
        # the state maps are inverse of each other
        q2, v2 = mjcf.mujoco_to_pin(jmap, qpos, qvel, robot.model.nq, robot.model.nv)
        assert np.abs(pin.difference(robot.model, q, q2)).max() < 1e-12 and np.abs(v2 - v).max() < 1e-12


def _frictionless(robot):
    model = pin.Model(robot.model)
    model.friction = np.zeros(model.nv)
    model.damping = np.zeros(model.nv)
    out = ParallelRobot(robot.name, model, robot.closures, robot.actuated_joints, robot.platform_joints,
                        options=robot.options, visual_model=robot.visual_model)
    out.q_ref = robot.q_ref
    return out


def _general_model_motion(robot, q0, qd_a0, times):
    """q_a(t) of the general model (17) with zero torque, DOP853 at rtol 1e-10 (the package's own dynamics)."""
    from scipy.integrate import solve_ivp

    data = robot.create_data()
    last = [q0.copy()]

    def rhs(t, y):
        qa, qda = y[: robot.n], y[robot.n :]
        q = close_actuated(robot, data, qa, last[0], tol=1e-13)
        last[0] = q
        g = general_model(robot, data, q, qda, closure_tol=None)
        return np.concatenate([qda, np.linalg.solve(g.M, -g.c)])

    y0 = np.concatenate([q0[robot.idx_qa], qd_a0])
    sol = solve_ivp(rhs, (times[0], times[-1]), y0, method="DOP853", t_eval=times, rtol=1e-10, atol=1e-12)
    assert sol.success
    return sol.y[: robot.n].T


# (robot, duration s, start platform pose or None for the reference, platform velocity)
PASSIVE = [
    ("fivebar", 0.3, [0.0, 0.14], [0.3, 0.2]),
    ("3rrr", 0.2, [0.0, 0.0, 0.0], [0.1, 0.05, 0.5]),
    ("gough_stewart", 0.1, None, None),
    ("delta", 0.1, None, None),
]


@pytest.mark.parametrize("name,duration,x0,xd", PASSIVE, ids=[p[0] for p in PASSIVE])
def test_exported_passive_motion_follows_the_general_model(name, duration, x0, xd):
    """Zero torque, no friction: MuJoCo (RK4, 0.1 ms, the default stiff solref/solimp) against (17).

    Tolerance 1e-6 rad (or m) on q_a; measured 2e-9 (five-bar, 0.3 s, 1.4 rad of motion)."""
    robot = _frictionless(pc.load_robot(name))
    data = robot.create_data()
    if x0 is None:  # at rest, under gravity
        q0, v0 = robot.q_ref.copy(), np.zeros(robot.model.nv)
    else:
        q0 = inverse_geometry(robot, data, np.array(x0), guess=robot.q_ref)
        v0, _ = state_from_platform(robot, data, q0, np.array(xd), np.zeros(robot.n))
    times = np.linspace(0.0, duration, 6)
    ref = _general_model_motion(robot, q0, v0[robot.idx_a], times)
    m, d, jmap = _load(robot)
    d.qpos[:], d.qvel[:] = mjcf.pin_to_mujoco(jmap, q0, v0, m.nq, m.nv)
    got = [robot.actuated(q0)]
    for k in range(1, len(times)):
        mujoco.mj_step(m, d, nstep=int(round((times[k] - times[k - 1]) / m.opt.timestep)))
        got.append(robot.actuated(mjcf.mujoco_to_pin(jmap, d.qpos, d.qvel, robot.model.nq, robot.model.nv)[0]))
    got = np.array(got)
    assert np.ptp(ref, axis=0).max() > 0.01  # it did move
    assert np.abs(got - ref).max() < 1e-6


def test_exported_structure_fivebar(tmp_path):
    robot = pc.load_robot("fivebar")
    path = tmp_path / "fivebar.xml"
    text = mjcf.export_mjcf(robot, path)
    assert path.read_text() == text and (tmp_path / "fivebar.yaml").is_file()
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    # the robot's friction, limits and closures
    for j, fs in zip(("q1", "q2"), (0.3, 0.37)):
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        assert m.dof_frictionloss[m.jnt_dofadr[jid]] == pytest.approx(fs)
    assert np.allclose(m.actuator_ctrlrange, [[-8, 8], [-8, 8]]) and np.allclose(m.actuator_forcerange, [[-8, 8], [-8, 8]])
    assert list(m.eq_type) == [mujoco.mjtEq.mjEQ_CONNECT] * 2
    assert np.allclose(m.eq_solref, mjcf.DEFAULT_SOLREF) and np.allclose(m.eq_solimp, mjcf.DEFAULT_SOLIMP)
    assert m.opt.timestep == mjcf.DEFAULT_TIMESTEP and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    # the platform site is at the platform coordinates, the closure sites coincide at q_ref
    jmap = mjcf.mjcf_joint_map(robot, m)
    d.qpos[:] = mjcf.pin_to_mujoco(jmap, robot.q_ref, None, m.nq, m.nv)[0]
    mujoco.mj_forward(m, d)
    x = robot.platform_coordinates(robot.q_ref)
    assert np.allclose(d.site("platform").xpos[:2], x, atol=1e-12)
    assert np.allclose(d.site("tip_1").xpos, d.site("platform").xpos, atol=1e-9)
    assert np.allclose(d.site("tip_2").xpos, d.site("platform").xpos, atol=1e-9)


def test_export_solver_settings_and_bad_input(tmp_path):
    robot = pc.load_robot("fivebar")
    m = mujoco.MjModel.from_xml_string(mjcf.export_mjcf(robot, solref=(0.004, 0.7), timestep=2e-4, integrator="Euler"))
    assert np.allclose(m.eq_solref, [0.004, 0.7]) and m.opt.timestep == 2e-4
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    with pytest.raises(InvalidInputError, match="solref"):
        mjcf.export_mjcf(robot, solref=(0.0, 1.0))
    with pytest.raises(InvalidInputError, match="solimp"):
        mjcf.export_mjcf(robot, solimp=(1.5, 0.9, 0.001, 0.5, 2))
    with pytest.raises(InvalidInputError, match="integrator"):
        mjcf.export_mjcf(robot, integrator="rk45")
    with pytest.raises(InvalidInputError, match=r"\.xml"):
        mjcf.export_mjcf(robot, tmp_path / "robot.mjcf")
    # a closure YAML of a URDF robot beside the target is never overwritten
    foreign = tmp_path / "fivebar.yaml"
    foreign.write_text("urdf: fivebar.urdf\n")
    with pytest.raises(DescriptionError, match="not an MJCF sidecar"):
        mjcf.export_mjcf(robot, tmp_path / "fivebar.xml")
    assert foreign.read_text() == "urdf: fivebar.urdf\n" and not (tmp_path / "fivebar.xml").exists()


def test_export_refuses_a_closure_connect_cannot_express():
    """A point closure keeping only its x row (not identically zero rows dropped) is no connect."""
    robot = pc.load_robot("fivebar")
    c = robot.closures[0]
    partial = Closure(c.name, c.frame1, c.frame2, c.kind, (0,), c.frame1_id, c.frame2_id, c.leg_joints)
    bad = ParallelRobot(robot.name, robot.model, (partial,) + robot.closures[1:], robot.actuated_joints,
                        robot.platform_joints, options=robot.options)
    with pytest.raises(DescriptionError, match=r"closure 'C1'.*\['y'\].*connect"):
        mjcf.export_mjcf(bad)


def test_cli_export(tmp_path, capsys):
    from parallel_ctc.cli import main

    out = tmp_path / "sub" / "delta.xml"
    assert main(["export", "delta", "--mjcf", str(out), "--solref", "0.002", "1", "--timestep", "2e-4"]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.neq == 6 and m.nu == 3 and m.opt.timestep == 2e-4 and np.allclose(m.eq_solref, [0.002, 1.0])
    assert (tmp_path / "sub" / "delta.yaml").is_file() and "wrote" in capsys.readouterr().out
    assert main(["export", "delta", "--mjcf", str(tmp_path / "delta.mjcf")]) == 2
    assert ".xml" in capsys.readouterr().err
    assert main(["export", "delta", "--mjc", str(out)]) == 2  # no abbreviations


def test_export_is_never_written_through_a_link_nor_into_a_fifo(tmp_path, capsys):
    """--mjcf out.xml where out.xml is a symbolic link (it wrote through the link, into another
    folder) or a FIFO (the writer blocked) is refused with one line; nothing is written."""
    import os

    from parallel_ctc.cli import main

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "victim.xml").write_text("keep")
    link = tmp_path / "out.xml"
    link.symlink_to(elsewhere / "victim.xml")
    assert main(["export", "fivebar", "--mjcf", str(link)]) == 2
    assert "is a symbolic link" in capsys.readouterr().err
    assert (elsewhere / "victim.xml").read_text() == "keep"
    fifo = tmp_path / "pipe.xml"
    os.mkfifo(fifo)
    assert main(["export", "fivebar", "--mjcf", str(fifo)]) == 2
    assert "is a FIFO, not a regular file" in capsys.readouterr().err
    with pytest.raises(InvalidInputError, match="symbolic link"):
        mjcf.export_mjcf(pc.load_robot("fivebar"), link)


def test_export_writes_the_pair_whole_or_not_at_all(tmp_path, monkeypatch):
    """A failure while the sidecar is written leaves the old .xml and .yaml as they were (the .xml
    was replaced first, then the sidecar failed: an inconsistent pair), and no temporary file."""
    from parallel_ctc import _files

    robot = pc.load_robot("fivebar")
    out = tmp_path / "fb.xml"
    mjcf.export_mjcf(robot, out)
    before = {p.name: p.read_text() for p in tmp_path.iterdir()}
    assert set(before) == {"fb.xml", "fb.yaml"}
    real = _files.os.replace
    calls = []

    def fail_second(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(_files.os, "replace", fail_second)
    with pytest.raises(OSError):
        mjcf.export_mjcf(robot, out, timestep=0.0005)
    monkeypatch.undo()
    after = {p.name: p.read_text() for p in tmp_path.iterdir()}
    assert set(after) == {"fb.xml", "fb.yaml"}  # no temporary file left
    assert after["fb.yaml"] == before["fb.yaml"]
