"""One exception hierarchy for the whole package.

Every error raised on purpose by :mod:`parallel_ctc` derives from
:class:`ParallelCtcError`; where a builtin exception has the same meaning the
class also inherits it (``except ValueError`` keeps working), in the manner of
python-control. Messages say what is wrong, show the offending value and the
valid choices, and say how to fix it.
"""

from __future__ import annotations

__all__ = [
    "ParallelCtcError",
    "DescriptionError",
    "RobotNotFoundError",
    "UnknownNameError",
    "MobilityError",
    "ClosureError",
    "ConvergenceError",
    "SingularityError",
    "InvalidInputError",
    "PlanningError",
    "LogFormatError",
    "MissingDependencyError",
    "ClusterLostError",
]


class ParallelCtcError(Exception):
    """Root of every exception raised by parallel_ctc."""


class DescriptionError(ParallelCtcError, ValueError):
    """A robot description (URDF + closure YAML) is malformed or inconsistent."""


class RobotNotFoundError(DescriptionError, FileNotFoundError):
    """A robot name or path does not designate a description on disk."""


class UnknownNameError(DescriptionError, KeyError):
    """A joint or frame name does not exist in the model.

    ``KeyError`` would repr-quote the message; ``__str__`` is overridden so the
    message reads as written.
    """

    def __str__(self) -> str:  # pragma: no cover - trivial
        return str(self.args[0]) if self.args else ""


class MobilityError(DescriptionError):
    """The closure Jacobian's rank does not match the number of actuators."""


class ClosureError(ParallelCtcError, RuntimeError):
    """A configuration cannot be closed (no solution of the loop-closure equations)."""


class ConvergenceError(ClosureError):
    """An iterative solve did not converge; ``residual`` holds the norm reached."""

    def __init__(self, message: str, residual: float = float("nan"), iterations: int = 0):
        super().__init__(message)
        self.residual = residual
        self.iterations = iterations


class SingularityError(ParallelCtcError, ArithmeticError):
    """A quantity was requested where it is undefined (e.g. J_inv^-1 at a Type-2 singularity)."""


class InvalidInputError(ParallelCtcError, ValueError):
    """An argument has the wrong shape, is not finite, or is outside its domain."""


class PlanningError(InvalidInputError):
    """The waypoints cannot be met as asked, or the planned motion violates a limit.

    Raised by :func:`parallel_ctc.planning.plan_crossing` after it has checked its own
    output. ``limit`` names what is violated (e.g. ``"actuator"``, ``"joint velocity"``,
    ``"corridor"``, ``"crossings"``, ``"criterion"``, ``"feasibility"``), ``value`` and
    ``bound`` are the planned figure and the limit (SI units, None where not a number),
    ``time`` the instant (s) where it is worst. A subclass of InvalidInputError: the
    waypoints are the input at fault.
    """

    def __init__(self, message: str, *, limit: str = "", value=None, bound=None, time=None):
        super().__init__(message)
        self.limit = limit
        self.value = value
        self.bound = bound
        self.time = time


class LogFormatError(InvalidInputError):
    """A run log (:mod:`parallel_ctc.logs`: CSV or .npz) is malformed or does not match the robot.

    ``path`` names the file, ``column`` and ``row`` the place (None where not one column or row).
    """

    def __init__(self, message: str, *, path=None, column=None, row=None):
        super().__init__(message)
        self.path = path
        self.column = column
        self.row = row


class MissingDependencyError(ParallelCtcError, ImportError):
    """An optional dependency is missing; the message gives the exact ``pip install``."""


class ClusterLostError(ParallelCtcError, RuntimeError):
    """The cluster died mid-campaign (the scheduler lost, the client could not reconnect).
    ``results``: ``{task index: result}`` of the tasks finished before, ``total``: tasks submitted."""

    def __init__(self, message, results=None, total=0):
        super().__init__(message)
        self.results = dict(results or {})
        self.total = int(total)
