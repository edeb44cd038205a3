"""Sphinx configuration: the Markdown pages of docs/ (MyST) and an API reference from the docstrings.

Build (warnings are errors): ``sphinx-build -W -b html docs <out>`` or ``.ci/docs <out>``.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
# the reference documents the pure-Python kernels; importing must never compile anything
os.environ.setdefault("PARALLEL_CTC_NATIVE", "off")

project = "parallel_ctc"
author = "parallel_ctc developers"
copyright = "parallel_ctc developers"

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.viewcode"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "img/*.md"]
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
# links to files outside docs/ (README, robots/, scripts/) are plain links on the site
suppress_warnings = ["myst.xref_missing"]

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_mock_imports = ["meshcat", "mujoco"]

html_theme = "alabaster"


# The docstrings are plain text with the paper's notation: |delta| is an absolute value, not a
# reStructuredText substitution, and fn(*args, **kwargs) is a call, not emphasis. Escape both
# outside inline literals and roles before docutils reads them.
_LITERAL = re.compile(r"(``.+?``|:[a-z:]+:`[^`]+`|`[^`]+`)")
_STAR_ARGS = re.compile(r"(?<=[(\[])\*\*?|(?<=, )\*\*?(?=[A-Za-z_])")


def _escape_plain_text(line: str) -> str:
    parts = _LITERAL.split(line)
    for i in range(0, len(parts), 2):  # even items lie outside literals
        text = parts[i].replace("|", "\\|")
        parts[i] = _STAR_ARGS.sub(lambda m: "\\*" * len(m.group(0)), text)
    return "".join(parts)


def _process_docstring(app, what, name, obj, options, lines):
    lines[:] = [_escape_plain_text(line) for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _process_docstring)
    return {"parallel_read_safe": True}
html_static_path: list[str] = []
html_title = "parallel_ctc"
