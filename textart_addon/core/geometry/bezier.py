"""Bézier toolbox: stateless, vectorised kernels over batches of equal-degree Bézier curves.

Conventions
-----------
* A batch of Bézier curves of degree ``d`` in ``dim`` dimensions is an array ``(..., d+1, dim)``:
  any number of leading batch axes, the control-point axis second to last, coordinates last.
  Scalar polynomials are ``(..., d+1, 1)`` (or ``(..., d+1)`` where a function says so).
* Homogeneous (rational) curves are simply ``dim = 4`` (or 3 in the page plane) arrays whose last
  coordinate is the weight; every kernel here is linear or bilinear, so it applies unchanged.
* Parameters live in ``[0, 1]``. Say *degree*, never "order".

Kernels
-------
Basis: ``basis_rows`` (list form, for row-by-row products), ``basis`` / ``basis_derivative`` (any
parameter shape), ``bernstein_matrix`` (``(T, d+1)``). Evaluation: ``evaluate`` (many parameters
per batch), ``de_casteljau`` (one parameter per curve). Restriction: ``subdivide``, ``segment``
(restriction to ``[a, b]`` by blossoming), ``split_at``. Algebra: ``elevate`` /
``elevation_matrix``, ``product`` / ``product_matrix``, ``squared_norm`` (``||E||^2`` of a
coordinate-major batch), ``add``, ``derivative``, ``power_to_bernstein`` /
``bernstein_to_power``. Roots: ``roots`` (real roots in ``[0, 1]`` of ``c(t) = k`` for degree 1-3,
the paper's Eq. 4.3) and ``coordinate_bounds`` (exact extremes of low-degree curves).

Scalar polynomials stored with the coefficients on the *last* axis ``(..., d+1)`` (the hatch
coverage's Ψ, σ, δ̂) use the same kernels with ``axis=-1`` (``product``, ``elevate``) or a
trailing unit axis (``segment(c[..., None], a, b)[..., 0]``).

This is the project's one Bernstein / Bézier toolbox: composition (``geometry/compose.py``), the
hatch coverage (``styles/hatch``), the text style and the writers use these kernels rather than
their own copies.
"""
from __future__ import annotations

from functools import lru_cache
from math import comb

import numpy as np

from ..errors import GeometryError

__all__ = [
    "binomials", "basis_rows", "basis", "basis_derivative", "bernstein_matrix", "evaluate",
    "de_casteljau", "subdivide", "segment", "split_at", "elevation_matrix", "elevate",
    "product_matrix", "product", "squared_norm", "add", "derivative",
    "power_to_bernstein", "bernstein_to_power", "roots", "coordinate_bounds",
]

_EPS = np.finfo(float).eps


# ----------------------------------------------------------------------------- helpers
@lru_cache(maxsize=None)
def _binom_row(n):
    r = np.array([comb(n, i) for i in range(n + 1)], dtype=float)
    r.setflags(write=False)
    return r


def binomials(n):
    """Binomial coefficients ``C(n, i)``, ``i = 0..n``: read-only array ``(n+1,)``."""
    return _binom_row(int(n))


def _ctrl(ctrl, what="Bézier control points", min_ndim=2):
    c = np.asarray(ctrl, dtype=float)
    if c.ndim < min_ndim:
        raise GeometryError(f"{what} must have shape (..., degree+1, dim), got shape {c.shape}")
    if c.shape[-2] < 1:
        raise GeometryError(f"{what} need at least one control point, got none")
    return c


