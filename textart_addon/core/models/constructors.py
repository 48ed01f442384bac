"""Exact NURBS surface constructors: revolution, extrusion, ruled surface, plane, transforms.

Curves here are plain data: a :class:`Curve` holds ``points (n, d)`` (d = 2 or 3), a knot vector,
a degree and optional positive ``weights (n,)``. Every constructor is exact (no fitting): circles
are the standard rational quadratic arcs, compatibility for ruled surfaces uses exact degree
elevation and knot insertion. Surfaces get a ``.name``.

Parameter conventions (useful for text layout, which runs along ``u`` and stacks lines in ``v``):

* ``revolve``: ``u`` goes counter-clockwise around the z axis (seen from +z), ``v`` follows the
  profile. A profile traversed counter-clockwise in the (r, z) half plane (solid on its left, e.g.
  from the bottom of the axis outward, up, and back to the top of the axis) gives outward normals
  ``Su x Sv``.
* ``extrude``: ``u`` along the curve, ``v`` along the vector (domain [0, 1]).
* ``ruled``: ``u`` along the (reparametrised to [0, 1]) curves, ``v`` from curve a to curve b.
* ``plane``: ``u`` along ``edge_u``, ``v`` along ``edge_v``; normal ``edge_u x edge_v``.
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry import bspline
from ..errors import GeometryError
from ..geometry.surface import NurbsSurface

__all__ = ["Curve", "circle_arc", "revolve", "extrude", "ruled", "plane", "transform",
           "translation", "scaling", "rotation", "translate", "scale", "rotate",
           "transform_all", "averaged_knots"]

_SQRT1_2 = math.sqrt(0.5)


class Curve:
    """A (rational) B-spline curve: ``points (n, d)``, ``knots (n + degree + 1,)``, ``weights (n,)``."""

    def __init__(self, points, knots, degree, weights=None):
        P = np.array(points, dtype=float)
        if P.ndim != 2 or P.shape[1] not in (2, 3):
            raise GeometryError(f"curve control points must have shape (n, 2) or (n, 3), got {P.shape}")
        if not np.all(np.isfinite(P)):
            raise GeometryError("curve control points contain NaN or infinite values")
        if not float(degree).is_integer() or degree < 1:
            raise GeometryError(f"curve degree must be a positive integer, got {degree!r}")
        self.degree = int(degree)
        self.knots = bspline.validate_knots(knots, self.degree, len(P), "curve knots")
        if weights is None:
            W = np.ones(len(P))
        else:
            W = np.array(weights, dtype=float).reshape(-1)
            if W.shape != (len(P),):
                raise GeometryError(f"curve weights must have shape ({len(P)},), got {W.shape}")
            if not np.all(np.isfinite(W)) or np.any(W <= 0):
                raise GeometryError("curve weights must all be finite and positive")
        self.points = P
        self.weights = W

    @classmethod
    def from_homogeneous(cls, H, knots, degree):
        H = np.asarray(H, dtype=float)
        return cls(H[:, :-1] / H[:, -1:], knots, degree, H[:, -1])

    @property
    def dim(self):
        return self.points.shape[1]

    @property
    def homogeneous(self):
        """``(n, d + 1)``: ``(x w, ..., w)``."""
        return np.concatenate([self.points * self.weights[:, None], self.weights[:, None]], axis=1)

    @property
    def domain(self):
        return bspline.domain_of(self.knots, self.degree)

    def evaluate(self, t):
        """Points ``T + (d,)`` at parameters ``t`` (any shape ``T``)."""
        H = bspline.curve_eval(self.homogeneous, self.knots, self.degree, t)
        return H[..., :-1] / H[..., -1:]

    __call__ = evaluate

    def to3d(self, plane="xz"):
        """A 3D copy; 2D points ``(a, b)`` are put in the x-z plane as ``(a, 0, b)`` (or x-y)."""
        if self.dim == 3:
            return Curve(self.points, self.knots, self.degree, self.weights)
        P = np.zeros((len(self.points), 3))
        if plane == "xz":
            P[:, 0], P[:, 2] = self.points[:, 0], self.points[:, 1]
        elif plane == "xy":
            P[:, :2] = self.points
        else:
            raise GeometryError(f"plane must be 'xz' or 'xy', got {plane!r}")
        return Curve(P, self.knots, self.degree, self.weights)

    def reparametrised(self, domain=(0.0, 1.0)):
        """The same curve with its knots mapped affinely onto ``domain``."""
        a, b = self.domain
        c, d = map(float, domain)
        K = c + (self.knots - a) * ((d - c) / (b - a))
        K[: self.degree + 1] = c
        K[-self.degree - 1:] = d
        return Curve(self.points, K, self.degree, self.weights)


def _as_curve(curve):
    if isinstance(curve, Curve):
        return curve
    if isinstance(curve, (tuple, list)) and len(curve) in (3, 4):
        return Curve(*curve)
    raise GeometryError("a curve must be a Curve or a tuple (points, knots, degree[, weights])")


def averaged_knots(points, degree, domain=(0.0, 1.0)):
    """Clamped knots from chord lengths of the control polygon (knot averaging).

    Gives a B-spline whose speed roughly follows its control polygon: near arc-length
    parameterisation for evenly shaped polygons (text runs along iso-curves).
    """
    P = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    if np.any(seg <= 0):
        seg = np.maximum(seg, 1e-3 * seg.max())     # repeated points still advance the parameter
    t = np.concatenate([[0.0], np.cumsum(seg)])
    t /= t[-1]
    n = len(P)
    interior = np.array([t[j:j + degree].mean() for j in range(1, n - degree)])
    a, b = map(float, domain)
    return bspline.clamped_knots(n, degree, domain, a + (b - a) * interior)


# ----------------------------------------------------------------- private curve algebra
def _basis_matrix(knots, degree, t):
    """Full collocation matrix ``(len(t), n)`` of the B-spline basis at parameters ``t``."""
    t = np.asarray(t, dtype=float).reshape(-1)
    n = len(knots) - degree - 1
    span = bspline.find_span(knots, degree, t)
    N = bspline.basis_funs(knots, degree, span, t)
    A = np.zeros((len(t), n))
    cols = span[:, None] - degree + np.arange(degree + 1)
    A[np.arange(len(t))[:, None], cols] = N
    return A


def _insert(H, knots, degree, new_knots):
    """Boehm knot insertion of every value in ``new_knots`` (repeats allowed) strictly inside the
    domain, never beyond multiplicity = degree; delegates to :func:`..knots.refine_knots`.

    ``H (n, d)`` homogeneous control points. Returns ``(H', knots')``; the curve is unchanged.
    """
    from ..geometry.knots import refine_knots
    K = np.array(knots, dtype=float)
    p = degree
    a, b = K[p], K[-p - 1]
    new = np.sort(np.asarray(new_knots, dtype=float).reshape(-1))
    for u in np.unique(new):
        if not (a < u < b):
            raise GeometryError(f"cannot insert knot {u} outside the open domain ({a}, {b})")
        s = int(np.sum(K == u)) + int(np.sum(new == u))
        if s > p:
            raise GeometryError(f"knot {u} would get multiplicity {s}, more than the degree {p}")
    return refine_knots(np.array(H, dtype=float), K, p, new)


def _elevate(H, knots, degree, times=1):
    """Exact degree elevation by ``times`` of a B-spline with homogeneous points ``H (n, d)``.

    Each distinct knot's multiplicity grows by ``times`` (the minimal elevated space); the new
    control points solve the collocation system at the new Greville abscissae, which reproduces
    the curve exactly because it lies in the elevated space (Schoenberg-Whitney holds).
    Returns ``(H', knots', degree + times)``.
    """
    if times == 0:
        return np.array(H, dtype=float), np.array(knots, dtype=float), degree
    K = np.asarray(knots, dtype=float)
    vals, mult = np.unique(K, return_counts=True)
    q = degree + times
    K2 = np.repeat(vals, mult + times)
    g = bspline.greville(K2, q)
    A = _basis_matrix(K2, q, g)
    B = _basis_matrix(K, degree, g) @ np.asarray(H, dtype=float)
    return np.linalg.solve(A, B), K2, q


def _merge_knots(K1, K2):
    """Union of two knot vectors with the larger multiplicity of each value."""
    v1, m1 = np.unique(K1, return_counts=True)
    v2, m2 = np.unique(K2, return_counts=True)
    vals = np.union1d(v1, v2)
    m = np.maximum(np.array([m1[v1 == x][0] if np.any(v1 == x) else 0 for x in vals]),
                   np.array([m2[v2 == x][0] if np.any(v2 == x) else 0 for x in vals]))
    return np.repeat(vals, m)


def _missing(K, target):
    """Knots of ``target`` (a superset multiset of ``K``) that ``K`` lacks."""
    out = []
    for x in np.unique(target):
        out += [x] * (int(np.sum(target == x)) - int(np.sum(K == x)))
    return np.array(out)


def _compatible(curves):
    """Same degree, same [0, 1] domain, same knots: returns ``(list of H, knots, degree)``."""
    cs = [_as_curve(c).to3d().reparametrised((0.0, 1.0)) for c in curves]
    p = max(c.degree for c in cs)
    data = [_elevate(c.homogeneous, c.knots, c.degree, p - c.degree) for c in cs]
    K = data[0][1]
    for _, k2, _ in data[1:]:
        K = _merge_knots(K, k2)
    out = []
    for H, k, _ in data:
        miss = _missing(k, K)
        if len(miss):
            H, k = _insert(H, k, p, miss)
        out.append(H)
    return out, K, p


# ---------------------------------------------------------------------- circles
def circle_arc(angle=2.0 * math.pi, start=0.0):
    """Unit circle arc in the x-y plane, counter-clockwise from angle ``start`` by ``angle``.

    Exact rational quadratic: one segment per <= 90 degrees (a full circle is the standard
    9-point circle with weights 1, sqrt(2)/2). Knots are on [0, 1], evenly split by segment.
    Returns ``(points (2k+1, 2), weights (2k+1,), knots)``.
    """
    angle = float(angle)
    if not (0.0 < angle <= 2.0 * math.pi + 1e-12):
        raise GeometryError(f"sweep angle must be in (0, 2*pi], got {angle}")
    narcs = max(1, int(math.ceil(angle / (0.5 * math.pi) - 1e-9)))
    dth = angle / narcs
    w1 = math.cos(0.5 * dth)
    P = np.zeros((2 * narcs + 1, 2))
    W = np.ones(2 * narcs + 1)
    for k in range(narcs + 1):
        th = start + k * dth
        P[2 * k] = (math.cos(th), math.sin(th))
        if k < narcs:
            tm = th + 0.5 * dth
            P[2 * k + 1] = (math.cos(tm) / w1, math.sin(tm) / w1)
            W[2 * k + 1] = w1
    full = abs(angle - 2.0 * math.pi) < 1e-12
    if full:
        P[-1] = P[0]
        if narcs == 4 and start == 0.0:          # exact zeros/ones for the standard circle
            P = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0]],
                         dtype=float)
            W = np.array([1, _SQRT1_2] * 4 + [1])
    inner = np.repeat(np.arange(1, narcs) / narcs, 2)
    knots = np.concatenate([[0, 0, 0], inner, [1, 1, 1]]).astype(float)
    return P, W, knots


# -------------------------------------------------------------------- surfaces
def revolve(profile, angle=2.0 * math.pi, start=0.0, name=None):
    """Surface of revolution of a profile curve in the x-z plane about the z axis.

    ``profile``: a :class:`Curve` with 2D points ``(r, z)`` or 3D points ``(x, 0, z)``, all with
    ``x >= 0`` (so the surface does not pass through itself). ``u`` sweeps counter-clockwise
    (seen from +z) from angle ``start`` by ``angle`` over [0, 1]; ``v`` is the profile's
    parameter. Control net ``(2k+1, n)``, degree ``(2, profile.degree)``, weights products of the
    arc's and the profile's weights: exact.
    """
    c = _as_curve(profile)
    if c.dim == 3:
        if np.any(np.abs(c.points[:, 1]) > 1e-12 * max(1.0, np.abs(c.points).max())):
            raise GeometryError("a revolution profile must lie in the x-z plane (y = 0)")
        r, z = c.points[:, 0], c.points[:, 2]
    else:
        r, z = c.points[:, 0], c.points[:, 1]
    if np.any(r < 0):
        raise GeometryError("a revolution profile must have all control points at x >= 0")
    C, Wc, ku = circle_arc(angle, start)
    P = np.empty((len(C), len(r), 3))
    P[..., 0] = C[:, None, 0] * r[None, :]
    P[..., 1] = C[:, None, 1] * r[None, :]
    P[..., 2] = z[None, :]
    W = Wc[:, None] * c.weights[None, :]
    return NurbsSurface(P, ku, c.knots, 2, c.degree, W, name=name)


def extrude(curve, vector, name=None):
    """Extrusion ``S(u, v) = C(u) + v * vector``, ``v`` in [0, 1]; 2D curves lie in the x-y plane."""
    c = _as_curve(curve).to3d("xy")
    d = np.asarray(vector, dtype=float).reshape(3)
    if not np.linalg.norm(d) > 0:
        raise GeometryError("the extrusion vector must be non-zero")
    P = np.stack([c.points, c.points + d], axis=1)
    W = np.stack([c.weights, c.weights], axis=1)
    return NurbsSurface(P, c.knots, [0, 0, 1, 1], c.degree, 1, W, name=name)


def ruled(curve_a, curve_b, name=None):
    """Ruled surface ``S(u, v) = (1 - v) A(u) + v B(u)`` between two curves (2D curves: x-z plane).

    The curves are made compatible exactly: both reparametrised to [0, 1], the lower degree
    elevated, knot vectors merged by knot insertion. For rational curves the blend is done on the
    homogeneous points (the standard NURBS ruled surface).
    """
    (Ha, Hb), K, p = _compatible([curve_a, curve_b])
    H = np.stack([Ha, Hb], axis=1)                      # (n, 2, 4)
    w = H[..., 3]
    return NurbsSurface(H[..., :3] / w[..., None], K, [0, 0, 1, 1], p, 1, w, name=name)


def plane(origin=(0, 0, 0), edge_u=(1, 0, 0), edge_v=(0, 1, 0), degree=1, name=None):
    """Flat parallelogram patch ``origin + u * edge_u + v * edge_v``, (u, v) in [0, 1]^2.

    ``degree`` 1 (bilinear, 2x2 net) up to 3 (bicubic, 4x4 evenly spaced net: still linear in u
    and v, i.e. uniform parameterisation).
    """
    if degree not in (1, 2, 3):
        raise GeometryError(f"plane degree must be 1, 2 or 3, got {degree!r}")
    o = np.asarray(origin, dtype=float).reshape(3)
    eu = np.asarray(edge_u, dtype=float).reshape(3)
    ev = np.asarray(edge_v, dtype=float).reshape(3)
    if not np.linalg.norm(np.cross(eu, ev)) > 0:
        raise GeometryError("plane edges must be non-zero and not parallel")
    s = np.linspace(0.0, 1.0, degree + 1)
    P = o + s[:, None, None] * eu + s[None, :, None] * ev
    k = [0.0] * (degree + 1) + [1.0] * (degree + 1)
    return NurbsSurface(P, k, k, degree, degree, None, name=name)


# -------------------------------------------------------------------- transforms
def translation(d):
    """4x4 matrix translating by ``d (3,)``."""
    M = np.eye(4)
    M[:3, 3] = np.asarray(d, dtype=float).reshape(3)
    return M


def scaling(s, center=(0, 0, 0)):
    """4x4 matrix scaling by ``s`` (scalar or (3,)) about ``center``."""
    M = np.diag(np.concatenate([np.broadcast_to(np.asarray(s, dtype=float), (3,)), [1.0]]))
    c = np.asarray(center, dtype=float).reshape(3)
    return translation(c) @ M @ translation(-c)


def rotation(axis, angle, center=(0, 0, 0)):
    """4x4 matrix rotating by ``angle`` radians (right-hand rule) about ``axis`` through ``center``."""
    a = np.asarray(axis, dtype=float).reshape(3)
    n = np.linalg.norm(a)
    if not n > 0:
        raise GeometryError("rotation axis must be non-zero")
    x, y, z = a / n
    c, s = math.cos(angle), math.sin(angle)
    C = 1 - c
    R = np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                  [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                  [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])
    M = np.eye(4)
    M[:3, :3] = R
    cc = np.asarray(center, dtype=float).reshape(3)
    return translation(cc) @ M @ translation(-cc)


def transform(surface, matrix, name=None, keep_orientation=True):
    """A new surface: ``matrix (4, 4)`` applied to the homogeneous control net (exact).

    With ``keep_orientation`` a mirroring matrix (negative determinant of its 3x3 part) also
    reverses ``u``, so that normals ``Su x Sv`` keep pointing outward.
    """
    M = np.asarray(matrix, dtype=float)
    out = surface.transformed(M)
    if keep_orientation and M.shape == (4, 4) and np.linalg.det(M[:3, :3]) < 0:
        out = _reverse_u(out)
    out.name = surface.name if name is None else name
    return out


def _reverse_u(s):
    a, b = s.domain[0]
    K = (a + b) - s.knots_u[::-1]
    return NurbsSurface(s.points[::-1], K, s.knots_v, s.degree_u, s.degree_v,
                        s.weights[::-1] if s.is_rational else None, name=s.name)


def translate(surface, d, name=None):
    return transform(surface, translation(d), name)


def scale(surface, s, center=(0, 0, 0), name=None):
    return transform(surface, scaling(s, center), name)


def rotate(surface, axis, angle, center=(0, 0, 0), name=None):
    return transform(surface, rotation(axis, angle, center), name)


def transform_all(surfaces, matrix, prefix=None):
    """Transform a list of surfaces; with ``prefix`` their names become ``prefix + name``."""
    out = []
    for s in surfaces:
        t = transform(s, matrix)
        if prefix is not None:
            t.name = prefix + (s.name or "")
        out.append(t)
    return out
