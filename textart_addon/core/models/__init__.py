"""Built-in models: ``load(name) -> list[NurbsSurface]``, ``names()``.

All models stand on z = 0 with z up. Every call builds fresh surfaces (callers may mutate them).
Parameter directions (text is laid along ``u``, lines stacked along ``v``):

=========  =======  ===================================================================
model      patches  u / v
=========  =======  ===================================================================
teapot     32       body, rim, lid, bottom: u counter-clockwise around z, v up the
                    profile (rim: over the lip, outside to inside; bottom: rim to centre);
                    handle, spout: u around the tube, v along it
sphere     1        u around z (counter-clockwise), v south pole -> north pole
torus      1        u around z, v around the tube (inner equator, bottom, outer, top)
pawn       1        u around z, v up the profile (bottom centre -> top of the head)
glass      1        u around z, v along the profile: foot, stem, outer bowl, lip, inner bowl
cones      1 + n    ground: u along x, v along y; cones: u around, v base -> apex
table      2+4+4    revolution surfaces: u around their own axis, v along the profile
sphere_plane 2      a unit sphere (as 'sphere') resting 0.5 above a 8 x 8 square plane at
                    z = 0 (plane: u along x, v along y) -- the cast-shadow test scene
=========  =======  ===================================================================
"""
from __future__ import annotations

import math
import os

import numpy as np

from ..errors import GeometryError, InputError
from ..geometry.surface import NurbsSurface
from . import constructors as C
from .constructors import Curve

__all__ = ["load", "names", "teapot_patches"]

_HERE = os.path.dirname(os.path.abspath(__file__))
_BEZIER3 = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])

# Teapot patch groups in file order (Newell's layout): rim, body, handle, spout, lid, bottom.
_TEAPOT_GROUPS = (["rim"] * 4 + ["body"] * 8 + ["handle"] * 4 + ["spout"] * 4
                  + ["lid"] * 8 + ["bottom"] * 4)
_teapot_cache = None


