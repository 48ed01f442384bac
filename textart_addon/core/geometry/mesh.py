"""Triangle meshes with a UV map: the second surface kind (DESIGN.md "The next chapter").

A :class:`TriMesh` holds ``positions (V, 3)``, ``triangles (T, 3)``, per-corner ``uvs (T, 3, 2)``
and per-corner ``normals (T, 3, 3)`` (smooth or custom split normals, as Blender shades them).
Its UV islands (connected charts: triangles joined across edges whose two corners carry the same
UVs on both sides, and with the same UV orientation) are the *domains* the styles draw on; each
island is a :class:`MeshSurface`, which offers the surface interface the styles use:

* ``domain`` (the island's UV box), ``inside(u, v)``, ``evaluate(u, v)``, ``normal(u, v)``,
  ``derivatives(u, v)`` (S, Su, Sv), ``bbox()``, ``size``;
* ``iso_intervals(axis, values)``: the iso-lines ``axis = value`` clipped to the island, split
  at every triangle edge they cross, with their exact 3D arc length (the map UV -> 3D is affine
  per triangle, so the arc length is piecewise linear in the parameter);
* ``compose(ctrl)``: EXACT composition of Bézier curves given in UV: every curve is split at
  the UV triangle edges it crosses (Bézier–line intersection) and each piece is mapped by the
  affine map of its triangle, which gives a Bézier of the same degree lying on the surface.

Point location uses a uniform UV grid (triangles binned by their UV boxes, CSR arrays);
every query is vectorised over points (no per-point Python loop).
"""
from __future__ import annotations

import numpy as np

from ..errors import GeometryError, as_float_array
from . import bezier as bz

__all__ = ["TriMesh", "MeshSurface", "MAX_TRIANGLES"]

MAX_TRIANGLES = 4_000_000          # refused above this (memory of a 2-core / few-GB machine)
_REL = 1e-12                        # relative size of a degenerate triangle (area / size^2)


