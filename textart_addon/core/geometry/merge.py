"""Exact merging of NURBS surfaces that share a whole boundary (multi-patch models).

Two surfaces of equal degrees join along ``u`` when the ``u = u1`` boundary row of the first's
control net equals the ``u = u0`` row of the second (points within ``tol x size``, weights equal),
both are clamped at that boundary and their ``v`` knot vectors are equal after normalising the
domain. The joined surface has the control net ``[P_a; P_b[1:]]`` and the knot vector
``ku_a[:n_a] ⊕ (u1,)*p ⊕ (ku_b shifted so that its domain starts at u1)[p+1:]`` -- an interior
knot of multiplicity ``p`` (a C0 join). Over each part the B-spline basis restricted to it is the
part's own basis, so the joined surface *is* the two surfaces, pointwise (no approximation).

The same in ``v`` (by transposing both), and with the second surface turned by a multiple of 90
degrees in its parameter square (an orientation-preserving reparametrisation: flipping u and v
together, or transposing and reversing one): the joined surface keeps every input's normal
orientation. A single reversal (u or v alone) would turn the normals of one part over, so such
pairs -- inconsistently oriented inputs -- are not merged.

Boundaries collapsed to a point (poles: the teapot's lid knob and bottom centre) are never
joined: two surfaces meeting only at a pole do not share a boundary curve.

Merging order: first plain ``u`` joins (rings around the body form first), then plain ``v``
joins (rings stack), then turned joins in both directions, repeated until nothing merges. A
closed ring ends as one clamped surface whose seam is where the ring started (never periodic).
"""
from __future__ import annotations

import re

import numpy as np

from ..errors import GeometryError
from .surface import NurbsSurface

__all__ = ["merge_patches", "merged_name"]


class _Part:
    """A surface under construction: homogeneous net, knots, degrees, and for every input it
    contains the affine map of the input's (u, v) to this part's (u, v): x' = A x + c."""
    __slots__ = ("Pw", "ku", "kv", "p", "q", "members", "names")

    def __init__(self, Pw, ku, kv, p, q, members, names):
        self.Pw, self.ku, self.kv, self.p, self.q = Pw, ku, kv, p, q
        self.members = members          # list of (input index, A (2, 2), c (2,))
        self.names = names

    def transposed(self):
        T = np.array([[0.0, 1.0], [1.0, 0.0]])
        return _Part(self.Pw.transpose(1, 0, 2), self.kv, self.ku, self.q, self.p,
                     [(i, T @ A, T @ c) for i, A, c in self.members], self.names)

    def turned(self):
        """Rotated by 90 degrees in the parameter square: S'(u', v') = S(v', -u')."""
        R = np.array([[0.0, -1.0], [1.0, 0.0]])          # (u, v) -> (-v, u)
        return _Part(self.Pw.transpose(1, 0, 2)[::-1], -self.kv[::-1], self.ku, self.q, self.p,
                     [(i, R @ A, R @ c) for i, A, c in self.members], self.names)

    def moved(self, su, ou, sv, ov):
        """Affine reparametrisation u' = su u + ou, v' = sv v + ov (su, sv > 0)."""
        S = np.diag([su, sv])
        o = np.array([ou, ov])
        return _Part(self.Pw, su * self.ku + ou, sv * self.kv + ov, self.p, self.q,
                     [(i, S @ A, S @ c + o) for i, A, c in self.members], self.names)


def _points(Pw):
    return Pw[..., :3] / Pw[..., 3:4]


def _clamped_end(k, p, end):
    seg = k[-(p + 1):] if end else k[:p + 1]
    return bool(np.all(seg == seg[0]))


def _norm_knots(k, p):
    a, b = k[p], k[k.size - p - 1]
    return (k - a) / (b - a), a, b


