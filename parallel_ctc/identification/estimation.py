"""Estimation from logged encoder positions and torques: filtering, the observation matrix, IDIM-WLS.

Data processing (Gautier's IDIM with parallel decimation), for a log sampled at ``fs = 1 / dt``:

0. the torques realigned with the positions: a torque logged at t_k and held over [t_k, t_k + dt)
   (a controller's command, zero-order hold) is what accelerates the robot around t_k + dt/2, so
   the torque at t_k is taken as ``(1 - s) tau_k + s tau_(k-1)`` with ``s = torque_lag`` (default
   0.5, the hold; 0 for torques sampled at t_k, e.g. measured currents). On the simulated five-bar
   this divides the true model's torque residual by ten (5e-3 to 5e-4 N m);
1. zero-phase low-pass of the actuated positions q_a: a Butterworth filter of order ``order``
   (default 4) and cut-off ``cutoff`` (Hz; default 50 Hz, at most 0.4 fs) applied forward and
   backward (``scipy.signal.butter`` + ``filtfilt``: no phase lag, squared magnitude response).
   The torques go through the same filter (``filter_torque``, default True; Gautier's parallel
   filtering), and so do the Coulomb columns ``sign(qd_a)`` of the actuated joints, computed at
   the full rate: they are the only columns with jumps (the others are smooth functions of the
   filtered motion), and a torque filtered against an unfiltered sign biases fs towards fv (4 % on
   the five-bar). Without ``filter_torque`` the raw torques are used: unbiased, but the torque
   content above the cut-off (the controller's reaction to encoder noise) stays in the residual;
2. qd_a and qdd_a by second-order central differences of the filtered q_a (``numpy.gradient``);
3. decimation: every ``decimation``-th sample kept (default ``round(fs / (2.5 cutoff))``, at least 1:
   the kept rate 2.5 x the cut-off, just above its Nyquist rate, so that the filtered errors of
   consecutive kept samples are nearly uncorrelated, as the covariance below assumes; at 10 x the
   cut-off the %sigma came out about 3 times too small on the five-bar),
   the first and last ``2 decimation`` samples and 2 / cutoff s dropped (the edge transients of the
   forward-backward filter and of the differences);
4. the closed states from the forward geometric model along the log (continuation from the
   configuration nearest the reference, so the assembly mode is followed through Type-2
   crossings; a sample where the solve fails, next to the singularity, is excluded with those of
   step 6), v and a from the actuated rates (16);
5. with Coulomb friction identified, the equation (row) of an actuated joint at a sample where it
   moves slower than ``min_speed`` (default 20 %) of its peak speed in the log is excluded and
   counted (``excluded_slow``; the other joints' equations of that sample are kept: an actuator's
   friction enters its own row of (6) only, S[:, a] = I): near a
   velocity reversal or at rest the friction is static (anywhere in [-fs, fs]: a joint sticks), not
   ``fs sign(qd)``, and the sign of the filtered velocity is not that of the true one. (Widening the
   exclusion by the filter's half-width, 0.5 / cutoff s, excluded 70 % of the five-bar's samples
   and did not reduce the bias: not done). The defaults (50 Hz, 20 %) were chosen on two simulated
   five-bar logs (+-30 % true robot, 16-bit encoders, 1 % torque noise): at 20 Hz and 10 % the
   platform mass came out 5 % low (4 sigma) on one of them, the torque smoothed over the stretches
   where a joint sticks; at 50 Hz and 20 % every base parameter was within 1.5 % and 2 sigma on both;
6. samples in the switching band of a Type-2 singularity, ``|delta| < band`` (default the robot's
   eps: where the controllers use the simplified model only and (6) grows like 1/|delta|), are
   excluded and counted (``excluded_singular``).

IDIM-WLS: the stacked base observation matrix W_b (rows, r) and torques y, ordinary least squares,
per-joint residual variances ``sigma_j^2 = ||y_j - W_j beta||^2 / (N_j (1 - r / rows))`` (N_j the rows of
joint j), then weighted least squares
with the rows of joint j divided by sigma_j. Covariance ``C = sigma_w^2 (W_w^T W_w)^-1`` with
``sigma_w^2 = ||rho_w||^2 / (rows - r)``; relative standard deviation ``%sigma_i = 100 sqrt(C_ii) /
|beta_i|``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import scipy.signal

from ..errors import ClosureError, InvalidInputError, SingularityError
from ..dynamics import state_from_actuated
from ..geometry import close_actuated, forward_geometry, least_squares_closure
from ..kinematics import analyze
from .base import BaseParameters, rank_split
from .regressor import closed_loop_regressor

#: a filtered speed below this (rad/s or m/s) is a joint at rest: its Coulomb column is 0, not the sign of rounding noise
STILL_SPEED = 1e-8

__all__ = ["STILL_SPEED", "FilterConfig", "Observations", "observations", "Estimate", "estimate", "filter_log"]


@dataclass(frozen=True)
class FilterConfig:
    """Data processing settings (module docstring): cut-off Hz, Butterworth order, decimation factor
    (None: automatic), Type-2 band on |delta| (None: the robot's eps), slow-sample share
    ``min_speed``, whether the torques are filtered too, the torque lag in sample periods."""

    cutoff: float = 50.0
    order: int = 4
    decimation: int | None = None
    band: float | None = None
    min_speed: float = 0.2
    filter_torque: bool = True
    torque_lag: float = 0.5

    def __post_init__(self):
        if not (np.isfinite(self.cutoff) and self.cutoff > 0):
            raise InvalidInputError(f"cutoff = {self.cutoff!r}: a cut-off frequency in Hz > 0, e.g. 20")
        if not (isinstance(self.order, int) and 1 <= self.order <= 10):
            raise InvalidInputError(f"order = {self.order!r}: a Butterworth order 1..10, e.g. 4")
        if self.decimation is not None and not (isinstance(self.decimation, int) and self.decimation >= 1):
            raise InvalidInputError(f"decimation = {self.decimation!r}: an integer >= 1, or None for automatic")
        if self.band is not None and not (np.isfinite(self.band) and self.band >= 0):
            raise InvalidInputError(f"band = {self.band!r}: a |delta| threshold >= 0, or None for the robot's eps")
        if not (np.isfinite(self.torque_lag) and 0 <= self.torque_lag <= 1):
            raise InvalidInputError(f"torque_lag = {self.torque_lag!r}: a share of the sample period in [0, 1], "
                                    "0.5 for torques held over each period (zero-order hold), 0 for sampled ones")
        if not (np.isfinite(self.min_speed) and 0 <= self.min_speed < 1):
            raise InvalidInputError(f"min_speed = {self.min_speed!r}: a share of each joint's peak speed in [0, 1), e.g. 0.02")


def filter_log(t, q_a, tau, config: FilterConfig):
    """(t, q_a, qd_a, qdd_a, tau, sign(qd_a), slow) filtered, differentiated and decimated (steps 1-3),
    arrays (N', n); the sign filtered like the torque; slow (N', n) the equations step 5 excludes."""
    t = np.asarray(t, dtype=float)
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    if np.max(np.abs(np.diff(t) - dt)) > 1e-3 * dt:
        raise InvalidInputError(f"the log is not uniformly sampled (steps from {np.min(np.diff(t)):.3g} to "
                                f"{np.max(np.diff(t)):.3g} s); resample it at a fixed period")
    cutoff = config.cutoff
    if cutoff >= 0.4 * fs:
        raise InvalidInputError(f"cutoff = {cutoff:g} Hz is not below 0.4 x the sampling rate {fs:g} Hz; lower it")
    b, a = scipy.signal.butter(config.order, cutoff / (0.5 * fs))
    pad = 3 * max(len(a), len(b))
    if len(t) <= pad + 8:
        raise InvalidInputError(f"the log has {len(t)} samples, too few to filter (need more than {pad + 8})")
    qf = scipy.signal.filtfilt(b, a, q_a, axis=0)
    qd = np.gradient(qf, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    sgn = np.sign(np.where(np.abs(qd) < STILL_SPEED, 0.0, qd))  # a still joint's rounding noise has no sign
    tf = tau
    if tau is not None and config.torque_lag:
        s = config.torque_lag
        tf = np.vstack([tau[:1], (1.0 - s) * tau[1:] + s * tau[:-1]])
    if config.filter_torque:
        tf = None if tf is None else scipy.signal.filtfilt(b, a, tf, axis=0)
        sgn = scipy.signal.filtfilt(b, a, sgn, axis=0)
    peak = np.max(np.abs(qd), axis=0)  # slow joints (step 5), per sample and joint
    slow = (np.abs(qd) < config.min_speed * peak) & (peak > STILL_SPEED)
    dec = config.decimation or max(1, int(round(fs / (2.5 * cutoff))))
    edge = 2 * dec + int(np.ceil(2.0 * fs / cutoff))
    keep = np.arange(edge, len(t) - edge, dec)
    if len(keep) < 2:
        raise InvalidInputError(f"the log is too short: {len(t)} samples ({t[-1] - t[0]:.3g} s) leave {len(keep)} after "
                                f"the filter's edges ({edge * dt:.3g} s at each end) and the decimation by {dec}; "
                                "record a longer run")
    return t[keep], qf[keep], qd[keep], qdd[keep], (None if tf is None else tf[keep]), sgn[keep], slow[keep]


@dataclass
class Observations:
    """The observation matrix of a log: W (rows, p) standard columns and y (rows,) the measured torques
    less the known ones, one row per kept sample and actuated joint whose equation is used
    (sample-major: the used joints of sample 0, then sample 1, ...; ``mask`` (N, n) says which);
    the kept times (N,), the closed states q (N, nq), v, a (N, nv), the filtered torques tau (N, n)
    and the known ones; the counts of excluded samples (Type-2 band) and of excluded equations (slow
    joints, step 5)."""

    W: np.ndarray
    y: np.ndarray
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    tau_known: np.ndarray
    n_total: int
    excluded_singular: int
    band: float
    excluded_slow: int = 0
    mask: np.ndarray | None = None
    filter: FilterConfig = field(default_factory=FilterConfig)

    @property
    def row_joint(self) -> np.ndarray:
        """(rows,) the actuated joint of each row of W."""
        n = self.tau.shape[1]
        mask = np.ones((len(self.t), n), dtype=bool) if self.mask is None else self.mask
        return np.nonzero(mask)[1]

    def full(self, values) -> np.ndarray:
        """(N, n) from per-row ``values`` (rows,), NaN where an equation is not used."""
        n = self.tau.shape[1]
        mask = np.ones((len(self.t), n), dtype=bool) if self.mask is None else self.mask
        out = np.full(mask.shape, np.nan)
        out[mask] = values
        return out


def _start_configuration(robot, data, q_a0, q0):
    if q0 is not None:
        return np.asarray(q0, dtype=float)
    try:
        return forward_geometry(robot, data, q_a0, guess=robot.q_ref)
    except ClosureError:
        raise InvalidInputError(f"the log's first actuated positions {np.round(q_a0, 4).tolist()} have no closed "
                                "configuration near the reference one; check the joint order and units") from None


def _coulomb_columns(robot, params):
    """(actuator index, column) of the Coulomb parameters of the actuated joints (S e_i = e_i there)."""
    if "coulomb" not in params.friction:
        return []
    o = 10 * len(params.bodies) + params.friction.index("coulomb") * len(params.friction_dofs)
    pos = {int(i): k for k, i in enumerate(robot.idx_a)}
    return [(pos[i], o + c) for c, i in enumerate(params.friction_dofs) if i in pos]


def track(robot, data, q_a, start, *, tol=1e-10):
    """(Q (N, nq), solved (N,) bool): the FGM along the actuated path q_a (N, n) from ``start``.

    Each Newton solve starts from the first-order predictor ``q_k + (q_k - q_{k-1})`` on the manifold,
    so the assembly mode is followed; where Newton fails (at and next to a Type-2 singularity, where the
    two branches meet, or beyond the fold after filtering) the least-squares closure from the predictor
    stands in and the sample is marked unsolved (excluded). More than a fifth of the samples unsolved
    is an InvalidInputError (the positions are not this robot's, or they jump)."""
    N = len(q_a)
    Q = np.empty((N, robot.model.nq))
    solved = np.zeros(N, dtype=bool)
    prev, cur = None, np.asarray(start, dtype=float)
    model = robot.model
    for k in range(N):
        guess = cur if prev is None else pin.integrate(model, cur, pin.difference(model, prev, cur))
        try:
            q = close_actuated(robot, data, q_a[k], guess, tol=tol)
            solved[k] = True
        except ClosureError:
            g = guess.copy()
            g[robot.idx_qa] = q_a[k]
            q = least_squares_closure(robot, data, g)[0]
        prev, cur = cur, q
        Q[k] = q
    if N and np.count_nonzero(~solved) > 0.2 * N:
        raise InvalidInputError(f"the forward geometry fails at {np.count_nonzero(~solved)} of {N} samples of the log; "
                                f"the positions are not those of robot '{robot.name}' (joint order, units) or jump "
                                "between samples")
    return Q, solved


def observations(robot, t, q_a, tau, params, *, config: FilterConfig = FilterConfig(), q0=None, data=None) -> Observations:
    """Steps 1-6 of the module docstring on a log (t (N,) s, q_a (N, n), tau (N, n)): the
    observation matrix of the standard parameters ``params`` (:func:`~.regressor.parameter_set`)."""
    data = robot.create_data() if data is None else data
    tk, qa, qd, qdd, tf, sgn, slow_k = filter_log(t, q_a, tau, config)
    coul = _coulomb_columns(robot, params)
    band = robot.eps if config.band is None else config.band
    start = _start_configuration(robot, data, qa[0], q0)
    Q, solved = track(robot, data, qa, start)
    rows, ys, known, keep, V, A, masks = [], [], [], [], [], [], []
    excluded = 0
    use_slow = "coulomb" in params.friction and config.min_speed > 0
    for k in range(len(tk)):
        if not solved[k]:
            excluded += 1
            continue
        try:
            kin = analyze(robot, data, Q[k])
            if abs(kin.delta) < band or kin.type2:
                excluded += 1
                continue
            v, a = state_from_actuated(robot, data, Q[k], qd[k], qdd[k])
            Y, t_known = closed_loop_regressor(robot, data, Q[k], v, a, params, kin=kin)
            for joint, col in coul:  # the Coulomb columns of the actuators, filtered like the torques
                Y[:, col] = 0.0
                Y[joint, col] = sgn[k, joint]
        except SingularityError:
            excluded += 1
            continue
        m = ~slow_k[k] if use_slow else np.ones(robot.n, dtype=bool)
        rows.append(Y[m])
        known.append(t_known)
        ys.append((tf[k] - t_known)[m])
        keep.append(k)
        V.append(v)
        A.append(a)
        masks.append(m)
    p = params.size
    W = np.vstack(rows) if rows else np.zeros((0, p))
    mask = np.array(masks, dtype=bool).reshape(-1, robot.n)
    return Observations(W=W, y=np.concatenate(ys) if ys else np.zeros(0), t=tk[keep], q=Q[keep],
                        v=np.array(V).reshape(-1, robot.model.nv), a=np.array(A).reshape(-1, robot.model.nv),
                        tau=tf[keep], tau_known=np.array(known).reshape(-1, robot.n), n_total=len(tk),
                        excluded_singular=excluded, band=band, excluded_slow=int(np.count_nonzero(~mask)),
                        mask=mask, filter=config)


@dataclass(frozen=True)
class Estimate:
    """IDIM-WLS result: base parameters ``beta`` (r,), their covariance (r, r) and relative standard
    deviations ``rel_std`` (%, r), the per-joint noise sigma (n,) (N m or N), the residual RMS per
    joint (n,), cond(W_b), the standard set ``pi`` (p,) that reproduces beta (dependent parameters at
    their nominal values, or the physically consistent solution), the sample counts."""

    base: BaseParameters
    beta: np.ndarray
    covariance: np.ndarray
    rel_std: np.ndarray
    sigma_joint: np.ndarray
    residual_rms: np.ndarray
    condition_number: float
    pi: np.ndarray
    n_samples: int
    n_total: int
    excluded_singular: int
    consistent: bool
    excluded_slow: int = 0
    free: np.ndarray | None = None


#: a base column whose RMS over the log is below this share of its RMS over random states is not excited
EXCITATION_TOL = 1e-6


def _unexcited(base, Wb):
    """The base parameters a log's base observation matrix Wb does not determine: columns scaled by their
    RMS over random states (a typical motion, so that units do not matter), those below EXCITATION_TOL
    of it, then the columns the pivoted QR of the rest finds dependent."""
    scale = base.column_rms[base.independent] if base.column_rms is not None else np.linalg.norm(Wb, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    Ws = Wb / (scale * np.sqrt(max(len(Wb), 1)))
    still = np.linalg.norm(Ws, axis=0) < EXCITATION_TOL
    bad = list(np.flatnonzero(still))
    rest = np.flatnonzero(~still)
    if rest.size:
        perm, _, r, _ = rank_split(Ws[:, rest])
        bad += list(rest[perm[r:]])
    return [base.names[i] for i in sorted(bad)]


def _check_observations(base, obs, n):
    r = base.rank
    N = len(obs.t)
    rows = len(obs.y)
    if rows < r or N < 2:
        raise InvalidInputError(f"the log gives {N} usable samples ({rows} equations; {obs.excluded_singular} of "
                                f"{obs.n_total} samples excluded near Type-2 singularities, {obs.excluded_slow} "
                                f"equations of slow joints) for {r} base parameters; record a longer or richer trajectory")
    Wb = base.columns(obs.W)
    bad = _unexcited(base, Wb)
    if bad:
        raise InvalidInputError(f"the log does not excite {len(bad)} base parameter(s): {', '.join(bad[:8])}"
                                f"{' ...' if len(bad) > 8 else ''}; record an exciting trajectory (plan_excitation) "
                                "or leave them out (bodies, friction)")
    return Wb


def _wls(Wb, y, joint, n):
    """(beta, covariance, sigma_joint (n,), weights per row) of IDIM-WLS (module docstring); ``joint`` (rows,)
    the actuated joint of each row."""
    r = Wb.shape[1]
    beta0 = np.linalg.lstsq(Wb, y, rcond=None)[0]
    res = y - Wb @ beta0
    count = np.bincount(joint, minlength=n).astype(float)
    dof = np.maximum(count * (1.0 - r / max(len(y), 1)), 1.0)
    sigma = np.sqrt(np.bincount(joint, weights=res ** 2, minlength=n) / dof)
    sigma = np.where(sigma > 0, sigma, max(np.max(sigma), 1e-12))
    w = 1.0 / sigma[joint]
    Ww, yw = Wb * w[:, None], y * w
    beta = np.linalg.lstsq(Ww, yw, rcond=None)[0]
    rho = yw - Ww @ beta
    s2 = float(rho @ rho) / max(len(y) - r, 1)
    cov = s2 * np.linalg.pinv(Ww.T @ Ww)
    return beta, cov, sigma, w


def _essential(Wb, y, joint, n, beta_nom, threshold):
    """IDIM-WLS keeping the essential parameters (Pham and Gautier): the base parameter of largest %sigma
    above ``threshold`` (%) is fixed at its nominal value (its torque moved to the known side), and the
    estimate redone, until every free one is within the threshold. (beta (r,), cov (r, r) with zero rows
    and columns for the fixed ones, sigma, w, free (r,) bool)."""
    r = Wb.shape[1]
    free = np.ones(r, dtype=bool)
    while True:
        idx = np.flatnonzero(free)
        yk = y - Wb[:, ~free] @ beta_nom[~free]
        b, c, sigma, w = _wls(Wb[:, idx], yk, joint, n)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = 100.0 * np.sqrt(np.maximum(np.diag(c), 0.0)) / np.abs(b)
        worst = int(np.argmax(np.where(np.isfinite(rel), rel, np.inf)))
        if rel[worst] <= threshold or len(idx) == 1:
            break
        free[idx[worst]] = False
    beta = beta_nom.copy()
    beta[idx] = b
    cov = np.zeros((r, r))
    cov[np.ix_(idx, idx)] = c
    return beta, cov, sigma, w, free


def estimate(base: BaseParameters, obs: Observations, *, consistent=False, essential=None) -> Estimate:
    """IDIM-WLS of the base parameters from :func:`observations` (module docstring); InvalidInputError
    for too few samples or base parameters the log does not excite (named). ``consistent``: the
    standard parameters by :func:`~.consistent.consistent_standard` (cvxpy; positive masses, positive
    semi-definite pseudo-inertias, non-negative friction), beta their base combination.
    ``essential`` (%, e.g. 10): keep only the essential parameters, those identified within that
    relative standard deviation (the base parameter of largest %sigma is fixed at its nominal value and
    the estimate redone, until all are within it; the paper's (28) is such a set); the fixed ones are
    ``~Estimate.free`` and have no %sigma (NaN)."""
    n = obs.tau.shape[1]
    Wb = _check_observations(base, obs, n)
    joint = obs.row_joint
    free = np.ones(base.rank, dtype=bool)
    if essential is not None:
        if consistent:
            raise InvalidInputError("the essential parameters and the physically consistent estimate are two ways to "
                                    "handle poorly excited parameters; choose one (--essential or --consistent)")
        if not (np.isfinite(essential) and essential > 0):
            raise InvalidInputError(f"essential = {essential!r}: a relative standard deviation in % > 0, e.g. 10")
        beta, cov, sigma, w, free = _essential(Wb, obs.y, joint, n, base.from_standard(base.params.nominal),
                                               float(essential))
    else:
        beta, cov, sigma, w = _wls(Wb, obs.y, joint, n)
    if consistent:
        from .consistent import consistent_standard

        pi = consistent_standard(base.params, obs.W, obs.y, w)
        beta = base.from_standard(pi)
    else:
        pi = base.to_standard(beta)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(free, 100.0 * np.sqrt(np.maximum(np.diag(cov), 0.0)) / np.abs(beta), np.nan)
    res = obs.y - Wb @ beta
    count = np.maximum(np.bincount(joint, minlength=n), 1)
    return Estimate(base=base, beta=beta, covariance=cov, rel_std=rel, sigma_joint=sigma,
                    residual_rms=np.sqrt(np.bincount(joint, weights=res ** 2, minlength=n) / count), condition_number=float(np.linalg.cond(Wb)),
                    pi=pi, n_samples=len(obs.t), n_total=obs.n_total, excluded_singular=obs.excluded_singular,
                    consistent=bool(consistent), excluded_slow=obs.excluded_slow, free=free)
