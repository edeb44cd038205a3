"""Commands that answer one question about a robot: check, kinematics, modes, dynamics."""

from __future__ import annotations

import numpy as np

from .common import _coordinate, _fmt, _print_json, add_pose_args, add_working_mode_arg, arg_number, command
from .native import backend_line


# ------------------------------------------------------------------------------ units
#: units of the configuration coordinates of each Pinocchio joint (a quaternion's or a (cos, sin)
#: pair's components are dimensionless, "1")
_JOINT_UNITS = {"RX": ["rad"], "RY": ["rad"], "RZ": ["rad"], "RevoluteUnaligned": ["rad"],
                "PX": ["m"], "PY": ["m"], "PZ": ["m"], "PrismaticUnaligned": ["m"],
                "RUBX": ["1", "1"], "RUBY": ["1", "1"], "RUBZ": ["1", "1"], "RevoluteUnboundedUnaligned": ["1", "1"],
                "FreeFlyer": ["m"] * 3 + ["1"] * 4, "Spherical": ["1"] * 4, "SphericalZYX": ["rad"] * 3,
                "Translation": ["m"] * 3, "Planar": ["m", "m", "1", "1"]}


def configuration_units(robot) -> list:
    """The unit of each tree configuration coordinate q (nq,): rad, m, or "1" (dimensionless) for the components of a
    quaternion or (cos, sin) pair; "?" for a joint type this table does not know."""
    out = []
    m = robot.model
    for j in range(1, m.njoints):
        kind = m.joints[j].shortname().removeprefix("JointModel")
        units = _JOINT_UNITS.get(kind, ["?"] * m.joints[j].nq)
        out += units if len(units) == m.joints[j].nq else ["?"] * m.joints[j].nq
    return out


def coordinate_units(robot) -> dict:
    """Per coordinate: ``platform`` (m or rad, ``robot.platform_is_rotation``), ``actuated`` (rad or m,
    ``robot.actuated_is_prismatic``), ``effort`` (N m or N) and ``platform_effort`` (the wrench w_p on the
    platform coordinates: N along a length, N m along an angle)."""
    rot = [bool(r) for r in robot.platform_is_rotation]
    pri = [bool(p) for p in robot.actuated_is_prismatic]
    return {"platform": ["rad" if r else "m" for r in rot], "actuated": ["m" if p else "rad" for p in pri],
            "effort": ["N" if p else "N m" for p in pri], "platform_effort": ["N m" if r else "N" for r in rot]}


def _per(num, den):
    """Entry units of a matrix mapping den-unit vectors to num-unit ones: [[num_i/den_j]]."""
    return [[a if b == "1" else (f"{a}/{b}" if " " not in b and "/" not in b else f"{a}/({b})") for b in den] for a in num]


def _rate(units, order):
    return [u + ("/s" if order == 1 else "/s^2") for u in units]


def _unit_text(unit) -> str:
    """The units of a printed field: "(m, m, rad)" for a vector, one unit for a matrix whose entries share it,
    else one row of units per matrix row."""
    if isinstance(unit, str):
        return f"({unit})"
    if unit and isinstance(unit[0], list):
        flat = {u for row in unit for u in row}
        if len(flat) == 1:
            return f"(every entry in {flat.pop()})"
        return "(units, entry by entry: " + "; ".join(", ".join(row) for row in unit) + ")"
    if len(set(unit)) == 1 and len(unit) > 3:
        return f"(all in {unit[0]})"
    return "(" + ", ".join(unit) + ")"


def _print_fields(out, units, skip=()):
    """``key: value (units)`` for every field of ``out`` (a matrix's rows indented under its key)."""
    for k, v in out.items():
        if k in skip or k == "units" or (k == "hint" and not v):
            continue
        u = units.get(k)
        tail = "" if u is None else " " + _unit_text(u)
        if isinstance(v, (np.ndarray, list)) or v is None:
            txt = _fmt(v)
            if "\n" in txt:
                print(f"{k}:{tail}\n" + "\n".join("  " + ln for ln in txt.splitlines()))
            else:
                print(f"{k}: {txt}" + ("" if v is None else tail))
        else:
            print(f"{k}: {v}" + tail)


