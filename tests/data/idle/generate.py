#!/usr/bin/env python3
"""Write the idle-motion fixtures of tests/data/idle/ (run from anywhere; rewrites them).

Each robot has idle internal motions that carry inertia, so that locking them changes the
dynamics (tests/test_idle_keep*.py compare ``idle: lock`` and ``idle: keep`` with an
independent computation on the unlocked tree in plain Pinocchio):

- ``weld_inertia_fivebar``: the DexTAR-size five-bar with its cut revolute duplicated
  (``e1`` on leg 1, ``e2`` on leg 2) and the end bodies welded, both end bodies with a
  moment of inertia about the cut axis (the welded pair turns freely: an idle motion with
  z^T M z = (I_1 + I_2) / 2 along the unit direction (e1, e2) = (1, 1) / sqrt 2);
- ``rod_leg``: the same five-bar whose leg 1 distal link is a rod between two ball joints
  written as RX-RY-RZ chains (``a_x, a_y, a_z`` at the elbow, ``c_x, c_y, c_z`` at the tip),
  the tip body welded (6 rows) to leg 2's end body: two idle motions (the rod spin about its
  axis, which lies at 45 deg in the xy plane of the rod frame, and the welded end body
  turning); the rod has a moment of inertia about its axis; the elbow ball's placement is
  turned so that at the reference its x revolute carries the largest part of the spin, a
  part that vanishes when the elbow opens by about 80 deg;
- ``rod_elbow_fivebar``: leg 1's distal link a rod on an RX-RY-RZ ball at the elbow (the rod at
  45 deg in its frame's xy plane) with a point closure at its tip: the spin's parts on ``a_x`` and
  ``a_y`` are the cosine and sine of (elbow angle + 45 deg), so every lock loses its motion
  somewhere in the workspace;
- ``rod_hexa``: a six-DoF leg (6-RUS): six cranks on the base, each driving a rod with a
  ball at the crank (three revolutes) and a point closure at the platform (floating joint);
  six idle rod spins.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
A, L = 0.059, 0.09  # half base width, link length (m)
HEAD = "<!-- Written by tests/data/idle/generate.py: edit it there. -->\n"
ROD_BETA = math.radians(45.0)  # rod direction in the xy plane of its frame (rod_leg)
ELBOW_TURN = 2.145  # rad: rotation of the elbow ball's placement (rod_leg), sets the reference split


def f(x: float) -> str:
    s = f"{x:.12g}"
    return "0" if s == "-0" else s


def v(*xs: float) -> str:
    return " ".join(f(x) for x in xs)


def link(name, mass=None, com=(0, 0, 0), rpy=(0, 0, 0), inertia=(0, 0, 0)):
    out = [f'  <link name="{name}">']
    if mass is not None:
        ixx, iyy, izz = inertia
        out += ["    <inertial>", f'      <origin xyz="{v(*com)}" rpy="{v(*rpy)}"/>', f'      <mass value="{f(mass)}"/>',
                f'      <inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/>', "    </inertial>"]
    out.append("  </link>")
    return "\n".join(out)


def joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), limits=True):
    out = [f'  <joint name="{name}" type="{kind}">', f'    <parent link="{parent}"/><child link="{child}"/>',
           f'    <origin xyz="{v(*xyz)}" rpy="{v(*rpy)}"/>']
    if kind not in ("fixed", "floating"):
        out.append(f'    <axis xyz="{v(*axis)}"/>')
    if kind in ("revolute", "prismatic"):
        out.append('    <limit lower="-6.283" upper="6.283" effort="8" velocity="100"/>' if limits
                   else '    <limit effort="8" velocity="100"/>')
    out.append("  </joint>")
    return "\n".join(out)


def robot(name, parts):
    return HEAD + f'<robot name="{name}">\n' + "\n".join(parts) + "\n</robot>\n"


def proximal(k, sign, izz):
    return [joint(f"q{k}", "revolute", "base", f"proximal_{k}", xyz=(sign * A, 0, 0)),
            link(f"proximal_{k}", mass=0.05, com=(L / 2, 0, 0), inertia=(0, 0, izz))]


def ball(prefix, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), child_inertial=None):
    """Three revolutes x, y, z (a ball joint as CAD exports write it), ending on ``child``."""
    return [joint(f"{prefix}_x", "revolute", parent, f"{prefix}_bx", xyz=xyz, rpy=rpy, axis=(1, 0, 0)),
            link(f"{prefix}_bx"),
            joint(f"{prefix}_y", "revolute", f"{prefix}_bx", f"{prefix}_by", axis=(0, 1, 0)), link(f"{prefix}_by"),
            joint(f"{prefix}_z", "revolute", f"{prefix}_by", child, axis=(0, 0, 1)),
            link(child, **(child_inertial or {}))]


def weld_inertia_fivebar():
    parts = [link("base")]
    for k, sign, izz, end in ((1, -1, 0.0137, dict(mass=0.51, inertia=(1e-4, 1e-4, 2e-3))),
                              (2, 1, 0.0145, dict(mass=0.1, inertia=(1e-4, 1e-4, 1e-3)))):
        parts += proximal(k, sign, izz)
        parts += [joint(f"d{k}", "revolute", f"proximal_{k}", f"distal_{k}", xyz=(L, 0, 0)),
                  link(f"distal_{k}", mass=0.04, com=(L / 2, 0, 0), inertia=(0, 3e-5, 3e-5)),
                  joint(f"e{k}", "revolute", f"distal_{k}", f"end_{k}", xyz=(L, 0, 0)), link(f"end_{k}", **end)]
    return robot("weld_inertia_fivebar", parts)


def rod_leg():
    c, s = math.cos(ROD_BETA), math.sin(ROD_BETA)
    rod = dict(mass=0.08, com=(0.5 * L * c, 0.5 * L * s, 0), rpy=(0, 0, ROD_BETA), inertia=(4e-5, 6e-5, 6e-5))
    parts = [link("base")]
    parts += proximal(1, -1, 0.0137)
    parts += ball("a", "proximal_1", "rod", xyz=(L, 0, 0), rpy=(0, 0, ELBOW_TURN), child_inertial=rod)
    parts += ball("c", "rod", "tip_1", xyz=(L * c, L * s, 0))
    parts += proximal(2, 1, 0.0145)
    parts += [joint("d2", "revolute", "proximal_2", "distal_2", xyz=(L, 0, 0)),
              link("distal_2", mass=0.04, com=(L / 2, 0, 0), inertia=(0, 3e-5, 3e-5)),
              joint("e2", "revolute", "distal_2", "end_2", xyz=(L, 0, 0)),
              link("end_2", mass=0.3, inertia=(1e-4, 1e-4, 5e-4))]
    return robot("rod_leg", parts)


def rod_elbow_fivebar():
    """Leg 1's distal link a rod on an RX-RY-RZ ball at the elbow, its tip on the platform point (3 rows);
    the rod lies at 45 deg in the xy plane of its frame, so the spin's parts on a_x and a_y are the
    cosine and sine of the elbow angle plus 45 deg: each vanishes somewhere in the workspace."""
    c, s = math.cos(ROD_BETA), math.sin(ROD_BETA)
    rod = dict(mass=0.08, com=(0.5 * L * c, 0.5 * L * s, 0), rpy=(0, 0, ROD_BETA), inertia=(0, 6e-5, 6e-5))
    parts = [link("base")]
    parts += proximal(1, -1, 0.0137)
    parts += ball("a", "proximal_1", "rod", xyz=(L, 0, 0), child_inertial=rod)
    parts += [joint("tip_1_joint", "fixed", "rod", "tip_1", xyz=(L * c, L * s, 0)), link("tip_1")]
    parts += proximal(2, 1, 0.0145)
    parts += [joint("d2", "revolute", "proximal_2", "distal_2", xyz=(L, 0, 0)),
              link("distal_2", mass=0.04, com=(L / 2, 0, 0), inertia=(0, 3e-5, 3e-5)),
              joint("tip_2_joint", "fixed", "distal_2", "tip_2", xyz=(L, 0, 0)), link("tip_2")]
    parts += [joint("x", "prismatic", "base", "platform_x", axis=(1, 0, 0)), link("platform_x"),
              joint("y", "prismatic", "platform_x", "platform", axis=(0, 1, 0)), link("platform", mass=0.3)]
    return robot("rod_elbow_fivebar", parts)


HEXA_RB, HEXA_RP, HEXA_C, HEXA_ROD, HEXA_H = 0.2, 0.12, 0.06, 0.26, 0.22  # m


def _hexa_angles():
    """Base and platform attachment angles (rad) of the six legs, in pairs."""
    base = [math.radians(a) for a in (-15, 15, 105, 135, 225, 255)]
    plat = [math.radians(a) for a in (-45, 45, 75, 165, 195, 285)]
    return base, plat


def rod_hexa():
    base, plat = _hexa_angles()
    parts = [link("base")]
    for k in range(6):
        a = base[k]
        # crank joint on the base circle, its axis tangent to the circle, the crank pointing outwards
        parts += [joint(f"m{k + 1}", "revolute", "base", f"crank_{k + 1}", xyz=(HEXA_RB * math.cos(a), HEXA_RB * math.sin(a), 0),
                        rpy=(0, 0, a), axis=(0, 1, 0)),
                  link(f"crank_{k + 1}", mass=0.1, com=(HEXA_C / 2, 0, 0), inertia=(1e-5, 4e-5, 4e-5))]
        rod = dict(mass=0.05, com=(0, 0, HEXA_ROD / 2), inertia=(3e-4, 3e-4, 2e-5))
        parts += ball(f"u{k + 1}", f"crank_{k + 1}", f"rod_{k + 1}", xyz=(HEXA_C, 0, 0), child_inertial=rod)
        parts += [joint(f"tip_{k + 1}_joint", "fixed", f"rod_{k + 1}", f"tip_{k + 1}", xyz=(0, 0, HEXA_ROD)),
                  link(f"tip_{k + 1}")]
    parts += [joint("platform_joint", "floating", "base", "platform"),
              link("platform", mass=1.5, inertia=(6e-3, 6e-3, 1.1e-2))]
    for k in range(6):
        a = plat[k]
        parts += [joint(f"p{k + 1}_joint", "fixed", "platform", f"p{k + 1}",
                        xyz=(HEXA_RP * math.cos(a), HEXA_RP * math.sin(a), 0)), link(f"p{k + 1}")]
    return robot("rod_hexa", parts)


def hexa_yaml():
    closures = "\n".join(f"  - {{name: S{k}, frames: [tip_{k}, p{k}], kind: point}}" for k in range(1, 7))
    return f"""# Six-DoF leg (6-RUS): cranks driving rods with ball joints as three revolutes; six idle rod spins.
