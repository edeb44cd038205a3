"""What a campaign draws: the perturbation ranges (:class:`Perturbation`), the runs' seeds
(:func:`run_seeds`) and one run's concrete values (:func:`draw`), a function of its seed only.

Every controller of a campaign runs on the same draws: a draw depends on its seed, never on the
controller, the engine or the number of workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from ..planning import MAX_DURATION
from ..simulation import body_names
from ..validation import check_in_range, check_int, check_nonnegative, check_vector

__all__ = ["Perturbation", "draw", "run_seeds"]


def _range(name, value, lo, hi, *, lo_open=False, fix=""):
    arr = check_vector(name, value, 2, fix=fix or "a range (low, high)")
    a = check_in_range(name, float(arr[0]), lo, hi, lo_open=lo_open, fix=fix)
    b = check_in_range(name, float(arr[1]), lo, hi, lo_open=lo_open, fix=fix)
    if b < a:
        raise InvalidInputError(f"{name} = ({a:g}, {b:g}): the high end is below the low end; give (low, high)")
    return (a, b)


@dataclass(frozen=True)
class Perturbation:
    """What is drawn for each run (ranges are uniform unless stated; SI units).

    - ``mass_spread`` s_m: each body's mass (kg) times U(1 - s_m, 1 + s_m), centre of mass unchanged
      (identification error of the masses, payload); massless bodies stay massless;
    - ``inertia_spread`` s_I: each body's rotational inertia about its centre of mass (kg m^2)
      times U(1 - s_I, 1 + s_I), drawn independently of the mass;
    - ``motor_friction_spread`` s_f: each motor's Coulomb friction and viscous damping times
      U(1 - s_f, 1 + s_f) (temperature, wear, lubrication of the gearbox);
    - ``passive_friction`` (lo, hi): Coulomb coefficient mu of every passive and cut joint
      (torque mu r |F|, F the closure force of the leg; dry pins 0.1-0.3, bearings ~0.002);
    - ``pin_radius`` (lo, hi) m: the radius r of those pins;
    - ``encoder_resolution`` (rad, m for a prismatic motor, or None: ideal) and
      ``encoder_noise`` (rad, standard deviation of a Gaussian reading noise): fixed values, the
      noise sequence drawn from the run's seed;
    - ``closure_stiffness`` (lo, hi) N/m, log-uniform, or None for rigid closures (the cut
      joints' and links' compliance lumped at the closures), with ``closure_damping`` N s/m;
    - ``omega`` (lo, hi) rad/s: the PD bandwidth (kp = omega^2, kv = 2 omega, eq. 19);
    - ``durations``: trajectory durations (s) drawn uniformly among these choices (a longer
      duration crosses the singularity more slowly); for a trajectory file its times are scaled
      so that it lasts the drawn duration. One plan per duration is computed by the driver.
    """

    mass_spread: float = 0.0
    inertia_spread: float = 0.0
    motor_friction_spread: float = 0.0
    passive_friction: tuple = (0.0, 0.0)
    pin_radius: tuple = (0.005, 0.005)
    encoder_resolution: float | None = None
    encoder_noise: float = 0.0
    closure_stiffness: tuple | None = None
    closure_damping: float = 0.0
    omega: tuple = (40.0, 40.0)
    durations: tuple | None = None  # None: the paper's 0.8 s, or the trajectory file's own duration

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        for name in ("mass_spread", "inertia_spread", "motor_friction_spread"):
            put(name, check_in_range(name, getattr(self, name), 0.0, 0.99,
                                     fix="a relative half-width in [0, 0.99], e.g. 0.1 for x U(0.9, 1.1)"))
        put("passive_friction", _range("passive_friction", self.passive_friction, 0.0, 10.0,
                                       fix="a range of Coulomb coefficients mu in [0, 10], e.g. (0, 0.1)"))
        put("pin_radius", _range("pin_radius", self.pin_radius, 0.0, 1.0, lo_open=True,
                                 fix="a range of radii in m in (0, 1], e.g. (0.004, 0.006)"))
        if self.encoder_resolution is not None:
            put("encoder_resolution", check_in_range("encoder_resolution", self.encoder_resolution, 0.0, 1.0,
                                                     lo_open=True, fix="a quantum in rad (2 pi / 2^16 for 16 bits), or None"))
        put("encoder_noise", check_in_range("encoder_noise", self.encoder_noise, 0.0, 1.0,
                                            fix="a standard deviation in rad >= 0"))
        if self.closure_stiffness is not None:
            put("closure_stiffness", _range("closure_stiffness", self.closure_stiffness, 0.0, 1e12, lo_open=True,
                                            fix="a range of stiffnesses in N/m in (0, 1e12], or None for rigid closures"))
        put("closure_damping", check_nonnegative("closure_damping", self.closure_damping, fix="a damping in N s/m"))
        put("omega", _range("omega", self.omega, 0.0, 1e4, lo_open=True, fix="a range of PD bandwidths in rad/s, e.g. (30, 50)"))
        if self.durations is not None:
            arr = check_vector("durations", self.durations, fix="trajectory durations in s")
            if arr.size == 0 or arr.size > 32:
                raise InvalidInputError(f"durations has {arr.size} values: give 1 to 32 durations in s, or None")
            put("durations", tuple(check_in_range("durations", float(v), 0.1, MAX_DURATION, fix="a duration in s")
                                   for v in arr))


def run_seeds(seed: int, runs: int) -> list[int]:
    """The runs' seeds: ``SeedSequence(seed).spawn(runs)``, each child as one 63-bit integer.
    Run i's seed depends on (seed, i) only."""
    seed = check_int("seed", seed, 0, 2**63 - 1, fix="a non-negative integer")
    runs = check_int("runs", runs, 1, 100000, fix="the number of draws, 1 to 100000")
    return [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in np.random.SeedSequence(seed).spawn(runs)]