# ------------------------------------------------------------------------------ check
def _setup_check(p):
    p.add_argument("robot", help="built-in robot name (fivebar, 3rrr, gough_stewart, delta; cassie_leg with "
                                 "example-robot-data) or path to a closure .yaml / .urdf / MuJoCo .xml / SDF .sdf")
    p.add_argument("--platform-joints", nargs="+", metavar="J", default=None,
                   help="MJCF robot without a YAML beside it: the joints that carry the platform (docs/mujoco.md)")
    p.add_argument("--json", action="store_true", help="print JSON")


@command("check", "load and validate a robot, print its structure and a closed configuration")(_setup_check)
def _check(args) -> int:
    from .. import analyze, load_robot

    robot = load_robot(args.robot, backend=args.backend, platform=args.platform_joints)
    data = robot.create_data()
    rep = analyze(robot, data, robot.q_ref)
    from ..geometry import closure_residual, working_mode

    res = float(np.max(np.abs(closure_residual(robot, data, robot.q_ref))))
    if args.json:
        _print_json({
            "name": robot.name, "dof": robot.n, "actuated_joints": list(robot.actuated_joints),
            "passive_joints": list(robot.passive_joints), "platform_joints": list(robot.platform_joints),
            "closures": [{"name": c.name, "frames": [c.frame1, c.frame2], "kind": c.kind, "rows": list(c.rows)} for c in robot.closures],
            "mobility": robot.model.nv - robot.nc, "q": robot.q_ref, "actuated": robot.actuated(robot.q_ref),
            "platform": robot.platform_coordinates(robot.q_ref), "closure_residual": res,
            "singularity": rep.singularity, "delta": rep.delta,
            "backend": backend_line(robot)[0], "backend_reason": backend_line(robot)[1],
            "idle_motions": [{"joints": list(m.joints), "direction": list(m.direction), "locked_joint": m.locked_joint,
                              "locked_value": m.locked_value, "unit": m.unit, "kept": m.kept, "inertia": m.inertia,
                              "inertia_unit": "kg m^2" if m.unit == "rad" else "kg",
                              "relative_inertia": m.relative_inertia, "force_fraction": m.force_fraction,
                              "lock_margin": None if m.lock_margin != m.lock_margin else m.lock_margin}
                             for m in robot.idle_motions],
            "joint_conversions": [{"joint": j, "type": t} for j, t in robot.joint_conversions],
            "missing_meshes": list(robot.missing_meshes),
            "external_meshes": list(getattr(robot, "external_meshes", ())),
        })
        return 0
    print(robot.summary())
    print(f"  mobility: nv - rank(K) = {robot.model.nv} - {robot.nc} = {robot.model.nv - robot.nc} (= {robot.n} actuators)")
    print("closed reference configuration:")
    print(f"  q        = {_fmt(robot.q_ref)}")
    print(f"  actuated = {_fmt(robot.actuated(robot.q_ref))}")
    print(f"  platform = {_fmt(robot.platform_coordinates(robot.q_ref))}")
    print(f"  closure residual = {res:.2e}, working mode {working_mode(robot, data, robot.q_ref)}")
    print(f"  singularity: {rep.singularity}, delta = {rep.delta:.4f}")
    backend, why = backend_line(robot)
    print(f"hot-path backend: {backend}" + (f" ({why})" if why else " (C++ kernels, docs/native-backend.md)"))
    return 0


# ------------------------------------------------------------------------------ kinematics
def _setup_kin(p):
    add_pose_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")