# ============================================================================ mesh
class TriMesh:
    """A triangle mesh with a UV map.

    positions (V, 3); triangles (T, 3) vertex indices; uvs (T, 3, 2) per corner; normals
    (T, 3, 3) per corner (None: flat face normals). Triangles of zero 3D area or zero UV area
    are dropped (counted in ``dropped``); NaN / infinite vertices, no faces, a UV map without
    extent and more than ``max_triangles`` triangles raise :class:`GeometryError`."""

    def __init__(self, positions, triangles, uvs, normals=None, name=None,
                 max_triangles=MAX_TRIANGLES):
        self.name = name or "mesh"
        P = as_float_array(positions, f"mesh {self.name!r} vertices", copy=True)
        if P.ndim != 2 or P.shape[1] != 3:
            raise GeometryError(f"mesh {self.name!r}: vertices must have shape (V, 3), got {P.shape}")
        T = np.asarray(triangles)
        if T.size == 0:
            raise GeometryError(f"mesh {self.name!r} has no faces: nothing to draw on")
        if T.ndim != 2 or T.shape[1] != 3 or not np.issubdtype(T.dtype, np.integer):
            raise GeometryError(f"mesh {self.name!r}: triangles must be integer (T, 3), got {T.shape}")
        if len(T) > max_triangles:
            raise GeometryError(f"mesh {self.name!r} has {len(T):,} triangles, more than the limit "
                                f"of {int(max_triangles):,}; decimate it first")
        T = T.astype(np.int64)
        if T.min() < 0 or T.max() >= len(P):
            raise GeometryError(f"mesh {self.name!r}: triangle vertex index out of range")
        bad = ~np.isfinite(P).all(axis=1)
        if bad.any():
            raise GeometryError(f"mesh {self.name!r}: {int(bad.sum())} vertices are NaN or infinite")
        if uvs is None:
            raise GeometryError(f"mesh {self.name!r} has no UV map (unwrap it, or pick a projection)")
        UV = as_float_array(uvs, f"mesh {self.name!r} UVs", copy=True)
        if UV.shape != (len(T), 3, 2):
            raise GeometryError(f"mesh {self.name!r}: UVs must have shape ({len(T)}, 3, 2), got {UV.shape}")
        if not np.isfinite(UV).all():
            raise GeometryError(f"mesh {self.name!r}: some UVs are NaN or infinite")
        if normals is not None:
            N = as_float_array(normals, f"mesh {self.name!r} normals", copy=True)
            if N.shape != (len(T), 3, 3):
                raise GeometryError(f"mesh {self.name!r}: normals must have shape ({len(T)}, 3, 3)")
        X = P[T]
        size = float(np.linalg.norm(P[T.ravel()].max(0) - P[T.ravel()].min(0)))
        uvsize = float(np.linalg.norm(UV.reshape(-1, 2).max(0) - UV.reshape(-1, 2).min(0)))
        if not uvsize > 0:
            raise GeometryError(f"mesh {self.name!r}: every UV corner is at one point (the UV map "
                                f"has no extent); unwrap the mesh")
        if not size > 0:
            raise GeometryError(f"mesh {self.name!r} collapses to a point")
        area3 = np.linalg.norm(np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]), axis=1)
        e1, e2 = UV[:, 1] - UV[:, 0], UV[:, 2] - UV[:, 0]
        area_uv = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        keep = (area3 > _REL * size * size) & (np.abs(area_uv) > _REL * uvsize * uvsize)
        self.dropped = {"zero_area": int((area3 <= _REL * size * size).sum()),
                        "zero_uv_area": int(((area3 > _REL * size * size)
                                             & ~(np.abs(area_uv) > _REL * uvsize * uvsize)).sum())}
        if not keep.any():
            raise GeometryError(f"mesh {self.name!r}: every triangle has zero area in 3D or in UV")
        if normals is None:
            fn = np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0])
            fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
            N = np.repeat(fn[:, None], 3, axis=1)
        else:
            ln = np.linalg.norm(N, axis=2, keepdims=True)
            N = np.where(ln > 0, N / np.where(ln > 0, ln, 1), 0.0)
            N[~np.isfinite(N).all(axis=(1, 2))] = 0.0
        self.positions = P
        self.triangles = T[keep]
        self.uvs = UV[keep]
        self.normals = N[keep]
        self.uv_sign = np.sign(area_uv[keep])
        self.size = size
        self._islands = None

    @property
    def n_triangles(self):
        return len(self.triangles)

    def island_labels(self):
        """``(T,)`` island index of every triangle (0..n-1, in order of first triangle)."""
        if self._islands is None:
            self._islands = _island_labels(self.triangles, self.uvs, self.uv_sign)
        return self._islands

    def surfaces(self, min_triangles=1):
        """One :class:`MeshSurface` per UV island (named ``name[k]``; a single island keeps
        ``name``)."""
        lab = self.island_labels()
        n = int(lab.max()) + 1
        order = np.argsort(lab, kind="stable")
        cuts = np.searchsorted(lab[order], np.arange(n + 1))
        out = []
        for k in range(n):
            tri = order[cuts[k]:cuts[k + 1]]
            if tri.size >= min_triangles:
                out.append(tri)
        nm = [self.name] if len(out) == 1 else [f"{self.name}[{k}]" for k in range(len(out))]
        return [MeshSurface(self, tri, nm[k], self.name) for k, tri in enumerate(out)]

    def subdivided(self, times=1):
        """Flat midpoint subdivision (each triangle into 4, ``times`` times): the same
        piecewise-linear surface with 4^times as many triangles (UVs and corner normals
        interpolated linearly, from the islands' welded UVs; for benchmarks and tests of large
        meshes)."""
        P, T, UV, N = self.positions, self.triangles, self.uvs.copy(), self.normals
        lab = self.island_labels()
        for k in range(int(lab.max()) + 1):              # the islands' welded UVs: exactly the
            tri = np.flatnonzero(lab == k)               # surface the islands draw on
            UV[tri] = _weld_uvs(T[tri], UV[tri])
        for _ in range(int(times)):
            nT = len(T)
            e = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
            key, inv = np.unique(e, axis=0, return_inverse=True)
            inv = inv.ravel()
            mid = len(P) + inv.reshape(3, nT).T                         # (T, 3): edges 01, 12, 20
            P = np.concatenate([P, 0.5 * (P[key[:, 0]] + P[key[:, 1]])])
            a, b, c = T[:, 0], T[:, 1], T[:, 2]
            m01, m12, m20 = mid[:, 0], mid[:, 1], mid[:, 2]
            T = np.concatenate([np.stack(x, 1) for x in ((a, m01, m20), (m01, b, m12),
                                                         (m20, m12, c), (m01, m12, m20))])
            def split(A):
                a_, b_, c_ = A[:, 0], A[:, 1], A[:, 2]
                ab, bc, ca = 0.5 * (a_ + b_), 0.5 * (b_ + c_), 0.5 * (c_ + a_)
                return np.concatenate([np.stack(x, 1) for x in ((a_, ab, ca), (ab, b_, bc),
                                                                (ca, bc, c_), (ab, bc, ca))])
            UV, N = split(UV), split(N)
        return TriMesh(P, T, UV, N, name=self.name)

    def transformed(self, matrix):
        """A copy with the 4x4 affine ``matrix`` applied (normals by the inverse transpose)."""
        M = np.asarray(matrix, dtype=float)
        P = self.positions @ M[:3, :3].T + M[:3, 3]
        Nt = self.normals @ np.linalg.inv(M[:3, :3])
        return TriMesh(P, self.triangles, self.uvs, Nt, name=self.name)


def _island_labels(T, UV, sign):
    """Connected UV charts: triangles sharing an edge whose two end corners have equal UVs on
    both sides and the same UV orientation (:func:`.mesh_index.components`)."""
    n = len(T)
    k0 = np.repeat(np.arange(n), 3)
    c0 = np.tile(np.arange(3), n)
    c1 = (c0 + 1) % 3
    a, b = T[k0, c0], T[k0, c1]
    ua, ub = UV[k0, c0], UV[k0, c1]
    swap = a > b
    lo, hi = np.where(swap, b, a), np.where(swap, a, b)
    ulo = np.where(swap[:, None], ub, ua)
    uhi = np.where(swap[:, None], ua, ub)
    # group the corner edges by their vertex pair; neighbours in a group join when their UVs
    # agree within a tolerance (float32 UVs of an evaluated mesh differ in the last bits)
    order = np.lexsort((sign[k0], hi, lo))
    lo_s, hi_s = lo[order], hi[order]
    du = np.abs(ulo[order][1:] - ulo[order][:-1]).max(1)
    dv = np.abs(uhi[order][1:] - uhi[order][:-1]).max(1)
    ext = UV.reshape(-1, 2)
    tol = 1e-5 * float(np.linalg.norm(ext.max(0) - ext.min(0)))
    same = ((lo_s[1:] == lo_s[:-1]) & (hi_s[1:] == hi_s[:-1]) & (du <= tol) & (dv <= tol)
            & (sign[k0][order][1:] == sign[k0][order][:-1]))
    from .mesh_index import components
    parent = components(n, k0[order[:-1][same]], k0[order[1:][same]])
    _, lab = np.unique(parent, return_inverse=True)
    # renumber by first triangle
    first = np.full(lab.max() + 1, n)
    np.minimum.at(first, lab, np.arange(n))
    rank = np.argsort(np.argsort(first))
    return rank[lab]


