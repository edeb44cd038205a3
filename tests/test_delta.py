"""The built-in Delta robot against an independent closed-form model written here in numpy.

The Delta (robots/urdf/delta.yaml, dimensions of the Omnid delta, see robots/urdf/README.md)
has its rods' upper ball joints written the way CAD exporters write them (three revolutes in
a chain), each rod cut at its lower ball joint (a point closure to the platform), and the
platform on prismatic x, y, z joints followed by three passive revolutes (its orientation,
which the parallelograms keep level). The loader finds and locks the six idle rod spins.

The reference model below uses only the published dimensions and numpy (no Pinocchio,
no package code). Leg i (azimuth phi_i = 0, 120, 240 deg, radial unit u_i, tangent v_i):

    A_i = R u_i,   E_i(theta_i) = A_i + L (cos theta_i u_i + sin theta_i e_z)
    ||P + p_i - E_i(theta_i)|| = l,   p_i = r u_i                    (both rods of the leg)

Differentiating, with s_i = P + p_i - E_i (rod direction):

    s_i . Pd = (s_i . dE_i/dtheta_i) thetad_i,  i.e.  J_x Pd = J_q thetad,
    J_x = [s_1 s_2 s_3]^T,  J_q = diag(s_i . dE_i/dtheta_i),  J_inv = J_q^-1 J_x

so qd_a = J_inv xd with the package's convention (eq. 3: J_inv = -B^-1 A). Type 2:
det J_x = 0; Type 1: s_i . dE_i/dtheta_i = 0. FGM: the platform centre is at distance l
of the three points C_i = E_i - p_i (intersection of three spheres, two solutions).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from conftest import ROOT, load_generator

YAML = ROOT / "robots" / "urdf" / "delta.yaml"
pytestmark = pytest.mark.skipif(not YAML.is_file(), reason="robots/urdf/delta.yaml not generated yet")

# published dimensions (Omnid delta), m
R_BASE, R_PLAT, L_ARM, L_ROD = 0.18, 0.062, 0.200, 0.368
W_RODS = 0.05  # distance between the two rods of a parallelogram (robots/generate.py, not published)
PHI = np.radians([0.0, 120.0, 240.0])
U = np.array([[math.cos(p), math.sin(p), 0.0] for p in PHI])
V = np.array([[-math.sin(p), math.cos(p), 0.0] for p in PHI])
EZ = np.array([0.0, 0.0, 1.0])


# ------------------------------------------------------------------ the closed-form reference
def elbow(i, th):
    return R_BASE * U[i] + L_ARM * (math.cos(th) * U[i] + math.sin(th) * EZ)


def d_elbow(i, th):
    return L_ARM * (-math.sin(th) * U[i] + math.cos(th) * EZ)


def igm(P):
    """Arm angles (rad) of the elbows-out working mode for the platform centre P (m)."""
    th = np.empty(3)
    for i in range(3):
        d = P + (R_PLAT - R_BASE) * U[i]  # A_i to P + p_i
        a, b = d @ U[i], d @ EZ
        c = (d @ d + L_ARM**2 - L_ROD**2) / (2 * L_ARM)
        rho = math.hypot(a, b)
        assert abs(c) <= rho, f"P = {P} out of reach of leg {i + 1}"
        th[i] = math.atan2(b, a) - math.acos(c / rho)
    return th


def rod_vectors(P, th):
    """Rows s_i = P + p_i - E_i(theta_i) (3, 3), m."""
    return np.array([P + R_PLAT * U[i] - elbow(i, th[i]) for i in range(3)])


def j_q(P, th):
    S = rod_vectors(P, th)
    return np.array([S[i] @ d_elbow(i, th[i]) for i in range(3)])


def j_inv(P, th):
    return rod_vectors(P, th) / j_q(P, th)[:, None]


def fgm(th):
    """The two platform centres for the arm angles th (three-sphere intersection), upper first."""
    C = np.array([elbow(i, th[i]) - R_PLAT * U[i] for i in range(3)])
    ex = C[1] - C[0]
    d = np.linalg.norm(ex)
    ex = ex / d
    a = ex @ (C[2] - C[0])
    ey = C[2] - C[0] - a * ex
    ey = ey / np.linalg.norm(ey)
    b = ey @ (C[2] - C[0])
    n = np.cross(ex, ey)
    x = d / 2
    y = (a * a + b * b - 2 * a * x) / (2 * b)
    h = math.sqrt(L_ROD**2 - x * x - y * y)
    sols = [C[0] + x * ex + y * ey + s * h * n for s in (1.0, -1.0)]
    return sorted(sols, key=lambda p: -p[2])


def bisect(f, a, b, tol=1e-12):
    fa = f(a)
    assert fa * f(b) < 0, "no sign change in the bracket"
    while b - a > tol:
        m = 0.5 * (a + b)
        fm = f(m)
        if fa * fm <= 0:
            b = m
        else:
            a, fa = m, fm
    return 0.5 * (a + b)


def rod_ends(th):
    """World upper-ball centres B_ik and platform-frame lower-ball points p_ik (6, 3) each."""
    B, p = [], []
    for i in range(3):
        for s in (1.0, -1.0):
            B.append(elbow(i, th[i]) + s * W_RODS / 2 * V[i])
            p.append(R_PLAT * U[i] + s * W_RODS / 2 * V[i])
    return np.array(B), np.array(p)


def _hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _exp(v):
    t = np.linalg.norm(v)
    K = _hat(v)
    if t < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + math.sin(t) / t * K + (1 - math.cos(t)) / t**2 * K @ K


def all_poses(th, n_seeds=300, seed=0):
    """Every platform pose (P, R_p) closing the six rods for the arm angles th.

    Independent of the three-sphere model: Newton on the six rod lengths
    ||P + R_p p_ik - B_ik|| = l over (P, R_p) in R^3 x SO(3) from random seeds (rotations
    uniform), so modes with a rotated platform (parallelograms closed as twisted
    quadrilaterals, as ball joints allow) are found too.
    """
    B, p = rod_ends(th)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_seeds):
        P = rng.uniform([-0.5, -0.5, -0.5], [0.5, 0.5, 0.6])
        qq = rng.normal(size=4)
        Rm = pin.Quaternion(*(qq / np.linalg.norm(qq))).matrix()
        for _ in range(60):
            Rp = p @ Rm.T
            d = P + Rp - B
            f = (d * d).sum(axis=1) - L_ROD**2
            if np.abs(f).max() < 1e-14:
                if all(np.abs(P - o[0]).max() > 1e-7 or np.abs(Rm - o[1]).max() > 1e-7 for o in out):
                    out.append((P.copy(), Rm.copy()))
                break
            J = np.hstack([2 * d, -2 * np.einsum("kj,kji->ki", d, np.array([_hat(x) for x in Rp]))])
            dx = -np.linalg.lstsq(J, f, rcond=None)[0]
            nrm = np.linalg.norm(dx)
            if nrm > 0.2:
                dx *= 0.2 / nrm
            P, Rm = P + dx[:3], _exp(dx[3:]) @ Rm
    return out


# ------------------------------------------------------------------ fixtures and helpers
@pytest.fixture(scope="module")
def delta():
    return pc.load_robot(YAML)


def platform_pose(robot, data, q):
    pin.framesForwardKinematics(robot.model, data.pin_data, q)
    M = data.pin_data.oMf[robot.model.getFrameId("platform")]
    return M.translation.copy(), M.rotation.copy()


POSES = [(0.0, 0.0, 0.30), (0.05, -0.03, 0.28), (0.1, 0.1, 0.45), (-0.1, -0.1, 0.2), (-0.08, 0.06, 0.36)]


# ------------------------------------------------------------------ structure and mobility
def test_generator_carries_the_published_dimensions():
    p = load_generator().DELTA
    assert (p["R_base"], p["r_platform"], p["L_arm"], p["l_rod"]) == (R_BASE, R_PLAT, L_ARM, L_ROD)
    assert p["w_rods"] == W_RODS
    assert (p["m_arm"], p["c_arm"], p["m_platform"]) == (0.261, 0.0925, 0.5)


def test_counts_and_idle_spins(delta):
    """n = 3, 6 idle spins locked, m = 18 + 3 - 6 = 15 passive, nc = 18 = m + n rows."""
    assert (delta.n, delta.m, delta.nc, delta.model.nv) == (3, 15, 18, 21)
    assert len(delta.closures) == 6  # the six rods, cut at their lower ball joints
    spins = {tuple(m.joints) for m in delta.idle_motions}
    assert spins == {(f"ball_top_{i}{k}_spin",) for i in (1, 2, 3) for k in "ab"}
    for m in delta.idle_motions:
        assert m.locked_joint in m.joints and m.locked_joint.endswith("_spin")
        assert m.locked_joint not in [delta.model.names[i] for i in range(1, delta.model.njoints)]


def test_unreduced_tree_has_mobility_n_plus_idle():
    """Independently of the loader: on the raw URDF tree (27 joints) the six cut rods give 18
    independent rows, mobility 27 - 18 = 9 = n + 6 idle motions, and with theta and P fixed
    the passive null space is spanned by the six spins (the platform cannot turn)."""
    model = pin.buildModelFromUrdf(str(YAML.with_suffix(".urdf")))
    data = model.createData()
    gen = load_generator()
    vals = gen.delta_closed_pose((0.03, -0.02, 0.32))
    q = pin.neutral(model)
    for k, v in vals.items():
        q[model.joints[model.getJointId(k)].idx_q] = v
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    rows, res = [], []
    for i in (1, 2, 3):
        for k in "ab":
            f1, f2 = model.getFrameId(f"rod_{i}{k}_tip"), model.getFrameId(f"platform_{i}{k}")
            res.append(data.oMf[f1].translation - data.oMf[f2].translation)
            rows.append((pin.getFrameJacobian(model, data, f1, lwa) - pin.getFrameJacobian(model, data, f2, lwa))[:3])
    assert np.abs(res).max() < 1e-12  # the generator's closed pose closes the tree
    K = np.vstack(rows)  # (18, 27)
    assert K.shape == (18, 27) and np.linalg.matrix_rank(K) == 18
    assert model.nv - np.linalg.matrix_rank(K) == 9
    names = [model.names[i] for i in range(1, model.njoints)]
    fixed = [names.index(j) for j in ("theta1", "theta2", "theta3", "platform_x", "platform_y", "platform_z")]
    passive = [j for j in range(model.nv) if j not in fixed]  # 18 ball + 3 platform rotations
    _, s, Vt = np.linalg.svd(K[:, passive])
    Z = Vt[np.sum(s > 1e-9 * s[0]):].T  # (21, 6)
    assert Z.shape == (21, 6)
    for i in (1, 2, 3):
        for k in "ab":
            e = np.zeros(len(passive))
            e[passive.index(names.index(f"ball_top_{i}{k}_spin"))] = 1.0
            assert np.linalg.norm(Z @ (Z.T @ e) - e) < 1e-9


# ------------------------------------------------------------------ geometry and J_inv
def test_reference_is_the_elbows_out_pose_with_a_level_platform(delta):
    data = delta.create_data()
    P, Rp = platform_pose(delta, data, delta.q_ref)
    np.testing.assert_allclose(P, [0.0, 0.0, 0.30], atol=1e-12)
    np.testing.assert_allclose(Rp, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(delta.actuated(delta.q_ref), igm(P), atol=1e-9)
    assert math.degrees(igm(P)[0]) == pytest.approx(25.2509, abs=1e-4)
    rep = pc.analyze(delta, data, delta.q_ref)
    assert rep.singularity == "none" and rep.delta > 0.9  # well conditioned at home


def test_closed_form_J_inv_is_the_derivative_of_the_closed_form_igm():
    """The reference itself: J_inv = J_q^-1 J_x against central differences of igm()."""
    for P in map(np.array, POSES):
        h = 1e-6
        fd = np.column_stack([(igm(P + h * e) - igm(P - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(j_inv(P, igm(P)), fd, rtol=0, atol=1e-7)


def test_igm_and_J_inv_match_the_closed_form(delta):
    data = delta.create_data()
    for P in map(np.array, POSES):
        q = pc.inverse_geometry(delta, data, P)
        th = igm(P)
        np.testing.assert_allclose(delta.actuated(q), th, atol=1e-9)
        Pq, Rp = platform_pose(delta, data, q)
        np.testing.assert_allclose(Pq, P, atol=1e-10)
        np.testing.assert_allclose(Rp, np.eye(3), atol=1e-8)
        rep = pc.analyze(delta, data, q)
        ref = j_inv(P, th)
        assert np.max(np.abs(rep.J_inv - ref)) <= 1e-9 * np.max(np.abs(ref))
        # the FGM at nearby arm angles, from this configuration, against the three spheres
        th2 = th + np.array([0.01, -0.02, 0.015])
        q2 = pc.forward_geometry(delta, data, th2, guess=q)
        np.testing.assert_allclose(delta.platform_coordinates(q2), fgm(th2)[0], atol=1e-9)


# ------------------------------------------------------------------ singularity loci
def test_type2_locus_on_a_line_matches_det_Jx(delta):
    """Along z = 0.2 m, y = 0 the elbows-out mode meets det[s_1 s_2 s_3] = 0 near x = 0.366 m:
    the package's delta changes sign at the same x, and reports type2 with t_s in null(J_x)."""
    def det_jx(x):
        P = np.array([x, 0.0, 0.2])
        return np.linalg.det(rod_vectors(P, igm(P)))

    x_star = bisect(det_jx, 0.33, 0.372)
    data = delta.create_data()
    path = np.linspace([0.0, 0.0, 0.30], [0.33, 0.0, 0.2], 12)
    q_start = pc.continuation(delta, None, path, delta.q_ref, kind="igm")[-1]
    cache = {"q": q_start}

    def pkg_delta(x):
        q = pc.inverse_geometry(delta, data, np.array([x, 0.0, 0.2]), guess=cache["q"])
        cache["q"] = q
        return pc.analyze(delta, data, q).delta

    assert pkg_delta(0.33) > 0 and pkg_delta(0.372) < 0
    x_pkg = bisect(pkg_delta, 0.33, 0.372, tol=1e-10)
    assert abs(x_pkg - x_star) < 1e-8
    q = pc.inverse_geometry(delta, data, np.array([x_star, 0.0, 0.2]), guess=cache["q"])
    rep = pc.analyze(delta, data, q)
    assert rep.singularity == "type2" and rep.rank_loss == 1 and abs(rep.delta) < 1e-6
    P = np.array([x_star, 0.0, 0.2])
    S = rod_vectors(P, igm(P))
    assert np.linalg.norm(S @ rep.t_s) < 1e-6 * np.linalg.norm(S)
    assert np.min(np.abs(j_q(P, igm(P)))) > 0.1 * L_ARM * L_ROD  # far from Type 1 there


