"""Build the native kernels on this machine (CMake + Ninja + nanobind + g++, against the pin wheel).

``python -m parallel_ctc.hotpath.native.build`` (or ``parallel-ctc build-native``) compiles the
C++ sources shipped in this package into one Python extension module and puts it in the cache
directory :func:`cache_root` (``$PARALLEL_CTC_NATIVE_DIR``, else ``$XDG_CACHE_HOME/parallel_ctc/native``,
else ``~/.cache/parallel_ctc/native``), under a key made of the ``pin`` version, the Python ABI
and a hash of the sources (:func:`build_key`): a module built for another Pinocchio, another
Python or other sources is never loaded. The build directory (one per pin version and Python ABI)
is kept, so after a change of the sources Ninja recompiles only the translation units that changed.

Tools: ``pip install "parallel_ctc[native]"`` brings cmake, ninja, nanobind and the headers Pinocchio
needs (``pin[build]``: Eigen, urdfdom headers); g++ (C++17) comes from the system.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

__all__ = ["BuildError", "cache_root", "build_key", "module_path", "build", "main", "SOURCE_DIR", "MODULE"]

#: the package folder holding CMakeLists.txt and src/
SOURCE_DIR = Path(__file__).resolve().parent
#: the extension module's name
MODULE = "_pctc_native"


class BuildError(RuntimeError):
    """The native kernels cannot be built here; the message is one line saying why and what to do."""


def cache_root() -> Path:
    """Where built modules live: $PARALLEL_CTC_NATIVE_DIR, else the user cache directory."""
    env = os.environ.get("PARALLEL_CTC_NATIVE_DIR")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "parallel_ctc" / "native"


def _sources() -> list[Path]:
    return [SOURCE_DIR / "CMakeLists.txt"] + sorted((SOURCE_DIR / "src").glob("*.[ch]pp"))


def source_hash() -> str:
    """sha256 (first 16 hex digits) of the C++ sources and CMakeLists.txt."""
    h = hashlib.sha256()
    for p in _sources():
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _pin_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pin")
    except PackageNotFoundError:  # pragma: no cover - pinocchio from elsewhere
        import pinocchio

        return str(pinocchio.__version__)


def _abi_tag() -> str:
    return f"{sys.implementation.cache_tag}-{sysconfig.get_platform()}"


def build_key() -> str:
    """pin version, Python ABI and source hash: a build is loaded only for exactly these."""
    return f"pin{_pin_version()}-{_abi_tag()}-{source_hash()}"


def module_path() -> Path:
    """Path of the built extension module for the current key (it may not exist yet)."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    return cache_root() / build_key() / f"{MODULE}{suffix}"


def _tool(name: str) -> str:
    # the venv's bin (pip's cmake and ninja) first, then PATH
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if not found:
        raise BuildError(f"'{name}' not found: pip install \"parallel_ctc[native]\" (cmake, ninja, nanobind, pin[build])")
    return found


def _prefix() -> str:
    try:
        out = subprocess.run([sys.executable, "-m", "cmeel", "cmake"], check=True, capture_output=True, text=True)
    except (subprocess.CalledProcessError, FileNotFoundError) as exc:
        raise BuildError(f"the pin wheel's prefix is unknown (python -m cmeel cmake failed: {exc}); "
                         "pip install \"pin[build]\"") from None
    prefix = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else ""
    if not prefix or not (Path(prefix) / "lib" / "cmake" / "pinocchio").is_dir():
        raise BuildError(f"no Pinocchio CMake config under the cmeel prefix {prefix!r}: pip install \"pin[build]\"")
    if not (Path(prefix) / "include" / "eigen3").is_dir():
        raise BuildError("Eigen's headers are missing from the pin wheel's prefix: pip install \"pin[build]==" +
                         _pin_version() + "\" (cmeel-eigen)")
    return prefix


def _compiler() -> str:
    cxx = os.environ.get("CXX") or shutil.which("g++") or shutil.which("c++")
    if not cxx:
        raise BuildError("no C++ compiler (g++) found: install g++ (Debian: apt-get install g++)")
    return cxx


