"""A recorded run replayed through the platform estimator, offline: :func:`replay_log`.

The input is what a robot's loop records, the actuated positions q_a (N, n) at the times t (N,)
(a run log, :mod:`parallel_ctc.logs`, or the two arrays), optionally the drives' velocities qd
(N, n). Every sample goes through :class:`~parallel_ctc.streaming.StreamingEstimator`, in order,
exactly as a loop calling ``update(t, q_a)`` would (the batch result is the streaming one, sample
for sample). The :class:`ReplayResult` holds, per sample, the estimated platform pose, delta
(eq. 7), sigma (the switching value of (24)/(27)), the assembly mode, the estimator's closure
residual and whether the encoders alone determined the pose; its :meth:`~ReplayResult.summary`
gives the assembly-mode sequence, the crossings with their instants and the intervals where the
estimator dead-reckoned (lost confidence); :meth:`~ReplayResult.plot_path` and
:meth:`~ReplayResult.plot_delta` draw the path over the workspace with the Type-2 locus and delta
over time with the switching band.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._files import write_atomically
from .errors import InvalidInputError, ParallelCtcError
from .streaming import StreamingEstimator

__all__ = ["ReplayResult", "replay_log", "VELOCITY_SOURCES", "UNITS"]

#: where the replay takes the actuated velocities from: ``"auto"`` (the log's qd when it has them, else
#: the backward difference of q_a), ``"log"`` (the log's, an error without), ``"difference"``
VELOCITY_SOURCES = ("auto", "log", "difference")

#: units of the per-sample quantities (the platform's are per coordinate: :meth:`ReplayResult.units`)
UNITS = {"t": "s", "delta": "1 (dimensionless)", "sigma": "1 (dimensionless)", "assembly_mode": "sign (+1/-1)",
         "residual": "m", "observed": "1 (dimensionless, 1 = determined by the encoders)", "confident": "bool"}


@dataclass
class ReplayResult:
    """A replayed run, one row per sample. ``time`` (N,) s; ``q_a`` (N, n) rad or m (the input);
    ``q`` (N, nq) the estimated tree configuration; ``platform`` (N, n) m or rad per coordinate
    (``meta["platform_is_rotation"]``); ``delta``, ``sigma``, ``residual`` (m), ``observed`` (N,);
    ``assembly_mode`` (N,) int; ``confident`` (N,) bool (see :class:`~parallel_ctc.streaming.Estimate`).
    ``meta``: the estimator's settings (eps, alpha, band_scale, accept_residual), the velocity source,
    the log's path, the platform coordinates' names."""

    robot_name: str
    time: np.ndarray
    q_a: np.ndarray
    q: np.ndarray
    platform: np.ndarray
    delta: np.ndarray
    sigma: np.ndarray
    assembly_mode: np.ndarray
    residual: np.ndarray
    observed: np.ndarray
    confident: np.ndarray
    meta: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ analysis
    def mode_sequence(self) -> list[int]:
        """The assembly modes in the order visited, run-length compressed (zeros skipped)."""
        seq: list[int] = []
        for m in self.assembly_mode.tolist():
            if m != 0 and (not seq or seq[-1] != m):
                seq.append(int(m))
        return seq

    def crossings(self) -> list[dict]:
        """The assembly-mode changes: ``t`` (s) the instant, the zero of the estimated delta interpolated
        linearly between the last sample of the old mode and the first of the new one when delta changes
        sign between them, else the first sample of the new mode; ``index`` that sample's row; ``from``,
        ``to`` the modes."""
        out, last, last_i = [], 0, -1
        t, d = self.time, self.delta
        for i, m in enumerate(self.assembly_mode.tolist()):
            if m == 0:
                continue
            if last and m != last:
                tc = float(t[i])
                if d[last_i] * d[i] < 0:
                    tc = float(t[last_i] + (t[i] - t[last_i]) * d[last_i] / (d[last_i] - d[i]))
                out.append({"t": tc, "index": i, "from": int(last), "to": int(m)})
            last, last_i = m, i
        return out

    def lost_confidence(self) -> list[dict]:
        """The intervals of consecutive samples where the estimate was not the encoders' alone
        (``confident`` False): ``start``, ``end`` (s, first and last sample), ``samples``, the smallest
        ``observed`` and the largest ``residual`` (m) over it."""
        bad = np.asarray(~self.confident, dtype=bool)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(np.int8), [0]])))
        out = []
        for a, b in zip(edges[::2], edges[1::2]):
            out.append({"start": float(self.time[a]), "end": float(self.time[b - 1]), "samples": int(b - a),
                        "min_observed": float(np.min(self.observed[a:b])),
                        "max_residual": float(np.max(self.residual[a:b]))})
        return out

    def units(self) -> dict:
        """The unit of every reported quantity; ``platform`` one per coordinate ("m" or "rad")."""
        rot = self.meta.get("platform_is_rotation", [False] * self.platform.shape[1])
        return {"t": "s", "platform": ["rad" if r else "m" for r in rot]} | {k: v for k, v in UNITS.items() if k != "t"}

    def summary(self) -> dict:
        """``samples``, ``duration_s``, ``period_s`` (median), ``velocity_source``, ``assembly_modes`` (the
        sequence), ``crossings`` (:meth:`crossings`), ``lost_confidence`` (:meth:`lost_confidence`),
        ``confident_fraction``, ``max_residual`` (m), ``min_abs_delta``, and ``units``."""
        t = self.time
        return {
            "samples": int(len(t)),
            "duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
            "period_s": float(np.median(np.diff(t))) if len(t) > 1 else None,
            "velocity_source": self.meta.get("velocity_source"),
            "assembly_modes": self.mode_sequence(),
            "crossings": self.crossings(),
            "lost_confidence": self.lost_confidence(),
            "confident_fraction": float(np.mean(self.confident)) if len(t) else None,
            "max_residual": float(np.max(self.residual)) if len(t) else 0.0,
            "min_abs_delta": float(np.min(np.abs(self.delta))) if len(t) else None,
            "units": {"duration_s": "s", "period_s": "s", "crossings.t": "s", "lost_confidence.start": "s",
                      "lost_confidence.end": "s", "max_residual": "m", "min_abs_delta": "1 (dimensionless)"},
        }

    def samples(self) -> list[dict]:
        """One dict per sample: ``t``, ``platform``, ``delta``, ``sigma``, ``assembly_mode``, ``residual``,
        ``observed``, ``confident`` (units: :meth:`units`)."""
        cols = (self.time.tolist(), self.platform.tolist(), self.delta.tolist(), self.sigma.tolist(),
                self.assembly_mode.tolist(), self.residual.tolist(), self.observed.tolist(), self.confident.tolist())
        keys = ("t", "platform", "delta", "sigma", "assembly_mode", "residual", "observed", "confident")
        return [dict(zip(keys, row)) for row in zip(*cols)]

    # ------------------------------------------------------------------ outputs
    def write_csv(self, path) -> Path:
        """The per-sample table as CSV (atomically): a header with units, one line per sample."""
        names = self.meta.get("platform_names") or [f"x{k}" for k in range(self.platform.shape[1])]
        plat = [f"platform:{n} [{u}]" for n, u in zip(names, self.units()["platform"])]
        header = ",".join(["t [s]"] + plat + ["delta [1]", "sigma [1]", "assembly_mode", "residual [m]",
                                              "observed [1]", "confident"])
        data = np.column_stack([self.time, self.platform, self.delta, self.sigma, self.assembly_mode, self.residual,
                                self.observed, self.confident.astype(int)])
        fmt = ["%.17g"] * (1 + self.platform.shape[1] + 2) + ["%d", "%.17g", "%.17g", "%d"]

        def write(tmp):
            np.savetxt(tmp, data, delimiter=",", fmt=fmt, header=header, comments="")

        return write_atomically(path, write, "replay table")

    def plot_path(self, robot, path=None, title=None):
        """The estimated platform path over the workspace with the Type-2 locus (planar robots) and the
        lost-confidence samples marked (:func:`parallel_ctc.viz.replay_plots.plot_replay_path`)."""
        from .viz.replay_plots import plot_replay_path

        return plot_replay_path(robot, self, path=path, title=title)

    def plot_delta(self, path=None, title=None):
        """delta and sigma against time with the switching band and the crossings
        (:func:`parallel_ctc.viz.replay_plots.plot_replay_delta`)."""
        from .viz.replay_plots import plot_replay_delta

        return plot_replay_delta(self, path=path, title=title)


# ---------------------------------------------------------------------------- the replay
def _inputs(robot, log, q_a, qd, velocity):
    """(t, q_a, qd or None, path, source): the log's arrays or the given ones, checked against the robot."""
    if velocity not in VELOCITY_SOURCES:
        raise InvalidInputError(f"velocity = {velocity!r}; expected one of {', '.join(VELOCITY_SOURCES)}")
    if q_a is None:  # a RunLog (parallel_ctc.logs): matched to the robot's joints and units
        if not hasattr(log, "for_robot"):
            raise InvalidInputError(f"replay: give a RunLog (parallel_ctc.logs.read_log) or the arrays t and q_a, "
                                    f"got {type(log).__name__}")
        run = log.for_robot(robot)
        t, q, qd_log, path = run.t, run.q, run.qd, run.path
    else:
        t, q, qd_log, path = log, q_a, qd, None
    t, q, qd_log = _check_arrays(robot, t, q, qd_log)
    if velocity == "log" and qd_log is None:
        raise InvalidInputError("replay: velocity 'log' asks for the log's qd:<joint> columns, and it has none; "
                                "use 'auto' or 'difference' (the backward difference of q)")
    use = qd_log if velocity in ("auto", "log") else None
    source = "log qd" if use is not None else "backward difference of q"
    return t, q, use, path, source


