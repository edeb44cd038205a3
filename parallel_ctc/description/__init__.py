"""Robot descriptions: a URDF tree plus loop-closure constraints (a YAML file beside it).

A :class:`ParallelRobot` is immutable: the Pinocchio model of the *virtual tree*
(each leg a serial chain from the base, the platform its own body on joints whose
coordinates are the platform coordinates x), the loop closures and the index sets
that split the tree velocity ``v = (qd_a, qd_d, xd)`` into actuated, passive and
platform parts. Scratch memory lives in a :class:`RobotData` from
:meth:`ParallelRobot.create_data` (Pinocchio's Model/Data split).

The closure file format is documented in ``docs/robot-format.md``. The keys of
Gepetto's example-parallel-robots YAML (``closed_loop``, ``type``, ``name_mot`` and the
``joint_name``/``joint_type`` conversions) are accepted too. Descriptions exported from
CAD often carry *idle internal motions* (a rod between two ball joints spinning about its
axis, coaxial revolutes welded at a cut); they are detected at load time and locked
(:class:`IdleMotion`).

Modules, in the order a description is read: :mod:`.load` (:func:`load_robot`, the built-in
robots), :mod:`.urdf` (URDF + YAML) or :mod:`.mjcf_sidecar` with :mod:`.mjcf_read` (MuJoCo),
:mod:`.schema` (the closure file's keys and values), :mod:`.gepetto` (Gepetto's keys and joint
conversions), :mod:`.meshes` (mesh files and visuals), :mod:`.tree` (editing the Pinocchio tree),
:mod:`.assemble` (joints, platform, scope), :mod:`.closures` (closure entries and rows),
:mod:`.idle` (idle internal motions), :mod:`.mobility` (reference configuration, mobility check)
and :mod:`.model` (:class:`ParallelRobot`, :class:`RobotData`, :class:`Closure`).
"""

from .closures import ZERO_ROW_TOL
from .gepetto import GEPETTO_KEYS, JOINT_CONVERSIONS
from .idle import IdleMotion
from .load import builtin_robots, load_robot, robots_dir
from .meshes import mesh_is_inside, mesh_roots
from .mjcf_sidecar import MJCF_SIDECAR_KEYS
from ..hotpath import BACKENDS
from .model import FRAME_ROWS, POINT_ROWS, Closure, ParallelRobot, RobotData
from .schema import CLOSURE_KEYS, IDLE_POLICIES, NESTED_KEYS, TOP_KEYS, VIRTUAL_COORDS

__all__ = ["Closure", "IdleMotion", "ParallelRobot", "RobotData", "load_robot", "builtin_robots", "robots_dir"]
