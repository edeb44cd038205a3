"""A campaign's result: the table of run records, its summary per controller (success rate with a
95 % Wilson interval) and the files written from it (CSV, plots); everything reads the table."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError
from .draws import Perturbation
from .run import RUN_KEYS

__all__ = ["CampaignResult", "plot_campaign", "wilson_interval", "perturbation_label", "MIN_PER_BIN",
           "PERTURBATION_UNITS", "success_figure", "errors_figure", "varied_keys"]

Z95 = 1.959963984540054  # standard normal quantile of 0.975
#: success-vs-parameter plots: fewest runs of one controller per bin (with fewer draws, each run is shown)
MIN_PER_BIN = 8
#: units of the Perturbation fields (the encoder's are the motors' own: rad or m)
PERTURBATION_UNITS = {"mass_spread": "relative half-width", "inertia_spread": "relative half-width",
                      "motor_friction_spread": "relative half-width", "passive_friction": "dimensionless (mu)",
                      "pin_radius": "m", "closure_stiffness": "N/m", "closure_damping": "N s/m", "omega": "rad/s",
                      "durations": "s"}
#: the drawn values' labels on the plots: (what, unit)
_DRAWN = {"duration": ("trajectory duration", "s"), "omega": ("PD bandwidth omega", "rad/s"),
          "passive_friction": ("passive-joint friction mu", "dimensionless"), "pin_radius": ("pin radius r", "m"),
          "closure_stiffness": ("closure stiffness", "N/m")}


def perturbation_label(key: str, platform_bodies=(), motor_unit: str = "rad") -> str:
    """A readable axis label of a drawn value ``key`` of a run's ``perturbation``, with its unit:
    ``mass_scale.y`` -> ``mass of body 'y' (the platform), x nominal``."""
    if key in _DRAWN:
        what, unit = _DRAWN[key]
        return f"{what} [{unit}]"
    if key in ("encoder_noise", "encoder_resolution"):
        return f"{key.replace('_', ' ')} [{motor_unit}]"
    kind, _, name = key.partition(".")
    what = {"mass_scale": "mass of body", "inertia_scale": "rotational inertia of body",
            "motor_friction_scale": "friction of motor"}.get(kind)
    if what is None or not name:
        return key
    role = " (the platform)" if name in set(platform_bodies) else ""
    return f"{what} '{name}'{role}, x nominal"


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval (lo, hi) of a success rate k/n (z = 1.96); (0, 1) when n = 0.

    (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), p = k/n.
    """
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    # at k = 0 (k = n) the low (high) bound is exactly 0 (1); the formula leaves a rounding residue
    return (0.0 if k == 0 else max(0.0, c - h)), (1.0 if k == n else min(1.0, c + h))


