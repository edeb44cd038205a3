"""``parallel-ctc export ROBOT --native FILE``: the self-contained robot file of the C++ API.

The file (format: :mod:`parallel_ctc.hotpath.native.robot_file`) holds the robot's Pinocchio model,
closures, actuated joints, the controller and estimator settings and, for the robots that ship
one, the experiment: the paper's for the five-bar, the reference crossing of
``robots/<name>/reference.yaml`` otherwise (its reference sampled on the control grid, the start
configuration, the simulated true robot: the plant's perturbed model, closures, friction,
saturation; the outcome's criteria: planned assembly modes, rest targets). A robot without a
reference crossing gets a reference holding ``q_ref`` for one second and the default plant.
``parallel_ctc::Robot::load`` reads it in C++ with no Python (docs/native-backend.md, "The C++
API"). Writing it needs no native build.
"""

from __future__ import annotations

import numpy as np

from .. import __version__
from .._files import write_atomically
from ..errors import InvalidInputError
from ..hotpath.native.robot_file import FORMAT_VERSION, LAW_NAMES, Records, model_archive, spec_records
from ..hotpath.spec import build_spec
from .common import check_output_file

# (pinocchio, experiments, control and simulation are imported where they are used: the export
# command's parser is built with every command's, and they would slow the start of all of them)

__all__ = ["export_native", "robot_file_text"]

#: the hold reference of a robot without a reference crossing (s)
HOLD_SECONDS = 1.0


def _robot_records(rec, robot, spec):
    import pinocchio as pin

    rec.i("format", [FORMAT_VERSION])
    rec.s("pinocchio", pin.__version__)
    rec.s("package", __version__)
    rec.s("name", spec.name)
    spec_records(rec, spec)
    rec.s("actuated_joints", "\n".join(str(j) for j in robot.actuated_joints))
    rec.i("actuated_is_prismatic", spec.actuated_is_prismatic)
    rec.i("platform_is_rotation", spec.platform_is_rotation)
    rec.d("q_ref", robot.q_ref)
    kinds, idx_q = [], []
    for jid in robot.platform_joint_ids:
        j = robot.model.joints[jid]
        ff = j.shortname() == "JointModelFreeFlyer"
        kinds.append(1 if ff else 0)
        idx_q.append(j.idx_q)
        if not ff and j.nq != 1:
            raise NotImplementedError(f"platform joint {robot.model.names[jid]} ({j.shortname()}): the C++ API "
                                      "reads platform coordinates of 1-DoF joints and free flyers")
    rec.i("platform.kind", kinds)
    rec.i("platform.idx_q", idx_q)


def _experiment(robot):
    """(name, plant config, controller config, sampled reference js, targets) of the robot's experiment,
    or None for a robot without a reference crossing."""
    from .. import experiments as ex

    if robot.name == "fivebar":
        plan = ex.paper_trajectory(robot)
        plant = ex.DEMO_PLANT
        js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, plant.control_period))
        return "paper", plant, ex.demo_config(robot), js, ex.PAPER_TARGETS()
    if robot.name not in ex.reference_robots():
        return None
    ref = ex.load_reference(robot.name)
    plan = ex.reference_plan(robot, ref)
    js = plan.sample(np.arange(0.0, float(plan.trajectory.times[-1]) + 1e-9, ref.plant.control_period))
    targets = [(float(w.t), np.asarray(w.x).tolist()) for w in plan.waypoints if w.kind == "rest"]
    return ref.title, ref.plant, ex.reference_config(robot, ref), js, targets


def _hold_reference(robot, dtc):
    from ..control import Reference

    N = int(round(HOLD_SECONDS / dtc)) + 1
    n = robot.n
    q_a = np.tile(np.asarray(robot.q_ref)[robot.idx_qa], (N, 1))
    z = np.zeros((N, n))
    return Reference(np.arange(N) * dtc, q_a, z, z, np.tile(robot.platform_coordinates(robot.q_ref), (N, 1)), z, z)


def _controller_records(rec, robot, cfg, reference, q0):
    from ..control import make_controller

    keep = []
    for name in LAW_NAMES:
        ctrl = make_controller(name, robot, reference, cfg, q0=q0)
        keep.append(bool(ctrl.uses_simplified and ctrl.platform_wrench == "keep"))
    rec.d("control.kp", ctrl.kp)
    rec.d("control.kv", ctrl.kv)
    rec.d("control.eta", ctrl.eta)
    rec.d("control.eps_alpha", [ctrl.eps, ctrl.alpha])
    rec.i("control.platform_wrench", keep)
    est = ctrl.kernel.estimator
    rec.d("estimator", [est.accept_residual, est.tol, est.bias_time, est.band_scale])


