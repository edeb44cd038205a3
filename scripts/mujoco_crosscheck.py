"""The paper's experiment and the overconstraint study's key rows on both plants, side by side.

Prints the Markdown tables of the section "Cross-check on MuJoCo" of docs/experiments.md:

1. the demo (0.8 s, four controllers) on the Pinocchio plant and on MuJoCo;
2. the blocked demo (1.6 s, passive friction mu = 0.5, r = 10 mm);
3. the 3-RRR crossing of tests/test_experiments.py::test_3rrr_crossing_with_overconstraint_free_control
   ((27), criterion "wrench"), PlantConfig() against MujocoConfig();
4. the overconstraint study, (27) and (27) + eta with both signs, durations 0.8 / 1.6 / 2.4 s,
   mu = 0 and 0.2 at r = 5 mm, mu = 0.3 and 0.5 at r = 10 mm (the elastic rows have no MuJoCo
   counterpart: MuJoCo's closures are soft by its own solver).

Usage: python scripts/mujoco_crosscheck.py [--workers K] [--quick]
(--quick: tables 1-3, about 30 s; all of it about 2.5 minutes on 2 workers with the native backend)
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import parallel_ctc as pc
from parallel_ctc.experiments import DEMO_PLANT, overconstraint_study, paper_experiment
from parallel_ctc.mujoco_plant import as_mujoco_config

PLANTS = {"Pinocchio": lambda cfg: cfg, "MuJoCo": as_mujoco_config}
LABEL = {"ctc": "ctc (20)", "multi_model": "multi_model (24)", "overconstraint_free": "overconstraint_free (27)",
         "overconstraint_eta": "overconstraint_eta (27)+(I-G)eta"}


def _outcome(s) -> str:
    if s.get("failure"):
        return "stopped"
    if s["returned"]:
        return "crosses, returns"
    if s["plant_crossed"]:
        return "crosses, not back within 2 mm"
    return f"blocked, modes {s['assembly_modes']}"


def demo_rows(robot, duration=0.8, **plant):
    rows = []
    runs = {}
    for name, make in PLANTS.items():
        _, _, res = paper_experiment(robot, duration=duration, plant=make(replace(DEMO_PLANT, **plant)))
        runs[name] = {c: r.summary(r.meta["targets"]) for c, r in res.items()}
    for c in runs["Pinocchio"]:
        a, b = runs["Pinocchio"][c], runs["MuJoCo"][c]
        rows.append([LABEL[c], _outcome(a), _outcome(b), f"{a['max_error_deg']:.3g} / {b['max_error_deg']:.3g}",
                     f"{a['max_torque']:.3g} / {b['max_torque']:.3g}",
                     f"{a['max_commanded_torque']:.3g} / {b['max_commanded_torque']:.3g}",
                     f"{a['saturated_steps']} / {b['saturated_steps']}",
                     f"{a['peak_internal_force']:.3g} / {b['peak_internal_force']:.3g}",
                     f"{a['max_closure_residual']:.1e} / {b['max_closure_residual']:.1e}"])
    return rows


DEMO_HEAD = ["controller", "Pinocchio plant", "MuJoCo plant", "max error (deg)", "max torque (N m)",
             "max commanded torque (N m)", "saturated steps", "peak internal force (N)", "closure gap (m)"]


def rrr_rows():
    """The 3-RRR crossing (the run of tests/test_experiments.py) on both plants, one row per plant."""
    import numpy as np

    from parallel_ctc.control import ControllerConfig, Reference, make_controller
    from parallel_ctc.mujoco_plant import MujocoConfig
    from parallel_ctc.planning import plan_crossing
    from parallel_ctc.simulation import PlantConfig, simulate

    robot = pc.load_robot("3rrr")
    plan = plan_crossing(robot, [(0.0, [0, 0, 0.3], "rest"), (0.6, [0, 0, 0.64], "cross"), (1.2, [0, 0, 0.95], "rest")])
    js = plan.sample(np.arange(0, 1.2 + 1e-9, 1e-3))
    rows = []
    for name, cfg in (("Pinocchio", PlantConfig()), ("MuJoCo", MujocoConfig())):
        ctrl = make_controller("overconstraint_free", robot, Reference.from_joint_trajectory(js),
                               ControllerConfig.critically_damped(3, 40.0))
        res = simulate(robot, ctrl, js, config=cfg, targets=[(1.2, [0, 0, 0.95])])
        s = res.summary(res.meta["targets"])
        rows.append([name, s["crossed"], s["returned"], s["assembly_modes"], f"{s['final_error_m']:.3g}", f"{s['final_error_rad']:.3g}",
                     f"{s['max_torque']:.3g}", f"{s['peak_internal_force']:.3g}", f"{s['max_closure_residual']:.1e}"])
    return rows


RRR_HEAD = ["plant", "crossed", "returned", "assembly modes", "final error (m)", "final error (rad)", "max torque (N m)",
            "peak internal force (N)", "closure gap (m)"]


def study_rows(robot, engine_factory):
    settings = [((0.8, 1.6, 2.4), (0.0, 0.2), 0.005), ((0.8, 1.6, 2.4), (0.3, 0.5), 0.01)]
    out = {}
    for name, make in PLANTS.items():
        rows = []
        for durations, frictions, r in settings:
            rows += overconstraint_study(robot, durations=durations, frictions=frictions, pin_radius=r,
                                         base_plant=make(DEMO_PLANT), engine=engine_factory())
        out[name] = rows
    table = []
    for a, b in zip(out["Pinocchio"], out["MuJoCo"]):
        assert (a["duration_s"], a["passive_friction_mu"], a["controller"], a["eta"]) == \
            (b["duration_s"], b["passive_friction_mu"], b["controller"], b["eta"])
        r_mm = 5 if a["passive_friction_mu"] in (0.0, 0.2) else 10
        same = _outcome(a) == _outcome(b)
        cells = [f"{a['duration_s']:g}", f"{a['passive_friction_mu']:g}", f"{r_mm}",
                 "(27)" if a["eta"] is None else f"(27) + {[round(v, 3) for v in a['eta']]}",
                 _outcome(a), _outcome(b),
                 f"{a['max_error_deg']:.3g} / {b['max_error_deg']:.3g}",
                 f"{a['max_torque']:.3g} / {b['max_torque']:.3g}",
                 f"{a['saturated_steps']} / {b['saturated_steps']}",
                 f"{a['peak_internal_force']:.3g} / {b['peak_internal_force']:.3g}"]
        table.append(cells if same else [f"**{c}**" for c in cells])
    return table


STUDY_HEAD = ["duration (s)", "mu", "r (mm)", "controller", "Pinocchio plant", "MuJoCo plant", "max error (deg)",
              "max torque (N m)", "saturated steps", "peak internal force (N)"]


def markdown(head, rows) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=None, help="Dask workers for the study (default: in this process)")
    ap.add_argument("--quick", action="store_true", help="the demo tables only")
    args = ap.parse_args()
    robot = pc.load_robot("fivebar")
    t0 = time.perf_counter()
    print("Demo, 0.8 s (Pinocchio / MuJoCo in the figure columns):\n")
    print(markdown(DEMO_HEAD, demo_rows(robot)))
    print("\nBlocked demo, 1.6 s, mu = 0.5, r = 10 mm:\n")
    print(markdown(DEMO_HEAD, demo_rows(robot, 1.6, passive_friction=0.5, pin_radius=0.01)))
    print("\n3-RRR crossing, (27):\n")
    print(markdown(RRR_HEAD, rrr_rows()))
    if not args.quick:
        from parallel_ctc.campaign import DaskEngine, InlineEngine

        def factory():
            return InlineEngine() if args.workers is None else DaskEngine(workers=args.workers)

        print("\nOverconstraint study (bold: the plants disagree on the outcome):\n")
        print(markdown(STUDY_HEAD, study_rows(robot, factory)))
    print(f"\n({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
