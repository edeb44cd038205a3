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
    error (N, n) rad or m (per actuator type, ``actuated_is_prismatic``); platform, platform_desired (N, n) m or rad
    (per coordinate, :attr:`platform_is_rotation`);
    tau_commanded, tau_applied (N, n) N m or N; sigma, delta (N,) true proximity, delta_estimated (N,);
    assembly_mode, assembly_mode_estimated (N,) sign of delta; closure_force (N,) |lambda|,
    internal_force (N,) signed overconstraint force (see Plant.internal_force), closure_residual (N,)
    running max closure gap: N and m for point closure rows (N m and rad for frame orientation rows,
    see :meth:`_closure_figures`); saturated (N,) bool;
    estimate_residual (N,) m (as closure_residual), closure residual of the platform estimate (0 when the FGM closed exactly);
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

    def summary(self, targets=None, tolerance=2e-3, angle_tolerance=2e-3) -> dict:
        """Outcome metrics. ``targets``: list of (time, x) the platform must reach at some instant
        within 20 ms of time (and the last one at the end): its translational coordinates within
        ``tolerance`` (m) and its rotational ones within ``angle_tolerance`` (rad) at the same
        instant (``robot.platform_is_rotation``, recorded in ``meta``). The default 2e-3 rad is
        what the single 2 mm test counted an angle as before the two were split.

        Outcome keys: ``followed_plan``, the plant's assembly-mode sequence equals the planned
        one (``desired_assembly_modes``, from the signs of the planned delta) and the run did
        not stop; ``plant_crossed``, that with at least one crossing planned; ``crossed``,
        that and the controller's estimated mode agreed with the plant's outside the singular
        band; ``returned``, crossed, every target reached (``reached_targets``, one bool per
        target) and the end within both tolerances. ``final_error_m`` (m) is the norm of the
        final platform error over the translational coordinates, ``final_error_rad`` (rad)
        over the rotational ones; either is None when the platform has no such coordinate.
        A result logged before ``platform_is_rotation`` was recorded in ``meta`` counts every
        coordinate as translational: ``final_error_m`` is then the norm over all of them (m and
        rad together, as it was) and ``final_error_rad`` None.
        Error and effort keys carry their units: see :meth:`_error_and_effort`; the closure
        keys: see :meth:`_closure_figures`; the estimator keys: see :meth:`estimator_check`.
        """
        desired_seq = self.mode_sequence(np.sign(self.meta.get("desired_delta", self.delta)))
        seq = self.mode_sequence()
        plant_crossed = self.failure is None and seq == desired_seq and len(seq) > 1
        est = self.estimator_check()
        # a crossing is reported only if the controller knew which assembly mode it was in
        crossed = plant_crossed and est["estimator_mode_mismatch_steps"] == 0
        rot = self.platform_is_rotation
        reached = []
        for (tt, x) in (targets or []):
            mask = np.abs(self.time - tt) <= 0.02
            if not np.any(mask):
                reached.append(False)
                continue
            d_m, d_rad = self._split_norms(self.platform[mask] - np.asarray(x, dtype=float), rot)
            ok = np.ones(int(np.sum(mask)), bool)
            if d_m is not None:
                ok &= d_m <= tolerance
            if d_rad is not None:
                ok &= d_rad <= angle_tolerance
            reached.append(bool(np.any(ok)))
        if len(self.time):
            end_m, end_rad = self._split_norms((self.platform[-1] - self.platform_desired[-1])[None, :], rot)
            end_m = None if end_m is None else float(end_m[0])
            end_rad = None if end_rad is None else float(end_rad[0])
        else:
            end_m = math.inf if np.any(~rot) else None
            end_rad = math.inf if np.any(rot) else None
        end_ok = (end_m is None or end_m <= tolerance) and (end_rad is None or end_rad <= angle_tolerance)
        returned = bool(crossed and all(reached) and end_ok)
        return {
            "controller": self.controller,
            "crossed": bool(crossed),
            "plant_crossed": bool(plant_crossed),
            "followed_plan": bool(self.failure is None and seq == desired_seq),
            "returned": returned,
            "assembly_modes": seq,
            "desired_assembly_modes": desired_seq,
            "reached_targets": reached,
            "final_error_m": end_m,
            "final_error_rad": end_rad,
            **self._error_and_effort(),
            "saturated_steps": int(np.sum(self.saturated)),
            "saturated_time_s": float(np.sum(self.saturated) * self.meta.get("control_period", 1e-3)),
            "degenerate_model_steps": self.degenerate_model_steps(),
            **self._closure_figures(),
            "estimator_mode_errors": int(np.sum((self.assembly_mode != self.assembly_mode_estimated) & (self.assembly_mode != 0))),
            "max_estimate_residual": float(np.max(self.estimate_residual)) if len(self.estimate_residual) else 0.0,
            "max_estimate_residual_unit": self._closure_units()[1],
            **est,
            "failure": self.failure,
        }

    @property
    def platform_is_rotation(self) -> np.ndarray:
        """(n,) bool: which platform coordinates are angles (rad; the others m). Read from ``meta``
        (results logged before it was recorded: all False, every coordinate counted as a length)."""
        n = self.platform.shape[1] if self.platform.ndim == 2 else 0
        flags = self.meta.get("platform_is_rotation")
        return np.zeros(n, bool) if flags is None else np.asarray(flags, dtype=bool)

    @staticmethod
    def _split_norms(E, rot):
        """Row norms of E (N, n) over the translational and over the rotational columns (``rot``):
        two (N,) arrays, None for a type the platform does not have."""
        E = np.asarray(E, dtype=float)
        return (np.linalg.norm(E[:, ~rot], axis=1) if np.any(~rot) else None,
                np.linalg.norm(E[:, rot], axis=1) if np.any(rot) else None)

    def _closure_units(self) -> tuple:
        """(force unit, gap unit) of the closure rows: see :meth:`_closure_figures`."""
        rows = self.meta.get("closure_row_is_rotation")
        kinds = {False} if rows is None or not len(rows) else {bool(r) for r in rows}
        if kinds == {False}:
            return "N", "m"
        return ("N m", "rad") if kinds == {True} else ("N|N m", "m|rad")

    def _closure_figures(self) -> dict:
        """The closure keys with their units (by the kinds of the kept closure rows, ``meta``
        ``closure_row_is_rotation``: a ``point`` row is a force in N and a gap in m, a ``frame``
        orientation row a moment in N m and a gap in rad; a robot with both reports
        ``"N|N m"`` / ``"m|rad"``; runs logged before the rows were recorded: N and m).

        ``peak_internal_force`` (``closure_force_unit``): largest |overconstraint force| while
        |delta| < eps (:meth:`_peak_internal`); ``peak_closure_force``: largest |lambda| (norm of
        the closure forces) over the run, same unit; ``max_closure_residual``
        (``closure_residual_unit``): the largest closure gap max_i |phi_i| the plant saw.
        """
        force_unit, gap_unit = self._closure_units()
        return {
            "peak_internal_force": self._peak_internal(),
            "peak_closure_force": float(np.max(self.closure_force)) if len(self.time) else None,
            "closure_force_unit": force_unit,
            "max_closure_residual": float(self.meta.get("max_closure_residual", np.max(self.closure_residual) if len(self.time) else 0.0)),
            "closure_residual_unit": gap_unit,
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
        (default alpha eps, where sigma = 0; delta and the band are dimensionless,
        ``estimator_band_unit`` says so; inside the band the two FGM branches are closer than the
        encoders resolve and the estimator dead-reckons, see docs/control.md);
        ``max_estimate_error`` (m, ``max_estimate_error_unit``): the largest |x_estimated - x| over
        the platform's translational coordinates during the run, and
        ``max_estimate_error_outside_band`` the same outside the band; ``max_estimate_error_rad``
        and ``max_estimate_error_outside_band_rad`` (rad): the same over its rotational
        coordinates. A key is None for a coordinate type the platform does not have (and all
        four without a logged estimate).
        """
        band = float(self.meta.get("estimator_band", self.meta.get("alpha", 4.0) * self.meta.get("eps", 0.03)))
        out = {"estimator_band": band, "estimator_band_unit": "1 (dimensionless, like delta)",
               "estimator_mode_mismatch_steps": 0, "max_estimate_error": None, "max_estimate_error_outside_band": None,
               "max_estimate_error_rad": None, "max_estimate_error_outside_band_rad": None,
               "max_estimate_error_unit": "m"}
        if not len(self.time) or self.platform_estimated.shape != self.platform.shape:
            return out
        outside = np.abs(self.delta) >= band
        mism = (self.assembly_mode != self.assembly_mode_estimated) & outside
        err_m, err_rad = self._split_norms(self.platform_estimated - self.platform, self.platform_is_rotation)
        out["estimator_mode_mismatch_steps"] = int(np.sum(mism))
        for suffix, err in (("", err_m), ("_rad", err_rad)):
            if err is not None:
                out["max_estimate_error" + suffix] = float(np.max(err))
                out["max_estimate_error_outside_band" + suffix] = float(np.max(err[outside])) if np.any(outside) else 0.0
        return out

    def degenerate_model_steps(self) -> int:
        """Control periods whose torque came from the general model (6)/(17) (sigma < 1) while the
        controller's estimated |delta| (``delta_estimated``, dimensionless) was below ``meta["eps"]``:
        the band where the paper's multi-model laws switch it off and its torque, finite, is unbounded
        as delta -> 0 (:meth:`parallel_ctc.control.Controller.is_degenerate`). CTC counts every period in the
        band; the multi-model laws with the default sigma none."""
        if not len(self.time):
            return 0
        eps = float(self.meta.get("eps", 0.03))
        return int(np.sum((self.sigma < 1.0) & (np.abs(self.delta_estimated) < eps)))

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