def test_type1_locus_on_a_q_a_line_matches_s_dot_dE(delta):
    """With theta_1 = theta_3 = 60 deg, raising theta_2 stretches leg 2 (its rod in line with its
    arm) near 122 deg: s_2 . dE_2/dtheta_2 = 0. The package, following the FGM along theta_2,
    finds det(B)/det(A) (independent of N) changing sign there and reports type1 with the lost
    actuated direction e_2."""
    lo, hi = math.radians(110.0), math.radians(130.0)

    def th_of(t2):
        return np.array([math.radians(60.0), t2, math.radians(60.0)])

    def jq2(t2):
        th = th_of(t2)
        return j_q(fgm(th)[0], th)[1]

    t_star = bisect(jq2, lo, hi)
    data = delta.create_data()
    path = np.linspace(delta.actuated(delta.q_ref), th_of(lo), 16)
    cache = {"q": pc.continuation(delta, None, path, delta.q_ref, kind="fgm")[-1]}
    np.testing.assert_allclose(delta.platform_coordinates(cache["q"]), fgm(th_of(lo))[0], atol=1e-9)

    def ratio(t2):
        q = pc.forward_geometry(delta, data, th_of(t2), guess=cache["q"])
        cache["q"] = q
        rep = pc.analyze(delta, data, q)
        return np.linalg.det(rep.B) / np.linalg.det(rep.A)

    t_pkg = bisect(ratio, lo, hi, tol=1e-10)
    assert abs(t_pkg - t_star) < 1e-8
    q = pc.forward_geometry(delta, data, th_of(t_star), guess=cache["q"])
    np.testing.assert_allclose(delta.platform_coordinates(q), fgm(th_of(t_star))[0], atol=1e-9)
    rep = pc.analyze(delta, data, q)
    assert rep.type1 and rep.singularity == "type1" and not rep.type2
    assert rep.beta < 1e-6
    np.testing.assert_allclose(np.abs(rep.t_1), [0.0, 1.0, 0.0], atol=1e-6)
    # away from it, beta is not small
    assert pc.analyze(delta, data, delta.q_ref).beta > 0.1


