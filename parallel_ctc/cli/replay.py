"""``replay ROBOT --log FILE``: a recorded run's actuated positions through the platform estimator, offline."""

from __future__ import annotations

import json
from pathlib import Path

from .._json import jsonable
from .common import _print_json, check_output_dir, command, publish, staging

#: a replay longer than this (samples) reports its progress on stderr
PROGRESS_SAMPLES = 60_000


def _setup(p):
    from ..replay import VELOCITY_SOURCES

    p.add_argument("robot", help="robot name or path (closure .yaml / .urdf / MuJoCo .xml)")
    p.add_argument("--log", required=True, metavar="FILE",
                   help="run log (.csv or .npz: t, q:<joint> per actuated joint, optionally qd:, tau:; docs/logs.md)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="folder for replay.csv (per sample), summary.json, path.png and delta.png")
    p.add_argument("--json", action="store_true",
                   help="print JSON (keys robot, log, units, summary, samples: one entry per log row, files)")
    p.add_argument("--velocity", choices=VELOCITY_SOURCES, default="auto",
                   help="actuated velocities: the log's qd: columns (log), the backward difference of q (difference), "
                        "or the log's when it has them (auto)")
    p.add_argument("--assembly-mode", type=int, choices=[-1, 1], default=None,
                   help="assembly mode (sign of det J_inv) at the first sample (default: the forward geometric model's "
                        "solution reached from the robot's reference configuration)")


def _write_outputs(robot, res, out: Path) -> list[Path]:
    """replay.csv, summary.json, path.png, delta.png into ``out``, all or none (a staging folder)."""
    with staging(out) as stage:
        res.write_csv(stage / "replay.csv")
        (stage / "summary.json").write_text(json.dumps(jsonable({"robot": robot.name, "summary": res.summary(),
                                                                 "meta": res.meta}), indent=2, allow_nan=False),
                                            encoding="utf-8")
        res.plot_path(robot, stage / "path.png")
        res.plot_delta(stage / "delta.png")
        return publish(stage, Path(out))


def _lines(res) -> list[str]:
    s = res.summary()
    lines = [f"{s['samples']} samples over {s['duration_s']:.6g} s (period {s['period_s'] * 1e3:.4g} ms), velocities: "
             f"{s['velocity_source']}",
             f"assembly modes: {s['assembly_modes']}"]
    for k, c in enumerate(s["crossings"], 1):
        lines.append(f"crossing {k} at t = {c['t']:.6g} s: assembly mode {c['from']:+d} -> {c['to']:+d} "
                     f"(sample {c['index']})")
    if not s["crossings"]:
        lines.append("no assembly-mode change")
    for iv in s["lost_confidence"]:
        lines.append(f"lost confidence (pose along t_s dead-reckoned) from t = {iv['start']:.6g} s to {iv['end']:.6g} s: "
                     f"{iv['samples']} samples, encoders' weight down to {iv['min_observed']:.3g}, "
                     f"residual up to {iv['max_residual']:.3g} m")
    lines.append(f"confident samples: {100 * s['confident_fraction']:.1f} %; largest estimator residual "
                 f"{s['max_residual']:.3g} m; smallest |delta| {s['min_abs_delta']:.3g}")
    return lines


@command("replay", "replay a run log through the platform estimator: per sample the platform pose, delta, sigma, "
                   "assembly mode; the crossings and their instants")(_setup)
def _replay(args) -> int:
    from .. import load_robot
    from ..logs import read_log
    from ..replay import replay_log

    out = check_output_dir(args.out) if args.out else None  # before any work
    robot = load_robot(args.robot, backend=args.backend)
    log = read_log(args.log, robot)
    progress = None
    if log.n_samples > PROGRESS_SAMPLES:
        from ..progress import Progress

        progress = Progress(log.n_samples, "replay", unit="sample")
    try:
        res = replay_log(robot, log, velocity=args.velocity, assembly_mode=args.assembly_mode, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    files = _write_outputs(robot, res, out) if out is not None else []
    if args.json:
        _print_json({"robot": robot.name, "log": str(args.log), "units": res.units(), "summary": res.summary(),
                     "samples": res.samples(), "files": [str(f) for f in files]})
        return 0
    print(f"robot {robot.name}, log {args.log}")
    for line in _lines(res):
        print(line)
    for f in files:
        print(f"wrote {f}")
    return 0
