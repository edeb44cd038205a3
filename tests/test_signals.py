"""SIGTERM is handled as Ctrl-C: the command unwinds, removes what it staged, exits 143 with one line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def test_sigterm_while_writing_outputs_leaves_no_staging_folder(tmp_path):
    """`simulate --out` terminated while its outputs are staged: exit 143, "terminated" on stderr,
    no hidden .parallel-ctc-* folder left (the staging folder was left behind, with no message)."""
    out = tmp_path / "out"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen([sys.executable, "-m", "parallel_ctc", "simulate", "fivebar", "--controller", "ctc", "--paper",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 300
    staged = False
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and any(p.name.startswith(".parallel-ctc-") for p in out.iterdir()):
            staged = True
            break
        time.sleep(0.005)
    if not staged:  # the run ended (or failed) before its outputs were staged: nothing to test
        proc.kill()
        proc.communicate()
        pytest.fail("simulate ended before staging its outputs")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "terminated (SIGTERM)" in err and "Traceback" not in err
    assert not [p for p in out.iterdir() if p.name.startswith(".parallel-ctc-")]


def test_main_restores_the_sigterm_handler():
    """main() installs its handler for the command only: the caller's handler is back afterwards."""
    from parallel_ctc.cli import main

    before = signal.getsignal(signal.SIGTERM)
    assert main(["check", "fivebar"]) == 0
    assert signal.getsignal(signal.SIGTERM) is before