def _check_arrays(robot, t, q, qd):
    """t (N,) finite and strictly increasing, q and qd (N, n) finite: InvalidInputError naming the row."""
    n = robot.n
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1 or len(t) < 2:
        raise InvalidInputError(f"replay: t must be a 1-D array of at least 2 sample times (s), got shape {t.shape}")
    for name, a in (("q_a", q), ("qd", qd)):
        if a is None:
            continue
        a = np.asarray(a, dtype=float)
        if a.shape != (len(t), n):
            raise InvalidInputError(f"replay: {name} has shape {a.shape}, expected ({len(t)}, {n}) (one row per "
                                    f"sample, one column per actuated joint of '{robot.name}')")
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            r, c = bad[0]
            raise InvalidInputError(f"replay: {name}[{r}, {c}] (t = {t[r]:.9g} s, joint '{robot.actuated_joints[c]}') "
                                    f"is {a[r, c]}; every sample must be finite")
    bad_t = np.flatnonzero(~np.isfinite(t))
    if bad_t.size:
        raise InvalidInputError(f"replay: t[{bad_t[0]}] is {t[bad_t[0]]}; every sample time must be finite")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        r = int(back[0]) + 1
        raise InvalidInputError(f"replay: sample {r}: time {t[r]:.9g} s does not come after {t[r - 1]:.9g} s; "
                                "time must increase strictly")
    return t, q, None if qd is None else np.asarray(qd, dtype=float)