urdf: rod_hexa.urdf
actuated: [m1, m2, m3, m4, m5, m6]
platform: {{joints: [platform_joint]}}
closures:
{closures}
reference:
  platform: [0.0, 0.0, {f(HEXA_H)}, 0.0, 0.0, 0.0]
  seed: {{m1: 0.4, m2: 0.4, m3: 0.4, m4: 0.4, m5: 0.4, m6: 0.4}}
  characteristic_length: 0.2
"""


FILES = {
    "weld_inertia_fivebar.urdf": weld_inertia_fivebar(),
    "weld_inertia_fivebar.yaml": """# Five-bar whose cut revolute is duplicated (e1, e2) and welded; both end bodies turn about it with inertia.
urdf: weld_inertia_fivebar.urdf
actuated: [q1, q2]
platform: {frame: end_1, coordinates: [x, y]}
closures:
  - {name: weld, frames: [end_1, end_2], kind: frame, rows: [x, y, rz]}
reference:
  platform: [0.0, 0.15]
  seed: {q1: 1.4, q2: 1.74, d1: -1.8, d2: 1.8, e2: -3.94}
  characteristic_length: 0.09
""",
    "rod_leg.urdf": rod_leg(),
    "rod_leg.yaml": f"""# Five-bar whose leg 1 is a rod between two RX-RY-RZ ball chains, welded to leg 2's end body.
