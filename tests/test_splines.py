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