def _try_join_u(a, b, tol_abs, tol_rel):
    """The part joining ``b`` after ``a`` along u, or None."""
    if a.p != b.p or a.q != b.q or a.Pw.shape[1] != b.Pw.shape[1]:
        return None
    if not (_clamped_end(a.ku, a.p, True) and _clamped_end(b.ku, b.p, False)):
        return None
    ra, rb = a.Pw[-1], b.Pw[0]                                     # (nv, 4)
    if np.any(np.abs(ra[:, 3] - rb[:, 3]) > tol_rel * np.maximum(np.abs(ra[:, 3]), np.abs(rb[:, 3]))):
        return None
    pa, pb = _points(ra), _points(rb)
    if np.max(np.abs(pa - pb)) > tol_abs:
        return None
    if np.max(np.ptp(pa, axis=0)) <= max(tol_abs, 1e3 * tol_abs):  # collapsed edge (a pole)
        return None
    na, a0, a1 = _norm_knots(a.kv, a.q)
    nb, b0, b1 = _norm_knots(b.kv, b.q)
    if np.max(np.abs(na - nb)) > tol_rel:
        return None
    # b: v onto a's v domain, u shifted to start at a's end
    u_end = a.ku[-1]
    su = 1.0
    sv = (a1 - a0) / (b1 - b0)
    bm = b.moved(su, u_end - b.ku[0], sv, a0 - sv * b0)
    p = a.p
    na_pts = a.Pw.shape[0]
    ku = np.concatenate([a.ku[:na_pts], np.full(p, u_end), bm.ku[p + 1:]])
    Pw = np.concatenate([a.Pw, b.Pw[1:]], axis=0)
    return _Part(Pw, ku, a.kv.copy(), p, a.q, a.members + bm.members, a.names + b.names)


def _turns(b, rots):
    out = []
    t = b
    for r in range(4):
        if r in rots:
            out.append(t)
        t = t.turned()
    return out


def _join(a, b, axis, rots, tol_abs, tol_rel):
    """Try b (turned by any of ``rots`` quarter turns) after a along ``axis``; or None."""
    # quick rejection: a corner of a's joining edge must be one of b's corners
    ca = _points(a.Pw[-1, 0] if axis == 0 else a.Pw[0, -1])
    cb = _points(b.Pw[[0, 0, -1, -1], [0, -1, 0, -1]])
    if np.min(np.max(np.abs(cb - ca), axis=1)) > tol_abs:
        return None
    for bt in _turns(b, rots):
        if axis == 0:
            r = _try_join_u(a, bt, tol_abs, tol_rel)
        else:
            r = _try_join_u(a.transposed(), bt.transposed(), tol_abs, tol_rel)
            r = r.transposed() if r is not None else None
        if r is not None:
            return r
    return None


def merged_name(names):
    """Name of a merged surface: the shared name if all inputs have the same one, or the same one
    but for a "[i]" suffix (the splines "Obj[0]", "Obj[1]" of one Blender object -> "Obj"), else the longest common dot-separated prefix ("teapot.body.0", "teapot.body.1" ->
    "teapot.body"), else the names joined by '+'."""
    names = [str(n) for n in names if n]
    if not names:
        return None
    if all(n == names[0] for n in names):
        return names[0]
    # splines of one Blender object are labelled "Obj[0]", "Obj[1]", ...: the object's name
    base = [re.sub(r"\[\d+\]$", "", n) for n in names]
    if all(b == base[0] for b in base) and base[0]:
        return base[0]
    parts = [n.split(".") for n in names]
    pre = []
    for tok in zip(*parts):
        if all(t == tok[0] for t in tok):
            pre.append(tok[0])
        else:
            break
    rest = []
    for pt in parts:
        if len(pt) > len(pre):
            tok = ".".join(pt[len(pre):len(pre) + 1])
            if tok not in rest:
                rest.append(tok)
    if len(rest) > 1 and all(len(pt) == len(pre) + 2 and pt[-1].isdigit() for pt in parts):
        rest = [r for r in rest]              # "teapot.rim.0" ... "teapot.body.7" -> "teapot.rim+body"
    elif len(rest) > 1:
        rest = None
    if pre and rest:
        return ".".join(pre + ["+".join(rest)]) if len(rest) > 1 else ".".join(pre + rest)
    if pre and all(len(pt) == len(pre) + 1 and pt[-1].isdigit() for pt in parts):
        return ".".join(pre)                  # numbered patches of one group
    return "+".join(dict.fromkeys(names))


