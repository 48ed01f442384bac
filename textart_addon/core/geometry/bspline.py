"""Knot vectors and B-spline basis functions: stateless, vectorised kernels.

Conventions
-----------
* A B-spline of *degree* ``p`` with ``n`` control points has a knot vector of ``n + p + 1``
  non-decreasing values. Its valid parameter domain is ``[knots[p], knots[n]]``; this covers
  clamped (open), unclamped (floating) and wrapped periodic knot vectors alike.
* ``find_span`` returns, for each parameter ``t``, the index ``i`` in ``[p, n-1]`` with
  ``knots[i] <= t < knots[i+1]`` (the last non-empty span for ``t == knots[n]``).
* Basis arrays have the basis index last: ``(..., p+1)`` holding ``N_{span-p+j, p}(t)``.
"""
from __future__ import annotations

import numbers

import numpy as np

from ..errors import GeometryError, as_float_array

__all__ = [
    "validate_knots", "find_span", "basis_funs", "basis_funs_derivs", "clamped_knots",
    "uniform_knots", "periodic_knots", "periodic_extend", "curve_eval", "greville",
    "domain_of",
]


def check_degree(degree, what="degree"):
    """``degree`` as an int >= 1; anything else (a string, None, 2.5, True, NaN) raises
    :class:`GeometryError` naming ``what``."""
    if isinstance(degree, bool) or not isinstance(degree, numbers.Real) or \
            not float(degree).is_integer() or degree < 1:
        raise GeometryError(f"{what} must be a positive integer, got {degree!r}")
    return int(degree)


def validate_knots(knots, degree, n_points, what="knot vector"):
    """Check a knot vector against a degree and a control-point count.

    Returns the knots as a float64 array ``(n_points + degree + 1,)``.
    Raises :class:`GeometryError` with a precise message on any problem.
    """
    degree = check_degree(degree)
    if n_points < degree + 1:
        raise GeometryError(
            f"a degree-{degree} B-spline needs at least {degree + 1} control points, got {n_points}")
    k = as_float_array(knots, what)
    if k.ndim != 1:
        raise GeometryError(f"{what} must be one-dimensional, got shape {k.shape}")
    want = n_points + degree + 1
    if k.size != want:
        raise GeometryError(
            f"{what} of a degree-{degree} B-spline with {n_points} control points needs "
            f"{want} knots, got {k.size}")
    if not np.isfinite(k).all():
        raise GeometryError(f"{what} contains NaN or infinite values")
    steps = np.diff(k)
    if (steps < 0).any():
        i = int(np.argmax(steps < 0))
        raise GeometryError(f"{what} must be non-decreasing (knot {i + 1} = {k[i + 1]} < knot {i} = {k[i]})")
    if not k[degree] < k[n_points]:
        raise GeometryError(
            f"{what} has an empty domain: knots[{degree}] = {k[degree]} must be < "
            f"knots[{n_points}] = {k[n_points]}")
    # Multiplicity above degree + 1 inside the knot vector breaks continuity conventions.  The
    # knots are sorted: a value's multiplicity is the length of its run of zero steps.
    inner = np.flatnonzero(steps[1:-1])             # run ends among k[1:-1]
    if k.size > 2:
        runs = np.diff(np.concatenate(([-1], inner, [k.size - 3])))
        top = int(runs.max())
        if top > degree + 1:
            raise GeometryError(
                f"{what} has an interior knot of multiplicity {top}, more than degree + 1 = {degree + 1}")
    return k


def domain_of(knots, degree):
    """The valid parameter interval ``(knots[p], knots[n])`` of a knot vector."""
    n = len(knots) - degree - 1
    return float(knots[degree]), float(knots[n])


def find_span(knots, degree, t):
    """Knot span indices for parameters ``t`` (any shape) -> int array of the same shape.

    Parameters outside the domain are assigned the first / last span (extrapolation).
    """
    knots = np.asarray(knots, dtype=float)
    t = np.asarray(t, dtype=float)
    n = len(knots) - degree - 1
    span = np.searchsorted(knots, t, side="right") - 1
    # Last span must be non-empty: step back over repeated end knots.
    last = n - 1
    while last > degree and knots[last] == knots[last + 1]:
        last -= 1
    first = degree
    while first < last and knots[first] == knots[first + 1]:
        first += 1
    return np.clip(span, first, last).astype(np.intp)


