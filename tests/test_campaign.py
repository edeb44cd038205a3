"""Campaigns on the Dask engine (parallel_ctc.campaign, ``parallel-ctc campaign``).

The distributed test starts a real ``dask scheduler`` and ``dask worker`` on 127.0.0.1 and
checks that a campaign sent there gives the same per-run records as a LocalCluster run of
another size with the same seed (runs depend on their seed only).
"""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from parallel_ctc import load_robot
from parallel_ctc.campaign import (RUN_KEYS, DaskEngine, InlineEngine, Perturbation, SampledPlan, draw, run_campaign,
                                   run_one, run_seeds, wilson_interval)
from parallel_ctc.cli import main
from parallel_ctc.errors import InvalidInputError
from parallel_ctc.simulation import PlantConfig, body_names, perturbed_model

BIN = Path(sys.executable).parent
#: a short campaign: the paper's path in 0.4 s (half the paper's), two controllers, 3 draws
SHORT = ["--runs", "3", "--controllers", "ctc", "overconstraint_free", "--durations", "0.4", "--seed", "11",
         "--mass-spread", "0.1", "--passive-friction", "0", "0.1", "--encoder-noise", "1e-5", "--quiet"]


# ------------------------------------------------------------------------------ pure parts
def test_wilson_interval_closed_form():
    z = 1.959963984540054
    for n in (1, 7, 50, 200):
        lo, hi = wilson_interval(0, n)
        assert lo == 0.0 and hi == pytest.approx(z * z / (n + z * z), rel=1e-12)  # k = 0: z^2/(n+z^2)
        lo, hi = wilson_interval(n, n)
        assert hi == 1.0 and lo == pytest.approx(n / (n + z * z), rel=1e-12)
    # in general the bounds are the two roots p of (k/n - p)^2 = z^2 p (1 - p) / n
    for k, n in ((3, 10), (37, 50), (1, 200)):
        ph = k / n
        a, b, c = 1 + z * z / n, -(2 * ph + z * z / n), ph * ph
        roots = sorted(np.roots([a, b, c]).real)
        assert wilson_interval(k, n) == pytest.approx(tuple(roots), rel=1e-10)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_seeds_depend_on_index_only():
    a, b = run_seeds(5, 10), run_seeds(5, 4)
    assert a[:4] == b  # spawn keys (i,): more runs do not change the first ones
    assert len(set(a)) == 10 and all(0 <= s < 2**63 for s in a)
    assert run_seeds(6, 4) != b


def test_draw_is_a_function_of_the_seed_within_its_ranges():
    robot = load_robot("fivebar")
    p = Perturbation(mass_spread=0.1, inertia_spread=0.2, motor_friction_spread=0.05, passive_friction=(0.0, 0.1),
                     pin_radius=(0.004, 0.006), closure_stiffness=(1e5, 1e7), omega=(30, 50), durations=(0.8, 1.6))
    seeds = run_seeds(1, 40)
    draws = [draw(robot, p, s, 2) for s in seeds]
    assert draw(robot, p, seeds[3], 2) == draws[3]
    ms = np.array([d["plant"]["mass_scales"] for d in draws])
    ins = np.array([d["plant"]["inertia_scales"] for d in draws])
    mf = np.array([d["plant"]["motor_friction_scales"] for d in draws])
    assert ms.shape == (40, len(body_names(robot))) and np.all(np.abs(ms - 1) <= 0.1) and ms.std() > 0.02
    assert np.all(np.abs(ins - 1) <= 0.2) and np.all(np.abs(mf - 1) <= 0.05)
    k = np.array([d["plant"]["closure_stiffness"] for d in draws])
    assert np.all((k >= 1e5) & (k <= 1e7)) and np.log10(k).std() > 0.3  # log-uniform over two decades
    assert {d["plan"] for d in draws} == {0, 1}
    assert all(30 <= d["omega"] <= 50 and 0.004 <= d["plant"]["pin_radius"] <= 0.006 for d in draws)
    assert draws[0]["public"]["mass_scale.y"] == draws[0]["plant"]["mass_scales"][body_names(robot).index("y")]


