"""Planning of Type-2 crossing trajectories (section 4.2 and criterion (9)).

A crossing trajectory is a platform trajectory x(t) (n,) through waypoints, a clamped
B-spline of degree 7 with 16 knot intervals per waypoint interval
(:class:`~parallel_ctc.planning.splines.SplineTrajectory`), whose control points minimise the
integral of the squared jerk (``objective="jerk"``, the default) or snap (``"snap"``) of
every coordinate (rotations weighted by the robot's characteristic length) under
constraints (a convex quadratic programme, solved with ProxQP; see
:mod:`parallel_ctc.planning.qp` and docs/control.md):

- the waypoints: position at each waypoint time; a *rest* waypoint has zero velocity,
  acceleration, jerk and snap; a *crossing* waypoint sits on a Type-2 singularity (snapped
  onto it, see :func:`plan_crossing`) and its velocity is free (optimised with the rest)
  unless given;
- the crossing conditions, criterion (9) ``t_s^T w_p = 0`` and its first m = 2 time
  derivatives at every crossing (the paper's choice, so that the simplified model (21) stays
  exact around the singularity):

  - ``criterion="acceleration"``: xdd = x''' = x'''' = 0 at the crossing, i.e. w_p = 0 and its
    two derivatives where c_x = 0 (the paper's five-bar, a point-mass platform); linear;
  - ``criterion="wrench"``: where c_x is not zero (massive legs, gravity on the platform),
    phi = t_s^T w_p, phi' and phi'' vanish at the crossing. They are nonlinear functions of the
    jet (x, xd, xdd, x''', x'''') there, linearised around the current plan (finite
    differences) and solved by sequential quadratic programming;
  - ``criterion="auto"``: "wrench" when phi at the crossing of the acceleration-form plan
    exceeds 1e-9 N (or N m), "acceleration" otherwise;

- the corridor: along every segment between two waypoints the progress along the segment
  stays in [0, its length] (no overshoot of either end) and the distance across it below
  ``corridor`` times its length, so the motion cannot wander into other singular regions.

The planner then verifies its own output and raises
:class:`~parallel_ctc.errors.PlanningError` (an InvalidInputError) naming the violated
condition and by how much: the number of Type-2 crossings of the planned path (sign of
delta, sampled) equals the number of ``cross`` waypoints, each at its waypoint; the
criterion and its two derivatives at each crossing are below :data:`CRITERION_TOL` times
their scale; the motion is inside its corridor; and (``check_limits``) the actuated joint
positions and velocities stay within the URDF limits and the actuator efforts that realise
the plan exactly (the dynamic model (6), and the minimum-norm exact solution (13) at the
crossings) within the robot's actuator limits.

Efforts near the locus. (6) grows as |t_s^T w_p| / |delta| near a Type-2 singularity, so
meeting the criterion at the crossing instant is not enough: the platform must not linger
next to the locus with the criterion unmet. Where gravity acts along t_s (the 6-UPS) the
criterion fixes the platform's acceleration at the crossing whatever the duration, and the
least-jerk plan slows down next to the locus before crossing; when efforts are checked the
planner then raises the crossing velocities until the exact efforts fit
(:mod:`parallel_ctc.planning.speed`).

Modules, from the bottom up: :mod:`~.splines` (B-spline basis, cost, x(t)), :mod:`~.qp` (the
ProxQP solve), :mod:`~.rates` (platform rates to tree velocities), :mod:`~.criterion`
(criterion (9) and its derivatives at a point), :mod:`~.trajectory` (waypoints, plans,
sampling, exact efforts), :mod:`~.locus` (crossing points on the Type-2 locus),
:mod:`~.programme` (the rows of the programme), :mod:`~.wrench` (the wrench form),
:mod:`~.verify` (the planner's checks), :mod:`~.speed` (the crossing-speed search and the
effort refinement), :mod:`~.crossing` (:func:`plan_crossing`), :mod:`~.paper` (the paper's
trajectory).
"""

from __future__ import annotations

# the tuning constants and the spline helpers stay importable from here (beside __all__)
from .criterion import CRITERION_STEP, CRITERION_TOL
from .crossing import plan_crossing
from .locus import find_singularity_on_line
from .paper import paper_trajectory, reference_instance
from .programme import (BAND_SPEED, CORRIDOR_SAMPLES, FINE_HALF_WIDTH, KNOT_SPACING_NEAR_CROSSING, KNOTS_NEAR_CROSSING,
                        KNOTS_PER_INTERVAL, MAX_UNKNOWNS, OBJECTIVES)
from .qp import solve_qp
from .rates import platform_rates
from .speed import BAND_EFFORT, EFFORT_ITERATIONS, EFFORT_TARGET, SPEED_FACTORS
from .splines import DEGREE, SplineTrajectory, basis, cost_matrix, knot_vector
from .trajectory import CROSSING_WINDOW, MAX_DURATION, MAX_WAYPOINTS, CrossingPlan, JointTrajectory, Waypoint
from .verify import (CORRIDOR_TOL, LIMIT_SAMPLES, LIMIT_SAMPLES_NEAR_CROSSING, LIMITS, PATH_SAMPLES,
                     UnplannedCrossingWarning, check_path_crossings, path_delta, straight_line_bound)

__all__ = ["reference_instance", "Waypoint", "SplineTrajectory", "CrossingPlan", "plan_crossing", "paper_trajectory",
           "find_singularity_on_line", "JointTrajectory", "check_path_crossings", "path_delta", "UnplannedCrossingWarning",
           "platform_rates", "straight_line_bound", "CRITERION_TOL", "OBJECTIVES"]