class _Lock:
    """An exclusive lock file (one build at a time per build directory)."""

    def __init__(self, path: Path):
        self.path = path
        self.fd = None

    def __enter__(self):
        import fcntl

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = open(self.path, "w")
        fcntl.flock(self.fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        import fcntl

        fcntl.flock(self.fd, fcntl.LOCK_UN)
        self.fd.close()


def _configured_source(bdir: Path) -> Path | None:
    """The source folder a build folder was configured for (CMAKE_HOME_DIRECTORY of its CMakeCache.txt),
    or None when it holds no CMake cache."""
    cache = bdir / "CMakeCache.txt"
    if not cache.is_file():
        return None
    for line in cache.read_text(errors="replace").splitlines():
        if line.startswith("CMAKE_HOME_DIRECTORY:"):
            return Path(line.split("=", 1)[1].strip())
    return None


def _reset_if_moved(bdir: Path, log=None) -> bool:
    """Empty ``bdir`` when it was configured for another source folder (the package installed
    elsewhere, e.g. in another virtual environment, since the last build: CMake refuses to reuse
    it). Returns True when it did."""
    src = _configured_source(bdir)
    if src is None or src.resolve() == SOURCE_DIR.resolve():
        return False
    if log:
        log(f"the build folder {bdir} was configured for {src}; starting it afresh")
    shutil.rmtree(bdir, ignore_errors=True)
    return True


def build(*, jobs: int | None = None, force: bool = False, verbose: bool = False, log=print) -> Path:
    """Build the module for the current key if it is not built yet; returns its path.

    ``jobs``: parallel compile jobs (default: Ninja's); ``force``: rebuild even when the module
    exists; ``log``: a function printing progress lines (None: silent). Raises :class:`BuildError`
    with a one-line reason when a tool is missing or the compilation fails (the compiler output is
    in ``<build dir>/build.log``).
    """
    target = module_path()
    if target.exists() and not force:
        return target
    try:
        import nanobind
    except ImportError:
        raise BuildError("nanobind is not installed: pip install \"parallel_ctc[native]\"") from None
    cmake, ninja, cxx, prefix = _tool("cmake"), _tool("ninja"), _compiler(), _prefix()
    bdir = cache_root() / f"build-pin{_pin_version()}-{_abi_tag()}"
    logfile = bdir / "build.log"
    say = log or (lambda *_: None)
    with _Lock(cache_root() / ".build.lock"):
        if target.exists() and not force:  # built by another process meanwhile
            return target
        _reset_if_moved(bdir, say)
        bdir.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        cfg = [cmake, "-S", str(SOURCE_DIR), "-B", str(bdir), "-G", "Ninja", f"-DCMAKE_MAKE_PROGRAM={ninja}",
               f"-DCMAKE_CXX_COMPILER={cxx}", f"-DCMAKE_PREFIX_PATH={prefix}", f"-Dnanobind_DIR={nanobind.cmake_dir()}",
               f"-DPython_EXECUTABLE={sys.executable}", "-DCMAKE_BUILD_TYPE=Release"]
        cmd = [cmake, "--build", str(bdir)] + (["-j", str(int(jobs))] if jobs else [])
        say(f"building the native kernels in {bdir} (pin {_pin_version()}; a first build takes a few minutes)")
        with open(logfile, "w") as fh:
            for step in (cfg, cmd):
                fh.write("$ " + " ".join(step) + "\n")
                fh.flush()
                out = subprocess.run(step, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                fh.write(out.stdout)
                if verbose:
                    print(out.stdout, end="")
                if out.returncode != 0:
                    lines = out.stdout.splitlines()
                    last = ([ln for ln in lines if "error:" in ln] or [ln for ln in lines if "Error" in ln])[:1]
                    raise BuildError(f"native build failed ({Path(step[0]).name} exit {out.returncode}"
                                     f"{': ' + last[0].strip()[:200] if last else ''}); see {logfile}")
        built = next(iter(sorted(bdir.glob(f"{MODULE}*.so"))), None)
        if built is None:
            raise BuildError(f"native build produced no {MODULE} module; see {logfile}")
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_suffix(".tmp")
        shutil.copy2(built, tmp)
        os.replace(tmp, target)  # atomic: a reader sees the old module or the whole new one
        # older keys of this pin/Python (other sources) are stale: remove them
        for old in cache_root().glob(f"pin{_pin_version()}-{_abi_tag()}-*"):
            if old != target.parent and old.is_dir():
                shutil.rmtree(old, ignore_errors=True)
        say(f"native kernels built in {time.perf_counter() - t0:.0f} s: {target}")
    return target


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parallel_ctc.hotpath.native.build",
                                 description="Build the native (C++) hot-path kernels of parallel_ctc.")
    ap.add_argument("--jobs", "-j", type=int, default=None, help="parallel compile jobs (default: Ninja's)")
    ap.add_argument("--force", action="store_true", help="rebuild even if the module for this key exists")
    ap.add_argument("--verbose", "-v", action="store_true", help="show the compiler output")
    ap.add_argument("--print-path", action="store_true", help="print the module path for this key and exit")
    args = ap.parse_args(argv)
    if args.print_path:
        print(module_path())
        return 0
    try:
        path = build(jobs=args.jobs, force=args.force, verbose=args.verbose)
    except BuildError as exc:
        print(f"parallel-ctc build-native: {exc}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
