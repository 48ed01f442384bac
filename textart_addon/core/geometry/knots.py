"""Knot insertion (Boehm) and Bézier extraction of B-spline curves and NURBS surfaces.

Conventions
-----------
* Control points carry any trailing shape: a curve is ``(n, ...)`` (e.g. ``(n, 4)`` homogeneous
  ``(x w, y w, z w, w)`` for a rational curve; insertion is linear, so rational curves are handled
  by passing homogeneous points). A surface net is ``(nu, nv, dim)``.
* Knot vectors have ``n + degree + 1`` entries; the valid domain is ``[knots[p], knots[n]]``
  (clamped, unclamped/floating and wrapped periodic vectors alike). Extraction returns only the
  Bézier pieces over that domain.
"""
from __future__ import annotations

import weakref

import numpy as np

from ..errors import GeometryError
from ..records import record
from .bspline import check_degree

__all__ = ["insert_knot", "refine_knots", "insert_knot_surface", "bezier_segments",
           "bezier_patches", "PatchGrid", "patch_grid"]


def _check(ctrl, knots, degree, what="curve"):
    P = np.asarray(ctrl, dtype=float)
    U = np.asarray(knots, dtype=float)
    p = check_degree(degree)
    if P.ndim < 1:
        raise GeometryError(f"{what} control points must be an array (n, ...), got a scalar")
    n = P.shape[0]
    if n < p + 1:
        raise GeometryError(f"a degree-{p} {what} needs at least {p + 1} control points, got {n}")
    if U.ndim != 1 or U.size != n + p + 1:
        raise GeometryError(f"a degree-{p} {what} with {n} control points needs {n + p + 1} knots, "
                            f"got {U.size}")
    if np.any(np.diff(U) < 0):
        raise GeometryError(f"the knot vector of the {what} must be non-decreasing")
    if not U[p] < U[n]:
        raise GeometryError(f"the knot vector of the {what} has an empty domain "
                            f"[knots[{p}], knots[{n}]] = [{U[p]}, {U[n]}]")
    return P, U, p


def insert_knot(ctrl, knots, degree, t, r=1):
    """Insert knot ``t`` ``r`` times into a B-spline curve (Boehm's algorithm).

    ctrl ``(n, ...)``, knots ``(n+p+1,)``. Returns ``(ctrl (n+r, ...), knots (n+p+1+r,))``;
    the curve is unchanged. ``t`` must lie in the domain ``[knots[p], knots[n]]`` and the final
    multiplicity may not exceed the degree.
    """
    P, U, p = _check(ctrl, knots, degree)
    r = int(r)
    if r < 0:
        raise GeometryError(f"knot insertion count must be >= 0, got {r}")
    n = P.shape[0]
    t = float(t)
    if not (U[p] <= t <= U[n]):
        raise GeometryError(f"knot {t} lies outside the curve's domain [{U[p]}, {U[n]}]")
    if r == 0:
        return P.copy(), U.copy()
    s = int(np.count_nonzero(U == t))
    if s + r > p:
        raise GeometryError(f"inserting knot {t} {r} times would give multiplicity {s + r}, "
                            f"more than the degree {p}")
    k = int(np.searchsorted(U, t, side="right")) - 1     # last index with U[k] <= t
    if k >= n + p:                                       # cannot happen once s + r <= p
        k = n + p - 1
    Q = np.empty((n + r,) + P.shape[1:])
    Q[:k - p + 1] = P[:k - p + 1]
    Q[k - s + r:] = P[k - s:]
    R = P[k - p:k - s + 1].copy()
    L = k - p
    for j in range(1, r + 1):
        L = k - p + j
        for i in range(p - j - s + 1):
            alpha = (t - U[L + i]) / (U[i + k + 1] - U[L + i])
            R[i] = alpha * R[i + 1] + (1.0 - alpha) * R[i]
        Q[L] = R[0]
        Q[k + r - j - s] = R[p - j - s]
    for i in range(L + 1, k - s):
        Q[i] = R[i - L]
    Unew = np.concatenate([U[:k + 1], np.full(r, t), U[k + 1:]])
    return Q, Unew


def refine_knots(ctrl, knots, degree, new_knots):
    """Insert every value of ``new_knots`` (repeats allowed) into a curve: ``(ctrl, knots)``."""
    P, U, p = _check(ctrl, knots, degree)
    vals, counts = np.unique(np.asarray(new_knots, dtype=float), return_counts=True)
    for v, c in zip(vals, counts):
        P, U = insert_knot(P, U, p, v, int(c))
    return P, U


def insert_knot_surface(ctrl, knots_u, knots_v, degree_u, degree_v, t, direction="u", r=1):
    """Insert knot ``t`` ``r`` times in ``direction`` ('u' or 'v') into a surface net.

    ctrl ``(nu, nv, dim)`` (homogeneous for rational surfaces). Returns
    ``(ctrl, knots_u, knots_v)``; the surface is unchanged.
    """
    P = np.asarray(ctrl, dtype=float)
    if P.ndim != 3:
        raise GeometryError(f"surface control net must have shape (nu, nv, dim), got {P.shape}")
    if direction == "u":
        Q, U = insert_knot(P, knots_u, degree_u, t, r)
        return Q, U, np.asarray(knots_v, dtype=float).copy()
    if direction == "v":
        Q, V = insert_knot(P.transpose(1, 0, 2), knots_v, degree_v, t, r)
        return Q.transpose(1, 0, 2).copy(), np.asarray(knots_u, dtype=float).copy(), V
    raise GeometryError(f"knot insertion direction must be 'u' or 'v', got {direction!r}")