def _broadcast_args(knots, t, span):
    """knots as floats; t and span broadcast to one shape: ``(knots, t, span, shape)``."""
    t = np.asarray(t, dtype=float)
    span = np.asarray(span)
    shape = np.broadcast(t, span).shape
    return (np.asarray(knots, dtype=float), np.broadcast_to(t, shape),
            np.broadcast_to(span, shape), shape)


def _ndu(knots, p, span, t, shape):
    """The NURBS Book's ``ndu`` table ``(..., p+1, p+1)`` (A2.2 / A2.3): upper triangle and
    diagonal the basis functions of degrees 0..p (column j: degree j), lower triangle the knot
    differences."""
    ndu = np.zeros(shape + (p + 1, p + 1))
    ndu[..., 0, 0] = 1.0
    left = np.empty(shape + (p + 1,))
    right = np.empty(shape + (p + 1,))
    for j in range(1, p + 1):
        left[..., j] = t - knots[span + 1 - j]
        right[..., j] = knots[span + j] - t
        saved = np.zeros(shape)
        for r in range(j):
            ndu[..., j, r] = right[..., r + 1] + left[..., j - r]          # lower triangle: knot differences
            temp = np.divide(ndu[..., r, j - 1], ndu[..., j, r], out=np.zeros(shape),
                             where=ndu[..., j, r] != 0)
            ndu[..., r, j] = saved + right[..., r + 1] * temp
            saved = left[..., j - r] * temp
        ndu[..., j, j] = saved
    return ndu


_MEMO: dict = {}
_MEMO_SIZE = 512          # entries; inputs of at most 4096 parameters are remembered


def _memo(fn, knots, degree, span, t, *extra):
    """``fn(knots, degree, span, t, *extra)``, remembered for small inputs: the same knot vector
    and parameters recur across surfaces (the 32 teapot patches share them) and across the
    scene / tessellation / camera stages.  Returns a fresh copy."""
    k, s, x = np.asarray(knots, dtype=float), np.asarray(span), np.asarray(t, dtype=float)
    if x.size > 4096 or s.size > 4096:
        return fn(k, degree, s, x, *extra)
    key = (fn, k.tobytes(), int(degree), s.dtype.str, s.shape, s.tobytes(), x.shape, x.tobytes(), extra)
    r = _MEMO.get(key)
    if r is None:
        if len(_MEMO) >= _MEMO_SIZE:
            _MEMO.clear()
        r = _MEMO[key] = fn(k, degree, s, x, *extra)
    return r.copy()


def basis_funs(knots, degree, span, t):
    """Non-zero basis functions ``(..., p+1)`` at ``t`` in the given spans (NURBS Book A2.2, vectorised)."""
    return _memo(_basis_funs, knots, degree, span, t)


def _basis_funs(knots, degree, span, t):
    knots, t, span, shape = _broadcast_args(knots, t, span)
    return _ndu(knots, degree, span, t, shape)[..., :, degree].copy()


def basis_funs_derivs(knots, degree, span, t, nder):
    """Basis functions and derivatives ``(..., nder+1, p+1)`` (NURBS Book A2.3, vectorised).

    ``out[..., k, j]`` is the k-th derivative of ``N_{span-p+j, p}`` at ``t``; derivatives above
    the degree are zero.
    """
    return _memo(_basis_funs_derivs, knots, degree, span, t, int(nder))