# ------------------------------------------------------------------ assembly modes
#: the mode count of the independent search below, at every q_a tried
N_MODES = 8


@pytest.mark.parametrize("th_deg", [None, (10.0, 40.0, 60.0), (-5.0, 70.0, 30.0)])
def test_assembly_modes_match_an_independent_search(delta, th_deg):
    """8 modes: the 2 of the three-sphere closed form (level platform, mirror images about the
    plane of the C_i) and 6 with the platform turned (at the reference by +-67 deg about the hinge direction v_i
    of one leg, whose rods stay parallel, the two other legs' rods twisted quadrilaterals),
    found alike by the package and by a Newton search on the six rod lengths written here."""
    th = delta.actuated(delta.q_ref) if th_deg is None else np.radians(th_deg)
    data = delta.create_data()
    modes = pc.assembly_modes(delta, None, th)
    ref = all_poses(th)
    assert len(ref) == N_MODES
    B, p = rod_ends(th)
    poses = [platform_pose(delta, data, q) for q in modes]
    for P, Rp in poses:  # every mode the package returns closes the six rods (checked here)
        assert np.abs(np.linalg.norm(P + p @ Rp.T - B, axis=1) - L_ROD).max() < 1e-9
        assert any(np.abs(P - P2).max() < 1e-7 and np.abs(Rp - R2).max() < 1e-6 for P2, R2 in ref)
    assert len(modes) == N_MODES
    level = sorted((P for P, Rp in poses if np.abs(Rp - np.eye(3)).max() < 1e-8), key=lambda P: -P[2])
    assert len(level) == 2
    np.testing.assert_allclose(level, fgm(th), atol=1e-9)


