"""Figures of an identification: measured vs predicted torques, and the residuals."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_identification"]


def plot_identification(ident, path) -> None:
    """Two columns per actuated joint row: measured and predicted torque against time (the validation
    log when there is one, else the identification log) and their difference. Writes a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robot = ident.robot
    if ident.validation is not None:
        v = ident.validation
        t, meas, pred, title = v.t, v.measured, v.predicted, "validation log"
    else:
        obs = ident.observations
        t = obs.t
        meas = np.where(obs.mask, obs.tau, np.nan)
        pred = obs.full(ident.base.columns(obs.W) @ ident.estimate.beta) + obs.tau_known
        title = "identification log"
    n = robot.n
    # the excluded samples (Type-2 band, slow) leave gaps: the model's line is broken there
    gap = np.flatnonzero(np.diff(t) > 1.5 * np.median(np.diff(t))) + 1 if len(t) > 2 else np.zeros(0, dtype=int)
    t_line = np.insert(t, gap, np.nan)
    pred_line = np.insert(pred, gap, np.nan, axis=0)
    fig, axes = plt.subplots(n, 2, figsize=(11, 2.2 * n + 0.6), squeeze=False, sharex=True)
    for j, name in enumerate(robot.actuated_joints):
        unit = "N" if robot.actuated_is_prismatic[j] else "N m"
        ax = axes[j, 0]
        ax.plot(t, meas[:, j], ".", ms=2, label="measured (filtered)")
        ax.plot(t_line, pred_line[:, j], "-", lw=0.8, label="identified model")
        ax.set_ylabel(f"{name} [{unit}]")
        ax = axes[j, 1]
        ax.plot(t, meas[:, j] - pred[:, j], ".", ms=2, color="C3")
        rms = float(np.sqrt(np.nanmean((meas[:, j] - pred[:, j]) ** 2)))
        ax.set_ylabel(f"residual [{unit}]")
        ax.set_title(f"RMS {rms:.3g} {unit}", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    axes[0, 0].set_title(f"{robot.name}: torques on the {title}", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