# ----------------------------------------------------------------------------- basis / evaluation
def basis_rows(degree, x):
    """Bernstein basis values as a list of ``degree+1`` arrays, each shaped like ``x``:
    ``[B_0^d(x), ..., B_d^d(x)]`` (basis-major; the form the composition kernel multiplies
    row by row). Powers by repeated products (exact ``0**0 = 1``)."""
    d = int(degree)
    if d < 0:
        raise GeometryError(f"degree must be >= 0, got {degree}")
    x = np.asarray(x, dtype=float)
    y = 1.0 - x
    if d == 0:
        return [np.ones_like(x)]
    if d == 1:
        return [y, x]
    if d == 2:
        return [y * y, 2.0 * x * y, x * x]
    if d == 3:
        x2 = x * x
        y2 = y * y
        return [y2 * y, 3.0 * x * y2, 3.0 * x2 * y, x2 * x]
    xp, yp = [None, x], [None, y]
    for _ in range(2, d + 1):
        xp.append(xp[-1] * x)
        yp.append(yp[-1] * y)
    c = binomials(d)
    return [yp[d]] + [c[i] * xp[i] * yp[d - i] for i in range(1, d)] + [xp[d]]


def basis(degree, t):
    """Bernstein basis values ``B_i^degree(t)``: t any shape ``(...)`` -> ``(..., degree+1)``."""
    t = np.asarray(t, dtype=float)
    out = np.empty(t.shape + (int(degree) + 1,))
    for i, b in enumerate(basis_rows(degree, t)):
        out[..., i] = b
    return out


def basis_derivative(degree, t):
    """Derivatives ``d/dt B_i^degree(t)``: t any shape ``(...)`` -> ``(..., degree+1)``
    (``d (B_{i-1}^{d-1} - B_i^{d-1})``; zero for degree 0)."""
    d = int(degree)
    t = np.asarray(t, dtype=float)
    out = np.zeros(t.shape + (d + 1,))
    if d == 0:
        return out
    b = d * basis(d - 1, t)
    out[..., 1:] += b
    out[..., :-1] -= b
    return out


def bernstein_matrix(degree, t):
    """Bernstein basis values ``B_i^degree(t_j)``: t ``(T,)`` (or scalar) -> ``(T, degree+1)``."""
    return basis(degree, np.atleast_1d(np.asarray(t, dtype=float)).ravel())


def evaluate(ctrl, t):
    """Evaluate every curve of a batch at the same parameters.

    ctrl ``(..., d+1, dim)``, t ``(T,)`` -> ``(..., T, dim)`` (t scalar -> ``(..., dim)``).
    Uses the Bernstein matrix (one matmul); stable for t in [0, 1].
    """
    c = _ctrl(ctrl)
    scalar = np.ndim(t) == 0
    B = bernstein_matrix(c.shape[-2] - 1, t)
    out = np.matmul(B, c)
    return out[..., 0, :] if scalar else out


def de_casteljau(ctrl, t):
    """Evaluate curve ``i`` at its own parameter by de Casteljau's algorithm.

    ctrl ``(..., d+1, dim)``, t broadcastable to ``(...)`` -> ``(..., dim)``.
    """
    c = _ctrl(ctrl)
    t = np.asarray(t, dtype=float)[..., None, None]
    while c.shape[-2] > 1:
        c = c[..., :-1, :] + t * (c[..., 1:, :] - c[..., :-1, :])
    return c[..., 0, :]


def subdivide(ctrl, t=0.5):
    """Split each curve at its parameter ``t`` (broadcast to the batch shape).

    ctrl ``(..., d+1, dim)`` -> ``(left, right)``, each ``(..., d+1, dim)``; left covers
    ``[0, t]`` and right ``[t, 1]``, both reparametrised to ``[0, 1]``. A scalar polynomial
    ``(..., d+1)`` is split as ``subdivide(c[..., None])``; a coordinate-major batch
    ``(dim, d+1, K)`` as it is (its last axis is then the "coordinate").
    """
    c = _ctrl(ctrl)
    d = c.shape[-2] - 1
    t = np.asarray(t, dtype=float)[..., None, None]
    left = np.empty(np.broadcast_shapes(c.shape, t.shape))
    right = np.empty_like(left)
    left[..., 0, :] = c[..., 0, :]
    right[..., d, :] = c[..., d, :]
    half = t.ndim == 2 and t.item() == 0.5
    for r in range(1, d + 1):
        if half:                                              # midpoints: one add, one scale
            c = 0.5 * (c[..., :-1, :] + c[..., 1:, :])
        else:
            c = c[..., :-1, :] + t * (c[..., 1:, :] - c[..., :-1, :])
        left[..., r, :] = c[..., 0, :]
        right[..., d - r, :] = c[..., -1, :]
    return left, right


