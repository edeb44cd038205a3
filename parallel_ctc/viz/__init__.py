"""Meshcat views of parallel robots: poses, singularity information, animations, static pages.

The views need the ``viz`` extra (``pip install "parallel_ctc[viz]"``, i.e. meshcat);
meshcat and ``pinocchio.visualize`` are imported when a viewer is made, so
``import parallel_ctc.viz`` always works and a missing meshcat raises
:class:`~parallel_ctc.errors.MissingDependencyError` with the install command. The
matplotlib figures of simulation results are in :mod:`parallel_ctc.viz.plots`.

What a view shows (scene paths under ``/parallel_ctc``):

- the robot at a *closed* configuration, drawn from the URDF's visual geometry with
  Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer` (``/pinocchio/visuals``;
  a robot without visuals gets a sphere per joint);
- ``markers/actuated``: a purple disc on the axis of each actuated joint;
- ``markers/closures``: a black ball at each loop-closure point (both closure frames,
  which coincide on a closed configuration);
- ``markers/platform``: a disc under the platform (a ball for spatial robots) whose
  colour is the Type-2 proximity ``delta`` of :func:`parallel_ctc.kinematics.analyze`:
  red for ``|delta| < eps`` (the simplified-model zone of the controller), yellow at
  ``|delta| = alpha*eps / 2``, light grey for ``|delta| >= alpha*eps`` (see :func:`delta_color`);
- ``markers/t_s``: when ``|delta| < alpha*eps``, a double-headed magenta arrow along the
  platform-point velocity of the uncontrollable direction ``t_s`` (eq. 7; its sign is
  arbitrary), and a cyan one along its angular part when that is significant;
- ``locus`` (planar robots): the Type-2 locus ``delta = 0`` of the slice of the
  workspace through the shown pose, in the reference working mode (:func:`type2_locus`).

A viewer is either *offline* (default: the scene is recorded in-process and
:meth:`RobotViewer.static_html` packs it into a self-contained page, no server, no
port) or *live* (``server=True``: meshcat's web server, whose child process
:meth:`RobotViewer.close` stops).

Modules: :mod:`~parallel_ctc.viz.viewer` (:class:`RobotViewer`), :mod:`~parallel_ctc.viz.animation`
(logged motions, :func:`animate`), :mod:`~parallel_ctc.viz.pages` (static HTML pages),
:mod:`~parallel_ctc.viz.locus` (:func:`type2_locus`), :mod:`~parallel_ctc.viz.colors`,
:mod:`~parallel_ctc.viz.shapes` (placements and meshes of the overlays),
:mod:`~parallel_ctc.viz.mesh_paths` (which mesh files a page may embed),
:mod:`~parallel_ctc.viz.offline` (meshcat without a server), :mod:`~parallel_ctc.viz.browser`
(headless Chromium screenshots), :mod:`~parallel_ctc.viz.plots` (matplotlib figures),
:mod:`~parallel_ctc.viz.workspace` (workspace maps: reach, Type-1 / Type-2 loci, assembly modes;
:func:`workspace_map`, :func:`plot_workspace_map`, :func:`write_workspace_html`).
"""

from .animation import TrajectoryLog, animate, kinematic_crossing
from .browser import find_chromium, screenshot
from .colors import BACKGROUND, MARKER_COLORS, delta_color
from .locus import type2_locus
from .mesh_paths import check_mesh_paths, mesh_roots
from .offline import INSTALL_HINT
from .pages import write_animation_html, write_demo_page, write_html
from .plots import plot_run, plot_workspace
from .viewer import RobotViewer
from .workspace import WorkspaceMap, plot_workspace_map, workspace_map, write_workspace_html

__all__ = [
    "INSTALL_HINT",
    "RobotViewer",
    "TrajectoryLog",
    "delta_color",
    "type2_locus",
    "kinematic_crossing",
    "animate",
    "write_html",
    "write_animation_html",
    "write_demo_page",
    "find_chromium",
    "screenshot",
    "check_mesh_paths",
    "mesh_roots",
    "MARKER_COLORS",
    "BACKGROUND",
    "plot_run",
    "plot_workspace",
    "WorkspaceMap",
    "workspace_map",
    "plot_workspace_map",
    "write_workspace_html",
]
