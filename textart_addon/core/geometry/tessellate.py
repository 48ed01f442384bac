"""Adaptive tessellation of NURBS surfaces into triangles (vectorised per surface).

Each surface gets its own rectangular parameter grid (knot values always included, so no
triangle straddles a knot line).  The number of segments along u and v is chosen from

* the chord error: second differences of a probe grid give the deviation ``c h²`` of a chord
  of parameter length ``h``; segments are added until it is below ``tol``;
* the projected size: no edge longer than ``max_edge_px`` depth-map pixels (when a camera is given).

``tol`` is in world units; with a camera it is ``tol_px`` pixels converted at the surface's depth.
Degenerate triangles (collapsed rows of the teapot's bottom and lid, zero area) are dropped; each
grid quad is split along its shorter diagonal.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from .vnorm import vnorm


@dataclass
class Mesh:
    """Triangles of one or more surfaces.

    ``vertices (V, 3)``, ``triangles (T, 3)`` int indices, ``uv (V, 2)`` parameters of each vertex,
    ``vertex_surface (V,)`` and ``triangle_surface (T,)`` surface indices, ``boundary (T, 3)``
    bool: the edge opposite corner k lies on its surface's parameter boundary (the seams
    where neighbouring patches, tessellated independently, may leave sub-pixel cracks)."""
    vertices: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray
    vertex_surface: np.ndarray
    triangle_surface: np.ndarray
    boundary: np.ndarray | None = None

    @property
    def n_triangles(self):
        return len(self.triangles)

    def corners(self):
        """``(T, 3, 3)`` triangle corner coordinates."""
        return self.vertices[self.triangles]


def _param_grid(knots, degree, n_seg):
    """Parameters of ``n_seg`` uniform segments over the domain, with every inner knot added."""
    t0, t1 = float(knots[degree]), float(knots[len(knots) - degree - 1])
    base = np.linspace(t0, t1, int(n_seg) + 1)
    inner = knots[(knots > t0) & (knots < t1)]
    return np.unique(np.concatenate([base, inner]))


def _n_spans(knots, degree):
    t0, t1 = knots[degree], knots[len(knots) - degree - 1]
    return max(1, len(np.unique(knots[(knots >= t0) & (knots <= t1)])) - 1)


def choose_resolution(surface, camera=None, resolution=1000, tol_px=0.25, tol=None,
                      max_edge_px=12.0, min_segments=2, max_segments=400, probe=None):
    """Segments ``(n_u, n_v)`` for ``surface`` (see module docstring)."""
    ku, kv = surface.knots_u, surface.knots_v
    pu = probe or max(9, 2 * _n_spans(ku, surface.degree_u) * max(2, surface.degree_u) + 1)
    pv = probe or max(9, 2 * _n_spans(kv, surface.degree_v) * max(2, surface.degree_v) + 1)
    (u0, u1), (v0, v1) = surface.domain
    U = np.linspace(u0, u1, pu)
    V = np.linspace(v0, v1, pv)
    P = surface.evaluate(U[:, None], V[None, :])          # (pu, pv, 3)
    if not np.all(np.isfinite(P)):
        raise GeometryError(f"surface {getattr(surface, 'name', '') or ''} evaluates to NaN.".replace("  ", " "))
    # world tolerance per probe point
    if camera is not None:
        px_world = camera.pixel_size_world(P, resolution)   # (pu, pv)
        tol_w = np.maximum(tol_px * px_world, 1e-12)
    else:
        size = float(np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0)))
        t = tol if tol is not None else 1e-3 * max(size, 1e-12)
        tol_w = np.full(P.shape[:2], t)
    segs = []
    for axis, npr in ((0, pu), (1, pv)):
        Q = np.moveaxis(P, axis, 0)                     # (n_along, n_across, 3)
        T = np.moveaxis(tol_w, axis, 0)
        # chord error of spacing h: |P(i-1) - 2P(i) + P(i+1)| / 4 ~ c h^2 / 8 ... use /4 (conservative)
        d2 = vnorm(Q[:-2] - 2 * Q[1:-1] + Q[2:], axis=-1) / 4.0
        ratio = float(np.max(d2 / T[1:-1])) if len(d2) else 0.0
        n_curv = (npr - 1) * np.sqrt(max(ratio, 0.0))
        n = max(min_segments, n_curv)
        if camera is not None:
            pg = camera.project(Q) * (resolution / max(camera.page_size))
            L = vnorm(np.diff(pg, axis=0), axis=-1).sum(axis=0).max()
            n = max(n, L / max_edge_px)
        segs.append(int(min(max_segments, np.ceil(n))))
    return tuple(segs)


def tessellate_surface(surface, camera=None, resolution=1000, tol_px=0.25, tol=None,
                       max_edge_px=12.0, segments=None):
    """``(vertices (V, 3), triangles (T, 3), uv (V, 2))`` of one surface."""
    if segments is None:
        segments = choose_resolution(surface, camera, resolution, tol_px, tol, max_edge_px)
    U = _param_grid(surface.knots_u, surface.degree_u, segments[0])
    V = _param_grid(surface.knots_v, surface.degree_v, segments[1])
    nu, nv = len(U), len(V)
    P = surface.evaluate(U[:, None], V[None, :]).reshape(-1, 3)
    uv = np.stack(np.broadcast_arrays(U[:, None], V[None, :]), axis=-1).reshape(-1, 2)
    idx = np.arange(nu * nv).reshape(nu, nv)
    a = idx[:-1, :-1].ravel()
    b = idx[1:, :-1].ravel()
    c = idx[1:, 1:].ravel()
    d = idx[:-1, 1:].ravel()
    # split along the shorter diagonal
    ac = vnorm(P[a] - P[c], axis=1)
    bd = vnorm(P[b] - P[d], axis=1)
    use_ac = ac <= bd
    t1 = np.where(use_ac[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(use_ac[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    tri = np.concatenate([t1, t2])
    # drop degenerate triangles
    e1 = P[tri[:, 1]] - P[tri[:, 0]]
    e2 = P[tri[:, 2]] - P[tri[:, 0]]
    area = vnorm(np.cross(e1, e2), axis=1)
    ext = float(np.ptp(P, axis=0).max()) if len(P) else 0.0
    keep = area > (1e-12 * max(ext, 1e-300)) ** 2 * 1e6
    return P, tri[keep], uv


def boundary_edges(tri, uv, domain):
    """``(T, 3)`` bool: edge opposite corner k has both ends on one side of the domain."""
    (u0, u1), (v0, v1) = domain
    UV = uv[tri]                                      # (T, 3, 2)
    on = np.stack([UV[..., 0] == u0, UV[..., 0] == u1, UV[..., 1] == v0, UV[..., 1] == v1], -1)
    return np.any(on[:, [1, 2, 0]] & on[:, [2, 0, 1]], axis=-1)   # both ends of edge k on a side


def _grid_points(surfaces, grids):
    """``S(U x V)`` flattened ``(nu*nv, 3)`` for every surface, the same numbers as
    ``surface.evaluate(U[:, None], V[None, :])``: the grids of plain NURBS surfaces whose grid
    lies in one span pair and has ≥ 256 points (``evaluate``'s block path: a teapot patch)
    are evaluated in one batch per degree pair — the same products summed in the same order
    (``H += (N_i(u) N_j(v)) P_ij`` over ``i`` outer, ``j`` inner), only without the per-surface
    Python and numpy call overhead; every other surface by its own ``evaluate``."""
    from . import bspline
    from .surface import NurbsSurface
    out = [None] * len(surfaces)
    groups = {}
    for k, (s, (U, V)) in enumerate(zip(surfaces, grids)):
        if type(s).evaluate is NurbsSurface.evaluate and U.size * V.size >= 256:
            u, v = U[:, None], V[None, :]
            p, q = s.degree_u, s.degree_v
            su = bspline.find_span(s.knots_u, p, u)
            sv = bspline.find_span(s.knots_v, q, v)
            block = s._block(su, sv)
            if block is not None:
                Nu = bspline.basis_funs(s.knots_u, p, su, u)[:, 0]      # (nu, p+1)
                Nv = bspline.basis_funs(s.knots_v, q, sv, v)[0]         # (nv, q+1)
                groups.setdefault((p, q), []).append((k, Nu, Nv, block))
                continue
        out[k] = np.asarray(s.evaluate(U[:, None], V[None, :]), dtype=float).reshape(-1, 3)
    for (p, q), items in groups.items():
        nu = np.array([it[1].shape[0] for it in items])
        nv = np.array([it[2].shape[0] for it in items])
        npts = nu * nv
        start = np.cumsum(npts) - npts
        # per point: its row of Nu, its row of Nv and its surface (block)
        sid = np.repeat(np.arange(len(items)), npts)
        local = np.arange(int(npts.sum())) - start[sid]
        nv_p = nv[sid]
        iu = local // nv_p + (np.cumsum(nu) - nu)[sid]
        iv = local % nv_p + (np.cumsum(nv) - nv)[sid]
        NU = np.concatenate([it[1] for it in items])[iu]            # (n, p+1)
        NV = np.concatenate([it[2] for it in items])[iv]            # (n, q+1)
        B = np.stack([it[3] for it in items])                       # (S, p+1, q+1, 4)
        H = np.zeros((sid.size, 4))
        for i in range(p + 1):
            for j in range(q + 1):
                H += (NU[:, i] * NV[:, j])[:, None] * B[:, i, j].take(sid, axis=0)
        X = H[:, :3] / H[:, 3:4]
        for (k, *_), a, n in zip(items, start, npts):
            out[k] = X[a:a + n]
    return out


def _grid_meshes(surfaces, grids, P_list):
    """Triangles, boundary flags and vertex parameters of the grids of several surfaces at once:
    per surface ``(tri (T, 3), boundary (T, 3), uv (V, 2))``, the same as
    :func:`tessellate_surface` (quads split along the shorter diagonal, all first halves then
    all second halves, degenerate triangles dropped) and :func:`boundary_edges` give one by one."""
    nu = np.array([U.size for U, _ in grids])
    nv = np.array([V.size for _, V in grids])
    nS = len(grids)
    nq = (nu - 1) * (nv - 1)
    nvert = nu * nv
    voff = np.cumsum(nvert) - nvert
    qoff = np.cumsum(nq) - nq
    P = np.concatenate(P_list)
    # the quads of every surface (row-major over the grid's cells): corners a, b, c, d
    qs = np.repeat(np.arange(nS), nq)
    ql = np.arange(int(nq.sum())) - qoff[qs]
    w = (nv - 1)[qs]
    a = voff[qs] + (ql // w) * nv[qs] + ql % w
    b = a + nv[qs]
    c = b + 1
    d = a + 1
    ac = vnorm(P[a] - P[c], axis=1)
    bd = vnorm(P[b] - P[d], axis=1)
    use_ac = ac <= bd
    Q = a.size
    TT = np.empty((2 * Q, 3), dtype=a.dtype)        # rows [0, Q): first halves, [Q, 2Q): second
    TT[:Q, 0], TT[:Q, 1], TT[:Q, 2] = a, b, np.where(use_ac, c, d)
    TT[Q:, 0], TT[Q:, 1], TT[Q:, 2] = np.where(use_ac, a, b), c, d
    # each surface's triangles in order: its first halves, then its second halves
    ts = np.repeat(np.arange(nS), 2 * nq)
    tl = np.arange(2 * Q) - (2 * qoff)[ts]
    nqt = nq[ts]
    tri = TT[np.where(tl < nqt, qoff[ts] + tl, Q + qoff[ts] + tl - nqt)]
    e1 = P[tri[:, 1]] - P[tri[:, 0]]
    e2 = P[tri[:, 2]] - P[tri[:, 0]]
    area = vnorm(np.cross(e1, e2), axis=1)
    thr = np.empty(nS)
    for k, X in enumerate(P_list):
        ext = float(np.ptp(X, axis=0).max()) if len(X) else 0.0
        thr[k] = (1e-12 * max(ext, 1e-300)) ** 2 * 1e6
    keep = np.flatnonzero(area > thr[ts])
    tri, ts = tri[keep], ts[keep]
    # vertex parameters, and the sides of its domain each vertex lies on (bits: u0 u1 v0 v1)
    vsid = np.repeat(np.arange(nS), nvert)
    loc = np.arange(int(nvert.sum())) - voff[vsid]
    nvv = nv[vsid]
    Ug = np.concatenate([U for U, _ in grids])[loc // nvv + (np.cumsum(nu) - nu)[vsid]]
    Vg = np.concatenate([V for _, V in grids])[loc % nvv + (np.cumsum(nv) - nv)[vsid]]
    dom = np.array([s.domain for s in surfaces], dtype=float).reshape(-1, 4)[vsid]
    side = ((Ug == dom[:, 0]) * np.uint8(1) | (Ug == dom[:, 1]) * np.uint8(2)
            | (Vg == dom[:, 2]) * np.uint8(4) | (Vg == dom[:, 3]) * np.uint8(8))
    F = side[tri]                                                    # (T, 3)
    bnd = np.stack([(F[:, 1] & F[:, 2]) != 0, (F[:, 2] & F[:, 0]) != 0,
                    (F[:, 0] & F[:, 1]) != 0], axis=1)               # edge k: corners k+1, k+2
    tri -= voff[ts][:, None]
    uv = np.stack([Ug, Vg], axis=-1)
    cut = np.searchsorted(ts, np.arange(1, nS))
    return list(zip(np.split(tri, cut), np.split(bnd, cut), np.split(uv, np.cumsum(nvert)[:-1])))


def tessellate(surfaces, camera=None, resolution=1000, tol_px=0.25, tol=None, max_edge_px=12.0):
    """:class:`Mesh` of every surface (see :func:`choose_resolution` for the parameters).

    The surfaces' own grids (:func:`tessellate_surface`) are evaluated and triangulated in
    batches (:func:`_grid_points`, :func:`_grid_meshes`): the same mesh, number for number."""
    plain = [k for k, s in enumerate(surfaces) if getattr(s, "tessellation", None) is None]
    grids = []
    for k in plain:
        s = surfaces[k]
        nseg = choose_resolution(s, camera, resolution, tol_px, tol, max_edge_px)
        grids.append((_param_grid(s.knots_u, s.degree_u, nseg[0]),
                      _param_grid(s.knots_v, s.degree_v, nseg[1])))
    done = {}
    if plain:
        ps = [surfaces[k] for k in plain]
        pts = _grid_points(ps, grids)
        for k, P, (T, b, uv) in zip(plain, pts, _grid_meshes(ps, grids, pts)):
            done[k] = (P, T, uv, b)
    verts, tris, uvs, vs, ts, bd = [], [], [], [], [], []
    off = 0
    for k, s in enumerate(surfaces):
        own = getattr(s, "tessellation", None)         # a mesh surface: its own triangles
        if own is not None:
            P, T, uv = own()
            bd.append(np.zeros(T.shape, dtype=bool))
        else:
            P, T, uv, b = done[k]
            bd.append(b)
        verts.append(P)
        tris.append(T + off)
        uvs.append(uv)
        vs.append(np.full(len(P), k))
        ts.append(np.full(len(T), k))
        off += len(P)
    if not verts:
        raise GeometryError("no surfaces to tessellate.")
    return Mesh(np.concatenate(verts), np.concatenate(tris).astype(np.int64), np.concatenate(uvs),
                np.concatenate(vs), np.concatenate(ts), np.concatenate(bd))


__all__ = ["Mesh", "tessellate", "tessellate_surface", "choose_resolution"]
