"""Algorithm 1 of paper 001: an adaptive coverage of NURBS surfaces by isoparametric curves.

Everything is done on Bézier pieces.  Each surface, seen in the hatching direction (iso-u curves
``C(v) = S(u_i, v)``; iso-v curves use the transposed surface), is cut once into a grid of Bézier
patches: its u-knot spans times its v-knot spans, each v-span further cut into equal sub-segments
so that every segment is short on the page (the shader approximation and the root finder work per
segment).  An isocurve is then a chain of degree-``r`` Bézier segments with homogeneous world
control points ``(r+1, 4)``; projected by the camera's page matrix they stay polynomial in
``[X, Y, W]``.

Per pair of neighbouring isocurves ``C0, C1`` and segment, all in Bernstein form (exact products):

* ``σ = ‖X0 W1 − X1 W0‖² / (W0 W1)²``, the squared iso-distance **in the image plane** (Eq. 3);
* ``δ̂``: Schoenberg's variation-diminishing approximation of the shader functional on each
  segment (coefficients = δ at the Greville abscissae ``k/r``), averaged over ``C0`` and ``C1``
  (line (1) of Algorithm 1), optionally multiplied by seeded white noise (Fig. 6);
* ``Ψ̃ = ‖X0 W1 − X1 W0‖² − (2 ξ δ̂)² (W0 W1)²`` has the sign of ``Ψ = σ − (2ξδ̂)²``; its zero set
  is isolated from Bernstein coefficient sign changes by batched subdivision and located by
  regula falsi on the final sub-pieces.

The recursion inserts ``C01 = S((u0+u1)/2, v)`` only over the sub-intervals where ``Ψ > 0`` and
recurses there; it is forced over the whole interval below ``min_level``, where ``σ`` exceeds
``(max_gap)²`` anywhere, and at the first level of a closed surface (``C0 == C1``).  All pairs of
one level are processed as one batch (breadth first).

Units: page millimetres.  ``gap`` below means ``2 ξ L`` with ``L`` the larger page side, so a pair
stops once its iso-distance is below ``gap · δ̂``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from math import comb

import numpy as np

from ...geometry import bezier as bz, bspline
from ...errors import GeometryError, InputError, RenderError
from ...geometry.vnorm import vnorm

__all__ = ["bernstein", "bernstein_deriv", "bern_mul", "bern_restrict", "positive_intervals",
           "psi_coefficients", "OrientedSurface", "orient_surface", "Coverage", "cover"]


# ----------------------------------------------------------------------------- Bernstein kernels
# All from the one toolbox (geometry/bezier.py); scalar polynomials here keep their coefficients
# on the last axis: ``(N, d+1)``.
bernstein = bz.basis                     # (..., ) -> (..., d+1) basis values
bernstein_deriv = bz.basis_derivative    # (..., ) -> (..., d+1) basis derivatives


def bern_mul(a, b):
    """Exact product of scalar Bernstein polynomials ``a (..., m+1)``, ``b (..., n+1)`` ->
    ``(..., m+n+1)`` (:func:`bezier.product` on the last axis)."""
    return bz.product(a, b, axis=-1)


def bern_restrict(c, a, b):
    """Bernstein coefficients of ``c (N, d+1, dim)`` re-parametrised over ``[a, b] ⊂ [0, 1]``
    (per row; :func:`bezier.segment` on the rows that are not the whole interval)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.array(c, dtype=float)
    m = (a > 0) | (b < 1)
    if np.any(m):
        out[m] = bz.segment(out[m], a[m], b[m])
    return out


def positive_intervals(coef, depth=10):
    """Maximal sub-intervals of ``[0, 1]`` where each polynomial is positive.

    coef ``(N, D+1)`` Bernstein coefficients.  Returns ``(index (K,), lo (K,), hi (K,))`` sorted by
    index then ``lo``.  Pieces whose coefficients all share a sign are classified exactly (convex
    hull property); the remaining ones are halved ``depth`` times, after which a root inside a
    piece is located by regula falsi on its end values (a piece of relative width 2^-depth).
    The pieces are kept coefficient-major, ``(D+1, n)``: every de Casteljau step and every
    min / max is one contiguous vector operation over the pieces.
    """
    return positive_intervals_cm(np.ascontiguousarray(np.asarray(coef, dtype=float).T), depth)


