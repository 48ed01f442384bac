"""Adaptive tessellation of NURBS surfaces into triangles (vectorised over the surfaces).

Each surface gets its own rectangular parameter grid (knot values always included, so no
triangle straddles a knot line).  The number of segments along u and v is chosen from

* the chord error: second differences of a probe grid give the deviation ``c h²`` of a chord
  of parameter length ``h``; segments are added until it is below ``tol``;
* the projected size: no edge longer than ``max_edge_px`` depth-map pixels (when a camera is given).

``tol`` is in world units; with a camera it is ``tol_px`` pixels converted at the surface's depth.
Degenerate triangles (collapsed rows of the teapot's bottom and lid, zero area) are dropped; each
grid quad is split along its shorter diagonal.  The probes and grids of all surfaces are evaluated
together (:mod:`.grids`) and triangulated in runs of surfaces (:func:`_grid_meshes_batched`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from .grids import grid_points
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
    if not inner.size:                      # one span (a Bezier patch): the uniform grid itself
        return base
    return np.unique(np.concatenate([base, inner]))


def _n_spans(knots, degree):
    t0, t1 = knots[degree], knots[len(knots) - degree - 1]
    return max(1, len(np.unique(knots[(knots >= t0) & (knots <= t1)])) - 1)


def _probe(surface, probe=None):
    """The probe grid ``(U, V)`` of :func:`choose_resolutions`: two points per span and degree
    (at least 9) along each direction."""
    ku, kv = surface.knots_u, surface.knots_v
    pu = probe or max(9, 2 * _n_spans(ku, surface.degree_u) * max(2, surface.degree_u) + 1)
    pv = probe or max(9, 2 * _n_spans(kv, surface.degree_v) * max(2, surface.degree_v) + 1)
    (u0, u1), (v0, v1) = surface.domain
    return np.linspace(u0, u1, pu), np.linspace(v0, v1, pv)


def choose_resolution(surface, camera=None, resolution=1000, tol_px=0.25, tol=None,
                      max_edge_px=12.0, min_segments=2, max_segments=400, probe=None):
    """Segments ``(n_u, n_v)`` for ``surface`` (see module docstring)."""
    return choose_resolutions([surface], camera, resolution, tol_px, tol, max_edge_px,
                              min_segments, max_segments, probe)[0]


def choose_resolutions(surfaces, camera=None, resolution=1000, tol_px=0.25, tol=None,
                       max_edge_px=12.0, min_segments=2, max_segments=400, probe=None):
    """:func:`choose_resolution` of every surface: the probes evaluated in batches
    (:func:`~textart_addon.core.geometry.grids.grid_points`), the surfaces of one probe shape
    measured together."""
    grids = [_probe(s, probe) for s in surfaces]
    pts = grid_points(surfaces, grids)
    out = [None] * len(surfaces)
    groups = {}
    for k, (U, V) in enumerate(grids):
        groups.setdefault((U.size, V.size), []).append(k)
    for (pu, pv), ks in groups.items():
        P = np.stack([pts[k] for k in ks]).reshape(len(ks), pu, pv, 3)
        bad = ~np.isfinite(P).all(axis=(1, 2, 3))
        if bad.any():
            name = getattr(surfaces[ks[int(np.argmax(bad))]], "name", "") or ""
            raise GeometryError(f"surface {name} evaluates to NaN.".replace("  ", " "))
        for k, seg in zip(ks, _segments(P, camera, resolution, tol_px, tol, max_edge_px,
                                        min_segments, max_segments)):
            out[k] = seg
    return out


def _segments(P, camera, resolution, tol_px, tol, max_edge_px, min_segments, max_segments):
    """Segments ``[(n_u, n_v)]`` of surfaces probed at ``P (S, pu, pv, 3)``."""
    S = P.shape[0]
    if camera is not None:                   # world tolerance per probe point
        px_world = camera.pixel_size_world(P, resolution)       # (S, pu, pv)
        tol_w = np.maximum(tol_px * px_world, 1e-12)
    else:
        F = P.reshape(S, -1, 3)
        size = vnorm(F.max(1) - F.min(1), axis=-1)
        t = np.full(S, float(tol)) if tol is not None else 1e-3 * np.maximum(size, 1e-12)
        tol_w = np.broadcast_to(t[:, None, None], P.shape[:3])
    segs = []
    for axis in (1, 2):
        Q = np.moveaxis(P, axis, 1)                     # (S, n_along, n_across, 3)
        T = np.moveaxis(tol_w, axis, 1)
        npr = Q.shape[1]
        # chord error of spacing h: |P(i-1) - 2P(i) + P(i+1)| / 4 ~ c h^2 / 8 ... use /4 (conservative)
        d2 = vnorm(Q[:, :-2] - 2 * Q[:, 1:-1] + Q[:, 2:], axis=-1) / 4.0
        ratio = (d2 / T[:, 1:-1]).max(axis=(1, 2)) if npr > 2 else np.zeros(S)
        n = np.maximum(min_segments, (npr - 1) * np.sqrt(np.maximum(ratio, 0.0)))
        if camera is not None:
            pg = camera.project(Q) * (resolution / max(camera.page_size))
            L = vnorm(np.diff(pg, axis=1), axis=-1).sum(axis=1).max(axis=1)
            n = np.maximum(n, L / max_edge_px)
        segs.append(np.minimum(max_segments, np.ceil(n)).astype(int))
    return [(int(a), int(b)) for a, b in zip(*segs)]


def tessellate_surface(surface, camera=None, resolution=1000, tol_px=0.25, tol=None,
                       max_edge_px=12.0, segments=None):
    """``(vertices (V, 3), triangles (T, 3), uv (V, 2))`` of one surface."""
    if segments is None:
        segments = choose_resolution(surface, camera, resolution, tol_px, tol, max_edge_px)
    U = _param_grid(surface.knots_u, surface.degree_u, segments[0])
    V = _param_grid(surface.knots_v, surface.degree_v, segments[1])
    nu, nv = len(U), len(V)
    P = grid_points([surface], [(U, V)])[0]
    uv = np.stack(np.broadcast_arrays(U[:, None], V[None, :]), axis=-1).reshape(-1, 2)
    idx = np.arange(nu * nv).reshape(nu, nv)
    a = idx[:-1, :-1].ravel()
    b = idx[1:, :-1].ravel()
    c = idx[1:, 1:].ravel()
    d = idx[:-1, 1:].ravel()
    # split along the shorter diagonal
    use_ac = ((P[a] - P[c]) ** 2).sum(1) <= ((P[b] - P[d]) ** 2).sum(1)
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


def _grid_meshes(surfaces, grids, P):
    """The triangles of the grids of several surfaces at once, ``P (V, 3)`` their points
    concatenated (:func:`grid_points`): ``(tri (T, 3), boundary (T, 3), tri_surface (T,),
    uv (V, 2))``, ``tri`` indexing ``P``.  Per surface the same as :func:`tessellate_surface` and
    :func:`boundary_edges` give one by one: quads split along the shorter diagonal, all first
    halves then all second halves, degenerate triangles dropped.  An edge lies on a side of
    the domain exactly when it runs along the grid's first or last row or column (grids start
    and end on the domain's bounds and are strictly increasing), so the flags come from the
    quad's grid position and its diagonal."""
    nu = np.array([U.size for U, _ in grids])
    nv = np.array([V.size for _, V in grids])
    nS = len(grids)
    nq = (nu - 1) * (nv - 1)
    nvert = nu * nv
    voff = np.cumsum(nvert) - nvert
    qoff = np.cumsum(nq) - nq
    Q = int(nq.sum())
    # the quads of every surface (row-major over the grid's cells): corners a, b, c, d
    qs = np.repeat(np.arange(nS), nq)
    ql = np.arange(Q) - qoff[qs]
    w = (nv - 1)[qs]
    i, j = np.divmod(ql, w)
    a = voff[qs] + ql + i                    # i * nv + j
    b = a + nv[qs]
    X = [np.ascontiguousarray(P[:, k]) for k in range(3)]       # coordinates, each contiguous
    c, d = b + 1, a + 1
    Pa, Pb, Pc, Pd = ([x.take(v) for x in X] for v in (a, b, c, d))
    use_ac = _norm2(_sub(Pa, Pc)) <= _norm2(_sub(Pb, Pd))
    P1 = [np.where(use_ac, u, v) for u, v in zip(Pc, Pd)]      # third corner of the first half
    P0 = [np.where(use_ac, u, v) for u, v in zip(Pa, Pb)]      # first corner of the second half
    ab, bc, cd, da = j == 0, i == (nu - 2)[qs], j == (nv - 2)[qs], i == 0
    # per quad: its first half (a, b, c | d) and second half (a | b, c, d), their areas and the
    # sides of the domain their edges lie on: a-b (j = 0), b-c (i last), c-d (j last), d-a (i = 0)
    halves = (((a, b, np.where(use_ac, c, d)), _area(_sub(Pb, Pa), _sub(P1, Pa)),
               (bc & use_ac, da & ~use_ac, ab)),
              ((np.where(use_ac, a, b), c, d), _area(_sub(Pc, P0), _sub(Pd, P0)),
               (cd, da & use_ac, bc & ~use_ac)))
    ext = (np.maximum.reduceat(P, voff) - np.minimum.reduceat(P, voff)).max(axis=1)
    thr = ((1e-12 * np.maximum(ext, 1e-300)) ** 2 * 1e6)[qs]
    # every surface's kept first halves, then its kept second halves
    keep = [np.flatnonzero(area > thr) for _, area, _ in halves]
    order = np.argsort(np.concatenate([qs.take(k) * 2 + h for h, k in enumerate(keep)]), kind="stable")
    tri = np.stack([np.concatenate([t[m].take(k) for (t, _, _), k in zip(halves, keep)]).take(order)
                    for m in range(3)], 1)
    bnd = np.stack([np.concatenate([e[m].take(k) for (_, _, e), k in zip(halves, keep)]).take(order)
                    for m in range(3)], 1)
    ts = np.concatenate([qs.take(k) for k in keep]).take(order)
    # vertex parameters
    Ucat = np.concatenate([U for U, _ in grids])
    Vcat = np.concatenate([V for _, V in grids])
    vsid = np.repeat(np.arange(nS), nvert)
    iu, iv = np.divmod(np.arange(int(nvert.sum())) - voff[vsid], nv[vsid])
    uv = np.stack([Ucat[iu + (np.cumsum(nu) - nu)[vsid]], Vcat[iv + (np.cumsum(nv) - nv)[vsid]]], -1)
    return tri, bnd, ts, uv