def segment(ctrl, a, b):
    """Control points of the restriction of each curve to ``[a, b]`` (reparametrised to [0, 1]).

    ctrl ``(..., d+1, dim)``; a, b broadcastable to ``(...)``. Returns ``(..., d+1, dim)``.
    Point ``i`` is the blossom ``f(a, ..., a, b, ..., b)`` with ``d - i`` a's and ``i`` b's,
    evaluated by de Casteljau with level-dependent parameters (convex combinations for
    ``0 <= a, b <= 1``, hence stable; ``a > b`` reverses the direction).
    """
    c = _ctrl(ctrl)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if c.ndim == 3 and a.shape == c.shape[:1] and b.shape == c.shape[:1]:
        return _segment_batch(c, a, b)
    return _segment_blossom(c, a, b)


def _segment_blossom(c, a, b):
    """:func:`segment` for any broadcastable shapes: all ``d + 1`` points in one
    ``(..., d+1, d+1, dim)`` de Casteljau array."""
    d = c.shape[-2] - 1
    a = a[..., None, None, None]
    b = b[..., None, None, None]
    i = np.arange(d + 1)[:, None, None]
    q = c[..., None, :, :]                                   # (..., 1, d+1, dim) -> (..., d+1, ., dim)
    for r in range(1, d + 1):
        tr = np.where(r <= d - i, a, b)                      # (..., d+1, 1, 1)
        q = q[..., :-1, :] + tr * (q[..., 1:, :] - q[..., :-1, :])
    return q[..., 0, :]


def _segment_batch(c, a, b):
    """:func:`segment` of a batch ``c (N, d+1, dim)``, ``a, b (N,)``, number for number with
    :func:`_segment_blossom`: point ``i`` is de Casteljau run ``d - i`` levels with ``a`` and then
    ``i`` levels with ``b`` -- the same steps ``q[j] + t (q[j+1] - q[j])`` on the same values --
    but the levels of ``a`` are shared by every point and the work is coefficient-major
    (``(d+1, dim, N)``: long contiguous rows).  About 3× faster for cubics."""
    d = c.shape[1] - 1
    q = np.ascontiguousarray(c.transpose(1, 2, 0))      # (d+1, dim, N)
    out = np.empty_like(q)
    levels = [q]                                          # levels[k]: k de Casteljau steps with a
    for r in range(d):
        q = q[:-1] + a * (q[1:] - q[:-1])
        levels.append(q)
    for i in range(d + 1):
        q = levels[d - i]                                 # (i+1, dim, N)
        for r in range(i):
            q = q[:-1] + b * (q[1:] - q[:-1])
        out[i] = q[0]
    return np.ascontiguousarray(out.transpose(2, 0, 1))


def split_at(ctrl, ts):
    """Split curves at the sorted parameters ``ts`` ``(K,)`` in (0, 1).

    ctrl ``(..., d+1, dim)`` -> ``(..., K+1, d+1, dim)`` consecutive pieces.
    """
    c = _ctrl(ctrl)
    ts = np.asarray(ts, dtype=float).ravel()
    if ts.size and (np.any(np.diff(ts) < 0) or ts[0] < 0 or ts[-1] > 1):
        raise GeometryError("split parameters must be sorted and lie in [0, 1]")
    edges = np.concatenate([[0.0], ts, [1.0]])
    return segment(c[..., None, :, :], edges[:-1], edges[1:])


# ----------------------------------------------------------------------------- algebra
@lru_cache(maxsize=None)
def _elev(d, r):
    E = np.zeros((d + r + 1, d + 1))
    for j in range(d + r + 1):
        for i in range(max(0, j - r), min(d, j) + 1):
            E[j, i] = comb(d, i) * comb(r, j - i) / comb(d + r, j)
    E.setflags(write=False)
    return E