def kinematics_dict(robot, data, q) -> dict:
    from ..kinematics import analyze
    from ..geometry import working_mode

    rep = analyze(robot, data, q)
    cu = coordinate_units(robot)
    dimensionless = "dimensionless"
    gap = "m"  # the closure rows of A and B: point rows (m); frame orientation rows in rad
    if any(r >= 3 for c in robot.closures for r in c.rows):
        gap = "m|rad"
    n = robot.n
    units = {"q": configuration_units(robot), "actuated": cu["actuated"], "platform": cu["platform"],
             "A": _per([gap] * n, cu["platform"]), "B": _per([gap] * n, cu["actuated"]),
             "J_inv": _per(cu["actuated"], cu["platform"]), "delta": dimensionless,
             "t_s": "dimensionless unit vector of the scaled platform velocities", "beta": dimensionless,
             "t_1": "dimensionless unit vector of the scaled actuated velocities", "cond_A": dimensionless,
             "cond_B": dimensionless, "cond_J_inv": dimensionless, "eps": dimensionless}
    return {
        "q": q, "actuated": robot.actuated(q), "platform": robot.platform_coordinates(q),
        "A": rep.A, "B": rep.B, "J_inv": rep.J_inv, "delta": rep.delta, "t_s": rep.t_s,
        "rank_loss": rep.rank_loss, "singularity": rep.singularity, "assembly_mode": rep.assembly_mode,
        "working_mode": list(working_mode(robot, data, q)),
        "cond_A": rep.cond_A, "cond_B": rep.cond_B, "cond_J_inv": rep.cond_J,
        # Type-1 proximity and direction, the coordinate-singularity flag, the near-Type-2 flag
        # (|delta| < eps, see KinematicsReport) and what to do at a singularity ("" elsewhere)
        "beta": rep.beta, "t_1": rep.t_1, "type1": rep.type1, "coordinates": rep.coordinates,
        "near_type2": rep.near_type2, "eps": robot.eps, "hint": rep.hint,
        # the unit of each field: a string, one per vector entry, or one per matrix entry
        "units": units,
    }


@command("kinematics", "closed configuration, A, B, J_inv, delta, t_s and singularity status at a platform pose")(_setup_kin)
def _kinematics(args) -> int:
    from .. import inverse_geometry, load_robot

    robot = load_robot(args.robot, backend=args.backend)
    data = robot.create_data()
    q = inverse_geometry(robot, data, args.platform, working_mode=args.working_mode)
    out = kinematics_dict(robot, data, q)
    if args.json:
        _print_json(out)
        return 0
    _print_fields(out, out["units"])
    return 0


# ------------------------------------------------------------------------------ modes
def _setup_modes(p):
    p.add_argument("robot", help="robot name or path")
    p.add_argument("--actuated", nargs="+", type=_coordinate("--actuated"), required=True, metavar="Q",
                   help="actuated coordinates q_a: rad on a revolute actuator, m on a prismatic one")
    p.add_argument("--seeds", type=arg_number("--seeds", 1, 100000, integer=True), default=64, help="number of random seeds of the search")
    p.add_argument("--json", action="store_true", help="print JSON")


@command("modes", "assembly modes (all FGM solutions) for given actuated coordinates")(_setup_modes)
def _modes(args) -> int:
    from .. import analyze, assembly_modes, load_robot

    robot = load_robot(args.robot, backend=args.backend)
    data = robot.create_data()
    sols = assembly_modes(robot, data, args.actuated, n_seeds=args.seeds)
    items = []
    for q in sols:
        rep = analyze(robot, data, q)
        items.append({"q": q, "actuated": robot.actuated(q), "platform": robot.platform_coordinates(q),
                      "assembly_mode": rep.assembly_mode, "delta": rep.delta, "singularity": rep.singularity})
    cu = coordinate_units(robot)
    if args.json:
        _print_json({"actuated": np.asarray(args.actuated), "assembly_modes": items,
                     "units": {"q": configuration_units(robot), "actuated": cu["actuated"], "platform": cu["platform"],
                               "delta": "dimensionless"}})
        return 0
    print(f"{len(items)} assembly mode(s) of {robot.name} at q_a = {_fmt(args.actuated)} {_unit_text(cu['actuated'])}; "
          f"platform in {_unit_text(cu['platform'])}, delta dimensionless:")
    for k, it in enumerate(items, 1):
        print(f"  {k}: platform = {_fmt(it['platform'])}  sign(det J_inv) = {it['assembly_mode']:+d}  delta = {it['delta']:.4f}")
    return 0