def _bezier_refine(P, U, p):
    """Raise every distinct knot value in the domain to multiplicity >= p.
    Returns (ctrl, knots, span_starts (S,), breaks (S+1,))."""
    n = P.shape[0]
    a, b = U[p], U[n]
    vals = np.unique(U[(U >= a) & (U <= b)])
    for v in vals:
        s = int(np.count_nonzero(U == v))
        if s < p:
            P, U = insert_knot(P, U, p, v, p - s)
    n = P.shape[0]
    i = np.arange(p, n)
    spans = i[(U[i] < U[i + 1]) & (U[i] >= a) & (U[i + 1] <= b)]
    breaks = np.concatenate([U[spans], U[spans[-1] + 1:spans[-1] + 2]])
    return P, U, spans, breaks


def bezier_segments(ctrl, knots, degree):
    """All Bézier segments of a B-spline curve over its domain.

    ctrl ``(n, ...)`` (homogeneous for rational curves). Returns ``(segments (S, p+1, ...),
    intervals (S, 2))``: segment ``j`` reparametrised to [0, 1] equals the curve over
    ``intervals[j]``.
    """
    P, U, p = _check(ctrl, knots, degree)
    P, U, spans, breaks = _bezier_refine(P, U, p)
    idx = spans[:, None] - p + np.arange(p + 1)
    return P[idx], np.stack([breaks[:-1], breaks[1:]], axis=1)


@record
class PatchGrid:
    """The Bézier patches of a NURBS surface.

    patches ``(P, p+1, q+1, 4)`` homogeneous control nets, P = Su·Sv, patch ``iu·Sv + iv``
    covers ``boxes[k] = [[u0, u1], [v0, v1]]`` ``(P, 2, 2)``; ``breaks_u (Su+1,)``,
    ``breaks_v (Sv+1,)`` are the distinct knot values of the domain.
    """
    patches: np.ndarray
    boxes: np.ndarray
    breaks_u: np.ndarray
    breaks_v: np.ndarray
    degree_u: int
    degree_v: int
    is_rational: bool

    @property
    def shape(self):
        return (self.breaks_u.size - 1, self.breaks_v.size - 1)

    def locate(self, u, v):
        """Patch indices ``(...)`` (int) of parameters u, v; points outside the domain go to
        the nearest edge patch; a parameter exactly on an interior knot goes to the patch above."""
        su, sv = self.shape
        iu = np.clip(np.searchsorted(self.breaks_u, u, side="right") - 1, 0, su - 1)
        iv = np.clip(np.searchsorted(self.breaks_v, v, side="right") - 1, 0, sv - 1)
        return iu * sv + iv


def bezier_patches(surface):
    """Bézier patches of a :class:`NurbsSurface`: ``(patches (P, p+1, q+1, 4), boxes (P, 2, 2))``."""
    g = patch_grid(surface)
    return g.patches, g.boxes


def _extract(surface):
    H = np.asarray(surface.homogeneous, dtype=float)
    p, q = int(surface.degree_u), int(surface.degree_v)
    Pu, U, spans_u, bu = _bezier_refine(H, np.asarray(surface.knots_u, float), p)
    Pv, V, spans_v, bv = _bezier_refine(Pu.transpose(1, 0, 2), np.asarray(surface.knots_v, float), q)
    net = Pv.transpose(1, 0, 2)                                  # (nu', nv', 4)
    iu = spans_u[:, None] - p + np.arange(p + 1)                 # (Su, p+1)
    iv = spans_v[:, None] - q + np.arange(q + 1)                 # (Sv, q+1)
    patches = net[iu[:, None, :, None], iv[None, :, None, :]]    # (Su, Sv, p+1, q+1, 4)
    Su, Sv = iu.shape[0], iv.shape[0]
    patches = patches.reshape(Su * Sv, p + 1, q + 1, H.shape[-1])
    boxes = np.empty((Su, Sv, 2, 2))
    boxes[:, :, 0, 0] = bu[:-1, None]
    boxes[:, :, 0, 1] = bu[1:, None]
    boxes[:, :, 1, 0] = bv[None, :-1]
    boxes[:, :, 1, 1] = bv[None, 1:]
    return PatchGrid(patches, boxes.reshape(-1, 2, 2), bu, bv, p, q,
                     bool(getattr(surface, "is_rational", True)))


_CACHE = weakref.WeakKeyDictionary()


def _fingerprint(surface):
    parts = [np.ascontiguousarray(surface.points, float).tobytes(),
             np.ascontiguousarray(surface.weights, float).tobytes(),
             np.ascontiguousarray(surface.knots_u, float).tobytes(),
             np.ascontiguousarray(surface.knots_v, float).tobytes(),
             bytes([int(surface.degree_u), int(surface.degree_v)])]
    return hash(b"|".join(parts))


def patch_grid(surface):
    """:class:`PatchGrid` of a surface, computed once and cached (the cache entry is dropped when
    the surface's arrays change or the surface is garbage-collected)."""
    fp = _fingerprint(surface)
    try:
        hit = _CACHE.get(surface)
    except TypeError:
        hit = None
    if hit is not None and hit[0] == fp:
        return hit[1]
    g = _extract(surface)
    try:
        _CACHE[surface] = (fp, g)
    except TypeError:
        pass
    return g
