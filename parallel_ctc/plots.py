"""Matplotlib figures of simulation results (headless: the Agg backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_run(res, path=None, title=None):
    """Input torques and joint tracking errors vs time (the paper's Figs. 6 and 7)."""
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    t = res.time
    for j in range(res.tau_applied.shape[1] if len(t) else 0):
        ax[0].plot(t, res.tau_applied[:, j], label=f"tau_{j + 1} applied")
        ax[0].plot(t, res.tau_commanded[:, j], "--", lw=0.8, label=f"tau_{j + 1} commanded")
        ax[1].plot(t, np.degrees(res.error[:, j]), label=f"e_{j + 1}")
    ax[0].set_ylabel("torque [N m]")
    ax[0].legend(fontsize=7, ncol=2)
    ax[1].set_ylabel("tracking error [deg]")
    ax[1].legend(fontsize=7)
    ax[2].plot(t, res.sigma, label="sigma")
    ax[2].plot(t, np.clip(res.delta, -1, 1), label="delta (true)")
    ax[2].set_ylabel("switching")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(fontsize=7)
    fig.suptitle(title or f"{res.robot_name}: {res.controller}" + (f" (stopped: {res.failure[:60]})" if res.failure else ""))
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def plot_workspace(robot, results, path=None, locus=None, title=None):
    """Platform paths (actual and desired) over the workspace with the Type-2 locus (planar robots)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 6))
    if locus is not None:
        for seg in locus:
            ax.plot(seg[:, 0], seg[:, 1], "k-", lw=1.0)
        ax.plot([], [], "k-", lw=1.0, label="Type-2 locus")
    for res in results:
        if len(res.time):
            ax.plot(res.platform[:, 0], res.platform[:, 1], lw=1.2, label=res.controller)
    if results and len(results[0].time):
        ax.plot(results[0].platform_desired[:, 0], results[0].platform_desired[:, 1], "k--", lw=0.8, label="desired")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7)
    ax.set_title(title or f"{robot.name}: platform paths")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
