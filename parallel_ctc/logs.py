"""Run logs: the file a real robot and a simulated one both write (docs/logs.md).

One row per sample: ``t`` (s, strictly increasing), ``q:<joint>`` for every actuated joint (rad
or m), optionally ``tau:<joint>`` (N m or N) and ``qd:<joint>`` (rad/s or m/s). Two containers,
the same names:

- **CSV**: a header line, then one line of comma-separated numbers per sample. A column name may
  carry its unit in brackets, ``q:q1 [rad]``; without it the SI unit of the joint's type is
  assumed. Lines starting with ``#`` are comments (before or after the header).
- **.npz** (:func:`numpy.savez`): one 1-D array per column under the column's name, and
  optionally ``units``, a JSON object ``{column: unit}``.

:func:`read_log` checks everything a controller or an identification would otherwise trip on
(non-finite samples, time not increasing, missing or unknown columns, units that do not fit the
joint type, columns that do not match the robot) and raises
:class:`~parallel_ctc.errors.LogFormatError` naming the file, the column and the row.
:func:`write_log` writes atomically; :func:`log_from_result` turns a
:class:`~parallel_ctc.simulation.SimulationResult` into a log, so ``simulate --log FILE`` gives the
file a lab's own loop would write.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ._files import write_atomically
from .errors import LogFormatError
from .validation import short_path

__all__ = ["RunLog", "read_log", "write_log", "log_from_result", "KINDS", "UNITS", "MAX_LOG_BYTES"]

#: the per-joint column kinds, in file order
KINDS = ("q", "tau", "qd")
#: kind -> (unit for a revolute joint, unit for a prismatic one)
UNITS = {"q": ("rad", "m"), "tau": ("N m", "N"), "qd": ("rad/s", "m/s")}
_ALIASES = {"Nm": "N m", "N.m": "N m", "N*m": "N m", "N·m": "N m", "s": "s"}
#: largest log file read (bytes): 1 GB, a 24-joint robot at 1 kHz for about 40 min as CSV
MAX_LOG_BYTES = 1 << 30
_COLUMN = re.compile(r"^\s*(t|(q|qd|tau):([^\[\]\s,]+))\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")


@dataclass(frozen=True)
class RunLog:
    """One run's samples. ``t`` (N,) s, strictly increasing; ``joints`` the actuated joints' names
    (the robot's order once matched with :meth:`for_robot`); ``q`` (N, n) rad or m; ``tau`` (N, n)
    N m or N, or None; ``qd`` (N, n) rad/s or m/s, or None; ``units`` column -> unit (every
    column); ``path`` the file read, or None."""

    t: np.ndarray
    joints: tuple
    q: np.ndarray
    tau: np.ndarray | None = None
    qd: np.ndarray | None = None
    units: dict = field(default_factory=dict)
    path: Path | None = None

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def period(self) -> float:
        """Median sampling period (s)."""
        return float(np.median(np.diff(self.t)))

    def columns(self) -> list[str]:
        """The column names in file order: ``t``, then ``q:``, ``tau:``, ``qd:`` per joint."""
        return ["t"] + [f"{k}:{j}" for k in KINDS if getattr(self, k) is not None for j in self.joints]

    def for_robot(self, robot) -> "RunLog":
        """This log checked against ``robot``: exactly one column of each kind present per actuated
        joint (missing and unknown joints named), units those of the joint's type; the joints
        reordered to ``robot.actuated_joints``. Raises LogFormatError."""
        where = _where(self.path)
        want = tuple(robot.actuated_joints)
        unknown = [j for j in self.joints if j not in want]
        if unknown:
            raise LogFormatError(f"{where}: column q:{unknown[0]} names no actuated joint of robot '{robot.name}' "
                                 f"(actuated: {', '.join(want)}); rename the column", path=self.path,
                                 column=f"q:{unknown[0]}")
        missing = [j for j in want if j not in self.joints]
        if missing:
            raise LogFormatError(f"{where}: no column q:{missing[0]} (robot '{robot.name}' actuates "
                                 f"{', '.join(want)}); the log needs one q: column per actuated joint",
                                 path=self.path, column=f"q:{missing[0]}")
        for j, prismatic in zip(want, robot.actuated_is_prismatic):
            for k in KINDS:
                col = f"{k}:{j}"
                if col in self.units and self.units[col] != UNITS[k][int(prismatic)]:
                    kind = "prismatic" if prismatic else "revolute"
                    raise LogFormatError(
                        f"{where}: column {col} is in {self.units[col]}, but '{j}' is a {kind} joint of robot "
                        f"'{robot.name}' ({k} in {UNITS[k][int(prismatic)]}); convert the column", path=self.path,
                        column=col)
        order = [self.joints.index(j) for j in want]
        pick = (lambda a: None if a is None else np.ascontiguousarray(a[:, order]))
        units = {"t": "s"} | {f"{k}:{j}": UNITS[k][int(p)] for k in KINDS if getattr(self, k) is not None
                              for j, p in zip(want, robot.actuated_is_prismatic)}
        return replace(self, joints=want, q=pick(self.q), tau=pick(self.tau), qd=pick(self.qd), units=units)

    def write(self, path) -> Path:
        """Write this log to ``path`` (.csv or .npz), atomically; see :func:`write_log`."""
        return write_log(path, self.t, self.q, joints=self.joints, tau=self.tau, qd=self.qd, units=self.units)


def _where(path) -> str:
    return "log" if path is None else f"log '{short_path(path)}'"


def _unit(raw: str | None) -> str | None:
    if raw is None or raw == "":
        return None
    raw = " ".join(raw.split())
    return _ALIASES.get(raw, raw)


def _parse_header(names: list[str], where: str, path) -> list[tuple[str, str | None, str | None]]:
    """(kind, joint, unit) per column; kind 't' has joint None."""
    cols, seen = [], set()
    for i, raw in enumerate(names):
        m = _COLUMN.match(raw)
        if not m:
            raise LogFormatError(f"{where}: column {i + 1} '{raw.strip()[:60]}' is not a log column (t, q:<joint>, "
                                 "tau:<joint>, qd:<joint>, each optionally followed by [unit]); see docs/logs.md",
                                 path=path, column=raw.strip()[:60])
        name = m.group(1)
        if name in seen:
            raise LogFormatError(f"{where}: column '{name}' appears twice; keep one", path=path, column=name)
        seen.add(name)
        cols.append(("t", None, _unit(m.group(4))) if name == "t" else (m.group(2), m.group(3), _unit(m.group(4))))
    return cols


def _check_units(cols, where, path) -> dict:
    """Every unit known for its kind, consistent across one joint's columns; SI filled in."""
    units, prismatic = {}, {}
    for kind, joint, unit in cols:
        name = "t" if kind == "t" else f"{kind}:{joint}"
        if kind == "t":
            if unit not in (None, "s"):
                raise LogFormatError(f"{where}: column t is in '{unit}'; time must be in s (convert it)",
                                     path=path, column="t")
            units["t"] = "s"
            continue
        if unit is None:
            continue
        if unit not in UNITS[kind]:
            raise LogFormatError(f"{where}: column {name} is in '{unit}'; {kind} columns are in "
                                 f"{' or '.join(UNITS[kind])} (revolute or prismatic joint); convert the column",
                                 path=path, column=name)
        p = UNITS[kind].index(unit)
        if prismatic.setdefault(joint, p) != p:
            raise LogFormatError(f"{where}: the columns of joint '{joint}' mix revolute and prismatic units "
                                 f"({name} in {unit}); one joint has one type", path=path, column=name)
        units[name] = unit
    for kind, joint, _ in cols:
        if kind != "t" and f"{kind}:{joint}" not in units:
            units[f"{kind}:{joint}"] = UNITS[kind][prismatic.get(joint, 0)]
    return units


def _read_csv(path: Path, where: str):
    names, rows, lineno = None, [], 0
    with open(path, "r", encoding="utf-8", newline="") as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            cells = s.split(",")
            if names is None:
                names = cells
                continue
            if len(cells) != len(names):
                raise LogFormatError(f"{where}: line {lineno} has {len(cells)} values for {len(names)} columns",
                                     path=path, row=lineno)
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                bad = next(i for i, c in enumerate(cells) if not _is_float(c))
                raise LogFormatError(f"{where}: line {lineno}, column '{names[bad].strip()}': "
                                     f"'{cells[bad].strip()[:40]}' is not a number", path=path, row=lineno,
                                     column=names[bad].strip()) from None
    if names is None:
        raise LogFormatError(f"{where} is empty: expected a header line (t,q:<joint>,...) and samples", path=path)
    data = np.array(rows, dtype=float).reshape(len(rows), len(names))
    return names, data, "line"


def _is_float(c: str) -> bool:
    try:
        float(c)
        return True
    except ValueError:
        return False


def _read_npz(path: Path, where: str):
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise LogFormatError(f"{where} is not a readable .npz archive ({' '.join(str(exc).split())[:120]})",
                             path=path) from None
    units = {}
    if "units" in arrays:
        try:
            units = json.loads(str(arrays.pop("units")))
        except json.JSONDecodeError:
            raise LogFormatError(f"{where}: 'units' is not a JSON object {{column: unit}}", path=path) from None
        if not isinstance(units, dict) or not all(isinstance(v, str) for v in units.values()):
            raise LogFormatError(f"{where}: 'units' is not a JSON object {{column: unit}}", path=path)
    names = list(arrays)
    lengths = set()
    for k, a in arrays.items():
        if a.ndim != 1 or a.dtype.kind not in "fiu":
            raise LogFormatError(f"{where}: array '{k}' is not a 1-D numeric array (shape {a.shape}, {a.dtype})",
                                 path=path, column=k)
        lengths.add(a.shape[0])
    if len(lengths) > 1:
        raise LogFormatError(f"{where}: the arrays have different lengths ({sorted(lengths)}); one per sample",
                             path=path)
    for k, u in units.items():
        if k not in arrays:
            raise LogFormatError(f"{where}: 'units' names column '{k}', which the archive lacks", path=path, column=k)
    names_u = [f"{k} [{units[k]}]" if k in units else k for k in names]
    data = np.column_stack([arrays[k].astype(float) for k in names]) if names else np.zeros((0, 0))
    return names_u, data, "sample"


def read_log(path, robot=None, require=("q",)) -> RunLog:
    """Read a run log (.csv or .npz, see the module docstring), check it and return a :class:`RunLog`.

    With ``robot``, the columns must be those of its actuated joints and are put in its order
    (:meth:`RunLog.for_robot`). ``require``: the kinds that must be present (``"q"`` always;
    add ``"tau"`` for identification). Refused (LogFormatError): a missing file, a size over
    ``MAX_LOG_BYTES``, a bad header, unknown or repeated columns, a kind that does not cover the
    same joints as ``q``, fewer than 2 samples, a non-finite sample, a time that does not
    increase strictly (repeated or going back), units that do not fit the kind or the joint.
    """
    p = Path(path)
    where = _where(p)
    if p.suffix.lower() not in (".csv", ".npz"):
        raise LogFormatError(f"{where}: unknown log format '{p.suffix}'; a log is a .csv or .npz file", path=p)
    if not p.is_file():
        raise LogFormatError(f"{where} does not exist or is not a regular file", path=p)
    if os.path.getsize(p) > MAX_LOG_BYTES:
        raise LogFormatError(f"{where} is {os.path.getsize(p) / 2**20:.0f} MiB, over the {MAX_LOG_BYTES >> 20} MiB "
                             "a log may be; split the run", path=p)
    names, data, unit_of_row = (_read_csv if p.suffix.lower() == ".csv" else _read_npz)(p, where)
    cols = _parse_header(names, where, p)
    units = _check_units(cols, where, p)
    if not any(k == "t" for k, _, _ in cols):
        raise LogFormatError(f"{where}: no column t (time in s); the first column of a log is t", path=p, column="t")
    joints = [j for k, j, _ in cols if k == "q"]
    if not joints:
        raise LogFormatError(f"{where}: no q:<joint> column; a log has one per actuated joint", path=p, column="q")
    for kind in KINDS:
        js = [j for k, j, _ in cols if k == kind]
        if js and set(js) != set(joints):
            odd = sorted(set(js) ^ set(joints))[0]
            raise LogFormatError(f"{where}: the {kind}: columns do not cover the same joints as the q: columns "
                                 f"(joint '{odd}'); give one {kind}: column per q: column", path=p,
                                 column=f"{kind}:{odd}")
    for kind in require:
        if not any(k == kind for k, _, _ in cols):
            raise LogFormatError(f"{where}: no {kind}: columns; this use needs {kind}:<joint> for every joint",
                                 path=p, column=kind)
    n_rows = data.shape[0]
    if n_rows < 2:
        raise LogFormatError(f"{where} has {n_rows} sample(s); a log needs at least 2", path=p)
    first_row = _first_data_line(p) if unit_of_row == "line" else 0
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        r, c = bad[0]
        raise LogFormatError(f"{where}: {unit_of_row} {_row(first_row, r, unit_of_row)}, column '{_name(cols[c])}' "
                             f"is {data[r, c]}; every sample must be finite", path=p, row=int(r),
                             column=_name(cols[c]))
    ti = next(i for i, (k, _, _) in enumerate(cols) if k == "t")
    t = data[:, ti]
    back = np.flatnonzero(np.diff(t) <= 0.0)
    if back.size:
        r = int(back[0]) + 1
        what = "repeats" if t[r] == t[r - 1] else "goes back from"
        raise LogFormatError(f"{where}: {unit_of_row} {_row(first_row, r, unit_of_row)}: time {t[r]:.9g} s {what} "
                             f"{t[r - 1]:.9g} s; time must increase strictly", path=p, row=r, column="t")
    present = {k for k, _, _ in cols}
    arrays = {k: (np.column_stack([data[:, _index(cols, k, j)] for j in joints]) if k in present else None)
              for k in KINDS}
    log = RunLog(t=t.copy(), joints=tuple(joints), q=arrays["q"], tau=arrays["tau"], qd=arrays["qd"],
                 units=units, path=p)
    return log if robot is None else log.for_robot(robot)


def _index(cols, kind, joint) -> int:
    return next(i for i, (k, j, _) in enumerate(cols) if k == kind and j == joint)


def _name(col) -> str:
    return "t" if col[0] == "t" else f"{col[0]}:{col[1]}"


def _row(first_line: int, r: int, unit_of_row: str) -> int:
    """The file line (CSV) or sample index (npz) of data row ``r``."""
    return first_line + r if unit_of_row == "line" else r


def _first_data_line(p: Path) -> int:
    """Line number of the first sample of a CSV (comments skipped); data rows are assumed contiguous
    (a comment between samples shifts the line named by one: the sample index is exact)."""
    seen_header = False
    with open(p, "r", encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            if seen_header:
                return lineno
            seen_header = True
    return 0


def write_log(path, t, q, *, joints, tau=None, qd=None, units=None, robot=None) -> Path:
    """Write a run log to ``path`` (.csv or .npz by suffix), atomically (all or nothing).

    ``t`` (N,) s; ``q``, ``tau``, ``qd`` (N, n); ``joints`` n names. ``units``: column -> unit
    (defaults: those of ``robot``'s joint types when given, else the revolute ones). The data is
    checked as :func:`read_log` would check it (finite, time strictly increasing), so a written
    log always reads back. CSV numbers are written with 17 significant digits (exact round trip).
    """
    p = Path(path)
    if p.suffix.lower() not in (".csv", ".npz"):
        raise LogFormatError(f"log '{short_path(p)}': a log is written as .csv or .npz, not '{p.suffix}'", path=p)
    joints = tuple(joints)
    t = np.asarray(t, dtype=float).reshape(-1)
    blocks = {"q": q, "tau": tau, "qd": qd}
    prismatic = (list(robot.actuated_is_prismatic) if robot is not None else [False] * len(joints))
    units = dict(units or {})
    cols, arrays = ["t"], [t]
    for kind in KINDS:
        a = blocks[kind]
        if a is None:
            continue
        a = np.asarray(a, dtype=float)
        if a.shape != (t.shape[0], len(joints)):
            raise LogFormatError(f"log '{short_path(p)}': {kind} has shape {a.shape}, expected "
                                 f"({t.shape[0]}, {len(joints)}) (samples, joints)", path=p, column=kind)
        for i, j in enumerate(joints):
            name = f"{kind}:{j}"
            units.setdefault(name, UNITS[kind][int(prismatic[i])])
            cols.append(name)
            arrays.append(a[:, i])
    units["t"] = "s"
    data = np.column_stack(arrays)
    if not np.isfinite(data).all() or t.shape[0] < 2 or (np.diff(t) <= 0).any():
        raise LogFormatError(f"log '{short_path(p)}': the samples are not finite, fewer than 2, or their times do not "
                             "increase strictly; nothing written", path=p)

    def write(tmp):
        if p.suffix.lower() == ".npz":
            with open(tmp, "wb") as f:
                np.savez(f, **{c: data[:, i] for i, c in enumerate(cols)}, units=np.array(json.dumps(units)))
        else:
            header = ",".join(f"{c} [{units[c]}]" for c in cols)
            np.savetxt(tmp, data, delimiter=",", fmt="%.17g", header=header, comments="")

    return write_atomically(p, write, "log file")


def log_from_result(robot, result) -> RunLog:
    """A simulated run as a log: ``t`` the control instants, ``q`` the measured actuated positions,
    ``qd`` their velocities, ``tau`` the torques applied (after saturation), in the robot's joint
    order and units (the file a real robot's loop writes; the plant's true platform is not in it)."""
    n = len(result.time)
    if n and result.q_a.shape != (n, robot.n):
        raise LogFormatError(f"the result's q_a has shape {result.q_a.shape}, not ({n}, {robot.n}): it is not a "
                             f"run of robot '{robot.name}'")
    units = {"t": "s"} | {f"{k}:{j}": UNITS[k][int(p)] for k in KINDS
                          for j, p in zip(robot.actuated_joints, robot.actuated_is_prismatic)}
    return RunLog(t=np.asarray(result.time, float).copy(), joints=tuple(robot.actuated_joints),
                  q=np.asarray(result.q_a, float).copy(), tau=np.asarray(result.tau_applied, float).copy(),
                  qd=np.asarray(result.qd_a, float).copy(), units=units)