def test_per_body_plant_options():
    robot = load_robot("fivebar")
    names = body_names(robot)
    ms = tuple(1.0 + 0.01 * j for j in range(len(names)))
    cfg = PlantConfig(inertia_scale=1.0, friction_scale=1.0, mass_scales=ms, inertia_scales=(2.0,) + (1.0,) * (len(names) - 1),
                      motor_friction_scales=(0.5, 1.5))
    m = perturbed_model(robot, config=cfg)
    for j in range(1, m.njoints):
        assert m.inertias[j].mass == pytest.approx(robot.model.inertias[j].mass * ms[j - 1])
        assert np.allclose(m.inertias[j].lever, robot.model.inertias[j].lever)
    assert np.allclose(m.inertias[1].inertia, 2.0 * robot.model.inertias[1].inertia)
    ia = list(robot.idx_a)
    assert np.allclose(m.friction[ia], robot.model.friction[ia] * [0.5, 1.5])
    other = [i for i in range(robot.model.nv) if i not in ia]
    assert np.allclose(m.friction[other], robot.model.friction[other])
    with pytest.raises(InvalidInputError, match=r"mass_scales has 2 values; robot 'fivebar' needs 6.*q1"):
        perturbed_model(robot, config=PlantConfig(mass_scales=(1.0, 1.0)))
    with pytest.raises(InvalidInputError, match=r"mass_scales = 0.0.*> 0"):
        PlantConfig(mass_scales=(0.0, 1.0))
    with pytest.raises(InvalidInputError, match=r"motor_friction_scales = -1.0"):
        PlantConfig(motor_friction_scales=(-1.0, 1.0))


