"""The native backend from the command line: ``build-native`` and the ``--backend`` option.

``parallel-ctc build-native`` compiles the C++ hot-path kernels on this machine (CMake, Ninja,
nanobind, g++, against the installed pin wheel; docs/native-backend.md) into the user cache,
once per pin version, Python and source version. Every command that computes takes
``--backend auto|python|native``: ``auto`` (default) runs the native kernels where they are
built, ``python`` the pure-Python ones, ``native`` refuses to run (one line, exit 2) where the
native kernels are not available.
"""

from __future__ import annotations

import os
import sys

from ..errors import InvalidInputError
from .common import EXIT_BAD_INPUT, EXIT_OK, command

#: the values of --backend
BACKEND_CHOICES = ("auto", "python", "native")
_ASKED = "auto"  # the --backend of this process's command


def add_backend_arg(p) -> None:
    p.add_argument("--backend", choices=BACKEND_CHOICES, default="auto",
                   help="hot-path kernels: auto (native where built, else Python; default), python, or native "
                        "(an error where the native kernels are not built: parallel-ctc build-native)")


def apply_backend(args) -> None:
    """Make ``args.backend`` the process's choice before any robot is loaded (also for the worker
    processes a campaign starts, through the environment)."""
    global _ASKED
    backend = getattr(args, "backend", "auto")
    _ASKED = backend
    if backend == "python":
        os.environ["PARALLEL_CTC_NATIVE"] = "off"
    elif backend == "native":
        from ..hotpath import native_status

        factory, reason = native_status()
        if factory is None:
            raise InvalidInputError(f"--backend native: {reason} (or use --backend auto or python)")


def backend_line(robot) -> tuple[str, str]:
    """(backend, reason): the kernels the robot runs on and, for the Python ones, why not native."""
    kern = robot.kernels
    reason = getattr(kern, "reason", "") or ""
    if kern.backend == "python" and _ASKED == "python":
        reason = "pure-Python kernels asked for: --backend python"
    elif kern.backend == "python" and not reason:
        from ..hotpath import native_status

        reason = native_status()[1] or "pure-Python kernels asked for"
    return kern.backend, reason


def _setup_build(p):
    p.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="parallel compile jobs (default: Ninja's; each job needs about 2 GB of memory)")
    p.add_argument("--force", action="store_true", help="rebuild even if the module for this pin/Python/sources exists")
    p.add_argument("--verbose", "-v", action="store_true", help="show the compiler output")
    p.add_argument("--print-path", action="store_true", help="print where the module for this key goes, and exit")


@command("build-native", "compile the native (C++) hot-path kernels on this machine (a few minutes, once)")(_setup_build)
def _build(args) -> int:
    from ..hotpath.native import build as nb

    if args.print_path:
        print(nb.module_path())
        return EXIT_OK
    if args.jobs is not None and not 1 <= args.jobs <= 64:
        raise InvalidInputError(f"--jobs = {args.jobs}: expected 1 to 64 parallel compile jobs")
    try:
        path = nb.build(jobs=args.jobs, force=args.force, verbose=args.verbose,
                        log=lambda line: print(line, file=sys.stderr))
    except nb.BuildError as exc:
        print(f"parallel-ctc build-native: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(path)
    return EXIT_OK