# vectors as lists of 3 coordinate arrays (contiguous: fast gathers and arithmetic)
def _sub(p, q):
    return [x - y for x, y in zip(p, q)]


def _norm2(e):
    return e[0] * e[0] + e[1] * e[1] + e[2] * e[2]


def _area(e1, e2):
    """``|e1 x e2|`` (``np.cross``'s products, ``vnorm``'s sum)."""
    x = e1[1] * e2[2] - e1[2] * e2[1]
    y = e1[2] * e2[0] - e1[0] * e2[2]
    z = e1[0] * e2[1] - e1[1] * e2[0]
    return np.sqrt(x * x + y * y + z * z)


def tessellate(surfaces, camera=None, resolution=1000, tol_px=0.25, tol=None, max_edge_px=12.0):
    """:class:`Mesh` of every surface (see :func:`choose_resolution` for the parameters).

    The surfaces' resolutions (:func:`choose_resolutions`) and grids (:func:`tessellate_surface`)
    are probed, evaluated and triangulated in batches (:func:`grid_points`, :func:`_grid_meshes`):
    the same mesh, number for number."""
    if not len(surfaces):
        raise GeometryError("no surfaces to tessellate.")
    plain = [k for k, s in enumerate(surfaces) if getattr(s, "tessellation", None) is None]
    ps = [surfaces[k] for k in plain]
    grids = [(_param_grid(s.knots_u, s.degree_u, nu), _param_grid(s.knots_v, s.degree_v, nv))
             for s, (nu, nv) in zip(ps, choose_resolutions(ps, camera, resolution, tol_px, tol,
                                                           max_edge_px))]
    if plain:
        pts = grid_points(ps, grids)
        P = np.concatenate(pts)
        tri, bnd, ts, uv = _grid_meshes_batched(ps, grids, pts)
        if len(plain) == len(surfaces):              # NURBS surfaces only: the mesh as it is
            vs = np.repeat(np.arange(len(ps)), [len(x) for x in pts])
            return Mesh(P, tri, uv, vs, ts, bnd)
        done = _per_surface(plain, pts, tri, bnd, ts, uv)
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
    return Mesh(np.concatenate(verts), np.concatenate(tris).astype(np.int64), np.concatenate(uvs),
                np.concatenate(vs), np.concatenate(ts), np.concatenate(bd))


