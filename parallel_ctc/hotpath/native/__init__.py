"""The native hot-path kernels: the Python kernels' algorithms compiled against Pinocchio's C++ API.

The extension module is a distribution of its own, ``parallel-ctc-native`` (the folder ``native/``
of the parallel_ctc checkout, built at install time by ``pip install ./native``;
docs/native-backend.md), imported as ``parallel_ctc_native._pctc_native``. :func:`load` returns
``(make_kernels, "")`` when it is installed, built for the ``pin`` that runs and, in a checkout,
from the C++ sources in ``native/``; else ``(None, reason)`` with a one-line reason saying what to
run. ``make_kernels(spec)`` gives a :class:`NativeKernels`
with the interface of :class:`parallel_ctc.hotpath.python.PythonKernels` (same methods, arguments,
workspace buffers and return codes), computing the same quantities (parity tests:
tests/test_native_parity.py; tolerances in docs/native-backend.md).

Differences a caller sees: the workspace owns its buffers (C++ memory shown as numpy views that
the next kernel call on that workspace overwrites), ``ws.q`` is one of them (the state of the
estimator, controller and plant is read as new arrays, as with the Python kernels); the workspace has no
``pin_data``; a controller with a custom sigma function is not covered (NotImplementedError, the
public layer then uses the Python kernels). ``PARALLEL_CTC_NATIVE=off`` turns the backend off.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
from pathlib import Path

import numpy as np

from ..results import Analysis, ClosureEval, ClosureSolve, Estimate, Periods

__all__ = ["load", "NativeKernels", "module_path", "source_folder", "source_hash", "INSTALL_HINT", "prefix", "MAX_SIZE"]


#: what to run where the native kernels are not installed (or were built for another pin or other sources)
INSTALL_HINT = "run `pip install ./native` in the parallel_ctc source folder"

_loaded_module = None


def _disabled() -> bool:
    return os.environ.get("PARALLEL_CTC_NATIVE", "").strip().lower() in ("off", "0", "no", "false")


def source_folder() -> Path | None:
    """The native distribution's folder of this checkout (``native/`` beside the package, an
    editable install), or None where the package is installed from a wheel."""
    folder = Path(__file__).resolve().parents[3] / "native"
    return folder if (folder / "src" / "parallel_ctc_native").is_dir() else None


def source_hash(folder: Path) -> str:
    """sha256 of the lines "<path>:<sha256 of the file>" over native/CMakeLists.txt,
    native/src/*.cpp, *.hpp, native/include/parallel_ctc/*.hpp and native/cmake/*.cmake, paths
    sorted: the hash CMakeLists.txt writes into the built module."""
    def files(sub, suffixes):
        d = folder / sub
        return [f"{sub}/{p.name}" for p in d.iterdir() if p.suffix in suffixes] if d.is_dir() else []

    names = sorted(["CMakeLists.txt"] + files("src", (".cpp", ".hpp")) + files("include/parallel_ctc", (".hpp",))
                   + files("cmake", (".cmake",)))
    lines = "".join(f"{n}:{hashlib.sha256((folder / n).read_bytes()).hexdigest()}\n" for n in names)
    return hashlib.sha256(lines.encode()).hexdigest()


#: the largest nq, nv and nc the native kernels take (MAXD of native/src/robot.hpp: their scratch is bounded)
MAX_SIZE = 48


def prefix() -> Path | None:
    """The installed C++ API's prefix, ``site-packages/parallel_ctc_native`` (``include/parallel_ctc/``,
    ``lib/libparallel_ctc.so``, ``lib/cmake/parallel_ctc/``: CMAKE_PREFIX_PATH for
    ``find_package(parallel_ctc)``), or None where parallel-ctc-native is not installed or was built
    without it (an older build)."""
    path = module_path()
    if path is None:
        return None
    root = path.parent
    return root if (root / "lib" / "cmake" / "parallel_ctc" / "parallel_ctcConfig.cmake").is_file() else None


def module_path() -> Path | None:
    """Path of the installed extension module, or None where parallel-ctc-native is not installed."""
    try:
        spec = importlib.util.find_spec("parallel_ctc_native._pctc_native")
    except ImportError:
        return None
    return Path(spec.origin) if spec is not None and spec.origin else None


def _module():
    """The installed extension module, imported once (ImportError with the one-line reason otherwise)."""
    global _loaded_module
    if _loaded_module is None:
        try:
            import parallel_ctc_native as built
        except ImportError:
            raise ImportError(f"native backend not installed: {INSTALL_HINT}") from None
        import pinocchio

        if built.PIN_VERSION != pinocchio.__version__:
            raise ImportError(f"native backend built for pin {built.PIN_VERSION}, pin {pinocchio.__version__} "
                              f"is installed: {INSTALL_HINT}")
        folder = source_folder()
        if folder is not None and built.SOURCE_HASH != source_hash(folder):
            raise ImportError(f"native backend built from other C++ sources than {folder}: {INSTALL_HINT}")
        _verify_module_file()  # before the dynamic loader maps it: a truncated file could crash the process
        from parallel_ctc_native import _pctc_native

        _loaded_module = _pctc_native
    return _loaded_module


#: what to run where the installed module is damaged
REINSTALL_HINT = "reinstall it: `pip install --force-reinstall ./native` in the parallel_ctc source folder"


def _verify_module_file() -> None:
    """The installed extension module checked against the size and sha256 its build recorded
    (``parallel_ctc_native._module_digest``, written by CMakeLists.txt after installing it);
    ImportError with a one-line reason when it differs or the record is missing."""
    try:
        from parallel_ctc_native import _module_digest as digest
    except ImportError:
        raise ImportError(f"native backend installed without the digest of its module (an older build): "
                          f"{INSTALL_HINT}") from None
    path = module_path()
    if path is None or path.name != digest.MODULE_NAME:
        raise ImportError(f"native backend module {digest.MODULE_NAME} is missing (found {path}): {REINSTALL_HINT}")
    size = path.stat().st_size
    if size != digest.MODULE_SIZE:
        raise ImportError(f"native backend module {path} is damaged: {size} bytes, its build wrote "
                          f"{digest.MODULE_SIZE}: {REINSTALL_HINT}")
    if hashlib.sha256(path.read_bytes()).hexdigest() != digest.MODULE_SHA256:
        raise ImportError(f"native backend module {path} differs from what its build wrote (sha256): {REINSTALL_HINT}")
    lib = path.parent / "lib" / "libparallel_ctc.so"  # the kernels (and the C++ API) the module links
    if not hasattr(digest, "LIBRARY_SHA256"):
        raise ImportError(f"native backend installed without the digest of its library (an older build): {INSTALL_HINT}")
    if not lib.is_file() or lib.stat().st_size != digest.LIBRARY_SIZE \
            or hashlib.sha256(lib.read_bytes()).hexdigest() != digest.LIBRARY_SHA256:
        raise ImportError(f"native backend library {lib} is missing or differs from what its build wrote: {REINSTALL_HINT}")


def load():
    """(make_kernels, "") when the native kernels load, else (None, one-line reason)."""
    if _disabled():
        return None, "native backend off (PARALLEL_CTC_NATIVE=off)"
    try:
        _module()
    except ImportError as exc:
        return None, str(exc).splitlines()[0]
    except OSError as exc:  # a module that does not load (e.g. a missing library)
        return None, f"native backend does not load: {str(exc).splitlines()[0]}"
    return NativeKernels, ""


def _named(fn, result):
    """``fn`` returning the NamedTuple ``result`` (:mod:`parallel_ctc.hotpath.results`) of its C++ tuple."""
    make = result._make

    def call(*args, **kwargs):
        return make(fn(*args, **kwargs))

    call.__doc__ = f"{getattr(fn, '__name__', 'kernel')}: returns a {result.__name__}"
    return call


def _ints(a):
    return [int(x) for x in np.asarray(a).ravel()]


def _vec(a):
    return np.ascontiguousarray(a, dtype=float)


def _se3_matrix(M):
    return np.ascontiguousarray(M.homogeneous, dtype=float)


class NativeKernels:
    """The hot-path kernels of one robot in C++ (interface of PythonKernels)."""

    backend = "native"
    reason = ""

    def __init__(self, spec):
        m = _module()
        big = max(int(spec.nq), int(spec.nv), int(spec.nc))
        if big > MAX_SIZE:
            raise NotImplementedError(f"nq, nv or nc = {big} > {MAX_SIZE}, the native kernels' bound")
        self._m = m
        self.spec = spec
        self.model = spec.model
        self.n, self.m, self.nc, self.nq, self.nv = spec.n, spec.m, spec.nc, spec.nq, spec.nv
        self.idx_a, self.idx_d, self.idx_x, self.idx_qa = spec.idx_a, spec.idx_d, spec.idx_x, spec.idx_qa
        self.L, self.eps, self.alpha = spec.L, spec.eps, spec.alpha
        self.closures = spec.closures
        self.closure_rows = spec.closure_rows
        self.row_scale = spec.row_scale
        self.has_angle_chain = spec.has_angle_chain
        self.b_monomial = spec.b_monomial
        self.body_joint_ids = spec.body_joint_ids
        self.s_a, self.s_x_inv = spec.s_a, spec.s_x_inv
        s = m.SpecIn()
        archive = spec.model.saveToString()
        s.model = archive.encode() if isinstance(archive, str) else bytes(archive)
        s.n, s.m, s.nc, s.nq, s.nv = int(spec.n), int(spec.m), int(spec.nc), int(spec.nq), int(spec.nv)
        s.idx_a, s.idx_d, s.idx_x, s.idx_qa = (_ints(spec.idx_a), _ints(spec.idx_d), _ints(spec.idx_x),
                                               _ints(spec.idx_qa))
        s.L, s.eps, s.alpha = float(spec.L), float(spec.eps), float(spec.alpha)
        closures = []
        for c in spec.closures:
            ci = m.ClosureIn()
            ci.frame1_id, ci.frame2_id = int(c.frame1_id), int(c.frame2_id)
            ci.frame = c.kind == "frame"
            ci.rows, ci.leg_joints, ci.offset = _ints(c.rows), _ints(c.leg_joints), int(c.offset)
            closures.append(ci)
        s.closures = closures
        s.row_scale = _vec(spec.row_scale) if spec.row_scale is not None else np.zeros(0)
        s.point_only, s.has_angle_chain, s.b_monomial = bool(spec.point_only), bool(spec.has_angle_chain), bool(
            spec.b_monomial)
        s.has_blocks = spec.kd_blocks is not None
        s.kd_blocks = [(_ints(r), _ints(c)) for r, c in (spec.kd_blocks or ())]
        s.s_a, s.s_x_inv = _vec(spec.s_a), _vec(spec.s_x_inv)
        s.friction, s.damping = _vec(spec.friction), _vec(spec.damping)
        s.body_joint_ids = _ints(spec.body_joint_ids)
        self._core = m.Core(s)
        # the kernels: the module's functions themselves (no Python layer in between)
        self.closure = _named(m.closure, ClosureEval)
        self.closure_error_scaled = m.closure_error_scaled
        self.solve_closure = _named(m.solve_closure, ClosureSolve)
        self.least_squares_closure = m.least_squares_closure
        self.analyze = _named(m.analyze, Analysis)
        self.coordinate_weakness = m.coordinate_weakness
        self.closure_drift = m.closure_drift
        self.general_model = m.general_model
        self.simplified_model = m.simplified_model
        self.projector_G = m.projector_G
        self.platform_pinv = m.platform_pinv
        self.eye_n = np.eye(spec.n)
        self._tree_terms, self._wrenches, self._inverse_dynamics = m.tree_terms, m.wrenches, m.inverse_dynamics
        self._fric_bytes = (np.asarray(spec.friction, dtype=float).tobytes(),
                            np.asarray(spec.damping, dtype=float).tobytes())
        self._sync_friction()

    # ------------------------------------------------------------------ friction
    def _sync_friction(self):
        """Re-read the model's joint friction (a user may change model.friction / damping after
        loading, as with the Python kernels, which read it at every call); 1.5 us when unchanged."""
        model = self.model
        fb, db = model.friction.tobytes(), model.damping.tobytes()
        if (fb, db) != self._fric_bytes:
            self._core.set_friction(np.array(model.friction, dtype=float), np.array(model.damping, dtype=float))
            self._fric_bytes = (fb, db)
        return self._fric_bytes

    def tree_terms(self, ws, q, v):
        """ws.gamma = Kdot v, ws.Mt (symmetric), ws.h = rnea(q, v, 0) + friction(v)."""
        self._sync_friction()
        self._tree_terms(ws, q, v)

    def wrenches(self, ws, q, v, a):
        """f, lambda_d, w_b, w_p (eqs. 4, 5) into ws at the state of the last analyze."""
        self._sync_friction()
        self._wrenches(ws, q, v, a)

    def inverse_dynamics(self, ws, q, v, a):
        """tau (6) into ws.tau (and the wrenches); 0, or 1 when A^T mu = w_p is singular."""
        self._sync_friction()
        return self._inverse_dynamics(ws, q, v, a)

    # ------------------------------------------------------------------ objects
    def workspace(self, pin_data=None, K=None, phi=None):
        """A fresh workspace; its buffers (ws.K, ws.phi, ws.q, ...) are views of C++ memory."""
        ws, views = self._core.workspace()
        ws.__dict__.update(views)
        return ws

    def supports(self, feature: str) -> bool:
        """Every feature of the public modules: the elastic and frictional plants included."""
        return True

    def friction_into(self, v, out):
        """out += fs sign(v) + fv v (nv,), the model's joint friction (as the Python kernels)."""
        model = self.model
        out += model.friction * np.sign(v) + model.damping * v
        return out

    def estimator(self, eps, alpha, attenuate, accept_residual, tol, bias_time, band_scale, ws=None):
        self._sync_friction()  # (the controller steps use the friction of the model as it is now)
        ws = self.workspace() if ws is None else ws
        est, views = self._m.make_estimator(ws, float(eps), float(alpha), bool(attenuate), float(accept_residual),
                                            float(tol), float(bias_time), float(band_scale))
        return NativeEstimator(est, views, ws)

    def controller(self, law, kp, kv, eps, alpha, eta, ref, estimator_params, sigma_fn=None, keep_platform=False):
        """``ref`` = (time, q_a, qd_a, qdd_a, xd, xdd) arrays of the reference; ``keep_platform``:
        (24)/(27) + J^{T+}_g w_p (eq. 13), as the Python kernels."""
        if sigma_fn is not None:
            raise NotImplementedError("a custom sigma function is evaluated in Python (python kernels)")
        law = int(law)
        est = self.estimator(eps, alpha, law >= 1, **estimator_params)
        time, q_a, qd_a, qdd_a, xd, xdd = ref
        n = self.n

        def mat(a):
            return np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1, n))

        ctl, views = self._m.make_controller(est._e, law, _vec(kp), _vec(kv), float(eps), float(alpha), _vec(eta),
                                             _vec(time), mat(q_a), mat(qd_a), mat(qdd_a), mat(xd), mat(xdd),
                                             bool(keep_platform))
        return NativeController(ctl, views, est)

    def run_periods(self, ctl, pl, dtc, k0, k1, torque_limit=None, last_is_final=True):
        """Control periods k0 <= k < k1 (t = k dtc) with no Python in between: exact encoder readings
        (q_a = pl.q[idx_qa], qd_a = pl.v[idx_a]), ``ctl.step``, the torques clipped to +-torque_limit
        (n,) (None: no limit), the log row, ``pl.period`` (not after row k1 - 1 with last_is_final,
        the last period of a run). Returns a Periods ``(rows, ctl_status, plant_status, log)``: the rows logged,
        the controller's status code at row ``rows`` where it stopped (0 none, 100 a non-finite
        measurement), the plant's (0, or 1 for a non-finite state after the period of row rows - 1),
        and ``log``, a dict of arrays with ``rows`` rows: q (plant q before the step), q_a, qd_a,
        q_a_d, qd_a_d, tau_c, tau_a, sigma, delta_est, mode_est, est_res, q_est (estimated q),
        lam (the plant's closure forces at logging time, Pinocchio's layout), res (max closure
        residual so far), sat (0/1)."""
        lim = None if torque_limit is None else _vec(torque_limit)
        out = self._m.run_periods(ctl._e, pl._p, float(dtc), int(k0), int(k1), lim, bool(last_is_final))
        pl._pull()
        return Periods._make(out)

    def plant(self, model, cms, cds, *, dt, nsub, coulomb_velocity, passive_friction, pin_radius,
              closure_stiffness, closure_damping, lam_rows, leg_passive):
        """The plant of :class:`parallel_ctc.hotpath.python.plant.PlantKernel` (cds unused: the
        constraint data are rebuilt in C++ from the constraint models' settings)."""
        import pinocchio as pin

        m = self._m
        cin = []
        for cm in cms:
            c = m.ConstraintIn()
            c.six_d = cm.type == pin.ContactType.CONTACT_6D
            c.joint1, c.joint2 = int(cm.joint1_id), int(cm.joint2_id)
            c.placement1, c.placement2 = _se3_matrix(cm.joint1_placement), _se3_matrix(cm.joint2_placement)
            c.local = cm.reference_frame == pin.ReferenceFrame.LOCAL
            bp = cm.m_baumgarte_parameters
            kp, kd = np.atleast_1d(np.asarray(bp.Kp, dtype=float)), np.atleast_1d(np.asarray(bp.Kd, dtype=float))
            if np.ptp(kp) > 0 or np.ptp(kd) > 0:
                raise NotImplementedError("per-row Baumgarte gains")
            c.Kp, c.Kd = float(kp[0]), float(kd[0])
            cin.append(c)
        s = m.PlantSettings()
        s.dt, s.nsub = float(dt), int(nsub)
        s.coulomb_velocity, s.passive_friction, s.pin_radius = float(coulomb_velocity), float(passive_friction), float(
            pin_radius)
        s.closure_stiffness = -1.0 if closure_stiffness is None else float(closure_stiffness)
        s.closure_damping = float(closure_damping)
        s.lam_rows = [(int(sl.start), int(sl.stop - sl.start)) for sl in lam_rows]
        s.leg_passive = [_ints(j) for j in leg_passive]
        archive = model.saveToString()
        pl, views = m.make_plant(self._core, archive.encode() if isinstance(archive, str) else bytes(archive), cin, s)
        return NativePlant(pl, views, model)


def _copy_of(name):
    """A read-only attribute giving a new array: a copy of the C++ buffer's view ``name``."""
    return property(lambda self: self._views[name].copy(), doc=f"{name} (a new array, a copy of the state)")


def _settable(name):
    """An attribute giving a new array, and setting the C++ state from an array of the same size."""

    def fset(self, value):
        self._views[name][:] = np.asarray(value, dtype=float)

    return property(lambda self: self._views[name].copy(), fset, doc=f"{name} (new arrays; settable)")


def _forward(name, writable=False):
    """A scalar attribute of the C++ object."""
    if writable:
        return property(lambda self: getattr(self._e, name), lambda self, x: setattr(self._e, name, x))
    return property(lambda self: getattr(self._e, name))


class NativeEstimator:
    """The C++ platform estimator with the attributes of the Python kernels' Estimator (arrays read
    as new copies of the state; q_track, v_track, t_last and the settings writable)."""

    __slots__ = ("_e", "_views", "ws", "estimate")

    def __init__(self, est, views, ws):
        self._e = est
        self._views = views
        self.ws = ws
        self.estimate = _named(est.estimate, Estimate)  # (q_a, qd_a, xd_des, t=None) -> Estimate

    def reset(self, q0, v0=None):
        self._e.reset(np.asarray(q0, dtype=float), None if v0 is None else np.asarray(v0, dtype=float))

    q, v, bias = _copy_of("q"), _copy_of("v"), _copy_of("bias")
    q_track, v_track = _settable("q_track"), _settable("v_track")
    t_last = _forward("t_last", True)
    residual, observed, assembly_mode = _forward("residual"), _forward("observed"), _forward("assembly_mode")
    flags, delta, beta, rank_loss, conds = (_forward("flags"), _forward("delta"), _forward("beta"),
                                            _forward("rank_loss"), _forward("conds"))
    eps, alpha, attenuate, tol = _forward("eps", True), _forward("alpha", True), _forward("attenuate", True), \
        _forward("tol", True)
    accept_residual, bias_time, band_scale = (_forward("accept_residual", True), _forward("bias_time", True),
                                              _forward("band_scale", True))


class NativeController:
    """The C++ controller step (estimate + law) with the attributes of the Python ControllerKernel."""

    __slots__ = ("_e", "_views", "estimator", "ws", "step", "bad_sigma")

    def __init__(self, ctl, views, est):
        self._e = ctl
        self._views = views
        self.estimator = est
        self.ws = est.ws
        self.step = ctl.step  # (t, q_a, qd_a) -> status
        self.bad_sigma = float("nan")

    def reset(self, q0, v0=None):
        self.estimator.reset(q0, v0)

    def reference_at(self, t):
        return self._e.reference_at(float(t))

    tau, u, e, q_d, qd_d = _copy_of("tau"), _copy_of("u"), _copy_of("e"), _copy_of("q_d"), _copy_of("qd_d")
    sigma, delta, law = _forward("sigma"), _forward("delta"), _forward("law")
    keep_platform = _forward("keep_platform")


class NativePlant:
    """The C++ plant period with the attributes of the Python PlantKernel: ``q``, ``v``, ``lam``
    (new arrays after every period, the same objects between periods), ``t``, ``max_residual``;
    ``q`` / ``v`` set from outside between periods are copied into the C++ state."""

    __slots__ = ("_p", "_views", "model", "q", "v", "lam", "t", "max_residual", "_q", "_v")

    def __init__(self, plant, views, model):
        self._p = plant
        self._views = views
        self.model = model
        self._pull()

    def _pull(self):
        p, w = self._p, self._views
        self.q, self.v, self.lam = w["q"].copy(), w["v"].copy(), w["lam"].copy()
        self.t, self.max_residual = p.t, p.max_residual
        self._q, self._v = self.q, self.v

    def reset(self, q0, v0=None):
        self._p.reset(np.asarray(q0, dtype=float), None if v0 is None else np.asarray(v0, dtype=float))
        self._pull()

    def period(self, tau_applied):
        """One control period with the torques (n,) held; 0, or 1 for a non-finite state."""
        p = self._p
        if self.q is not self._q:
            self._views["q"][:] = np.asarray(self.q, dtype=float)
        if self.v is not self._v:
            self._views["v"][:] = np.asarray(self.v, dtype=float)
        status = p.period(tau_applied)
        self._pull()
        return status
