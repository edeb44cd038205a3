"""A campaign's result: the table of run records, its summary per controller (success rate with a
95 % Wilson interval) and the files written from it (CSV, plots); everything reads the table."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .run import RUN_KEYS

__all__ = ["CampaignResult", "plot_campaign", "wilson_interval"]

Z95 = 1.959963984540054  # standard normal quantile of 0.975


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
        return {"robot": self.robot, "controllers": list(self.controllers), "seed": self.seed,
                "engine": dict(self.engine), "runs": [{k: r[k] for k in RUN_KEYS} for r in self.runs],
                "summary": self.summary()}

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
    keys = [k for k in res.perturbation_keys()
            if len({r["perturbation"].get(k) for r in res.runs if r["perturbation"]}) > 1]
    for key in keys:
        vals = np.array([r["perturbation"].get(key) for r in res.runs if r["perturbation"].get(key) is not None], float)
        nb = int(min(5, max(1, len(np.unique(vals)))))
        edges = np.unique(np.quantile(vals, np.linspace(0, 1, nb + 1)))
        if len(edges) < 2:
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        width = (edges[-1] - edges[0]) / (len(edges) - 1) / (2.5 * max(1, len(res.controllers)))
        for ci, c in enumerate(res.controllers):
            xs, ps, lo, hi = [], [], [], []
            for b in range(len(edges) - 1):
                a, z = edges[b], edges[b + 1]
                sel = [r for r in res.runs if r["controller"] == c and r["perturbation"].get(key) is not None
                       and (a <= r["perturbation"][key] < z or (b == len(edges) - 2 and r["perturbation"][key] == z))]
                if not sel:
                    continue
                k = sum(1 for r in sel if r["crossed"] and r["returned"])
                l, h = wilson_interval(k, len(sel))
                xs.append(0.5 * (a + z) + (ci - 0.5 * (len(res.controllers) - 1)) * width)
                ps.append(k / len(sel))
                lo.append(k / len(sel) - l)
                hi.append(h - k / len(sel))
            ax.errorbar(xs, ps, yerr=[lo, hi], fmt="o-", capsize=3, label=c)
        ax.set_xlabel(key)
        ax.set_ylabel("crossed and returned (rate, 95 % Wilson)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        ax.set_title(f"{res.robot}: success against {key}", fontsize=10)
        fig.tight_layout()
        path = folder / f"success_vs_{key}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    data = [[r["max_error"] for r in res.runs if r["controller"] == c and r["max_error"] is not None]
            for c in res.controllers]
    if any(data):
        ax.boxplot([d if d else [np.nan] for d in data], showfliers=True)
        ax.set_xticks(range(1, len(res.controllers) + 1), res.controllers, fontsize=8)
        if all(min(d) > 0 for d in data if d):
            ax.set_yscale("log")
    ax.set_ylabel(f"max tracking error [{res.error_unit}]")
    ax.set_title(f"{res.robot}: tracking-error distribution over {len(res.runs)} runs", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = folder / "errors.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written
