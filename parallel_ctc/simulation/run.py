"""A closed-loop run: :func:`simulate`, one loop over chunks of control periods.

The chunks run in the kernels' ``run_periods`` (Python or native, the same contract: the whole
period, encoder reading, controller step, saturation, plant period, with no caller code in
between) when the controller and the plant are the package's own on kernels of one backend with
exact encoders; otherwise (encoder quantisation or noise, a MuJoCo plant, a controller subclass, a
user estimator or reference) in :func:`_object_periods`, which calls the public ``measure`` /
``step`` / ``saturate`` methods and logs the same rows. What only the log shows (the true delta
and mode, the closure and overconstraint forces, the platform coordinates) is computed after the
run from the logged states (:func:`_logged_kinematics`).
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from ..control import Controller
from ..errors import InvalidInputError, ParallelCtcError
from ..geometry import CLOSURE_TOL, _closed_or_raise
from ..hotpath import codes
from ..hotpath.python.small import svd_full
from ..planning import MAX_DURATION, JointTrajectory
from ..validation import check_in_range
from .plant import Plant, PlantConfig
from .result import SimulationResult

__all__ = ["simulate"]

#: control periods per chunk (the progress is told once a chunk)
CHUNK = 100

#: the per-period log keys every chunk runner returns
_LOG_KEYS = ("q", "q_a", "qd_a", "q_a_d", "qd_a_d", "tau_c", "tau_a", "sigma", "delta_est", "mode_est", "est_res",
             "q_est", "lam", "res", "sat")


def runs_on_kernels(controller, plant) -> bool:
    """Whether :func:`simulate` runs the periods in the kernels' ``run_periods``: the controller on
    its kernel path, a :class:`Plant` on kernels of the same backend object, exact encoders."""
    return (type(plant) is Plant and type(controller).step is Controller.step and controller.on_kernel_path
            and plant.kernels is controller.kernels and hasattr(plant.kernels, "run_periods")
            and not plant.config.encoder_resolution and not plant.config.encoder_noise)


def _kernel_periods(controller, plant, dtc, k0, k1, last_is_final):
    """Periods k0 <= k < k1 in the kernels' loop: (rows, failure or None, log)."""
    ck, pk = controller.kernel, plant.kernel
    out = plant.kernels.run_periods(ck, pk, dtc, k0, k1, plant.torque_limit, last_is_final)
    log = dict(out.log)
    log["lam"] = np.asarray(log["lam"])[:, plant._kept]  # what closure_forces gives
    failure = None
    if out.controller_status:
        t = (k0 + out.rows) * dtc
        try:
            controller.raise_for_status(out.controller_status, t, pk.q[plant.robot.idx_qa], pk.v[plant.robot.idx_a])
        except ParallelCtcError as exc:
            failure = f"controller stopped at t={t:.3f} s: {exc}"
    elif out.plant_status:
        t = (k0 + out.rows - 1) * dtc
        failure = f"plant stopped at t={t:.3f} s: plant: non-finite state at t={pk.t:.4f} s"
    return out.rows, failure, log


def _object_periods(controller, plant, dtc, k0, k1, last_is_final):
    """Periods k0 <= k < k1 through the public methods of any controller and plant: (rows, failure, log)."""
    log = {k: [] for k in _LOG_KEYS}
    failure = None
    for k in range(k0, k1):
        t = k * dtc
        q_a, qd_a = plant.measure()
        q_now = plant.q.copy()
        try:
            tau_c = controller.step(t, q_a, qd_a)
        except ParallelCtcError as exc:
            failure = f"controller stopped at t={t:.3f} s: {exc}"
            break
        tau_a, sat = plant.saturate(tau_c)
        last = controller.last
        q_est = last.get("q")
        row = (q_now, q_a, qd_a, last["q_a_desired"], last["qd_a_desired"], tau_c, tau_a, last.get("sigma", 0.0),
               last.get("delta", np.nan), last.get("assembly_mode", 0), last.get("estimate_residual", 0.0),
               None if q_est is None else np.array(q_est, dtype=float), plant.closure_forces(), plant.max_residual, sat)
        for key, value in zip(_LOG_KEYS, row):
            log[key].append(value)
        if last_is_final and k == k1 - 1:
            break
        try:
            plant.step(tau_a)
        except ParallelCtcError as exc:
            failure = f"plant stopped at t={t:.3f} s: {exc}"
            break
    return len(log["q"]), failure, log