def merge_patches(surfaces, tol=1e-9, *, names=None, maps=False):
    """Join surfaces that share whole boundaries into bigger NURBS surfaces, exactly.

    surfaces: list of :class:`NurbsSurface`; tol: relative tolerance (boundary points must agree
    within ``tol x`` the larger control-box diagonal of the pair; weights and normalised knot
    vectors within ``tol`` relatively); names: optional names of the inputs (default
    ``surface.name``) -- merged surfaces are named by :func:`merged_name`.

    Returns ``(merged_surfaces, groups)``: ``groups[i]`` lists the input indices inside output
    ``i`` (in the order they were joined). With ``maps=True`` also a third item: per output the
    list of ``(input index, A (2, 2), c (2,))`` mapping the input's ``(u, v)`` to the merged
    surface's: ``(u', v') = A @ (u, v) + c`` (then ``merged(u', v') == input(u, v)``).
    """
    surfaces = list(surfaces)
    if names is None:
        names = [getattr(s, "name", None) for s in surfaces]
    elif len(names) != len(surfaces):
        raise GeometryError(f"merge_patches got {len(names)} names for {len(surfaces)} surfaces")
    tol = float(tol)
    if not (tol >= 0 and np.isfinite(tol)):
        raise GeometryError(f"the merge tolerance must be a non-negative number, got {tol}")
    parts = []
    sizes = []
    for i, s in enumerate(surfaces):
        parts.append(_Part(s.homogeneous.copy(), s.knots_u.astype(float).copy(),
                           s.knots_v.astype(float).copy(), s.degree_u, s.degree_v,
                           [(i, np.eye(2), np.zeros(2))], [names[i]]))
        cb = s.control_bbox()
        sizes.append(float(np.linalg.norm(cb[1] - cb[0])))
    sizes = list(sizes)
    phases = [(0, (0,)), (1, (0,)), (0, (0, 1, 2, 3)), (1, (0, 1, 2, 3))]
    ph = 0
    while ph < len(phases):
        axis, rots = phases[ph]
        merged_any = False
        changed = True
        while changed:
            changed = False
            n = len(parts)
            for i in range(n):
                for j in range(n):
                    if i == j:
                        continue
                    tol_abs = tol * max(sizes[i], sizes[j])
                    r = _join(parts[i], parts[j], axis, rots, tol_abs, max(tol, 1e-15))
                    if r is None:
                        continue
                    sz = max(sizes[i], sizes[j])
                    P = _points(r.Pw).reshape(-1, 3)
                    sz = max(sz, float(np.linalg.norm(P.max(0) - P.min(0))))
                    keep = [k for k in range(n) if k not in (i, j)]
                    parts = [parts[k] for k in keep] + [r]
                    sizes = [sizes[k] for k in keep] + [sz]
                    changed = merged_any = True
                    break
                if changed:
                    break
        ph = 0 if (merged_any and ph >= 2) else ph + 1
    # outputs: inputs that did not merge come back as they were, in input order first
    parts.sort(key=lambda pt: min(m[0] for m in pt.members))
    out, groups, mp = [], [], []
    for pt in parts:
        idx = [m[0] for m in pt.members]
        if len(idx) == 1:
            s = surfaces[idx[0]]
            out.append(s)
        else:
            W = pt.Pw[..., 3]
            rational = any(surfaces[k].is_rational for k in idx)
            out.append(NurbsSurface(_points(pt.Pw), pt.ku, pt.kv, pt.p, pt.q,
                                    W if rational else None,
                                    name=merged_name([names[k] for k in sorted(idx)])))
        groups.append(idx)
        mp.append([(i, A.copy(), c.copy()) for i, A, c in pt.members])
    if maps:
        return out, groups, mp
    return out, groups
