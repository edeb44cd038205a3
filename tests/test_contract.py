"""Contract suite: every robot in robots/urdf/ gets these checks (a new robot gets them too).

Also the layout lint of robots/urdf/ and the check that robots/generate.py reproduces the
committed files.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

import parallel_ctc as pc
from parallel_ctc.geometry import closure_residual_and_jacobian
from conftest import ROBOTS, ROOT, admissible_basis, fd_closure_jacobian, load_generator, random_closed_configs


def test_there_are_builtin_robots():
    assert {"fivebar", "3rrr", "gough_stewart"} <= set(ROBOTS)


def test_loads_and_reference_is_closed(robot):
    assert robot.q_ref is not None and robot.q_ref.shape == (robot.model.nq,)
    data = robot.create_data()
    res = pc.closure_residual(robot, data, robot.q_ref)
    assert res.shape == (robot.nc,)
    assert np.max(np.abs(res)) < 1e-10
    assert not robot.q_ref.flags.writeable


def test_index_sets_partition_the_velocity(robot):
    idx = np.concatenate([robot.idx_a, robot.idx_d, robot.idx_x])
    assert sorted(idx.tolist()) == list(range(robot.model.nv))
    assert len(robot.idx_a) == len(robot.idx_x) == robot.n
    assert robot.nc == robot.m + robot.n


def test_mobility_equals_number_of_actuators(robot):
    data = robot.create_data()
    for q in [robot.q_ref] + random_closed_configs(robot, 2, seed=1):
        K = pc.closure_jacobian(robot, data, q)
        assert robot.model.nv - np.linalg.matrix_rank(K) == robot.n


def test_closure_jacobian_matches_finite_differences(robot):
    data = robot.create_data()
    for q in random_closed_configs(robot, 3, seed=2):
        K = pc.closure_jacobian(robot, data, q).copy()
        K_fd = fd_closure_jacobian(robot, data, q)
        assert_allclose(K, K_fd, atol=1e-7, rtol=0)


def test_admissible_velocities_are_in_the_kernel_of_K(robot):
    data = robot.create_data()
    for q in random_closed_configs(robot, 3, seed=3):
        rep = pc.analyze(robot, data, q)
        W = admissible_basis(robot, rep)
        K = np.hstack([rep.K_a, rep.K_d, rep.K_x])[:, np.argsort(np.concatenate([robot.idx_a, robot.idx_d, robot.idx_x]))]
        assert_allclose(K @ W, 0.0, atol=1e-10)
        # the same with the Jacobian computed independently of the report
        assert_allclose(pc.closure_jacobian(robot, data, q) @ W, 0.0, atol=1e-10)


def test_left_null_space_is_orthonormal(robot):
    data = robot.create_data()
    rep = pc.analyze(robot, data, robot.q_ref)
    assert rep.N.shape == (robot.n, robot.nc)
    assert_allclose(rep.N @ rep.K_d, 0.0, atol=1e-12)
    assert_allclose(rep.N @ rep.N.T, np.eye(robot.n), atol=1e-12)


def test_report_is_invariant_to_the_choice_of_N(robot):
    data = robot.create_data()
    rng = np.random.default_rng(4)
    for q in random_closed_configs(robot, 3, seed=4):
        rep = pc.analyze(robot, data, q)
        T = rng.normal(size=(robot.n, robot.n)) + 3 * np.eye(robot.n)
        assert abs(np.linalg.det(T)) > 0.1
        K = pc.closure_jacobian(robot, data, q)
        rep2 = pc.analyze(robot, data, q, K=K, N=T @ rep.N)
        assert_allclose(rep2.A, T @ rep.A, atol=1e-12)
        assert_allclose(rep2.J_inv, rep.J_inv, rtol=1e-9, atol=1e-12)
        assert rep2.delta == pytest.approx(rep.delta, rel=1e-9)
        assert_allclose(rep2.t_s, rep.t_s, atol=1e-8)
        assert rep2.singularity == rep.singularity
        assert rep2.beta == pytest.approx(rep.beta, rel=1e-9)  # Type-1 proximity: N's row space only


def test_velocity_relation_A_xd_plus_B_qd_is_zero(robot):
    data = robot.create_data()
    rep = pc.analyze(robot, data, robot.q_ref)
    xd = np.random.default_rng(5).normal(size=robot.n)
    assert_allclose(rep.A @ xd + rep.B @ (rep.J_inv @ xd), 0.0, atol=1e-12)


def test_report_fields(robot):
    data = robot.create_data()
    rep = pc.analyze(robot, data, robot.q_ref)
    assert rep.singularity == "none" and rep.rank_loss == 0
    assert -1.0 <= rep.delta <= 1.0 and rep.delta != 0.0
    assert rep.t_s.shape == (robot.n,)
    assert np.linalg.norm(rep.t_s) == pytest.approx(1.0)
    assert rep.assembly_mode in (-1, 1)
    assert np.isfinite(rep.cond_A) and np.isfinite(rep.cond_J)
    assert set(rep.as_dict()) >= {"A", "B", "J_inv", "delta", "t_s", "singularity", "rank_loss"}


def test_igm_then_fgm_round_trip(robot):
    data = robot.create_data()
    for q in random_closed_configs(robot, 3, seed=6):
        x = robot.platform_coordinates(q)
        # FGM from the reference (warm start of another pose), same actuated coordinates
        q2 = pc.forward_geometry(robot, data, robot.actuated(q), guess=q)
        assert_allclose(pc.closure_residual(robot, data, q2), 0.0, atol=1e-10)
        assert_allclose(robot.platform_coordinates(q2), x, atol=1e-9)
        # IGM at the recovered pose gives back the actuated coordinates
        q3 = pc.inverse_geometry(robot, data, robot.platform_coordinates(q2), guess=q2)
        assert_allclose(robot.actuated(q3), robot.actuated(q), atol=1e-9)


def test_fgm_from_the_reference_lands_in_a_closed_configuration(robot):
    data = robot.create_data()
    q = random_closed_configs(robot, 1, seed=7)[0]
    q2 = pc.forward_geometry(robot, data, robot.actuated(q))
    assert_allclose(pc.closure_residual(robot, data, q2), 0.0, atol=1e-10)
    assert_allclose(robot.actuated(q2), robot.actuated(q), atol=0)


def test_inputs_are_not_mutated(robot):
    data = robot.create_data()
    q = np.array(robot.q_ref)
    q_copy = q.copy()
    pc.analyze(robot, data, q)
    pc.forward_geometry(robot, data, robot.actuated(q), guess=q)
    pc.inverse_geometry(robot, data, robot.platform_coordinates(q), guess=q)
    assert_allclose(q, q_copy, atol=0)


def test_working_mode_of_the_reference_is_a_full_label(robot):
    data = robot.create_data()
    lab = pc.working_mode(robot, data, robot.q_ref)
    assert len(lab) == len(robot.closures) and set(lab) <= {-1, 1}


def test_continuation_follows_a_path(robot):
    data = robot.create_data()
    x0 = robot.platform_coordinates(robot.q_ref)
    q1 = random_closed_configs(robot, 1, seed=8)[0]
    x1 = robot.platform_coordinates(q1)
    path = np.linspace(x0, x1, 8)
    qs = pc.continuation(robot, None, path, robot.q_ref, kind="igm")
    assert qs.shape == (8, robot.model.nq)
    for x, q in zip(path, qs):
        assert_allclose(robot.platform_coordinates(q), x, atol=1e-9)
    assert pc.working_mode(robot, data, qs[-1]) == pc.working_mode(robot, data, robot.q_ref)
    qa_path = np.array([robot.actuated(q) for q in qs])
    qs2 = pc.continuation(robot, None, qa_path, robot.q_ref, kind="fgm")
    assert_allclose(qs2[-1], qs[-1], atol=1e-8)


# ------------------------------------------------------------------------ layout lint
def test_every_robot_folder_entry_has_urdf_yaml_and_readme_section():
    folder = ROOT / "robots" / "urdf"
    readme = (folder / "README.md").read_text()
    stems = {p.stem for p in folder.glob("*.urdf")} | {p.stem for p in folder.glob("*.yaml")}
    assert stems == set(ROBOTS)
    for name in stems:
        assert (folder / f"{name}.urdf").is_file(), f"{name}.urdf missing"
        assert (folder / f"{name}.yaml").is_file(), f"{name}.yaml missing"
        assert f"## {name}" in readme, f"robots/urdf/README.md has no section '## {name}'"
        section = readme.split(f"## {name}", 1)[1].split("\n## ", 1)[0].lower()
        for word in ("provenance", "units", "dimensions"):
            assert word in section, f"README section of {name} does not give its {word}"


def test_generator_reproduces_the_committed_files():
    gen = load_generator()
    folder = ROOT / "robots" / "urdf"
    out = gen.generate()
    assert set(out) == set(ROBOTS)
    for name, (urdf, yaml) in out.items():
        assert (folder / f"{name}.urdf").read_text() == urdf, f"{name}.urdf differs: run python robots/generate.py"
        assert (folder / f"{name}.yaml").read_text() == yaml, f"{name}.yaml differs: run python robots/generate.py"


# ------------------------------------------------------------------------ K = dPhi/dv everywhere
#: every closable description of the suite: built-ins, the kinematics fixtures (partial
#: rotation set, Euler angles, no joint limits) and the loader fixtures that close
KIN = ROOT / "tests" / "data" / "kin"
SUITE = {name: name for name in ROBOTS}
SUITE.update({
    "foot5": str(KIN / "foot5.yaml"),
    "gs_euler": str(KIN / "gs_euler.yaml"),
    "fivebar_nolimits": str(KIN / "fivebar_nolimits.yaml"),
    "virtual_platform_fivebar": str(ROOT / "tests" / "data" / "virtual_platform_fivebar.yaml"),
    "gepetto_fivebar": str(ROOT / "tests" / "data" / "gepetto_fivebar.yaml"),
    # CAD-style descriptions (idle spins locked, joint conversions, a planar weld)
    "rod_fivebar": str(ROOT / "tests" / "data" / "cad" / "rod_fivebar.yaml"),
    "spherical_fivebar": str(ROOT / "tests" / "data" / "cad" / "spherical_fivebar.yaml"),
    "weld_fivebar": str(ROOT / "tests" / "data" / "cad" / "weld_fivebar.yaml"),
    # a Gepetto 6D loop between turned frames (rows found at load time: x, y, ry)
    "turned_weld_fivebar": str(ROOT / "tests" / "data" / "cad" / "turned_weld_fivebar.yaml"),
})
_SUITE_CACHE: dict = {}


def suite_robot(name):
    if name not in _SUITE_CACHE:
        import warnings

        with warnings.catch_warnings():  # CAD fixtures name meshes that are not shipped (on purpose)
            warnings.filterwarnings("ignore", message=".*mesh file", category=UserWarning)
            _SUITE_CACHE[name] = pc.load_robot(SUITE[name])
    return _SUITE_CACHE[name]


def _perturbed(robot, q, rng, size=0.05):
    """q moved off the closure manifold by a random tangent step of max-norm ``size``."""
    return pin.integrate(robot.model, q, rng.uniform(-size, size, robot.model.nv))


@pytest.mark.parametrize("name", sorted(SUITE))
def test_K_is_the_derivative_of_Phi_at_closed_and_perturbed_configurations(name):
    """K = dPhi/dv by central differences through pin.integrate, on and off the closure manifold."""
    robot = suite_robot(name)
    data = robot.create_data()
    rng = np.random.default_rng(21)
    closed = [robot.q_ref] + random_closed_configs(robot, 2, seed=22)
    for q in closed + [_perturbed(robot, q, rng) for q in closed]:
        K = pc.closure_jacobian(robot, data, q).copy()
        K_fd = fd_closure_jacobian(robot, data, q, h=1e-6)
        assert_allclose(K, K_fd, atol=1e-8 * max(1.0, np.abs(K).max()), rtol=0, err_msg=name)
        # the combined evaluation gives the same Phi and K
        phi, K2 = closure_residual_and_jacobian(robot, data, q)
        assert_allclose(K2, K, atol=0)
        assert_allclose(phi, pc.closure_residual(robot, data, q), atol=0)


@pytest.mark.parametrize("name", sorted(SUITE))
def test_closure_drift_is_the_second_derivative_of_Phi(name):
    """gamma(q, v) = d^2/dt^2 Phi(integrate(q, t v)) at t = 0 (zero tree acceleration), closed and not."""
    from parallel_ctc.dynamics import closure_drift

    robot = suite_robot(name)
    data = robot.create_data()
    rng = np.random.default_rng(23)
    closed = [robot.q_ref] + random_closed_configs(robot, 2, seed=24)
    for q in closed + [_perturbed(robot, q, rng) for q in closed]:
        v = rng.normal(size=robot.model.nv)
        h = 1e-4
        fd2 = (pc.closure_residual(robot, data, pin.integrate(robot.model, q, h * v))
               - 2 * pc.closure_residual(robot, data, q)
               + pc.closure_residual(robot, data, pin.integrate(robot.model, q, -h * v))) / h**2
        assert_allclose(closure_drift(robot, data, q, v), fd2, atol=1e-5 * max(1.0, np.abs(fd2).max()), err_msg=name)


def test_partial_rotation_set_leaves_a_free_spin_about_the_tool_axis():
    """foot5: the residual rotation R2^T R1 at a closed configuration is a spin about the tool axis.

    The tool axis (local x of the leg's tool frame) and the virtual platform's x axis
    coincide, the relative rotation is not small (so a Jacobian without the Jlog3 factor,
    or with world-frame rows, would be wrong: checked against finite differences), and the
    platform coordinates (ry, rz) are the spherical angles of the tool axis.
    """
    robot = suite_robot("foot5")
    data = robot.create_data()
    for q in [robot.q_ref] + random_closed_configs(robot, 2, seed=25):
        pin.framesForwardKinematics(robot.model, data.pin_data, q)
        R1 = data.pin_data.oMf[robot.model.getFrameId("tool")].rotation
        R2 = data.pin_data.oMf[robot.model.getFrameId("virtual_platform")].rotation
        assert_allclose(R1[:, 0], R2[:, 0], atol=1e-10)
        w = pin.log3(R2.T @ R1)
        assert abs(w[0]) > 0.05 and np.abs(w[1:]).max() < 1e-10
        ry, rz = robot.platform_coordinates(q)[3:]
        axis = np.array([np.cos(ry) * np.cos(rz), np.sin(rz), -np.sin(ry) * np.cos(rz)])
        assert_allclose(R1[:, 0], axis, atol=1e-10)
        # the plain difference of the frames' angular Jacobians is not dPhi/dv here
        pin.computeJointJacobians(robot.model, data.pin_data, q)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        Jw = (pin.getFrameJacobian(robot.model, data.pin_data, robot.model.getFrameId("tool"), lwa)
              - pin.getFrameJacobian(robot.model, data.pin_data, robot.model.getFrameId("virtual_platform"), lwa))[3:]
        K_fd = fd_closure_jacobian(robot, data, q)
        assert np.abs(Jw[1:] - K_fd[3:]).max() > 1e-2
        assert np.abs((R2.T @ Jw)[1:] - K_fd[3:]).max() > 1e-3