@dataclass
class CampaignResult:
    """A campaign's table and its summaries. ``runs``: records (:data:`RUN_KEYS`) sorted by
    (index, controller order); ``error_unit``: unit of ``max_error`` (rad or m); ``retried``:
    tasks the engine had to run twice; ``wall_time`` s (from the engine's start to the last record, plans
    excluded); ``start_time`` s: its part spent starting the engine; ``plans``: the sampled plans' info,
    one :meth:`SampledPlan.describe` dict per plan."""

    robot: str
    controllers: list
    seed: int
    engine: dict
    runs: list
    error_unit: str
    retried: int = 0
    wall_time: float = 0.0
    plans: list = field(default_factory=list)
    start_time: float = 0.0  # s of wall_time spent starting the engine (cluster, connection)
    perturbation_ranges: dict = field(default_factory=dict)  # the Perturbation the draws came from (SI units)
    platform_bodies: list = field(default_factory=list)  # bodies (joint names) that make up the platform
    #: None for a whole campaign; else the number of runs it was to have (the cluster died: ``runs``
    #: holds only those that had finished, and the JSON says ``"complete": false``)
    expected_runs: int | None = None

    @property
    def complete(self) -> bool:
        """Every run of the campaign is in ``runs`` (False when its cluster died mid-way)."""
        return self.expected_runs is None

    def engine_failures(self) -> int:
        """Runs the engine lost (``failure`` starting with ``engine:``: its task failed on the cluster
        twice), as opposed to runs that failed in their simulation (a result)."""
        return sum(1 for r in self.runs if str(r.get("failure") or "").startswith("engine:"))

    @property
    def draws(self) -> int:
        """Number of draws (each run by every controller): ``len(runs) / len(controllers)``."""
        return len({r["index"] for r in self.runs})

    def perturbation_units(self) -> dict:
        """Unit of each field of ``perturbation_ranges`` (the encoder's follow the motors: rad, m)."""
        return {k: PERTURBATION_UNITS.get(k, "") if k not in ("encoder_noise", "encoder_resolution") else self.error_unit
                for k in self.perturbation_ranges}

    def perturbation(self):
        """The :class:`~parallel_ctc.campaign.Perturbation` of the draws (from ``perturbation_ranges``)."""

        return Perturbation(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in self.perturbation_ranges.items()})

    @classmethod
    def from_json(cls, doc: dict) -> "CampaignResult":
        """A result read back from :meth:`to_json` (``campaign.json``, ``campaign --json``): runs, summary
        inputs, perturbation ranges and units; the engine's timings are not in the JSON (0)."""

        missing = [k for k in ("robot", "controllers", "seed", "runs") if k not in doc]
        if missing:
            raise InvalidInputError(f"campaign JSON lacks the key(s) {missing}; give a campaign.json written by "
                                    "parallel-ctc campaign --out (or --json)")
        return cls(robot=doc["robot"], controllers=list(doc["controllers"]), seed=int(doc["seed"]),
                   engine=dict(doc.get("engine", {})), runs=[dict(r) for r in doc["runs"]],
                   error_unit=doc.get("max_error_unit", "rad"),
                   perturbation_ranges=dict(doc.get("perturbation_ranges", {})),
                   platform_bodies=list(doc.get("platform_bodies", [])))

    def summary(self) -> dict:
        """Per controller: runs, crossed_and_returned (count), rate, rate_low, rate_high (95 % Wilson)."""
        out = {}
        for c in self.controllers:
            rows = [r for r in self.runs if r["controller"] == c]
            k = sum(1 for r in rows if r["crossed"] and r["returned"])
            lo, hi = wilson_interval(k, len(rows))
            out[c] = {"runs": len(rows), "crossed_and_returned": k, "rate": k / len(rows) if rows else 0.0,
                      "rate_low": lo, "rate_high": hi}
        return out

    def table_rows(self) -> list:
        """The human table: the summary plus worst error, runs that saturated, runs that failed."""
        rows = []
        for c, s in self.summary().items():
            mine = [r for r in self.runs if r["controller"] == c]
            errs = [r["max_error"] for r in mine if r["max_error"] is not None]
            rows.append({"controller": c, "runs": s["runs"], "crossed_and_returned": s["crossed_and_returned"],
                         "rate": s["rate"], "rate_95%": f"[{s['rate_low']:.3f}, {s['rate_high']:.3f}]",
                         f"worst_error_{self.error_unit}": max(errs) if errs else None,
                         "saturated_runs": sum(1 for r in mine if r["saturated_steps"] > 0),
                         "failed_runs": sum(1 for r in mine if r["failure"])})
        return rows

    def to_json(self) -> dict:
        """Exactly the contract of ``campaign --json`` (docs/campaigns.md)."""
        return {"robot": self.robot, "controllers": list(self.controllers), "seed": self.seed, "draws": self.draws,
                "perturbation_ranges": {k: (list(v) if isinstance(v, tuple) else v)
                                        for k, v in self.perturbation_ranges.items()},
                "perturbation_units": self.perturbation_units(), "platform_bodies": list(self.platform_bodies),
                "max_error_unit": self.error_unit,
                "engine": dict(self.engine), "runs": [{k: r[k] for k in RUN_KEYS} for r in self.runs],
                "summary": self.summary()} | ({} if self.complete else {"complete": False,
                                                                       "runs_expected": int(self.expected_runs)})

    def perturbation_keys(self) -> list:
        keys = []
        for r in self.runs:
            for k in r["perturbation"]:
                if k not in keys:
                    keys.append(k)
        return keys

    def write_csv(self, path) -> Path:
        """The per-run table as CSV: the record's keys, then one column per perturbation key."""
        keys = self.perturbation_keys()
        path = Path(path)
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            cols = [k for k in RUN_KEYS if k != "perturbation"] + ["elapsed_s"]
            w.writerow(cols + keys)
            for r in self.runs:
                w.writerow([("" if r.get(k) is None else r[k]) for k in cols]
                           + [("" if r["perturbation"].get(k) is None else r["perturbation"].get(k)) for k in keys])
        return path

    def plot(self, folder) -> list:
        """PNG plots into ``folder``: ``success_vs_KEY.png`` (rate per controller with its Wilson
        interval in bins of each perturbation that varies) and ``errors.png`` (max_error per controller)."""
        return plot_campaign(self, Path(folder))


def plot_campaign(res: CampaignResult, folder: Path) -> list:
    """PNG plots of a :class:`~parallel_ctc.campaign.CampaignResult` into ``folder``: ``success_vs_KEY.png``
    per perturbation that varies, ``errors.png``; returns the paths written. ``folder`` is made if
    it does not exist."""
    folder.mkdir(parents=True, exist_ok=True)
    import matplotlib  # here, not at import: selecting the Agg backend is for plotting only

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for key in varied_keys(res):
        fig = success_figure(res, key, plt)
        path = folder / f"success_vs_{key}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    fig = errors_figure(res, plt)
    path = folder / "errors.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def varied_keys(res: CampaignResult) -> list:
    """The perturbation keys whose drawn value differs between runs (one success plot each)."""
    return [k for k in res.perturbation_keys()
            if len({r["perturbation"].get(k) for r in res.runs if r["perturbation"]}) > 1]


