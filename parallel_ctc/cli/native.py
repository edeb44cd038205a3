"""The native backend from the command line: ``build-native``, ``native-prefix`` and the ``--backend`` option.

The native (C++) hot-path kernels are a distribution of their own, ``parallel-ctc-native``, built
when it is installed: ``pip install ./native`` in the parallel_ctc source folder
(docs/native-backend.md). ``parallel-ctc build-native`` runs that pip command for the checkout
this package is installed from (or ``./native``) and prints the installed module's path. Every
command that computes takes ``--backend auto|python|native``: ``auto`` (default) runs the native
kernels where they are installed, ``python`` the pure-Python ones, ``native`` refuses to run (one
line, exit 2) where the native kernels are not available.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

from ..errors import InvalidInputError
from ..hotpath import BACKENDS, native_status
from .common import EXIT_BAD_INPUT, EXIT_OK, command

#: the values of --backend (the package's one definition)
BACKEND_CHOICES = BACKENDS


def add_backend_arg(p) -> None:
    p.add_argument("--backend", choices=BACKEND_CHOICES, default="auto",
                   help="hot-path kernels: auto (native where installed, else Python; default), python, or native "
                        "(an error where the native kernels are not installed: pip install ./native)")


def apply_backend(args) -> None:
    """Check ``args.backend`` before the command runs: ``native`` where the native kernels do not load
    is one line (exit 2). The commands pass it on as ``load_robot(..., backend=args.backend)`` (and to
    the workers of a campaign or a study, which load the robot with it)."""
    if getattr(args, "backend", "auto") == "native":
        factory, reason = native_status()
        if factory is None:
            raise InvalidInputError(f"--backend native: {reason} (or use --backend auto or python)")


def backend_line(robot) -> tuple[str, str]:
    """(backend, reason): the kernels the robot runs on and, for the Python ones, why not native."""
    kern = robot.kernels
    reason = getattr(kern, "reason", "") or ""
    if kern.backend == "python" and robot.backend_choice == "python":
        reason = "pure-Python kernels asked for: --backend python"
    elif kern.backend == "python" and not reason:
        reason = native_status()[1] or "pure-Python kernels asked for"
    return kern.backend, reason


def _setup_build(p):
    p.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="parallel compile jobs (default: Ninja's; each job needs about 2 GB of memory)")
    p.add_argument("--incremental", action="store_true",
                   help="reuse native/build/ and this environment's build tools (pip --no-build-isolation): after a "
                        "change of one C++ file only that file is compiled again")
    p.add_argument("--verbose", "-v", action="store_true", help="show the compiler output")
    p.add_argument("--print-path", action="store_true", help="print the installed module's path, and exit")


def _native_folder() -> Path | None:
    """native/ of the checkout this package is installed from (editable), else ./native."""
    from ..hotpath.native import source_folder

    here = Path.cwd() / "native"
    return source_folder() or (here if (here / "src" / "parallel_ctc_native").is_dir() else None)


@command("build-native", "build and install the native (C++) hot-path kernels: pip install ./native (a few minutes)")(
    _setup_build)
def _build(args) -> int:
    from ..hotpath import native

    if args.print_path:
        path = native.module_path()
        if path is None:
            raise InvalidInputError(f"the native backend is not installed: {native.INSTALL_HINT}")
        print(path)
        return EXIT_OK
    if args.jobs is not None and not 1 <= args.jobs <= 64:
        raise InvalidInputError(f"--jobs = {args.jobs}: expected 1 to 64 parallel compile jobs")
    folder = _native_folder()
    if folder is None:
        raise InvalidInputError("no native/ source folder (the package is installed from a wheel): "
                                + native.INSTALL_HINT)
    cmd = [sys.executable, "-m", "pip", "install", str(folder)] + (["-v"] if args.verbose else [])
    if args.incremental:
        if importlib.util.find_spec("scikit_build_core") is None or importlib.util.find_spec("nanobind") is None:
            raise InvalidInputError("--incremental builds with this environment's tools: pip install "
                                    "scikit-build-core nanobind 'cmeel-eigen~=3.4.0' 'cmeel-urdfdom[build]>=6'")
        cmd += ["--no-build-isolation", "-Cbuild-dir=build/{wheel_tag}"]
    env = dict(os.environ, **({"CMAKE_BUILD_PARALLEL_LEVEL": str(args.jobs)} if args.jobs else {}))
    print("$ " + " ".join(cmd), file=sys.stderr)
    rc = subprocess.run(cmd, env=env, stdout=sys.stderr).returncode
    if rc != 0:
        print(f"parallel-ctc build-native: error: pip install {folder} failed (exit {rc})", file=sys.stderr)
        return EXIT_BAD_INPUT
    importlib.invalidate_caches()
    print(native.module_path())
    return EXIT_OK


def _setup_prefix(p):
    p.add_argument("--cmake-dir", action="store_true",
                   help="print the folder of parallel_ctcConfig.cmake instead (parallel_ctc_DIR)")


@command("native-prefix", "print the prefix of the installed C++ API (CMAKE_PREFIX_PATH for find_package(parallel_ctc))")(
    _setup_prefix)
def _prefix(args) -> int:
    """The folder holding include/parallel_ctc/, lib/libparallel_ctc.so and lib/cmake/parallel_ctc/ of the
    installed parallel-ctc-native (site-packages/parallel_ctc_native); exit 2 where it is not installed."""
    from ..hotpath import native

    root = native.prefix()
    if root is None:
        if native.module_path() is not None:
            raise InvalidInputError("the installed parallel-ctc-native has no C++ API (an older build): "
                                    + native.INSTALL_HINT)
        raise InvalidInputError(f"the native backend is not installed: {native.INSTALL_HINT}")
    print(root / "lib" / "cmake" / "parallel_ctc" if args.cmake_dir else root)
    return EXIT_OK
