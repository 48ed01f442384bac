"""Exact composition of Bézier curves in a surface's parameter domain with the surface
(paper Sect. 4.1.2, Eq. 4.3-4.5), batched by patch, and output approximation.

Pipeline
--------
1. The surface is cut into Bézier patches once (:func:`textart_addon.core.geometry.knots.patch_grid`).
2. Each degree-k curve ``C(t) = (u(t), v(t))`` (k = 1, 2, 3) is split at every interior knot line
   it crosses: the roots of ``u(t) = u_k`` and ``v(t) = v_l`` (:func:`bezier.roots`).
3. Each piece is mapped affinely into its patch's local ``[0, 1]^2`` (control points only) and
   composed exactly with the patch's homogeneous control net: ``S∘C`` is a polynomial of degree
   ``d = (m + n) k`` in homogeneous coordinates, i.e. a rational Bézier of degree d (polynomial
   when the surface is). :func:`compose_batch` does this for thousands of pieces in one array
   operation by evaluate-and-invert: ``S(C(t_j))`` at ``d + 1`` Chebyshev-Lobatto nodes (the
   patch in power form: a matmul and Horner) times the precomputed inverse of the Bernstein
   collocation matrix (endpoint rows exact). For degrees
   above ``_MAX_INTERP_DEGREE`` the symbolic Bernstein-product form (Eq. 4.4-4.5) is used.
   Accuracy (measured): evaluated pieces match pointwise ``S(u(t), v(t))`` to ~1e-13 of the
   surface size at degree 15-18 with 'interp' and ~1e-15 with 'symbolic'; individual 'interp'
   coefficients carry high-frequency noise up to ~1e-9 relative at degree 18 (the collocation
   inverse has norm ~2e5) that the Bernstein sum cancels. End coefficients are exact (rows of
   the inverse fixed to unit vectors), so consecutive pieces join to rounding (a few ulps); a
   polynomial patch gives weights exactly 1.
4. Output approximation: :func:`cubic_approximation` (Hermite cubics, symbolic squared-error
   bound, bisection) and :func:`polyline_approximation` (guaranteed flatness bound), in world
   coordinates or in page coordinates through a ``(3, 4)`` page matrix.

Public API
----------
``compose_curve(surface, control_points_uv) -> list[ComposedPiece]``
``compose_curves(surface, curves (N, k+1, 2)) -> ComposedBatch``
``compose_batch(patch_h (m+1, n+1, D), curves (N, k+1, 2), method='auto') -> (N, d+1, D)``
``cubic_approximation(h (M, d+1, D+1), tol, projection=None) -> CubicFit``
``polyline_approximation(h (M, d+1, D+1), tol, projection=None) -> PolylineFit``
``compose_to_cubics(surface, curves, tol, projection=None, world=False) -> CubicFit`` (fused)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import bezier as bz
from ..errors import GeometryError, as_float_array
from ..records import record
from .knots import patch_grid

__all__ = ["compose_curve", "compose_curves", "compose_batch", "compose_symbolic",
           "ComposedPiece", "ComposedBatch", "cubic_approximation", "polyline_approximation",
           "CubicFit", "PolylineFit", "project_homogeneous", "split_curves", "compose_to_cubics",
           "grouped_positions"]

_MAX_INTERP_DEGREE = 18          # evaluate-and-invert up to here (||B^-1||_inf ~ 2e5 at 18)
_SPLIT_EPS = 1e-12               # split parameters closer than this (in t) are merged
_FUSED_CHUNK = 16000           # pieces x (d+1) per batch of compose_to_cubics (cache-sized)


# ============================================================================ composition kernels
@lru_cache(maxsize=None)
def _interp(d, k):
    """Nodes (d+1,), curve Bernstein matrix (d+1, k+1), inverse collocation matrix (d+1, d+1)."""
    j = np.arange(d + 1)
    nodes = 0.5 - 0.5 * np.cos(np.pi * j / d) if d > 0 else np.zeros(1)
    nodes[0], nodes[-1] = 0.0, 1.0
    B = bz.bernstein_matrix(d, nodes)
    Minv = np.linalg.inv(B)
    # one step of iterative refinement of the inverse (X <- X + X (I - B X))
    Minv = Minv + Minv @ (np.eye(d + 1) - B @ Minv)
    Minv[0] = 0.0
    Minv[0, 0] = 1.0
    Minv[-1] = 0.0
    Minv[-1, -1] = 1.0
    Bk = bz.bernstein_matrix(k, nodes)
    for a in (nodes, Bk, Minv):
        a.setflags(write=False)
    return nodes, Bk, Minv


def _check_patch_curves(patch_h, curves):
    P = np.asarray(patch_h, dtype=float)
    C = np.asarray(curves, dtype=float)
    if P.ndim != 3:
        raise GeometryError(f"a Bézier patch must have shape (m+1, n+1, dim), got {P.shape}")
    if C.ndim != 3 or C.shape[2] != 2 or not 2 <= C.shape[1]:
        raise GeometryError(f"curves must have shape (N, k+1, 2), got {C.shape}")
    return P, C


def compose_batch(patch_h, curves, method="auto"):
    """Compose N Bézier curves in a patch's local ``[0, 1]^2`` with one Bézier patch, exactly.

    patch_h ``(m+1, n+1, D)`` (homogeneous ``D = 4`` for rational patches, any D works),
    curves ``(N, k+1, 2)`` local (u, v) control points. Returns ``(N, d+1, D)`` Bernstein control
    points of ``S(C(t))``, ``d = (m + n) k``. ``method``: 'interp' (evaluate-and-invert, default
    up to degree 18), 'symbolic' (Bernstein products) or 'auto'.
    """
    P, C = _check_patch_curves(patch_h, curves)
    m, n = P.shape[0] - 1, P.shape[1] - 1
    k = C.shape[1] - 1
    d = (m + n) * k
    if method == "auto":
        method = "interp" if d <= _MAX_INTERP_DEGREE else "symbolic"
    if method == "symbolic":
        return compose_symbolic(P, C)
    if method != "interp":
        raise GeometryError(f"composition method must be 'auto', 'interp' or 'symbolic', got {method!r}")
    N, D = C.shape[0], P.shape[2]
    out = np.empty((N, d + 1, D))
    if N == 0:
        return out
    chunk = max(128, 40000 // (d + 1))          # keep the (n+1) D x chunk (d+1) block in L2
    prep = _prepare_patch(P)
    for s in range(0, N, chunk):
        e = min(N, s + chunk)
        out[s:e] = _compose_cm(prep, C[s:e], d).transpose(2, 1, 0)
    return out


def _prepare_patch(P):
    """Patch ``(m+1, n+1, D)`` -> (power-basis coefficients of the varying coordinates,
    transposed ``((n+1) Dv, m+1)`` (row ``b Dv + c``, column a: the coefficient of
    ``u^a v^b`` of coordinate c), indices of the varying coordinates, constant coordinates
    ``{index: value}``, m, n, D)."""
    m, n, D = P.shape[0] - 1, P.shape[1] - 1, P.shape[2]
    flat = P.reshape(-1, D)
    const = np.all(flat == flat[0], axis=0)
    var = np.flatnonzero(~const)
    cst = {int(c): float(flat[0, c]) for c in np.flatnonzero(const)}
    A = np.einsum("ia,abc,jb->ijc", bz.bernstein_to_power(np.eye(m + 1)), P[..., var],
                  bz.bernstein_to_power(np.eye(n + 1)))                 # (m+1, n+1, Dv)
    At = np.ascontiguousarray(A.transpose(1, 2, 0).reshape((n + 1) * var.size, m + 1))
    return At, var, cst, m, n, D


def _compose_cm(prep, C, d):
    """Evaluate-and-invert composition of curves C ``(nn, k+1, 2)`` (patch-local) with a
    prepared patch; returns the Bernstein coefficients *coordinate-major* ``(D, d+1, nn)``.

    The patch is evaluated at the ``d+1`` nodes of every curve in power form (one matmul with
    the powers of u, then Horner in v: no basis values to form; the power form of a degree <= 3
    patch on [0, 1] loses at most a few ulps of the patch's size), then the inverse collocation
    matrix gives the Bernstein coefficients. Coordinates that are constant over the patch (the
    weight of a polynomial patch, W of an orthographic page projection) are composed exactly as
    that constant."""
    At, var, cst, m, n, D = prep
    k = C.shape[1] - 1
    nn = C.shape[0]
    nodes, Bk, Minv = _interp(d, k)
    out = np.empty((D, d + 1, nn))
    Dv = var.size
    if Dv:
        Ct = C.transpose(2, 1, 0)                           # (2, k+1, nn)
        U = np.empty((max(m, 1) + 1, (d + 1) * nn))         # powers of u (row 1: u itself)
        np.matmul(Bk, Ct[0], out=U[1].reshape(d + 1, nn))   # (d+1) nn node values, node-major
        u = U[1]
        v = (Bk @ Ct[1]).ravel()
        U[0] = 1.0
        for a in range(2, m + 1):
            np.multiply(U[a - 1], u, out=U[a])
        T = (At @ (U if m else U[:1])).reshape(n + 1, Dv, -1)   # (n+1, Dv, M): coefficients of v^b
        if n:
            S = np.multiply(T[n], v)                        # Horner in v
            S += T[n - 1]
            for b in range(n - 2, -1, -1):
                S *= v
                S += T[b]                                   # (Dv, M) = S(C(t_j)) homogeneous
        else:
            S = T[0].copy()
        R = np.matmul(Minv, S.reshape(Dv, d + 1, nn))       # (Dv, d+1, nn)
        if Dv == D:
            return R
        out[var] = R
    for c, val in cst.items():
        out[c] = val
    return out


def compose_symbolic(patch_h, curves):
    """Symbolic composition (Eq. 4.4-4.5): ``sum_ij P_ij B_i^m(u(t)) B_j^n(v(t))`` formed with
    Bernstein products. Same arguments and result as :func:`compose_batch`."""
    P, C = _check_patch_curves(patch_h, curves)
    m, n = P.shape[0] - 1, P.shape[1] - 1

    def basis_of(x, deg):          # x (N, k+1, 1) -> list of deg+1 arrays (N, deg k + 1, 1)
        one = np.ones_like(x[:, :1])
        xp, yp = [one], [one]
        for _ in range(deg):
            xp.append(bz.product(xp[-1], x))
            yp.append(bz.product(yp[-1], 1.0 - x))
        c = bz.binomials(deg)
        return [c[i] * bz.product(xp[i], yp[deg - i]) for i in range(deg + 1)]

    Bu = np.concatenate(basis_of(C[:, :, 0:1], m), axis=2)   # (N, mk+1, m+1)
    Bv = basis_of(C[:, :, 1:2], n)                            # n+1 x (N, nk+1, 1)
    out = 0.0
    for j in range(n + 1):
        A = Bu @ P[:, j, :]                                   # (N, mk+1, D)
        out = out + bz.product(A, Bv[j])
    return out


# ============================================================================ splitting at knots
def _knot_roots(grid, C):
    """Crossings of curves ``C (N, k+1, 2)`` with the interior knot lines of ``grid``.

    Returns ``(roots_curve (R,), roots_t (R,), spans (2, N), hull_cross (N,))``: every root
    ``t`` in (0, 1) of ``u(t) = u_k`` or ``v(t) = v_l`` (unsorted), the span of each curve's hull
    minimum on each axis (its patch row / column when the hull crosses no line) and whether the
    hull crosses a line (a candidate, even when it has no root)."""
    N = C.shape[0]
    spans = np.zeros((2, N), dtype=np.intp)
    hull_cross = np.zeros(N, dtype=bool)
    cand_c, cand_b, cand_k = [], [], []
    for axis, br in ((0, grid.breaks_u), (1, grid.breaks_v)):
        lines = br[1:-1]
        if lines.size == 0:
            continue
        lo_val = C[:, 0, axis].copy()                         # candidates from the hull
        hi_val = lo_val.copy()
        for j in range(1, C.shape[1]):
            np.minimum(lo_val, C[:, j, axis], out=lo_val)
            np.maximum(hi_val, C[:, j, axis], out=hi_val)
        lo = np.searchsorted(lines, lo_val, side="right")
        hi = np.searchsorted(lines, hi_val, side="left")
        spans[axis] = lo
        cnt = np.maximum(hi - lo, 0)
        if not cnt.any():
            continue
        hull_cross |= cnt > 0
        ci = np.repeat(np.arange(N), cnt)
        start = np.cumsum(cnt) - cnt
        li = lo[ci] + (np.arange(ci.size) - start[ci])
        cand_c.append(ci)
        cand_b.append(C[ci, :, axis])
        cand_k.append(lines[li])
    if cand_c:
        # both axes in one call (roots() treats every row on its own: the same roots)
        ci = np.concatenate(cand_c) if len(cand_c) > 1 else cand_c[0]
        r = bz.roots(np.concatenate(cand_b) if len(cand_b) > 1 else cand_b[0],
                     np.concatenate(cand_k) if len(cand_k) > 1 else cand_k[0])     # (T, k)
        ok = np.isfinite(r) & (r > _SPLIT_EPS) & (r < 1 - _SPLIT_EPS)
        return np.broadcast_to(ci[:, None], r.shape)[ok], r[ok], spans, hull_cross
    return np.zeros(0, int), np.zeros(0), spans, hull_cross


def _piece_ranges(N, rc, rt):
    """Pieces of N curves cut at roots ``(rc, rt)``: ``(curve (M,), t0 (M,), t1 (M,), cut (M,))``
    sorted by curve then t (near-duplicate roots merged); ``cut`` marks pieces of cut curves."""
    order = np.lexsort((rt, rc))
    rc, rt = rc[order], rt[order]
    keep = np.ones(rc.size, bool)
    keep[1:] = ~((rc[1:] == rc[:-1]) & (rt[1:] - rt[:-1] <= _SPLIT_EPS))
    rc, rt = rc[keep], rt[keep]
    nr = np.bincount(rc, minlength=N)                         # roots per curve
    npieces = nr + 1
    ci = np.repeat(np.arange(N), npieces)
    M = ci.size
    # piece j of curve c: t0 = previous root (or 0), t1 = next root (or 1)
    first = np.cumsum(npieces) - npieces                      # first piece of each curve
    pos_in = np.arange(M) - first[ci]
    rstart = np.cumsum(nr) - nr
    t0 = np.zeros(M)
    t1 = np.ones(M)
    has0 = pos_in > 0
    t0[has0] = rt[rstart[ci[has0]] + pos_in[has0] - 1]
    has1 = pos_in < nr[ci]
    t1[has1] = rt[rstart[ci[has1]] + pos_in[has1]]
    return ci, t0, t1, nr[ci] > 0


def split_curves(grid, curves):
    """Split curves ``(N, k+1, 2)`` (surface parameters) at the interior knot lines of ``grid``.

    Returns ``(curve_index (M,), t_range (M, 2), patch_index (M,), local (M, k+1, 2))`` sorted by
    curve then t; ``local`` are the pieces' control points in their patch's ``[0, 1]^2``.
    Stages: roots on the knot lines (:func:`_knot_roots`, only for curves whose hull crosses a
    line), piece ranges (:func:`_piece_ranges`), restriction of the cut curves only, and the
    patch of each piece: from the hull spans for curves whose hull crosses no line (a knot value
    exactly at the hull minimum goes to the patch above, as :meth:`PatchGrid.locate`), from the
    piece's middle point for the others.
    """
    C = np.asarray(curves, dtype=float)
    N = C.shape[0]
    rc, rt, spans, hull_cross = _knot_roots(grid, C)
    if rc.size == 0:
        ci = np.arange(N)
        tr = np.tile([0.0, 1.0], (N, 1))
        pieces = C
        cut = np.zeros(N, dtype=bool)
    else:
        ci, t0, t1, cut = _piece_ranges(N, rc, rt)
        tr = np.stack([t0, t1], axis=1)
        pieces = C.take(ci, axis=0)
        if cut.any():
            pieces[cut] = bz.segment(pieces[cut], t0[cut], t1[cut])
    su, sv = grid.shape
    if su * sv == 1:
        patch = np.zeros(ci.size, np.intp)
    else:
        patch = (spans[0] * sv + spans[1])[ci]
        mid = np.flatnonzero(hull_cross[ci])
        if mid.size:
            m = bz.de_casteljau(pieces[mid], 0.5)                 # (K, 2)
            patch[mid] = grid.locate(m[:, 0], m[:, 1])
    box = grid.boxes.take(patch, axis=0)                      # (M, 2, 2)
    lo = box[:, None, :, 0]
    local = (pieces - lo) / (box[:, None, :, 1] - lo)
    return ci, tr, patch, local


def grouped_positions(keys, n_keys):
    """Positions that sort items by key without a sort: keys ``(K,)`` in ``[0, n_keys)`` where
    the items of one key are consecutive (already in their final order). Returns ``(K,)``:
    ``out[i]`` = first slot of ``keys[i]``'s block (by counting) + rank of i within its run."""
    keys = np.asarray(keys)
    K = keys.size
    if K == 0:
        return np.zeros(0, dtype=np.intp)
    cnt = np.bincount(keys, minlength=n_keys)
    off = np.cumsum(cnt) - cnt
    ar = np.arange(K)
    change = np.empty(K, dtype=bool)
    change[0] = True
    np.not_equal(keys[1:], keys[:-1], out=change[1:])
    run0 = np.maximum.accumulate(np.where(change, ar, 0))
    return off[keys] + (ar - run0)


# ============================================================================ results
@dataclass
class ComposedPiece:
    """One exact composed piece: a rational Bézier of degree ``degree``.

    points ``(d+1, 3)`` Euclidean control points, weights ``(d+1,)``, homogeneous ``(d+1, 4)``;
    ``t_range = (t0, t1)`` of the source curve; evaluating at local s gives
    ``S(C(t0 + s (t1 - t0)))``. For a rational surface the weight *function* is positive, but a
    piece whose control polygon leaves its patch box may, rarely, have a non-positive weight
    coefficient; ``homogeneous`` is always valid.
    """
    points: np.ndarray
    weights: np.ndarray
    t_range: tuple
    homogeneous: np.ndarray
    patch_index: int
    degree: int

    def evaluate(self, s):
        """Points ``(..., 3)`` at local parameters s."""
        s = np.asarray(s, dtype=float)
        h = bz.evaluate(self.homogeneous, s.ravel())
        return (h[:, :3] / h[:, 3:]).reshape(s.shape + (3,))


@record
class ComposedBatch:
    """Many exact composed pieces of one surface (all of one degree).

    homogeneous ``(M, d+1, 4)``; curve_index ``(M,)`` source curve of each piece; t_range
    ``(M, 2)``; patch_index ``(M,)``; pieces are sorted by curve then t.
    """
    homogeneous: np.ndarray
    curve_index: np.ndarray
    t_range: np.ndarray
    patch_index: np.ndarray
    degree: int
    n_curves: int

    def __len__(self):
        return self.homogeneous.shape[0]

    @property
    def weights(self):
        """``(M, d+1)``."""
        return self.homogeneous[..., 3]

    @property
    def points(self):
        """Euclidean control points ``(M, d+1, 3)``."""
        return self.homogeneous[..., :3] / self.homogeneous[..., 3:]

    def evaluate(self, s):
        """All pieces at local parameters s ``(T,)`` -> ``(M, T, 3)``."""
        h = bz.evaluate(self.homogeneous, np.atleast_1d(s))
        return h[..., :3] / h[..., 3:]

    def pieces(self, curve=None):
        """List of :class:`ComposedPiece` (of one source curve if ``curve`` is given)."""
        idx = range(len(self)) if curve is None else np.flatnonzero(self.curve_index == curve)
        H = self.homogeneous
        return [ComposedPiece(H[i, :, :3] / H[i, :, 3:], H[i, :, 3].copy(),
                              (float(self.t_range[i, 0]), float(self.t_range[i, 1])),
                              H[i].copy(), int(self.patch_index[i]), self.degree) for i in idx]

    def pieces_per_curve(self):
        """``(n_curves,)`` number of exact pieces of each source curve."""
        return np.bincount(self.curve_index, minlength=self.n_curves)

    def to_cubics(self, tol, projection=None, max_depth=30):
        """Cubic approximation within ``tol`` (world units, or page units with a projection);
        the result's ``curve_index`` refers to source curves."""
        fit = cubic_approximation(self.homogeneous, tol, projection, max_depth)
        fit.curve_index = self.curve_index[fit.piece_index]
        fit.n_curves = self.n_curves
        return fit

    def to_polylines(self, tol, projection=None, max_depth=30):
        """Polyline approximation within ``tol`` (see :func:`polyline_approximation`)."""
        fit = polyline_approximation(self.homogeneous, tol, projection, max_depth)
        fit.curve_index = self.curve_index
        return fit


def _empty_batch(d, n_curves):
    return ComposedBatch(np.zeros((0, d + 1, 4)), np.zeros(0, int), np.zeros((0, 2)),
                         np.zeros(0, int), d, n_curves)


def _validate_curves(surface, curves):
    C = np.asarray(curves, dtype=float)
    if C.ndim != 3 or C.shape[2] != 2:
        raise GeometryError(f"curves must have shape (N, k+1, 2) in the surface's (u, v) domain, "
                            f"got {C.shape}")
    k = C.shape[1] - 1
    if not 1 <= k <= 3:
        raise GeometryError(f"a Bézier curve to compose needs 2, 3 or 4 control points "
                            f"(degree 1 to 3), got {C.shape[1]}")
    if C.size and not np.all(np.isfinite(C)):
        i = int(np.argmax(~np.isfinite(C).all(axis=(1, 2))))
        raise GeometryError(f"curve {i} has NaN or infinite control points")
    if C.shape[0]:
        (u0, u1), (v0, v1) = surface.domain
        tu = 1e-9 * (u1 - u0)
        tv = 1e-9 * (v1 - v0)

        def outside(lo, hi):
            return (lo[:, 0] < u0 - tu) | (hi[:, 0] > u1 + tu) | \
                   (lo[:, 1] < v0 - tv) | (hi[:, 1] > v1 + tv)

        cand = np.flatnonzero(outside(C.min(axis=1), C.max(axis=1)))   # hull test first
        if cand.size:
            bnd = bz.coordinate_bounds(C[cand])                         # exact extremes
            bad = outside(bnd[:, 0], bnd[:, 1])
            if bad.any():
                j = int(np.argmax(bad))
                i = int(cand[j])
                raise GeometryError(
                    f"curve {i} leaves the surface's parameter domain [{u0}, {u1}] x [{v0}, {v1}]: "
                    f"it spans u in [{bnd[j, 0, 0]:.6g}, {bnd[j, 1, 0]:.6g}], "
                    f"v in [{bnd[j, 0, 1]:.6g}, {bnd[j, 1, 1]:.6g}]")
    return C


def compose_curves(surface, curves, method="auto"):
    """Compose many Bézier curves ``(N, k+1, 2)`` (surface parameters, one degree k = 1..3) with
    a NURBS surface exactly: split at knot lines, group the pieces by patch, compose each group
    in one array operation. Returns a :class:`ComposedBatch` (degree ``(p + q) k``)."""
    C = _validate_curves(surface, curves)
    grid = patch_grid(surface)
    k = C.shape[1] - 1
    d = (grid.degree_u + grid.degree_v) * k
    N = C.shape[0]
    if N == 0:
        return _empty_batch(d, 0)
    ci, tr, patch, local = split_curves(grid, C)
    M = ci.size
    if grid.patches.shape[0] == 1:
        H = compose_batch(grid.patches[0], local, method)
    else:
        H = np.empty((M, d + 1, grid.patches.shape[-1]))
        order = np.argsort(patch, kind="stable")
        ps = patch[order]
        cuts = np.flatnonzero(np.diff(ps)) + 1
        for grp in np.split(order, cuts):
            H[grp] = compose_batch(grid.patches[patch[grp[0]]], local[grp], method)
    return ComposedBatch(H, ci, tr, patch, d, N)


def compose_curve(surface, control_points_uv):
    """Compose one Bézier curve (control points ``(k+1, 2)`` in the surface's domain, k = 1..3)
    exactly with ``surface``.

    Returns a list of :class:`ComposedPiece` ordered along the curve; each has ``.points``
    ``(d+1, 3)``, ``.weights`` ``(d+1,)``, ``.t_range`` ``(t0, t1)``; evaluated at local
    s in [0, 1] a piece equals ``S(C(t0 + s (t1 - t0)))`` to float rounding.
    """
    C = as_float_array(control_points_uv, "the curve's control points")
    if C.ndim != 2 or C.shape[1] != 2:
        raise GeometryError(f"a curve to compose needs control points of shape (k+1, 2), got {C.shape}")
    return compose_curves(surface, C[None]).pieces()


# ============================================================================ approximation
def project_homogeneous(h, page_matrix):
    """Homogeneous world points ``(..., 4)`` -> homogeneous page points ``(..., 3)``
    ``(X, Y, W)`` with a ``(3, 4)`` page matrix (page point = (X/W, Y/W))."""
    M = np.asarray(page_matrix, dtype=float)
    if M.shape != (3, 4):
        raise GeometryError(f"a page matrix must have shape (3, 4), got {M.shape}")
    return np.asarray(h, dtype=float) @ M.T


@record
class CubicFit:
    """Cubic Béziers approximating composed pieces.

    cubics ``(K, 4, D)`` (D = 3 world or 2 page); piece_index ``(K,)`` input piece of each
    cubic; s_range ``(K, 2)`` its local parameter range on that piece; error_bound ``(K,)``
    guaranteed bound on the distance to the exact curve at equal parameters. Sorted by piece then s.
    From :func:`compose_to_cubics` also: curve_index, t_range ``(K, 2)`` on the source curve and
    (when asked) world ``(K, 4, 3)``: the world-space Hermite cubic of the same parameter range
    (end points exactly on the surface).
    """
    cubics: np.ndarray
    piece_index: np.ndarray
    s_range: np.ndarray
    error_bound: np.ndarray
    n_pieces: int
    curve_index: np.ndarray = field(default=None)
    n_curves: int = 0
    t_range: np.ndarray = field(default=None)
    world: np.ndarray = field(default=None)

    def counts(self):
        """Cubics per input piece ``(n_pieces,)``."""
        return np.bincount(self.piece_index, minlength=self.n_pieces)

    def counts_per_curve(self):
        """Cubics per source curve ``(n_curves,)`` (after :meth:`ComposedBatch.to_cubics`)."""
        return np.bincount(self.curve_index, minlength=self.n_curves)


def _hermite_cm(H):
    """Hermite cubics of homogeneous pieces H ``(D+1, d+1, K)`` (coordinate-major, weight last):
    end points and end tangents of X/W. Returns cubics ``(D, 4, K)``."""
    d = H.shape[1] - 1
    X, W = H[:-1], H[-1]
    w0, wd = W[0], W[d]
    P0 = X[:, 0] / w0
    P3 = X[:, d] / wd
    cub = np.empty((X.shape[0], 4, X.shape[2]))
    cub[:, 0] = P0
    cub[:, 3] = P3
    if d >= 1:
        cub[:, 1] = P0 + (d / 3.0) * ((X[:, 1] - X[:, 0]) - P0 * (W[1] - w0)) / w0
        cub[:, 2] = P3 - (d / 3.0) * ((X[:, d] - X[:, d - 1]) - P3 * (wd - W[d - 1])) / wd
    else:
        cub[:, 1] = P0
        cub[:, 2] = P3
    return cub


@lru_cache(maxsize=None)
def _hermite_weights(d):
    """Per shift a = 0..3 the column ``(d+1, 1)`` of ``C(3, a) C(d, i) / C(d+3, i+a)``: the
    coefficients of the product of a cubic's coefficient ``c_a`` with a degree-d weight."""
    i = np.arange(d + 1)
    b3 = bz.binomials(3)
    out = tuple((b3[a] * bz.binomials(d) / bz.binomials(d + 3)[i + a])[:, None] for a in range(4))
    for g in out:
        g.setflags(write=False)
    return out


def _hermite_error_cm(H, cub):
    """Bernstein coefficients (degree d+3) of ``E = X - cub * W`` ``(D, d+4, K)``: exact, the
    elevation of X by 3 (one matmul with :func:`bezier.elevation_matrix`) minus the product
    ``cub * W`` (:func:`_hermite_weights`, shifted by a)."""
    d = H.shape[1] - 1
    E = np.matmul(bz.elevation_matrix(d, 3), H[:-1])              # (D, d+4, K)
    W = H[-1]
    wg = np.empty_like(W)
    prod = np.empty(E.shape[:1] + W.shape)
    for a, g in enumerate(_hermite_weights(d)):
        np.multiply(W, g, out=wg)
        E[:, a:a + d + 1] -= np.multiply(cub[:, a, None, :], wg, out=prod)
    return E


def _level_test(H, tol):
    """One approximation level on coordinate-major pieces H ``(D+1, d+1, K)``: Hermite cubics
    ``(D, 4, K)``, guaranteed error bounds ``(K,)`` and acceptance mask ``(K,)``.

    Cheap test first: ``||E(s)|| <= max_l ||e_l||`` (convex hull); the pieces it rejects get the
    tighter bound ``sqrt(max coeff ||E||^2)``. Either is divided by ``min_i W_i > 0``."""
    cub = _hermite_cm(H)
    E = _hermite_error_cm(H, cub)
    W = H[-1]
    wmin = W.min(axis=0)
    e2 = E[0] * E[0]
    for c in range(1, E.shape[0]):
        e2 += E[c] * E[c]
    err2 = e2.max(axis=0)                                   # (K,) max_l ||e_l||^2
    tol2w = (tol * tol) * (wmin * wmin)
    pos = wmin > 0
    ok = pos & (err2 <= tol2w)
    hard = np.flatnonzero(pos & ~ok)
    if hard.size:
        err2[hard] = np.minimum(err2[hard], bz.squared_norm(E[:, :, hard]).max(axis=0))
        ok[hard] = err2[hard] <= tol2w[hard]
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(pos, np.sqrt(np.maximum(err2, 0.0)) / np.where(pos, wmin, 1.0), np.inf)
    return cub, bound, ok


def _prepare(h, projection):
    H = np.asarray(h, dtype=float)
    if H.ndim != 3 or H.shape[2] < 2:
        raise GeometryError(f"homogeneous pieces must have shape (M, d+1, D+1), got {H.shape}")
    if projection is not None:
        if H.shape[2] != 4:
            raise GeometryError("a projection needs homogeneous world pieces (M, d+1, 4)")
        H = project_homogeneous(H, projection)
    return H


def cubic_approximation(h, tol, projection=None, max_depth=30):
    """Approximate rational Bézier pieces by cubic Béziers within ``tol``.

    h ``(M, d+1, D+1)`` homogeneous pieces (weight last), e.g. ``ComposedBatch.homogeneous``;
    with ``projection`` (a ``(3, 4)`` page matrix) the fit is done in page coordinates.
    Each candidate is the Hermite cubic H with the piece's end points and end tangents. With
    ``X`` the homogeneous numerator and ``W`` the weight of the piece, the error is
    ``X/W - H = (X - H W) / W``; the polynomial ``E = X - H W`` (degree d+3, exact) is squared
    symbolically and the cubic is accepted when ``max coeff(||E||^2) <= tol^2 min(W_i)^2`` with
    all weight coefficients ``W_i > 0`` — a guaranteed bound by the convex-hull property (for a
    polynomial piece W = 1 and this is exactly the IRIT criterion). Rejected pieces are bisected;
    all pieces of one level are processed as one batch. Returns :class:`CubicFit`.
    """
    H = _prepare(h, projection)
    tol = float(tol)
    if not tol > 0:
        raise GeometryError(f"approximation tolerance must be positive, got {tol}")
    M = H.shape[0]
    chunk = 2048                      # cache-sized batches
    if M <= chunk:
        return _cubic_fit(H, tol, max_depth)
    parts = [_cubic_fit(H[a:a + chunk], tol, max_depth) for a in range(0, M, chunk)]
    return CubicFit(np.concatenate([f.cubics for f in parts]),
                    np.concatenate([f.piece_index + a for f, a in zip(parts, range(0, M, chunk))]),
                    np.concatenate([f.s_range for f in parts]),
                    np.concatenate([f.error_bound for f in parts]), M)


def _cubic_fit(H, tol, max_depth):
    return _cubic_fit_cm(np.ascontiguousarray(H.transpose(2, 1, 0)), tol, max_depth)


#: end-weight ratio beyond which a rational piece is reparametrised before it is tested
_WEIGHT_RATIO = 1e3


def _balance_weights_cm(H, mob):
    """Reparametrise rational pieces ``(D+1, d+1, K)`` whose end weights differ by more than
    :data:`_WEIGHT_RATIO` so that they become equal (exact: the Möbius substitution
    ``u = c v / (1 - v + c v)`` multiplies the homogeneous point ``i`` by ``c^i``, the curve is
    unchanged).  Extreme weights otherwise crowd a whole curve into a tiny parameter interval
    that bisection never resolves.  ``mob`` (K,) tracks each piece's parameter map
    ``g_a(v) = a v / (1 - v + a v)`` from its local parameter to its original range (the end
    points stay exact).  Returns ``(H, mob)``; pieces with balanced ends are untouched."""
    d = H.shape[1] - 1
    if d < 1:
        return H, mob
    w0, wd = H[-1, 0], H[-1, d]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r = w0 / wd
        sel = np.flatnonzero((w0 > 0) & (wd > 0) & ((r > _WEIGHT_RATIO) | (r < 1 / _WEIGHT_RATIO)))
    if not sel.size:
        return H, mob
    c = r[sel] ** (1.0 / d)                                         # (k,)
    H = H.copy()
    H[:, :, sel] *= c[None, None, :] ** np.arange(d + 1)[None, :, None]
    mob = mob.copy()
    mob[sel] *= c
    return H, mob


def _cubic_fit_cm(Hc, tol, max_depth, idx=None):
    """Level-by-level Hermite fit of coordinate-major pieces ``(D+1, d+1, M)``; ``idx`` (M,)
    the piece numbers to report (default ``arange(M)``). Returns :class:`CubicFit` sorted by
    piece then s."""
    D1, d1, M = Hc.shape
    D = D1 - 1
    work = Hc
    idx = np.arange(M) if idx is None else np.asarray(idx)
    s0, s1 = np.zeros(M), np.ones(M)
    mob = np.ones(M)                 # Möbius factor of each piece's parameter map (1: linear)
    out_c, out_i, out_s, out_e = [], [], [], []
    split = False
    for depth in range(max_depth + 1):
        if work.shape[2] == 0:
            break
        work, mob = _balance_weights_cm(work, mob)
        cub, bound, ok = _level_test(work, tol)
        if depth == max_depth:
            ok[:] = True
        if ok.all():
            out_c.append(cub.transpose(2, 1, 0))
            out_i.append(idx)
            out_s.append(np.stack([s0, s1], axis=1))
            out_e.append(bound)
            break
        if ok.any():
            out_c.append(cub[:, :, ok].transpose(2, 1, 0))
            out_i.append(idx[ok])
            out_s.append(np.stack([s0[ok], s1[ok]], axis=1))
            out_e.append(bound[ok])
        bad = ~ok
        split = True
        left, right = bz.subdivide(work[:, :, bad])
        a = mob[bad]
        sm = np.where(a == 1.0, 0.5 * (s0[bad] + s1[bad]), s0[bad] + (s1[bad] - s0[bad]) * (a / (1 + a)))
        work = np.concatenate([left, right], axis=2)
        idx = np.concatenate([idx[bad], idx[bad]])
        s0, s1 = np.concatenate([s0[bad], sm]), np.concatenate([sm, s1[bad]])
        mob = np.concatenate([0.5 * (1 + a), 2 * a / (1 + a)])
    if out_c:
        cubics = np.concatenate(out_c)
        pi = np.concatenate(out_i)
        sr = np.concatenate(out_s)
        eb = np.concatenate(out_e)
        if split or (pi.size > 1 and np.any(pi[1:] < pi[:-1])):
            order = np.lexsort((sr[:, 0], pi))
            cubics, pi, sr, eb = cubics[order], pi[order], sr[order], eb[order]
    else:
        cubics, pi, sr, eb = np.zeros((0, 4, D)), np.zeros(0, int), np.zeros((0, 2)), np.zeros(0)
    return CubicFit(np.ascontiguousarray(cubics), pi, sr, eb, M)


def compose_to_cubics(surface, curves, tol, projection=None, world=False, max_depth=30,
                      validate=True):
    """Fused :func:`compose_curves` + :meth:`ComposedBatch.to_cubics`: compose Bézier curves
    ``(N, k+1, 2)`` (surface parameters) exactly with ``surface`` and approximate the composed
    pieces by cubics within ``tol`` (world units, or page units through a ``(3, 4)`` page
    matrix ``projection``), keeping everything in cache-sized, coordinate-major batches.

    The page-projected patch is composed directly (the camera is a projective map of the
    homogeneous control net, so this is exact). Every piece gets one batched Hermite test; only
    rejected pieces are bisected. ``world=True`` also composes the world coordinates and
    returns ``fit.world`` (K, 4, 3) Hermite cubics on the same parameter ranges.
    ``validate=False`` skips the domain check (for callers that clipped the curves already).
    Returns :class:`CubicFit` (sorted by curve then t) with curve_index and t_range.
    """
    C = _validate_curves(surface, curves) if validate else np.asarray(curves, dtype=float)
    tol = float(tol)
    if not tol > 0:
        raise GeometryError(f"approximation tolerance must be positive, got {tol}")
    grid = patch_grid(surface)
    k = C.shape[1] - 1
    d = (grid.degree_u + grid.degree_v) * k
    N = C.shape[0]
    Dp = 3 if projection is not None else 4
    Dout = Dp - 1
    if N == 0:
        z = np.zeros(0)
        return CubicFit(np.zeros((0, 4, Dout)), z.astype(int), np.zeros((0, 2)), z, 0,
                        z.astype(int), 0, np.zeros((0, 2)), np.zeros((0, 4, 3)) if world else None)
    ci, tr, patch, local = split_curves(grid, C)
    M = ci.size
    PM = None
    if projection is not None:
        PM = np.asarray(projection, dtype=float)
        if PM.shape != (3, 4):
            raise GeometryError(f"a page matrix must have shape (3, 4), got {PM.shape}")
    npatch = grid.patches.shape[0]
    if npatch == 1:
        groups = [np.arange(M)]
    else:
        order = np.argsort(patch, kind="stable")
        groups = np.split(order, np.flatnonzero(np.diff(patch[order])) + 1)
    chunk = max(64, _FUSED_CHUNK // (d + 1))
    acc_c, acc_w, acc_i, acc_e = [], [], [], []
    hard_h, hard_w, hard_i = [], [], []
    for grp in groups:
        Ph = grid.patches[patch[grp[0]]]
        Pp = Ph @ PM.T if PM is not None else Ph
        Pc = np.concatenate([Pp, Ph], axis=2) if (world and PM is not None) else Pp
        prep = _prepare_patch(Pc)
        for s0 in range(0, grp.size, chunk):
            g = grp[s0:s0 + chunk]
            Hc = _compose_cm(prep, local.take(g, axis=0) if grp.size != M else local[s0:s0 + chunk], d)
            Hp = Hc[:Dp]
            cub, bound, ok = _level_test(Hp, tol)
            Hw = (Hc[Dp:] if PM is not None else Hc) if world else None
            if ok.all():
                acc_c.append(cub)
                acc_i.append(g)
                acc_e.append(bound)
                if world:
                    acc_w.append(_hermite_cm(Hw))
                continue
            acc_c.append(cub[:, :, ok])
            acc_i.append(g[ok])
            acc_e.append(bound[ok])
            bad = ~ok
            hard_h.append(Hp[:, :, bad])
            hard_i.append(g[bad])
            if world:
                acc_w.append(_hermite_cm(Hw[:, :, ok]))
                hard_w.append(Hw[:, :, bad])
    cubics = np.concatenate(acc_c, axis=2).transpose(2, 1, 0)
    pi = np.concatenate(acc_i)
    eb = np.concatenate(acc_e)
    sr = np.zeros((pi.size, 2))
    sr[:, 1] = 1.0
    wc = np.concatenate(acc_w, axis=2).transpose(2, 1, 0) if world else None
    resort = npatch > 1
    if hard_i:
        hi = np.concatenate(hard_i)
        Hh = np.concatenate(hard_h, axis=2)
        # a rejected piece's first test is repeated here (cheap: few pieces)
        f = _cubic_fit_cm(Hh, tol, max_depth)
        cubics = np.concatenate([cubics, f.cubics])
        pi = np.concatenate([pi, hi[f.piece_index]])
        eb = np.concatenate([eb, f.error_bound])
        sr = np.concatenate([sr, f.s_range])
        if world:
            Wh = np.concatenate(hard_w, axis=2).transpose(2, 1, 0)[f.piece_index]   # (Kh, d+1, 4)
            segs = bz.segment(Wh, f.s_range[:, 0], f.s_range[:, 1])
            wc = np.concatenate([wc, _hermite_cm(np.ascontiguousarray(segs.transpose(2, 1, 0)))
                                 .transpose(2, 1, 0)])
        resort = True
    if resort:
        order = np.empty(pi.size, dtype=np.intp)
        order[grouped_positions(pi, M)] = np.arange(pi.size)
        cubics, pi, eb, sr = (cubics.take(order, axis=0), pi.take(order), eb.take(order),
                              sr.take(order, axis=0))
        if world:
            wc = wc.take(order, axis=0)
    trp = tr.take(pi, axis=0)
    t_range = trp[:, :1] + sr * (trp[:, 1:] - trp[:, :1])
    return CubicFit(np.ascontiguousarray(cubics), pi, sr, eb, M, ci.take(pi), N, t_range,
                    np.ascontiguousarray(wc) if world else None)


@record
class PolylineFit:
    """Polylines approximating composed pieces: ``vertices[starts[i]:starts[i+1]]`` ``(V, D)`` is
    the polyline of piece i (first and last vertices are the piece's exact end points)."""
    vertices: np.ndarray
    starts: np.ndarray
    curve_index: np.ndarray = field(default=None)

    def polyline(self, i):
        return self.vertices[self.starts[i]:self.starts[i + 1]]

    def counts(self):
        """Segments per piece ``(M,)``."""
        return np.diff(self.starts) - 1


def polyline_approximation(h, tol, projection=None, max_depth=30):
    """Approximate rational Bézier pieces by polylines within ``tol`` (guaranteed).

    Cubic fit within ``tol / 2`` (:func:`cubic_approximation`), then each cubic is cut into
    ``n = ceil(sqrt(1.5 max||Δ²P|| / tol))`` equal parameter steps: a cubic's chord error over a
    step is at most ``(1/8) · 6 max||Δ²P|| / n² <= tol / 2``. Vertices lie on the cubics (within
    tol/2 of the exact curve). h ``(M, d+1, D+1)``; returns :class:`PolylineFit`.
    """
    fit = cubic_approximation(h, 0.5 * tol, projection, max_depth)
    cub = fit.cubics
    K, _, D = cub.shape
    M = fit.n_pieces
    if K == 0:
        return PolylineFit(np.zeros((0, D)), np.zeros(M + 1, int))
    d2 = np.linalg.norm(np.diff(cub, 2, axis=1), axis=2).max(axis=1)
    nseg = np.maximum(1, np.ceil(np.sqrt(1.5 * d2 / tol))).astype(int)
    # vertices s = j / n, j = 0..n-1 of each cubic, then each piece's final end point
    cid = np.repeat(np.arange(K), nseg)
    first = np.cumsum(nseg) - nseg
    j = np.arange(cid.size) - first[cid]
    s = j / nseg[cid]
    V = bz.de_casteljau(cub[cid], s)                                     # (sum n, D)
    last = np.ones(K, bool)
    last[:-1] = fit.piece_index[1:] != fit.piece_index[:-1]
    # insert the end point of each piece's last cubic after its vertices
    ends = cub[last, 3]
    pos_end = (first + nseg)[last]                                       # insertion positions
    verts = np.insert(V, pos_end, ends, axis=0)
    per_piece = np.bincount(fit.piece_index, weights=nseg, minlength=M).astype(int) + \
        (np.bincount(fit.piece_index, minlength=M) > 0)
    starts = np.concatenate([[0], np.cumsum(per_piece)])
    return PolylineFit(verts, starts)
