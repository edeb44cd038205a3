"""Loop closures of a description: their entries validated, their rows, the :class:`Closure` objects.

A closure ties a frame of a leg to a frame of the platform (``point``: the origins coincide;
``frame``: the frames coincide). Gepetto's format and MJCF cannot say which rows a planar loop
keeps: rows that vanish identically are found by sampling (:func:`_identically_zero_rows`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pinocchio as pin

from ..errors import DescriptionError
from ..hotpath.python.closure import ClosureProbe
from ..hotpath.spec import ClosureSpec
from ..validation import bounded_repr
from .model import FRAME_ROWS, POINT_ROWS, Closure
from .schema import _as_list, _text


def _closure_specs(model, closures_raw: list, ypath: Path, need_frame) -> list[dict]:
    """The validated closure entries ``{name, frame1, frame2, kind, rows}`` (rows as indices, sorted);
    ``need_frame(name)`` returns a frame name of the tree or raises UnknownNameError."""
    specs = []
    seen = set()
    for k, c in enumerate(closures_raw):
        if not isinstance(c, dict):
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} must be a mapping with 'frames' and 'kind'")
        frames = _as_list(c.get("frames", []), f"closures[{k}].frames", ypath)
        if len(frames) != 2:
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} needs exactly two frames, got {bounded_repr(frames)}")
        f1, f2 = (need_frame(_text(f, f"closures[{k}].frames", ypath)) for f in frames)
        if f1 == f2:
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} ties frame '{f1}' to itself")
        kind = c.get("kind", "point")
        if kind not in ("point", "frame"):
            raise DescriptionError(
                f"{ypath.name}: closure #{k + 1} kind {bounded_repr(kind)} is not one of point, frame "
                "(point: a cut revolute/spherical joint; frame: a weld)"
            )
        names = POINT_ROWS if kind == "point" else FRAME_ROWS
        rows_raw = c.get("rows", list(names))
        rows = []
        for r in _as_list(rows_raw, f"closures[{k}].rows", ypath):
            if r not in names:
                raise DescriptionError(
                    f"{ypath.name}: closure #{k + 1} row {bounded_repr(r)} is not valid for a {kind} closure; "
                    f"valid rows: {list(names)}"
                )
            rows.append(names.index(r))
        if len(set(rows)) != len(rows):
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} lists a row twice: {bounded_repr(rows_raw)}")
        if c.get("_auto_rows"):
            zero = _identically_zero_rows(model, f1, f2, kind)
            rows = [r for r in rows if r not in zero]
        key = frozenset((f1, f2))
        if key in seen:
            raise DescriptionError(
                f"{ypath.name}: duplicate closure between '{f1}' and '{f2}'; remove one of them"
            )
        seen.add(key)
        name = c.get("name", f"C{k + 1}")
        specs.append({"name": _text(name, f"closures[{k}].name", ypath), "frame1": f1, "frame2": f2,
                      "kind": kind, "rows": tuple(sorted(rows))})
    return specs


def _make_closures(model, specs: list[dict], platform_joints: Sequence[str]) -> list[Closure]:
    """The :class:`Closure` of each spec in ``model`` (frame ids, and the leg joints moving frame1)."""
    plat_ids = {model.getJointId(j) for j in platform_joints}
    out = []
    for c in specs:
        fid1, fid2 = model.getFrameId(c["frame1"]), model.getFrameId(c["frame2"])
        j1 = model.frames[fid1].parentJoint
        legv = []
        for i in model.supports[j1]:
            if i != 0 and i not in plat_ids:
                jm = model.joints[i]
                legv.extend(range(jm.idx_v, jm.idx_v + jm.nv))
        out.append(Closure(c["name"], c["frame1"], c["frame2"], c["kind"], c["rows"], fid1, fid2, tuple(legv)))
    return out


#: a residual row (m or rad) and its Jacobian row below this at every sampled configuration
#: vanish identically (log3 of a rotation about a turned axis leaves ~1e-11 in the others)
ZERO_ROW_TOL = 1e-9


def _identically_zero_rows(model, f1: str, f2: str, kind: str, n_samples: int = 4) -> set[int]:
    """Rows of a closure residual that vanish at every configuration (sampled).

    A row is dropped when its residual and its Jacobian row are zero (below
    :data:`ZERO_ROW_TOL`) at ``n_samples`` random configurations: the out-of-plane rows of a planar loop
    written as a 3d/6d closure in Gepetto's format. The rows are those the robot will
    use, computed by :func:`parallel_ctc.geometry.closure_residual_and_jacobian` itself on
    a one-closure probe: ``[p1 - p2, log3(R2^T R1)]`` (the rotation of frame 1 relative to
    frame 2, in frame 2's axes) and ``K = [J1 - J2, Jlog3(R) R1^T (J1 - J2)_angular]``
    (the hot path's closure kernel, :mod:`parallel_ctc.hotpath.python.closure`).
    """
    nrows = 3 if kind == "point" else 6
    closure = ClosureSpec(model.getFrameId(f1), model.getFrameId(f2), kind, tuple(range(nrows)), (), 0)
    probe = ClosureProbe(model, (closure,))  # the geometry's own closure kernel on this one closure
    rng = np.random.default_rng(12345)
    zero = np.ones(nrows, dtype=bool)
    q0 = pin.neutral(model)
    for _ in range(n_samples):
        q = pin.integrate(model, q0, rng.uniform(-1.0, 1.0, model.nv))
        r, J = probe(q)
        zero &= (np.abs(r) < ZERO_ROW_TOL) & np.all(np.abs(J) < ZERO_ROW_TOL, axis=1)
    return {int(i) for i in np.flatnonzero(zero)}