def _run(controller, plant, N, dtc, progress):
    """The loop of :func:`simulate`: N periods in chunks; returns (log of lists/arrays, failure)."""
    kernels = runs_on_kernels(controller, plant)
    periods = _kernel_periods if kernels else _object_periods
    chunks, failure, told, k0 = [], None, 0, 0
    while k0 < N and failure is None:
        k1 = min(N, k0 + CHUNK)
        rows, failure, log = periods(controller, plant, dtc, k0, k1, k1 == N)
        if rows:
            chunks.append(log)
        if progress is not None and k1 < N and failure is None:
            progress.update(k1 - k0)
            told = k1
        k0 = k1
    if progress is not None:
        progress.update(N - told)  # the rest of the N periods (also after an early end)
    if kernels:
        pk = plant.kernel
        plant.q, plant.v, plant.lam, plant.t, plant.max_residual = pk.q, pk.v, pk.lam, pk.t, pk.max_residual
    log = {key: [row for c in chunks for row in c[key]] for key in _LOG_KEYS}
    if kernels and chunks:
        controller.last = _last_step(controller, log)
    return log, failure


def _last_step(controller, log) -> dict:
    """``controller.last`` after a run in the kernels' loop (what :meth:`Controller.step` leaves)."""
    ck = controller.kernel
    return {"sigma": float(log["sigma"][-1]), "delta": float(log["delta_est"][-1]), "q": np.array(log["q_est"][-1]),
            "v": np.array(ck.estimator.v), "u": np.array(ck.u), "error": log["q_a"][-1] - log["q_a_d"][-1],
            "q_a_desired": log["q_a_d"][-1], "qd_a_desired": log["qd_a_d"][-1],
            "assembly_mode": int(log["mode_est"][-1]), "estimate_residual": float(log["est_res"][-1]),
            "degenerate_model": controller.is_degenerate(float(log["sigma"][-1]), float(log["delta_est"][-1]))}


def _platform_rows(robot, Q):
    """Platform coordinates (N, n) of the configurations Q (N, nq) (robot.platform_coordinates per row)."""
    if not len(Q):
        return np.zeros((0, robot.n))
    if robot.free_flyer:
        return np.array([robot.platform_coordinates(q) for q in Q])
    return np.asarray(Q)[:, robot.idx_qx]


def _logged_kinematics(robot, Q, LAM, closure_tol):
    """The logging-only quantities of a run, from its logged states: the true delta and assembly
    mode at each q of Q (N, nq), the overconstraint force and |lambda| (N) of the closure forces
    LAM (N, nc) logged with it (:meth:`Plant.internal_force`). ClosureError for a logged q that is
    not closed to ``closure_tol`` (None: open on purpose, elastic or soft closures)."""
    N = len(Q)
    delta, mode, internal, norm = np.zeros(N), np.zeros(N, dtype=int), np.zeros(N), np.zeros(N)
    if not N:
        return delta, mode, internal, norm
    data = robot.create_data()
    kern, ws = data.kernels, robot.workspace(data)
    tol = 0.0 if closure_tol is None else float(closure_tol)
    for k in range(N):
        out = kern.analyze(ws, Q[k], tol, False)
        if out.flags & codes.OPEN:
            _closed_or_raise(robot, out.closure_error, closure_tol, "configuration q")
        d = out.delta
        delta[k] = d
        mode[k] = 1 if d > 0 else (-1 if d < 0 else 0)
        lam = LAM[k]
        U = svd_full(ws.A)[0]
        internal[k] = float(U[:, -1] @ (ws.N @ lam))
        norm[k] = float(np.linalg.norm(lam))
    return delta, mode, internal, norm


def _check_arguments(controller, plan_or_reference, plant, config, duration, progress):
    """InvalidInputError for a bad argument of :func:`simulate`, before any step; the duration checked."""
    if not isinstance(plan_or_reference, JointTrajectory):
        raise InvalidInputError(f"simulate: plan_or_reference must be a JointTrajectory (plan.sample(times)), "
                                f"got {type(plan_or_reference).__name__}")
    n_samples = len(np.atleast_1d(plan_or_reference.time))
    if n_samples < 2:
        raise InvalidInputError(f"simulate: the reference has {n_samples} time sample(s); it needs at least two "
                                "(plan.sample(np.arange(0.0, T + dt / 2, dt)) with the control period dt, s)")
    if not isinstance(config, PlantConfig) or (plant is not None and not isinstance(plant, Plant)):
        raise InvalidInputError("simulate: config must be a PlantConfig and plant a Plant (or None)")
    if not isinstance(controller, Controller):
        raise InvalidInputError(f"simulate: controller must be a Controller (make_controller(...)), got "
                                f"{type(controller).__name__}")
    if progress is not None and not callable(getattr(progress, "update", None)):
        raise InvalidInputError(f"simulate: progress needs an update(n) method, got {type(progress).__name__}")
    if duration is not None:
        duration = check_in_range("duration", duration, 0.0, MAX_DURATION, fix="the simulated time in s")
    return duration


