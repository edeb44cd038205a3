"""``parallel-ctc export ROBOT --FORMAT PATH``: a robot description written in another format.

One flag per format, exactly one given; each format's writer and its own options live in its own
module (``_FORMATS`` below: flag -> module of this package, relative). A format module defines
``add_arguments(group)`` (its options, on the shared parser) and ``export(robot, path, args) -> int``.
"""

from __future__ import annotations

import importlib

from .common import command

#: flag -> (module, what it writes): the formats ``export`` writes, in ``--help`` order
_FORMATS = {
    "mjcf": (".export_mjcf", "FILE", "MJCF file to write (.xml); the platform, reference and thresholds go to "
             "FILE's stem + .yaml (docs/mujoco.md)"),
    "urdf": (".export_urdf", "DIR", "folder to write DIR/<robot>.urdf + DIR/<robot>.yaml (closures) and DIR/meshes/ into "
             "(docs/robot-format.md, Export)"),
    "sdf": (".export_sdf", "FILE", "SDF file to write (.sdf, poses at the reference configuration, closures as joints); "
            "actuated joints and platform go to FILE's stem + .yaml"),
    "native": (".export_native", "FILE", "robot file of the C++ API (model, closures, settings, experiment; "
               "docs/native-backend.md)"),
}


def _module(flag):
    return importlib.import_module(_FORMATS[flag][0], __package__)


def _setup_export(p):
    p.add_argument("robot", help="built-in robot name or path to a closure .yaml / .urdf / MJCF .xml")
    g = p.add_mutually_exclusive_group(required=True)
    for flag, (_, metavar, help) in _FORMATS.items():
        g.add_argument(f"--{flag}", metavar=metavar, default=None, help=help)
    for flag in _FORMATS:
        _module(flag).add_arguments(p)


@command("export", "write a robot in another format (MJCF: closures as connect/weld equalities)")(_setup_export)
def _export(args) -> int:
    from .. import load_robot

    (flag,) = [f for f in _FORMATS if getattr(args, f) is not None]
    module = _module(flag)
    robot = load_robot(args.robot, backend=args.backend)
    return module.export(robot, getattr(args, flag), args)