def positive_intervals_cm(C, depth=10):
    """:func:`positive_intervals` of coefficient-major polynomials ``C (D+1, N)``."""
    idx_out, lo_out, hi_out = [], [], []
    cmin = C.min(axis=0)
    cmax = C.max(axis=0)
    allpos = cmin > 0
    mixed = (~allpos) & (cmax > 0)
    ip = np.nonzero(allpos)[0]
    idx_out.append(ip)
    lo_out.append(np.zeros(ip.size))
    hi_out.append(np.ones(ip.size))
    im = np.nonzero(mixed)[0]
    c = C[:, im]
    lo = np.zeros(im.size)
    w = 1.0
    for _ in range(depth):
        if im.size == 0:
            break
        c = _halves_cm(c)                                              # (D+1, 2n): left | right
        w *= 0.5
        im = np.concatenate([im, im])
        lo = np.concatenate([lo, lo + w])
        cmin = c.min(axis=0)
        cmax = c.max(axis=0)
        p = cmin > 0
        idx_out.append(im[p])
        lo_out.append(lo[p])
        hi_out.append(lo[p] + w)
        keep = np.flatnonzero((~p) & (cmax > 0))
        c, im, lo = c[:, keep], im[keep], lo[keep]
    if im.size:
        f0, f1 = c[0], c[-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.clip(np.where(f0 != f1, f0 / (f0 - f1), 0.5), 0.0, 1.0)
        both = (f0 > 0) & (f1 > 0)
        down = (f0 > 0) & (f1 <= 0)
        up = (f0 <= 0) & (f1 > 0)
        idx_out += [im[both], im[down], im[up]]
        lo_out += [lo[both], lo[down], lo[up] + w * r[up]]
        hi_out += [lo[both] + w, lo[down] + w * r[down], lo[up] + w]
    idx = np.concatenate(idx_out).astype(np.intp)
    lo = np.concatenate(lo_out)
    hi = np.concatenate(hi_out)
    if idx.size == 0:
        return idx, lo, hi
    order = np.lexsort((lo, idx))
    idx, lo, hi = idx[order], lo[order], hi[order]
    # merge touching pieces of the same polynomial
    new = np.ones(idx.size, dtype=bool)
    new[1:] = (idx[1:] != idx[:-1]) | (lo[1:] > hi[:-1] + 1e-12)
    starts = np.nonzero(new)[0]
    hi_m = np.maximum.reduceat(hi, starts)
    idx, lo = idx[starts], lo[starts]
    ok = hi_m - lo > 1e-9
    return idx[ok], lo[ok], hi_m[ok]


def _halves_cm(c):
    """Both halves (subdivision at ½) of coefficient-major scalar polynomials ``c (d+1, n)`` ->
    ``(d+1, 2n)``: left halves in the first ``n`` columns, right halves in the last ``n``; one
    matrix product with the stacked halving matrices (exact binary fractions ``C(r, j) / 2^r``:
    de Casteljau's midpoints collected)."""
    n = c.shape[1]
    return (_halving_matrix(c.shape[0] - 1) @ c).reshape(2, -1, n).transpose(1, 0, 2).reshape(-1, 2 * n)


@lru_cache(maxsize=None)
def _halving_matrix(d):
    """``(2(d+1), d+1)``: rows ``0..d`` map coefficients to the left half's, rows ``d+1..`` to
    the right half's."""
    L = np.zeros((d + 1, d + 1))
    for r in range(d + 1):
        for j in range(r + 1):
            L[r, j] = comb(r, j) / 2.0 ** r
    H = np.concatenate([L, L[::-1, ::-1]])
    H.setflags(write=False)
    return H


# ----------------------------------------------------------------------------- surfaces as patches
def _breaks(knots, degree):
    t0, t1 = bspline.domain_of(knots, degree)
    k = np.unique(np.asarray(knots, dtype=float))
    return k[(k >= t0) & (k <= t1)]


def _dense_basis(knots, degree, n_ctrl, breaks, samples_per):
    """Dense basis rows ``(n_int * len(samples_per), n_ctrl)`` at the points
    ``breaks[i] + samples_per * (breaks[i+1] - breaks[i])`` using span ``i``'s polynomial."""
    knots = np.asarray(knots, dtype=float)
    rows = []
    for i in range(len(breaks) - 1):
        a, b = breaks[i], breaks[i + 1]
        span = int(np.searchsorted(knots, a + 0.5 * (b - a), side="right") - 1)
        t = a + samples_per * (b - a)
        N = bspline.basis_funs(knots, degree, np.full(t.shape, span), t)
        R = np.zeros((t.size, n_ctrl))
        R[:, span - degree: span + 1] = N
        rows.append(R)
    return np.concatenate(rows)


@dataclass
class OrientedSurface:
    """One surface seen in one hatching direction: iso curves run along the second parameter.

    patches ``(n_u, n_v, p+1, q+1, 4)`` homogeneous world Bézier patches, ``u_breaks (n_u+1,)``,
    ``v_breaks (n_v+1,)`` (v-spans cut into sub-segments), plus bookkeeping."""
    index: int            # index of the surface in the scene
    direction: str        # 'u' (iso-u curves S(u_i, v)) or 'v' (iso-v curves S(u, v_i))
    patches: np.ndarray
    u_breaks: np.ndarray
    v_breaks: np.ndarray
    scale: float = 1.0    # multiplies δ (per-object density)
    reverse: bool = False

    @property
    def degrees(self):
        return self.patches.shape[2] - 1, self.patches.shape[3] - 1


def orient_surface(surface, index, direction, page_matrix, seg_len, reverse=False, scale=1.0,
                   max_sub=16):
    """Cut ``surface`` into Bézier patches for iso curves in ``direction`` ('u' or 'v').

    ``seg_len`` (page mm): the v-spans are cut into equal sub-segments whose projected control
    polygon is at most about this long."""
    Pw = np.asarray(surface.homogeneous, dtype=float)
    ku, kv = surface.knots_u, surface.knots_v
    p, q = surface.degree_u, surface.degree_v
    if direction == "v":
        Pw = Pw.transpose(1, 0, 2)
        ku, kv, p, q = kv, ku, q, p
    elif direction != "u":
        raise InputError(f"hatching direction must be 'u', 'v' or 'uv', got {direction!r}.")
    nu, nv = Pw.shape[:2]
    ub = _breaks(ku, p)
    vb0 = _breaks(kv, q)
    # projected control net, to size the v sub-segments
    XYW = Pw @ np.asarray(page_matrix, dtype=float).T
    if np.any(XYW[..., 2] <= 0):
        raise RenderError(f"surface {index} reaches behind the camera; move the camera back.")
    xy = XYW[..., :2] / XYW[..., 2:3]
    kvv = np.asarray(kv, dtype=float)
    vb = [vb0[0]]
    for i in range(len(vb0) - 1):
        a, b = vb0[i], vb0[i + 1]
        span = int(np.searchsorted(kvv, a + 0.5 * (b - a), side="right") - 1)
        seg = xy[:, span - q: span + 1]
        length = float(vnorm(np.diff(seg, axis=1), axis=2).sum(axis=1).max()) if q > 0 else 0.0
        m = int(np.clip(np.ceil(length / max(seg_len, 1e-9)), 1, max_sub))
        vb.extend(a + (b - a) * np.arange(1, m + 1) / m)
    vb = np.array(vb)
    vb[-1] = vb0[-1]
    n_u, n_v = len(ub) - 1, len(vb) - 1
    # per span: the basis at p+1 equal steps, times the inverse Bernstein matrix = the rows
    # mapping control points to the span's Bézier coefficients (v: each sub-segment with its
    # parent span's polynomial)
    Au = _inverse_bernstein(p) @ _dense_basis(ku, p, nu, ub, _steps(p)).reshape(n_u, p + 1, nu)
    Av = _inverse_bernstein(q) @ _dense_basis(kvv, q, nv, vb, _steps(q)).reshape(n_v, q + 1, nv)
    T = (Au.reshape(-1, nu) @ Pw.reshape(nu, -1)).reshape(-1, nv, 4)      # (n_u(p+1), nv, 4)
    C = np.matmul(Av.reshape(-1, nv), T).reshape(n_u, p + 1, n_v, q + 1, 4)
    C = np.ascontiguousarray(C.transpose(0, 2, 1, 3, 4))
    return OrientedSurface(index, direction, C, ub, vb, scale=float(scale), reverse=bool(reverse))


@lru_cache(maxsize=None)
def _steps(d):
    s = np.linspace(0.0, 1.0, d + 1)
    s.setflags(write=False)
    return s


@lru_cache(maxsize=None)
def _inverse_bernstein(d):
    """``(d+1, d+1)``: values at ``d+1`` equal steps -> Bernstein coefficients."""
    B = np.linalg.inv(bernstein(d, _steps(d)))
    B.setflags(write=False)
    return B


# ----------------------------------------------------------------------------- the coverage
@dataclass
class Coverage:
    """Result of :func:`cover` for one group of oriented surfaces of equal degrees.

    Curves: ``curve_surf`` (index into ``surfaces``), ``curve_u`` (the iso parameter),
    ``curve_level``.  Curve segments ("cs"): ``cs_curve``, ``cs_seg`` (v-segment index),
    ``cs_patch`` (global patch index), ``cs_s`` (local u in the patch), ``cs_cp (n, r+1, 4)``
    homogeneous world control points.  Drawn pieces: ``piece_cs``, ``piece_a``, ``piece_b``
    (local interval of the segment)."""
    surfaces: list
    degree: int
    patches: np.ndarray                  # (Npatch, p+1, q+1, 4)
    curve_surf: np.ndarray
    curve_u: np.ndarray
    curve_level: np.ndarray
    cs_curve: np.ndarray
    cs_seg: np.ndarray
    cs_patch: np.ndarray
    cs_s: np.ndarray
    cs_cp: np.ndarray
    piece_cs: np.ndarray
    piece_a: np.ndarray
    piece_b: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def n_curves(self):
        return int(np.unique(self.cs_curve[self.piece_cs]).size)

    def piece_v(self):
        """Global v-intervals ``(v0 (K,), v1 (K,))`` of the drawn pieces."""
        cs = self.piece_cs
        surf = self.curve_surf[self.cs_curve[cs]]
        v0 = np.empty(cs.size)
        v1 = np.empty(cs.size)
        for k, S in enumerate(self.surfaces):
            m = surf == k
            vb = S.v_breaks
            j = self.cs_seg[cs[m]]
            a0, a1 = vb[j], vb[j + 1]
            v0[m] = a0 + (a1 - a0) * self.piece_a[m]
            v1[m] = a0 + (a1 - a0) * self.piece_b[m]
        return v0, v1

    def iso_curves(self):
        """List of ``(surface_index, direction, value, [(v0, v1), ...])``: every drawn (partial)
        isocurve with its merged parameter intervals, sorted by surface and value."""
        v0, v1 = self.piece_v()
        cv = self.cs_curve[self.piece_cs]
        order = np.lexsort((v0, cv))
        out = []
        cur, ivs = None, []
        for k in order:
            c = int(cv[k])
            if c != cur:
                if cur is not None:
                    S = self.surfaces[self.curve_surf[cur]]
                    out.append((S.index, S.direction, float(self.curve_u[cur]), ivs))
                cur, ivs = c, []
            if ivs and v0[k] <= ivs[-1][1] + 1e-12:
                ivs[-1] = (ivs[-1][0], max(ivs[-1][1], float(v1[k])))
            else:
                ivs.append((float(v0[k]), float(v1[k])))
        if cur is not None:
            S = self.surfaces[self.curve_surf[cur]]
            out.append((S.index, S.direction, float(self.curve_u[cur]), ivs))
        out.sort(key=lambda e: (e[0], e[1], e[2]))
        return out

    # --------------------------------------------------------------- evaluation helpers
    def eval_cs(self, cs, t):
        """Homogeneous world points ``(K, 4)`` of curve segments ``cs (K,)`` at local ``t (K,)``."""
        B = bernstein(self.degree, t)
        return np.einsum("kj,kjc->kc", B, self.cs_cp[cs])

    def eval_cs_deriv(self, cs, t):
        B = bernstein_deriv(self.degree, t)
        return np.einsum("kj,kjc->kc", B, self.cs_cp[cs])

    def points_normals(self, cs, t):
        """World points and unit normals ``(K, 3)`` on curve segments at local ``t``."""
        return patch_points_normals(self.patches, self.cs_patch[cs], self.cs_s[cs],
                                    _seg_to_patch_t(t))


def _seg_to_patch_t(t):
    return t


def patch_points_normals(patches, pid, s, t, _depth=0):
    """Points and unit normals ``(K, 3)`` of Bézier patches ``patches[pid]`` at local ``(s, t)``.

    Degenerate points (poles, collapsed edges) take the normal of a nearby interior point."""
    P = patches[pid]                                     # (K, p+1, q+1, 4)
    p, q = P.shape[1] - 1, P.shape[2] - 1
    Bs, dBs = bernstein(p, s), bernstein_deriv(p, s)
    Bt, dBt = bernstein(q, t), bernstein_deriv(q, t)
    T = np.einsum("kijc,kj->kic", P, Bt)
    Tv = np.einsum("kijc,kj->kic", P, dBt)
    H = np.einsum("ki,kic->kc", Bs, T)
    Hu = np.einsum("ki,kic->kc", dBs, T)
    Hv = np.einsum("ki,kic->kc", Bs, Tv)
    return _points_normals(H, Hu, Hv, lambda bad: (patches, pid[bad], s[bad], t[bad]), _depth)


def column_values(patches, tk):
    """Every patch ``(N, p+1, q+1, 4)`` contracted along v with the Bernstein basis and its
    derivative at ``tk (M,)``, component-major for :func:`segment_points_normals`: ``(T, Tv)``,
    each ``(p+1, 4, N, M)``.  (Polynomial patches keep their weight row too: the weight
    algebra of :func:`_normals_cm` is what makes a collapsed edge's derivative exactly 0.)"""
    N, p1, q1 = patches.shape[:3]
    C = 4
    Bt, dBt = bernstein(q1 - 1, tk), bernstein_deriv(q1 - 1, tk)   # (M, q+1)
    P = patches[..., :C].transpose(1, 3, 0, 2)                     # (p+1, C, N, q+1)
    T = np.zeros((p1, C, N, len(tk)))
    Tv = np.zeros((p1, C, N, len(tk)))
    for j in range(q1):       # 0 + Σ_j P_j B_j(t) in order, no fused products: a collapsed
        Pj = P[..., j, None]  # edge's derivative stays exactly 0 (its normal is re-made)
        T += Pj * Bt[:, j]
        Tv += Pj * dBt[:, j]
    return T, Tv                                                   # (p+1, C, N, M)


def segment_points_normals(patches, pid, s, tk, columns=None, chunk=4096):
    """:func:`patch_points_normals` at the points ``(s[k], tk[m])`` of every patch ``pid[k]``:
    ``(K·M, 3)`` points and normals, k-major (the same as ``patch_points_normals(patches,
    repeat(pid, M), repeat(s, M), tile(tk, K))`` up to rounding).  ``columns``:
    :func:`column_values` ``(patches, tk)`` (computed once per patch instead of per point).
    Component-major throughout: every coordinate of H, H_u, H_v a contiguous ``(k, M)`` block."""
    T_all, Tv_all = column_values(patches, tk) if columns is None else columns
    p1 = T_all.shape[0]
    K, M = pid.size, len(tk)
    Bs, dBs = bernstein(p1 - 1, s), bernstein_deriv(p1 - 1, s)     # (K, p+1)
    X = np.empty((K, M, 3))
    Nrm = np.empty((K, M, 3))
    bad = np.zeros((K, M), dtype=bool)
    for a in range(0, K, chunk):                 # in chunks: the gathered rows stay in cache
        sl = slice(a, a + chunk)
        T = T_all.take(pid[sl], axis=2)           # (p+1, C, k, M)
        Tv = Tv_all.take(pid[sl], axis=2)
        b, db = Bs[sl].T[:, None, :, None], dBs[sl].T[:, None, :, None]   # (p+1, 1, k, 1)
        H = (b * T).sum(axis=0)                   # (C, k, M)
        Hu = (db * T).sum(axis=0)
        Hv = (b * Tv).sum(axis=0)
        _normals_cm(H, Hu, Hv, X[sl], Nrm[sl], bad[sl])
    X, Nrm, bad = X.reshape(-1, 3), Nrm.reshape(-1, 3), bad.reshape(-1)
    if bad.any():                                 # degenerate: the normal of a nearby point
        k = np.flatnonzero(bad)
        ss, tt = s[k // M], tk[k % M]
        h = 1e-3
        _, n2 = patch_points_normals(patches, pid[k // M], np.where(ss < 0.5, ss + h, ss - h),
                                     np.where(tt < 0.5, tt + h, tt - h), 1)
        Nrm[k] = n2
    return X, Nrm


def _normals_cm(H, Hu, Hv, X, Nrm, bad):
    """:func:`_points_normals` component-major: ``H, Hu, Hv (4, k, M)`` -> points ``X (k, M,
    3)``, unit normals ``Nrm`` and the degenerate flags ``bad (k, M)``, written in place."""
    w, wu, wv = H[3], Hu[3], Hv[3]
    x = H[:3] / w
    xu = Hu[:3] * w - H[:3] * wu
    xv = Hv[:3] * w - H[:3] * wv
    n0 = xu[1] * xv[2] - xu[2] * xv[1]
    n1 = xu[2] * xv[0] - xu[0] * xv[2]
    n2 = xu[0] * xv[1] - xu[1] * xv[0]
    ln = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    ref = np.sqrt(((xu * xu).sum(axis=0)) * ((xv * xv).sum(axis=0)))
    bad[...] = ~(ln > 1e-9 * np.maximum(ref, 1e-300)) | ~(ln > 0)
    inv = 1.0 / np.where(ln > 0, ln, 1.0)
    for c, v in enumerate((n0, n1, n2)):
        Nrm[..., c] = v * inv
        X[..., c] = x[c]


def _points_normals(H, Hu, Hv, bad_args, _depth):
    """Points and unit normals ``(K, 3)`` from homogeneous patch points and their u, v
    derivatives ``(K, 4)``; the degenerate ones re-evaluated nearby (``bad_args(bad)`` ->
    their ``(patches, pid, s, t)``)."""
    w = H[:, 3:4]
    X = H[:, :3] / w
    xu = Hu[:, :3] * w - H[:, :3] * Hu[:, 3:4]
    xv = Hv[:, :3] * w - H[:, :3] * Hv[:, 3:4]
    n = np.cross(xu, xv)
    ln = vnorm(n, axis=1)
    ref = vnorm(xu, axis=1) * vnorm(xv, axis=1)
    bad = ~(ln > 1e-9 * np.maximum(ref, 1e-300)) | ~(ln > 0)
    if np.any(bad) and _depth < 3:
        h = 1e-3 * (10.0 ** _depth)
        patches, pid, s, t = bad_args(bad)
        s2 = np.where(s < 0.5, s + h, s - h)
        t2 = np.where(t < 0.5, t + h, t - h)
        _, n2 = patch_points_normals(patches, pid, s2, t2, _depth + 1)
        n[bad] = n2
        ln[bad] = 1.0
    n = n / np.where(ln > 0, ln, 1.0)[:, None]
    return X, n


def _hash_uniform(seed, a, b):
    """Deterministic uniform numbers in [0, 1) from integer keys (splitmix64 of the mix)."""
    with np.errstate(over="ignore"):
        x = (np.uint64(seed) ^ (a * np.uint64(0x9E3779B97F4A7C15))) + b * np.uint64(0xD1B54A32D192ED03)
        x = x + np.uint64(0x9E3779B97F4A7C15)
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        x = x ^ (x >> np.uint64(31))
    return (x >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


def psi_coefficients(X0, X1, dh, gap2, maxgap2=None):
    """Bernstein coefficients of ``Ψ̃`` (sign of ``Ψ = σ − gap² δ̂²``) per item, and the forcing flag.

    X0, X1 ``(n, r+1, 3)`` projected homogeneous control points ``[X, Y, W]`` of the two curves on
    one segment, dh ``(n, r+1)`` the coefficients of δ̂.  Returns ``(psi (n, D+1), force (n,))``:
    ``D = 2r`` when every ``W`` is 1 (polynomial curves, orthographic camera), else ``6r`` with
    ``Ψ̃ = ‖X0 W1 − X1 W0‖² − gap² δ̂² (W0 W1)²``.  ``force``: some coefficient of
    ``σ − maxgap2`` (times ``(W0W1)²``) is positive (the pair may be farther than ``max_gap``).
    (:func:`psi_cm` on the transposed arrays.)"""
    X0, X1, dh = (np.asarray(x, dtype=float) for x in (X0, X1, dh))
    pure = bool(np.all(X0[..., 2] == 1.0) and np.all(X1[..., 2] == 1.0))
    psi, force = psi_cm(X0.transpose(2, 1, 0), X1.transpose(2, 1, 0), dh.T, gap2, maxgap2, pure)
    return psi.T, force


def _scaled(c):
    """Scaled Bernstein coefficients ``C(d, i) c_i`` of ``c (d+1, ...)`` (coefficient axis 0)."""
    d = c.shape[0] - 1
    return c * bz.binomials(d).reshape((-1,) + (1,) * (c.ndim - 1))


def _conv(a, b):
    """Product of polynomials in scaled Bernstein form (``ã_i = C(m, i) a_i``: the product's
    scaled coefficients are the convolution ``Σ_{i+j=l} ã_i b̃_j``), coefficient axis 0:
    ``a (m+1, ...)``, ``b (n+1, ...)`` -> ``(m+n+1, ...)``."""
    if len(a) > len(b):
        a, b = b, a
    m, n = len(a) - 1, len(b) - 1
    out = np.zeros((m + n + 1,) + np.broadcast_shapes(a.shape[1:], b.shape[1:]))
    for i in range(m + 1):
        out[i:i + n + 1] += a[i] * b
    return out


def _square(a):
    """:func:`_conv` ``(a, a)`` by symmetry: ``(m+1, ...)`` -> ``(2m+1, ...)``."""
    m = len(a) - 1
    out = np.zeros((2 * m + 1,) + a.shape[1:])
    for i in range(m + 1):
        out[2 * i] += a[i] * a[i]
        if i < m:
            out[2 * i + 1:i + m + 1] += (2.0 * a[i]) * a[i + 1:]
    return out


@lru_cache(maxsize=None)
def _scaled_elevation(m, e):
    """``(m+e+1, m+1)``: scaled Bernstein coefficients of degree ``m`` times the scaled 1 of
    degree ``e`` (:func:`_conv` with ``C(e, j)``): ``T[l, i] = C(e, l − i)``."""
    T = np.zeros((m + e + 1, m + 1))
    c = bz.binomials(e)
    for i in range(m + 1):
        T[i:i + e + 1, i] = c
    T.setflags(write=False)
    return T


def psi_cm(X0, X1, dh, gap2, maxgap2=None, pure=False):
    """:func:`psi_coefficients` coefficient-major: X0, X1 ``(3, r+1, n)`` (``[X, Y, W]``), dh
    ``(r+1, n)``; ``pure``: every ``W`` is 1 (then ``D = 2r``).  Returns ``(psi (D+1, n),
    force (n,))``.  Products in scaled Bernstein form (convolutions), unscaled once at the end."""
    x0, y0, w0 = (_scaled(c) for c in X0)
    x1, y1, w1 = (_scaled(c) for c in X1)
    dh = _scaled(dh)
    r = X0.shape[1] - 1
    if pure:
        sig = _square(x0 - x1) + _square(y0 - y1)                    # degree 2r, scaled
        psi = (sig - gap2 * _square(dh)) / bz.binomials(2 * r)[:, None]
        force = (np.zeros(sig.shape[1], dtype=bool) if maxgap2 is None
                 else (sig / bz.binomials(2 * r)[:, None]).max(axis=0) > maxgap2)
        return psi, force
    num = _square(_conv(x0, w1) - _conv(x1, w0)) + _square(_conv(y0, w1) - _conv(y1, w0))  # 4r
    ww2 = _square(_conv(w0, w1))                                      # degree 4r, scaled
    # num times 1 of degree 2r (scaled: the binomials C(2r, j)), one matrix product
    psi = _scaled_elevation(4 * r, 2 * r) @ num
    psi -= gap2 * _conv(_square(dh), ww2)
    psi /= bz.binomials(6 * r)[:, None]
    force = (np.zeros(num.shape[1], dtype=bool) if maxgap2 is None
             else (num - maxgap2 * ww2).max(axis=0) > 0)              # signs as unscaled
    return psi, force


def cover(surfaces, page_matrix, delta_fn, gap, *, min_level=1, max_level=18, max_gap=None,
          noise=0.0, rng=None, root_depth=10, progress=None):
    """Algorithm 1 on a group of :class:`OrientedSurface` of equal degrees, breadth first.

    delta_fn(points (K,3), normals (K,3), surface_index (K,)) -> δ (K,) (positive; already scaled
    per object).  ``gap`` = ``2 ξ L`` page mm; ``max_gap`` page mm (None: no forcing by σ);
    ``noise`` amplitude of the multiplicative white noise on δ̂'s coefficients.

    Stages: :class:`_CoverStore` (patches, growing curve / segment stores),
    :func:`_boundary_pairs` (level 0), then per level :func:`_item_psi` (Ψ̃ on every item),
    :func:`_positive_parts` (where Ψ > 0, or forced), :func:`_middle_segments` (the inserted
    curves) and :func:`_children` (the next level's pairs and items)."""
    if not surfaces:
        raise InputError("no surfaces to cover.")
    p, q = surfaces[0].degrees
    for S in surfaces:
        if S.degrees != (p, q):
            raise InputError("cover() needs surfaces of equal degrees; group them first.")
    M = np.asarray(page_matrix, dtype=float)
    rng = rng if rng is not None else np.random.default_rng(0)
    noise_seed = np.uint64(int(rng.integers(0, 2 ** 63)))
    st = _CoverStore(surfaces, delta_fn, M)
    closed, pieces, pairs, items = _boundary_pairs(st, M)
    level = 0
    gap2 = float(gap) ** 2
    maxgap2 = None if max_gap is None else float(max_gap) ** 2
    n_items_total = 0
    while items["pair"].size and level < max_level:
        n_items_total += items["pair"].size
        if progress is not None:
            progress(level, items["pair"].size)
        items = _restricted_first(items)
        psi, force = _item_psi(st, items, M, gap2, maxgap2, noise, noise_seed)
        if level < min_level:
            force[:] = True
        if level == 0:
            force |= closed[pairs["surf"][items["pair"]]]
        pos_item, pa, pb = _positive_parts(psi, force, items, root_depth)
        if pos_item.size == 0:
            break
        cs_new, upairs, pinv, u01 = _middle_segments(st, pairs, items, pos_item, level)
        for store, v in zip(pieces, (cs_new, pa, pb)):
            store.append(v)
        pairs, items = _children(pairs, items, pos_item, pa, pb, upairs, pinv, u01, cs_new)
        level += 1
    return st.coverage(pieces, level, n_items_total)


class _CoverStore:
    """The patches of one :func:`cover` run and its growing stores: curves (surface, iso
    parameter u, level) and curve segments ("cs": curve, v-segment, patch, local u in the
    patch, homogeneous world control points ``CP (n_cs, r+1, 4)``, and ``Q (n_cs, 4, r+1)``:
    the projected control points ``[X, Y, W]`` by the page matrix ``M`` and δ at the Greville
    abscissae, coefficient rows, projected once per segment for every item that uses it).
    ``CP`` / ``Q`` live in buffers grown by doubling (no re-concatenation per level)."""

    def __init__(self, surfaces, delta_fn, M):
        p, q = surfaces[0].degrees
        r = max(q, 2)
        self.surfaces, self.delta_fn, self.p, self.r = list(surfaces), delta_fn, p, r
        self.nus = np.array([len(S.u_breaks) - 1 for S in surfaces])
        self.nvs = np.array([len(S.v_breaks) - 1 for S in surfaces])
        self.base = np.concatenate([[0], np.cumsum(self.nus * self.nvs)[:-1]]).astype(np.intp)
        self.patches = np.concatenate([S.patches.reshape(-1, p + 1, q + 1, 4) for S in surfaces])
        if r > q:                                         # elevate the v direction to degree r
            self.patches_r = np.einsum("uvjc,kj->uvkc", self.patches,
                                       bz.elevation_matrix(q, r - q))
        else:
            self.patches_r = self.patches
        self.UB = np.full((len(surfaces), self.nus.max() + 1), np.inf)
        for k, S in enumerate(surfaces):
            self.UB[k, :self.nus[k] + 1] = S.u_breaks
        self.scale = np.array([S.scale for S in surfaces])
        self.index = np.array([S.index for S in surfaces])
        self.tk = np.linspace(0.0, 1.0, r + 1)
        self.columns = None                       # column_values(patches, tk), made on first use
        self.cs = {"curve": [], "seg": [], "patch": [], "s": []}
        self.n_cs = 0
        self.curves = {"surf": [], "u": [], "level": []}
        self.n_curves = 0
        self.M = np.asarray(M, dtype=float)
        self._cp = np.empty((0, r + 1, 4))
        self._q = np.empty((0, 4, r + 1))

    @property
    def CP(self):
        return self._cp[:self.n_cs]

    @property
    def Q(self):
        return self._q[:self.n_cs]

    def _reserve(self, n):
        """Room for ``n`` more segments in the ``CP`` / ``Q`` buffers (capacity doubled)."""
        need = self.n_cs + n
        if need > self._cp.shape[0]:
            cap = max(need, 2 * self._cp.shape[0], 256)
            for name in ("_cp", "_q"):
                old = getattr(self, name)
                new = np.empty((cap,) + old.shape[1:])
                new[:self.n_cs] = old[:self.n_cs]
                setattr(self, name, new)

    def new_curves(self, surf, u, level):
        """Curves u ``(K,)`` on surfaces ``surf (K,)`` at ``level``; returns their indices."""
        k = self.n_curves
        self.curves["surf"].append(surf)
        self.curves["u"].append(u)
        self.curves["level"].append(np.full(surf.size, level))
        self.n_curves += surf.size
        return np.arange(k, k + surf.size)

    def new_cs(self, curve_ids, surf, u, seg):
        """Curve segments of curves at parameters u on v-segments seg; returns their indices."""
        K = surf.size
        if K == 0:
            return np.zeros(0, dtype=np.intp)
        p, r = self.p, self.r
        ubs = self.UB[surf]
        iu = np.clip((ubs <= u[:, None]).sum(axis=1) - 1, 0, self.nus[surf] - 1)
        a = ubs[np.arange(K), iu]
        b = ubs[np.arange(K), iu + 1]
        s = np.clip((u - a) / (b - a), 0.0, 1.0)
        pid = self.base[surf] + iu * self.nvs[surf] + seg
        cp = np.einsum("ki,kijc->kjc", bz.basis(p, s), self.patches_r[pid])
        # shader samples at the Greville abscissae k/r of the segment
        if self.columns is None:
            self.columns = column_values(self.patches, self.tk)
        X, Nrm = segment_points_normals(self.patches, pid, s, self.tk, self.columns)
        dl = np.asarray(self.delta_fn(X, Nrm, np.repeat(self.index[surf], r + 1)),
                        dtype=float).reshape(K, r + 1)
        for key, v in zip(("curve", "seg", "patch", "s"), (curve_ids, seg, pid, s)):
            self.cs[key].append(v)
        self._reserve(K)
        i0 = self.n_cs
        self._cp[i0:i0 + K] = cp
        q = self._q[i0:i0 + K]
        q[:, :3] = (cp.reshape(-1, 4) @ self.M.T).reshape(K, r + 1, 3).transpose(0, 2, 1)
        np.multiply(dl, self.scale[surf][:, None], out=q[:, 3])
        self.n_cs += K
        return np.arange(i0, i0 + K)

    def coverage(self, pieces, level, n_items):
        """The :class:`Coverage` of the run; pieces = (cs lists, a lists, b lists)."""
        cat = lambda key: np.concatenate(self.cs[key])
        return Coverage(
            surfaces=self.surfaces, degree=self.r, patches=self.patches,
            curve_surf=np.concatenate(self.curves["surf"]).astype(np.intp),
            curve_u=np.concatenate(self.curves["u"]),
            curve_level=np.concatenate(self.curves["level"]),
            cs_curve=cat("curve").astype(np.intp), cs_seg=cat("seg").astype(np.intp),
            cs_patch=cat("patch").astype(np.intp), cs_s=cat("s"), cs_cp=self.CP,
            piece_cs=np.concatenate(pieces[0]).astype(np.intp),
            piece_a=np.concatenate(pieces[1]), piece_b=np.concatenate(pieces[2]),
            stats={"levels": level, "items": int(n_items)},
        )


def _boundary_pairs(st, M):
    """Level 0: the boundary curves ``u = u_lo, u_hi`` of every surface and their segments.
    Returns (closed (nS,) surfaces whose two boundary curves coincide on the page, pieces
    ([cs], [a], [b]) drawn so far, pairs {surf, u0, u1} (nS,), items {pair, seg, cs0, cs1, a, b}
    one per (pair, v-segment) over the whole segment)."""
    nS = len(st.surfaces)
    sidx = np.arange(nS)
    u_lo = st.UB[sidx, 0]
    u_hi = st.UB[sidx, st.nus]
    c0 = st.new_curves(sidx, u_lo, 0)
    c1 = st.new_curves(sidx, u_hi, 0)
    seg_surf = np.repeat(sidx, st.nvs)
    seg_j = np.concatenate([np.arange(n) for n in st.nvs]).astype(np.intp)
    cs0 = st.new_cs(c0[seg_surf], seg_surf, u_lo[seg_surf], seg_j)
    cs1 = st.new_cs(c1[seg_surf], seg_surf, u_hi[seg_surf], seg_j)
    # closed in the hatching parameter: C0 == C1 (projected)
    XY0 = st.CP[cs0] @ M.T
    XY1 = st.CP[cs1] @ M.T
    dist = np.abs(XY0 - XY1).max(axis=(1, 2))
    closed_seg = dist <= 1e-9 * max(1.0, float(np.abs(XY0).max()))
    closed = np.ones(nS, dtype=bool)
    np.logical_and.at(closed, seg_surf, closed_seg)
    n_open = int((~closed[seg_surf]).sum())
    pieces = ([cs0, cs1[~closed[seg_surf]]], [np.zeros(cs0.size), np.zeros(n_open)],
              [np.ones(cs0.size), np.ones(n_open)])
    pairs = {"surf": sidx.copy(), "u0": u_lo.copy(), "u1": u_hi.copy()}
    items = {"pair": seg_surf.copy(), "seg": seg_j.copy(), "cs0": cs0, "cs1": cs1,
             "a": np.zeros(seg_j.size), "b": np.ones(seg_j.size)}
    return closed, pieces, pairs, items


def _item_psi(st, items, M, gap2, maxgap2, noise, noise_seed, chunk=4096):
    """Ψ̃ coefficients ``(D+1, n)`` (coefficient-major) and forcing flags ``(n,)`` of every item
    (:func:`psi_cm`): the pair's two projected segments and δ̂ (``st.Q``) restricted to the
    item's interval ``[a, b]``; in chunks of ``chunk`` items (the temporaries stay in cache).
    The items come restricted ones first (:func:`_restricted_first`): a chunk restricts one
    leading block of its columns in place."""
    r = st.r
    cs0, cs1, a, b = items["cs0"], items["cs1"], items["a"], items["b"]
    n = cs0.size
    fac = None
    if noise > 0:
        # white noise on δ̂'s B-spline coefficients, one value per (pair, coefficient): the
        # coefficients shared by neighbouring segments get the same value (δ̂ stays C0)
        node = items["seg"][:, None].astype(np.uint64) * np.uint64(r) + np.arange(r + 1, dtype=np.uint64)
        u01 = _hash_uniform(noise_seed, items["pair"].astype(np.uint64)[:, None], node)
        fac = 1.0 + noise * (2.0 * u01 - 1.0)
    # every W is 1 (polynomial curves seen by an orthographic camera): Ψ̃ of degree 2r
    pure = bool(np.all(M[2, :3] == 0) and M[2, 3] == 1.0 and np.all(st.Q[cs0, 2] == 1.0)
                and np.all(st.Q[cs1, 2] == 1.0))
    psi = np.empty(((2 if pure else 6) * r + 1, n))
    force = np.empty(n, dtype=bool)
    n_restricted = int(np.count_nonzero((a > 0) | (b < 1)))
    Q = st.Q
    for k0 in range(0, n, chunk):
        sl = slice(k0, k0 + chunk)
        G0, G1 = Q[cs0[sl]], Q[cs1[sl]]                              # (k, 4, r+1)
        k = G0.shape[0]
        S = np.empty((7, r + 1, k))             # projected [X, Y, W] of both curves, then δ̂
        S[0:3] = G0[:, :3].transpose(1, 2, 0)
        S[3:6] = G1[:, :3].transpose(1, 2, 0)
        dh = 0.5 * (G0[:, 3] + G1[:, 3])                              # δ̂ of the pair (line (1))
        if fac is not None:
            dh *= fac[sl]
        S[6] = dh.T
        m = min(max(n_restricted - k0, 0), k)
        if m:
            S[:, :, :m] = restrict_cm(S[:, :, :m], a[k0:k0 + m], b[k0:k0 + m])
        psi[:, sl], force[sl] = psi_cm(S[0:3], S[3:6], S[6], gap2, maxgap2, pure)
    return psi, force


def _restricted_first(items):
    """The items reordered (stably) with those of a proper sub-interval ``[a, b] ≠ [0, 1]``
    first.  The order of items changes nothing downstream: curves and segments are made per
    distinct (pair, segment), pieces are sorted before sampling."""
    whole = (items["a"] <= 0) & (items["b"] >= 1)
    if not whole.any() or whole.all():
        return items
    order = np.argsort(whole, kind="stable")
    return {k: v[order] for k, v in items.items()}


def restrict_cm(c, a, b):
    """Coordinate-major curves ``c (dim, d+1, k)`` restricted to ``[a_k, b_k]`` (``0 ≤ a < b ≤
    1``), reparametrised to [0, 1]: de Casteljau at ``b`` (the left part), then at ``a / b`` (the
    right part of that); convex combinations only."""
    d = c.shape[1] - 1
    left = np.empty_like(c)
    left[:, 0] = c[:, 0]
    # each level q0 + b (q1 - q0) computed in place in the difference (the same three roundings
    # in the same order, one temporary per level instead of three)
    q = c
    for r in range(1, d + 1):
        lo = q[:, :-1]
        q = np.subtract(q[:, 1:], lo)
        q *= b
        q += lo
        left[:, r] = q[:, 0]
    t = a / b
    out = np.empty_like(c)
    out[:, d] = left[:, d]
    q = left
    for r in range(1, d + 1):
        lo = q[:, :-1]
        q = np.subtract(q[:, 1:], lo)
        q *= t
        q += lo
        out[:, d - r] = q[:, -1]
    return out


def _positive_parts(psi, force, items, root_depth):
    """Sub-intervals of the items where Ψ > 0 (the whole item where forced), in the items'
    segment parameters: (item (K,), a (K,), b (K,)); slivers shorter than 1e-7 dropped."""
    fi = np.nonzero(force)[0]
    nf = np.nonzero(~force)[0]
    k, lo, hi = positive_intervals_cm(psi[:, nf], depth=root_depth)
    pos_item = np.concatenate([fi, nf[k]])
    pos_lo = np.concatenate([np.zeros(fi.size), lo])
    pos_hi = np.concatenate([np.ones(fi.size), hi])
    it_a, it_b = items["a"][pos_item], items["b"][pos_item]
    span = it_b - it_a
    pa = it_a + span * pos_lo
    pb = it_a + span * pos_hi
    ok = pb - pa > 1e-7
    return pos_item[ok], pa[ok], pb[ok]


def _middle_segments(st, pairs, items, pos_item, level):
    """Insert ``C01 = S((u0+u1)/2, v)`` for every pair with a positive part, one new curve
    segment per (pair, v-segment). Returns (new segment of every positive part (K,), the
    distinct pairs (P,), pair of every part in them (K,), their middle parameters (P,))."""
    ppair = items["pair"][pos_item]
    upairs, pinv = np.unique(ppair, return_inverse=True)
    u01 = 0.5 * (pairs["u0"][upairs] + pairs["u1"][upairs])
    cnew = st.new_curves(pairs["surf"][upairs], u01, level + 1)
    key = ppair.astype(np.int64) * (int(st.nvs.max()) + 1) + items["seg"][pos_item]
    ukey, kinv = np.unique(key, return_inverse=True)
    first = np.zeros(ukey.size, dtype=np.intp)
    first[kinv] = np.arange(key.size)
    fpair_local = pinv[first]
    csn = st.new_cs(cnew[fpair_local], pairs["surf"][upairs][fpair_local], u01[fpair_local],
                    items["seg"][pos_item][first])
    return csn[kinv], upairs, pinv, u01


def _children(pairs, items, pos_item, pa, pb, upairs, pinv, u01, cs_new):
    """The next level: pairs (u0, u01) and (u01, u1) of every split pair appended, items the
    two halves of every positive part."""
    npair = pairs["surf"].size
    nu_ = upairs.size
    left_ids = npair + np.arange(nu_)
    right_ids = npair + nu_ + np.arange(nu_)
    surf, u0, u1 = pairs["surf"], pairs["u0"], pairs["u1"]
    pairs = {"surf": np.concatenate([surf, surf[upairs], surf[upairs]]),
             "u0": np.concatenate([u0, u0[upairs], u01]),
             "u1": np.concatenate([u1, u01, u1[upairs]])}
    items = {"pair": np.concatenate([left_ids[pinv], right_ids[pinv]]),
             "seg": np.tile(items["seg"][pos_item], 2),
             "cs0": np.concatenate([items["cs0"][pos_item], cs_new]),
             "cs1": np.concatenate([cs_new, items["cs1"][pos_item]]),
             "a": np.tile(pa, 2), "b": np.tile(pb, 2)}
    return pairs, items
