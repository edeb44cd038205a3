"""Every Python snippet of README.md and docs/*.md runs.

The ```python blocks of a page run in order in one namespace (a page's snippets may use the
names of the ones before, as a reader would type them), in a subprocess whose working folder is
a temporary one (snippets that write files write them there), with matplotlib's Agg backend.
A traceback names the page and the line of the snippet.

A block opts out with a marker comment on the line right before its fence::

    <!-- snippet: skip, needs a display: ... -->

allowed only for what a test machine cannot give (a display, the network); the reason is
required and checked here. Bash, YAML and plain blocks are not run.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
FENCE = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
SKIP = re.compile(r"<!-- snippet: skip, (needs a display|needs the network): (\S.*?) -->\s*$")
#: pages whose snippets take more than 10 s on a loaded 2-core machine (a simulation, a campaign)
SLOW = {"README.md", "control.md", "campaigns.md", "mujoco.md", "visualization.md"}

DRIVER = r"""
import json, sys
blocks = json.loads(sys.stdin.read())
namespace = {"__name__": "__main__"}
for b in blocks:
    exec(compile(b["code"], b["where"], "exec"), namespace)
print("snippets ok:", len(blocks))
"""


def snippets(page: Path) -> list[dict]:
    """The page's python blocks: code, 'page:line' of the first code line, and the skip reason."""
    text = page.read_text(encoding="utf-8")
    out = []
    for m in FENCE.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        before = text[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        skip = SKIP.search(before)
        out.append({"code": m.group(1), "where": f"{page.relative_to(ROOT)}:{line + 1}",
                    "skip": skip.group(0) if skip else None})
        if "snippet: skip" in before and not skip:
            raise AssertionError(f"{page.name}:{line}: a skip marker needs 'needs a display' or "
                                 f"'needs the network' and a reason: {before.strip()}")
    return out


RUNNABLE = [p for p in PAGES if any(not s["skip"] for s in snippets(p))]


def test_the_pages_have_snippets_and_every_snippet_parses():
    assert {"README.md", "control.md"} <= {p.name for p in RUNNABLE}
    for page in PAGES:
        for s in snippets(page):
            compile(s["code"], s["where"], "exec")


def test_the_tests_the_pages_cite_exist():
    # a page that says "tests/test_x.py::test_y" or names a test function sends the reader there
    defined = set()
    for f in (ROOT / "tests").glob("test_*.py"):
        defined |= set(re.findall(r"^def (test_\w+)", f.read_text(encoding="utf-8"), re.M))
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for path in set(re.findall(r"tests/test_\w+\.py", text)):
            assert (ROOT / path).is_file(), f"{page.name} cites {path}, which does not exist"
        for name in set(re.findall(r"`(?:tests/test_\w+\.py::)?(test_\w+)`", text)):
            assert name in defined, f"{page.name} cites the test {name}, which does not exist"


@pytest.mark.parametrize(
    "page", [pytest.param(p, id=p.name, marks=[pytest.mark.slow] if p.name in SLOW else []) for p in RUNNABLE])
def test_snippets_run(page, tmp_path):
    blocks = [s for s in snippets(page) if not s["skip"]]
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    run = subprocess.run([sys.executable, "-c", DRIVER], input=json.dumps(blocks), capture_output=True, text=True,
                         cwd=tmp_path, env=env, timeout=1200)
    assert run.returncode == 0, f"{page.name}: a snippet failed\n{run.stdout[-2000:]}\n{run.stderr[-4000:]}"
    assert f"snippets ok: {len(blocks)}" in run.stdout