def replay_log(robot, log, q_a=None, *, qd=None, velocity="auto", progress=None, **estimator) -> ReplayResult:
    """Replay a recorded run through the platform estimator (the module docstring).

    ``log``: a :class:`~parallel_ctc.logs.RunLog` (its columns matched to the robot's actuated
    joints), or the sample times t (N,) s with ``q_a`` (N, n) rad or m and optionally ``qd``
    (N, n) rad/s or m/s. ``velocity``: one of :data:`VELOCITY_SOURCES`. ``estimator``: keyword
    arguments of :class:`~parallel_ctc.streaming.StreamingEstimator` (``assembly_mode`` of the first
    sample, ``q0``, ``guess``, ``eps``, ``alpha``, ``band_scale``, ...). ``progress``: an object with
    ``update(n)``, told every 1000 samples.

    Raises InvalidInputError (a LogFormatError for a log) for input that does not fit the robot
    (shapes, non-finite samples, time not increasing), and the estimator's ClosureError or
    SingularityError, with the sample's row and time, when the encoders do not fit the robot's
    closures or reach a Type-1 singularity.
    """
    t, q, qd, path, source = _inputs(robot, log, q_a, qd, velocity)
    est = StreamingEstimator(robot, **estimator)
    N, n, nq = len(t), robot.n, robot.model.nq
    out = {"q": np.empty((N, nq)), "platform": np.empty((N, n))}
    scal = {k: np.empty(N) for k in ("delta", "sigma", "residual", "observed")}
    mode = np.empty(N, dtype=int)
    conf = np.empty(N, dtype=bool)
    for i in range(N):
        try:
            e = est.update(t[i], q[i], None if qd is None else qd[i])
        except ParallelCtcError as exc:
            raise type(exc)(f"replay: sample {i}: {exc}") from None
        out["q"][i], out["platform"][i] = e.q, e.platform
        scal["delta"][i], scal["sigma"][i], scal["residual"][i], scal["observed"][i] = (e.delta, e.sigma, e.residual,
                                                                                        e.observed)
        mode[i], conf[i] = e.assembly_mode, e.confident
        if progress is not None and (i + 1) % 1000 == 0:
            progress.update(1000)
    if progress is not None and N % 1000:
        progress.update(N % 1000)
    meta = {"eps": est.eps, "alpha": est.alpha, "band_scale": float(est._est.band_scale),
            "accept_residual": est.accept_residual, "velocity_source": source,
            "log": None if path is None else str(path), "joints": list(robot.actuated_joints),
            "platform_is_rotation": [bool(r) for r in robot.platform_is_rotation],
            "platform_names": list(robot.platform_coordinate_names_v)}
    return ReplayResult(robot_name=robot.name, time=t.copy(), q_a=q.copy(), q=out["q"], platform=out["platform"],
                        assembly_mode=mode, confident=conf, meta=meta, **scal)
