"""``parallel-ctc dynamics``: fields agree with the API; undefined general model at Type 2 is null."""

from __future__ import annotations

import json
import math
import shutil
import subprocess

import numpy as np
import pytest

from parallel_ctc import analyze, inverse_geometry, load_robot
from parallel_ctc import dynamics as dy
from parallel_ctc.cli import main

Y_SING = math.sqrt(0.09**2 - (0.09 - 0.118 / 2) ** 2)
KEYS = {"actuated", "tau", "w_b", "w_p", "M", "c", "M_q", "c_q", "G", "criterion", "singularity", "delta"}


def run(capsys, *argv):
    rc = main(["dynamics", *map(str, argv)])
    out = capsys.readouterr()
    return rc, out.out, out.err


def run_json(capsys, *argv):
    rc, out, err = run(capsys, *argv, "--json")
    assert rc == 0, err
    return json.loads(out)


def test_json_matches_the_api(capsys):
    x, xd, xdd = [0.01, 0.14], [0.1, -0.05], [0.3, 1.0]
    out = run_json(capsys, "fivebar", "--platform", *x, "--platform-velocity", *xd, "--platform-acceleration", *xdd)
    assert KEYS <= set(out)
    r = load_robot("fivebar")
    d = r.create_data()
    q = inverse_geometry(r, d, x)
    v, a = dy.state_from_platform(r, d, q, xd, xdd)
    w = dy.wrenches(r, d, q, v, a)
    gm = dy.general_model(r, d, q, v=v)
    sm = dy.simplified_model(r, d, q, v, xdd)
    np.testing.assert_allclose(out["actuated"], r.actuated(q), atol=1e-12)
    np.testing.assert_allclose(out["tau"], dy.inverse_dynamics(r, d, q, v, a), atol=1e-12)
    np.testing.assert_allclose(out["w_b"], w.w_b, atol=1e-12)
    np.testing.assert_allclose(out["w_p"], w.w_p, atol=1e-12)
    np.testing.assert_allclose(out["M"], gm.M, atol=1e-12)
    np.testing.assert_allclose(out["c"], gm.c, atol=1e-12)
    np.testing.assert_allclose(out["M_q"], sm.M_q, atol=1e-12)
    np.testing.assert_allclose(out["c_q"], sm.c_q, atol=1e-12)
    assert out["G"] == [[1.0, 0.0], [0.0, 1.0]]
    assert out["criterion"] == pytest.approx(dy.criterion(r, d, q, v, a), abs=1e-12)
    assert out["singularity"] == "none" and out["delta"] == pytest.approx(analyze(r, d, q).delta)


def test_type2_general_model_is_null(capsys):
    args = ("fivebar", "--platform", 0.0, repr(Y_SING), "--platform-velocity", 0.2, 0.0, "--platform-acceleration", 0.0, 0.0)
    out = run_json(capsys, *args)
    assert out["singularity"] == "type2" and abs(out["delta"]) < 1e-9
    assert out["tau"] is None and out["M"] is None and out["c"] is None
    for k in ("w_b", "w_p", "M_q", "c_q", "G"):
        assert np.all(np.isfinite(np.asarray(out[k], dtype=float))), k
    np.testing.assert_allclose(out["M_q"], np.diag([0.0137, 0.0145]), atol=1e-15)
    np.testing.assert_allclose(out["G"], [[0.5, 0.5], [0.5, 0.5]], atol=1e-9)
    assert out["criterion"] == pytest.approx(0.0, abs=1e-12)
    rc, txt, _ = run(capsys, *args)
    assert rc == 0
    assert "tau: undefined" in txt and "M: undefined" in txt and "c: undefined" in txt
    assert "nan" not in txt.lower() and "inf" not in txt.lower() and "e+" not in txt
    assert "type2" in txt


def test_eps_alpha_default_and_override(capsys):
    r = load_robot("fivebar")
    base = ("fivebar", "--platform", 0.0, Y_SING + 0.002, "--platform-velocity", 0.0, 0.0, "--platform-acceleration", 0.0, 0.0)
    out = run_json(capsys, *base)
    assert 0 < abs(out["delta"]) < r.eps  # inside the robot's default eps = 0.03: G is the projector
    assert np.linalg.matrix_rank(np.asarray(out["G"]), tol=1e-9) == 1
    out = run_json(capsys, *base, "--eps", abs(out["delta"]) / 3, "--alpha", 2.0)
    assert out["G"] == [[1.0, 0.0], [0.0, 1.0]]
    rc, _, err = run(capsys, *base, "--eps", 0.0)
    assert rc == 2 and "argument --eps: 0.0 is outside (0, 1]" in err and "Traceback" not in err