def simulate(robot, controller: Controller, plan_or_reference, *, plant: Plant | None = None,
             config: PlantConfig = PlantConfig(), duration=None, targets=None, progress=None) -> SimulationResult:
    """Run ``controller`` on the plant from the plan's start at rest; returns the log.

    ``plan_or_reference`` is a :class:`~parallel_ctc.planning.JointTrajectory` (desired
    states on the control grid, at least two samples: InvalidInputError otherwise). A controller
    or plant error (e.g. CTC undefined at the singularity) ends the run early with ``failure``
    set. ``duration`` (s): the simulated time (default: the plan's); ``targets``: list of
    (time s, platform x) for the summary. ``progress``: an object with ``update(n)`` (e.g.
    :class:`parallel_ctc.progress.Progress`) told every 100 control periods, and of the periods
    not run when the run ends early.
    """
    duration = _check_arguments(controller, plan_or_reference, plant, config, duration, progress)
    ref = plan_or_reference
    plant = plant or config.make_plant(robot, q0=ref.q[0])  # a MujocoConfig makes a MujocoPlant
    plant.reset(ref.q[0])
    controller.reset(ref.q[0])
    dtc = plant.config.control_period
    T = ref.time[-1] if duration is None else duration
    N = int(round(T / dtc)) + 1
    log, failure = _run(controller, plant, N, dtc, progress)
    # an elastic plant's state is open by its deflection: no closure check there
    # (MuJoCo's closures are soft too: its gap is physical, max_closure_residual)
    soft = plant.config.closure_stiffness is not None or getattr(plant, "soft_closures", False)
    return _result(robot, controller, plant, ref, log, failure, targets, None if soft else CLOSURE_TOL)


def _result(robot, controller, plant, ref, log, failure, targets, closure_tol) -> SimulationResult:
    """The :class:`SimulationResult` of a run's log (lists of rows of :data:`_LOG_KEYS`)."""
    n, nq = robot.n, robot.model.nq
    dtc = plant.config.control_period
    R = len(log["q"])
    times = [k * dtc for k in range(R)]
    ki_scale, ki_last = 1.0 / (ref.time[1] - ref.time[0]), len(ref.time) - 1
    delta, mode, internal, lam_norm = _logged_kinematics(robot, log["q"], log["lam"], closure_tol)
    q_est = log["q_est"]
    x_est = [np.full(n, np.nan) if q is None else robot.platform_coordinates(q) for q in q_est] \
        if robot.free_flyer or any(q is None for q in q_est) else _platform_rows(robot, q_est)
    arr = {k: np.asarray(v) for k, v in log.items() if k not in ("q_est", "lam")}

    def A(key, shape=(0, n)):
        return arr[key] if len(arr[key]) else np.zeros(shape)

    x_d = ref.x[[min(int(round(t * ki_scale)), ki_last) for t in times]] if R else np.zeros((0, n))
    return SimulationResult(
        robot_name=robot.name, controller=controller.name, time=np.asarray(times) if R else np.zeros(0),
        q=A("q", (0, nq)), q_a=A("q_a"), qd_a=A("qd_a"), q_a_desired=A("q_a_d"), qd_a_desired=A("qd_a_d"),
        error=A("q_a") - A("q_a_d"), platform=_platform_rows(robot, log["q"]), platform_desired=x_d,
        tau_commanded=A("tau_c"), tau_applied=A("tau_a"), sigma=A("sigma", (0,)), delta=delta,
        delta_estimated=A("delta_est", (0,)), assembly_mode=mode.astype(int),
        assembly_mode_estimated=A("mode_est", (0,)).astype(int), closure_force=lam_norm,
        internal_force=internal, closure_residual=A("res", (0,)), saturated=A("sat", (0,)).astype(bool),
        estimate_residual=A("est_res", (0,)), platform_estimated=np.asarray(x_est) if R else np.zeros((0, n)),
        failure=failure,
        meta={"control_period": dtc, "dt": plant.config.dt, "plant": asdict(plant.config),
              "plant_class": type(plant).__name__,
              "controller_config": asdict(controller.config), "eps": controller.eps, "alpha": controller.alpha,
              # the simplified models' w_p term used ("drop"/"keep"; config "auto" decided per robot)
              "platform_wrench": getattr(controller, "platform_wrench", None),
              "desired_delta": ref.delta, "max_closure_residual": plant.max_residual, "targets": targets,
              "estimator_band": controller.alpha * controller.eps,
              "platform_is_rotation": np.asarray(robot.platform_is_rotation, dtype=bool).tolist(),
              "actuated_is_prismatic": np.asarray(robot.actuated_is_prismatic, dtype=bool).tolist(),
              # the unit of each kept closure row: False a point row (N, m), True a frame orientation row (N m, rad)
              "closure_row_is_rotation": [r >= 3 for c in robot.closures for r in c.rows],
              "torque_limit": None if plant.torque_limit is None else plant.torque_limit.tolist()},
    )