def _reference_records(rec, ref):
    rec.d("ref.time", ref.time)
    for key in ("q_a", "qd_a", "qdd_a", "xd", "xdd"):
        rec.d("ref." + key, getattr(ref, key))


def _plant_records(rec, robot, config, q0):
    import pinocchio as pin


    plant = config.make_plant(robot, q0=q0)
    rec.s("plant.model", model_archive(plant.model))
    cms = plant.cms
    rec.i("plant.six_d", [cm.type == pin.ContactType.CONTACT_6D for cm in cms])
    rec.i("plant.joint1", [cm.joint1_id for cm in cms])
    rec.i("plant.joint2", [cm.joint2_id for cm in cms])
    rec.d("plant.placement1", [cm.joint1_placement.homogeneous for cm in cms])
    rec.d("plant.placement2", [cm.joint2_placement.homogeneous for cm in cms])
    rec.i("plant.local", [cm.reference_frame == pin.ReferenceFrame.LOCAL for cm in cms])
    gains = []
    for cm in cms:
        bp = cm.m_baumgarte_parameters
        kp, kd = np.atleast_1d(np.asarray(bp.Kp, dtype=float)), np.atleast_1d(np.asarray(bp.Kd, dtype=float))
        if np.ptp(kp) > 0 or np.ptp(kd) > 0:
            raise NotImplementedError("per-row Baumgarte gains")
        gains.append((kp[0], kd[0]))
    rec.d("plant.baumgarte", gains)
    c = plant.config
    rec.d("plant.settings", [c.dt, c.coulomb_velocity, c.passive_friction, c.pin_radius,
                             -1.0 if c.closure_stiffness is None else c.closure_stiffness, c.closure_damping,
                             c.control_period])
    rec.i("plant.nsub", [plant.nsub])
    rec.i("plant.lam_rows", [(sl.start, sl.stop - sl.start) for sl in plant._lam_rows])
    rec.ragged("plant.leg_passive", plant._leg_passive)
    rec.d("plant.torque_limit", [] if plant.torque_limit is None else plant.torque_limit)
    if c.encoder_resolution or c.encoder_noise:
        raise NotImplementedError("a plant with encoder quantisation or noise")


def robot_file_text(robot) -> str:
    """The text of ``robot``'s robot file (see the module docstring)."""
    from ..control import ControllerConfig, Reference
    from ..simulation import PlantConfig

    spec = build_spec(robot)
    rec = Records()
    _robot_records(rec, robot, spec)
    exp = _experiment(robot)
    if exp is None:
        plant = PlantConfig()
        cfg = ControllerConfig.critically_damped(robot.n, 40.0)
        reference = _hold_reference(robot, plant.control_period)
        q0 = np.asarray(robot.q_ref, dtype=float)
        rec.i("experiment", [0])
    else:
        name, plant, cfg, js, targets = exp
        reference = Reference.from_joint_trajectory(js)
        q0 = np.asarray(js.q[0], dtype=float)
        rec.i("experiment", [1])
        rec.s("experiment.name", name)
        rec.d("experiment.x_desired", js.x)
        modes = [int(m) for m in np.sign(js.delta) if m != 0]
        rec.i("experiment.desired_modes", [m for k, m in enumerate(modes) if k == 0 or modes[k - 1] != m])
        rec.d("experiment.target_t", [t for t, _ in targets])
        rec.d("experiment.target_x", [x for _, x in targets])
        rec.d("experiment.tolerance", [2e-3, 2e-3])
    rec.d("experiment.q0", q0)
    rec.d("experiment.control_period", [plant.control_period])
    _reference_records(rec, reference)
    _controller_records(rec, robot, cfg, reference, q0)
    _plant_records(rec, robot, plant, q0)
    return rec.text()


def export_native(robot, path):
    """Write ``robot``'s robot file to ``path`` (atomically); returns the Path. NotImplementedError for
    what the C++ API does not cover (a platform joint of several DoF other than a free flyer, per-row
    Baumgarte gains, encoder noise)."""
    text = robot_file_text(robot)

    def write(tmp):
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)

    return write_atomically(path, write, "--native")


def add_arguments(p):
    """(no options of its own)"""


def export(robot, path, args) -> int:
    out = check_output_file(path, flag="--native")
    try:
        export_native(robot, out)
    except NotImplementedError as exc:
        raise InvalidInputError(f"--native: robot '{robot.name}' is not covered by the C++ API: {exc}") from None
    print(f"wrote {out} (robot file format {FORMAT_VERSION}: {robot.n} actuators, {len(robot.closures)} closures)")
    print(f"  C++: parallel_ctc::Robot::load(\"{out}\"); build against $(parallel-ctc native-prefix)")
    return 0
