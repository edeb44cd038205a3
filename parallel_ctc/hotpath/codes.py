"""Return codes shared by every backend (kernels signal with these; the public layer raises).

``analyze`` flags (bits, combined): the singularity status is a function of them alone,
``status_of(flags)`` (priority leg > type2 > coordinates > type1 > near_type2 / near_coordinates
> none, as in :mod:`parallel_ctc.kinematics`).
"""

from __future__ import annotations

__all__ = ["OPEN", "LEG", "TYPE1_EXACT", "TYPE2", "TYPE1", "NEAR", "COORDINATES", "NEAR_COORDINATES",
           "status_of", "FREE", "LAWS", "OK", "NOT_CONVERGED", "SINGULAR", "EST_INCONSISTENT", "EST_TYPE1",
           "STOP_COORDINATES", "STOP_NEAR_COORDINATES", "STOP_TYPE1", "MODEL_SINGULAR", "NONFINITE_TORQUE",
           "BAD_SIGMA", "NONFINITE_STATE", "NONFINITE_MEASUREMENT"]

# analyze flags
OPEN = 1  # closure residual above closure_tol * L: nothing else computed
LEG = 2  # K_d loses column rank
TYPE1_EXACT = 4  # B singular to RANK_TOL: J_inv undefined, delta = 0
TYPE2 = 8  # rank loss of J_h or A, and the locked mechanism moves a body
TYPE1 = 16  # beta <= TYPE1_TOL (or TYPE1_EXACT)
NEAR = 32  # |delta| < eps outside every exact singularity, the weak motion a mechanism motion
COORDINATES = 64  # A singular, but the locked mechanism is rigid (Euler angles at gimbal lock)
NEAR_COORDINATES = 128  # |delta| < eps because of the platform coordinates (coordinate weakness)


def status_of(flags: int) -> str:
    """``KinematicsReport.singularity`` of analyze flags."""
    if flags & LEG:
        return "leg"
    if flags & TYPE2:
        return "type2"
    if flags & COORDINATES:
        return "coordinates"
    if flags & TYPE1:
        return "type1"
    if flags & NEAR:
        return "near_type2"
    if flags & NEAR_COORDINATES:
        return "near_coordinates"
    return "none"


#: ``free`` argument of solve_closure
FREE = {"passive_platform": 0, "actuated_passive": 1, "passive": 2, "all": 3}
#: ``law`` argument of the controller kernel
LAWS = {"ctc": 0, "multi_model": 1, "overconstraint_free": 2, "overconstraint_eta": 3}

# status codes of solve_closure, the models, the estimator, the controller step and the plant
OK = 0
NOT_CONVERGED = 1  # solve_closure
SINGULAR = 1  # general_model / inverse_dynamics: a square solve is singular or not finite
EST_INCONSISTENT = 1  # estimator: residual beyond accept_residual
EST_TYPE1 = 2  # estimator: J_inv undefined (Type 1)
STOP_COORDINATES = 3  # controller: at a coordinate singularity
STOP_NEAR_COORDINATES = 4  # controller: near one (|delta| < alpha eps, angle chain, weak coordinates)
STOP_TYPE1 = 5  # controller: Type-1 singularity (beta <= TYPE1_TOL and not type2)
MODEL_SINGULAR = 6  # controller: the general model's solve is singular
NONFINITE_TORQUE = 7  # controller: a non-finite torque
BAD_SIGMA = 8  # controller: a custom sigma function returned a value outside [0, 1] (python kernels only)
NONFINITE_STATE = 1  # plant: non-finite q or v after a period
NONFINITE_MEASUREMENT = 100  # run_periods: a non-finite encoder reading (before the controller step)
