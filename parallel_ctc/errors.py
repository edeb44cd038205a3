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
    "MissingDependencyError",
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


class MissingDependencyError(ParallelCtcError, ImportError):
    """An optional dependency is missing; the message gives the exact ``pip install``."""
