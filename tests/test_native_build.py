"""The native backend's build key, loader and command line (docs/native-backend.md).

What must hold on every machine, built or not: a module is loaded only for the exact pin version,
Python ABI and sources it was built from; where it is not available the package says so in one
line and runs on the Python kernels; ``--backend native`` refuses to run without it (one line,
exit 2), ``--backend python`` forces the Python kernels; ``check`` names the backend.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from parallel_ctc.hotpath.native import build as nb


def _run(args, **env):
    e = {k: v for k, v in os.environ.items() if k != "PARALLEL_CTC_NATIVE"}  # (a suite run with it off)
    e.update(env)
    return subprocess.run([sys.executable, "-m", "parallel_ctc", *args], capture_output=True, text=True, env=e,
                          timeout=300)


def test_key_names_pin_python_and_sources(tmp_path, monkeypatch):
    key = nb.build_key()
    assert key.startswith("pin") and sys.implementation.cache_tag in key and key.endswith(nb.source_hash())
    monkeypatch.setenv("PARALLEL_CTC_NATIVE_DIR", str(tmp_path))
    assert nb.cache_root() == tmp_path
    assert nb.module_path().parent == tmp_path / key


def test_source_hash_changes_with_the_sources(tmp_path, monkeypatch):
    """A copy of the sources with one byte changed gets another key (a stale build is never loaded)."""
    import shutil

    src = tmp_path / "native"
    shutil.copytree(nb.SOURCE_DIR, src, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(nb, "SOURCE_DIR", src)
    h0 = nb.source_hash()
    f = src / "src" / "models.cpp"
    f.write_text(f.read_text() + "\n// changed\n")
    assert nb.source_hash() != h0


def test_loader_gives_one_line_reasons(tmp_path, monkeypatch):
    from parallel_ctc.hotpath import native

    monkeypatch.setenv("PARALLEL_CTC_NATIVE", "off")
    factory, reason = native.load()
    assert factory is None and reason == "native backend off (PARALLEL_CTC_NATIVE=off)"
    monkeypatch.delenv("PARALLEL_CTC_NATIVE")
    monkeypatch.setenv("PARALLEL_CTC_NATIVE_DIR", str(tmp_path))  # an empty cache: not built
    monkeypatch.setattr(native, "_MOD", None)
    factory, reason = native.load()
    assert factory is None and "\n" not in reason and "parallel-ctc build-native" in reason


def test_cli_backend_option_without_a_build(tmp_path):
    env = {"PARALLEL_CTC_NATIVE_DIR": str(tmp_path)}  # nothing built there
    r = _run(["check", "fivebar", "--backend", "native"], **env)
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--backend native" in lines[0] and "build-native" in lines[0], r.stderr
    r = _run(["check", "fivebar"], **env)  # auto: the Python kernels, and why
    assert r.returncode == 0, r.stderr
    assert "hot-path backend: python (native backend not built" in r.stdout
    r = _run(["check", "fivebar", "--backend", "python"])
    assert r.returncode == 0 and "hot-path backend: python (pure-Python kernels asked for" in r.stdout


def test_build_without_tools_is_one_line(tmp_path, monkeypatch):
    """A missing tool (here: no cmake on the path) gives a BuildError naming it and the install."""
    monkeypatch.setenv("PARALLEL_CTC_NATIVE_DIR", str(tmp_path))
    monkeypatch.setattr(nb, "_tool", lambda name: (_ for _ in ()).throw(nb.BuildError(
        f"'{name}' not found: pip install \"parallel_ctc[native]\" (cmake, ninja, nanobind, pin[build])")))
    with pytest.raises(nb.BuildError, match="not found: pip install"):
        nb.build(log=None)
    assert not nb.module_path().exists()


def test_cli_check_names_the_native_backend_when_built():
    from parallel_ctc.hotpath import native

    if native.load()[0] is None:
        if os.environ.get("PARALLEL_CTC_REQUIRE_NATIVE") == "1":
            pytest.fail("PARALLEL_CTC_REQUIRE_NATIVE=1 but the native backend is not built")
        pytest.skip("native backend not built")
    r = _run(["check", "fivebar", "--backend", "native"])
    assert r.returncode == 0 and "hot-path backend: native" in r.stdout, r.stderr
    r = _run(["build-native"])  # already built for this key: returns its path at once
    assert r.returncode == 0 and r.stdout.strip() == str(nb.module_path())


def test_a_build_folder_configured_elsewhere_is_started_afresh(tmp_path):
    """The package installed in another place (another venv) since the last build: CMake refuses a build folder
    whose cache names another source folder ("does not match the source"), so it is emptied first; one
    configured for this source is kept (incremental rebuilds)."""
    bdir = tmp_path / "build"
    bdir.mkdir()
    (bdir / "obj.o").write_text("x")
    (bdir / "CMakeCache.txt").write_text(f"# cache\nCMAKE_HOME_DIRECTORY:INTERNAL={nb.SOURCE_DIR}\n")
    assert nb._configured_source(bdir) == nb.SOURCE_DIR
    assert not nb._reset_if_moved(bdir) and (bdir / "obj.o").exists()
    (bdir / "CMakeCache.txt").write_text("CMAKE_HOME_DIRECTORY:INTERNAL=/elsewhere/site-packages/parallel_ctc/hotpath/native\n")
    said = []
    assert nb._reset_if_moved(bdir, said.append) and not bdir.exists()
    assert "/elsewhere" in said[0]
    empty = tmp_path / "none"
    empty.mkdir()
    assert nb._configured_source(empty) is None and not nb._reset_if_moved(empty)
