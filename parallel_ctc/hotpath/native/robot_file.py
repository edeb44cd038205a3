"""The self-contained robot file of the C++ API: its format (written by ``parallel-ctc export ROBOT --native``).

One file holds everything the C++ controllers need without Python (native/include/parallel_ctc/
realtime.hpp, docs/native-backend.md "The C++ API"): the robot's Pinocchio model in Pinocchio's own
serialisation (``pin.Model.saveToString()``, read by ``Model::loadFromString`` of the same library),
the kernels' plan of the robot (closures, index sets, scales: :class:`~parallel_ctc.hotpath.spec.RobotSpec`,
written by :func:`spec_records`), then, written by parallel_ctc/cli/export_native.py, the actuated
joints, the controller and estimator settings and the robot's experiment.

Format (version :data:`FORMAT_VERSION`, checked by the C++ loader, native/src/robot_file.cpp): a
first line ``parallel_ctc robot file``, then records ``<key> <type> <count>`` each followed by its
payload on the next line: ``s`` count bytes of UTF-8 text, ``d`` count doubles (shortest round-trip
repr: the C++ reads back the same bits), ``i`` count integers. Unknown keys are ignored by the
loader; a missing one is an error naming it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FORMAT_VERSION", "MAGIC", "LAW_NAMES", "Records", "spec_records", "model_archive"]

#: the version of the format (native/include/parallel_ctc/realtime.hpp ROBOT_FILE_VERSION)
FORMAT_VERSION = 1
#: the first line of a robot file
MAGIC = "parallel_ctc robot file"
#: the laws in the C++ API's order (hotpath.codes.LAWS)
LAW_NAMES = ("ctc", "multi_model", "overconstraint_free", "overconstraint_eta")


class Records:
    """The records of one robot file, in order (``text()`` gives the file)."""

    def __init__(self):
        self.parts = [MAGIC + "\n"]

    def s(self, key, text):
        data = text if isinstance(text, str) else bytes(text).decode("utf-8")
        self.parts.append(f"{key} s {len(data.encode('utf-8'))}\n{data}\n")

    def d(self, key, values):
        a = np.asarray(values, dtype=float).ravel()
        self.parts.append(f"{key} d {a.size}\n{' '.join(repr(float(x)) for x in a)}\n")

    def i(self, key, values):
        a = np.asarray(values, dtype=np.int64).ravel()
        self.parts.append(f"{key} i {a.size}\n{' '.join(str(int(x)) for x in a)}\n")

    def ragged(self, key, lists):
        self.i(key + ".len", [len(x) for x in lists])
        self.i(key, [int(v) for x in lists for v in x])

    def text(self) -> str:
        return "".join(self.parts)


def model_archive(model) -> str:
    """Pinocchio's serialisation of ``model`` as text (``Model::loadFromString`` reads it)."""
    a = model.saveToString()
    return a if isinstance(a, str) else bytes(a).decode("utf-8")


def spec_records(rec: Records, spec) -> None:
    """The kernels' plan of the robot (a RobotSpec): its model, sizes, index sets, closures, scales."""
    rec.s("model", model_archive(spec.model))
    rec.i("dims", [spec.n, spec.m, spec.nc, spec.nq, spec.nv])
    for key in ("idx_a", "idx_d", "idx_x", "idx_qa"):
        rec.i(key, getattr(spec, key))
    rec.d("L_eps_alpha", [spec.L, spec.eps, spec.alpha])
    cl = spec.closures
    rec.i("closures.frame1", [c.frame1_id for c in cl])
    rec.i("closures.frame2", [c.frame2_id for c in cl])
    rec.i("closures.frame", [c.kind == "frame" for c in cl])
    rec.i("closures.offset", [c.offset for c in cl])
    rec.ragged("closures.rows", [c.rows for c in cl])
    rec.ragged("closures.legs", [c.leg_joints for c in cl])
    rec.d("row_scale", [] if spec.row_scale is None else spec.row_scale)
    rec.i("flags", [spec.point_only, spec.has_angle_chain, spec.b_monomial, spec.kd_blocks is not None])
    rec.ragged("kd_blocks.rows", [r for r, _ in (spec.kd_blocks or ())])
    rec.ragged("kd_blocks.cols", [c for _, c in (spec.kd_blocks or ())])
    for key in ("s_a", "s_x_inv", "friction", "damping"):
        rec.d(key, getattr(spec, key))
    rec.i("body_joint_ids", spec.body_joint_ids)
