"""Meshcat views: offline scenes, animation timing, live-server lifecycle and headless-browser pixels.

The browser tests (``-m browser``) render static pages in Debian's ``chromium`` (SwiftShader
WebGL, no network) and assert on the screenshot's pixels. Without chromium they are skipped,
unless the environment variable CI is set: then they fail, so CI cannot pass without them.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from parallel_ctc import inverse_geometry, load_robot
from parallel_ctc.errors import MissingDependencyError

import devtools

viz = pytest.importorskip("parallel_ctc.viz")

Y_SING = float(np.sqrt(0.09**2 - (0.09 - 0.059) ** 2))  # five-bar Type-2 point (0, 0.084493)

# hue windows (degrees) of the URDF colours (robots/generate.py COLORS) under Lambert shading
HUES = {"proximal": (200, 225), "distal": (20, 45), "platform": (120, 145)}


@pytest.fixture(scope="module")
def fivebar():
    return load_robot("fivebar")


# ----------------------------------------------------------------------------- no browser
def _hide_meshcat(monkeypatch):
    for name in list(sys.modules):
        if name == "meshcat" or name.startswith("meshcat."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "meshcat", None)  # `import meshcat` now raises ImportError


def test_missing_meshcat_gives_install_hint(monkeypatch, fivebar):
    _hide_meshcat(monkeypatch)
    with pytest.raises(MissingDependencyError) as exc:
        viz.RobotViewer(fivebar)
    assert 'pip install "parallel_ctc[viz]"' in str(exc.value)
    assert isinstance(exc.value, ImportError)


def test_missing_meshcat_cli_exit_code_and_hint(monkeypatch, capsys, tmp_path):
    from parallel_ctc.cli import main

    _hide_meshcat(monkeypatch)
    rc = main(["view", "fivebar", "--html", str(tmp_path / "x.html")])
    err = capsys.readouterr().err
    assert rc == 2
    assert 'pip install "parallel_ctc[viz]"' in err
    assert "Traceback" not in err
    assert not (tmp_path / "x.html").exists()


def test_delta_color_bands():
    eps, alpha = 0.03, 4.0
    assert viz.delta_color(0.0, eps, alpha) == pytest.approx((0.85, 0.10, 0.10))
    assert viz.delta_color(-0.9 * eps, eps, alpha) == pytest.approx((0.85, 0.10, 0.10))
    assert viz.delta_color(0.5 * alpha * eps, eps, alpha) == pytest.approx((0.95, 0.85, 0.20))
    assert viz.delta_color(0.9, eps, alpha) == pytest.approx((0.78, 0.78, 0.78))
    assert viz.delta_color(float("nan"), eps, alpha) == (0.0, 0.0, 0.0)


def test_static_page_is_self_contained(fivebar, tmp_path):
    v = viz.RobotViewer(fivebar, locus=False)
    assert v.server_proc is None and v.url is None  # offline: no server, no port
    html = v.static_html()
    v.close()
    assert "new MeshCat.Viewer" in html and "handle_command_bytearray" in html
    assert "<script src=" not in html and "ws://" not in html.split("var viewer")[1]
    # the geometry already sent is in the page: one drawing command per visual at least
    assert html.count("data:application/octet-binary;base64,") > len(fivebar.visual_model.geometryObjects)


def test_type2_locus_of_the_fivebar_is_singular(fivebar):
    """The contoured curve passes through the known Type-2 point and is singular along its length."""
    from parallel_ctc.kinematics import analyze

    lines = viz.type2_locus(fivebar, resolution=41)
    pts = np.vstack(lines)
    step = 0.4 / 40
    assert np.min(np.linalg.norm(pts[:, :2] - [0.0, Y_SING], axis=1)) < step / 2
    data = fivebar.create_data()
    main = max(lines, key=len)
    deltas = []
    for p in main[:: max(1, len(main) // 12)]:
        q = inverse_geometry(fivebar, data, p[:2], guess=fivebar.q_ref)
        deltas.append(abs(analyze(fivebar, data, q).delta))
    # |delta| is proportional to the distance to the locus: a grid-resolution error only
    assert max(deltas) < 0.05, deltas
    # at the reference pose (far from Type 2) delta is O(1)
    assert abs(analyze(fivebar, data, fivebar.q_ref).delta) > 0.5


def test_type2_locus_rejects_spatial_robot():
    from parallel_ctc.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="not planar"):
        viz.type2_locus(load_robot("gough_stewart"))


def test_singular_pose_shows_t_s_arrow_and_red_marker(fivebar):
    v = viz.RobotViewer(fivebar, locus=False)
    q = inverse_geometry(fivebar, v.data, [0.0, Y_SING])
    mk = v._marker_poses(q)
    assert mk["visible"]["parallel_ctc/markers/t_s/linear"]
    assert mk["color"] == pytest.approx((0.85, 0.10, 0.10))
    # the arrow is vertical: t_s is normal to the aligned (horizontal) distal links
    R = mk["T"]["parallel_ctc/markers/t_s/linear/head_plus"][:3, :3]
    assert abs(R[:, 1] @ [0.0, 1.0, 0.0]) > 0.999
    far = v._marker_poses(fivebar.q_ref)
    assert not far["visible"]["parallel_ctc/markers/t_s/linear"]
    v.close()


def test_animation_is_synchronised_with_logged_time(fivebar):
    res = viz.kinematic_crossing(fivebar, duration=1.0, rate=100.0)
    v = viz.RobotViewer(fivebar, locus=False)
    fps = 30.0
    anim = viz.animate(v, res, fps=fps)
    name = v.viz.getViewerNodeName(v.visual_model.geometryObjects[0], __import__("pinocchio").GeometryType.VISUAL)
    clips = {p.lower(): c for p, c in anim.clips.items()}
    clip = clips["/meshcat/" + name]
    assert clip.fps == 30
    track = clip.tracks["position"]
    n_frames = int(np.floor(1.0 * fps + 1e-9)) + 1
    assert track.frames == list(range(n_frames))
    # frame k shows the logged sample nearest to t = k / fps
    vt = v._visual_transforms
    for k in (0, 7, 15, n_frames - 1):
        i = int(np.argmin(np.abs(res.time - k / fps)))
        assert track.values[k] == pytest.approx(list(vt(res.q[i])[name][:3, 3]), abs=1e-12)
    # the crossing happens in the animation: the platform marker turns red near t = 0.5 s
    col = clips["/meshcat/parallel_ctc/markers/platform/<object>"].tracks["material.color"]
    reds = [f for f, c in zip(col.frames, col.values) if c == pytest.approx([0.85, 0.10, 0.10])]
    assert reds and 0.3 < np.mean(reds) / fps < 0.7
    v.close()


def test_animation_rejects_bad_result(fivebar):
    from types import SimpleNamespace

    from parallel_ctc.errors import InvalidInputError

    v = viz.RobotViewer(fivebar, locus=False)
    with pytest.raises(InvalidInputError, match=r"q \(N, 6\)"):
        viz.animate(v, SimpleNamespace(time=np.arange(3.0), q=np.zeros((3, 2))))
    v.close()


def test_write_demo_page(tmp_path):
    res = viz.kinematic_crossing(duration=1.0, rate=60.0)
    path = viz.write_demo_page(tmp_path / "out", res)
    assert path == tmp_path / "out" / "crossing.html" and path.is_file()
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # as open() would make it, not mkstemp's 0600
    assert "new MeshCat.Viewer" in path.read_text()


# ----------------------------------------------------------------------------- live server
def _dead(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    st = Path(f"/proc/{pid}/stat")
    return st.exists() and st.read_text().split(")")[1].split()[0] == "Z"


def test_viewer_close_stops_server_process(fivebar):
    v = viz.RobotViewer(fivebar, server=True, locus=False)
    pid = v.server_proc.pid
    assert not _dead(pid) and v.url.startswith("http://")
    v.close()
    assert v.server_proc.poll() is not None
    assert _dead(pid)
    v.close()  # idempotent


#: seconds after which a CLI that has not printed its prompt, or not exited on the signal, is taken as hung:
#: a loaded machine can take a minute for either
HANG = 600


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_cli_live_server_stops_on_signal(sig):
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from parallel_ctc.cli import main; sys.exit(main())",
                             "view", "fivebar", "--no-locus"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        line = ""
        while "Ctrl-C" not in line:
            line = proc.stdout.readline()
            assert line or proc.poll() is None, proc.stderr.read()
            assert time.monotonic() - t0 < HANG
        children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
        assert children, "the meshcat server child process was not found"
        server = int(children[0])
        proc.send_signal(sig)
        assert proc.wait(timeout=HANG) == 0
        assert _dead(server), "meshcat's server process outlived the CLI"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ----------------------------------------------------------------------------- headless browser
@pytest.fixture(scope="module")
def chromium():
    exe = viz.find_chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("CI is set but chromium is not installed: the browser tests must run in CI "
                        "(Debian: apt-get install chromium)")
        pytest.skip("chromium not found (Debian: apt-get install chromium); browser tests skipped outside CI")
    return exe


def _shot(chromium, page, tmp_path, name):
    import matplotlib.image as mimg
    from matplotlib.colors import rgb_to_hsv

    png = devtools.screenshot(chromium, page, tmp_path / f"{name}.png")  # once the viewer has drawn its frames
    img = mimg.imread(png)[..., :3]
    return img, rgb_to_hsv(img)


def _mask(hsv, part):
    lo, hi = HUES[part]
    h = hsv[..., 0] * 360
    return (h >= lo) & (h <= hi) & (hsv[..., 1] > 0.45) & (hsv[..., 2] > 0.35)


def _not_blank(img):
    flat = img.reshape(-1, 3)
    assert flat.std(axis=0).max() > 0.05, "the page rendered as a uniform image"
    assert np.mean(np.all(flat > 0.97, axis=1)) < 0.97, "the page is (almost) all white"


def _elongation(mask):
    """(minor/major std of the pixel cloud, angle of its major axis in degrees from horizontal)."""
    rows, cols = np.nonzero(mask)
    P = np.column_stack([cols, -rows]).astype(float)
    P -= P.mean(axis=0)
    w, V = np.linalg.eigh(np.cov(P.T))
    major = V[:, 1]
    return float(np.sqrt(w[0] / w[1])), float(np.degrees(np.arctan2(abs(major[1]), abs(major[0]))))


@pytest.mark.browser
def test_browser_fivebar_regular_pose(chromium, fivebar, tmp_path):
    page = viz.write_html(fivebar, tmp_path / "fivebar.html")
    img, hsv = _shot(chromium, page, tmp_path, "fivebar")
    _not_blank(img)
    for part, n_min in (("proximal", 1500), ("distal", 1500), ("platform", 200)):
        assert _mask(hsv, part).sum() > n_min, f"too few {part}-coloured pixels"
    ratio, angle = _elongation(_mask(hsv, "distal"))
    assert ratio > 0.25, "the distal links of the reference pose form a roof, not a line"


@pytest.mark.browser
def test_browser_fivebar_singular_pose_distal_links_aligned(chromium, fivebar, tmp_path):
    page = viz.write_html(fivebar, tmp_path / "sing.html", platform=[0.0, Y_SING])
    img, hsv = _shot(chromium, page, tmp_path, "sing")
    _not_blank(img)
    distal = _mask(hsv, "distal")
    assert distal.sum() > 1500 and _mask(hsv, "proximal").sum() > 1500
    ratio, angle = _elongation(distal)
    rows = np.nonzero(distal)[0]
    assert ratio < 0.08, f"orange pixels are not a line (minor/major = {ratio:.3f})"
    assert angle < 2.0, f"the aligned distal links are not horizontal ({angle:.2f} deg)"
    # a thin horizontal band: the vertical extent is a link's width, not a link's length
    assert np.percentile(rows, 98) - np.percentile(rows, 2) < 0.1 * (np.ptp(np.nonzero(distal)[1]))
    # the Type-2 marker is red (hue ~ 0) at the singular pose
    h = hsv[..., 0] * 360
    red = ((h < 8) | (h > 352)) & (hsv[..., 1] > 0.6) & (hsv[..., 2] > 0.5)
    assert red.sum() > 500


@pytest.mark.browser
def test_browser_3rrr(chromium, tmp_path):
    page = viz.write_html(load_robot("3rrr"), tmp_path / "3rrr.html")
    img, hsv = _shot(chromium, page, tmp_path, "3rrr")
    _not_blank(img)
    for part, n_min in (("proximal", 1500), ("distal", 1500), ("platform", 3000)):
        assert _mask(hsv, part).sum() > n_min, f"too few {part}-coloured pixels"


@pytest.mark.browser
def test_browser_animation_page(chromium, fivebar, tmp_path):
    res = viz.kinematic_crossing(fivebar, duration=0.5, rate=60.0)
    page = viz.write_demo_page(tmp_path, res)
    img, hsv = _shot(chromium, page, tmp_path, "crossing")
    _not_blank(img)
    for part in ("proximal", "distal", "platform"):
        assert _mask(hsv, part).sum() > 150, f"too few {part}-coloured pixels in the animation page"


# ----------------------------------------------------------------------------- page titles, legend, time readout
class _Run:
    """A logged motion with the true delta per sample (the shape of a simulation result)."""

    def __init__(self, log, robot, controller=None):
        from parallel_ctc.kinematics import analyze

        self.time, self.q, self.platform, self.platform_desired = log.time, log.q, log.platform, log.platform_desired
        data = robot.create_data()
        self.delta = np.array([analyze(robot, data, qk).delta for qk in log.q])
        if controller:
            self.controller = controller


def _title(html):
    import re

    return re.search(r"<title>(.*?)</title>", html).group(1)


def test_pages_are_titled_with_the_robot_and_what_they_show(fivebar, tmp_path):
    import html as _html

    pose = viz.write_html(fivebar, tmp_path / "pose.html", platform=[0.0, Y_SING]).read_text()
    title = _html.unescape(_title(pose))
    assert title.startswith("fivebar: pose x = 0 m, y = 0.08449 m") and "type2" in title
    assert _title(viz.write_html(fivebar, tmp_path / "ref.html").read_text()).startswith("fivebar: reference pose")
    log = viz.kinematic_crossing(fivebar, duration=0.5, rate=60.0)
    page = viz.write_demo_page(tmp_path, _Run(log, fivebar, "overconstraint_free")).read_text()
    assert _title(page) == "fivebar: overconstraint_free controller, 0.5 s animation"
    assert _title(viz.write_demo_page(tmp_path, log, name="replay.html").read_text()) == \
        "fivebar: kinematic replay (no controller), 0.5 s animation"
    # the legend names every colour drawn, with the thresholds of this robot; the paths only on animations
    legend = _html.unescape(page.split('id="pc-legend"')[1].split('id="pc-clock"')[0])
    for text in ("|delta| < eps = 0.03", "|delta| >= alpha eps = 0.12", "t_s arrow", "Type-2 locus", "platform path",
                 "desired path"):
        assert text in legend, text
    assert "platform path" not in pose and 'id="pc-clock"' not in pose  # a still page: no paths, no clock
    v = viz.RobotViewer(fivebar, locus=False)
    assert not any("locus" in text for _, text in v.legend())  # the locus only where it is drawn
    v.close()


@pytest.mark.browser
def test_browser_animation_time_readout_follows_the_playback(chromium, fivebar, tmp_path):
    """Paused at clip time 0.25 s, the readout shows the logged time t0 + 0.25 s and the delta of the frame
    shown (frame k = round(0.25 fps), the logged sample nearest to it); playing, it advances."""
    log = viz.kinematic_crossing(fivebar, duration=0.5, rate=60.0)
    run = _Run(log, fivebar, "ctc")
    page = viz.write_demo_page(tmp_path, run, fps=30.0)
    # from the start and playing, whatever the page did while the capture was taken (a 0.5 s clip may
    # be anywhere in its loop on a loaded machine, and its time wraps at the end). Never a hang: a clip
    # that does not move within 2000 animation frames resolves with what it shows; the assertions say so.
    probe = """new Promise(resolve => {
      const a = viewer.animator, el = document.getElementById('pc-clock');
      a.seek(0); a.play();
      let frames = 0, t1 = null, s1 = null;
      const later = () => {
        frames += 1;
        if (t1 === null) { if (frames >= 2) { t1 = a.time; s1 = el.textContent; } requestAnimationFrame(later); return; }
        if (Math.abs(a.time - t1) < 0.05 && frames < 2000) { requestAnimationFrame(later); return; }  // the clip loops
        const s2 = el.textContent;
        a.pause(); a.seek(0.25); a.display_progress(0.25);
        requestAnimationFrame(() => requestAnimationFrame(() => resolve([s1, s2, el.textContent])));
      };
      requestAnimationFrame(later);
    })"""
    devtools.screenshot(chromium, page, tmp_path / "clock.png", probe=probe)
    import json

    s1, s2, paused = json.loads((tmp_path / "clock.json").read_text())
    assert s1 != s2 and s1.startswith("t = ") and s2.startswith("t = ")
    k = round(0.25 * 30.0)
    i = int(np.argmin(np.abs(log.time - k / 30.0)))
    assert paused == f"t = {log.time[0] + 0.25:.3f} s, delta = {run.delta[i]:.3f}"