# ------------------------------------------------------------------ dynamics
def test_static_torque_matches_the_potential_energy(delta):
    """At rest tau = dV/dtheta with V = g [m_p z + sum_i (m_a c sin theta_i) + sum_rods m_r z_mid]:
    tau_i = g cos theta_i (m_a c + m_r L) + (m_p + 3 m_r) g (J_inv^-T e_z)_i (rod midpoints
    are halfway between elbow height and platform height)."""
    gen = load_generator().DELTA
    m_a, c, m_p, m_r = gen["m_arm"], gen["c_arm"], gen["m_platform"], gen["m_rod"]
    g = 9.81
    from parallel_ctc import dynamics as dy

    data = delta.create_data()
    for P in map(np.array, POSES):
        q = pc.inverse_geometry(delta, data, P)
        th = igm(P)
        v = np.zeros(delta.model.nv)
        tau = dy.inverse_dynamics(delta, data, q, v, v)
        ref = g * np.cos(th) * (m_a * c + m_r * L_ARM) + (m_p + 3 * m_r) * g * np.linalg.solve(j_inv(P, th).T, EZ)
        np.testing.assert_allclose(tau, ref, rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------------ viewer
def test_viewer_draws_the_delta(delta):
    """The motor axes (0, -1, 0) are unaligned revolutes: the viewer reads their axis from the
    concrete joint model, and the static page holds every visual."""
    from parallel_ctc import viz
    from parallel_ctc.viz.shapes import _joint_axis

    for i in (1, 2, 3):
        jm = delta.model.joints[delta.model.getJointId(f"theta{i}")]
        np.testing.assert_array_equal(_joint_axis(jm), [0.0, -1.0, 0.0])
    v = viz.RobotViewer(delta, locus=False)
    try:
        html = v.static_html()
    finally:
        v.close()
    assert html.count("data:application/octet-binary;base64,") > len(delta.visual_model.geometryObjects)
