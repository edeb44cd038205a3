"""Geometry: FGM / IGM, assembly and working modes, continuation, solver errors."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

import parallel_ctc as pc
from conftest import DATA, frame_xy, get_robot, random_closed_configs

L_5, A_5 = 0.090, 0.118
Y_S = math.sqrt(L_5**2 - (L_5 - A_5 / 2) ** 2)


# ------------------------------------------------------------------------------ five-bar
def test_fivebar_two_assembly_modes_at_the_reference(fivebar):
    data = fivebar.create_data()
    modes = pc.assembly_modes(fivebar, None, fivebar.actuated(fivebar.q_ref))
    assert len(modes) == 2
    xs = [fivebar.platform_coordinates(q) for q in modes]
    assert any(np.allclose(x, [0.0, 0.15], atol=1e-9) for x in xs)
    # the other mode is the reflection of C across the line B_1 B_2
    B1, B2 = frame_xy(fivebar, data, modes[0], "distal_1"), frame_xy(fivebar, data, modes[0], "distal_2")
    u = (B2 - B1) / np.linalg.norm(B2 - B1)
    C = xs[0] - B1
    refl = B1 + 2 * (C @ u) * u - C
    assert_allclose(xs[1], refl, atol=1e-9)
    signs = {pc.analyze(fivebar, data, q).assembly_mode for q in modes}
    assert signs == {-1, 1}
    for q in modes:
        assert_allclose(fivebar.actuated(q), fivebar.actuated(fivebar.q_ref), atol=0)
        assert_allclose(pc.closure_residual(fivebar, data, q), 0.0, atol=1e-10)


def test_fivebar_assembly_modes_near_the_type2_point(fivebar):
    """At the Type-2 point the circles of centres B_1, B_2 (radius l) are tangent: moving the
    motors so that B_1 and B_2 get closer gives 2 assembly modes (one on each side of the
    line B_1 B_2, of opposite aspects), moving them apart gives none."""
    data = fivebar.create_data()
    q_s = pc.inverse_geometry(fivebar, data, [0.0, Y_S])
    qa_s = fivebar.actuated(q_s)
    modes = pc.assembly_modes(fivebar, None, qa_s + np.array([-0.02, 0.02]))
    assert len(modes) == 2
    assert {pc.analyze(fivebar, data, q).assembly_mode for q in modes} == {-1, 1}
    ys = sorted(fivebar.platform_coordinates(q)[1] for q in modes)
    assert ys[0] < Y_S < ys[1] + 0.02
    assert pc.assembly_modes(fivebar, None, qa_s + np.array([0.02, -0.02])) == []


def test_fivebar_four_working_modes(fivebar):
    data = fivebar.create_data()
    sols = pc.working_modes(fivebar, None, [0.0, 0.15])
    labels = [pc.working_mode(fivebar, data, q) for q in sols]
    assert len(sols) == 4
    assert set(labels) == {(1, 1), (1, -1), (-1, 1), (-1, -1)}
    for q in sols:
        assert_allclose(fivebar.platform_coordinates(q), [0.0, 0.15], atol=1e-12)
    # the reference working mode: both elbows outward (B_1 left of A_1, B_2 right of A_2)
    q = pc.inverse_geometry(fivebar, data, [0.0, 0.15])
    assert frame_xy(fivebar, data, q, "distal_1")[0] < -A_5 / 2
    assert frame_xy(fivebar, data, q, "distal_2")[0] > A_5 / 2


@pytest.mark.parametrize("label", [(1, 1), (1, -1), (-1, 1), (-1, -1)])
def test_fivebar_igm_with_working_mode(fivebar, label):
    data = fivebar.create_data()
    q = pc.inverse_geometry(fivebar, data, [0.02, 0.12], working_mode=label)
    assert pc.working_mode(fivebar, data, q) == label
    assert_allclose(fivebar.platform_coordinates(q), [0.02, 0.12], atol=1e-12)


def test_fivebar_fgm_igm_round_trip(fivebar):
    data = fivebar.create_data()
    rng = np.random.default_rng(20)
    for _ in range(5):
        x = np.array([rng.uniform(-0.03, 0.03), rng.uniform(0.10, 0.15)])
        q = pc.inverse_geometry(fivebar, data, x)
        q2 = pc.forward_geometry(fivebar, data, fivebar.actuated(q), guess=fivebar.q_ref)
        assert_allclose(fivebar.platform_coordinates(q2), x, atol=1e-10)
        q3 = pc.inverse_geometry(fivebar, data, fivebar.platform_coordinates(q2))
        assert_allclose(fivebar.actuated(q3), fivebar.actuated(q), atol=1e-10)


def test_fivebar_fgm_with_assembly_mode_choice(fivebar):
    data = fivebar.create_data()
    qa = fivebar.actuated(fivebar.q_ref)
    ref_mode = pc.analyze(fivebar, data, fivebar.q_ref).assembly_mode
    q = pc.forward_geometry(fivebar, data, qa, assembly_mode=-ref_mode)
    assert pc.analyze(fivebar, data, q).assembly_mode == -ref_mode
    assert not np.allclose(fivebar.platform_coordinates(q), [0.0, 0.15])
    q = pc.forward_geometry(fivebar, data, qa, assembly_mode=ref_mode)
    assert_allclose(fivebar.platform_coordinates(q), [0.0, 0.15], atol=1e-10)


def test_fivebar_continuation_crosses_the_type2_point_on_its_branch(fivebar):
    """The paper's path P0 -> Pf along the y axis: IGM continuation keeps the working mode,
    and the FGM continuation of the resulting q_a path returns the same platform points
    (the assembly mode changes at the singular point without a branch jump)."""
    data = fivebar.create_data()
    ys = np.linspace(0.15, 0.02, 40)
    path = np.column_stack([np.zeros_like(ys), ys])
    qs = pc.continuation(fivebar, None, path, fivebar.q_ref, kind="igm")
    assert {pc.working_mode(fivebar, data, q) for q in qs} == {pc.working_mode(fivebar, data, fivebar.q_ref)}
    qs2 = pc.continuation(fivebar, None, [fivebar.actuated(q) for q in qs], fivebar.q_ref, kind="fgm")
    assert_allclose([fivebar.platform_coordinates(q) for q in qs2], path, atol=1e-8)


def test_fgm_reports_non_convergence_with_the_residual(fivebar):
    """q_a = (pi, 0): B_1 and B_2 are 2 (l + a/2) = 0.298 m > 2 l apart, no closure exists."""
    data = fivebar.create_data()
    with pytest.raises(pc.ConvergenceError, match=r"did not converge in \d+ iterations: residual") as exc:
        pc.forward_geometry(fivebar, data, [math.pi, 0.0])
    assert exc.value.residual > 1e-3
    assert isinstance(exc.value, pc.ClosureError) and isinstance(exc.value, RuntimeError)


def test_igm_out_of_reach_raises(fivebar):
    data = fivebar.create_data()
    with pytest.raises(pc.ConvergenceError, match="out of the workspace"):
        pc.inverse_geometry(fivebar, data, [0.0, 0.3])


def test_igm_unavailable_working_mode_lists_the_available_ones(fivebar):
    data = fivebar.create_data()
    with pytest.raises(pc.ClosureError, match=r"available: \["):
        pc.inverse_geometry(fivebar, data, [0.0, 0.15], working_mode=(1, 1, 1))


@pytest.mark.parametrize("bad", [[0.1], [0.1, 0.2, 0.3], [np.nan, 0.1]])
def test_geometry_rejects_bad_vectors(fivebar, bad):
    data = fivebar.create_data()
    with pytest.raises(pc.InvalidInputError, match="actuated coordinates q_a"):
        pc.forward_geometry(fivebar, data, bad)
    with pytest.raises(pc.InvalidInputError, match="platform coordinates x"):
        pc.inverse_geometry(fivebar, data, bad)


def test_continuation_rejects_an_unknown_kind(fivebar):
    with pytest.raises(pc.InvalidInputError, match="'fgm' or 'igm'"):
        pc.continuation(fivebar, None, [[0.0, 0.15]], fivebar.q_ref, kind="ik")


# ------------------------------------------------------------------------------ 3-RRR
R_3, r_3, L1_3, L2_3 = 0.25, 0.06, 0.15, 0.15
ANG_3 = [math.pi / 2 + 2 * math.pi * k / 3 for k in range(3)]
A_3 = [R_3 * np.array([math.cos(t), math.sin(t)]) for t in ANG_3]
c_3 = [r_3 * np.array([math.cos(t), math.sin(t)]) for t in ANG_3]


def rrr_modes_independent(q_a, n=200_001):
    """Assembly modes of the 3-RRR by a scan of theta (independent of the package).

    For each theta, legs 1 and 2 put P on two circles (centres B_i - R(theta) c_i, radius
    l2); each of their two intersections is a continuous branch, on which the residual of
    leg 3, |P + R(theta) c_3 - B_3|^2 - l2^2, changes sign at every assembly mode.
    Returns the list of (theta, P).
    """
    B = [A_3[i] + L1_3 * np.array([math.cos(q_a[i]), math.sin(q_a[i])]) for i in range(3)]
    th = np.linspace(-math.pi, math.pi, n)
    cs, sn = np.cos(th), np.sin(th)

    def rc(i):
        return np.stack([cs * c_3[i][0] - sn * c_3[i][1], sn * c_3[i][0] + cs * c_3[i][1]], 1)

    O1, O2 = B[0] - rc(0), B[1] - rc(1)
    dv = O2 - O1
    D = np.linalg.norm(dv, axis=1)
    ok = (D < 2 * L2_3) & (D > 1e-12)
    h = np.sqrt(np.clip(L2_3**2 - (D / 2) ** 2, 0.0, None))
    perp = np.stack([-dv[:, 1], dv[:, 0]], 1) / np.maximum(D, 1e-300)[:, None]
    roots = []
    for s in (1.0, -1.0):
        P = (O1 + O2) / 2 + s * h[:, None] * perp
        f = np.where(ok, np.sum((P + rc(2) - B[2]) ** 2, 1) - L2_3**2, np.nan)
        for k in np.flatnonzero(f[:-1] * f[1:] < 0):
            roots.append((th[k], P[k]))
    return roots


@pytest.mark.parametrize("q_a", [None, [-2.4882, 0.6609, 2.6417], [-1.1306, 0.6606, 1.7554]])
def test_rrr_assembly_modes_match_an_independent_scan(rrr, q_a):
    data = rrr.create_data()
    q_a = rrr.actuated(rrr.q_ref) if q_a is None else np.array(q_a)
    expected = rrr_modes_independent(q_a)
    modes = pc.assembly_modes(rrr, None, q_a)
    assert 2 <= len(expected) <= 6
    assert len(modes) == len(expected)
    got = sorted(((rrr.platform_coordinates(q)[2] + math.pi) % (2 * math.pi) - math.pi) for q in modes)
    assert_allclose(got, sorted(t for t, _ in expected), atol=1e-4)
    for q in modes:
        assert_allclose(pc.closure_residual(rrr, data, q), 0.0, atol=1e-10)
        assert_allclose(rrr.actuated(q), q_a, atol=0)


def test_rrr_eight_working_modes(rrr):
    data = rrr.create_data()
    sols = pc.working_modes(rrr, None, [0.0, 0.0, 0.0])
    labels = {pc.working_mode(rrr, data, q) for q in sols}
    assert len(sols) == 8 and len(labels) == 8


# ------------------------------------------------------------------------------ Gough-Stewart
def test_gough_stewart_assembly_modes_are_distinct_closed_poses(gough):
    data = gough.create_data()
    qa = gough.actuated(gough.q_ref)
    modes = pc.assembly_modes(gough, None, qa, n_seeds=32)
    assert len(modes) >= 2
    xs = np.array([gough.platform_coordinates(q) for q in modes])
    assert any(np.allclose(x, gough.platform_coordinates(gough.q_ref), atol=1e-8) for x in xs)
    for q in modes:
        assert_allclose(pc.closure_residual(gough, data, q), 0.0, atol=1e-10)
    for i in range(len(modes)):
        for j in range(i):
            assert np.max(np.abs(xs[i] - xs[j])) > 1e-6


def test_gough_stewart_dedupes_opposite_quaternions(gough):
    """q and q with the quaternion negated are the same pose: one assembly mode."""
    from parallel_ctc.geometry.seeding import _dedupe, _platform_key

    q = np.array(gough.q_ref)
    q2 = q.copy()
    i = gough.idx_qx
    q2[i[3:7]] *= -1
    assert len(_dedupe(gough, [q, q2], lambda v: _platform_key(gough, v))) == 1


def test_solve_closure_can_leave_the_jacobian_at_the_solution():
    import pinocchio as pin

    from parallel_ctc.geometry import closure_jacobian, solve_closure

    robot = pc.load_robot("fivebar")
    data = robot.create_data()
    q0 = robot.q_ref.copy()
    q0[robot.idx_qa] += [0.01, -0.02]
    q = solve_closure(robot, data, q0, "passive_platform", jacobian_at_solution=True)
    np.testing.assert_allclose(data.K_full, closure_jacobian(robot, robot.create_data(), q), atol=1e-14)
    q_plain = solve_closure(robot, robot.create_data(), q0, "passive_platform")
    np.testing.assert_allclose(pin.difference(robot.model, q_plain, q), 0.0, atol=1e-12)


# ------------------------------------------------------------------------------ assembly-mode search
KIN = DATA / "kin"


def _circle_intersections(c1, c2, r):
    """The intersections of two circles of radius r (independent closed form)."""
    dv = c2 - c1
    D = float(np.linalg.norm(dv))
    if D > 2 * r:
        return []
    h = math.sqrt(max(r * r - D * D / 4, 0.0))
    mid = (c1 + c2) / 2
    perp = np.array([-dv[1], dv[0]]) / D
    return [mid + h * perp, mid - h * perp] if h > 0 else [mid]


def test_degenerate_joint_limits_are_treated_as_absent():
    """fivebar_nolimits: Pinocchio reads lower = upper = 0; seeds then use [-pi, pi] (revolute)
    and +-a geometric scale (prismatic), not the single point 0."""
    from parallel_ctc.geometry.seeding import _geometric_scale, joint_range

    r = pc.load_robot(KIN / "fivebar_nolimits.yaml")
    assert np.all(r.model.lowerPositionLimit == 0) and np.all(r.model.upperPositionLimit == 0)
    assert joint_range(r, r.joint_id("d1")) == (-math.pi, math.pi)
    s = _geometric_scale(r)
    assert joint_range(r, r.joint_id("x")) == (-s, s)
    assert 2 * L_5 < s < 10.0  # at least the reach of a leg, and bounded
    # usable limits are kept (cut to one turn for a revolute)
    f = pc.load_robot("fivebar")
    assert joint_range(f, f.joint_id("x")) == (-0.5, 0.5)
    lo, hi = joint_range(f, f.joint_id("d1"))
    assert lo == pytest.approx(-2 * math.pi) and hi == pytest.approx(0.0)


def test_position_limits_are_the_urdf_s_or_absent(capsys):
    """robot.position_limits: the URDF's lower/upper (read here from the XML itself) where given;
    (-inf, inf) where a <limit> has no lower/upper (Pinocchio's 0, 0); `check` says "none"."""
    import xml.etree.ElementTree as ET

    from parallel_ctc.cli import main

    f = pc.load_robot("fivebar")
    root = ET.parse(f.urdf_path).getroot()
    checked = 0
    for j in root.iter("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None and lim.get("lower") is not None:
            assert f.position_limits(j.get("name")) == (float(lim.get("lower")), float(lim.get("upper")))
            checked += 1
    assert checked >= 4  # q1, q2, d1, d2 at least
    r = pc.load_robot(KIN / "fivebar_nolimits.yaml")
    for name in ("q1", "q2", "d1", "x"):
        assert r.position_limits(name) == (-math.inf, math.inf)
    assert main(["check", str(KIN / "fivebar_nolimits.yaml")]) == 0
    assert "actuated position limits: q1 none, q2 none" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["fivebar", "fivebar_nolimits"])
def test_fivebar_mode_count_equals_the_circle_intersections(name):
    """Both modes found with or without joint limits: C is an intersection of the circles of
    radius l centred at the elbows B_1, B_2 (closed form, 2 away from Type 2)."""
    r = get_robot("fivebar") if name == "fivebar" else pc.load_robot(KIN / "fivebar_nolimits.yaml")
    base = [np.array([-A_5 / 2, 0.0]), np.array([A_5 / 2, 0.0])]
    for q in [r.q_ref] + random_closed_configs(r, 3, seed=41):
        q_a = r.actuated(q)
        B = [base[i] + L_5 * np.array([math.cos(q_a[i]), math.sin(q_a[i])]) for i in range(2)]
        expected = _circle_intersections(B[0], B[1], L_5)
        modes = pc.assembly_modes(r, None, q_a)
        assert len(modes) == len(expected) == 2
        for q2 in modes:
            assert min(np.abs(r.platform_coordinates(q2) - C).max() for C in expected) < 1e-9


def test_exact_type2_actuated_coordinates_give_one_mode(fivebar):
    """At the Type-2 q_a the circles are tangent: one mode (a double root), not the 11 that
    Newton's sqrt(tol)-accurate solutions used to give."""
    data = fivebar.create_data()
    q_s = pc.inverse_geometry(fivebar, data, [0.0, Y_S])
    modes = pc.assembly_modes(fivebar, None, fivebar.actuated(q_s))
    assert len(modes) == 1
    assert_allclose(fivebar.platform_coordinates(modes[0]), [0.0, Y_S], atol=1e-5)


@pytest.mark.parametrize("q_a", [None, [-2.4882, 0.6609, 2.6417], [-1.1306, 0.6606, 1.7554]])
def test_rrr_without_limits_finds_the_modes_of_the_independent_scan(q_a):
    r = pc.load_robot(KIN / "3rrr_nolimits.yaml")
    assert np.all(r.model.lowerPositionLimit == 0) and r.workspace_lower is None
    q_a = r.actuated(r.q_ref) if q_a is None else np.array(q_a)
    expected = rrr_modes_independent(q_a)
    modes = pc.assembly_modes(r, None, q_a)
    assert len(modes) == len(expected)
    got = sorted(((r.platform_coordinates(q)[2] + math.pi) % (2 * math.pi) - math.pi) for q in modes)
    assert_allclose(got, sorted(t for t, _ in expected), atol=1e-4)


def test_gough_stewart_modes_at_the_reference_are_closed_under_its_symmetries(gough):
    """At the reference all six leg lengths are equal, so the solution set is invariant under
    the mirror through the base plane (S = diag(1, 1, -1): (R, p) -> (S R S, S p); the platform
    joints lie in the platform's z = 0 plane) and under the layout's 120-degree rotation about
    z (legs permuted). The reference is fixed by the rotation: {reference, mirror} and an orbit
    of three with its mirror, 8 modes. This is what we can justify: a lower bound on the
    (up to 40) real solutions; 1024 seeds find no more."""
    data = gough.create_data()
    q_a = gough.actuated(gough.q_ref)
    modes = pc.assembly_modes(gough, None, q_a)
    assert len(modes) == 8
    poses = []
    for q in modes:
        assert_allclose(pc.closure_residual(gough, data, q), 0.0, atol=1e-10)
        assert_allclose(gough.actuated(q), q_a, atol=0)
        pin.framesForwardKinematics(gough.model, data.pin_data, q)
        M = data.pin_data.oMf[gough.model.getFrameId("platform")]
        poses.append((M.rotation.copy(), M.translation.copy()))
    S = np.diag([1.0, 1.0, -1.0])
    c, s = math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def found(R, p):
        return any(np.abs(R - R2).max() < 1e-7 and np.abs(p - p2).max() < 1e-7 for R2, p2 in poses)

    for R, p in poses:
        assert found(S @ R @ S, S @ p)
        assert found(Rz @ R @ Rz.T, Rz @ p)
    assert sum(p[2] > 0 for _, p in poses) == 4


@pytest.mark.parametrize("name", [pytest.param("gough_stewart", marks=pytest.mark.slow),
                                  pytest.param("3rrr", marks=pytest.mark.slow), "fivebar_nolimits"])
def test_default_mode_search_finds_what_a_much_larger_search_finds(name):
    """Away from the reference (where continuation from its modes and seed rounds must do the
    work), the default search finds as many modes as 256 seeds of another random stream,
    each closed, at the given q_a, pairwise distinct. (The 6-UPS: 8 or 12 here, of up to 40.)"""
    r = get_robot(name) if name != "fivebar_nolimits" else pc.load_robot(KIN / "fivebar_nolimits.yaml")
    data = r.create_data()
    for q in random_closed_configs(r, 2, seed=5):
        q_a = r.actuated(q)
        modes = pc.assembly_modes(r, None, q_a)
        big = pc.assembly_modes(r, None, q_a, n_seeds=256, seed=1)
        assert len(modes) == len(big) >= 2
        for m in modes:
            assert_allclose(pc.closure_residual(r, data, m), 0.0, atol=1e-10)
            assert_allclose(r.actuated(m), q_a, atol=0)
        xs = [r.platform_coordinates(m) for m in modes]
        assert min(np.abs(a - b).max() for i, a in enumerate(xs) for b in xs[:i]) > 1e-6


def test_mode_searches_and_continuation_take_data_second(fivebar):
    """assembly_modes, working_modes and continuation take (robot, data, ...) as every algorithm does
    (data None: a fresh one); the older data= keyword after the arguments still works, with a
    DeprecationWarning. forward_geometry and assembly_mode live in geometry, kinematics re-exports them."""
    d = fivebar.create_data()
    qa, x = fivebar.actuated(fivebar.q_ref), [0.0, 0.15]
    modes = pc.assembly_modes(fivebar, d, qa)
    assert len(modes) == 2 and all(np.array_equal(a, b) for a, b in zip(modes, pc.assembly_modes(fivebar, None, qa)))
    with pytest.warns(DeprecationWarning, match=r"pass data second, assembly_modes\(robot, data, \.\.\.\)"):
        old = pc.assembly_modes(fivebar, qa, data=d)
    assert all(np.array_equal(a, b) for a, b in zip(modes, old))
    with pytest.warns(DeprecationWarning, match="working_modes"):
        old = pc.working_modes(fivebar, x)
    assert all(np.array_equal(a, b) for a, b in zip(pc.working_modes(fivebar, d, x), old))
    path = [[0.0, 0.15], [0.0, 0.16]]
    with pytest.warns(DeprecationWarning, match="continuation"):
        old = pc.continuation(fivebar, path, fivebar.q_ref, kind="igm", data=d)
    assert np.array_equal(old, pc.continuation(fivebar, d, path, fivebar.q_ref, kind="igm"))
    from parallel_ctc import kinematics

    assert kinematics.forward_geometry is pc.geometry.forward_geometry is pc.forward_geometry
    assert kinematics.assembly_mode is pc.geometry.assembly_mode
    assert pc.assembly_mode(fivebar, d, modes[0]) == pc.analyze(fivebar, d, modes[0]).assembly_mode
    assert {pc.assembly_mode(fivebar, d, q) for q in modes} == {-1, 1}


def test_assembly_modes_are_counted_by_platform_pose_not_by_coordinates():
    """Euler-angle coordinates give a rotation many coordinate triples ((a, b, c) and
    (a + pi, pi - b, c + pi), angles off by 2 pi): the modes of the 6-UPS with Euler platform
    coordinates are the poses of the built-in 6-UPS (a free-flyer platform, the same mechanism),
    one mode per pose. Poses from plain Pinocchio: the world placement of the `platform` frame."""
    def poses(robot, modes):
        d = robot.model.createData()
        fid = robot.model.getFrameId("platform")
        out = []
        for q in modes:
            pin.framesForwardKinematics(robot.model, d, q)
            M = d.oMf[fid]
            out.append(np.concatenate([M.translation, 0.3 * M.rotation.ravel()]))
        return out

    gough = pc.load_robot("gough_stewart")
    euler = pc.load_robot(DATA / "kin" / "gs_euler.yaml")
    qa = gough.actuated(gough.q_ref)
    pe = poses(euler, pc.assembly_modes(euler, None, qa))
    pg = poses(gough, pc.assembly_modes(gough, None, qa))
    for ps in (pe, pg):
        assert all(np.abs(ps[i] - ps[j]).max() > 1e-4 for i in range(len(ps)) for j in range(i))
    assert len(pe) == len(pg) == 8
    assert all(min(np.abs(p - g).max() for g in pg) < 1e-7 for p in pe)
