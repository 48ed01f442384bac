"""Tensor-product NURBS surfaces (rational or polynomial).

Control points ``points`` have shape ``(nu, nv, 3)``: index ``[i, j]`` multiplies
``N_i(u) N_j(v)``. ``weights`` is ``(nu, nv)`` or None (polynomial). Evaluation broadcasts any
array shapes of ``u`` and ``v``.
"""
from __future__ import annotations

import numpy as np

from . import bspline
from ..errors import GeometryError, as_float_array

__all__ = ["NurbsSurface"]

# Relative size under which |Su x Sv| counts as a degenerate (non-regular) point.
_DEGENERATE = 1e-10


def _parameters(u, v):
    """``u``, ``v`` as float arrays (not broadcast: a grid ``u (n, 1)``, ``v (1, m)`` keeps its
    basis functions per row / column) and their broadcast shape."""
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    return u, v, np.broadcast_shapes(u.shape, v.shape)


class NurbsSurface:
    """A NURBS surface ``S(u, v) = sum_ij w_ij P_ij N_i(u) N_j(v) / sum_ij w_ij N_i(u) N_j(v)``.

    Parameters
    ----------
    points : array ``(nu, nv, 3)``
    knots_u : array ``(nu + degree_u + 1,)``
    knots_v : array ``(nv + degree_v + 1,)``
    degree_u, degree_v : int >= 1
    weights : array ``(nu, nv)`` of positive numbers, or None for a polynomial surface.
    name : optional label (object or patch name), carried to outputs.
    """

    def __init__(self, points, knots_u, knots_v, degree_u, degree_v, weights=None, name=None):
        P = as_float_array(points, "surface control points", copy=True)
        if P.ndim != 3 or P.shape[2] != 3:
            raise GeometryError(f"surface control points must have shape (nu, nv, 3), got {P.shape}")
        nu, nv = P.shape[:2]
        if not np.all(np.isfinite(P)):
            bad = np.argwhere(~np.isfinite(P).all(axis=2))[0]
            raise GeometryError(
                f"surface control point [{bad[0]}, {bad[1]}] is NaN or infinite")
        self.degree_u = bspline.check_degree(degree_u, "degree_u")
        self.degree_v = bspline.check_degree(degree_v, "degree_v")
        self.knots_u = bspline.validate_knots(knots_u, self.degree_u, nu, "knots_u")
        self.knots_v = bspline.validate_knots(knots_v, self.degree_v, nv, "knots_v")
        if weights is None:
            W = np.ones((nu, nv))
            self.is_rational = False
        else:
            W = as_float_array(weights, "surface weights", copy=True)
            if W.shape != (nu, nv):
                raise GeometryError(f"surface weights must have shape ({nu}, {nv}), got {W.shape}")
            if not np.all(np.isfinite(W)):
                raise GeometryError("surface weights contain NaN or infinite values")
            if np.any(W <= 0):
                raise GeometryError("surface weights must all be positive")
            self.is_rational = not np.allclose(W, W.flat[0], rtol=0, atol=0)
            if not self.is_rational:   # constant weights: a polynomial surface
                W = np.ones((nu, nv))
        self.points = P
        self.weights = W
        self.name = name
        self._bbox = None

    # ------------------------------------------------------------------ basics
    @property
    def shape(self):
        """``(nu, nv)`` control-net size."""
        return self.points.shape[:2]

    @property
    def homogeneous(self):
        """Homogeneous control net ``(nu, nv, 4)``: ``(x w, y w, z w, w)``."""
        return np.concatenate([self.points * self.weights[..., None], self.weights[..., None]], axis=2)

    @property
    def domain(self):
        """``((u0, u1), (v0, v1))``."""
        return (bspline.domain_of(self.knots_u, self.degree_u),
                bspline.domain_of(self.knots_v, self.degree_v))

    def copy(self):
        return NurbsSurface(self.points.copy(), self.knots_u.copy(), self.knots_v.copy(),
                            self.degree_u, self.degree_v,
                            self.weights.copy() if self.is_rational else None, name=self.name)

    def __repr__(self):
        nu, nv = self.shape
        kind = "rational" if self.is_rational else "polynomial"
        nm = f" {self.name!r}" if self.name else ""
        return (f"<NurbsSurface{nm} {kind} degree ({self.degree_u}, {self.degree_v}) "
                f"net {nu}x{nv} domain {self.domain}>")

    # ------------------------------------------------------------- evaluation
    def _homogeneous_derivs(self, u, v, nder):
        """Derivatives of the homogeneous surface: ``(..., nder+1, nder+1, 4)``; [a, b] = d^a/du^a d^b/dv^b."""
        u, v, shape = _parameters(u, v)
        p, q = self.degree_u, self.degree_v
        su = bspline.find_span(self.knots_u, p, u)
        sv = bspline.find_span(self.knots_v, q, v)
        Du = bspline.basis_funs_derivs(self.knots_u, p, su, u, nder)       # (..., nder+1, p+1)
        Dv = bspline.basis_funs_derivs(self.knots_v, q, sv, v, nder)       # (..., nder+1, q+1)
        Pw = self._net_at(su, sv, shape)                                    # (..., p+1, q+1, 4)
        Du = np.broadcast_to(Du, shape + Du.shape[-2:])
        Dv = np.broadcast_to(Dv, shape + Dv.shape[-2:])
        return np.einsum("...ai,...bj,...ijc->...abc", Du, Dv, Pw)

    def _net_at(self, su, sv, shape):
        """Homogeneous control points ``(*shape, p+1, q+1, 4)`` of the spans ``su``, ``sv``
        (arrays broadcasting to ``shape``): a broadcast view of one block when every point is
        in the same span pair (a Bézier patch, most grids), else gathered."""
        p, q = self.degree_u, self.degree_v
        block = self._block(su, sv)
        if block is not None:
            return np.broadcast_to(block, shape + (p + 1, q + 1, 4))
        iu = su[..., None] - p + np.arange(p + 1)                           # (..., p+1)
        iv = sv[..., None] - q + np.arange(q + 1)
        return self.homogeneous[iu[..., :, None], iv[..., None, :]]

    def _block(self, su, sv):
        """The homogeneous control points ``(p+1, q+1, 4)`` of the one span pair of every point,
        or None when the points lie in several spans."""
        if su.size and sv.size:
            a, b = su.flat[0], sv.flat[0]
            if np.all(su == a) and np.all(sv == b):
                p, q = self.degree_u, self.degree_v
                return self.homogeneous[a - p:a + 1, b - q:b + 1]
        return None

    def evaluate(self, u, v):
        """Points ``S(u, v)``: broadcast shape of u and v plus ``(3,)``."""
        u, v, shape = _parameters(u, v)
        p, q = self.degree_u, self.degree_v
        su = bspline.find_span(self.knots_u, p, u)
        sv = bspline.find_span(self.knots_v, q, v)
        Nu = bspline.basis_funs(self.knots_u, p, su, u)
        Nv = bspline.basis_funs(self.knots_v, q, sv, v)
        block = self._block(su, sv) if np.prod(shape) >= 256 else None
        if block is not None:        # one span pair: einsum's sum, term by term (i outer, j inner)
            H = np.zeros(shape + (4,))
            for i in range(p + 1):
                for j in range(q + 1):
                    H += (Nu[..., i] * Nv[..., j])[..., None] * block[i, j]
        else:
            H = np.einsum("...i,...j,...ijc->...c", np.broadcast_to(Nu, shape + (p + 1,)),
                          np.broadcast_to(Nv, shape + (q + 1,)), self._net_at(su, sv, shape))
        return H[..., :3] / H[..., 3:4]

    __call__ = evaluate

    def derivatives(self, u, v, order=1):
        """Point and partial derivatives as a dict of ``(..., 3)`` arrays.

        Keys ``'S', 'Su', 'Sv'`` and with ``order=2`` also ``'Suu', 'Suv', 'Svv'``.
        Rational surfaces use the quotient rule on the homogeneous derivatives.
        """
        if order not in (1, 2):
            raise GeometryError(f"derivative order must be 1 or 2, got {order}")
        A = self._homogeneous_derivs(u, v, order)
        w = A[..., 3]
        X = A[..., :3]
        w00 = w[..., 0, 0][..., None]
        S = X[..., 0, 0, :] / w00
        Su = (X[..., 1, 0, :] - w[..., 1, 0][..., None] * S) / w00
        Sv = (X[..., 0, 1, :] - w[..., 0, 1][..., None] * S) / w00
        out = {"S": S, "Su": Su, "Sv": Sv}
        if order == 2:
            wu, wv = w[..., 1, 0][..., None], w[..., 0, 1][..., None]
            out["Suu"] = (X[..., 2, 0, :] - 2 * wu * Su - w[..., 2, 0][..., None] * S) / w00
            out["Svv"] = (X[..., 0, 2, :] - 2 * wv * Sv - w[..., 0, 2][..., None] * S) / w00
            out["Suv"] = (X[..., 1, 1, :] - wu * Sv - wv * Su - w[..., 1, 1][..., None] * S) / w00
        return out

    def normal(self, u, v):
        """Unit normals ``(..., 3)``, ``Su x Sv`` normalised.

        At non-regular points (poles, collapsed rows, vanishing derivatives) the normal is the
        limit from nearby regular points: the cross product is re-evaluated at parameters moved
        toward the domain's interior by growing steps. Never NaN: a wholly degenerate surface
        yields ``(0, 0, 1)``.
        """
        u, v = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        shape = u.shape
        u = u.reshape(-1)
        v = v.reshape(-1)
        d = self.derivatives(u, v)
        n = np.cross(d["Su"], d["Sv"])
        scale = self.size ** 2 * (1.0 / max(self._param_width(0), 1e-300)) * (1.0 / max(self._param_width(1), 1e-300))
        ln = np.linalg.norm(n, axis=-1)
        bad = ~(ln > _DEGENERATE * scale)
        if np.any(bad):
            (u0, u1), (v0, v1) = self.domain
            ub, vb = u[bad], v[bad]
            su = np.where(ub < 0.5 * (u0 + u1), 1.0, -1.0)
            sv = np.where(vb < 0.5 * (v0 + v1), 1.0, -1.0)
            nb = n[bad]
            done = np.zeros(ub.shape, dtype=bool)
            for step in (1e-9, 1e-7, 1e-5, 1e-3, 1e-2):
                # Try moving in u only, v only, and both; keep the first regular one.
                for mu, mv in ((0.0, 1.0), (1.0, 0.0), (1.0, 1.0)):
                    todo = ~done
                    if not np.any(todo):
                        break
                    uu = np.clip(ub[todo] + mu * su[todo] * step * (u1 - u0), u0, u1)
                    vv = np.clip(vb[todo] + mv * sv[todo] * step * (v1 - v0), v0, v1)
                    dd = self.derivatives(uu, vv)
                    nn = np.cross(dd["Su"], dd["Sv"])
                    ok = np.linalg.norm(nn, axis=-1) > _DEGENERATE * scale
                    idx = np.flatnonzero(todo)[ok]
                    nb[idx] = nn[ok]
                    done[idx] = True
            nb[~done] = (0.0, 0.0, 1.0)
            n[bad] = nb
            ln = np.linalg.norm(n, axis=-1)
        return (n / ln[:, None]).reshape(shape + (3,))

    def _param_width(self, axis):
        a, b = self.domain[axis]
        return b - a

    # ---------------------------------------------------------------- queries
    def bbox(self, samples=33):
        """Axis-aligned box ``(2, 3)`` of the evaluated surface (dense samples incl. boundary)."""
        if self._bbox is None:
            (u0, u1), (v0, v1) = self.domain
            uu = np.unique(np.concatenate([np.linspace(u0, u1, samples),
                                           np.clip(self.knots_u, u0, u1)]))
            vv = np.unique(np.concatenate([np.linspace(v0, v1, samples),
                                           np.clip(self.knots_v, v0, v1)]))
            pts = self.evaluate(uu[:, None], vv[None, :]).reshape(-1, 3)
            self._bbox = np.stack([pts.min(axis=0), pts.max(axis=0)])
        return self._bbox.copy()

    def control_bbox(self):
        """Box ``(2, 3)`` of the control points (contains the surface: convex hull property)."""
        P = self.points.reshape(-1, 3)
        return np.stack([P.min(axis=0), P.max(axis=0)])

    @property
    def size(self):
        """Diagonal of the evaluated bounding box (the model-size unit of tolerances)."""
        b = self.bbox()
        return float(np.linalg.norm(b[1] - b[0]))

    def iso_curve(self, direction, value):
        """Homogeneous control net of an isoparametric curve.

        ``direction='u'``: the curve ``v -> S(value, v)``, returns ``(points_h (nv, 4), knots_v, degree_v)``.
        ``direction='v'``: the curve ``u -> S(u, value)``, returns ``(points_h (nu, 4), knots_u, degree_u)``.
        """
        Pw = self.homogeneous
        if direction == "u":
            span = bspline.find_span(self.knots_u, self.degree_u, np.asarray(value, dtype=float))
            N = bspline.basis_funs(self.knots_u, self.degree_u, span, value)
            rows = Pw[int(span) - self.degree_u + np.arange(self.degree_u + 1)]   # (p+1, nv, 4)
            return np.einsum("i,ijc->jc", N, rows), self.knots_v.copy(), self.degree_v
        if direction == "v":
            span = bspline.find_span(self.knots_v, self.degree_v, np.asarray(value, dtype=float))
            N = bspline.basis_funs(self.knots_v, self.degree_v, span, value)
            cols = Pw[:, int(span) - self.degree_v + np.arange(self.degree_v + 1)]  # (nu, q+1, 4)
            return np.einsum("j,ijc->ic", N, cols), self.knots_u.copy(), self.degree_u
        raise GeometryError(f"iso-curve direction must be 'u' or 'v', got {direction!r}")

    def transformed(self, matrix):
        """A new surface with the 4x4 affine (or projective) ``matrix`` applied to it."""
        M = np.asarray(matrix, dtype=float)
        if M.shape != (4, 4):
            raise GeometryError(f"transform matrix must be 4x4, got {M.shape}")
        H = self.homogeneous @ M.T            # homogeneous transform keeps the surface exact
        w = H[..., 3]
        if np.any(w <= 0):
            raise GeometryError("transform makes some weights non-positive")
        rational = self.is_rational or not np.allclose(w, w.flat[0])
        return NurbsSurface(H[..., :3] / w[..., None], self.knots_u, self.knots_v, self.degree_u,
                            self.degree_v, w if rational else None, name=self.name)