# ------------------------------------------------------------------------------ dynamics
def _setup_dynamics(p):
    add_pose_args(p, working_mode=False)
    p.add_argument("--platform-velocity", nargs="+", type=_coordinate("--platform-velocity"), required=True, metavar="XD",
                   help="platform velocity xd (m/s, rad/s; free-flyer: Pinocchio's local twist, linear then angular)")
    p.add_argument("--platform-acceleration", nargs="+", type=_coordinate("--platform-acceleration"), required=True, metavar="XDD",
                   help="platform acceleration xdd (m/s^2, rad/s^2), the planned one for the simplified model")
    add_working_mode_arg(p)
    p.add_argument("--eps", type=arg_number("--eps", 0.0, 1.0, lo_open=True), default=None, help="singularity threshold eps of G (default: the robot's)")
    p.add_argument("--alpha", type=arg_number("--alpha", 1.0, 1e6, lo_open=True), default=None, help="transition factor alpha of G (default: the robot's)")
    p.add_argument("--json", action="store_true", help="print JSON")


def dynamics_dict(robot, data, q, xd, xdd, *, eps=None, alpha=None) -> dict:
    """The dynamic models at the closed q with platform rates (xd, xdd): the ``dynamics`` command's fields.

    The general-model fields ``tau`` (6), ``M`` and ``c`` (17) are None where they are
    undefined: at a Type-2 (``type2``), Type-1 (``type1``), coordinate (``coordinates``) or
    leg (``leg``) singularity (``singularity`` names which, ``hint`` says what to do). At
    Type 1 and at a leg singularity the actuated rates of a platform motion are unbounded
    (qd_a = J_inv xd with B singular), so every field computed from them is None too
    (``actuated_velocity``, ``actuated_acceleration``, ``w_b``, ``w_p``, ``c_q``,
    ``criterion``) and so is ``G`` (J_inv is not usable there); ``M_q`` depends on q only (None at a leg singularity).
    """
    from ..dynamics import general_model, projector_G, simplified_model, state_from_platform, wrenches
    from ..errors import SingularityError
    from ..kinematics import analyze

    kin = analyze(robot, data, q)
    nan_rates = kin.type1 or kin.leg  # the actuated rates of a platform motion are unbounded there
    tau = M = c = G = None
    qd_a = qdd_a = w_b = w_p = c_q = crit = None
    M_q = None
    if not nan_rates:
        v, a = state_from_platform(robot, data, q, xd, xdd)
        w = wrenches(robot, data, q, v, a, kin=kin)
        sm = simplified_model(robot, data, q, v, a[robot.idx_x], kin=kin)
        qd_a, qdd_a = v[robot.idx_a], a[robot.idx_a]
        w_b, w_p, M_q, c_q = w.w_b, w.w_p, sm.M_q, sm.c_q
        crit = float(kin.t_s @ w.w_p)
        if not (kin.type2 or kin.coordinates):
            gm = general_model(robot, data, q, v=v, kin=kin)
            M, c = gm.M, gm.c
            tau = gm.torque(qdd_a)  # = (6) = W^T f, see tests/test_dynamics.py
        try:
            G = projector_G(robot, kin, eps, alpha)
        except SingularityError:
            G = None
    else:
        # M_q at rest (it does not depend on the rates); the platform rates are still checked
        from ..dynamics import _vec

        _vec(xd, robot.n, "platform velocity xd")
        _vec(xdd, robot.n, "platform acceleration xdd")
        if not kin.leg:  # K_d has full column rank: (21)'s passive-joint elimination is defined
            M_q = simplified_model(robot, data, q, np.zeros(robot.model.nv), None, kin=kin).M_q
    return {
        "actuated": robot.actuated(q), "actuated_velocity": qd_a, "actuated_acceleration": qdd_a,
        "tau": tau, "w_b": w_b, "w_p": w_p, "M": M, "c": c, "M_q": M_q, "c_q": c_q, "G": G,
        "criterion": crit, "singularity": kin.singularity, "delta": kin.delta, "beta": kin.beta,
        "hint": kin.hint, "units": dynamics_units(robot, kin.t_s),
    }


