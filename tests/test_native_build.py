"""The native backend as a distribution of its own (native/, docs/native-backend.md): its loader and CLI.

What must hold on every machine, installed or not: nothing is compiled by the test session or by
``pip install .``; the native kernels are loaded only when built for the ``pin`` that runs (and, in
a checkout, from the C++ sources in native/); where they are not available the package says in
one line what to run (``pip install ./native``) and runs on the Python kernels; ``--backend
native`` refuses to run without them (one line, exit 2), ``--backend python`` forces the Python
kernels; ``check`` names the backend. The installed module finds the pin wheel's libraries through
its rpath.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
import types
from importlib.metadata import version
from pathlib import Path

import pinocchio
import pytest

from parallel_ctc.hotpath import native

from conftest import require_native

ROOT = Path(__file__).resolve().parents[1]


def _run(args, **env):
    e = {k: v for k, v in os.environ.items() if k != "PARALLEL_CTC_NATIVE"}  # (a suite run with it off)
    e.update(env)
    return subprocess.run([sys.executable, "-m", "parallel_ctc", *args], capture_output=True, text=True, env=e,
                          timeout=300)


@pytest.fixture
def fresh_loader(monkeypatch):
    """The loader as in a new process (nothing imported yet)."""
    monkeypatch.delenv("PARALLEL_CTC_NATIVE", raising=False)
    monkeypatch.setattr(native, "_loaded_module", None)
    return monkeypatch


def _fake_build(monkeypatch, **attrs):
    """An installed parallel_ctc_native that says it was built from ``attrs`` (PIN_VERSION, SOURCE_HASH)."""
    mod = types.ModuleType("parallel_ctc_native")
    mod.__dict__.update(attrs)
    monkeypatch.setitem(sys.modules, "parallel_ctc_native", mod)


# ------------------------------------------------------------------ packaging
def test_the_main_distribution_ships_no_cpp_and_needs_no_build_tools():
    """`pip install .` and `pip install ".[test]"` compile nothing: no C++ in the package, no build tools."""
    main = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert not list((ROOT / "parallel_ctc").rglob("*.[ch]pp")) and not list((ROOT / "parallel_ctc").rglob("CMakeLists.txt"))
    assert not any("native.src" in p for p in main["tool"]["setuptools"]["packages"])
    assert not any(".cpp" in str(v) or "CMakeLists" in str(v) for v in main["tool"]["setuptools"]["package-data"].values())
    tools = {"nanobind", "cmake", "ninja", "scikit-build-core", "pin[build]"}
    for extra, reqs in main["project"]["optional-dependencies"].items():
        names = {re.match(r"[A-Za-z0-9_.\-\[\]]+", r).group(0).lower() for r in reqs}
        assert not names & tools, f"the [{extra}] extra brings build tools: {names & tools}"
    assert main["build-system"]["build-backend"] == "setuptools.build_meta"


def test_the_native_distribution_pins_the_pin_it_links():
    """Build requirement and run-time requirement: the exact pin of the main distribution."""
    main = tomllib.loads((ROOT / "pyproject.toml").read_text())
    nat = tomllib.loads((ROOT / "native" / "pyproject.toml").read_text())
    pin = next(d for d in main["project"]["dependencies"] if re.match(r"pin\s*==", d)).split("#")[0].replace(" ", "")
    assert nat["project"]["name"] == "parallel-ctc-native"
    assert nat["build-system"]["build-backend"] == "scikit_build_core.build"
    assert pin in [r.replace(" ", "") for r in nat["build-system"]["requires"]]
    assert pin in [r.replace(" ", "") for r in nat["project"]["dependencies"]]
    cmake = (ROOT / "native" / "CMakeLists.txt").read_text()
    assert f"find_package(pinocchio {pin.split('==')[1]} EXACT" in cmake
    assert "$ORIGIN/../cmeel.prefix/lib" in cmake


def test_source_hash_changes_with_the_sources(tmp_path):
    """A copy of the sources with one byte changed gets another hash (a stale build is not loaded)."""
    src = tmp_path / "native"
    shutil.copytree(ROOT / "native", src, ignore=shutil.ignore_patterns("build", "__pycache__"))
    h0 = native.source_hash(src)
    assert h0 == native.source_hash(ROOT / "native") and re.fullmatch(r"[0-9a-f]{64}", h0)
    f = src / "src" / "models.cpp"
    f.write_text(f.read_text() + "\n// changed\n")
    assert native.source_hash(src) != h0


# ------------------------------------------------------------------ loader without the native kernels
def test_loader_gives_one_line_reasons(fresh_loader):
    fresh_loader.setenv("PARALLEL_CTC_NATIVE", "off")
    factory, reason = native.load()
    assert factory is None and reason == "native backend off (PARALLEL_CTC_NATIVE=off)"
    fresh_loader.delenv("PARALLEL_CTC_NATIVE")
    fresh_loader.setitem(sys.modules, "parallel_ctc_native", None)  # not installed
    factory, reason = native.load()
    assert factory is None and "\n" not in reason
    assert reason.startswith("native backend not installed") and "`pip install ./native`" in reason


def test_a_module_built_for_another_pin_is_not_loaded(fresh_loader):
    _fake_build(fresh_loader, PIN_VERSION="0.0.1", SOURCE_HASH="")
    factory, reason = native.load()
    assert factory is None and f"built for pin 0.0.1, pin {pinocchio.__version__} is installed" in reason
    assert "`pip install ./native`" in reason


def test_a_module_built_from_other_sources_is_not_loaded(fresh_loader, tmp_path):
    src = tmp_path / "native"
    shutil.copytree(ROOT / "native", src, ignore=shutil.ignore_patterns("build", "__pycache__"))
    fresh_loader.setattr(native, "source_folder", lambda: src)
    _fake_build(fresh_loader, PIN_VERSION=pinocchio.__version__, SOURCE_HASH=native.source_hash(src))
    (src / "src" / "plant.cpp").write_text("// edited\n")
    factory, reason = native.load()
    assert factory is None and f"built from other C++ sources than {src}" in reason
    assert "`pip install ./native`" in reason


def test_cli_backend_option_without_the_native_backend(tmp_path):
    shadow = tmp_path / "parallel_ctc_native"  # a parallel_ctc_native that is not there
    shadow.mkdir()
    (shadow / "__init__.py").write_text("raise ImportError('absent (test)')\n")
    env = {"PYTHONPATH": os.pathsep.join(p for p in [str(tmp_path), os.environ.get("PYTHONPATH")] if p)}
    r = _run(["check", "fivebar", "--backend", "native"], **env)
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--backend native" in lines[0] and "pip install ./native" in lines[0], r.stderr
    r = _run(["check", "fivebar"], **env)  # auto: the Python kernels, and why
    assert r.returncode == 0, r.stderr
    assert "hot-path backend: python (native backend not installed" in r.stdout
    r = _run(["build-native", "--print-path"], **env)
    assert r.returncode == 2 and "pip install ./native" in r.stderr
    r = _run(["check", "fivebar", "--backend", "python"])
    assert r.returncode == 0 and "hot-path backend: python (pure-Python kernels asked for" in r.stdout


def test_build_native_without_a_source_folder_says_what_to_run(monkeypatch, capsys):
    from parallel_ctc.cli import main
    from parallel_ctc.cli import native as cli_native

    monkeypatch.setattr(cli_native, "_native_folder", lambda: None)
    assert main(["build-native"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no native/ source folder" in err[0] and "pip install ./native" in err[0]


# ------------------------------------------------------------------ the installed native kernels
def test_installed_module_matches_the_runtime_pin_and_the_sources():
    require_native()
    import parallel_ctc_native as built

    assert built.PIN_VERSION == pinocchio.__version__ == version("pin")
    assert f"pin=={built.PIN_VERSION}" in [r.replace(" ", "") for r in _requires("parallel-ctc-native")]
    if native.source_folder() is not None:
        assert built.SOURCE_HASH == native.source_hash(native.source_folder())
    assert native.module_path().name.startswith("_pctc_native") and native.module_path().is_file()


def _requires(dist):
    from importlib.metadata import requires

    return [r.split(";")[0] for r in requires(dist) or []]


def test_installed_module_finds_the_pin_libraries_through_its_rpath():
    """Imported first in a fresh interpreter (pinocchio not imported, no LD_LIBRARY_PATH), the module loads
    libpinocchio_default from the cmeel prefix of the environment it is installed in."""
    require_native()
    code = ("import sys, parallel_ctc_native._pctc_native as m\n"
            "assert 'pinocchio' not in sys.modules\n"
            "print(m.__file__)\n"
            "print(*sorted({l.split()[-1] for l in open('/proc/self/maps') if 'libpinocchio_default' in l}))\n")
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    module, libs = r.stdout.splitlines()
    site = Path(module).resolve().parents[1]
    assert libs and all(Path(lib).resolve().parent == (site / "cmeel.prefix" / "lib").resolve() for lib in libs.split())


def test_cli_check_names_the_native_backend_when_installed():
    require_native()
    r = _run(["check", "fivebar", "--backend", "native"])
    assert r.returncode == 0 and "hot-path backend: native" in r.stdout, r.stderr
    r = _run(["build-native", "--print-path"])
    assert r.returncode == 0 and r.stdout.strip() == str(native.module_path())


def test_a_damaged_module_is_refused_with_one_line_not_loaded(tmp_path):
    """A truncated installed module (a full disk, an interrupted copy) is checked against the size
    and sha256 its build recorded before the dynamic loader maps it: `--backend native` is one
    error line (exit 2), `auto` falls back to the Python kernels; it crashed the process (SIGBUS)."""
    require_native()
    import importlib.util

    installed = Path(importlib.util.find_spec("parallel_ctc_native").origin).parent
    copy = tmp_path / "parallel_ctc_native"
    shutil.copytree(installed, copy, ignore=shutil.ignore_patterns("__pycache__"))
    so = next(copy.glob("_pctc_native*"))
    data = so.read_bytes()
    env = {"PYTHONPATH": os.pathsep.join(p for p in [str(tmp_path), os.environ.get("PYTHONPATH")] if p)}
    for damage, words in ((data[: len(data) // 2], "is damaged"), (data[:-1] + bytes([data[-1] ^ 1]), "differs")):
        so.write_bytes(damage)
        r = _run(["check", "fivebar", "--backend", "native"], **env)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and words in r.stderr, r.stderr
        assert "--force-reinstall ./native" in r.stderr
        r = _run(["check", "fivebar"], **env)
        assert r.returncode == 0, r.stderr