def _grid_meshes_batched(surfaces, grids, pts, batch=4096):
    """:func:`_grid_meshes` of runs of consecutive surfaces of about ``batch`` grid quads each,
    joined: the same arrays (each surface's triangles depend on its own grid alone), while the
    temporaries of one run are freed and reused by the next (fresh memory costs a page fault
    per 4 KiB)."""
    nq = np.array([(U.size - 1) * (V.size - 1) for U, V in grids])
    run = np.cumsum(nq) // max(int(batch), 1)               # the run of each surface
    cut = [0] + [int(k) for k in np.flatnonzero(np.diff(run)) + 1] + [len(grids)]
    parts, voff = [], 0
    for a, b in zip(cut[:-1], cut[1:]):
        tri, bnd, ts, uv = _grid_meshes(surfaces[a:b], grids[a:b], np.concatenate(pts[a:b]))
        tri += voff
        ts += a
        parts.append((tri, bnd, ts, uv))
        voff += sum(len(x) for x in pts[a:b])
    if len(parts) == 1:
        return parts[0]
    return tuple(np.concatenate(x) for x in zip(*parts))


def _per_surface(plain, pts, tri, bnd, ts, uv):
    """``{surface index: (P, tri, uv, boundary)}`` of :func:`_grid_meshes`' joint arrays (each
    surface's triangles indexing its own points)."""
    nvert = np.array([len(x) for x in pts])
    voff = np.cumsum(nvert) - nvert
    cut = np.searchsorted(ts, np.arange(1, len(plain)))
    T = np.split(tri - voff[ts][:, None], cut)
    B = np.split(bnd, cut)
    UV = np.split(uv, np.cumsum(nvert)[:-1])
    return {k: (pts[n], T[n], UV[n], B[n]) for n, k in enumerate(plain)}


__all__ = ["Mesh", "tessellate", "tessellate_surface", "choose_resolution", "choose_resolutions"]
