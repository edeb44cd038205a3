"""Dynamic identification of closed-loop robots from logged encoder and torque data (issue 21;
docs/identification.md).

The inverse dynamic model (6) is linear in the standard parameters of the virtual tree (ten per
body, Pinocchio's order) and in the joint friction: :func:`closed_loop_regressor` (from Pinocchio's
tree regressor through the closed-loop map of (6)); :func:`base_parameters` the identifiable
combinations (pivoted QR); :func:`identify` the whole estimation from a log (zero-phase filtering,
decimation, Type-2 band excluded, IDIM-WLS with %sigma; optionally physically consistent, cvxpy);
:func:`plan_excitation` an exciting trajectory; :func:`write_identified` the identified model as a
URDF + closure YAML that :func:`parallel_ctc.load_robot` reads.
"""

from .base import COEFF_TOL, RANK_RTOL, BaseParameters, base_parameters, random_states
from .estimation import Estimate, FilterConfig, Observations, estimate, filter_log, observations
from .excitation import ExcitationPlan, excitation_spline, normalized_condition, plan_excitation
from .pipeline import Identification, Validation, identify, validate
from .regressor import INERTIAL_NAMES, ParameterSet, actuation_map, closed_loop_regressor, parameter_set
from .writer import identified_model, physically_consistent, write_identified

__all__ = [
    "INERTIAL_NAMES", "ParameterSet", "parameter_set", "closed_loop_regressor", "actuation_map",
    "BaseParameters", "base_parameters", "random_states", "RANK_RTOL", "COEFF_TOL",
    "FilterConfig", "Observations", "observations", "Estimate", "estimate", "filter_log",
    "ExcitationPlan", "plan_excitation", "excitation_spline", "normalized_condition",
    "Identification", "identify", "Validation", "validate",
    "identified_model", "write_identified", "physically_consistent",
]
