"""Screenshots of a page in headless Chromium, taken when the page says it has drawn its scene.

The browser tests drive Chromium over the DevTools protocol (``--remote-debugging-pipe``: JSON
messages ended by a NUL byte, commands on the child's fd 3, replies on its fd 4) instead of
``chromium --screenshot``, whose capture waits for a wall-clock or virtual-time budget: here the
capture waits for the page's load event and then for the meshcat viewer to have rendered frames
(three.js counts them in ``viewer.renderer.info.render.frame``), however long a loaded machine takes.
Only a Chromium that sends nothing at all for ``STALL`` seconds is an error.
"""

from __future__ import annotations

import base64
import contextlib
import fcntl
import json
import os
import select
import signal
import subprocess
import tempfile
from pathlib import Path

#: seconds without a single DevTools message after which Chromium is taken as hung (not as slow)
STALL = 600.0

#: flags of viz.screenshot: SwiftShader WebGL, no network, a throw-away profile
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
         "--hide-scrollbars")

#: resolves once the meshcat viewer has rendered `frames` frames and one more animation frame has run
DRAWN = """new Promise(resolve => {
  const step = () => {
    const r = window.viewer && window.viewer.renderer;
    if (r && r.info.render.frame >= %d) requestAnimationFrame(() => resolve(r.info.render.frame));
    else requestAnimationFrame(step);
  };
  step();
})"""


class _Pipe:
    """The DevTools connection: send a command, wait for its reply or for an event."""

    def __init__(self, proc, write_fd: int, read_fd: int):
        self.proc, self.w, self.r = proc, write_fd, read_fd
        self.buf, self.events, self.next_id = b"", [], 1

    def _message(self) -> dict:
        while b"\0" not in self.buf:
            ready, _, _ = select.select([self.r], [], [], STALL)
            if not ready:
                raise RuntimeError(f"chromium sent no DevTools message for {STALL:g} s")
            chunk = os.read(self.r, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed its DevTools pipe: "
                                   + self.proc.stderr.read().decode(errors="replace")[-2000:])
            self.buf += chunk
        msg, self.buf = self.buf.split(b"\0", 1)
        return json.loads(msg)

    def send(self, method: str, session: str | None = None, **params) -> dict:
        i, self.next_id = self.next_id, self.next_id + 1
        msg = {"id": i, "method": method, "params": params} | ({"sessionId": session} if session else {})
        os.write(self.w, json.dumps(msg).encode() + b"\0")
        while True:
            reply = self._message()
            if reply.get("id") == i:
                if "error" in reply:
                    raise RuntimeError(f"DevTools {method}: {reply['error']}")
                return reply["result"]
            self.events.append(reply)

    def wait_event(self, method: str, session: str) -> dict:
        while True:
            for k, e in enumerate(self.events):
                if e.get("method") == method and e.get("sessionId") == session:
                    return self.events.pop(k)
            self.events.append(self._message())


def screenshot(chromium: str, page, png, *, width: int = 1024, height: int = 768, frames: int = 2,
               probe: str | None = None) -> Path:
    """Load ``page`` (an HTML file of a meshcat scene) and save a ``width`` x ``height`` PNG once
    the viewer has rendered ``frames`` frames. ``probe``: a JavaScript expression (a promise is awaited)
    evaluated after the capture; its value is written as JSON to the PNG's path with suffix .json."""
    page, png = Path(page).resolve(), Path(png).resolve()
    to_child, from_child = os.pipe(), os.pipe()
    with tempfile.TemporaryDirectory(prefix="pctc-chromium-") as profile:
        cmd = [chromium, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}",
               "--remote-debugging-pipe", "about:blank"]

        def fds_3_and_4():  # in the child, before exec: the pipe ends Chromium expects
            ends = [fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in (to_child[0], from_child[1])]
            os.dup2(ends[0], 3)
            os.dup2(ends[1], 4)

        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                pass_fds=(3, 4), preexec_fn=fds_3_and_4, start_new_session=True)
        os.close(to_child[0])
        os.close(from_child[1])
        pipe = _Pipe(proc, to_child[1], from_child[0])
        try:
            target = pipe.send("Target.createTarget", url="about:blank")["targetId"]
            s = pipe.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
            pipe.send("Emulation.setDeviceMetricsOverride", s, width=width, height=height, deviceScaleFactor=1,
                      mobile=False)
            pipe.send("Page.enable", s)
            pipe.send("Page.navigate", s, url=page.as_uri())
            pipe.wait_event("Page.loadEventFired", s)
            pipe.send("Runtime.evaluate", s, expression=DRAWN % frames, awaitPromise=True, returnByValue=True)
            png.write_bytes(base64.b64decode(pipe.send("Page.captureScreenshot", s, format="png")["data"]))
            if probe is not None:
                got = pipe.send("Runtime.evaluate", s, expression=probe, awaitPromise=True, returnByValue=True)
                png.with_suffix(".json").write_text(json.dumps(got.get("result", {}).get("value")))
            with contextlib.suppress(RuntimeError):  # chromium may close the pipe before it replies
                pipe.send("Browser.close")
            with contextlib.suppress(subprocess.TimeoutExpired):  # the capture is taken: then it is killed
                proc.wait(timeout=30)
        finally:
            os.close(to_child[1])
            os.close(from_child[0])
            with contextlib.suppress(ProcessLookupError):  # chromium leads its own process group
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            proc.stderr.close()
    return png