def elevation_matrix(degree, r=1):
    """Matrix ``(degree+r+1, degree+1)`` mapping degree-``degree`` control points to degree+r."""
    if int(r) != r or r < 0:
        raise GeometryError(f"degree elevation needs r >= 0, got {r}")
    return _elev(int(degree), int(r))


def elevate(ctrl, r=1, axis=-2):
    """Raise the degree of every curve by ``r``: ``(..., d+1, dim)`` -> ``(..., d+r+1, dim)``.

    ``axis=-1`` elevates scalar polynomials ``(..., d+1)`` -> ``(..., d+r+1)``."""
    c = np.asarray(ctrl, dtype=float) if axis == -1 else _ctrl(ctrl)
    if r == 0:
        return c.copy()
    E = elevation_matrix(c.shape[axis] - 1, r)
    return c @ E.T if axis == -1 else np.matmul(E, c)


@lru_cache(maxsize=None)
def _prod(m, n):
    T = np.zeros((m + 1, n + 1, m + n + 1))
    for i in range(m + 1):
        for j in range(n + 1):
            T[i, j, i + j] = comb(m, i) * comb(n, j) / comb(m + n, i + j)
    T = T.reshape((m + 1) * (n + 1), m + n + 1)
    T.setflags(write=False)
    return T


def product_matrix(m, n):
    """Matrix ``((m+1)(n+1), m+n+1)`` mapping the flattened outer product ``a_i b_j`` of two
    Bernstein coefficient vectors (degrees m, n) to the coefficients of their product."""
    return _prod(int(m), int(n))


def product(a, b, axis=-2):
    """Product of Bézier polynomials in Bernstein form (exact).

    a ``(..., m+1, da)``, b ``(..., n+1, db)`` with broadcastable batch axes and coordinate axes
    (e.g. a scalar ``(..., m+1, 1)`` times a homogeneous ``(..., n+1, 4)``); returns
    ``(..., m+n+1, dim)`` with ``c_l = sum_{i+j=l} C(m,i) C(n,j) / C(m+n,l) a_i b_j``.
    ``axis=-1``: scalar polynomials a ``(..., m+1)``, b ``(..., n+1)`` -> ``(..., m+n+1)``, as
    one matmul of the outer product with :func:`product_matrix` (the faster form for many short
    scalar polynomials); point batches are summed coefficient by coefficient in scaled form
    (contiguous coefficient-major slices, the faster form there).
    """
    if axis == -1:
        A, B = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        m, n = A.shape[-1] - 1, B.shape[-1] - 1
        outer = A[..., :, None] * B[..., None, :]                # (..., m+1, n+1)
        return outer.reshape(outer.shape[:-2] + ((m + 1) * (n + 1),)) @ _prod(m, n)
    a = _ctrl(a)
    b = _ctrl(b)
    m, n = a.shape[-2] - 1, b.shape[-2] - 1
    as_ = np.moveaxis(a * binomials(m)[:, None], -2, 0)          # (m+1, ..., da)
    bs = np.moveaxis(b * binomials(n)[:, None], -2, 0)           # (n+1, ..., db)
    shape = (m + n + 1,) + np.broadcast_shapes(as_.shape[1:], bs.shape[1:])
    out = np.zeros(shape)                                        # coefficient-major: contiguous slices
    if m <= n:
        for i in range(m + 1):
            out[i:i + n + 1] += as_[i] * bs
    else:
        for j in range(n + 1):
            out[j:j + m + 1] += bs[j] * as_
    out /= binomials(m + n).reshape((-1,) + (1,) * (out.ndim - 1))
    return np.moveaxis(out, 0, -2)