def test_bad_input_and_other_robots(capsys):
    rc, _, err = run(capsys, "fivebar", "--platform", 0, 0.15, "--platform-velocity", 0, 0, 0, "--platform-acceleration", 0, 0)
    assert rc == 2 and "platform velocity xd needs 2 values, got 3" in err
    out = run_json(capsys, "gough_stewart", "--platform", 0, 0, 0.72, 0.02, 0, 0.1, "--platform-velocity", 0, 0, 0.1, 0, 0, 0.2,
                   "--platform-acceleration", 0, 0, 0, 0, 0, 0)
    assert out["singularity"] == "none" and len(out["tau"]) == 6
    # gravity: holding the platform still needs torque
    assert np.linalg.norm(out["c"]) > 10


@pytest.mark.skipif(shutil.which("parallel-ctc") is None, reason="console script not installed")
def test_console_script():
    p = subprocess.run(["parallel-ctc", "dynamics", "3rrr", "--platform", "0.01", "0", "0.1", "--platform-velocity", "0", "0.1", "0",
                        "--platform-acceleration", "0", "0", "1", "--json"], capture_output=True, text=True, check=True)
    out = json.loads(p.stdout)
    assert KEYS <= set(out) and out["singularity"] == "none"


def test_type1_rate_fields_are_null_with_the_status(capsys):
    """Both legs stretched: the actuated rates of a platform motion are unbounded (an earlier version printed
    qd_a = 7.5e4 rad/s and 1.1e13 N m); every rate-dependent field is null, M_q is the API's."""
    y = math.sqrt(0.18**2 - 0.059**2)
    args = ("fivebar", "--platform", 0.0, repr(y), "--platform-velocity", 0.1, 0.0, "--platform-acceleration", 0.0, 0.0)
    out = run_json(capsys, *args)
    assert out["singularity"] == "type1" and out["beta"] < 1e-3 and "Type-1" in out["hint"]
    for k in ("tau", "M", "c", "actuated_velocity", "actuated_acceleration", "w_b", "w_p", "c_q", "G", "criterion"):
        assert out[k] is None, k
    r = load_robot("fivebar")
    d = r.create_data()
    q = inverse_geometry(r, d, [0.0, y])
    np.testing.assert_allclose(out["M_q"], dy.simplified_model(r, d, q, np.zeros(r.model.nv)).M_q, atol=1e-15)
    rc, txt, err = run(capsys, *args)
    assert rc == 0, err
    assert "singularity type1" in txt and "Type-1 singularity the actuated rates of a platform motion are unbounded" in txt
    assert "tau: undefined" in txt and "w_b: undefined" in txt and "criterion t_s^T w_p (9): undefined" in txt
    assert "e+" not in txt  # no 1e13 anywhere
    # bad rates are still refused there
    rc, _, err = run(capsys, "fivebar", "--platform", 0.0, repr(y), "--platform-velocity", 0.1, 0.0, 0.0,
                     "--platform-acceleration", 0.0, 0.0)
    assert rc == 2 and "platform velocity xd needs 2 values, got 3" in err


def test_coordinate_singularity_reports_instead_of_raising(capsys):
    """gs_euler at gimbal lock: was exit 2 (general model raised); now the status, the hint, null
    general-model fields and the w_b, w_p, M_q, c_q of the API."""
    from conftest import DATA

    path = str(DATA / "kin" / "gs_euler.yaml")
    x, xd = [0.0, 0.0, 0.7, 0.4, math.pi / 2, 0.0], [0.01, 0.0, 0.02, 0.0, 0.0, 0.0]
    args = (path, "--platform", *map(repr, x), "--platform-velocity", *xd, "--platform-acceleration", *([0.0] * 6))
    out = run_json(capsys, *args)
    assert out["singularity"] == "coordinates" and "not a Type-2" in out["hint"]
    assert out["tau"] is None and out["M"] is None and out["c"] is None
    r = load_robot(path)
    d = r.create_data()
    q = inverse_geometry(r, d, x)
    v, a = dy.state_from_platform(r, d, q, xd, np.zeros(6))
    w = dy.wrenches(r, d, q, v, a)
    np.testing.assert_allclose(out["w_b"], w.w_b, atol=1e-9)
    np.testing.assert_allclose(out["w_p"], w.w_p, atol=1e-9)
    np.testing.assert_allclose(out["actuated_velocity"], v[r.idx_a], atol=1e-12)
    rc, txt, err = run(capsys, *args)
    assert rc == 0 and "singularity coordinates" in txt and "tau: undefined" in txt, err


def test_near_type2_general_model_is_reported(capsys):
    """The rounded Type-2 point: near_type2, the general model still defined (finite, large)."""
    out = run_json(capsys, "fivebar", "--platform", 0.0, 0.084493, "--platform-velocity", 0.0, 0.1,
                   "--platform-acceleration", 0.0, 0.0)
    assert out["singularity"] == "near_type2" and "near a Type-2" in out["hint"]
    assert out["tau"] is not None and np.all(np.isfinite(out["tau"]))
