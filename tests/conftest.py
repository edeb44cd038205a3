"""Shared fixtures: built-in robots, random closed configurations, and the plans that take seconds to
build (the paper's five-bar crossing, the reference crossings), each built once per session."""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"


def pytest_report_header(config):
    """The hot-path backend the native tests run on, one header line. Nothing is compiled here: the
    native kernels are a distribution of their own, built when installed (`pip install ./native`;
    docs/native-backend.md). Without them the native tests skip, or fail when
    PARALLEL_CTC_REQUIRE_NATIVE=1 (CI)."""
    from parallel_ctc.hotpath import native

    factory, reason = native.load()
    return f"native backend: {native.module_path()}" if factory is not None else \
        f"native backend not used ({reason}): the pure-Python path is tested"


def require_native():
    """The native kernels' factory; the calling test skips without them, or fails when
    PARALLEL_CTC_REQUIRE_NATIVE=1 (CI, after ``pip install ./native``)."""
    from parallel_ctc.hotpath import native

    factory, reason = native.load()
    if factory is None:
        if os.environ.get("PARALLEL_CTC_REQUIRE_NATIVE") == "1":
            pytest.fail(f"PARALLEL_CTC_REQUIRE_NATIVE=1 but {reason}")
        pytest.skip(reason)
    return factory


@pytest.fixture(autouse=True)
def _close_figures():
    """Every matplotlib figure a test opened is closed after it (pyplot keeps them otherwise)."""
    yield
    import sys

    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close("all")


ROBOTS = pc.builtin_robots()

#: half-widths of the box of platform coordinates sampled around each robot's reference pose
#: (m and rad; a robot without an entry gets 0.02 on every coordinate)
SAMPLE_BOX = {
    "fivebar": [0.03, 0.03],
    "3rrr": [0.03, 0.03, 0.3],
    "gough_stewart": [0.08, 0.08, 0.1, 0.2, 0.2, 0.3],
    "delta": [0.05, 0.05, 0.05],
}

_CACHE: dict[str, pc.ParallelRobot] = {}


def get_robot(name: str) -> pc.ParallelRobot:
    """Load a built-in robot once per session (ParallelRobot is immutable)."""
    if name not in _CACHE:
        _CACHE[name] = pc.load_robot(name)
    return _CACHE[name]


@pytest.fixture(params=ROBOTS)
def robot(request) -> pc.ParallelRobot:
    return get_robot(request.param)


@pytest.fixture
def fivebar() -> pc.ParallelRobot:
    return get_robot("fivebar")


@pytest.fixture
def rrr() -> pc.ParallelRobot:
    return get_robot("3rrr")


@pytest.fixture
def gough() -> pc.ParallelRobot:
    return get_robot("gough_stewart")


# ------------------------------------------------------------------ plans built once per session
@functools.lru_cache(maxsize=None)
def paper_plan():
    """(plan, 1 ms samples) of the paper's five-bar crossing (planning.paper_trajectory, 0.8 s).
    Shared by every module that reads it: tests must not modify it."""
    from parallel_ctc.planning import paper_trajectory

    plan = paper_trajectory(get_robot("fivebar"))
    return plan, plan.sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))


@pytest.fixture(scope="session")
def paper():
    return paper_plan()


@functools.lru_cache(maxsize=None)
def reference_case(name: str):
    """(robot, reference, plan, plan sampled at the control period) of a robot's reference crossing
    (robots/<name>/reference.yaml; experiments.reference_plan). The 6-UPS's takes tens of seconds."""
    from parallel_ctc.experiments import load_reference, reference_plan

    robot = pc.load_robot(name)
    ref = load_reference(name)
    plan = reference_plan(robot, ref)
    js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, ref.control_period))
    return robot, ref, plan, js


