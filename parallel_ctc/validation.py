"""Small checking helpers shared by the configs, the planners and the command line.

Every helper takes the *name* of the parameter first, so that the message of the
:class:`~parallel_ctc.errors.InvalidInputError` it raises names the parameter, shows
the bad value in a bounded form (:func:`bounded_repr`, never an unbounded string)
and says what is expected. They return the converted value (``float``, ``int`` or a
``numpy`` array) so a caller can write ``eps = check_positive("eps", eps)``.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Iterable, Sequence

import numpy as np

from .errors import InvalidInputError

__all__ = [
    "bounded_repr",
    "short_path",
    "check_number",
    "check_positive",
    "check_nonnegative",
    "check_in_range",
    "check_int",
    "check_bool",
    "check_choice",
    "check_vector",
    "check_configuration",
]

#: longest text of a bad value quoted in a message (characters)
REPR_LIMIT = 60


def bounded_repr(value: Any, limit: int = REPR_LIMIT) -> str:
    """``repr(value)`` cut to at most ``limit`` characters (``...`` and the full length appended).

    Arrays and long sequences are summarised by type and shape before any text is
    built, so a huge value never costs memory or time here.
    """
    try:
        if isinstance(value, np.ndarray) and value.size > 16:
            return f"<array shape {value.shape} dtype {value.dtype}>"
        if isinstance(value, (list, tuple)) and len(value) > 16:
            return f"<{type(value).__name__} of {len(value)} items>"
        if isinstance(value, (str, bytes)) and len(value) > 4 * limit:
            value = value[: 2 * limit]
            text = repr(value)
            return text[:limit] + "...(truncated)"
        text = repr(value)
    except Exception:  # pragma: no cover - exotic __repr__
        return f"<{type(value).__name__}>"
    if len(text) > limit:
        return text[:limit] + f"...({len(text)} chars)"
    return text


def short_path(path, limit: int = 120) -> str:
    """A path as text, cut to ``limit`` characters (its end kept: the file name matters most)."""
    text = str(path)
    return text if len(text) <= limit else "..." + text[-(limit - 3):]


def _fail(name: str, value: Any, expected: str, fix: str = "") -> InvalidInputError:
    msg = f"{name} = {bounded_repr(value)}: expected {expected}"
    if fix:
        msg += f"; {fix}"
    return InvalidInputError(msg)


def check_number(name: str, value: Any, *, fix: str = "") -> float:
    """A real, finite number (``bool`` and strings refused); returns it as ``float``."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "fiu":
            value = value.item()
        else:
            raise _fail(name, value, "a real number", fix)
    try:
        f = float(value)
    except (OverflowError, ValueError, TypeError):
        raise _fail(name, value, "a finite real number", fix) from None
    if not math.isfinite(f):
        raise _fail(name, value, "a finite real number", fix)
    return f


def check_positive(name: str, value: Any, *, fix: str = "") -> float:
    """A finite number > 0."""
    f = check_number(name, value, fix=fix)
    if not f > 0.0:
        raise _fail(name, value, "a number > 0", fix)
    return f


def check_nonnegative(name: str, value: Any, *, fix: str = "") -> float:
    """A finite number >= 0."""
    f = check_number(name, value, fix=fix)
    if f < 0.0:
        raise _fail(name, value, "a number >= 0", fix)
    return f


def check_in_range(name: str, value: Any, lo: float | None = None, hi: float | None = None, *,
                   lo_open: bool = False, hi_open: bool = False, fix: str = "") -> float:
    """A finite number in ``[lo, hi]`` (``(lo`` / ``hi)`` when ``lo_open`` / ``hi_open``; ``None`` = unbounded)."""
    f = check_number(name, value, fix=fix)
    bad = (lo is not None and (f <= lo if lo_open else f < lo)) or (hi is not None and (f >= hi if hi_open else f > hi))
    if bad:
        left = "(-inf" if lo is None else ("(" if lo_open else "[") + f"{lo:g}"
        right = "inf)" if hi is None else f"{hi:g}" + (")" if hi_open else "]")
        raise _fail(name, value, f"a number in {left}, {right}", fix)
    return f


