"""Headless Chromium: find it, and render a static page to a PNG screenshot."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

from ..errors import MissingDependencyError

def find_chromium() -> str | None:
    """Path of a Chromium executable (``$CHROMIUM``, then chromium / chromium-browser / google-chrome)."""
    env = os.environ.get("CHROMIUM")
    if env:
        return env if shutil.which(env) or Path(env).is_file() else None
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        p = shutil.which(name)
        if p:
            return p
    return None


def screenshot(page, png, *, width: int = 1024, height: int = 768, budget_ms: int = 10000,
               timeout: float = 60.0, chromium: str | None = None) -> Path:
    """Render ``page`` (an HTML file) in headless Chromium and save a PNG screenshot.

    Uses Chromium's SwiftShader WebGL with networking disabled (the flags of DESIGN.md
    section 8), a throw-away profile folder and ``--virtual-time-budget`` so the page's
    scripts run before the capture. Raises MissingDependencyError without Chromium.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise MissingDependencyError(
            "no Chromium found for headless screenshots; install it (Debian: apt-get install chromium) "
            "or set CHROMIUM to its path"
        )
    page, png = Path(page).resolve(), Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    if png.exists():
        png.unlink()
    with tempfile.TemporaryDirectory(prefix="pctc-chromium-") as profile:
        cmd = [
            exe, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--no-first-run", "--hide-scrollbars", f"--user-data-dir={profile}",
            f"--screenshot={png}", f"--window-size={width},{height}", f"--virtual-time-budget={budget_ms}",
            page.as_uri(),
        ]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise RuntimeError(f"chromium did not finish rendering {page} within {timeout} s") from None
    if not png.is_file():
        raise RuntimeError(f"chromium wrote no screenshot of {page} (exit code {proc.returncode}): {err.decode(errors='replace')[-2000:]}")
    return png
