"""Closed-loop geometry: the closure equations, the forward and inverse geometric models, their modes.

One module per concept:

- :mod:`.closure`: the closure residual ``Phi(q)`` and its exact Jacobian ``K = dPhi/dv``, the
  closure check (:func:`check_closed`, :data:`CLOSURE_TOL`) and the Newton solves
  (:func:`solve_closure`, :func:`least_squares_closure`, :func:`close_actuated`);
- :mod:`.forward`: the FGM, actuated coordinates fixed (:func:`forward_geometry`), its assembly
  modes (:func:`assembly_modes`) and their label, the sign of det J_inv (:func:`assembly_mode`);
- :mod:`.inverse`: the IGM, platform coordinates fixed (:func:`inverse_geometry`), its working
  modes (:func:`working_modes`) and their label (:func:`working_mode`);
- :mod:`.continuation`: a path of FGM or IGM solves, each warm-started by a first-order
  predictor from the previous two, so the solution follows its branch (:func:`continuation`);
- :mod:`.seeding`: the seeds of the mode searches (degenerate joint limits treated as absent,
  :func:`joint_range`) and the platform keys that tell two solutions apart.

Every algorithm takes ``(robot, data, ...)`` (Pinocchio's ``algo(model, data, ...)``), ``data``
from ``robot.create_data()``; the mode searches and the continuation also take ``data=None``
(a fresh one).
"""

from __future__ import annotations

from .closure import (
    CLOSURE_TOL,
    check_closed,
    check_closure_tol,
    close_actuated,
    closure_error,
    closure_jacobian,
    closure_residual,
    closure_residual_and_jacobian,
    least_squares_closure,
    solve_closure,
)
from .closure import _check_vec, _closed_or_raise  # noqa: F401  (the argument checks of kinematics, dynamics, simulation)
from .continuation import continuation
from .forward import MODE_ROUNDS, assembly_mode, assembly_modes, forward_geometry
from .inverse import inverse_geometry, working_mode, working_modes
from .seeding import joint_range

__all__ = [
    "closure_residual",
    "closure_jacobian",
    "closure_residual_and_jacobian",
    "solve_closure",
    "least_squares_closure",
    "close_actuated",
    "forward_geometry",
    "assembly_mode",
    "assembly_modes",
    "inverse_geometry",
    "working_modes",
    "working_mode",
    "continuation",
    "joint_range",
    "closure_error",
    "check_closed",
    "check_closure_tol",
    "CLOSURE_TOL",
    "MODE_ROUNDS",
]