def random_closed_configs(robot, k: int = 4, seed: int = 0) -> list[np.ndarray]:
    """k closed configurations at random platform poses near the reference (same working mode).

    Poses where the IGM does not converge are skipped; at least one is always returned.
    """
    rng = np.random.default_rng(seed)
    data = robot.create_data()
    x0 = robot.platform_coordinates(robot.q_ref)
    box = np.asarray(SAMPLE_BOX.get(robot.name, [0.02] * robot.n))
    out = []
    for _ in range(10 * k):
        x = x0 + rng.uniform(-1.0, 1.0, robot.n) * box
        try:
            out.append(pc.inverse_geometry(robot, data, x))
        except pc.ClosureError:
            continue
        if len(out) == k:
            break
    assert out, f"no random closed configuration found for {robot.name}"
    return out


def fd_closure_jacobian(robot, data, q, h: float = 1e-6) -> np.ndarray:
    """Central finite differences of Phi along the tree velocity directions (on the manifold)."""
    nv = robot.model.nv
    K = np.empty((robot.nc, nv))
    for k in range(nv):
        e = np.zeros(nv)
        e[k] = h
        fp = pc.closure_residual(robot, data, pin.integrate(robot.model, q, e))
        fm = pc.closure_residual(robot, data, pin.integrate(robot.model, q, -e))
        K[:, k] = (fp - fm) / (2 * h)
    return K


def admissible_basis(robot, rep) -> np.ndarray:
    """W (nv, n) with v = W qd_a admissible: W = [I; W_d; W_x] in (a, d, x) blocks.

    W_x = J_inv^-1, W_d = -K_d^+ (K_a + K_x W_x); assembled into the tree velocity order.
    """
    W_x = np.linalg.inv(rep.J_inv)
    W_d = -np.linalg.pinv(rep.K_d) @ (rep.K_a + rep.K_x @ W_x)
    W = np.zeros((robot.model.nv, robot.n))
    W[robot.idx_a] = np.eye(robot.n)
    W[robot.idx_d] = W_d
    W[robot.idx_x] = W_x
    return W


def rot2(t: float) -> np.ndarray:
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


#: the 90-degree rotation of the plane
E = np.array([[0.0, -1.0], [1.0, 0.0]])


def frame_xy(robot, data, q, frame: str) -> np.ndarray:
    """World (x, y) of a frame at q."""
    pin.framesForwardKinematics(robot.model, data.pin_data, q)
    return data.pin_data.oMf[robot.model.getFrameId(frame)].translation[:2].copy()


def load_generator():
    """robots/generate.py as a module (imported from its file path)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("robots_generate", ROOT / "robots" / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def synthetic_result(n, prismatic, error, tau_c=None, limit=None):
    """A SimulationResult of len(error) periods with zero motion: n actuators (prismatic[i] says
    which are prismatic), the given tracking error, commanded effort tau_c and limit."""
    from parallel_ctc.simulation import SimulationResult

    N = len(error)
    z = np.zeros((N, n))
    tau = np.zeros((N, n)) if tau_c is None else np.asarray(tau_c, dtype=float)
    lim = None if limit is None else np.asarray(limit, dtype=float)
    applied = tau if lim is None else np.clip(tau, -lim, lim)
    return SimulationResult(
        robot_name="test", controller="ctc", time=np.arange(N) * 1e-3, q=np.zeros((N, n)), q_a=z, qd_a=z,
        q_a_desired=z, qd_a_desired=z, error=np.asarray(error, dtype=float), platform=z, platform_desired=z,
        tau_commanded=tau, tau_applied=applied, sigma=np.zeros(N), delta=-np.ones(N), delta_estimated=-np.ones(N),
        assembly_mode=-np.ones(N, int), assembly_mode_estimated=-np.ones(N, int), closure_force=np.zeros(N),
        internal_force=np.zeros(N), closure_residual=np.zeros(N), saturated=np.zeros(N, bool),
        meta={"actuated_is_prismatic": list(prismatic), "torque_limit": None if lim is None else lim.tolist()})