# --------------------------------------------------------------------------- teapot
def _read_teapot(path=None):
    """Parse teapot.txt -> (indices (32, 16) zero-based, points (306, 3))."""
    path = path or os.path.join(_HERE, "teapot.txt")
    try:
        with open(path, encoding="utf-8") as fh:
            lines = [ln.strip() for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
        npatch = int(lines[0])
        idx = np.array([[int(x) for x in ln.split(",")] for ln in lines[1:1 + npatch]]) - 1
        npt = int(lines[1 + npatch])
        pts = np.array([[float(x) for x in ln.split(",")]
                        for ln in lines[2 + npatch:2 + npatch + npt]])
    except (OSError, ValueError, IndexError) as exc:
        raise GeometryError(f"cannot read the teapot data file {path}: {exc}") from None
    if idx.shape != (npatch, 16) or pts.shape != (npt, 3) or idx.min() < 0 or idx.max() >= npt:
        raise GeometryError(f"the teapot data file {path} is malformed")
    return idx, pts


def teapot_patches():
    """The 32 teapot patches as control nets ``(32, 4, 4, 3)`` indexed ``[patch, u, v]``.

    The file stores each patch row-major: a row runs clockwise around the teapot (seen from +z)
    and successive rows run down the body. We take ``u`` = column reversed (counter-clockwise)
    and ``v`` = row reversed (upward), i.e. ``net[i, j] = grid[3 - j, 3 - i]``: then
    ``Su x Sv`` points out of the material on every patch, and text laid along ``u`` with ``v``
    up reads upright from outside.
    """
    global _teapot_cache
    if _teapot_cache is None:
        idx, pts = _read_teapot()
        grids = pts[idx].reshape(-1, 4, 4, 3)                    # [patch, row, col]
        _teapot_cache = grids[:, ::-1, ::-1].transpose(0, 2, 1, 3).copy()
    return _teapot_cache.copy()


def _teapot():
    nets = teapot_patches()
    count = {}
    out = []
    for net, group in zip(nets, _TEAPOT_GROUPS):
        k = count.get(group, 0)
        count[group] = k + 1
        out.append(NurbsSurface(net, _BEZIER3.copy(), _BEZIER3.copy(), 3, 3,   # own knots each
                                name=f"teapot.{group}.{k}"))
    return out


# --------------------------------------------------------------------------- simple solids
def sphere_profile(radius=1.0):
    """Exact rational semicircle ``(r, z)`` from the south pole to the north pole (degree 2)."""
    R = float(radius)
    s = math.sqrt(0.5)
    P = np.array([[0, -R], [R, -R], [R, 0], [R, R], [0, R]], dtype=float)
    return Curve(P, [0, 0, 0, 0.5, 0.5, 1, 1, 1], 2, [1, s, 1, s, 1])


def _sphere(radius=1.0, center=(0.0, 0.0, 0.0), name="sphere"):
    s = C.revolve(sphere_profile(radius), name=name)
    if any(center):
        s = C.translate(s, center)
    return [s]


def torus_profile(major=1.0, minor=0.35):
    """Exact rational circle ``(r, z)`` of radius ``minor`` centred at ``(major, 0)``.

    Counter-clockwise from the inner equator (bottom, outer equator, top): outward normals.
    """
    P, W, K = C.circle_arc(2 * math.pi, start=math.pi)
    P = np.array([major, 0.0]) + minor * P
    return Curve(P, K, 2, W)


def _torus(major=1.0, minor=0.35):
    s = C.revolve(torus_profile(major, minor), name="torus")
    return [C.translate(s, (0, 0, minor))]


def _cubic(points, name=None):
    P = np.asarray(points, dtype=float)
    return Curve(P, C.averaged_knots(P, 3), 3)


# --------------------------------------------------------------------------- pawn
# Chess pawn profile (r, z), height 2: base disc, bead, flared body, collar, neck, ball head.
_PAWN = [
    (0.00, 0.00), (0.34, 0.00), (0.66, 0.00), (0.72, 0.01), (0.72, 0.10), (0.69, 0.15),
    (0.60, 0.17), (0.59, 0.22), (0.62, 0.27), (0.56, 0.33), (0.44, 0.37), (0.33, 0.46),
    (0.26, 0.66), (0.22, 0.94), (0.21, 1.10), (0.30, 1.13), (0.41, 1.16), (0.41, 1.22),
    (0.30, 1.25), (0.18, 1.28), (0.16, 1.34), (0.26, 1.39), (0.36, 1.52), (0.36, 1.74),
    (0.28, 1.93), (0.14, 2.00), (0.00, 2.00),
]


def pawn_profile():
    """Cubic B-spline profile ``(r, z)`` of the pawn, bottom centre to top of the head."""
    return _cubic(_PAWN)


def _pawn():
    return [C.revolve(pawn_profile(), name="pawn")]


# --------------------------------------------------------------------------- wine glass
# One closed profile (r, z), height 2: foot, stem, outer bowl, rounded lip, inner bowl.
_GLASS = [
    (0.00, 0.000), (0.30, 0.000), (0.58, 0.000), (0.62, 0.010), (0.61, 0.035), (0.45, 0.050),
    (0.20, 0.080), (0.08, 0.130), (0.06, 0.230), (0.055, 0.50), (0.06, 0.76), (0.09, 0.88),
    (0.22, 0.94), (0.38, 1.03), (0.51, 1.22), (0.55, 1.50), (0.52, 1.80), (0.495, 1.97),
    (0.49, 2.005), (0.45, 2.005), (0.44, 1.97), (0.46, 1.80), (0.49, 1.50), (0.45, 1.24),
    (0.33, 1.09), (0.18, 1.02), (0.00, 1.01),
]


def glass_profile():
    """Cubic B-spline profile ``(r, z)`` of the wine glass (wall ≈ 0.035–0.05, lip at z = 2).

    The wall is kept thicker than the depth test's default offset (0.01 × model size ≈ 0.02)
    so the inner bowl does not show through the outer one."""
    return _cubic(_GLASS)


def _glass(scale=1.0, at=(0.0, 0.0, 0.0), name="glass"):
    s = C.revolve(glass_profile(), name=name)
    if scale != 1.0 or any(at):
        s = C.transform(s, C.translation(at) @ C.scaling(scale))
    return [s]


# --------------------------------------------------------------------------- forest of cones
# (x, y, base radius, height): bases do not overlap, all inside the 10 x 10 ground.
_CONES = [
    (-2.6, -1.8, 0.80, 3.0), (-0.4, -2.6, 0.60, 2.2), (1.9, -1.5, 0.90, 3.6),
    (-3.0, 1.2, 0.55, 1.8), (-0.9, 0.4, 0.75, 2.8), (1.2, 1.0, 0.50, 1.5),
    (3.1, 0.9, 0.70, 2.5), (-1.6, 2.9, 0.65, 2.4), (1.0, 3.1, 0.85, 3.3),
]


def _cones():
    ground = C.plane((-5.0, -5.0, 0.0), (10.0, 0, 0), (0, 10.0, 0), degree=1, name="cones.ground")
    out = [ground]
    for k, (x, y, r, h) in enumerate(_CONES):
        prof = Curve([(r, 0.0), (0.0, h)], [0, 0, 1, 1], 1)
        out.append(C.translate(C.revolve(prof), (x, y, 0.0), name=f"cones.cone.{k}"))
    return out


# --------------------------------------------------------------------------- dinner table
# Metres. Round top (radius 0.6, top face at z = 0.75), pedestal, 4 plates, 4 wine glasses.
_TABLE_TOP = [
    (0.00, 0.715), (0.30, 0.715), (0.56, 0.715), (0.595, 0.718), (0.602, 0.732), (0.595, 0.747),
    (0.56, 0.750), (0.30, 0.750), (0.00, 0.750),
]
_PEDESTAL = [
    (0.00, 0.000), (0.16, 0.000), (0.30, 0.000), (0.32, 0.012), (0.30, 0.035), (0.16, 0.060),
    (0.07, 0.110), (0.05, 0.200), (0.045, 0.45), (0.05, 0.62), (0.08, 0.690), (0.16, 0.705),
    (0.20, 0.715),
]
_PLATE = [
    (0.000, 0.004), (0.040, 0.004), (0.052, 0.000), (0.060, 0.000), (0.068, 0.000),
    (0.095, 0.010), (0.118, 0.019), (0.126, 0.024), (0.124, 0.028), (0.114, 0.026),
    (0.090, 0.017), (0.070, 0.010), (0.040, 0.009), (0.000, 0.009),
]
TABLE_HEIGHT = 0.75


def _table():
    out = [C.revolve(_cubic(_TABLE_TOP), name="table.top"),
           C.revolve(_cubic(_PEDESTAL), name="table.pedestal")]
    plate = _cubic(_PLATE)
    ring = 0.38
    for k in range(4):
        a = 0.5 * math.pi * k + math.pi / 4
        at = (ring * math.cos(a), ring * math.sin(a), TABLE_HEIGHT)
        out.append(C.translate(C.revolve(plate), at, name=f"table.plate.{k}"))
    for k in range(4):
        a = 0.5 * math.pi * k + math.pi / 4 - 0.5
        at = (0.43 * math.cos(a), 0.43 * math.sin(a), TABLE_HEIGHT)
        out += _glass(0.09, at, name=f"table.glass.{k}")
    return out


def _suzanne():
    """Blender's monkey, subdivided (level 2), with its UV map: a triangle mesh (5 UV islands,
    15,744 triangles), generated once by scripts/make_suzanne.py with the bpy module."""
    import os
    from ..geometry.mesh import TriMesh
    d = np.load(os.path.join(os.path.dirname(__file__), "suzanne.npz"))
    return TriMesh(d["positions"], d["triangles"], d["uvs"], d["normals"], name="Suzanne").surfaces()


def _uvsphere():
    """A UV-sphere triangle mesh (64 x 32, smooth normals, Blender's UVMap layout)."""
    from ..geometry.mesh import uv_sphere_mesh
    return uv_sphere_mesh(64, 32, name="UVSphere").surfaces()


def _sphere_plane():
    ground = C.plane((-4.0, -4.0, 0.0), (8.0, 0.0, 0.0), (0.0, 8.0, 0.0), degree=3, name="sphere_plane.ground")
    return [ground] + _sphere(1.0, (0.0, 0.0, 1.5), name="sphere_plane.ball")


_MODELS = {
    "suzanne": _suzanne,
    "uvsphere": _uvsphere,
    "teapot": _teapot,
    "sphere": _sphere,
    "torus": _torus,
    "pawn": _pawn,
    "glass": _glass,
    "cones": _cones,
    "table": _table,
    "sphere_plane": _sphere_plane,
}


def names():
    """Names accepted by :func:`load`, sorted."""
    return sorted(_MODELS)


def load(name):
    """Build the built-in model ``name`` -> ``list[NurbsSurface]`` (fresh objects every call)."""
    key = str(name).strip().lower() if name is not None else ""
    if key not in _MODELS:
        raise InputError(f"unknown model {name!r}; valid names are: {', '.join(names())}")
    return _MODELS[key]()
