"""The hot path as a layer of its own: kernels the public modules call, one backend per robot.

Layering: this package imports numpy, scipy and pinocchio only, nothing from the modules above
it (description, geometry, kinematics, dynamics, control, simulation); they call it. Kernels
signal failures with the codes of :mod:`.codes`; the public layer raises the package's errors.

Backends:

- ``python`` (:mod:`.python`): the reference implementation, always available;
- ``native`` (:mod:`.native`): the same kernels compiled against Pinocchio's C++ API, when its
  extension is built and importable.

:func:`select` gives a robot's kernels for ``backend="auto" | "python" | "native"``: ``auto``
takes the native kernels when they load and cover the robot, else the Python ones, with the
reason in one line (``kernels.reason``).
"""

from __future__ import annotations

from . import codes
from .python import PythonKernels, Workspace
from .spec import RobotSpec, build_spec

__all__ = ["select", "native_status", "BACKENDS", "BackendUnavailable", "PythonKernels", "Workspace",
           "RobotSpec", "build_spec", "codes"]

#: the values of ``backend``
BACKENDS = ("auto", "python", "native")


class BackendUnavailable(RuntimeError):
    """``backend="native"`` was asked for and cannot be given (the message is the one-line reason)."""


_native_loaded = None  # (factory or None, reason), loaded once


def native_status():
    """(factory, reason): the native kernels' factory ``make_kernels(spec)`` and "" when the
    extension loads, else (None, a one-line reason)."""
    global _native_loaded
    if _native_loaded is None:
        try:
            from . import native
        except Exception as exc:  # the package itself missing or broken
            _native_loaded = (None, f"native backend not importable: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
        else:
            try:
                factory, reason = native.load()
            except Exception as exc:
                factory, reason = None, f"native backend failed to load: {type(exc).__name__}: {exc}"
            _native_loaded = (factory, str(reason).splitlines()[0] if reason else "")
    return _native_loaded


def select(robot, backend: str = "auto", spec: RobotSpec | None = None):
    """The kernels of ``robot`` for ``backend`` ("auto", "python" or "native").

    Returns an object with the kernel interface (``.backend`` "python" or "native", ``.reason``
    why auto fell back to Python, "" otherwise). ``native`` raises :class:`BackendUnavailable`
    with the one-line reason when the native kernels cannot serve this robot.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    spec = spec if spec is not None else build_spec(robot)
    reason = ""
    if backend in ("auto", "native") and spec.n_idle:
        reason = (f"native backend does not cover robot '{spec.name}': it keeps {spec.n_idle} idle motion(s) "
                  "(idle: keep); use --backend python (backend='python') or idle: lock")
        if backend == "native":
            raise BackendUnavailable(reason)
    elif backend in ("auto", "native"):
        factory, reason = native_status()
        if factory is not None:
            try:
                return factory(spec)
            except NotImplementedError as exc:
                reason = f"native backend does not cover robot '{spec.name}': {exc}"
            except Exception as exc:  # a broken build must not take the package down
                reason = f"native backend failed for robot '{spec.name}': {type(exc).__name__}: {exc}"
        if backend == "native":
            raise BackendUnavailable(reason or "native backend unavailable")
    kern = PythonKernels(spec)
    kern.reason = reason
    return kern