def squared_norm(E):
    """Bernstein coefficients of ``||E(s)||^2``, coordinate-major: E ``(dim, n+1, ...)`` ->
    ``(2n+1, ...)`` (any trailing batch axes, typically ``(K,)``).

    The product of :func:`product` summed over the coordinates, in scaled-Bernstein form
    (``c_l = sum_{i+j=l} C(n,i) C(n,j) E_i.E_j / C(2n,l)``) using the symmetry i <-> j; every
    slice is contiguous for a contiguous E."""
    D, n1 = E.shape[:2]
    n = n1 - 1
    bc = (slice(None),) + (None,) * (E.ndim - 2)
    X = E * binomials(n)[bc]                                          # (dim, n+1, ...)
    out = np.zeros((2 * n + 1,) + E.shape[2:])
    tmp = np.empty((n + 1,) + E.shape[2:])
    for i in range(n + 1):
        t = tmp[:n + 1 - i]
        np.multiply(X[0, i:i + 1], X[0, i:], out=t)
        for c in range(1, D):
            t += X[c, i:i + 1] * X[c, i:]
        t[1:] *= 2.0
        out[2 * i:i + n + 1] += t
    out /= binomials(2 * n)[bc]
    return out


def add(a, b):
    """Sum of two Bézier batches, elevating the lower degree: result degree ``max(m, n)``."""
    a = _ctrl(a)
    b = _ctrl(b)
    m, n = a.shape[-2] - 1, b.shape[-2] - 1
    if m < n:
        a = elevate(a, n - m)
    elif n < m:
        b = elevate(b, m - n)
    return a + b


def derivative(ctrl, order=1):
    """Hodograph: ``(..., d+1, dim)`` -> ``(..., d, dim)`` control points of ``dC/dt``
    (``d (P_{i+1} - P_i)``); applied ``order`` times. A degree-0 curve gives a zero degree-0 curve."""
    c = _ctrl(ctrl)
    for _ in range(int(order)):
        d = c.shape[-2] - 1
        if d == 0:
            return np.zeros_like(c)
        c = d * np.diff(c, axis=-2)
    return c


@lru_cache(maxsize=None)
def _p2b(d):
    M = np.zeros((d + 1, d + 1))       # b = M @ a
    for i in range(d + 1):
        for j in range(i + 1):
            M[i, j] = comb(i, j) / comb(d, j)
    Minv = np.zeros((d + 1, d + 1))    # a = Minv @ b
    for j in range(d + 1):
        for i in range(j + 1):
            Minv[j, i] = comb(d, j) * comb(j, i) * (-1) ** (j - i)
    M.setflags(write=False)
    Minv.setflags(write=False)
    return M, Minv


def power_to_bernstein(coeffs):
    """Power-basis coefficients ``a_j`` of ``sum_j a_j t^j`` ``(..., d+1, dim)`` -> Bernstein."""
    c = _ctrl(coeffs)
    return np.matmul(_p2b(c.shape[-2] - 1)[0], c)


def bernstein_to_power(ctrl):
    """Bernstein control points ``(..., d+1, dim)`` -> power-basis coefficients ``a_j``."""
    c = _ctrl(ctrl)
    return np.matmul(_p2b(c.shape[-2] - 1)[1], c)


# ----------------------------------------------------------------------------- roots (Eq. 4.3)
def _scalar_eval(b, t):
    """Scalar Béziers b ``(M, d+1)`` at t ``(M,)`` -> value, derivative (de Casteljau)."""
    c = b
    d = b.shape[1] - 1
    tt = t[:, None]
    while c.shape[1] > 2:
        c = c[:, :-1] + tt * (c[:, 1:] - c[:, :-1])
    if d == 0:
        return c[:, 0], np.zeros_like(t)
    f = c[:, 0] + t * (c[:, 1] - c[:, 0])
    return f, d * (c[:, 1] - c[:, 0])


