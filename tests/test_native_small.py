"""The native kernels' small dense solvers and the estimator's analysis without condition numbers.

``native/src/small.hpp`` replaces Eigen's JacobiSVD and PartialPivLU on the step's small matrices
(J_h, A, B, K's free columns, K_d^T K_d) by a one-sided Jacobi SVD and an unblocked LU with partial
pivoting. They are checked against LAPACK through numpy, and against exact constructions, on the
matrices that break such kernels: graded, rank-deficient, with repeated singular values, zero,
permuted, not finite.

``analyze(..., conds=False)`` (the estimator's) skips the SVDs of A and B where the bound
cond_2(B) <= |B|_F |B^-1|_F (and cond_2(A) <= cond_2(B) c_S cond(J_h)) proves their flags; its
flags, rank loss, delta, beta and t_s must be those of ``conds=True`` wherever the robots go,
including on and next to their Type-1 and Type-2 singularities, where the bound cannot decide.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc import experiments as ex

from conftest import get_robot, random_closed_configs, require_native
from test_singularities import RRR_l, RRR_r, RRR_R, rrr_config

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def mod():
    require_native()
    from parallel_ctc.hotpath.native import _module

    return _module()


def _orthogonal(rng, n):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def _with_singular_values(rng, s):
    n = len(s)
    return _orthogonal(rng, n) @ np.diag(s) @ _orthogonal(rng, n).T


def _cases(rng):
    """(label, M, exact singular values or None) for n = 1..8."""
    for n in range(1, 9):
        yield f"random {n}", rng.standard_normal((n, n)), None
        yield f"graded {n}", _with_singular_values(rng, np.logspace(0, -12, n)), np.logspace(0, -12, n)
        s = np.ones(n)
        s[n // 2:] = 0.25
        yield f"repeated {n}", _with_singular_values(rng, s), s
        if n > 1:
            s = np.linspace(2.0, 1.0, n)
            s[-1] = 0.0
            yield f"rank {n - 1} of {n}", _with_singular_values(rng, s), s
        yield f"permutation {n}", np.eye(n)[rng.permutation(n)] * rng.choice([-3.0, 3.0], n), np.full(n, 3.0)
    yield "zero 4", np.zeros((4, 4)), np.zeros(4)
    yield "column scaled 6", rng.standard_normal((6, 6)) * np.logspace(0, -9, 6), None


def test_small_svd_against_lapack_and_exact_values(mod):
    rng = np.random.default_rng(7)
    for label, M, exact in _cases(rng):
        n = M.shape[0]
        s, V = (np.asarray(a) for a in mod.small_svd(M))
        ref = np.linalg.svd(M, compute_uv=False)
        smax = max(ref[0], 1e-300)
        assert np.all(np.diff(s) <= 0), label  # descending
        assert np.abs(s - ref).max() <= 16 * n * EPS * smax, label
        if exact is not None:
            assert np.abs(s - np.sort(exact)[::-1]).max() <= 32 * n * EPS * max(smax, 1.0), label
        assert np.abs(V.T @ V - np.eye(n)).max() <= 8 * n * EPS, label  # orthogonal
        # the columns of V are right singular vectors: |M v_i| = s_i and M v_i orthogonal to M v_j
        MV = M @ V
        assert np.abs(np.linalg.norm(MV, axis=0) - s).max() <= 16 * n * EPS * smax, label
        G = MV.T @ MV
        assert np.abs(G - np.diag(np.diag(G))).max() <= 16 * n * EPS * smax ** 2, label


def test_small_svd_of_a_matrix_with_nan_is_nan(mod):
    M = np.eye(3)
    M[1, 2] = math.nan
    s, V = mod.small_svd(M)
    assert np.all(np.isnan(s)) and np.array_equal(np.asarray(V), np.eye(3))


def test_small_lu_solve_against_lapack(mod):
    rng = np.random.default_rng(11)
    for n in (1, 2, 3, 6, 12, 17, 18, 24, 30):
        for cond in (1.0, 1e6, 1e12):
            A = _with_singular_values(rng, np.logspace(0, -math.log10(cond), n)) if n > 1 else np.array([[0.5]])
            B = rng.standard_normal((n, 7))
            ok, X = mod.small_lu_solve(A, B)
            X = np.asarray(X)
            assert ok
            # backward stable: a residual of a few ulps of |A| |X| (LAPACK's dgesv bound), whatever cond
            assert np.abs(A @ X - B).max() <= 8 * n * EPS * np.abs(A).max() * np.abs(X).max() + 1e-300
            assert np.abs(X - np.linalg.solve(A, B)).max() <= 1e3 * n * EPS * cond * np.abs(X).max()
    P = np.eye(5)[[3, 0, 4, 1, 2]]  # pivoting through a permutation is exact
    ok, X = mod.small_lu_solve(P, np.eye(5))
    assert ok and np.array_equal(np.asarray(X), P.T)


def test_small_lu_solve_reports_singular_and_non_finite(mod):
    ok, X = mod.small_lu_solve(np.array([[1.0, 2.0], [2.0, 4.0]]), np.ones((2, 1)))
    assert not ok
    ok, _ = mod.small_lu_solve(np.array([[1.0, math.nan], [0.0, 1.0]]), np.ones((2, 1)))
    assert not ok


def _native_robot(name):
    require_native()
    robot = pc.load_robot(name, backend="native")
    d = robot.create_data()
    assert d.kernels.backend == "native"
    return robot, d


def _near_crossing(robot, d):
    """Configurations of the robot's reference crossing next to its Type-2 singularity: the planned
    pose bisected to the sign change of delta, and poses 1e-9, 1e-6, 1e-3 of the crossing away."""
    ref = ex.load_reference(robot.name)
    plan = ex.reference_plan(robot, ref)
    T = float(plan.trajectory.times[-1])
    at = lambda t: plan.sample(np.array([t])).q[0]  # noqa: E731
    delta = lambda t: pc.analyze(robot, d, at(t), closure_tol=None).delta  # noqa: E731
    ts = np.linspace(0.0, T, 200)
    dl = np.array([delta(t) for t in ts])
    i = int(np.flatnonzero(np.sign(dl[:-1]) != np.sign(dl[1:]))[0])
    lo, hi = ts[i], ts[i + 1]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(delta(mid)) == np.sign(delta(lo)) else (lo, mid)
    return [at(lo + s * h * T) for s in (-1.0, 1.0) for h in (0.0, 1e-9, 1e-6, 1e-3)]


def _compare(robot, d, qs):
    """analyze(conds=False) against analyze(conds=True) at each q; how many the bound decided."""
    k = d.kernels
    ws_a, ws_b = robot.workspace(d), k.workspace()
    proved = 0
    for q in qs:
        full = k.analyze(ws_a, q, 0.0, False, None, conds=True)
        t_full = np.array(ws_a.t_s)
        lean = k.analyze(ws_b, q, 0.0, False, None, conds=False)
        assert (lean.flags, lean.rank_loss) == (full.flags, full.rank_loss), (robot.name, full, lean)
        assert (lean.delta, lean.beta, lean.cond_J) == (full.delta, full.beta, full.cond_J)
        assert np.array_equal(np.asarray(ws_b.t_s), t_full)
        for a, b in ((lean.cond_A, full.cond_A), (lean.cond_B, full.cond_B)):  # NaN where the bound decided
            assert math.isnan(a) or a == b
        proved += math.isnan(lean.cond_A)
    return proved


@pytest.mark.parametrize("name", ["gough_stewart", "delta", "3rrr"])
def test_estimator_analysis_flags_equal_the_full_analysis(name):
    robot, d = _native_robot(name)
    regular = random_closed_configs(robot, 6, seed=5)
    assert _compare(robot, d, regular) == len(regular)  # away from singularities the bound decides
    if name != "3rrr":  # (the 3-RRR has no reference crossing)
        near = _near_crossing(robot, d)
        proved = _compare(robot, d, near)
        assert proved < len(near)  # at the singularity the SVDs decide
        assert any(pc.analyze(robot, d, q, closure_tol=None).type2 for q in near)


def test_estimator_analysis_at_type1_singularities_of_the_3rrr():
    robot, d = _native_robot("3rrr")
    x = np.array([0.0, RRR_R - 2 * RRR_l - RRR_r, 0.0])  # leg 1 stretched: B loses rank (test_singularities)
    qs = [rrr_config(robot, x + np.array([0.0, e, 0.0])) for e in (0.0, 1e-12, 1e-9, 1e-6, 1e-3)]
    assert pc.analyze(robot, d, qs[0], closure_tol=None).type1
    assert _compare(robot, d, qs) < len(qs)


@pytest.mark.parametrize("backend", ["python", "native"])
def test_estimator_report_has_the_condition_numbers_of_the_analysis(backend):
    """PlatformEstimator's report gives cond_A and cond_B as pc.analyze does at the estimate, also on
    the native backend, whose estimator kernel leaves them out (NaN) where its bound decides."""
    from parallel_ctc.estimator import PlatformEstimator

    if backend == "native":
        require_native()
    robot = pc.load_robot("gough_stewart", backend=backend)
    d = robot.create_data()
    q = random_closed_configs(robot, 1, seed=3)[0]
    est = PlatformEstimator(robot, q)
    n = robot.n
    q_est, _, rep = est.estimate(q[robot.idx_qa], np.zeros(n), np.zeros(n), t=0.0)
    ref = pc.analyze(robot, d, q_est)
    assert math.isfinite(rep.cond_A) and math.isfinite(rep.cond_B)
    assert rep.cond_A == pytest.approx(ref.cond_A, rel=1e-9) and rep.cond_B == pytest.approx(ref.cond_B, rel=1e-9)
    assert rep.singularity == ref.singularity == "none"
