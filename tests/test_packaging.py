"""The distribution: the README's Python snippet and extras, the declared dependencies against the imports."""

from __future__ import annotations

import contextlib
import io
import re
import tomllib
from pathlib import Path

import pytest


ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ README and dependencies
@pytest.mark.slow
def test_readme_python_snippet_prints_what_it_promises(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Use it from Python\n\n```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(block, "README.md", "exec"), {})
    lines = buf.getvalue().splitlines()
    assert lines[0] == "type2 [0. 1.]", lines[0]  # the comment in the README
    assert lines[1].startswith("True [-1, 1, -1] ") and lines[1].endswith(" rad")
    assert (tmp_path / "run.png").is_file()


def test_readme_names_the_viz_extra_and_no_outside_files():
    text = (ROOT / "README.md").read_text()
    assert 'pip install ".[viz]"' in text and "crossing.html" in text and "`view`" in text
    assert "../" not in text and "/work/" not in text


#: import name of each declared distribution
IMPORT_NAME = {"pin": "pinocchio", "pyyaml": "yaml", "distributed": r"dask\.distributed|distributed"}


def test_every_declared_dependency_is_imported():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    names = [re.match(r"[A-Za-z0-9_.\-]+", d).group(0).lower() for d in deps]
    assert "yourdfpy" not in names
    source = "\n".join(p.read_text() for p in (ROOT / "parallel_ctc").rglob("*.py"))
    for name in names:
        mod = IMPORT_NAME.get(name, name.replace("-", "_"))
        assert re.search(rf"^\s*(import|from) ({mod})\b", source, re.M), f"{name} ({mod}) is never imported"


#: imported only lazily behind an extra, or brought by a declared dependency (pin brings coal/hppfcl, meshcat umsgpack)
OPTIONAL_IMPORTS = {"meshcat": "viz extra", "umsgpack": "meshcat's", "coal": "pin's", "hppfcl": "pin's (older)",
                    "mujoco": "mujoco extra", "parallel_ctc_native": "native/ (pip install ./native)"}


def test_every_third_party_import_is_declared():
    import sys

    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    declared = {re.match(r"[A-Za-z0-9_.\-]+", d).group(0).lower() for d in deps}
    to_dist = {"pinocchio": "pin", "yaml": "pyyaml", "distributed": "dask"}
    source = "\n".join(p.read_text() for p in (ROOT / "parallel_ctc").rglob("*.py"))
    imported = set(re.findall(r"^\s*(?:import|from) ([A-Za-z_]\w*)(?:\.\w+)*(?: import |\s*$| as )", source, re.M))
    third = imported - set(sys.stdlib_module_names) - {"parallel_ctc"} - set(OPTIONAL_IMPORTS)
    missing = sorted(m for m in third if to_dist.get(m, m) not in declared)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
    assert {"numpy", "scipy", "pinocchio", "yaml", "matplotlib", "contourpy"} <= third
