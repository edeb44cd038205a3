"""The whole identification of a robot from a log: :func:`identify` and its :class:`Identification`.

``identify(robot, log)`` builds the standard parameter set, its base parameters, the observation
matrix of the log (filtered, decimated, Type-2 band and slow samples excluded), the IDIM-WLS
estimate, and, with a validation log, the torques the identified model predicts there. The result
gives the report table (:meth:`Identification.table`), a JSON-ready dict with units
(:meth:`Identification.as_dict`), the identified model (:meth:`Identification.model`) and the
plots (:meth:`Identification.plot`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import InvalidInputError
from .base import BaseParameters, base_parameters
from .estimation import Estimate, FilterConfig, Observations, estimate, observations
from .excitation import normalized_condition
from .regressor import parameter_set
from .writer import identified_model, physically_consistent

__all__ = ["Identification", "identify", "Validation", "validate"]


@dataclass(frozen=True)
class Validation:
    """Measured (filtered) and predicted torques (N, n) on a log, at its kept times (N,); ``moving`` (N, n)
    the equations the slow-joint rule keeps (where the model's friction law holds); the RMS of the
    difference per joint over every sample (``rms``) and over the moving ones (``rms_moving``), and both
    relative to the measured RMS (%)."""

    t: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    moving: np.ndarray

    def _rms(self, sel):
        e = np.where(sel, self.predicted - self.measured, 0.0)
        m = np.where(sel, self.measured, 0.0)
        cnt = np.maximum(sel.sum(axis=0), 1)
        return np.sqrt((e ** 2).sum(axis=0) / cnt), np.sqrt((m ** 2).sum(axis=0) / cnt)

    @property
    def rms(self) -> np.ndarray:
        return self._rms(np.ones_like(self.moving))[0]

    @property
    def relative_rms(self) -> np.ndarray:
        e, m = self._rms(np.ones_like(self.moving))
        return 100.0 * e / m

    @property
    def rms_moving(self) -> np.ndarray:
        return self._rms(self.moving)[0]

    @property
    def relative_rms_moving(self) -> np.ndarray:
        e, m = self._rms(self.moving)
        return 100.0 * e / m


def _log_arrays(robot, log):
    if getattr(log, "tau", None) is None:
        raise InvalidInputError("the log has no tau: columns; identification needs the torque of every actuated joint")
    return np.asarray(log.t, float), np.asarray(log.q, float), np.asarray(log.tau, float)


def validate(robot, base: BaseParameters, beta, log, *, config=FilterConfig(), data=None) -> Validation:
    """The torques the base parameters ``beta`` predict on ``log`` (a :class:`~parallel_ctc.logs.RunLog`)."""
    t, q, tau = _log_arrays(robot, log)
    moving = observations(robot, t, q, tau, base.params, config=config, data=data).mask
    obs = observations(robot, t, q, tau, base.params, config=replace(config, min_speed=0.0), data=data)
    n = robot.n
    pred = (base.columns(obs.W) @ beta).reshape(-1, n) + obs.tau_known
    if moving.shape != pred.shape:  # the same samples either way (the slow rule drops equations, not samples)
        moving = np.ones(pred.shape, dtype=bool)
    return Validation(t=obs.t, measured=obs.tau, predicted=pred, moving=moving)


@dataclass(frozen=True)
class Identification:
    """An identified robot: the nominal ``robot``, the base parameters, the estimate, the observations
    of the identification log, and the validation (or None)."""

    robot: object
    base: BaseParameters
    estimate: Estimate
    observations: Observations
    validation: Validation | None

    @property
    def condition_number(self) -> float:
        """cond(W_b D^-1) of the identification log (unit-norm columns: independent of units)."""
        return normalized_condition(self.base.columns(self.observations.W))

    def model(self):
        """The identified Pinocchio model (a copy of the robot's with the identified standard set)."""
        return identified_model(self.robot, self.base.params, self.estimate.pi)

    def identified_robot(self):
        """The robot on the identified model (:meth:`ParallelRobot.with_model`)."""
        return self.robot.with_model(self.model())

    def table(self) -> list[dict]:
        """One row per base parameter: name, value, unit, %sigma (None where the value is 0 or the parameter
        was fixed), nominal value (from the URDF), whether it was identified (False: fixed at its nominal
        value as not essential)."""
        nominal = self.base.from_standard(self.base.params.nominal)
        e = self.estimate
        free = e.free if e.free is not None else np.ones(len(e.beta), dtype=bool)
        return [dict(name=nm, value=float(v), unit=u, rel_std_percent=float(s) if np.isfinite(s) else None, nominal=float(n0),
                     identified=bool(f))
                for nm, v, u, s, n0, f in zip(self.base.names, e.beta, self.base.units, e.rel_std, nominal, free)]

    def as_dict(self) -> dict:
        """The report as plain data with units (the ``identify --json`` output)."""
        r, e = self.robot, self.estimate
        tu = ["N" if p else "N m" for p in r.actuated_is_prismatic]
        out = dict(
            robot=r.name, base_parameters=self.table(), rank=self.base.rank,
            standard_parameters=len(self.base.params.names), condition_number=self.condition_number,
            condition_number_note="cond(W_b D^-1), the base observation matrix with unit-norm columns",
            residual_rms={j: dict(value=float(v), unit=u) for j, v, u in zip(r.actuated_joints, e.residual_rms, tu)},
            noise_sigma={j: dict(value=float(v), unit=u) for j, v, u in zip(r.actuated_joints, e.sigma_joint, tu)},
            samples=dict(used=e.n_samples, after_decimation=e.n_total, excluded_type2_band=e.excluded_singular,
                         equations=int(len(self.observations.y)), excluded_slow_equations=e.excluded_slow,
                         type2_band_delta=self.observations.band),
            unidentifiable=list(self.base.unidentifiable), consistent=e.consistent,
            fixed_not_essential=[row["name"] for row in self.table() if not row["identified"]],
            inconsistent_bodies=physically_consistent(self.base.params, e.pi),
            filter=dict(cutoff=dict(value=self.observations.filter.cutoff, unit="Hz"), order=self.observations.filter.order,
                        torque_lag=dict(value=self.observations.filter.torque_lag, unit="sample periods")),
        )
        if self.validation is not None:
            v = self.validation
            out["validation"] = dict(
                samples=len(v.t),
                rms={j: dict(value=float(x), unit=u) for j, x, u in zip(r.actuated_joints, v.rms, tu)},
                relative_rms={j: dict(value=float(x), unit="%") for j, x in zip(r.actuated_joints, v.relative_rms)},
                rms_moving={j: dict(value=float(x), unit=u) for j, x, u in zip(r.actuated_joints, v.rms_moving, tu)},
                relative_rms_moving={j: dict(value=float(x), unit="%")
                                     for j, x in zip(r.actuated_joints, v.relative_rms_moving)},
                note="rms: every sample; rms_moving: the equations of joints moving faster than min_speed "
                     "(the slow-joint rule of the estimation)")
        return out

    def plot(self, path) -> None:
        """Measured vs predicted torques on the validation log (or the identification log) and the
        residuals, one row per actuated joint (a PNG)."""
        from .plots import plot_identification

        plot_identification(self, path)


def identify(robot, log, *, friction=("coulomb", "viscous"), bodies="massive", passive_friction=False,
             consistent=False, essential=None, config=FilterConfig(), validation_log=None,
             n_base_samples=None) -> Identification:
    """Identify ``robot`` from ``log`` (a :class:`~parallel_ctc.logs.RunLog` with tau; see the module docstring).

    ``friction``: the friction laws identified on the actuated joints (and the passive ones with
    ``passive_friction``); ``bodies``: see :func:`~.regressor.parameter_set`; ``consistent``: the
    physically consistent estimate (cvxpy); ``essential``: a %sigma threshold, the essential parameters
    only (:func:`~.estimation.estimate`). InvalidInputError for a log that cannot identify the
    base parameters (too few samples, parameters it does not excite: named)."""
    data = robot.create_data()
    params = parameter_set(robot, friction=friction, bodies=bodies, passive_friction=passive_friction)
    base = base_parameters(robot, params, n_samples=n_base_samples, data=data)
    if base.rank == 0:
        raise InvalidInputError(f"robot '{robot.name}' has no identifiable parameter in this set (bodies={bodies!r}, "
                                f"friction={list(friction)}); identify more bodies or friction")
    t, q, tau = _log_arrays(robot, log)
    obs = observations(robot, t, q, tau, params, config=config, data=data)
    est = estimate(base, obs, consistent=consistent, essential=essential)
    val = None
    if validation_log is not None:
        val = validate(robot, base, est.beta, validation_log, config=config, data=data)
    return Identification(robot=robot, base=base, estimate=est, observations=obs, validation=val)