def dynamics_units(robot, t_s=None) -> dict:
    """The units of the ``dynamics`` fields: the actuated coordinates and their rates (rad or m), the efforts
    tau, w_b, c, c_q (N m or N per actuator), w_p (N or N m per platform coordinate), M and M_q (effort per
    actuated acceleration, entry by entry), G (effort per effort), the criterion t_s^T w_p (N where t_s has
    translational components only, N m for rotational ones only, "N|N m" when it has both)."""
    cu = coordinate_units(robot)
    rot = np.asarray(robot.platform_is_rotation, dtype=bool)
    crit = "N"
    if t_s is not None:
        on = np.abs(np.asarray(t_s, dtype=float)) > 1e-12
        kinds = set(rot[on].tolist())
        crit = "N m" if kinds == {True} else ("N|N m" if kinds == {True, False} else "N")
    eff = cu["effort"]
    return {"actuated": cu["actuated"], "actuated_velocity": _rate(cu["actuated"], 1),
            "actuated_acceleration": _rate(cu["actuated"], 2), "tau": eff, "w_b": eff, "w_p": cu["platform_effort"],
            "M": _per(eff, _rate(cu["actuated"], 2)), "c": eff, "M_q": _per(eff, _rate(cu["actuated"], 2)), "c_q": eff,
            "G": [["dimensionless" if a == b else f"{a}/{b}" for b in eff] for a in eff], "criterion": crit,
            "delta": "dimensionless", "beta": "dimensionless"}


@command("dynamics", "inverse dynamics (6), w_b, w_p, general (17) and simplified (21) models and G at a platform state")(_setup_dynamics)
def _dynamics(args) -> int:
    from .. import inverse_geometry, load_robot

    robot = load_robot(args.robot, backend=args.backend)
    data = robot.create_data()
    q = inverse_geometry(robot, data, args.platform, working_mode=args.working_mode)
    out = dynamics_dict(robot, data, q, args.platform_velocity, args.platform_acceleration, eps=args.eps, alpha=args.alpha)
    if args.json:
        _print_json(out)
        return 0
    eps = robot.eps if args.eps is None else args.eps
    alpha = robot.alpha if args.alpha is None else args.alpha
    print(f"{robot.name} at platform {_fmt(args.platform)}: singularity {out['singularity']}, delta = {out['delta']:.6g}"
          f" (eps = {eps:g}, alpha = {alpha:g})")
    if out["hint"]:
        print(f"  {out['hint']}")
    if out["actuated_velocity"] is None:
        kind = {"type1": "Type-1", "leg": "leg"}.get(out["singularity"], out["singularity"])
        print(f"  at a {kind} singularity the actuated rates of a platform motion are unbounded: "
              "the rates, wrenches, tau, M, c, c_q, G and the criterion are not reported")
    elif out["tau"] is None:
        print("  the general model (6)/(17) is undefined here: tau, M and c are not reported")
    units = out["units"]
    _print_fields({k: out[k] for k in ("actuated", "actuated_velocity", "actuated_acceleration", "tau", "w_b", "w_p",
                                       "M", "c", "M_q", "c_q", "G")}, units)
    print("criterion t_s^T w_p (9): " + ("undefined" if out["criterion"] is None
                                         else f"{out['criterion']:.6g} {units['criterion']}"))
    return 0
