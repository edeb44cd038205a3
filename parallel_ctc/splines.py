"""Spline trajectories and the quadratic programme of the crossing planner: an alias module.

They live in :mod:`parallel_ctc.planning.splines` (the B-spline basis, the cost, x(t)) and
:mod:`parallel_ctc.planning.qp` (the ProxQP solve).
"""

from __future__ import annotations

from .planning.qp import solve_qp
from .planning.splines import DEGREE, SplineTrajectory, basis, cost_matrix, knot_vector

__all__ = ["SplineTrajectory", "DEGREE", "knot_vector", "basis", "cost_matrix", "solve_qp"]
