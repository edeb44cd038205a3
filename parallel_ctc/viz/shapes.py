"""Geometry of the drawn objects: placements, the ribbon mesh of a planar curve, joint axes, fallback visuals."""

from __future__ import annotations

import math

import coal  # Pinocchio's collision library (a dependency of pin)
import numpy as np
import pinocchio as pin


def _rot_y_to(d: np.ndarray) -> np.ndarray:
    """A rotation matrix taking the local +y axis (meshcat cylinders' axis) to unit vector d."""
    y = np.array([0.0, 1.0, 0.0])
    d = d / np.linalg.norm(d)
    c = float(y @ d)
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(y, d)
    axis /= np.linalg.norm(axis)
    return pin.AngleAxis(math.acos(c), axis).matrix()


def _homog(R=None, p=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def _ribbon(points: np.ndarray, width: float, normal=(0.0, 0.0, 1.0)):
    """Flat ribbon mesh (TriangularMeshGeometry) of ``width`` along a polyline (k, 3)."""
    import meshcat.geometry as mg  # the optional viz extra

    P = np.asarray(points, dtype=float)
    nrm = np.asarray(normal, dtype=float)
    tang = np.gradient(P, axis=0) if len(P) > 1 else np.array([[1.0, 0, 0]])
    side = np.cross(nrm, tang)
    ln = np.linalg.norm(side, axis=1, keepdims=True)
    ln[ln < 1e-15] = 1.0
    side = side / ln * (width / 2)
    verts = np.vstack([P - side, P + side])
    k = len(P)
    faces = []
    for i in range(k - 1):
        faces.append([i, i + 1, k + i + 1])
        faces.append([i, k + i + 1, k + i])
        faces.append([i, k + i + 1, i + 1])  # both orientations: visible from either side
        faces.append([i, k + i, k + i + 1])
    return mg.TriangularMeshGeometry(verts, np.array(faces, dtype=np.uint32))


def _joint_axis(jm) -> np.ndarray:
    s = jm.shortname()
    for key, ax in (("RX", (1, 0, 0)), ("RY", (0, 1, 0)), ("RZ", (0, 0, 1)), ("PX", (1, 0, 0)), ("PY", (0, 1, 0)), ("PZ", (0, 0, 1))):
        if s.endswith(key):
            return np.array(ax, dtype=float)
    if "Unaligned" in s or "RevoluteUnaligned" in s or "PrismaticUnaligned" in s:
        return np.asarray(jm.extract().axis, dtype=float)  # the generic JointModel has no .axis
    return np.array([0.0, 0.0, 1.0])


def _fallback_visuals(robot):
    """Simple shapes when a URDF has no visuals: a sphere at every joint."""
    gm = pin.GeometryModel()
    r = 0.05 * robot.characteristic_length
    for jid in range(1, robot.model.njoints):
        g = pin.GeometryObject(f"joint_{robot.model.names[jid]}", jid, pin.SE3.Identity(), coal.Sphere(r))
        g.meshColor = np.array([0.10, 0.45, 0.85, 1.0])
        gm.addGeometryObject(g)
    return gm