def _critical_points(b):
    """Roots in (0, 1) of the derivative of scalar Béziers b ``(M, d+1)``, d <= 3: ``(M, 2)``
    (NaN where absent)."""
    M, n1 = b.shape
    d = n1 - 1
    out = np.full((M, 2), np.nan)
    if d <= 1:
        return out
    q = np.diff(b, axis=1)          # derivative / d in Bernstein form, degree d-1
    scale = np.abs(q).max(axis=1)
    scale = np.where(scale > 0, scale, 1.0)
    if d == 2:
        den = q[:, 0] - q[:, 1]
        ok = (q[:, 0] * q[:, 1] < 0) & (den != 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[:, 0] = np.where(ok, q[:, 0] / den, np.nan)
        return out
    # d == 3: quadratic q0 B0 + q1 B1 + q2 B2 in power form A t^2 + B t + C
    q0, q1, q2 = q[:, 0] / scale, q[:, 1] / scale, q[:, 2] / scale
    A = q0 - 2 * q1 + q2
    B = 2 * (q1 - q0)
    C = q0
    with np.errstate(divide="ignore", invalid="ignore"):
        lin = np.abs(A) <= 64 * _EPS
        disc = B * B - 4 * A * C
        disc = np.where((disc < 0) & (disc > -64 * _EPS), 0.0, disc)
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        qq = -0.5 * (B + np.where(B >= 0, 1.0, -1.0) * sq)
        r1 = np.where(qq != 0, qq / A, -B / (2 * A))
        r2 = np.where(qq != 0, C / qq, -B / (2 * A))
        rl = np.where(B != 0, -C / B, np.nan)
        r1 = np.where(lin, rl, r1)
        r2 = np.where(lin, np.nan, r2)
    r = np.sort(np.stack([r1, r2], axis=1), axis=1)
    r[~((r > 0) & (r < 1))] = np.nan
    return np.sort(r, axis=1)


def roots(coeffs, k=0.0, *, merge=1e-7):
    """Real roots in ``[0, 1]`` of ``c(t) = k`` for scalar Béziers of degree 1-3 (Eq. 4.3).

    coeffs ``(..., d+1)`` Bernstein coefficients, k broadcastable to ``(...)``.
    Returns ``(..., d)`` sorted roots padded with NaN.

    Method: the derivative's roots (a linear or quadratic equation, solved analytically with the
    cancellation-free formula and a linear fallback when the leading coefficient vanishes) cut
    ``[0, 1]`` into at most three monotone intervals; each interval with a sign change holds
    exactly one root, polished by bracketed Newton (bisection safeguard) to full precision, which
    keeps it robust when leading coefficients are nearly zero. Critical points where
    ``|c - k|`` is at rounding level are tangencies (double roots) and are reported once; roots
    closer than ``merge`` are merged. A polynomial identically equal to ``k`` (a curve lying on
    the knot line) has no isolated roots and gives none.
    """
    c = np.asarray(coeffs, dtype=float)
    if c.ndim < 1 or not 2 <= c.shape[-1] <= 4:
        raise GeometryError(
            f"roots() handles scalar Béziers of degree 1 to 3 (2 to 4 coefficients), "
            f"got {c.shape[-1] if c.ndim else 0} coefficients")
    batch = np.broadcast_shapes(c.shape[:-1], np.shape(k))
    d = c.shape[-1] - 1
    b = (np.broadcast_to(c, batch + (d + 1,)) -
         np.broadcast_to(np.asarray(k, dtype=float), batch)[..., None]).reshape(-1, d + 1)
    M = b.shape[0]
    mag = np.maximum(np.abs(b).max(axis=1), np.abs(np.broadcast_to(k, batch)).ravel())
    ftol = 16 * _EPS * np.where(mag > 0, mag, 1.0)
    flat = np.abs(b).max(axis=1) <= ftol
    crit = _critical_points(b)                                       # (M, 2)
    knots_ = np.concatenate([np.zeros((M, 1)), crit, np.ones((M, 1))], axis=1)
    knots_ = np.sort(knots_, axis=1)                                  # NaN to the end
    nfin = np.isfinite(knots_)
    # fill NaN with 1 so that empty intervals [1, 1] appear
    knots_ = np.where(nfin, knots_, 1.0)
    lo, hi = knots_[:, :-1], knots_[:, 1:]                            # (M, 3)
    flo = _scalar_eval(np.repeat(b, 3, axis=0), lo.ravel())[0].reshape(M, 3)
    fhi = _scalar_eval(np.repeat(b, 3, axis=0), hi.ravel())[0].reshape(M, 3)
    res = np.full((M, 3 + 4), np.nan)
    # endpoint / tangency roots: knot values where |f| is at rounding level
    fk = np.concatenate([flo, fhi[:, -1:]], axis=1)                   # (M, 4)
    at = (np.abs(fk) <= ftol[:, None]) & ~flat[:, None]
    res[:, 3:] = np.where(at, knots_, np.nan)
    # bracketed roots strictly inside intervals
    br = (np.sign(flo) * np.sign(fhi) < 0) & (hi > lo) & ~at[:, :3] & ~at[:, 1:]
    mi, ji = np.nonzero(br)
    if mi.size:
        bb = b[mi]
        a_, z_ = lo[mi, ji].copy(), hi[mi, ji].copy()
        fa = flo[mi, ji]
        # regula falsi start
        fz = fhi[mi, ji]
        x = a_ - fa * (z_ - a_) / (fz - fa)
        x = np.where((x > a_) & (x < z_), x, 0.5 * (a_ + z_))
        act = np.arange(x.size)              # active set: unconverged brackets only
        for _ in range(60):
            xa, aa, za, faa = x[act], a_[act], z_[act], fa[act]
            fx, dfx = _scalar_eval(bb[act], xa)
            same = np.sign(fx) == np.sign(faa)
            aa = np.where(same, xa, aa)
            faa = np.where(same, fx, faa)
            za = np.where(same, za, xa)
            with np.errstate(divide="ignore", invalid="ignore"):
                xn = xa - fx / dfx
            bad = ~((xn > aa) & (xn < za))
            xn = np.where(bad, 0.5 * (aa + za), xn)
            done = (fx == 0) | (np.abs(xn - xa) <= 1e-15) | (za - aa <= 4 * _EPS)
            x[act] = np.where(fx == 0, xa, xn)
            a_[act], z_[act], fa[act] = aa, za, faa
            act = act[~done]
            if act.size == 0:
                break
        res[mi, ji] = x
    res = np.sort(res, axis=1)
    # merge near-duplicates (tangency reported from both sides, shared interval ends)
    for j in range(1, res.shape[1]):
        prev = np.fmax.reduce(res[:, :j], axis=1)
        dup = np.abs(res[:, j] - prev) <= merge
        res[dup, j] = np.nan
    res = np.sort(res, axis=1)[:, :d]
    return res.reshape(batch + (d,))


def coordinate_bounds(ctrl):
    """Exact extremes of each coordinate of degree 1-3 curves over t in [0, 1].

    ctrl ``(..., d+1, dim)`` -> ``(..., 2, dim)`` (row 0 minima, row 1 maxima). Higher degrees
    fall back to the control-point hull (a valid, looser bound).
    """
    c = _ctrl(ctrl)
    d = c.shape[-2] - 1
    if d > 3 or d < 1:
        return np.stack([c.min(axis=-2), c.max(axis=-2)], axis=-2)
    sw = np.moveaxis(c, -1, -2)                                       # (..., dim, d+1)
    flat = sw.reshape(-1, d + 1)
    crit = _critical_points(flat)                                     # (M, 2)
    vals = [flat[:, 0], flat[:, -1]]
    for j in range(2):
        t = crit[:, j]
        ok = np.isfinite(t)
        v = _scalar_eval(flat, np.where(ok, t, 0.0))[0]
        vals.append(np.where(ok, v, flat[:, 0]))
    V = np.stack(vals, axis=1)
    lo = V.min(axis=1).reshape(sw.shape[:-1])
    hi = V.max(axis=1).reshape(sw.shape[:-1])
    return np.stack([lo, hi], axis=-2)
