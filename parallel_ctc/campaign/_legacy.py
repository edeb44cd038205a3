"""Keyword names of the campaign functions kept for one release under their older spelling."""

from __future__ import annotations

import functools
import warnings


def renamed_keyword(old: str, new: str):
    """``fn(..., old=x)`` still accepted as ``fn(..., new=x)``, with a DeprecationWarning naming ``new``."""

    def wrap(fn):
        @functools.wraps(fn)
        def call(*args, **kwargs):
            if old in kwargs:
                if new in kwargs or args:
                    raise TypeError(f"{fn.__name__}() got both '{new}' and its deprecated name '{old}'")
                warnings.warn(f"{fn.__name__}({old}=...) is deprecated: use {fn.__name__}({new}=...)",
                              DeprecationWarning, stacklevel=2)
                kwargs[new] = kwargs.pop(old)
            return fn(*args, **kwargs)

        return call

    return wrap
