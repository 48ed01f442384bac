"""Points of NURBS surfaces on parameter grids, as products of basis matrices.

On a grid ``U × V`` a tensor-product surface is ``N_u(U) · H · N_v(V)ᵀ`` (then divided by its
weight), with ``N (len(t), n_ctrl)`` the dense B-spline basis matrix of a direction and ``H``
the homogeneous control net: two matrix products per surface, one per *batch* of surfaces that
share the net shape, the knots and the grid (the 32 teapot patches at the fitting samples or the
tessellation probes), instead of a sum of ``(p+1)(q+1)`` terms per point.  The values are those
of :meth:`NurbsSurface.evaluate` up to rounding (the same products, summed in another order).
Used by the tessellation (probes and grids) and the camera's fitting samples.
"""
from __future__ import annotations

import numpy as np

from . import bspline
from .surface import NurbsSurface

__all__ = ["basis_matrix", "grid_points"]


def basis_matrix(knots, degree, t):
    """Dense basis matrix ``(len(t), n_ctrl)``: row ``r`` holds ``N_{i, p}(t_r)`` for every
    control point ``i`` (at most ``p + 1`` non-zero, from :func:`bspline.basis_funs`)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    span = bspline.find_span(knots, degree, t)
    N = bspline.basis_funs(knots, degree, span, t)                     # (n, p+1)
    M = np.zeros((t.size, len(knots) - degree - 1))
    M[np.arange(t.size)[:, None], span[:, None] - degree + np.arange(degree + 1)] = N
    return M


def _basis_matrices(items):
    """:func:`basis_matrix` of every ``(knots, degree, t)`` of ``items``; equal inputs share one
    matrix object (so equal grids batch together), and all parameters of one knot vector are
    done in one call."""
    out = [None] * len(items)
    by_knots = {}
    for k, (kn, p, t) in enumerate(items):
        by_knots.setdefault((np.asarray(kn, float).tobytes(), int(p)), {}).setdefault(
            np.asarray(t, float).tobytes(), []).append(k)
    for by_t in by_knots.values():
        first = [ks[0] for ks in by_t.values()]
        kn, p, _ = items[first[0]]
        ts = [np.asarray(items[k][2], float).reshape(-1) for k in first]
        M = basis_matrix(kn, p, np.concatenate(ts))
        for ks, part in zip(by_t.values(), np.split(M, np.cumsum([t.size for t in ts])[:-1])):
            for k in ks:
                out[k] = part
    return out


def _homogeneous(s):
    H = np.empty(s.points.shape[:2] + (4,))
    np.multiply(s.points, s.weights[..., None], out=H[..., :3])
    H[..., 3] = s.weights
    return H


def grid_points(surfaces, grids):
    """``S(U × V)`` flattened ``(nu*nv, 3)`` (``u`` outer) of each surface and its grid
    ``(U, V)`` of ``grids``.  Plain :class:`NurbsSurface` s by basis-matrix products (batched, see
    the module docstring); any other surface kind by its own ``evaluate``."""
    out = [None] * len(surfaces)
    fast = [k for k, s in enumerate(surfaces) if type(s).evaluate is NurbsSurface.evaluate]
    Mu = _basis_matrices([(surfaces[k].knots_u, surfaces[k].degree_u, grids[k][0]) for k in fast])
    Mv = _basis_matrices([(surfaces[k].knots_v, surfaces[k].degree_v, grids[k][1]) for k in fast])
    batches = {}
    for k, mu, mv in zip(fast, Mu, Mv):
        batches.setdefault((id(mu), id(mv)), (mu, mv, []))[2].append(k)
    for mu, mv, ks in batches.values():
        H = np.stack([_homogeneous(surfaces[k]) for k in ks])            # (S, ncu, ncv, 4)
        S, ncu, ncv, _ = H.shape
        nu, nv = mu.shape[0], mv.shape[0]
        A = np.matmul(mu, H.reshape(S, ncu, ncv * 4))                     # (S, nu, ncv*4)
        G = np.matmul(A.reshape(S, nu, ncv, 4).transpose(0, 1, 3, 2), mv.T)   # (S, nu, 4, nv)
        X = np.empty((S, nu, nv, 3))
        np.divide(G[:, :, :3], G[:, :, 3:4], out=X.transpose(0, 1, 3, 2))
        for k, x in zip(ks, X.reshape(S, nu * nv, 3)):
            out[k] = x
    for k, s in enumerate(surfaces):
        if out[k] is None:
            U, V = grids[k]
            out[k] = np.asarray(s.evaluate(U[:, None], V[None, :]), dtype=float).reshape(-1, 3)
    return out
