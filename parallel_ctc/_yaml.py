"""The one strict YAML reader of the package (private): robot descriptions and trajectory files.

``yaml.safe_load`` never executes code, but it accepts duplicate mapping keys (the last
one silently wins: a swapped actuator order goes unnoticed), anchors and aliases (a 1 KB
"billion laughs" file expands to gigabytes), and any bytes that happen to decode. This
reader refuses all three and reports one short message naming the file and the line.
Every value it quotes is bounded (``validation.bounded_repr``). It also reads ``1e4`` and
``3e-2`` as numbers, as YAML 1.2 does (PyYAML implements YAML 1.1, where they are strings).

The exception class is a parameter: :func:`read_yaml` raises
:class:`~parallel_ctc.errors.DescriptionError` for a closure file (the default) and
:func:`load_yaml_file` passes
:class:`~parallel_ctc.errors.InvalidInputError` for a trajectory file.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .errors import DescriptionError
from .errors import InvalidInputError
from .validation import bounded_repr, check_vector, short_path

__all__ = ["MAX_BYTES", "YAML12_FLOAT", "add_yaml12_floats", "read_yaml", "load_yaml_file", "short"]

short = bounded_repr

#: largest description file accepted (bytes); real closure files are a few KB
MAX_BYTES = 1 << 20

#: a float in scientific notation without a dot (``1e4``, ``-3e-2``), a number in YAML 1.2
YAML12_FLOAT = r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"


def add_yaml12_floats(loader_cls) -> None:
    """Make ``loader_cls`` (a PyYAML loader class) read ``1e4`` and ``3e-2`` as floats.

    PyYAML implements YAML 1.1, whose float pattern needs a dot, so ``t: 1e4`` was the
    string ``'1e4'``; YAML 1.2 and every reader of the file mean a number.
    """
    loader_cls.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(YAML12_FLOAT), list("-+0123456789."))


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys, anchors and aliases.

    ``_pctc_label`` (the file as named in messages), ``_pctc_what`` (what the file is, e.g.
    "robot description") and ``_pctc_error`` (the exception class) are set per file.
    """

    _pctc_label = "file"
    _pctc_what = "file"
    _pctc_error: type[Exception] = DescriptionError

    def compose_node(self, parent, index):  # noqa: D401 - PyYAML hook
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            raise self._pctc_error(
                f"{self._pctc_label}: line {event.start_mark.line + 1}: YAML aliases (*{str(event.anchor)[:40]}) and "
                f"anchors are not accepted in a {self._pctc_what}; write the value out in full"
            )
        anchor = getattr(event, "anchor", None)
        if anchor is not None:
            raise self._pctc_error(
                f"{self._pctc_label}: line {event.start_mark.line + 1}: YAML anchors (&{str(anchor)[:40]}) and "
                f"aliases are not accepted in a {self._pctc_what}; write the value out in full"
            )
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                try:
                    hash(key)
                except TypeError:
                    raise self._pctc_error(
                        f"{self._pctc_label}: line {line}: a mapping key must be a plain value, got {short(key, 40)}"
                    ) from None
                if key in seen:
                    raise self._pctc_error(
                        f"{self._pctc_label}: line {line}: duplicate key {short(key, 40)} "
                        f"(first given on line {seen[key]}); keep only one of them"
                    )
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


add_yaml12_floats(_StrictLoader)  # eps: 3e-2 is a number, as in YAML 1.2, not the string '3e-2'


