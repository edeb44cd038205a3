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
    # every print's comment is what it prints ("..." stands for the further digits of a number)
    promised = [ln.split("#", 1)[1].strip() for ln in block.splitlines() if ln.startswith("print(") and "#" in ln]
    assert len(lines) == len(promised) == 2, (lines, promised)
    for got, want in zip(lines, promised):
        assert re.fullmatch(re.escape(want).replace(re.escape("..."), r"\d*"), got), (got, want)
    assert (tmp_path / "run.png").is_file()
    # what it imports, it uses
    for name in re.findall(r"^(?:from \S+ )?import (\w+)(?: as (\w+))?", block, re.M):
        alias = name[1] or name[0]
        assert re.search(rf"\b{alias}\.", block), f"the README snippet imports {alias} and never uses it"


def test_readme_command_table_lists_every_command():
    from parallel_ctc.cli import build_parser

    text = (ROOT / "README.md").read_text()
    table = text.split("## Command line", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"^\| `([a-z][a-z-]*)", table, re.M))
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    assert set(sub.choices) <= listed, f"commands missing from the README table: {sorted(set(sub.choices) - listed)}"


def test_top_level_help_points_to_docs_a_pip_user_can_find():
    from parallel_ctc.cli import build_parser

    desc = build_parser().description
    assert "(see docs/)" not in desc and "source repository" in desc


def test_readme_names_the_viz_extra_and_no_outside_files():
    text = (ROOT / "README.md").read_text()
    assert 'pip install ".[viz]"' in text and "crossing.html" in text and "`view`" in text
    assert "../" not in text and "/work/" not in text


#: import name of each declared distribution
IMPORT_NAME = {"pin": "pinocchio", "pyyaml": "yaml", "distributed": r"dask\.distributed|distributed"}


def test_every_declared_dependency_is_imported():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    names = [re.match(r"[A-Za-z0-9_.\-]+", d).group(0).lower() for d in deps]
    source = "\n".join(p.read_text() for p in (ROOT / "parallel_ctc").rglob("*.py"))
    for name in names:
        mod = IMPORT_NAME.get(name, name.replace("-", "_"))
        assert re.search(rf"^\s*(import|from) ({mod})\b", source, re.M), f"{name} ({mod}) is never imported"


#: imported only lazily behind an extra, or brought by a declared dependency (pin brings coal/hppfcl, meshcat umsgpack)
OPTIONAL_IMPORTS = {"meshcat": "viz extra", "umsgpack": "meshcat's", "coal": "pin's", "hppfcl": "pin's (older)",
                    "mujoco": "mujoco extra", "cvxpy": "identify extra",
                    "parallel_ctc_native": "native/ (pip install ./native)"}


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
