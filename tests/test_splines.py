"""Splines and the quadratic programme of the crossing planner: exact basis derivatives, cost matrix, QP."""

from __future__ import annotations

import numpy as np
import pytest

from parallel_ctc.errors import PlanningError
from parallel_ctc.splines import DEGREE, basis, cost_matrix, knot_vector, solve_qp


def test_basis_derivatives_and_cost_matrix_are_exact():
    kn = knot_vector([0.0, 0.3, 0.5], [5, 3], centred=[1])
    assert not np.any(np.isclose(kn, 0.3))  # the centred waypoint sits inside a knot interval
    nb = len(kn) - DEGREE - 1
    c = np.random.default_rng(0).normal(size=nb)
    t = np.linspace(0.01, 0.49, 7)
    h = 1e-5
    for d in range(1, 4):  # derivative rows against central differences of the order below
        fd = (basis(kn, t + h, d - 1) - basis(kn, t - h, d - 1)) @ c / (2 * h)
        np.testing.assert_allclose(basis(kn, t, d) @ c, fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())
    # c^T Q c = integral of the squared jerk (dense midpoint rule)
    tt = np.linspace(0, 0.5, 400001)
    jerk = basis(kn, 0.5 * (tt[1:] + tt[:-1]), 3) @ c
    assert c @ cost_matrix(kn, 3) @ c == pytest.approx(float(np.sum(jerk**2) * (tt[1] - tt[0])), rel=1e-6)


def test_qp_matches_the_closed_form_projection_and_reports_infeasibility():
    # projection of z0 onto {sum z = 1, 0 <= z <= 1}: z = clip(z0 - nu, 0, 1) with nu set by the sum
    z0 = np.array([0.9, 0.4, -0.3, 0.2])
    z = solve_qp(np.eye(4), -z0, np.ones((1, 4)), [1.0], np.eye(4), np.zeros(4), np.ones(4))
    nu = (0.9 + 0.4 + 0.2 - 1.0) / 3  # (0.9 - nu) + (0.4 - nu) + (0.2 - nu) = 1, the third clipped at 0
    np.testing.assert_allclose(z, np.clip(z0 - nu, 0, 1), atol=1e-9)
    with pytest.raises(PlanningError) as e:  # sum z = 5 with every z <= 1: 0.25 beyond the box at best
        solve_qp(np.eye(4), -z0, np.ones((1, 4)), [5.0], np.eye(4), np.zeros(4), np.ones(4))
    assert e.value.limit == "corridor" and e.value.value == pytest.approx(0.25, abs=1e-6)


def test_sparse_basis_and_cost_are_the_dense_ones_with_local_support():
    from parallel_ctc.planning.splines import basis_sparse, cost_matrix_sparse

    kn = knot_vector([0.0, 0.3, 0.4, 0.8], [16, 32, 16], centred=[1], fine=[(1, 0.2, 0.02)])
    t = np.r_[np.linspace(0.0, 0.8, 301), kn]  # the knots themselves included (the right end too)
    for d in range(DEGREE + 1):
        B = basis_sparse(kn, t, d)
        # B-spline property: at most degree + 1 basis functions are nonzero at any t
        assert B.getnnz(axis=1).max() <= DEGREE + 1
        np.testing.assert_allclose(B.toarray(), basis(kn, t, d), rtol=0, atol=1e-12 * np.abs(B.data).max())
    for order in (3, 4):
        Q = cost_matrix_sparse(kn, order).tocoo()
        # two basis functions overlap only when their indices differ by at most the degree: banded
        assert np.abs(Q.row - Q.col).max() <= DEGREE
        np.testing.assert_allclose(Q.toarray(), cost_matrix(kn, order), rtol=0, atol=1e-12 * np.abs(Q.data).max())


def test_qp_takes_sparse_matrices_and_is_exact_on_an_active_constraint():
    import scipy.sparse as sp

    # projection of z0 onto {z1 + z2 = 1 (an equality), z1 + ... + z6 <= 1.5}: closed form with the
    # inequality active (z0 sums to 3): z = z0 - nu a - mu c
    z0 = np.array([0.9, 0.4, 0.5, 0.6, 0.3, 0.3])
    a, c = np.r_[1.0, 1.0, 0, 0, 0, 0], np.ones(6)
    M = np.array([[a @ a, a @ c], [c @ a, c @ c]])
    nu, mu = np.linalg.solve(M, [a @ z0 - 1.0, c @ z0 - 1.5])
    want = z0 - nu * a - mu * c
    assert mu > 0  # the inequality is active
    for conv in (np.asarray, sp.csr_matrix):
        z = solve_qp(conv(np.eye(6)), -z0, conv(a[None, :]), [1.0], conv(c[None, :]), [-10.0], [1.5])
        np.testing.assert_allclose(z, want, rtol=0, atol=1e-10)


def test_programme_rows_are_sparse_with_local_support():
    import scipy.sparse as sp

    import parallel_ctc as pc
    from parallel_ctc.planning.crossing import _parse_waypoints
    from parallel_ctc.planning.programme import _Programme

    robot = pc.load_robot("fivebar")
    wps = _parse_waypoints(robot, [(0.0, [0.0, 0.15], "rest"), (0.3, [0.0, 0.0845], "cross"),
                                   (0.4, [0.0, 0.02], "rest"), (0.5, [0.0, 0.0845], "cross"), (0.8, [0.0, 0.15], "rest")])
    prog = _Programme(robot, wps, "jerk", 0.1)
    A, _ = prog.equalities()
    C, lo, hi = prog.inequalities()
    Cp, _, _ = prog.progress_rows()
    assert sp.issparse(prog.H) and sp.issparse(A) and sp.issparse(C) and sp.issparse(Cp)
    # every row involves, per coordinate, the degree + 1 control points whose support holds its instant
    for M in (A, C, Cp):
        assert M.shape[1] == prog.nz and M.getnnz(axis=1).max() <= robot.n * (DEGREE + 1)
    H = prog.H.tocoo()  # one banded block per coordinate
    assert np.all(H.row // prog.nb == H.col // prog.nb) and np.abs(H.row - H.col).max() <= DEGREE


def test_the_limit_samples_are_computed_once_per_plan():
    import parallel_ctc as pc
    from parallel_ctc.planning.trajectory import _sample
    from parallel_ctc.planning.verify import _limit_times

    robot = pc.load_robot("fivebar")
    plan = pc.paper_trajectory(robot)
    times = _limit_times(plan)
    js, tau = _sample(plan, times, efforts=True)  # the planner's checks (the speed search, the limit check) ask twice
    js2, tau2 = _sample(plan, times, efforts=True)
    assert js2 is js and tau2 is tau
    js3, _ = _sample(plan, times[::2], efforts=True)  # other times: sampled again
    np.testing.assert_allclose(js3.q_a, js.q_a[::2], rtol=0, atol=1e-9)