def _basis_funs_derivs(knots, degree, span, t, nder):
    knots, t, span, shape = _broadcast_args(knots, t, span)
    p = degree
    ndu = _ndu(knots, p, span, t, shape)
    ders = np.zeros(shape + (nder + 1, p + 1))
    ders[..., 0, :] = ndu[..., :, p]
    for r in range(p + 1):
        a = np.zeros(shape + (2, p + 1))
        a[..., 0, 0] = 1.0
        s1, s2 = 0, 1
        for k in range(1, min(nder, p) + 1):
            d = np.zeros(shape)
            rk = r - k
            pk = p - k
            if r >= k:
                den = ndu[..., pk + 1, rk]
                a[..., s2, 0] = np.divide(a[..., s1, 0], den, out=np.zeros(shape), where=den != 0)
                d = a[..., s2, 0] * ndu[..., rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                den = ndu[..., pk + 1, rk + j]
                a[..., s2, j] = np.divide(a[..., s1, j] - a[..., s1, j - 1], den,
                                          out=np.zeros(shape), where=den != 0)
                d = d + a[..., s2, j] * ndu[..., rk + j, pk]
            if r <= pk:
                den = ndu[..., pk + 1, r]
                a[..., s2, k] = np.divide(-a[..., s1, k - 1], den, out=np.zeros(shape), where=den != 0)
                d = d + a[..., s2, k] * ndu[..., r, pk]
            ders[..., k, r] = d
            s1, s2 = s2, s1
    fac = float(p)
    for k in range(1, min(nder, p) + 1):
        ders[..., k, :] *= fac
        fac *= (p - k)
    return ders


def clamped_knots(n_points, degree, domain=(0.0, 1.0), interior=None):
    """Clamped (open) knot vector ``(n_points + degree + 1,)``; uniform interior unless given."""
    if n_points < degree + 1:
        raise GeometryError(
            f"a degree-{degree} B-spline needs at least {degree + 1} control points, got {n_points}")
    a, b = map(float, domain)
    if interior is None:
        m = n_points - degree - 1
        interior = np.linspace(a, b, m + 2)[1:-1]
    interior = np.asarray(interior, dtype=float)
    return np.concatenate([np.full(degree + 1, a), interior, np.full(degree + 1, b)])


def uniform_knots(n_points, degree, start=0.0, step=1.0):
    """Unclamped (floating) uniform knot vector: ``start + step * arange(n + p + 1)``."""
    if n_points < degree + 1:
        raise GeometryError(
            f"a degree-{degree} B-spline needs at least {degree + 1} control points, got {n_points}")
    return start + step * np.arange(n_points + degree + 1, dtype=float)


def periodic_knots(n_unique, degree, start=0.0, step=1.0):
    """Uniform knots for a closed (periodic) B-spline of ``n_unique`` distinct control points,
    to be used with ``periodic_extend`` (which appends ``degree`` wrapped points)."""
    return uniform_knots(n_unique + degree, degree, start, step)


def periodic_extend(points, degree, axis=0):
    """Wrap the first ``degree`` control points to the end along ``axis`` (closed B-splines)."""
    points = np.asarray(points)
    idx = np.concatenate([np.arange(points.shape[axis]), np.arange(degree) % points.shape[axis]])
    return np.take(points, idx, axis=axis)


def greville(knots, degree):
    """Greville abscissae ``(n,)``: averages of ``degree`` consecutive interior knots."""
    knots = np.asarray(knots, dtype=float)
    n = len(knots) - degree - 1
    if degree == 0:
        return 0.5 * (knots[:-1] + knots[1:])
    c = np.cumsum(np.concatenate([[0.0], knots]))
    return (c[1 + degree + np.arange(n)] - c[1 + np.arange(n)]) / degree


def curve_eval(points, knots, degree, t, nder=0):
    """Evaluate a (non-rational, any dimension) B-spline curve.

    points ``(n, dim)``, t any shape ``T``. Returns ``T + (dim,)`` if ``nder == 0`` else
    ``T + (nder+1, dim)`` (value and derivatives). For rational curves pass homogeneous points
    and divide.
    """
    points = np.asarray(points, dtype=float)
    t = np.asarray(t, dtype=float)
    span = find_span(knots, degree, t)
    idx = span[..., None] - degree + np.arange(degree + 1)
    P = points[idx]                                    # T + (p+1, dim)
    if nder == 0:
        N = basis_funs(knots, degree, span, t)
        return np.einsum("...j,...jd->...d", N, P)
    D = basis_funs_derivs(knots, degree, span, t, nder)
    return np.einsum("...kj,...jd->...kd", D, P)
