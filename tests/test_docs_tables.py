"""docs/experiments.md cannot drift from the code: its tables are regenerated and compared.

The tables are written by ``scripts/experiment_tables.py --all --write``; here the demo tables
and a cheap part of each parameter sweep are regenerated and compared with the committed page
within the script's tolerance (2 % on errors, torques, forces, speeds plus half a unit of the
last printed digit; saturated steps 2 % plus one step; crossed/returned/assembly modes exact).
The checker itself is tested on perturbed copies of the page, so it cannot pass vacuously.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "experiment_tables.py"


def _load():
    spec = importlib.util.spec_from_file_location("experiment_tables", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("experiment_tables", mod)
    spec.loader.exec_module(mod)
    return mod


et = _load()
PAGE = (ROOT / "docs" / "experiments.md").read_text(encoding="utf-8")


def _check(names, subset):
    diffs = []
    for name in names:
        t = et.TABLES[name]
        diffs += et.compare(t, et.read_block(PAGE, name), t.rows(subset), subset=subset)
    return diffs


# ------------------------------------------------------------------------------ the page against the code
@pytest.mark.slow
def test_demo_tables_match_the_code():
    diffs = _check(["demo", "demo_facts"], subset=False)
    assert not diffs, "docs/experiments.md drifted; run `python scripts/experiment_tables.py --all --write`:\n" + "\n".join(diffs)


@pytest.mark.slow
def test_sweep_subsets_and_blocked_run_match_the_code():
    # first duration / friction / stiffness of each sweep, the verdict rows of those settings,
    # and the paper's negative result (the 1.6 s demo with load-dependent joint friction)
    diffs = _check(["study_rigid", "study_friction", "study_elastic", "verdict", "demo_blocked"], subset=True)
    assert not diffs, "docs/experiments.md drifted; run `python scripts/experiment_tables.py --all --write`:\n" + "\n".join(diffs)


def test_every_table_of_the_script_has_a_block_on_the_page_and_every_block_a_table():
    on_page = set(re.findall(r"<!-- table:([a-z_0-9]+) begin -->", PAGE))
    assert on_page == set(et.TABLES), on_page ^ set(et.TABLES)
    for name in et.TABLES:
        assert PAGE.count(f"<!-- table:{name} begin -->") == 1 and PAGE.count(f"<!-- table:{name} end -->") == 1
        head, rows = et.parse_table(et.read_block(PAGE, name))
        assert head == [c.header for c in et.TABLES[name].columns] and rows, name


# ------------------------------------------------------------------------------ the checker
def _demo_rows():
    """The committed demo block as row dicts the Table can render (no simulation)."""
    head, rows = et.parse_table(et.read_block(PAGE, "demo"))
    return head, rows


def _fake_table(head):
    return et.Table("demo", et.TABLES["demo"].command,
                    [et.Column(h, (lambda i: (lambda r: r["cells"][i]))(i), c.kind, c.atol)
                     for i, (h, c) in enumerate(zip(head, et.TABLES["demo"].columns))], lambda s: [])


def test_checker_accepts_the_page_itself_and_rejects_perturbed_cells():
    head, rows = _demo_rows()
    table = _fake_table(head)
    block = et.read_block(PAGE, "demo")
    same = [{"cells": list(r)} for r in rows]
    assert et.compare(table, block, same) == []
    col = head.index("peak internal force (N)")
    page_value = float(rows[2][col])
    for factor, differs in ((1.01, False), (0.99, False), (1.03, True), (0.97, True)):
        pert = [{"cells": list(r)} for r in rows]
        pert[2]["cells"][col] = et.fmt_num(page_value * factor)
        diffs = et.compare(table, block, pert)
        assert bool(diffs) is differs, (factor, diffs)
        if differs:
            assert "peak internal force" in diffs[0] and rows[2][0] in diffs[0]
    # crossed / assembly modes: exact
    for name, value in (("crossed", "False"), ("assembly modes", "[-1, 1]")):
        pert = [{"cells": list(r)} for r in rows]
        pert[0]["cells"][head.index(name)] = value
        assert any(name in d for d in et.compare(table, block, pert)), name
    # saturated steps: one step of slack plus 2 %
    i = head.index("saturated steps")
    n = int(rows[0][i])
    for new, differs in ((n + 1, False), (n + 3 + int(0.02 * n), True)):
        pert = [{"cells": list(r)} for r in rows]
        pert[0]["cells"][i] = str(new)
        assert bool(et.compare(table, block, pert)) is differs, new
    # a missing row and an extra row are reported
    assert any("no run produces" in d for d in et.compare(table, block, [{"cells": list(r)} for r in rows[:-1]]))
    extra = [{"cells": list(r)} for r in rows] + [{"cells": ["new (99)"] + list(rows[0][1:])}]
    assert any("missing from the page" in d for d in et.compare(table, block, extra))


def test_number_format_and_tolerance_primitives():
    assert [et.fmt_num(v) for v in (0.31555, 8.0, 26165.9, 0.0, 1.1573e-6, 62.264, 0.5)] == \
        ["0.316", "8", "26200", "0", "1.16e-06", "62.3", "0.5"]
    assert et._half_unit("0.316") == pytest.approx(5e-4) and et._half_unit("26200") == pytest.approx(0.5)
    assert et._half_unit("1.16e-06") == pytest.approx(5e-9)
    # near zero the printed precision decides: 0 on the page and 0.0004 now is within half a unit of '0.000'
    assert not et.cell_differs("rel", "0.000", "0.0004") and et.cell_differs("rel", "0", "0.6")
    assert et.cell_differs("exact", "True", "False") and not et.cell_differs("rel", "[-1, 2]", "[-1, 2]")


def test_write_block_rewrites_only_its_block(tmp_path):
    text = "a\n<!-- table:x begin -->\nold\n<!-- table:x end -->\nb\n<!-- table:y begin -->\nkeep\n<!-- table:y end -->\n"
    new = et.write_block(text, "x", "new\nlines")
    assert et.read_block(new, "x") == "new\nlines" and et.read_block(new, "y") == "keep"
    assert new.startswith("a\n") and "\nb\n" in new
    with pytest.raises(SystemExit, match="no markers for table 'z'"):
        et.write_block(text, "z", "body")


@pytest.mark.slow
def test_check_mode_exits_1_with_a_diff_summary_on_a_drifted_page(tmp_path):
    # the rrr table is the cheapest run; change its final error by a factor 10 on a copy of the page
    block = et.read_block(PAGE, "rrr")
    head, rows = et.parse_table(block)
    i = head.index("final error (rad)")
    bad_row = "| " + " | ".join(c if k != i else et.fmt_num(10 * float(c)) for k, c in enumerate(rows[0])) + " |"
    good_row = "| " + " | ".join(rows[0]) + " |"
    assert good_row in PAGE
    page = tmp_path / "experiments.md"
    page.write_text(PAGE.replace(good_row, bad_row), encoding="utf-8")
    run = subprocess.run([sys.executable, str(SCRIPT), "--check", "--tables", "rrr", "--page", str(page)],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 1, run.stderr[-2000:]
    assert "rrr [overconstraint_free (27)] final error (rad)" in run.stdout and "Traceback" not in run.stderr
    assert "1 difference(s) beyond tolerance" in run.stderr


def test_each_source_command_parses_to_the_options_the_script_runs():
    import inspect
    import shlex

    from parallel_ctc.cli import build_parser
    from parallel_ctc.experiments import overconstraint_study

    study_defaults = {k: p.default for k, p in inspect.signature(overconstraint_study).parameters.items()
                      if p.default is not inspect.Parameter.empty}
    checked = 0
    for name, t in et.TABLES.items():
        if not t.command.startswith("parallel-ctc"):
            assert t.options is None, name
            continue
        args = vars(build_parser().parse_args(shlex.split(t.command)[1:]))
        sub = shlex.split(t.command)[1]
        if sub == "study":
            # every sweep parameter the CLI passes on: the table's option, else the function's default
            for key in ("durations", "frictions", "pin_radius", "eta_scales", "stiffnesses", "damping_ratio"):
                want = t.options.get(key, study_defaults[key])
                got = args[key]
                assert (list(got) if isinstance(got, (list, tuple)) else got) == \
                    (list(want) if isinstance(want, (list, tuple)) else want), (name, key, got, want)
        else:
            assert sub == "demo", name
            for key, want in t.options.items():
                assert args[key] == want, (name, key, args[key], want)
            assert args.get("closure_stiffness") is None
        checked += 1
    assert checked == 7
