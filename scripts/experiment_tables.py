#!/usr/bin/env python3
"""Regenerate (or check) the tables of docs/experiments.md from the runs that produce them.

Every table of the page sits between two marker comments,
``<!-- table:NAME begin -->`` and ``<!-- table:NAME end -->``; the first line of each
block names the command that produces the same numbers. This script runs the same
functions as those commands (:func:`parallel_ctc.experiments.paper_experiment` behind
``parallel-ctc demo``, :func:`parallel_ctc.experiments.overconstraint_study` behind
``parallel-ctc study overconstraint``) and then

- prints the tables (no option);
- ``--write``: rewrites the blocks in place;
- ``--check``: compares the committed page with the runs and exits with status 1 and a
  list of the cells that differ beyond tolerance (status 0 when everything matches).

Tolerance of ``--check`` (:data:`REL_TOL`): measured quantities (errors, torques, forces,
speeds, accelerations, distances, residuals) may differ by 2 % of the page value plus
half a unit of the last printed digit (the page rounds to 3 significant figures), the
estimate error also 0.01 mm (it is round-off with exact encoders); saturated-step counts
by 2 % plus one step; everything else (crossed, returned, assembly modes, controller,
eta, the row's setting, the outcome phrases) must match exactly.

The parameter sweeps (``study_*``, ``verdict`` and ``where`` tables, about 3 minutes
together on the project machine) run only with ``--all`` or when named with ``--tables``;
without them the script regenerates the demo tables, the 1.6 s blocked run and the 3-RRR
crossing (about 15 s). ``--subset`` runs only a cheap part of each sweep (its first
duration, friction and stiffness) and checks those rows (``where`` groups whole sweeps
and is skipped); ``tests/test_docs_tables.py`` does the same.

Usage (from the repository root)::

    python scripts/experiment_tables.py                 # print the demo tables
    python scripts/experiment_tables.py --all --write   # regenerate the whole page
    python scripts/experiment_tables.py --check         # exit 1 if the demo tables drifted
    python scripts/experiment_tables.py --all --check --subset
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "experiments.md"

#: relative tolerance of ``--check`` on measured quantities
REL_TOL = 0.02
#: absolute slack of ``--check`` on saturated-step counts (steps), on top of REL_TOL
COUNT_SLACK = 1

EQ = {"ctc": "ctc (20)", "multi_model": "multi_model (24)", "overconstraint_free": "overconstraint_free (27)",
      "overconstraint_eta": "overconstraint_eta (27)+(I-G)eta"}


# ------------------------------------------------------------------------------ formatting
def fmt_num(v) -> str:
    """3 significant figures, no trailing zeros: 0.316, 8, 26200; exponent form below 1e-3 and from 1e6."""
    if v is None:
        return "-"
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    if v == 0:
        return "0"
    if 1e-3 <= abs(v) < 1e6:
        digits = 2 - int(math.floor(math.log10(abs(v))))
        r = round(v, digits)
        if digits <= 0:
            return str(int(r))
        s = f"{r:.{digits}f}"
        return s.rstrip("0").rstrip(".")
    return f"{v:.3g}"


def fmt_eta(e) -> str:
    return "-" if e is None else "[" + ", ".join(fmt_num(x) for x in e) + "]"


def fmt_k(k) -> str:
    return "rigid" if not k else f"{k:.0e}".replace("e+0", "e").replace("e+", "e")


@dataclass
class Column:
    """One column: header, how to get the cell text from a row dict, and how --check compares it.

    kind: 'key' (exact, identifies the row), 'exact', 'rel' (REL_TOL + half a printed digit)
    or 'count' (REL_TOL + COUNT_SLACK).
    """

    header: str
    get: Callable[[dict], str]
    kind: str = "rel"
    atol: float = 0.0  # absolute slack on top of REL_TOL (quantities that are zero up to round-off)


def col(header, key, kind="rel", fmt=fmt_num, atol=0.0) -> Column:
    return Column(header, lambda r: fmt(r[key]), kind, atol)


def _mm(v):
    return fmt_num(None if v is None else 1e3 * v)


RUN_COLUMNS = [
    col("crossed", "crossed", "exact", str),
    col("plant crossed", "plant_crossed", "exact", str),
    col("returned", "returned", "exact", str),
    col("assembly modes", "assembly_modes", "exact", str),
    col("max error (deg)", "max_error_deg"),
    col("max torque (N m)", "max_torque"),
    col("max commanded torque (N m)", "max_commanded_torque"),
    col("saturated steps", "saturated_steps", "count", str),
    col("peak internal force (N)", "peak_internal_force"),
    col("estimator mode mismatch steps", "estimator_mode_mismatch_steps", "count", str),
    col("max estimate error (mm)", "max_estimate_error", fmt=_mm, atol=0.01),
]

STUDY_COLUMNS = [
    col("duration (s)", "duration_s", "key"),
    col("crossing speed (m/s)", "crossing_speed_m_s"),
    col("mu", "passive_friction_mu", "key"),
    col("controller", "controller", "key", str),
    col("eta (N m)", "eta", "key", fmt_eta),
    *[c for c in RUN_COLUMNS if c.header != "max commanded torque (N m)"],
]


# ------------------------------------------------------------------------------ runs
_ROBOT = None
_DEMO_CACHE: dict = {}


def robot():
    global _ROBOT
    if _ROBOT is None:
        from parallel_ctc import load_robot

        _ROBOT = load_robot("fivebar")
    return _ROBOT


def demo_runs(duration=0.8, plant_friction=0.0, pin_radius=0.005):
    """What ``parallel-ctc demo fivebar [--duration D --plant-friction MU --pin-radius R]`` runs
    (memoised): (plan, {controller: SimulationResult})."""
    key = (duration, plant_friction, pin_radius)
    if key not in _DEMO_CACHE:
        from dataclasses import replace

        from parallel_ctc.experiments import DEMO_PLANT, paper_experiment

        plant = replace(DEMO_PLANT, passive_friction=plant_friction, pin_radius=pin_radius)
        plan, _, results = paper_experiment(robot(), duration=duration, plant=plant)
        _DEMO_CACHE[key] = (plan, results)
    return _DEMO_CACHE[key]


def demo_rows(duration=0.8, plant_friction=0.0, pin_radius=0.005):
    plan, results = demo_runs(duration, plant_friction, pin_radius)
    y_s = float(plan.info["crossing_points"][0][1])
    rows = []
    for name, res in results.items():
        s = res.summary(res.meta["targets"])
        s["name"] = EQ.get(name, name)
        s["final_offset_mm"] = 1e3 * (float(res.platform[-1][1]) - y_s)
        s["final_delta"] = float(res.delta[-1])
        rows.append(s)
    return rows


def demo_facts_rows():
    plan, results = demo_runs(**DEMO)
    cp = plan.info["crossing_points"][0]
    drift = max(float(r.summary(r.meta["targets"])["max_closure_residual"]) for r in results.values())
    return [
        {"quantity": "crossing point (m)", "value": "(" + ", ".join(f"{v:.10f}".rstrip("0").rstrip(".") for v in cp) + ")", "kind": "rel"},
        {"quantity": "crossing speed (m/s)", "value": fmt_num(np.linalg.norm(plan.info["crossing_velocity"][0])), "kind": "rel"},
        {"quantity": "peak platform acceleration (m/s^2)", "value": fmt_num(plan.info["peak_acceleration"]), "kind": "rel"},
        {"quantity": "max closure drift after projection, four controllers (m)", "value": fmt_num(drift), "kind": "rel"},
    ]


_STUDY_CACHE: dict = {}


def study_rows(subset=False, **kwargs):
    """What ``parallel-ctc study overconstraint`` runs with these options (memoised); ``subset``:
    only the first duration, friction and stiffness of each list (a cheap part of the sweep)."""
    from parallel_ctc.experiments import overconstraint_study

    if subset:
        kwargs = {k: (v[:1] if k in ("durations", "frictions", "stiffnesses") else v) for k, v in kwargs.items()}
    key = tuple(sorted(kwargs.items()))
    if key not in _STUDY_CACHE:
        _STUDY_CACHE[key] = overconstraint_study(robot(), **kwargs)
    return [dict(r) for r in _STUDY_CACHE[key]]


RIGID = dict(durations=(0.8, 1.6, 2.4), frictions=(0.0, 0.2), pin_radius=0.005)
ETA_SCALES = dict(durations=(0.8, 2.4), frictions=(0.0,), eta_scales=(2.0, 4.0))
ELASTIC = dict(durations=(0.8, 2.4), frictions=(0.0,), stiffnesses=(1e7, 1e6, 3e5, 1e5))
FRICTION = dict(durations=(0.8, 1.6, 2.4), frictions=(0.3, 0.5), pin_radius=0.01)
DEMO = dict(duration=0.8, plant_friction=0.0, pin_radius=0.005)
BLOCKED = dict(duration=1.6, plant_friction=0.5, pin_radius=0.01)


def outcome(r) -> str:
    """One-phrase outcome of a run (the verdict table)."""
    if r["returned"]:
        return "crosses, returns"
    if r["crossed"]:
        return "crosses, not back within 2 mm"
    if r.get("failure"):
        return "stopped (run failed)"
    if r.get("plant_crossed"):
        return "plant crosses, estimated mode wrong"
    return f"blocked, modes {r['assembly_modes']}"


def verdict_rows(subset=False):
    """Per setting of the three sweeps: the outcome of (27) and of (27) + eta, both signs."""
    rows = []
    for plant, kw in (("rigid", RIGID), ("elastic", ELASTIC), ("friction", FRICTION)):
        runs = study_rows(subset, **kw)
        r_pin = kw.get("pin_radius", 0.005)
        settings = []
        for r in runs:
            s = (r["duration_s"], r["passive_friction_mu"], r.get("closure_stiffness"))
            if s not in settings:
                settings.append(s)
        for T, mu, k in settings:
            sel = [r for r in runs if (r["duration_s"], r["passive_friction_mu"], r.get("closure_stiffness")) == (T, mu, k)]
            by = {(r["controller"], fmt_eta(r["eta"])): outcome(r) for r in sel}
            label = (f"elastic k = {fmt_k(k)} N/m" if k else
                     (f"mu r = {fmt_num(1e3 * mu * r_pin)} mm (mu = {fmt_num(mu)}, r = {fmt_num(1e3 * r_pin)} mm)"
                      if mu else "rigid, frictionless"))
            rows.append({"plant": label, "duration_s": T, "free": by.get(("overconstraint_free", "-"), "-"),
                         "eta_m": by.get(("overconstraint_eta", "[-2, 2]"), "-"),
                         "eta_p": by.get(("overconstraint_eta", "[2, -2]"), "-")})
    return rows


def _bold_blocked(rows):
    """Mark the (27)+eta rows that did not cross where (27) crossed with the same setting."""
    free = {(r["duration_s"], r["passive_friction_mu"], r.get("closure_stiffness")): r["crossed"]
            for r in rows if r["controller"] == "overconstraint_free"}
    for r in rows:
        r["_bold"] = (r["controller"] == "overconstraint_eta" and not r["crossed"]
                      and free.get((r["duration_s"], r["passive_friction_mu"], r.get("closure_stiffness")), False))
    return rows


def rrr_rows():
    """The 3-RRR crossing of tests/test_experiments.py::test_3rrr_crossing_with_overconstraint_free_control."""
    import parallel_ctc as pc
    from parallel_ctc.control import ControllerConfig, Reference, make_controller
    from parallel_ctc.planning import plan_crossing
    from parallel_ctc.simulation import PlantConfig, simulate

    r3 = pc.load_robot("3rrr")
    plan = plan_crossing(r3, [(0.0, [0, 0, 0.3], "rest"), (0.6, [0, 0, 0.64], "cross"), (1.2, [0, 0, 0.95], "rest")])
    js = plan.sample(np.arange(0, 1.2 + 1e-9, 1e-3))
    ctrl = make_controller("overconstraint_free", r3, Reference.from_joint_trajectory(js),
                           ControllerConfig.critically_damped(3, 40.0))
    res = simulate(r3, ctrl, js, config=PlantConfig(), targets=[(1.2, [0, 0, 0.95])])
    s = res.summary(res.meta["targets"])
    s["name"] = EQ["overconstraint_free"]
    s["crossing_theta"] = float(plan.info["crossing_points"][0][2])
    s["criterion"] = plan.criterion_mode
    return [s]


def where_rows(subset=False):
    """The settings of the verdict table grouped by how (27) and (27) + eta compare."""
    groups = {}
    order = ["(27) crosses and returns, (27) + eta does not", "(27) and both (27) + eta cross and return",
             "(27) + eta crosses and returns, (27) does not", "none of the three crosses and returns",
             "other combinations"]
    for r in verdict_rows(subset):
        ok = {k: r[k] == "crosses, returns" for k in ("free", "eta_m", "eta_p")}
        where = f"{r['plant']}, {fmt_num(r['duration_s'])} s"
        if ok["free"] and not (ok["eta_m"] and ok["eta_p"]):
            fails = [f"{e}: {r[k]}" for e, k in (("[-2, 2]", "eta_m"), ("[2, -2]", "eta_p")) if not ok[k]]
            g, where = order[0], where + f" (eta = {'; '.join(fails)})"
        elif all(ok.values()):
            g = order[1]
        elif not ok["free"] and (ok["eta_m"] or ok["eta_p"]):
            g = order[2]
        elif not any(ok.values()):
            g, where = order[3], where + f" ({r['free']})"
        else:
            g = order[4]
        groups.setdefault(g, []).append(where)
    return [{"outcome": g, "settings": "; ".join(groups[g])} for g in order if g in groups]


# ------------------------------------------------------------------------------ tables
@dataclass
class Table:
    name: str
    command: str
    columns: list
    rows: Callable  # rows(subset: bool) -> list of dicts
    slow: bool = False
    note: str = ""
    subset_ok: bool = True  # False: a subset of the runs cannot be compared with the page (grouped rows)
    #: the options the runs use, by the CLI's argument names (``command`` must parse to them)
    options: dict | None = None

    def render(self, rows) -> str:
        src = f"`{self.command}`" if self.command.startswith(("parallel-ctc", "pytest")) else self.command
        lines = [f"Source: {src}" + (f" ({self.note})" if self.note else ""), ""]
        lines.append("| " + " | ".join(c.header for c in self.columns) + " |")
        lines.append("|" + "---|" * len(self.columns))
        for r in rows:
            cells = [c.get(r) for c in self.columns]
            if r.get("_bold"):
                cells = [f"**{x}**" for x in cells]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)


def _facts_columns():
    return [Column("quantity", lambda r: r["quantity"], "key"), Column("value", lambda r: r["value"], "rel")]


DEMO_COLUMNS = [col("controller", "name", "key", str), *RUN_COLUMNS]
BLOCKED_COLUMNS = DEMO_COLUMNS + [col("final y - y_s (mm)", "final_offset_mm"), col("final delta", "final_delta")]
ELASTIC_COLUMNS = STUDY_COLUMNS[:3] + [col("closure stiffness k (N/m)", "closure_stiffness", "key", fmt_k)] + STUDY_COLUMNS[3:]
ETA_SCALE_COLUMNS = STUDY_COLUMNS + [col("saturated time (s)", "saturated_time_s")]

STUDY = "parallel-ctc study overconstraint"

TABLES = {t.name: t for t in [
    Table("demo_facts", "parallel-ctc demo fivebar --json", _facts_columns(), lambda subset: demo_facts_rows(),
          options=DEMO),
    Table("demo", "parallel-ctc demo fivebar", DEMO_COLUMNS, lambda subset: demo_rows(**DEMO), options=DEMO),
    Table("study_rigid", f"{STUDY} --markdown", STUDY_COLUMNS, lambda subset: study_rows(subset, **RIGID), slow=True,
          options=RIGID),
    Table("study_eta_scales", f"{STUDY} --durations 0.8 2.4 --frictions 0 --eta-scales 2 4 --markdown",
          ETA_SCALE_COLUMNS,
          lambda subset: [dict(r, saturated_time_s=r["saturated_steps"] * 1e-3) for r in study_rows(
              subset, **ETA_SCALES)],
          slow=True, note="1 ms control period: saturated time = saturated steps x 1 ms", options=ETA_SCALES),
    Table("study_elastic", f"{STUDY} --durations 0.8 2.4 --frictions 0 --stiffnesses 1e7 1e6 3e5 1e5 --markdown",
          ELASTIC_COLUMNS,
          lambda subset: study_rows(subset, **ELASTIC),
          slow=True, options=ELASTIC),
    Table("study_friction", f"{STUDY} --frictions 0.3 0.5 --pin-radius 0.01 --markdown", STUDY_COLUMNS,
          lambda subset: _bold_blocked(study_rows(subset, **FRICTION)),
          slow=True, note="bold: (27) + eta did not cross where (27) crossed with the same setting", options=FRICTION),
    Table("verdict", "the study_rigid, study_elastic and study_friction tables above",
          [col("plant", "plant", "key", str), col("duration (s)", "duration_s", "key"),
           col("(27)", "free", "exact", str), col("(27) + [-2, 2]", "eta_m", "exact", str),
           col("(27) + [2, -2]", "eta_p", "exact", str)],
          verdict_rows, slow=True, note="same runs; eta in N m"),
    Table("where", "the verdict table above", [col("outcome", "outcome", "key", str), col("settings", "settings", "exact", str)],
          where_rows, slow=True, subset_ok=False),
    Table("demo_blocked", "parallel-ctc demo fivebar --duration 1.6 --plant-friction 0.5 --pin-radius 0.01",
          BLOCKED_COLUMNS, lambda subset: demo_rows(**BLOCKED), options=BLOCKED),
    Table("rrr", "pytest tests/test_experiments.py::test_3rrr_crossing_with_overconstraint_free_control",
          [col("controller", "name", "key", str), col("criterion", "criterion", "exact", str),
           col("crossing theta (rad)", "crossing_theta", fmt=lambda v: f"{v:.4f}"), col("crossed", "crossed", "exact", str),
           col("assembly modes", "assembly_modes", "exact", str), col("final error (m)", "final_error_m", atol=1e-9),
           col("final error (rad)", "final_error_rad"),
           col("max torque (N m)", "max_torque"), col("peak internal force (N)", "peak_internal_force")],
          lambda subset: rrr_rows(), note="the same run as that test"),
]}


# ------------------------------------------------------------------------------ page I/O
def _markers(name):
    return f"<!-- table:{name} begin -->", f"<!-- table:{name} end -->"


def read_block(text: str, name: str) -> str | None:
    b, e = _markers(name)
    m = re.search(re.escape(b) + r"\n(.*?)\n?" + re.escape(e), text, flags=re.S)
    return None if m is None else m.group(1).strip("\n")


def write_block(text: str, name: str, body: str) -> str:
    b, e = _markers(name)
    pat = re.compile(re.escape(b) + r".*?" + re.escape(e), flags=re.S)
    if not pat.search(text):
        raise SystemExit(f"docs/experiments.md has no markers for table '{name}': add '{b}' and '{e}' where it goes")
    return pat.sub(lambda _: f"{b}\n{body}\n{e}", text, count=1)


def parse_table(block: str):
    """(header cells, list of row cells) of the Markdown table in a block; '**' stripped."""
    lines = [ln.strip() for ln in block.splitlines() if ln.strip().startswith("|")]
    split = [[c.strip().strip("*").strip() for c in ln.strip("|").split("|")] for ln in lines]
    if len(split) < 2:
        return [], []
    return split[0], split[2:]


_NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _numbers(s):
    return [float(x) for x in _NUM.findall(s)]


def _half_unit(s: str) -> float:
    """Half a unit of the last printed digit of a number written as s."""
    m = re.fullmatch(r"[-+]?(\d*)(?:\.(\d+))?(?:[eE]([-+]?\d+))?", s)
    if not m:
        return 0.0
    dec = len(m.group(2) or "")
    exp = int(m.group(3) or 0)
    return 0.5 * 10.0 ** (exp - dec)


def cell_differs(kind: str, page: str, now: str, atol: float = 0.0) -> bool:
    if kind in ("key", "exact") or page == now:
        return page != now
    a, b = _numbers(page), _numbers(now)
    if len(a) != len(b) or not a:
        return True
    toks = _NUM.findall(page)
    for x, y, tok in zip(a, b, toks):
        slack = REL_TOL * abs(x) + (COUNT_SLACK if kind == "count" else max(_half_unit(tok), atol))
        if abs(x - y) > slack:
            return True
    return False


def compare(table: Table, block: str | None, rows, subset=False) -> list[str]:
    """Cells of the committed block that differ from the rows beyond tolerance (messages)."""
    if block is None:
        return [f"{table.name}: no '<!-- table:{table.name} begin/end -->' block in docs/experiments.md"]
    fresh = table.render(rows)
    diffs = []
    src_page = block.splitlines()[0] if block else ""
    if src_page != fresh.splitlines()[0]:
        diffs.append(f"{table.name}: source line differs: page '{src_page[:120]}', now '{fresh.splitlines()[0][:120]}'")
    head_p, rows_p = parse_table(block)
    head_n, rows_n = parse_table(fresh)
    if head_p != head_n:
        return diffs + [f"{table.name}: header differs: page {head_p}, now {head_n}"]
    keys = [i for i, c in enumerate(table.columns) if c.kind == "key"]
    page_by_key = {tuple(r[i] for i in keys): r for r in rows_p if len(r) == len(head_p)}
    seen = set()
    for rn in rows_n:
        k = tuple(rn[i] for i in keys)
        seen.add(k)
        rp = page_by_key.get(k)
        label = ", ".join(rn[i] for i in keys)
        if rp is None:
            diffs.append(f"{table.name} [{label}]: row missing from the page")
            continue
        for c, p, n in zip(table.columns, rp, rn):
            if cell_differs(c.kind, p, n, c.atol):
                diffs.append(f"{table.name} [{label}] {c.header}: page {p[:40]}, now {n[:40]}")
    if not subset:
        for k in page_by_key:
            if k not in seen:
                diffs.append(f"{table.name} [{', '.join(k)}]: row on the page that no run produces")
        if len(rows_p) != len(rows_n) or [tuple(r[i] for i in keys) for r in rows_p] != [tuple(r[i] for i in keys) for r in rows_n]:
            if not any("row" in d for d in diffs):
                diffs.append(f"{table.name}: row order differs")
    return diffs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--write", action="store_true", help="rewrite the tables of docs/experiments.md in place")
    g.add_argument("--check", action="store_true", help="exit 1 if the committed tables differ beyond tolerance")
    p.add_argument("--all", action="store_true", help="include the parameter sweeps (about 2 minutes)")
    p.add_argument("--subset", action="store_true", help="only a cheap part of each sweep (with --check)")
    p.add_argument("--tables", nargs="+", choices=sorted(TABLES), help="only these tables")
    p.add_argument("--page", default=str(PAGE), help="the page (default docs/experiments.md)")
    args = p.parse_args(argv)
    if args.subset and args.write:
        p.error("--subset regenerates only part of the sweeps: use it with --check, not --write")
    names = args.tables or [n for n, t in TABLES.items() if args.all or not t.slow]
    page = Path(args.page)
    text = page.read_text(encoding="utf-8")
    diffs = []
    skipped = 0
    for name in names:
        t = TABLES[name]
        if args.subset and not t.subset_ok:
            print(f"[{name}] skipped: it groups the whole sweep, a subset cannot be compared", file=sys.stderr)
            skipped += 1
            continue
        print(f"[{name}] {t.command}", file=sys.stderr, flush=True)
        rows = t.rows(args.subset)
        if args.write:
            text = write_block(text, name, t.render(rows))
        elif args.check:
            diffs += compare(t, read_block(text, name), rows, subset=args.subset)
        else:
            print(f"<!-- table:{name} -->\n{t.render(rows)}\n")
    if args.write:
        tmp = page.with_suffix(".md.tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(page)
        print(f"wrote {len(names)} tables to {page}", file=sys.stderr)
    if args.check:
        for d in diffs:
            print(d)
        print(f"{len(diffs)} difference(s) beyond tolerance in {len(names) - skipped} table(s)", file=sys.stderr)
        return 1 if diffs else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
