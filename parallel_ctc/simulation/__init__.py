"""Closed-loop simulation: a rigid "true" robot under a sampled controller.

The plant integrates Pinocchio's constrained forward dynamics
(``pin.constraintDynamics``) of the virtual tree with the loop closures as rigid
constraints (Baumgarte stabilisation inside, plus a projection of q and v onto the
closure manifold after every control period), semi-implicit Euler with a fixed step
(default 0.1 ms), the motor torques held constant over the control period (default
1 ms, zero-order hold) and saturated at the motor limits.

Model/plant mismatch: the true robot is a copy of the controller's with its inertial
parameters scaled by ``inertia_scale`` and its joint friction by ``friction_scale``.
Pinocchio's constrained dynamics needs a positive-definite tree mass matrix, so joints
with zero inertia (the DexTAR's massless distal links) get a regularising armature
(``armature``, default 1e-9 kg m^2, i.e. 1e-7 of the proximal inertia).

Physical options that matter for the overconstraint:

- ``passive_friction`` (mu, -) and ``pin_radius`` (r, m): Coulomb friction in every
  passive joint and every cut joint, of magnitude ``mu r |F|`` with F the closure force
  transmitted by that leg (exact for massless distal links), opposing the joint rate;
- Coulomb friction everywhere is regularised as ``F v / sqrt(v^2 + v_s^2)`` with
  ``coulomb_velocity`` v_s (default 1e-3 rad/s); the motor-joint friction is integrated
  linearly implicitly (its velocity derivative times dt is added to the joint inertia
  for the step) so that this stiff law stays stable at the 0.1 ms step;
- ``closure_stiffness`` k (N/m) and ``closure_damping`` c (N s/m): elastic closures (the cut
  joints and the links' axial compliance lumped at the closures) with forces
  ``lambda = -(k Phi + c dPhi/dt)``, integrated linearly implicitly (stable at any k);
  the deflection Phi is then physical, reported as ``max_closure_residual``, and not
  projected away;
- encoder quantisation (``encoder_resolution``, rad; m on a prismatic motor) and Gaussian noise
  (``encoder_noise``, rad; m on a prismatic motor; velocities by finite differences of the measured positions
  when noise or quantisation is on).
"""


from .plant import Plant, PlantConfig, body_names, perturbed_model
from .result import SimulationResult
from .run import runs_on_kernels, simulate

__all__ = ["PlantConfig", "Plant", "SimulationResult", "simulate", "perturbed_model", "body_names", "runs_on_kernels"]