urdf: rod_leg.urdf
actuated: [q1, q2]
platform: {{frame: end_2, coordinates: [x, y]}}
closures:
  - {{name: weld, frames: [tip_1, end_2], kind: frame}}
reference:
  platform: [0.0, 0.15]
  seed: {{q1: 1.4, q2: 1.74, a_z: {f(-1.8 - ROD_BETA - ELBOW_TURN)}, d2: 1.8, e2: -3.94}}
  characteristic_length: 0.09
""",
    "rod_elbow_fivebar.urdf": rod_elbow_fivebar(),
    "rod_elbow_fivebar.yaml": f"""# Five-bar whose leg 1 distal is a rod on an RX-RY-RZ elbow ball: no joint keeps a part of the spin everywhere.
urdf: rod_elbow_fivebar.urdf
actuated: [q1, q2]
platform: {{joints: [x, y]}}
closures:
  - {{name: C1, frames: [tip_1, platform], kind: point}}
  - {{name: C2, frames: [tip_2, platform], kind: point, rows: [x, y]}}
reference:
  platform: [0.0, 0.15]
  seed: {{q1: 1.4, q2: 1.74, a_z: {f(-1.8 - ROD_BETA)}, d2: 1.8}}
  characteristic_length: 0.09
""",
    "rod_hexa.urdf": rod_hexa(),
    "rod_hexa.yaml": hexa_yaml(),
}


def main() -> None:
    for name, text in FILES.items():
        (HERE / name).write_text(text)


if __name__ == "__main__":
    main()