def draw(robot, perturbation: Perturbation, seed: int, n_plans: int = 1) -> dict:
    """The concrete values of one run, from its seed only (same for every controller).

    Returns ``{"plant": {PlantConfig fields}, "omega": rad/s, "plan": index into the plans,
    "public": flat dict of the drawn values (the record's ``perturbation``)}``. Keys of
    ``public``: ``duration`` s, ``omega`` rad/s, ``passive_friction`` mu, ``pin_radius`` m,
    ``closure_stiffness`` N/m (None: rigid), ``encoder_noise`` rad, ``encoder_resolution``,
    and one ``mass_scale.BODY`` / ``inertia_scale.BODY`` per body with a mass / inertia, one
    ``motor_friction_scale.JOINT`` per motor.
    """
    p = perturbation
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    nb = robot.model.njoints - 1

    def spread(s, size):  # drawn even when s = 0 so that every later draw keeps its place in the stream
        u = rng.uniform(-1.0, 1.0, size)
        return 1.0 + s * u

    ms, ins, mf = spread(p.mass_spread, nb), spread(p.inertia_spread, nb), spread(p.motor_friction_spread, robot.n)
    mu = float(rng.uniform(*p.passive_friction)) if p.passive_friction[1] > p.passive_friction[0] else p.passive_friction[0]
    r = float(rng.uniform(*p.pin_radius)) if p.pin_radius[1] > p.pin_radius[0] else p.pin_radius[0]
    u_k = rng.uniform()
    k = None if p.closure_stiffness is None else float(math.exp(math.log(p.closure_stiffness[0]) + u_k * (
        math.log(p.closure_stiffness[1]) - math.log(p.closure_stiffness[0]))))
    omega = float(rng.uniform(*p.omega)) if p.omega[1] > p.omega[0] else p.omega[0]
    plan_index = int(rng.integers(n_plans)) if n_plans > 1 else 0
    plant_seed = int(rng.integers(0, 2**63 - 1))
    plant = {"mass_scales": tuple(ms.tolist()), "inertia_scales": tuple(ins.tolist()),
             "motor_friction_scales": tuple(mf.tolist()), "passive_friction": mu, "pin_radius": r,
             "closure_stiffness": k, "closure_damping": p.closure_damping if k is not None else 0.0,
             "encoder_resolution": p.encoder_resolution, "encoder_noise": p.encoder_noise, "seed": plant_seed}
    names = body_names(robot)
    public = {"omega": omega, "passive_friction": mu, "pin_radius": r, "closure_stiffness": k,
              "encoder_noise": p.encoder_noise, "encoder_resolution": p.encoder_resolution}
    for j, name in enumerate(names):
        inert = robot.model.inertias[j + 1]
        if inert.mass > 0:
            public[f"mass_scale.{name}"] = float(ms[j])
        if np.any(np.abs(inert.inertia) > 0):
            public[f"inertia_scale.{name}"] = float(ins[j])
    for j, name in enumerate(robot.actuated_joints):
        public[f"motor_friction_scale.{name}"] = float(mf[j])
    return {"plant": plant, "omega": omega, "plan": plan_index, "public": public}