def _weld_uvs(T, UV, rel=1e-5, ids=False):
    """UVs ``(n, 3, 2)`` with the corners of one vertex that agree within ``rel`` of the UV size
    made bit-identical (float32 UVs of an evaluated mesh differ in the last bits from face to
    face; welded, neighbouring triangles share their edges exactly and point location and
    splitting agree on both sides). ``ids``: also return ``(n, 3)`` the welded corner's id
    (equal ids = same vertex and same welded UV)."""
    vid = T.ravel()
    uv = UV.reshape(-1, 2).copy()
    tol = rel * float(np.linalg.norm(uv.max(0) - uv.min(0)))
    o = np.lexsort((uv[:, 1], uv[:, 0], vid))
    vs, us = vid[o], uv[o]
    new = np.ones(vid.size, bool)
    new[1:] = (vs[1:] != vs[:-1]) | (np.abs(us[1:] - us[:-1]).max(1) > tol)
    rep = np.flatnonzero(new)[np.cumsum(new) - 1]
    uv[o] = us[rep]
    if not ids:
        return uv.reshape(UV.shape)
    cid = np.empty(vid.size, np.int64)
    cid[o] = np.cumsum(new) - 1
    return uv.reshape(UV.shape), cid.reshape(T.shape)


# ============================================================================ island surface
class MeshSurface:
    """One UV island of a :class:`TriMesh`, with the surface interface of the styles.

    ``uv (n, 3, 2)``, ``corners (n, 3, 3)`` world corners, ``corner_normals (n, 3, 3)``; the
    affine map of triangle i is ``X = corners[i, 0] + (uv - uv[i, 0]) @ jac[i]`` (``jac (n, 2, 3)``,
    rows dX/du, dX/dv)."""

    kind = "mesh"

    def __init__(self, mesh, tri, name, object_name=None):
        self.mesh = mesh
        self.triangle_index = np.asarray(tri, dtype=np.int64)
        self.name = name
        self.object_name = object_name or name
        self.uv, self._corner_id = _weld_uvs(mesh.triangles[tri], mesh.uvs[tri], ids=True)
        self.corners = mesh.positions[mesh.triangles[tri]]
        self.corner_normals = mesh.normals[tri]
        E = np.stack([self.uv[:, 1] - self.uv[:, 0], self.uv[:, 2] - self.uv[:, 0]], 1)   # (n,2,2)
        det = E[:, 0, 0] * E[:, 1, 1] - E[:, 0, 1] * E[:, 1, 0]
        inv = np.stack([np.stack([E[:, 1, 1], -E[:, 0, 1]], 1),
                        np.stack([-E[:, 1, 0], E[:, 0, 0]], 1)], 1) / det[:, None, None]
        self._inv = inv                              # uv-offset -> (b1, b2): (d @ inv)
        D = np.stack([self.corners[:, 1] - self.corners[:, 0], self.corners[:, 2] - self.corners[:, 0]], 1)
        self.jac = inv @ D                           # (n, 2, 3)
        lo = self.uv.reshape(-1, 2).min(0)
        hi = self.uv.reshape(-1, 2).max(0)
        self._lo, self._hi = lo, hi
        self._uvsize = float(np.linalg.norm(hi - lo))
        self._tri_lo, self._tri_hi = self.uv.min(1), self.uv.max(1)
        self._grid = None
        self._edges = None
        self._sgrid = None
        self._bbox = None

    # ------------------------------------------------------------------ basics
    @property
    def domain(self):
        """``((u0, u1), (v0, v1))``: the island's UV box."""
        return ((float(self._lo[0]), float(self._hi[0])), (float(self._lo[1]), float(self._hi[1])))

    @property
    def n_triangles(self):
        return len(self.uv)

    def bbox(self, samples=None):
        if self._bbox is None:
            C = self.corners.reshape(-1, 3)
            self._bbox = np.stack([C.min(0), C.max(0)])
        return self._bbox.copy()

    @property
    def size(self):
        b = self.bbox()
        return float(np.linalg.norm(b[1] - b[0]))

    def __repr__(self):
        return f"<MeshSurface {self.name!r} {self.n_triangles} triangles UV box {self.domain}>"

    def tessellation(self):
        """``(vertices (3n, 3), triangles (n, 3), uv (3n, 2))`` (for z-buffers and ray casts)."""
        n = self.n_triangles
        return (self.corners.reshape(-1, 3), np.arange(3 * n).reshape(n, 3), self.uv.reshape(-1, 2))

    # ------------------------------------------------------------------ point location
    def _index(self):
        """Uniform UV grid: ``(lo, cell, G (2,), cell_start (C+1,), cell_tris)``."""
        if self._grid is None:
            n = self.n_triangles
            ext = np.maximum(self._hi - self._lo, 1e-12 * max(self._uvsize, 1e-300))
            cell = float(np.sqrt(ext[0] * ext[1] / max(2.0 * n, 1.0)))
            cell = max(cell, float(ext.max()) / 2048)
            G = np.maximum(1, np.ceil(ext / cell).astype(np.int64))
            tlo, thi = self.uv.min(1), self.uv.max(1)
            c0 = np.clip(np.floor((tlo - self._lo) / cell).astype(np.int64), 0, G - 1)
            c1 = np.clip(np.floor((thi - self._lo) / cell).astype(np.int64), 0, G - 1)
            nx, ny = c1[:, 0] - c0[:, 0] + 1, c1[:, 1] - c0[:, 1] + 1
            cnt = nx * ny
            rep = np.repeat(np.arange(n), cnt)
            local = np.arange(rep.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            cid = (c0[rep, 1] + local // nx[rep]) * G[0] + c0[rep, 0] + local % nx[rep]
            order = np.argsort(cid, kind="stable")
            start = np.searchsorted(cid[order], np.arange(G[0] * G[1] + 1))
            tris = rep[order]
            self._grid = (self._lo.copy(), cell, G, start, tris)
            # the candidates' data in cell order (contiguous reads): origin u, v, inverse (4)
            self._cell_data = np.concatenate([self.uv[tris, 0], self._inv[tris].reshape(-1, 4)], 1)
        return self._grid

    def locate(self, u, v, eps=1e-9):
        """Triangle (island-local index, -1 outside) and barycentrics ``(N, 3)`` of UV points
        (flattened). A point on a shared edge gets the first containing triangle."""
        uv = np.stack([np.ravel(u), np.ravel(v)], 1).astype(float)
        N = len(uv)
        tri = np.full(N, -1, dtype=np.int64)
        bary = np.zeros((N, 3))
        if N == 0:
            return tri, bary
        g_lo, cell, G, start, tris = self._index()
        fin = np.isfinite(uv).all(1)
        pad = eps * self._uvsize
        inside_box = fin & np.all((uv >= self._lo - pad) & (uv <= self._hi + pad), 1)
        pid = np.flatnonzero(inside_box)
        if pid.size == 0:
            return tri, bary
        p = uv[pid]
        c = np.clip(((p - g_lo) / cell).astype(np.int64), 0, G - 1)
        cid = c[:, 1] * G[0] + c[:, 0]
        s0 = start[cid]
        cnt = start[cid + 1] - s0
        own = np.repeat(np.arange(pid.size), cnt)
        ent = np.repeat(s0 - np.cumsum(cnt) + cnt, cnt) + np.arange(own.size)
        D = self._cell_data[ent]                                         # (K, 6)
        dx = p[own, 0] - D[:, 0]
        dy = p[own, 1] - D[:, 1]
        b1 = dx * D[:, 2] + dy * D[:, 4]
        b2 = dx * D[:, 3] + dy * D[:, 5]
        b0 = 1.0 - b1 - b2
        hit = (b1 >= -eps) & (b2 >= -eps) & (b0 >= -eps)
        h = np.flatnonzero(hit)
        if h.size:
            ow = own[h]
            first = np.ones(h.size, bool)
            first[1:] = ow[1:] != ow[:-1]
            h, ow = h[first], ow[first]
            tri[pid[ow]] = tris[ent[h]]
            bary[pid[ow]] = np.stack([b0[h], b1[h], b2[h]], 1)
        return tri, bary

    def inside(self, u, v):
        """``bool`` (broadcast shape): the UV point lies on the island."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        return (self.locate(u, v)[0] >= 0).reshape(u.shape)

    # ------------------------------------------------------------------ evaluation
    def _map(self, tri, uv):
        return self.corners[tri, 0] + np.einsum("ki,kij->kj", uv - self.uv[tri, 0], self.jac[tri])

    def evaluate(self, u, v):
        """Points ``(..., 3)`` (NaN outside the island)."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        tri, _ = self.locate(u, v)
        out = np.full((tri.size, 3), np.nan)
        ok = tri >= 0
        uv = np.stack([u.ravel(), v.ravel()], 1)
        out[ok] = self._map(tri[ok], uv[ok])
        return out.reshape(u.shape + (3,))

    __call__ = evaluate

    def derivatives(self, u, v, order=1):
        """``{'S', 'Su', 'Sv'}`` ``(..., 3)`` (constant per triangle; NaN outside)."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        tri, _ = self.locate(u, v)
        ok = tri >= 0
        S = np.full((tri.size, 3), np.nan)
        Su, Sv = S.copy(), S.copy()
        uv = np.stack([u.ravel(), v.ravel()], 1)
        S[ok] = self._map(tri[ok], uv[ok])
        Su[ok] = self.jac[tri[ok], 0]
        Sv[ok] = self.jac[tri[ok], 1]
        sh = u.shape + (3,)
        return {"S": S.reshape(sh), "Su": Su.reshape(sh), "Sv": Sv.reshape(sh)}

    def normal(self, u, v):
        """Unit normals ``(..., 3)``: the corner normals interpolated barycentrically (as
        Blender shades smooth / custom split normals); the face normal where they cancel, NaN
        outside the island."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        tri, b = self.locate(u, v)
        out = np.full((tri.size, 3), np.nan)
        ok = tri >= 0
        n = np.einsum("kc,kcj->kj", b[ok], self.corner_normals[tri[ok]])
        fn = np.cross(self.jac[tri[ok], 0], self.jac[tri[ok], 1]) * self.mesh.uv_sign[self.triangle_index[tri[ok]], None]
        ln = np.linalg.norm(n, axis=1)
        weak = ~(ln > 1e-9)
        n[weak] = fn[weak]
        out[ok] = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        return out.reshape(u.shape + (3,))

    # ------------------------------------------------------------------ edges
    def edges(self):
        """The UV segments ``(E, 2, 2)`` where the island's affine map changes: its boundary and
        the interior edges between triangles with different maps, collinear chains joined
        (:mod:`.mesh_index`). A planar region with an affine UV map (a subdivided flat face)
        has no inner edges: curves and iso-lines are split where the surface changes, not at
        every triangle edge, and stay exact."""
        if self._edges is None:
            from .mesh_index import split_edges, merge_collinear
            self._edges = merge_collinear(split_edges(self.uv, self.corners, self.jac, self.mesh.size,
                                                       ids=self._corner_id))
        return self._edges

    def _segment_grid(self):
        if self._sgrid is None:
            from .mesh_index import SegmentGrid
            e1, e2 = self.uv[:, 1] - self.uv[:, 0], self.uv[:, 2] - self.uv[:, 0]
            area = 0.5 * float(np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum())
            self._sgrid = SegmentGrid(self.edges(), self._lo, self._hi, area=area)
        return self._sgrid

    # ------------------------------------------------------------------ iso-lines
    def iso_intervals(self, axis, values):
        """Iso-lines clipped to the island, split at every triangle edge they cross.

        ``axis`` 0: lines along u at fixed v = values; 1: along v at fixed u = values (L,).
        Returns a dict of flat arrays over the sub-intervals (sorted by line, then parameter):
        ``line (K,)``, ``t0, t1 (K,)`` the along-parameter range, ``tri (K,)`` the island
        triangle holding it (-1: outside), ``length (K,)`` its exact 3D length (0 outside)."""
        values = np.atleast_1d(np.asarray(values, dtype=float))
        E = self.edges()
        a = 1 - axis                                  # the fixed coordinate
        li, eid = self._iso_pairs(E, a, values)
        fa, fb = E[eid, 0, a], E[eid, 1, a]
        c = values[li]
        w = (c - fa) / (fb - fa)
        t = E[eid, 0, axis] + w * (E[eid, 1, axis] - E[eid, 0, axis])
        o = np.lexsort((t, li))
        li, t = li[o], t[o]
        keep = np.ones(li.size, dtype=bool)
        if li.size > 1:
            keep[1:] = (li[1:] != li[:-1]) | (t[1:] - t[:-1] > 1e-14 * max(self._uvsize, 1e-300))
        li, t = li[keep], t[keep]
        if li.size < 2:
            z = np.zeros(0)
            return {"line": z.astype(np.int64), "t0": z, "t1": z, "tri": z.astype(np.int64), "length": z}
        same = li[1:] == li[:-1]
        line, t0, t1 = li[:-1][same], t[:-1][same], t[1:][same]
        mid = 0.5 * (t0 + t1)
        fixed = values[line]
        uu, vv = (mid, fixed) if axis == 0 else (fixed, mid)
        tri, _ = self.locate(uu, vv)
        length = np.zeros(line.size)
        ok = tri >= 0
        if ok.any():
            length[ok] = (t1[ok] - t0[ok]) * np.linalg.norm(self.jac[tri[ok], axis], axis=1)
        return {"line": line, "t0": t0, "t1": t1, "tri": tri, "length": length}

    def _iso_pairs(self, E, a, values):
        """``(line (K,), segment (K,))``: every pair where segment ``E[segment]`` (not parallel
        to the lines) spans the value ``values[line]`` in coordinate ``a`` (ends included). A
        few lines: candidates from their rows / columns of the segment grid (a pair may come
        twice: its equal crossings are merged by the caller); many lines: one scan of all."""
        got = self._segment_grid().line_candidates(a, values, limit=len(E))
        if got is not None:
            li, eid = got
            fa, fb = E[eid, 0, a], E[eid, 1, a]
            c = values[li]
            ok = (np.maximum(fa, fb) > np.minimum(fa, fb)) & (np.minimum(fa, fb) <= c) & (c <= np.maximum(fa, fb))
            return li[ok], eid[ok]
        fa, fb = E[:, 0, a], E[:, 1, a]
        lo_e, hi_e = np.minimum(fa, fb), np.maximum(fa, fb)
        order = np.argsort(values, kind="stable")
        sv = values[order]
        i0 = np.searchsorted(sv, lo_e, side="left")
        i1 = np.searchsorted(sv, hi_e, side="right")
        cnt = np.where(hi_e > lo_e, i1 - i0, 0)
        eid = np.repeat(np.arange(len(E)), cnt)
        li = order[np.repeat(i0, cnt) + (np.arange(eid.size) - np.repeat(np.cumsum(cnt) - cnt, cnt))]
        return li, eid

    # ------------------------------------------------------------------ composition
    def split_curves(self, ctrl, eps=1e-12):
        """Split Bézier curves ``ctrl (N, k+1, 2)`` (UV) where the island's map changes.

        The curves are intersected exactly (Bézier–line roots) with the segments of
        :meth:`edges` found through their grid (:class:`~.mesh_index.SegmentGrid`); every piece
        between consecutive crossings lies in one region of one affine map, the map of the
        triangle holding its middle. Returns ``(curve (M,), t0 (M,), t1 (M,), tri (M,))``
        sorted by curve then t (``tri`` -1: the piece is outside the island)."""
        C = np.asarray(ctrl, dtype=float)
        N = C.shape[0]
        rc, rt = self._segment_grid().crossings(C)
        cc = np.concatenate([np.arange(N), np.arange(N), rc])
        tt = np.clip(np.concatenate([np.zeros(N), np.ones(N), rt]), 0.0, 1.0)
        o = np.lexsort((tt, cc))
        cc, tt = cc[o], tt[o]
        keep = np.ones(cc.size, bool)
        keep[1:] = (cc[1:] != cc[:-1]) | (tt[1:] - tt[:-1] > eps)
        cc, tt = cc[keep], tt[keep]
        last = np.ones(cc.size, bool)                   # the end parameter 1 stays exactly
        last[:-1] = cc[1:] != cc[:-1]
        tt[last] = 1.0
        same = cc[1:] == cc[:-1]
        curve, t0, t1 = cc[:-1][same], tt[:-1][same], tt[1:][same]
        mid = _bez_eval(C[curve], 0.5 * (t0 + t1))
        tri, _ = self.locate(mid[:, 0], mid[:, 1])
        return curve, t0, t1, tri

    def compose_glyph_segments(self, ctrl_uv, degree, tol, page_matrix, mode="cubic", world=False):
        """See :func:`compose_glyph_segments` (the text style's composition stage)."""
        return compose_glyph_segments(self, ctrl_uv, degree, tol, page_matrix, mode, world)

    def map_control_points(self, tri, ctrl_uv):
        """Affine image in 3D of UV control points ``(M, k+1, 2)`` by triangles ``tri (M,)``."""
        return self.corners[tri, 0][:, None] + np.einsum(
            "mki,mij->mkj", ctrl_uv - self.uv[tri, 0][:, None], self.jac[tri])

    def compose(self, ctrl):
        """EXACT composition of Bézier curves ``ctrl (N, k+1, 2)`` in UV with the island.

        Returns ``(curve (M,), t_range (M, 2), points (M, k+1, 3), inside (M,))``: piece i
        evaluated at s in [0, 1] equals S(C(t0 + s (t1 - t0))) -- the affine image of a Bézier
        is a Bézier of the same degree. Pieces outside the island have ``inside`` False and
        NaN points."""
        C = np.asarray(ctrl, dtype=float)
        curve, t0, t1, tri = self.split_curves(C)
        seg = C[curve]                                   # whole curves (t0 = 0, t1 = 1) as they are
        part = np.flatnonzero((t0 > 0) | (t1 < 1))
        if part.size:
            seg[part] = bz.segment(seg[part], t0[part], t1[part])
        pts = np.full(seg.shape[:2] + (3,), np.nan)
        ok = tri >= 0
        if ok.any():
            pts[ok] = self.map_control_points(tri[ok], seg[ok])
        return curve, np.stack([t0, t1], 1), pts, ok


def _bez_eval(C, t):
    """Points of Bézier curves ``C (M, k+1, D)`` at ``t (M,)`` -> ``(M, D)``."""
    k = C.shape[1] - 1
    t = np.asarray(t, float)[:, None]
    from math import comb
    out = np.zeros((C.shape[0], C.shape[2]))
    for i in range(k + 1):
        out += comb(k, i) * t ** i * (1 - t) ** (k - i) * C[:, i]
    return out


_B2P = {}


def _bernstein_roots(f):
    """Real roots in [0, 1] of polynomials in Bernstein form ``f (K, k+1)`` (k <= 3).

    Robust for every degree drop: the power form's derivative (a quadratic) is solved in closed
    form (stable formula) to cut [0, 1] into at most three monotone intervals; every interval
    whose end values differ in sign holds exactly one root, found by 52 vectorised bisections
    (to the last bit). A root where f only touches zero without a sign change is not a crossing.
    Returns ``(roots (R,), owner (R,))``."""
    K, k1 = f.shape
    k = k1 - 1
    if k not in _B2P:
        from math import comb
        M = np.zeros((k1, k1))          # power coefficient j of Bernstein basis i
        for i in range(k1):
            for j in range(i, k1):
                M[i, j] = comb(k, i) * comb(k - i, j - i) * (-1) ** (j - i)
        _B2P[k] = M
    a = f @ _B2P[k]                      # (K, k+1): a0 + a1 t + ...
    a = np.concatenate([a, np.zeros((K, 4 - k1))], 1) if k1 < 4 else a
    # critical points: a1 + 2 a2 t + 3 a3 t^2 = 0
    A, B, C = 3 * a[:, 3], 2 * a[:, 2], a[:, 1]
    scale = np.abs(A) + np.abs(B) + np.abs(C) + 1e-300
    quad = np.abs(A) > 1e-14 * scale
    disc = B * B - 4 * A * C
    sq = np.sqrt(np.maximum(disc, 0.0))
    q = -0.5 * (B + np.where(B >= 0, sq, -sq))
    with np.errstate(divide="ignore", invalid="ignore"):
        c1 = np.where(quad, q / np.where(quad, A, 1.0), np.where(np.abs(B) > 0, -C / np.where(B != 0, B, 1.0), 2.0))
        c2 = np.where(quad & (q != 0), C / np.where(q != 0, q, 1.0), 2.0)
    c1 = np.where(quad & (disc < 0), 2.0, c1)
    c2 = np.where(quad & (disc < 0), 2.0, c2)
    cuts = np.sort(np.clip(np.stack([c1, c2], 1), 0.0, 1.0), axis=1)
    edges = np.concatenate([np.zeros((K, 1)), cuts, np.ones((K, 1))], 1)     # (K, 4)
    lo, hi = edges[:, :-1], edges[:, 1:]                                     # (K, 3)
    aa = a[:, None, :]
    flo = ((aa[..., 3] * lo + aa[..., 2]) * lo + aa[..., 1]) * lo + aa[..., 0]
    fhi = ((aa[..., 3] * hi + aa[..., 2]) * hi + aa[..., 1]) * hi + aa[..., 0]
    has = (hi > lo) & (((flo <= 0) & (fhi >= 0)) | ((flo >= 0) & (fhi <= 0))) & ~((flo == 0) & (fhi == 0))
    kk, jj = np.nonzero(has)
    if kk.size == 0:
        return np.zeros(0), np.zeros(0, np.int64)
    x0, x1 = lo[kk, jj], hi[kk, jj]
    f0 = flo[kk, jj]
    ak = a[kk]
    exact0 = f0 == 0
    a3, a2, a1, a0 = ak[:, 3], ak[:, 2], ak[:, 1], ak[:, 0]
    for _ in range(10):                  # bracket to 2^-10, then safeguarded Newton
        m = 0.5 * (x0 + x1)
        fm = ((a3 * m + a2) * m + a1) * m + a0
        left = (fm == 0) | ((fm > 0) != (f0 > 0))
        x1 = np.where(left, m, x1)
        x0 = np.where(left, x0, m)
        f0 = np.where(left, f0, fm)
    r = 0.5 * (x0 + x1)
    for _ in range(4):
        fr = ((a3 * r + a2) * r + a1) * r + a0
        dr = (3 * a3 * r + 2 * a2) * r + a1
        with np.errstate(divide="ignore", invalid="ignore"):
            rn = r - fr / dr
        ok = np.isfinite(rn) & (rn >= x0) & (rn <= x1)
        r = np.where(ok, rn, r)
    # where Newton did not settle, bisect to the last bit
    fr = ((a3 * r + a2) * r + a1) * r + a0
    fs = np.abs(f).max(1)[kk] + 1e-300
    bad = np.flatnonzero(np.abs(fr) > 1e-13 * fs)
    if bad.size:
        y0, y1, g0 = x0[bad], x1[bad], f0[bad]
        b3, b2, b1, b0 = a3[bad], a2[bad], a1[bad], a0[bad]
        for _ in range(44):
            m = 0.5 * (y0 + y1)
            fm = ((b3 * m + b2) * m + b1) * m + b0
            left = (fm == 0) | ((fm > 0) != (g0 > 0))
            y1 = np.where(left, m, y1)
            y0 = np.where(left, y0, m)
            g0 = np.where(left, g0, fm)
        r[bad] = 0.5 * (y0 + y1)
    r = np.where(exact0, lo[kk, jj], r)
    return r, kk


def _cubic_real_roots(c):
    """Real roots of monic cubics ``t^3 + c2 t^2 + c1 t + c0`` (``c (K, 4)`` power coefficients,
    c3 = 1), vectorised (Cardano / trigonometric form). Returns ``(roots, owner)``."""
    b, cc, d = c[:, 2], c[:, 1], c[:, 0]
    p = cc - b * b / 3.0
    q = 2.0 * b ** 3 / 27.0 - b * cc / 3.0 + d
    disc = (q / 2.0) ** 2 + (p / 3.0) ** 3
    one = disc >= 0
    sq = np.sqrt(np.where(one, disc, 0.0))
    x1 = np.cbrt(-q / 2.0 + sq) + np.cbrt(-q / 2.0 - sq)
    m = np.sqrt(np.maximum(-p / 3.0, 0.0))
    arg = np.clip(np.where(m > 0, (-q / 2.0) / np.where(m > 0, m ** 3, 1.0), 0.0), -1.0, 1.0)
    th = np.arccos(arg) / 3.0
    three = np.stack([2 * m * np.cos(th), 2 * m * np.cos(th - 2 * np.pi / 3),
                      2 * m * np.cos(th - 4 * np.pi / 3)], 1)
    idx1 = np.flatnonzero(one)
    idx3 = np.flatnonzero(~one)
    roots = np.concatenate([x1[idx1], three[idx3].ravel()]) - np.concatenate(
        [b[idx1], np.repeat(b[idx3], 3)]) / 3.0
    owner = np.concatenate([idx1, np.repeat(idx3, 3)])
    return roots, owner


# ============================================================================ page output
def compose_glyph_segments(surf, ctrl_uv, degree, tol, page_matrix, mode="cubic", world=False):
    """Glyph segments on a mesh island -> page cubics (the text style's composition stage).

    ctrl_uv ``(S, 4, 2)`` (lines use [:2]), degree ``(S,)`` 1 | 3. Every segment is composed
    exactly (:meth:`MeshSurface.compose`); a line piece maps to a 3D line, hence to a page line
    (exact, also in perspective); a cubic piece is a polynomial 3D cubic whose perspective image
    is a rational cubic, approximated by cubics within ``tol`` page units
    (:func:`~.compose.cubic_approximation`, guaranteed bound). Pieces off the island are returned
    as NaN cubics (the caller leaves them out: clipping to the island outline).
    Returns ``dict(parts=[(seg (K,), cubics (K, 4, 2), t (K, 2), world (K, 4, 3) | None)],
    pieces=int)`` as ``render._compose_surface``."""
    from .compose import cubic_approximation
    Pm = np.asarray(page_matrix, dtype=float)
    parts, n_pieces = [], 0
    for k in (1, 3):
        sel = np.flatnonzero(degree == k)
        if sel.size == 0:
            continue
        curve, tr, X, ok = surf.compose(ctrl_uv[sel, :k + 1])
        n_pieces += int(ok.sum())
        seg = sel[curve]
        M = curve.size
        cubs = np.full((M, 4, 2), np.nan)
        w3 = np.full((M, 4, 3), np.nan) if world else None
        idx = np.flatnonzero(ok)
        if k == 1 or mode != "cubic":
            if k == 1:
                E = X[idx][:, [0, 1]]                                    # (m, 2, 3)
            else:                                                        # polyline mode
                E = X[idx][:, [0, 3]]
            q = E @ Pm[:, :3].T + Pm[:, 3]
            p = q[..., :2] / q[..., 2:]
            lam = np.array([0.0, 1 / 3, 2 / 3, 1.0])[None, :, None]
            cubs[idx] = p[:, :1] + (p[:, 1:] - p[:, :1]) * lam
            if world:
                w3[idx] = E[:, :1] + (E[:, 1:] - E[:, :1]) * lam
            parts.append((seg, cubs, tr, w3))
            continue
        H = np.concatenate([X[idx], np.ones(X[idx].shape[:2] + (1,))], axis=2)
        fit = cubic_approximation(H, tol, projection=Pm)
        pi = fit.piece_index
        sr = fit.s_range
        trp = tr[idx][pi]
        t = trp[:, :1] + sr * (trp[:, 1:] - trp[:, :1])
        # scatter: the fitted cubics of kept pieces, NaN placeholders for outside pieces
        cnt = np.ones(M, dtype=np.int64)
        cnt[idx] = np.bincount(pi, minlength=idx.size)
        off = np.concatenate([[0], np.cumsum(cnt)[:-1]])
        K = int(cnt.sum())
        out_c = np.full((K, 4, 2), np.nan)
        out_t = np.repeat(tr, cnt, axis=0)
        out_seg = np.repeat(seg, cnt)
        local = np.arange(pi.size) - np.concatenate([[0], np.cumsum(np.bincount(pi, minlength=idx.size))[:-1]])[pi]
        pos = off[idx][pi] + local
        out_c[pos] = fit.cubics
        out_t[pos] = t
        out_w = None
        if world:
            out_w = np.full((K, 4, 3), np.nan)
            out_w[pos] = bz.segment(X[idx][pi], sr[:, 0], sr[:, 1])
        parts.append((out_seg, out_c, out_t, out_w))
    return {"parts": parts, "pieces": n_pieces}


# ============================================================================ constructors
def uv_sphere_mesh(segments=64, rings=32, radius=1.0, name="UVSphere"):
    """A UV sphere as Blender's ``primitive_uv_sphere_add`` lays it out: ``segments`` around,
    ``rings`` from pole to pole, UV = (longitude / 2 pi, latitude / pi) (one island, its seam at
    u = 0 | 1), smooth (unit radial) corner normals. Pole triangles keep their own UV corner."""
    i = np.arange(segments + 1)
    j = np.arange(rings + 1)
    lon = 2 * np.pi * i / segments
    lat = np.pi * j / rings - 0.5 * np.pi
    L, B = np.meshgrid(lon, lat, indexing="ij")
    P = radius * np.stack([np.cos(B) * np.cos(L), np.cos(B) * np.sin(L), np.sin(B)], -1).reshape(-1, 3)
    UV = np.stack([L / (2 * np.pi), (B + 0.5 * np.pi) / np.pi], -1).reshape(-1, 2)
    idx = np.arange((segments + 1) * (rings + 1)).reshape(segments + 1, rings + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    T = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    # vertices of a pole are one point in 3D: give them one index (seam vertices too)
    key = np.round(P / (1e-9 * radius)).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    uvs = UV[T]
    N = P[T] / radius
    return TriMesh(P[first], inv.ravel()[T],
                   uvs, N, name=name)


def plane_mesh(nx=8, ny=6, size=(2.0, 1.5), uv_affine=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), name="Plane"):
    """A planar grid mesh in z = 0 over ``[-w/2, w/2] x [-h/2, h/2]``, UV = the affine image
    ``uv_affine (2, 3)`` of the normalised grid coordinates (s, t) in [0, 1]^2."""
    w, h = size
    s, t = np.meshgrid(np.linspace(0, 1, nx + 1), np.linspace(0, 1, ny + 1), indexing="ij")
    P = np.stack([(s - 0.5) * w, (t - 0.5) * h, np.zeros_like(s)], -1).reshape(-1, 3)
    A = np.asarray(uv_affine, float)
    UV = (np.stack([s, t], -1).reshape(-1, 2) @ A[:, :2].T) + A[:, 2]
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    T = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return TriMesh(P, T, UV[T], None, name=name)