def check_int(name: str, value: Any, lo: int | None = None, hi: int | None = None, *, fix: str = "") -> int:
    """An integer (``bool`` refused; a float with an integral value accepted) in ``[lo, hi]``."""
    if isinstance(value, bool):
        raise _fail(name, value, "an integer", fix)
    if isinstance(value, (numbers.Integral, np.integer)):
        i = int(value)
    elif isinstance(value, (float, np.floating)) and math.isfinite(float(value)) and float(value).is_integer():
        i = int(value)
    else:
        raise _fail(name, value, "an integer", fix)
    if (lo is not None and i < lo) or (hi is not None and i > hi):
        rng = f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"
        raise _fail(name, value, f"an integer in {rng}", fix)
    return i


def check_bool(name: str, value: Any, *, fix: str = "") -> bool:
    """``True`` or ``False`` (numpy booleans accepted, numbers and strings refused)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise _fail(name, value, "true or false", fix)


def check_choice(name: str, value: Any, choices: Iterable[Any], *, fix: str = "") -> Any:
    """``value`` if it is one of ``choices``, else an error listing them."""
    choices = list(choices)
    try:
        ok = value in choices
    except TypeError:
        ok = False
    if not ok:
        raise _fail(name, value, "one of " + ", ".join(repr(c) for c in choices), fix)
    return value


def check_vector(name: str, value: Any, n: int | Sequence[int] | None = None, *, finite: bool = True,
                 fix: str = "") -> np.ndarray:
    """A 1-D float array of length ``n`` (or one of the lengths in ``n``; any length when ``None``).

    Returns a fresh ``float64`` copy (the caller's array is never mutated); refuses
    strings, ragged or nested input, non-numeric entries and, when ``finite``, NaN/inf.
    """
    if isinstance(value, (str, bytes)):
        raise _fail(name, value, "a vector of numbers", fix)
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise _fail(name, value, "a vector of numbers", fix) from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise _fail(name, value, f"a 1-D vector (got shape {arr.shape})", fix)
    if n is not None:
        sizes = [n] if isinstance(n, (int, np.integer)) else list(n)
        if arr.shape[0] not in sizes:
            want = " or ".join(str(s) for s in sizes)
            raise _fail(name, value, f"{want} values (got {arr.shape[0]})", fix)
    if finite and not np.all(np.isfinite(arr)):
        raise _fail(name, value, "finite values (NaN or inf found)", fix)
    return arr


# ------------------------------------------------------------------------------ configurations
#: largest |entry| of a configuration or velocity accepted (m, rad, m/s, rad/s): beyond it Pinocchio's
#: products overflow to inf/NaN and a linear-algebra error would follow
MAX_ENTRY = 1e12


def check_configuration(robot, q, name: str = "q", size: int | None = None) -> np.ndarray:
    """``q`` as a float array of ``size`` (default ``robot.model.nq``) finite entries, each of
    magnitude below :data:`MAX_ENTRY`; else :class:`InvalidInputError` naming ``name``.

    Fast path (a float64 vector of the right size) costs about a microsecond, so it can
    guard the public kinematics entry points. The caller's array is returned as is
    (never copied or mutated) when it passes.
    """
    n = robot.model.nq if size is None else size
    what = "nq" if size is None else "size"
    if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (n,):
        arr = q
    else:
        arr = check_vector(name, q, None, finite=False)
        if arr.shape != (n,):
            raise InvalidInputError(f"{name} must have {what}={n} entries, got shape {arr.shape}")
    if not all(-MAX_ENTRY < v < MAX_ENTRY for v in arr.tolist()):  # NaN fails both comparisons
        raise InvalidInputError(f"{name} = {bounded_repr(arr.tolist())}: expected finite values below "
                                f"{MAX_ENTRY:g} in magnitude (NaN, inf or a huge entry found)")
    return arr
