"""The Meshcat viewer of a parallel robot: a pose with its singularity overlays, paths, animations.

What a view shows (scene paths under ``/parallel_ctc``): see :mod:`parallel_ctc.viz`.
meshcat (the ``viz`` extra) is imported when a viewer is made, so importing this module
works without it.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pinocchio as pin

from .._files import write_atomically
from ..errors import InvalidInputError
from ..geometry import inverse_geometry
from ..kinematics import analyze
from .colors import BACKGROUND, MARKER_COLORS, _hex, delta_color
from .locus import _cached_locus, _is_planar
from .mesh_paths import check_mesh_paths
from .offline import _RecordingWindow, _require_meshcat, page_overlay
from .shapes import _fallback_visuals, _homog, _joint_axis, _ribbon, _rot_y_to


class RobotViewer:
    """A Meshcat view of a parallel robot (what is drawn: see :mod:`parallel_ctc.viz`).

    ``RobotViewer(robot)`` records the scene offline (use :meth:`static_html`);
    ``RobotViewer(robot, server=True)`` starts meshcat's server (``url``), whose child
    process :meth:`close` stops (also on ``with RobotViewer(...) as v:`` exit).
    ``zmq_url`` connects to an already running ``meshcat-server`` instead (not stopped
    by close). ``camera``: ``"auto"`` (planar robots: looking straight down -z at the
    plane; spatial robots: an oblique view) or ``None`` (meshcat's default).
    ``locus``: draw the Type-2 locus of planar robots (computed once, then cached on the
    viewer; False to skip).
    """

    def __init__(self, robot, *, server: bool = False, zmq_url: str | None = None,
                 camera: str | None = "auto", locus: bool = True, locus_resolution: int = 49,
                 allow_external_meshes: bool = False):
        meshcat = _require_meshcat()
        from pinocchio.visualize import MeshcatVisualizer  # with meshcat (the optional viz extra)

        if robot.q_ref is None:
            raise InvalidInputError(f"robot '{robot.name}' has no closed reference configuration (load it with check=True)")
        if camera not in ("auto", None):
            raise InvalidInputError(f"camera must be 'auto' or None, got {camera!r}")
        self.robot = robot
        self.data = robot.create_data()
        self.planar = _is_planar(robot)
        self._camera = camera
        self._want_locus = bool(locus) and self.planar
        self._locus_resolution = int(locus_resolution)
        self._locus_key = None
        self.locus: list[np.ndarray] = []
        self._closed = False
        if server or zmq_url is not None:
            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        else:
            self.vis = meshcat.Visualizer(window=_RecordingWindow())
        self.server_proc = getattr(self.vis.window, "server_proc", None)
        visual = robot.visual_model
        if visual is None or len(visual.geometryObjects) == 0:
            visual = _fallback_visuals(robot)
        check_mesh_paths(robot, visual, allow_external=allow_external_meshes)  # before any mesh is read
        self.visual_model = visual
        self.viz = MeshcatVisualizer(robot.model, None, visual)
        self.viz.initViewer(viewer=self.vis)
        self.viz.loadViewerModel(rootNodeName="pinocchio")
        self.vis["/Background"].set_property("top_color", list(BACKGROUND))
        self.vis["/Background"].set_property("bottom_color", list(BACKGROUND))
        if self.planar:
            self.vis["/Grid"].set_property("visible", False)
            self.vis["/Axes"].set_property("visible", False)
        self._init_sizes()
        self._build_markers()
        self.q = None
        self.display(robot.q_ref)

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str | None:
        """The web URL of the live server (None offline)."""
        return getattr(self.vis.window, "web_url", None)

    def close(self) -> None:
        """Stop meshcat's server child process (if this viewer started one) and wait for it.

        Idempotent. Killing only the Python parent would leave the server running.
        """
        if self._closed:
            return
        self._closed = True
        proc = self.server_proc
        window = self.vis.window
        sock = getattr(window, "zmq_socket", None)
        if sock is not None:
            try:
                sock.close(linger=0)
            except Exception:  # pragma: no cover
                pass
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:  # pragma: no cover - server ignoring SIGTERM
                proc.kill()
                proc.wait(timeout=5)
        if proc is not None:
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ scene
    def _build_markers(self) -> None:
        import meshcat.geometry as mg  # the optional viz extra

        L = self.robot.characteristic_length
        m = self.vis["parallel_ctc/markers"]
        mat = lambda key, **kw: mg.MeshLambertMaterial(color=_hex(MARKER_COLORS[key]), **kw)  # noqa: E731
        for k, name in enumerate(self.robot.actuated_joints):
            m["actuated"][name].set_object(mg.Cylinder(0.06 * L, 0.22 * L), mat("actuated"))
        for c in self.robot.closures:
            for f in (c.frame1, c.frame2):
                m["closures"][f"{c.name}_{f}"].set_object(mg.Sphere(0.055 * L), mat("closure"))
        self._set_platform_marker((0.78, 0.78, 0.78))
        for key, node in (("t_s", "t_s/linear"), ("t_s_angular", "t_s/angular")):
            a = m[node]
            a["shaft"].set_object(mg.Cylinder(1.0, 0.025 * L), mat(key))
            a["head_plus"].set_object(mg.Cylinder(0.22 * L, radiusTop=0.0, radiusBottom=0.08 * L), mat(key))
            a["head_minus"].set_object(mg.Cylinder(0.22 * L, radiusTop=0.08 * L, radiusBottom=0.0), mat(key))

    def _geometry_corners(self, q) -> list[np.ndarray]:
        """World corners (8, 3) of each visual's local bounding box at q (for framing)."""
        viz = self.viz
        pin.forwardKinematics(viz.model, viz.data, q)
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        out = []
        for k, g in enumerate(viz.visual_model.geometryObjects):
            M = viz.visual_data.oMg[k]
            try:
                g.geometry.computeLocalAABB()
                lo, hi = np.asarray(g.geometry.aabb_local.min_), np.asarray(g.geometry.aabb_local.max_)
            except Exception:  # meshes without a local AABB: the origin only
                lo = hi = np.zeros(3)
            lo, hi = lo * g.meshScale, hi * g.meshScale
            corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
            out.append(corners @ M.rotation.T + M.translation)
        return out

    def _init_sizes(self) -> None:
        """Sizes of the overlays from the robot's geometry at the reference pose.

        ``platform_radius``: the in-plane radius of the platform's visuals (the delta
        disc is drawn a little larger, so it shows as a coloured rim);
        ``overlay_z`` (planar robots): the height of the locus and path ribbons, halfway
        between the top of the fixed base visuals and the plane z = 0 of the links.
        """
        robot = self.robot
        L = robot.characteristic_length
        corners = self._geometry_corners(robot.q_ref)
        pj = robot.platform_joint_ids
        d = self.viz.data
        p_plat = d.oMi[pj[-1]].translation
        r_plat, base_top = 0.0, -0.06 * L
        for g, C in zip(self.viz.visual_model.geometryObjects, corners):
            if g.parentJoint in pj:
                r_plat = max(r_plat, float(np.max(np.linalg.norm((C - p_plat)[:, :2], axis=1))) / math.sqrt(2))
            if g.parentJoint == 0 and np.max(C[:, 2]) < 0:
                base_top = max(base_top, float(np.max(C[:, 2])))
        self.platform_radius = max(r_plat, 0.1 * L)
        self.overlay_z = base_top / 2 if self.planar else 0.0

    def _set_platform_marker(self, color) -> None:
        import meshcat.geometry as mg  # the optional viz extra

        L = self.robot.characteristic_length
        node = self.vis["parallel_ctc/markers/platform"]
        radius = max(0.32 * L, 1.3 * self.platform_radius)
        node.set_object(mg.Cylinder(0.02 * L, radius), mg.MeshLambertMaterial(color=_hex(color)))

    def _marker_poses(self, q) -> dict[str, Any]:
        """Transforms (4x4) / properties of every overlay at configuration q, plus the report."""
        robot, d = self.robot, self.data.pin_data
        L = robot.characteristic_length
        rep = analyze(robot, self.data, q)
        pin.forwardKinematics(robot.model, d, q)
        pin.updateFramePlacements(robot.model, d)
        pin.computeJointJacobians(robot.model, d, q)
        out: dict[str, Any] = {"report": rep, "T": {}, "visible": {}}
        T = out["T"]
        for name, jid in zip(robot.actuated_joints, robot.actuated_joint_ids):
            M = d.oMi[jid]
            axis = M.rotation @ _joint_axis(robot.model.joints[jid])
            T[f"parallel_ctc/markers/actuated/{name}"] = _homog(_rot_y_to(axis), M.translation)
        for c in robot.closures:
            for f, fid in ((c.frame1, c.frame1_id), (c.frame2, c.frame2_id)):
                T[f"parallel_ctc/markers/closures/{c.name}_{f}"] = _homog(None, d.oMf[fid].translation)
        pj = robot.platform_joint_ids[-1]
        p_plat = d.oMi[pj].translation.copy()
        # the delta disc: under the platform, normal to its z axis (planar robots: to world z)
        nz = np.array([0.0, 0.0, 1.0]) if self.planar else d.oMi[pj].rotation[:, 2]
        below = (p_plat[2] - self.overlay_z) / 2 if self.planar else 0.0
        T["parallel_ctc/markers/platform"] = _homog(_rot_y_to(nz), p_plat - nz * (below if self.planar else 0.0))
        out["color"] = delta_color(rep.delta, robot.eps, robot.alpha)
        near = np.isfinite(rep.delta) and abs(rep.delta) < robot.alpha * robot.eps
        t = np.asarray(rep.t_s, dtype=float)
        # world twist of the platform body when the platform coordinates move along t_s:
        # the platform joints' columns of its LOCAL_WORLD_ALIGNED joint Jacobian
        Jx = pin.getJointJacobian(robot.model, d, pj, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, robot.idx_x]
        tw = Jx @ t if t.shape == (robot.n,) and np.all(np.isfinite(t)) else np.zeros(6)
        lin, ang = tw[:3], tw[3:] * L
        scale = max(np.linalg.norm(lin), np.linalg.norm(ang), 1e-12)
        for key, vec in (("linear", lin), ("angular", ang)):
            show = bool(near and np.linalg.norm(vec) > 0.2 * scale)
            out["visible"][f"parallel_ctc/markers/t_s/{key}"] = show
            u = vec / np.linalg.norm(vec) if np.linalg.norm(vec) > 0 else np.array([1.0, 0, 0])
            R = _rot_y_to(u)
            half = 0.6 * L
            base = p_plat + (np.array([0, 0, 0.05 * L]) if self.planar else 0.0)
            shaft = _homog(R, base)
            shaft[:3, :3] = R @ np.diag([1.0, 2 * half, 1.0])  # unit-height cylinder scaled to the length
            T[f"parallel_ctc/markers/t_s/{key}/shaft"] = shaft
            T[f"parallel_ctc/markers/t_s/{key}/head_plus"] = _homog(R, base + u * (half + 0.11 * L))
            T[f"parallel_ctc/markers/t_s/{key}/head_minus"] = _homog(R, base - u * (half + 0.11 * L))
        return out

    def _visual_transforms(self, q) -> dict[str, np.ndarray]:
        from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform  # the viz extra

        viz = self.viz
        pin.forwardKinematics(viz.model, viz.data, q)
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        out = {}
        for k, g in enumerate(viz.visual_model.geometryObjects):
            Tg = viz.visual_data.oMg[k].homogeneous
            out[viz.getViewerNodeName(g, pin.GeometryType.VISUAL)] = applyScalingOnHomegeneousTransform(Tg, g.meshScale)
        return out

    def display(self, q, *, reframe: bool = True) -> Any:
        """Show the robot at the tree configuration q (nq,) with its singularity overlays.

        q should be closed (e.g. from :func:`~parallel_ctc.geometry.inverse_geometry`);
        returns the :class:`~parallel_ctc.kinematics.KinematicsReport` at q. With
        ``camera="auto"`` the view is reframed on q unless ``reframe=False``.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.model.nq,) or not np.all(np.isfinite(q)):
            raise InvalidInputError(f"q must be {self.robot.model.nq} finite values, got shape {q.shape}")
        self.q = q.copy()
        self.viz.display(q)
        mk = self._marker_poses(q)
        for path, T in mk["T"].items():
            self.vis[path].set_transform(T)
        for path, vis in mk["visible"].items():
            self.vis[path].set_property("visible", vis)
        self._set_platform_marker(mk["color"])
        if self._want_locus:
            self._draw_locus(self.robot.platform_coordinates(q))
        if self._camera == "auto" and reframe:
            self.set_camera_auto(q)
        return mk["report"]

    def show_platform(self, x: Sequence[float], working_mode=None) -> Any:
        """Close the robot at platform coordinates x (IGM, reference working mode) and show it."""
        q = inverse_geometry(self.robot, self.data, x, guess=self.q, working_mode=working_mode)
        return self.display(q)

    def _draw_locus(self, x) -> None:
        import meshcat.geometry as mg  # the optional viz extra

        rot = self.robot.platform_is_rotation
        key = tuple(np.round(np.asarray(x)[rot], 6))
        if key == self._locus_key:
            return
        self._locus_key = key
        self.locus = _cached_locus(self.robot, x, self._locus_resolution)
        node = self.vis["parallel_ctc/locus"]
        node.delete()
        L = self.robot.characteristic_length
        mat = mg.MeshBasicMaterial(color=_hex(MARKER_COLORS["locus"]))
        for k, line in enumerate(self.locus):
            pts = line.copy()
            pts[:, 2] = self.overlay_z  # under the links, above the base
            node[f"branch_{k}"].set_object(_ribbon(pts, 0.03 * L), mat)

    def draw_path(self, name: str, points: np.ndarray, color=(0.1, 0.1, 0.1), width: float | None = None) -> None:
        """Draw a polyline (k, 3) of world points (m) at ``/parallel_ctc/paths/<name>``."""
        import meshcat.geometry as mg  # the optional viz extra

        P = np.asarray(points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or len(P) < 2:
            raise InvalidInputError(f"a path needs shape (k >= 2, 3), got {P.shape}")
        node = self.vis["parallel_ctc/paths"][name]
        if self.planar:
            P = P.copy()
            P[:, 2] = self.overlay_z + (1e-4 if name == "platform" else 0.0)
            w = 0.03 * self.robot.characteristic_length if width is None else width
            node.set_object(_ribbon(P, w), mg.MeshBasicMaterial(color=_hex(color)))
        else:
            node.set_object(mg.Line(mg.PointsGeometry(P.T.astype(np.float32)), mg.LineBasicMaterial(color=_hex(color), linewidth=3)))

    # ------------------------------------------------------------------ camera
    def set_camera(self, target, position) -> None:
        """Orbit the default camera around ``target`` from ``position`` (world points, m)."""
        target = np.asarray(target, dtype=float)
        rel = np.asarray(position, dtype=float) - target
        # meshcat's orbit controls always look at the world origin: translate the scene
        # (this package's objects, the grid and the axes) by -target instead
        shift = _homog(None, -target)
        self.vis.set_transform(shift)
        self.vis["/Grid"].set_transform(shift)
        self.vis["/Axes"].set_transform(shift)
        # the camera lives in a frame rotated by +90 deg about x (three.js is y-up):
        # world (x, y, z) is (x, z, -y) there
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [float(rel[0]), float(rel[2]), float(-rel[1])])

    def set_camera_auto(self, q=None, extra_points=None) -> None:
        """Frame the robot (and the locus, and ``extra_points`` (k, 3)) at q.

        Planar robots: looking straight down the -z axis at the plane (face on, x to
        the right, y up); spatial robots: an oblique view from (+x, -y, +z).
        """
        pts = self._scene_points(self.q if q is None else q)
        if extra_points is not None:
            pts = np.vstack([pts, np.asarray(extra_points, dtype=float).reshape(-1, 3)])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        c = (lo + hi) / 2
        fov = math.radians(75.0)
        aspect = 4.0 / 3.0
        half_h = max((hi[1] - lo[1]) / 2, (hi[0] - lo[0]) / 2 / aspect, 1e-3)
        # (planar: the nearest drawn points are at most hi[2] above the plane)
        if self.planar:
            d = 1.2 * half_h / math.tan(fov / 2) + hi[2]
            self.set_camera(c, c + [0.0, -1e-4 * d, d])  # a hair off-axis keeps the orbit controls' "up" defined
        else:
            r = 0.5 * float(np.linalg.norm(hi - lo))
            d = 1.5 * r / math.tan(fov / 2)
            direction = np.array([1.0, -1.6, 0.9])
            self.set_camera(c, c + d * direction / np.linalg.norm(direction))

    def _scene_points(self, q) -> np.ndarray:
        robot_pts = np.vstack(self._geometry_corners(q))
        # the overlays around the platform (delta disc, t_s arrows reach 0.82 L from it)
        pin.forwardKinematics(self.robot.model, self.data.pin_data, q)
        p = self.data.pin_data.oMi[self.robot.platform_joint_ids[-1]].translation
        r = 0.9 * self.robot.characteristic_length
        robot_pts = np.vstack([robot_pts, p + r * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])])
        lo, hi = robot_pts.min(axis=0), robot_pts.max(axis=0)
        pad = 0.5 * (hi - lo)
        pts = [robot_pts]
        for line in self.locus:  # the locus where it is near the robot (zoom out for the rest)
            near = np.all((line >= lo - pad) & (line <= hi + pad), axis=1)
            pts.append(line[near])
        return np.vstack(pts)

    # ------------------------------------------------------------------ output
    def legend(self) -> list:
        """[(RGB in [0, 1], text)]: what the colours of this view mean, only for what it draws (the locus when
        drawn, the paths after :meth:`draw_result_paths`). Used by :meth:`set_page`."""

        r = self.robot
        out = [(delta_color(0.0, r.eps, r.alpha), f"platform marker: |delta| < eps = {r.eps:.3g} (simplified model)"),
               (delta_color(0.5 * r.alpha * r.eps, r.eps, r.alpha), f"|delta| = alpha eps / 2 = {0.5 * r.alpha * r.eps:.3g}"),
               (delta_color(1.0, r.eps, r.alpha), f"|delta| >= alpha eps = {r.alpha * r.eps:.3g}"),
               (MARKER_COLORS["t_s"], "t_s arrow: uncontrollable direction (|delta| < alpha eps)"),
               (MARKER_COLORS["actuated"], "actuated joints"), (MARKER_COLORS["closure"], "loop closures")]
        if self.locus:
            out.append((MARKER_COLORS["locus"], "Type-2 locus (delta = 0) of this slice"))
        if getattr(self, "_paths_drawn", False):
            out += [(MARKER_COLORS["path"], "platform path"), (MARKER_COLORS["desired"], "desired path")]
        return out

    def set_page(self, title: str, *, legend=None, clock: bool | None = None) -> None:
        """Name the page :meth:`static_html` writes (offline viewers): ``title`` as its <title> and heading,
        a legend of the colours (default :meth:`legend`) and, after :meth:`animate` (``clock`` None: when an
        animation is loaded), a readout of the animation's time (s) and delta that follows the playback."""

        win = self.vis.window
        if not hasattr(win, "overlay"):
            return  # a live server's page is meshcat's own
        clk = getattr(self, "_clock", None) if clock in (None, True) else None
        win.title = title
        win.overlay = page_overlay(title, self.legend() if legend is None else legend, clk)

    def static_html(self) -> str:
        """A self-contained HTML page of the current scene (opens with no server)."""
        return self.vis.static_html()

    def write_html(self, path) -> Path:
        """Write :meth:`static_html` to ``path`` (parent folders created) atomically (a temporary
        file in the same folder, then ``os.replace``); return the path."""
        text = self.static_html()
        return write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"), "HTML page")

    def draw_result_paths(self, result) -> None:
        """Draw the platform path of ``result`` (black) and its desired path (grey, wider, under it).

        ``result`` as in :meth:`animate`; with ``camera="auto"`` the view is reframed on
        the whole motion (robot at a few of its poses plus the paths).
        """
        robot = self.robot
        Q = np.asarray(result.q, dtype=float)
        plat = getattr(result, "platform", None)
        if plat is None:
            plat = np.array([robot.platform_coordinates(qk) for qk in Q])
        desired = getattr(result, "platform_desired", None)
        L = robot.characteristic_length
        if desired is not None:
            self.draw_path("desired", _platform_points(self, np.asarray(desired, dtype=float), Q[0]),
                           MARKER_COLORS["desired"], width=0.09 * L if self.planar else None)
        plat_pts = _platform_points(self, np.asarray(plat, dtype=float), Q[0])
        self.draw_path("platform", plat_pts, MARKER_COLORS["path"])
        self._paths_drawn = True
        if self._camera == "auto":
            sub = Q[:: max(1, len(Q) // 8)]
            extra = [plat_pts] + [np.vstack(self._geometry_corners(qk)) for qk in list(sub) + [Q[-1]]]
            self.set_camera_auto(self.q, extra_points=np.vstack(extra))

    def animate(self, result, *, fps: float = 30.0, play: bool = True, repetitions: int = 1000) -> Any:
        """Load a meshcat animation of ``result`` into this viewer and return it.

        ``result``: any object with ``time`` (N,) s and ``q`` (N, nq) closed tree
        configurations; optional ``platform`` (N, n) and ``platform_desired`` (N, n)
        (e.g. a simulation result or a :class:`~parallel_ctc.viz.TrajectoryLog`). Animation frame k is the
        logged sample nearest to ``time[0] + k / fps`` (subsampling, no interpolation of
        q, so every shown pose is a logged closed one) and the clip runs at ``fps``, so
        the animation's clock is the logged time (shifted to start at 0). Animated:
        every visual body, the actuated/closure markers, the platform marker (position
        and delta colour) and the t_s arrows. Drawn once, static: the platform path
        (from ``platform``, else from q; black) and the desired path (grey, drawn as a
        wider ribbon under it so both stay visible where they coincide), and, for planar
        robots, the Type-2 locus of the first pose's slice. Play, pause and scrub with
        meshcat's "Open Controls" > Animations.
        """
        from meshcat.animation import Animation  # the optional viz extra

        robot = self.robot
        t = np.asarray(result.time, dtype=float).ravel()
        Q = np.asarray(result.q, dtype=float)
        if t.ndim != 1 or len(t) < 2 or Q.shape != (len(t), robot.model.nq):
            raise InvalidInputError(
                f"result needs time (N,) with N >= 2 and q (N, {robot.model.nq}); got time {t.shape}, q {Q.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0)):
            raise InvalidInputError("result.time must be finite and non-decreasing")
        if not np.isfinite(fps) or fps <= 0:
            raise InvalidInputError(f"fps must be positive, got {fps}")
        self.display(Q[0])
        self.draw_result_paths(result)
        n_frames = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
        anim = Animation(default_framerate=int(round(fps)) if abs(fps - round(fps)) < 1e-9 else fps)
        frames = []
        for k in range(n_frames):
            tk = t[0] + k / fps
            i = int(np.clip(np.searchsorted(t, tk), 1, len(t) - 1))
            i = i - 1 if abs(t[i - 1] - tk) <= abs(t[i] - tk) else i
            frames.append(i)
            with anim.at_frame(self.vis, k) as frame:
                for path, T in self._visual_transforms(Q[i]).items():
                    frame[path].set_transform(T)
                mk = self._marker_poses(Q[i])
                for path, T in mk["T"].items():
                    frame[path].set_transform(T)
                for path, vis in mk["visible"].items():
                    frame[path].set_property("visible", "boolean", bool(vis))
                frame["parallel_ctc/markers/platform/<object>"].set_property("material.color", "color", list(mk["color"]))
        self.vis.set_animation(anim, play=play, repetitions=repetitions)
        delta = getattr(result, "delta", None)
        delta = None if delta is None or np.shape(delta) != (len(t),) else np.asarray(delta, dtype=float)[frames]
        #: the page's time readout (set_page): clip time 0 is logged time t0; frame k shows sample frames[k]
        self._clock = {"t0": float(t[0]), "fps": float(fps), "frames": t[frames].tolist(),
                       "delta": None if delta is None or not np.all(np.isfinite(delta)) else delta.tolist()}
        return anim


def _platform_points(viewer, X, q_like) -> np.ndarray:
    """World positions of the platform for platform coordinates X (N, n)."""
    robot = viewer.robot
    d = robot.create_data().pin_data
    pj = robot.platform_joint_ids[-1]
    out = np.empty((len(X), 3))
    for k, x in enumerate(X):
        qk = robot.set_platform(q_like, x)
        pin.forwardKinematics(robot.model, d, qk)
        out[k] = d.oMi[pj].translation
    return out