def success_figure(res: CampaignResult, key: str, plt):
    """The figure of ``success_vs_KEY.png``: each controller's success against the drawn value ``key``
    (:func:`_success_against`), the axis labelled with the value's name and unit."""
    fig, ax = plt.subplots(figsize=(7.4, 4.3))
    how = _success_against(ax, res, key)
    label = perturbation_label(key, res.platform_bodies, res.error_unit)
    ax.set_xlabel(label)
    ax.set_ylim(-0.08, 1.08)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.set_title(f"{res.robot}: success against {label}\n{res.draws} draws per controller; {how}", fontsize=9)
    fig.tight_layout()
    return fig


def errors_figure(res: CampaignResult, plt):
    """The figure of ``errors.png``: one box of peak tracking errors per controller, its n on the axis, the
    title saying draws x controllers = runs."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    data = [[r["max_error"] for r in res.runs if r["controller"] == c and r["max_error"] is not None]
            for c in res.controllers]
    if any(data):
        ax.boxplot([d if d else [np.nan] for d in data], showfliers=True)
        ax.set_xticks(range(1, len(res.controllers) + 1), [f"{c}\n(n = {len(d)})" for c, d in zip(res.controllers, data)],
                      fontsize=8)
        if all(min(d) > 0 for d in data if d):
            ax.set_yscale("log")
    ax.set_ylabel(f"max tracking error [{res.error_unit}]")
    ax.set_title(f"{res.robot}: peak tracking error, one box per controller\n"
                 f"{res.draws} draws x {len(res.controllers)} controllers = {len(res.runs)} runs; n = runs in the box "
                 "(a run that raised before starting has no error)", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def _success_against(ax, res, key) -> str:
    """Draw the success of each controller against the drawn value ``key``; return how (for the title).

    With at least 2 x MIN_PER_BIN draws: quantile bins of that value holding at least MIN_PER_BIN runs of
    each controller (at most 5 bins), each bin's rate with its 95 % Wilson interval and its n written beside
    the point. With fewer draws, binning would leave bins of one or two runs whose intervals say nothing:
    each run is drawn as a point at 1 (crossed and returned) or 0, no interval.
    """
    ctrl = res.controllers
    offset = 0.03
    by_c = {c: [(r["perturbation"][key], bool(r["crossed"] and r["returned"])) for r in res.runs
                if r["controller"] == c and r["perturbation"].get(key) is not None] for c in ctrl}
    n_min = min((len(v) for v in by_c.values()), default=0)
    if n_min < 2 * MIN_PER_BIN:
        for ci, c in enumerate(ctrl):
            pts = by_c[c]
            ax.plot([v for v, _ in pts], [float(ok) + (ci - 0.5 * (len(ctrl) - 1)) * offset for _, ok in pts], "o",
                    ms=5, alpha=0.8, label=c)
        ax.set_yticks([0, 1], ["failed (0)", "crossed and\nreturned (1)"])
        ax.set_ylabel("outcome of each run")
        return (f"each run shown (fewer than {2 * MIN_PER_BIN} draws: too few to bin with >= {MIN_PER_BIN} runs per "
                "bin), points offset vertically per controller")
    vals = np.array([v for v, _ in by_c[ctrl[0]]], float)
    nb = int(min(5, n_min // MIN_PER_BIN, max(1, len(np.unique(vals)))))
    edges = np.unique(np.quantile(vals, np.linspace(0, 1, nb + 1)))
    if len(edges) < 2:  # a value with one level: no bins to draw against
        edges = np.array([vals.min(), vals.max() + 1e-12])
    width = (edges[-1] - edges[0]) / (len(edges) - 1) / (2.5 * max(1, len(ctrl)))
    smallest = None
    for ci, c in enumerate(ctrl):
        xs, ps, lo, hi, ns = [], [], [], [], []
        for b in range(len(edges) - 1):
            a, z = edges[b], edges[b + 1]
            sel = [ok for v, ok in by_c[c] if a <= v < z or (b == len(edges) - 2 and v == z)]
            if not sel:
                continue
            k = sum(sel)
            l, h = wilson_interval(k, len(sel))
            xs.append(0.5 * (a + z) + (ci - 0.5 * (len(ctrl) - 1)) * width)
            ps.append(k / len(sel))
            lo.append(k / len(sel) - l)
            hi.append(h - k / len(sel))
            ns.append(len(sel))
        smallest = min(ns + ([smallest] if smallest is not None else []))
        cont = ax.errorbar(xs, ps, yerr=[lo, hi], fmt="o-", capsize=3, label=c)
        for x, p, n in zip(xs, ps, ns):
            ax.annotate(f"n={n}", (x, p), textcoords="offset points", xytext=(3, 4), fontsize=6,
                        color=cont.lines[0].get_color())
    ax.set_ylabel("crossed and returned\n(rate per bin, 95 % Wilson)")
    return f"{len(edges) - 1} quantile bins, n = runs of the controller in the bin (>= {smallest})"
