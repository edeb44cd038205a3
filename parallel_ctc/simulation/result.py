"""The log of a closed-loop run (:class:`SimulationResult`): arrays per control period, outcome metrics."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._json import jsonable

__all__ = ["SimulationResult"]


@dataclass
class SimulationResult:
    """Logged closed-loop run, one row per control period.

    time (N,) s; q (N, nq) true tree configuration; q_a, qd_a, q_a_desired, qd_a_desired,
    error (N, n) rad or m (per actuator type, ``actuated_is_prismatic``); platform, platform_desired (N, n);
    tau_commanded, tau_applied (N, n) N m or N; sigma, delta (N,) true proximity, delta_estimated (N,);
    assembly_mode, assembly_mode_estimated (N,) sign of delta; closure_force (N,) |lambda|,
    internal_force (N,) signed overconstraint force (N, see Plant.internal_force); closure_residual (N,); saturated (N,) bool;
    estimate_residual (N,) m, closure residual of the platform estimate (0 when the FGM closed exactly);
    platform_estimated (N, n), the controller's platform estimate. ``failure`` holds
    the reason a run stopped early (or None); ``meta`` the settings.
    """

    robot_name: str
    controller: str
    time: np.ndarray
    q: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    q_a_desired: np.ndarray
    qd_a_desired: np.ndarray
    error: np.ndarray
    platform: np.ndarray
    platform_desired: np.ndarray
    tau_commanded: np.ndarray
    tau_applied: np.ndarray
    sigma: np.ndarray
    delta: np.ndarray
    delta_estimated: np.ndarray
    assembly_mode: np.ndarray
    assembly_mode_estimated: np.ndarray
    closure_force: np.ndarray
    internal_force: np.ndarray
    closure_residual: np.ndarray
    saturated: np.ndarray
    estimate_residual: np.ndarray = field(default_factory=lambda: np.zeros(0))
    platform_estimated: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    failure: str | None = None
    meta: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- metrics
    def mode_sequence(self, modes=None) -> list:
        """Run-length compressed sequence of assembly modes (zeros ignored)."""
        seq = []
        for m in (self.assembly_mode if modes is None else modes):
            m = int(m)
            if m != 0 and (not seq or seq[-1] != m):
                seq.append(m)
        return seq

    def summary(self, targets=None, tolerance=2e-3) -> dict:
        """Outcome metrics. ``targets``: list of (time, x) the platform must reach within
        ``tolerance`` (m) at some instant within 20 ms of time (and the last one at the end).

        Outcome keys: ``followed_plan``, the plant's assembly-mode sequence equals the planned
        one (``desired_assembly_modes``, from the signs of the planned delta) and the run did
        not stop; ``plant_crossed``, that with at least one crossing planned; ``crossed``,
        that and the controller's estimated mode agreed with the plant's outside the singular
        band; ``returned``, crossed, every target reached and the end within ``tolerance``.
        Error and effort keys carry their units: see :meth:`_error_and_effort`.
        """
        desired_seq = self.mode_sequence(np.sign(self.meta.get("desired_delta", self.delta)))
        seq = self.mode_sequence()
        plant_crossed = self.failure is None and seq == desired_seq and len(seq) > 1
        est = self.estimator_check()
        # a crossing is reported only if the controller knew which assembly mode it was in
        crossed = plant_crossed and est["estimator_mode_mismatch_steps"] == 0
        reached = []
        for (tt, x) in (targets or []):
            mask = np.abs(self.time - tt) <= 0.02
            d = np.linalg.norm(self.platform[mask] - np.asarray(x), axis=1) if np.any(mask) else np.array([np.inf])
            reached.append(bool(d.min() <= tolerance))
        end_err = float(np.linalg.norm(self.platform[-1] - self.platform_desired[-1])) if len(self.time) else math.inf
        returned = bool(crossed and all(reached) and end_err <= tolerance)
        return {
            "controller": self.controller,
            "crossed": bool(crossed),
            "plant_crossed": bool(plant_crossed),
            "followed_plan": bool(self.failure is None and seq == desired_seq),
            "returned": returned,
            "assembly_modes": seq,
            "desired_assembly_modes": desired_seq,
            "reached_targets": reached,
            "final_error_m": end_err,
            **self._error_and_effort(),
            "saturated_steps": int(np.sum(self.saturated)),
            "saturated_time_s": float(np.sum(self.saturated) * self.meta.get("control_period", 1e-3)),
            "peak_internal_force": self._peak_internal(),
            "peak_closure_force": float(np.max(self.closure_force)) if len(self.time) else None,
            "max_closure_residual": float(self.meta.get("max_closure_residual", np.max(self.closure_residual) if len(self.time) else 0.0)),
            "estimator_mode_errors": int(np.sum((self.assembly_mode != self.assembly_mode_estimated) & (self.assembly_mode != 0))),
            "max_estimate_residual": float(np.max(self.estimate_residual)) if len(self.estimate_residual) else 0.0,
            **est,
            "failure": self.failure,
        }

    @property
    def actuated_is_prismatic(self) -> np.ndarray:
        """(n,) bool: which actuated joints are prismatic (q_a in m, effort in N); the others
        are revolute (rad, N m). Read from ``meta`` (runs logged before it was recorded: revolute)."""
        n = self.error.shape[1] if self.error.ndim == 2 else 0
        flags = self.meta.get("actuated_is_prismatic")
        return np.zeros(n, bool) if flags is None else np.asarray(flags, dtype=bool)

    def _error_and_effort(self) -> dict:
        """Tracking-error and actuator-effort peaks with their units (by actuator type).

        ``max_error`` is max_j |e_j| in SI units of the joints: rad when every actuator is
        revolute, m when every one is prismatic (``max_error_unit`` says which; a robot mixing
        both reports ``"rad|m"`` there, and the per-type keys are the meaningful ones);
        ``max_error_rad`` / ``max_error_m`` are the peaks over the revolute / prismatic
        actuators (None when there is none); ``max_error_deg`` is ``max_error_rad`` in degrees
        (None without a revolute actuator: never degrees of metres). ``max_torque`` and
        ``max_commanded_torque`` (applied / commanded) are in ``effort_unit``: N m (revolute),
        N (prismatic), ``"N m|N"`` when mixed.
        """
        pri = self.actuated_is_prismatic
        logged = bool(len(self.time))
        e = np.abs(self.error) if logged else np.zeros((0, len(pri)))

        def peak(mask):
            return float(np.max(e[:, mask])) if logged and np.any(mask) else None

        err_rad, err_m = peak(~pri), peak(pri)
        kinds = {bool(p) for p in pri}
        error_unit = "m" if kinds == {True} else ("rad" if kinds == {False} else "rad|m")
        effort_unit = "N" if kinds == {True} else ("N m" if kinds == {False} else "N m|N")
        return {
            "max_error": float(np.max(e)) if logged and e.size else None,
            "max_error_unit": error_unit,
            "max_error_rad": err_rad,
            "max_error_m": err_m,
            "max_error_deg": None if err_rad is None else float(np.degrees(err_rad)),
            "max_torque": float(np.max(np.abs(self.tau_applied))) if logged else None,
            "max_commanded_torque": float(np.max(np.abs(self.tau_commanded))) if logged else None,
            "effort_unit": effort_unit,
        }

    def estimator_check(self) -> dict:
        """Agreement of the controller's estimate with the plant, per control period.

        ``estimator_mode_mismatch_steps``: periods where the estimated assembly mode differs from
        the plant's while the plant is outside the singular band, |delta| >= ``estimator_band``
        (default alpha eps, where sigma = 0; inside it the two FGM branches are closer than the
        encoders resolve and the estimator dead-reckons, see docs/control.md);
        ``max_estimate_error`` (m): the largest |x_estimated - x| of the platform position over
        the run, and ``max_estimate_error_outside_band`` the same outside the band.
        """
        band = float(self.meta.get("estimator_band", self.meta.get("alpha", 4.0) * self.meta.get("eps", 0.03)))
        if not len(self.time) or self.platform_estimated.shape != self.platform.shape:
            return {"estimator_band": band, "estimator_mode_mismatch_steps": 0, "max_estimate_error": None,
                    "max_estimate_error_outside_band": None}
        outside = np.abs(self.delta) >= band
        mism = (self.assembly_mode != self.assembly_mode_estimated) & outside
        pos = ~np.asarray(self.meta.get("platform_is_rotation", np.zeros(self.platform.shape[1], bool)), dtype=bool)
        err = np.linalg.norm((self.platform_estimated - self.platform)[:, pos], axis=1)
        return {"estimator_band": band, "estimator_mode_mismatch_steps": int(np.sum(mism)),
                "max_estimate_error": float(np.max(err)),
                "max_estimate_error_outside_band": float(np.max(err[outside])) if np.any(outside) else 0.0}

    def _peak_internal(self):
        """Peak |overconstraint force| inside the singular zone |delta| < eps (where the plan makes w_p ~ 0)."""
        if not len(self.time):
            return None
        zone = np.abs(self.delta) < self.meta.get("eps", 0.03)
        return float(np.max(np.abs(self.internal_force[zone]))) if np.any(zone) else 0.0

    def save(self, path) -> Path:
        """Save all arrays to ``path`` (.npz) and the summary/meta beside it (.json)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}
        np.savez_compressed(path.with_suffix(".npz"), **arrays)
        path.with_suffix(".json").write_text(json.dumps(jsonable({"summary": self.summary(self.meta.get("targets")), "meta": {k: v for k, v in self.meta.items() if k != "desired_delta"}}), indent=2))
        return path.with_suffix(".npz")

    def plot(self, path=None, title=None):
        """Torques and joint tracking errors against time (the paper's Figs. 6-7); PNG if path."""
        from ..plots import plot_run  # (matplotlib; the plots sit above this layer)

        return plot_run(self, path=path, title=title)