def read_yaml(path: Path, *, label: str | None = None, what: str = "closure file",
              error: type[Exception] = DescriptionError, max_bytes: int = MAX_BYTES,
              doc: str | None = "docs/robot-format.md") -> Any:
    """Parse the YAML file ``path`` strictly; every problem is an ``error`` naming the file.

    ``label`` is how messages name the file (default: its name); ``what`` what it is
    ("closure file", "trajectory file"); ``doc`` the page that documents its syntax (or None).
    Refused: a missing path or a folder, files over ``max_bytes`` bytes, bytes that are not
    UTF-8 text (or hold NUL bytes, i.e. binary files), malformed YAML (including tags
    that would build Python objects), duplicate mapping keys, anchors and aliases, and
    nesting deeper than Python's recursion limit.
    """
    path = Path(path)
    label = path.name if label is None else label
    try:
        if not path.exists():
            raise error(f"{label}: the file does not exist; give the path of an existing {what}")
        if not path.is_file():
            raise error(f"{label}: the path is not a regular file (a folder?); give the path of a {what}")
        size = path.stat().st_size
        if size > max_bytes:
            raise error(
                f"{label}: {size} bytes is too large for a {what} (more than the {max_bytes} bytes accepted); "
                f"a {what} is a few KB of YAML, not a data file"
            )
        blob = path.read_bytes()
    except OSError as exc:
        raise error(f"{label}: cannot read the file ({exc.strerror or type(exc).__name__})") from None
    if b"\x00" in blob:
        raise error(f"{label}: this is a binary file (NUL bytes); a {what} is UTF-8 YAML text")
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{label}: the file is not UTF-8 text (byte 0x{blob[exc.start]:02x} at offset {exc.start}); "
            "save the file as UTF-8"
        ) from None
    loader = _StrictLoader(text)
    loader._pctc_label, loader._pctc_what, loader._pctc_error = label, what, error
    try:
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        parts = []
        for part, mark in ((getattr(exc, "context", None), getattr(exc, "context_mark", None)),
                           (getattr(exc, "problem", None), getattr(exc, "problem_mark", None))):
            if part:
                at = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
                part = str(part)
                parts.append((part if len(part) <= 120 else part[:117] + "...") + at)
        detail = "; ".join(parts) or type(exc).__name__
        see = f" (see {doc})" if doc else ""
        raise error(f"{label}: malformed YAML: {detail}; fix the syntax{see}") from None
    except RecursionError:
        raise error(f"{label}: YAML nested too deeply; a {what} is a few levels deep") from None
    finally:
        loader.dispose()


# ------------------------------------------------------------------------------ strict YAML files
#: largest YAML file read by :func:`load_yaml_file` (bytes); trajectory and closure files are a few KB
MAX_YAML_BYTES = 1_000_000

#: the page documenting each kind of file read by :func:`load_yaml_file` (quoted on a syntax error)
YAML_DOCS = {"trajectory file": "docs/trajectory-format.md"}


def load_yaml_file(path, what: str = "file", *, max_bytes: int = MAX_YAML_BYTES):
    """Read a small YAML file strictly with the package's one strict reader
    (:func:`read_yaml`): at most ``max_bytes``, UTF-8 text (no NUL
    bytes), safe constructors only, ``1e4`` a number (YAML 1.2), no duplicate mapping keys
    and no anchors/aliases (which is what makes a 1 KB "alias bomb" expand to gigabytes).

    Raises :class:`~parallel_ctc.errors.InvalidInputError` naming ``what`` and the path
    for every problem (missing file, a folder, too large, not UTF-8, malformed YAML).
    """
    p = Path(path)
    return read_yaml(p, label=f"{what} '{short_path(p)}'", what=what, error=InvalidInputError,
                     max_bytes=max_bytes, doc=YAML_DOCS.get(what))


def yaml_vector(name: str, value: Any, n: int | None = None, *, fix: str = ""):
    """:func:`~parallel_ctc.validation.check_vector` for a list read from a file: every entry must be
    a YAML number. A boolean (``true``, which numpy reads as 1.0) or a quoted string (``'0.5'``)
    is an InvalidInputError naming the entry, never converted."""
    items = value if isinstance(value, list) else [value]
    for i, v in enumerate(items):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InvalidInputError(f"{name}: entry #{i + 1} is {bounded_repr(v)}, not a number: expected a vector of "
                                    "numbers (YAML booleans and quoted strings are not numbers)"
                                    + (f"; {fix}" if fix else ""))
    return check_vector(name, value, n, fix=fix)