def test_a_run_that_raises_is_recorded(monkeypatch):
    bad = [SampledPlan(duration=0.4, trajectory=None, targets=[])]
    rec = run_one("fivebar", bad, "ctc", Perturbation(), 123, index=4)
    assert set(rec) == set(RUN_KEYS) | {"elapsed_s"} and rec["elapsed_s"] >= 0
    assert rec["index"] == 4 and rec["seed"] == 123 and not rec["crossed"] and not rec["returned"]
    assert rec["failure"].startswith("run raised AttributeError")
    # in a campaign: the run whose simulation raises is recorded with its error, the others go on
    import parallel_ctc.campaign.run as campaign_run  # where run_one looks simulate up

    real, calls = campaign_run.simulate, []

    def flaky(*a, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("solver exploded " + "x" * 1000)
        return real(*a, **kw)

    monkeypatch.setattr(campaign_run, "simulate", flaky)
    res = run_campaign("fivebar", controllers=["ctc"], runs=3, seed=0, engine=InlineEngine(), progress=False,
                       perturbation=Perturbation(durations=(0.4,)))
    assert [r["index"] for r in res.runs] == [0, 1, 2] and len(calls) == 3
    bad = res.runs[1]
    assert bad["failure"].startswith("run raised RuntimeError: solver exploded") and len(bad["failure"]) < 320
    assert not bad["crossed"] and bad["max_error"] is None and bad["perturbation"]["duration"] == 0.4
    assert res.runs[0]["failure"] is None and res.runs[0]["max_error"] > 0
    assert res.summary()["ctc"]["runs"] == 3
    assert res.table_rows()[0]["failed_runs"] == 1


def test_description_is_the_deprecated_name_of_robot():
    # run_campaign(robot=...) as everything else in the package; description= still works for one release
    with pytest.warns(DeprecationWarning, match=r"run_campaign\(description=\.\.\.\) is deprecated: use run_campaign\(robot=\.\.\.\)"):
        with pytest.raises(InvalidInputError, match="robot must be a robot name or a path, got int"):
            run_campaign(description=3, engine=InlineEngine(), progress=False)
    with pytest.raises(TypeError, match="both 'robot' and its deprecated name 'description'"):
        run_campaign("fivebar", description="fivebar")
    bad = [SampledPlan(duration=0.4, trajectory=None, targets=[])]
    with pytest.warns(DeprecationWarning, match=r"run_one\(robot=\.\.\.\)"):
        rec = run_one(description="fivebar", plans=bad, controller="ctc", perturbation=Perturbation(), seed=123)
    assert rec == {**run_one("fivebar", bad, "ctc", Perturbation(), 123), "elapsed_s": rec["elapsed_s"]}


def test_bad_input(tmp_path, capsys):
    with pytest.raises(InvalidInputError, match=r"mass_spread = 1\.5.*\[0, 0\.99\]"):
        Perturbation(mass_spread=1.5)
    with pytest.raises(InvalidInputError, match=r"passive_friction = \(0\.2, 0\.1\).*high end is below"):
        Perturbation(passive_friction=(0.2, 0.1))
    with pytest.raises(InvalidInputError, match=r"controllers = 'pid'.*valid|controllers.*'pid'"):
        run_campaign("fivebar", controllers=["pid"], engine=InlineEngine(), progress=False)
    with pytest.raises(InvalidInputError, match=r"runs = 0"):
        run_seeds(0, 0)
    with pytest.raises(InvalidInputError, match=r"scheduler = 'tcp://a b'"):
        DaskEngine(scheduler="tcp://a b")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(InvalidInputError, match=rf"scheduler 'tcp://127.0.0.1:{port}': cannot connect within 2 s"):
        with DaskEngine(scheduler=f"tcp://127.0.0.1:{port}", timeout=2):
            pass
    blocker = tmp_path / "file"
    blocker.write_text("x")
    cases = [(["--runs", "0"], "--runs: 0 is outside [1, 100000]"),
             (["--passive-friction", "0.2", "0.1"], "passive_friction = (0.2, 0.1)"),
             (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with argument"),
             (["--out", str(blocker)], "exists and is not a folder"),
             (["--omega", "nan", "40"], "'nan' is not finite"),
             (["--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"],
              f"scheduler 'tcp://127.0.0.1:{port}': cannot connect within 1 s")]
    for extra, text in cases:
        assert main(["campaign", "fivebar", *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and text in err, err
    assert not list(tmp_path.glob(".parallel-ctc-*"))


# ------------------------------------------------------------------------------ the engine
def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """A ``dask scheduler`` and one ``dask worker`` (1 process, 1 thread) on 127.0.0.1, always stopped."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    procs = []
    logs = [open(tmp_path / n, "w") for n in ("scheduler.log", "worker.log")]
    try:
        procs.append(subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard", "--dashboard-address", "127.0.0.1:0"], stdout=logs[0], stderr=subprocess.STDOUT, env=env,
                                      cwd=tmp_path))
        procs.append(subprocess.Popen([str(BIN / "dask"), "worker", addr, "--nworkers", "1", "--nthreads", "1",
                                       "--no-dashboard"], stdout=logs[1], stderr=subprocess.STDOUT, env=env,
                                      cwd=tmp_path))
        from distributed import Client

        # bounded waits (the scheduler, then one worker), long enough for a loaded machine to start them
        with Client(addr, timeout=600) as c:
            c.wait_for_workers(1, timeout=600)
        yield addr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
        for f in logs:
            f.close()


def _same_records(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        assert set(ra) == set(RUN_KEYS)  # the JSON contract: no other key
        for k in ("index", "seed", "controller", "crossed", "returned", "saturated_steps", "failure"):
            assert ra[k] == rb[k], (k, ra, rb)
        assert ra["max_error"] == pytest.approx(rb["max_error"], rel=1e-9, abs=1e-15)
        assert ra["perturbation"].keys() == rb["perturbation"].keys()
        for k, v in ra["perturbation"].items():
            assert v == pytest.approx(rb["perturbation"][k], rel=1e-12) if v is not None else rb["perturbation"][k] is None


@pytest.mark.slow
def test_scheduler_run_equals_local_cluster_run(dask_cluster, capsys, tmp_path):
    assert main(["campaign", "fivebar", *SHORT, "--scheduler", dask_cluster, "--json"]) == 0
    remote = json.loads(capsys.readouterr().out)
    assert list(remote) == ["robot", "controllers", "seed", "draws", "perturbation_ranges", "perturbation_units",
                            "platform_bodies", "max_error_unit", "engine", "runs", "summary"]  # the contract, exactly
    assert remote["draws"] == 3 and remote["perturbation_ranges"]["passive_friction"] == [0.0, 0.1]
    assert remote["perturbation_ranges"]["durations"] == [0.4] and remote["perturbation_units"]["durations"] == "s"
    assert remote["engine"] == {"kind": "dask", "scheduler": dask_cluster, "workers": 1}
    assert remote["seed"] == 11 and remote["controllers"] == ["ctc", "overconstraint_free"]
    assert [(r["index"], r["controller"]) for r in remote["runs"]] == [(i, c) for i in range(3) for c in remote["controllers"]]
    assert [r["seed"] for r in remote["runs"][::2]] == run_seeds(11, 3)
    for c, s in remote["summary"].items():
        assert list(s) == ["runs", "crossed_and_returned", "rate", "rate_low", "rate_high"]
        k = sum(r["crossed"] and r["returned"] for r in remote["runs"] if r["controller"] == c)
        assert s["runs"] == 3 and s["crossed_and_returned"] == k and s["rate"] == k / 3
        assert (s["rate_low"], s["rate_high"]) == pytest.approx(wilson_interval(k, 3))
    # the same draws for both controllers
    assert remote["runs"][0]["perturbation"] == remote["runs"][1]["perturbation"]
    assert remote["runs"][0]["perturbation"] != remote["runs"][2]["perturbation"]
    # a LocalCluster of another size gives the same records (seeds independent of the engine)
    out = tmp_path / "out"
    assert main(["campaign", "fivebar", *SHORT, "--workers", "2", "--json", "--out", str(out)]) == 0
    local = json.loads(capsys.readouterr().out)
    assert local["engine"]["workers"] == 2 and local["engine"]["scheduler"].startswith("tcp://127.0.0.1:")
    _same_records(remote["runs"], local["runs"])
    assert remote["summary"] == local["summary"]
    files = sorted(Path(f).name for f in local["files"])
    assert {"runs.csv", "campaign.json", "errors.png", "success_vs_passive_friction.png"} <= set(files)
    assert sorted(p.name for p in out.iterdir()) == files  # every file listed, no staging left
    assert json.loads((out / "campaign.json").read_text())["runs"] == local["runs"]
    lines = (out / "runs.csv").read_text().splitlines()
    assert len(lines) == 1 + 6 and lines[0].startswith("index,seed,controller,crossed,returned,max_error,saturated_steps,"
                                                       "failure,elapsed_s,duration,omega")
    # and the in-process engine, the baseline of the benchmark, too
    inline = run_campaign("fivebar", controllers=["ctc"], runs=3, seed=11, engine=InlineEngine(), progress=False,
                          perturbation=Perturbation(mass_spread=0.1, passive_friction=(0, 0.1), encoder_noise=1e-5,
                                                    inertia_spread=0.1, motor_friction_spread=0.1, durations=(0.4,)))
    _same_records([{k: r[k] for k in RUN_KEYS} for r in inline.runs], [r for r in local["runs"] if r["controller"] == "ctc"])


def _dies_once(marker):
    """Kills its worker process the first time (marker file absent), then returns its pid."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return os.getpid()


@pytest.mark.slow
def test_a_lost_worker_is_retried_once(tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers need not import the tests
    marker = str(tmp_path / "died")
    with DaskEngine(workers=1) as eng:
        assert eng.describe()["kind"] == "dask" and eng.describe()["workers"] == 1
        out = list(eng.map(_dies_once, [((marker,), {})]))
    ((i, pid, retried, err),) = out
    assert i == 0 and err is None and retried and isinstance(pid, int) and os.path.exists(marker)


@pytest.mark.slow
def test_trajectory_file_scaled_to_each_duration(tmp_path):
    traj = tmp_path / "fb.yaml"
    traj.write_text("waypoints:\n"
                    "  - {t: 0.0, x: [0.0, 0.15], kind: rest}\n"
                    "  - {t: 0.2, x: [0.0, 0.15], kind: rest}\n"
                    "  - {t: 0.45, x: [0.0, 0.0845], kind: cross}\n"
                    "  - {t: 0.7, x: [0.0, 0.03], kind: rest}\n")
    res = run_campaign("fivebar", trajectory=str(traj), controllers=["multi_model"], runs=4, seed=3,
                       perturbation=Perturbation(durations=(0.35, 0.7)), engine=InlineEngine(), progress=False)
    assert [p["duration"] for p in res.plans] == pytest.approx([0.35, 0.7])
    # half the duration: the same path twice as fast through the same (snapped) Type-2 point
    assert res.plans[0]["crossing_speed_m_s"][0] == pytest.approx(2 * res.plans[1]["crossing_speed_m_s"][0], rel=1e-6)
    assert res.plans[0]["crossing_points"][0] == pytest.approx(res.plans[1]["crossing_points"][0], abs=1e-9)
    assert math.hypot(*res.plans[0]["crossing_points"][0]) == pytest.approx(math.sqrt(0.09**2 - 0.031**2), abs=1e-9)
    durations = [r["perturbation"]["duration"] for r in res.runs]
    assert set(durations) <= {0.35, 0.7} and durations == [draw(load_robot("fivebar"), Perturbation(durations=(0.35, 0.7)),
                                                                 s, 2)["plan"] * 0.35 + 0.35 for s in run_seeds(3, 4)]
    assert all(r["failure"] is None for r in res.runs)


def test_backend_reaches_every_run(monkeypatch):
    """run_campaign(backend=...) loads the robot of every run with that backend (on the workers:
    cached_robot(robot, backend)), and a backend that is not one of BACKENDS is refused."""
    import parallel_ctc.campaign.run as crun

    seen = []
    real = crun.cached_robot

    def spy(robot, backend="auto"):
        seen.append(backend)
        return real(robot, backend)

    monkeypatch.setattr(crun, "cached_robot", spy)
    res = run_campaign("fivebar", controllers=["overconstraint_free"], runs=2, seed=3, engine=InlineEngine(),
                       progress=False, backend="python")
    assert len(res.runs) == 2 and seen == ["python", "python"]
    assert real("fivebar", "python").backend == "python"
    with pytest.raises(InvalidInputError, match="backend"):
        run_campaign("fivebar", runs=1, engine=InlineEngine(), progress=False, backend="gpu")


# ------------------------------------------------------------------------------ plots and JSON of a result
def _synthetic_campaign(draws, controllers=("ctc", "multi_model", "overconstraint_free", "overconstraint_eta")):
    """A CampaignResult of ``draws`` draws x the controllers, without simulating: run i succeeds iff its
    drawn mass scale of the platform body 'y' is below 1 (a closed-form outcome to read back)."""
    from parallel_ctc.campaign import CampaignResult

    rng = np.random.default_rng(0)
    runs = []
    for i in range(draws):
        pert = {"omega": 40.0, "passive_friction": float(rng.uniform(0, 0.1)), "mass_scale.y": float(rng.uniform(0.9, 1.1))}
        for c in controllers:
            ok = pert["mass_scale.y"] < 1.0
            runs.append({"index": i, "seed": i, "controller": c, "crossed": ok, "returned": ok,
                         "max_error": 1e-3 * (1 + i), "saturated_steps": 0, "failure": None, "perturbation": pert})
    pert = Perturbation(mass_spread=0.1, passive_friction=(0.0, 0.1), encoder_noise=1e-5)
    from dataclasses import asdict

    return CampaignResult(robot="fivebar", controllers=list(controllers), seed=3, engine={"kind": "inline"}, runs=runs,
                          error_unit="rad", perturbation_ranges=asdict(pert), platform_bodies=["x", "y"])


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def test_error_plot_says_what_is_counted():
    from parallel_ctc.campaign.summary import errors_figure

    res = _synthetic_campaign(4)
    ax = errors_figure(res, _plt()).axes[0]
    title = ax.get_title()
    assert "4 draws x 4 controllers = 16 runs" in title and "one box per controller" in title
    assert [t.get_text() for t in ax.get_xticklabels()] == [f"{c}\n(n = 4)" for c in res.controllers]
    assert ax.get_ylabel() == "max tracking error [rad]"


def test_success_plot_bins_hold_enough_runs_or_show_each_run():
    from parallel_ctc.campaign.summary import MIN_PER_BIN, success_figure
    from matplotlib.collections import LineCollection

    plt = _plt()
    few = _synthetic_campaign(4)
    ax = success_figure(few, "mass_scale.y", plt).axes[0]
    assert not [c for c in ax.collections if isinstance(c, LineCollection)]  # no interval drawn for 4 draws
    pts = [ln for ln in ax.lines if ln.get_label() == "ctc"][0]
    assert np.allclose(np.round(pts.get_ydata()), [float(r["crossed"]) for r in few.runs if r["controller"] == "ctc"])
    assert "each run shown" in ax.get_title() and "4 draws per controller" in ax.get_title()
    # the label is readable and has its unit
    assert ax.get_xlabel() == "mass of body 'y' (the platform), x nominal"
    # enough draws: bins of at least MIN_PER_BIN runs each, their n written, summing to the draws
    many = _synthetic_campaign(40, controllers=("ctc", "overconstraint_free"))
    ax = success_figure(many, "mass_scale.y", plt).axes[0]
    ns = [int(t.get_text()[2:]) for t in ax.texts if t.get_text().startswith("n=")]
    assert len(ns) >= 2 * 2 and min(ns) >= MIN_PER_BIN and sum(ns) == 40 * 2
    assert [c for c in ax.collections if isinstance(c, LineCollection)]  # Wilson intervals drawn
    # the rate of each bin is the share of its runs with mass scale < 1 (the synthetic outcome)
    vals = np.array([r["perturbation"]["mass_scale.y"] for r in many.runs if r["controller"] == "ctc"])
    rates = [c for c in ax.containers if c.get_label() == "ctc"][0].lines[0].get_ydata()
    edges = np.unique(np.quantile(vals, np.linspace(0, 1, len(rates) + 1)))
    expect = [np.mean(vals[(vals >= a) & ((vals < b) | (b == edges[-1]))] < 1.0) for a, b in zip(edges[:-1], edges[1:])]
    assert np.allclose(rates, expect)
    assert success_figure(many, "passive_friction", plt).axes[0].get_xlabel() == "passive-joint friction mu [dimensionless]"


def test_campaign_json_keeps_the_perturbation_ranges_and_reads_them_back():
    from parallel_ctc.campaign import CampaignResult

    res = _synthetic_campaign(3)
    doc = json.loads(json.dumps(res.to_json()))
    assert doc["perturbation_ranges"]["mass_spread"] == 0.1 and doc["perturbation_ranges"]["passive_friction"] == [0.0, 0.1]
    assert doc["perturbation_units"]["pin_radius"] == "m" and doc["perturbation_units"]["encoder_noise"] == "rad"
    assert doc["draws"] == 3 and doc["max_error_unit"] == "rad"
    back = CampaignResult.from_json(doc)
    assert back.perturbation() == Perturbation(mass_spread=0.1, passive_friction=(0.0, 0.1), encoder_noise=1e-5)
    assert back.summary() == res.summary() and back.draws == 3 and back.platform_bodies == ["x", "y"]
    with pytest.raises(InvalidInputError, match="lacks the key"):
        CampaignResult.from_json({"robot": "fivebar"})
