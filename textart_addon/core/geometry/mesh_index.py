"""Where the piecewise-affine map of a UV island changes, and a spatial index of those lines.

The map UV -> 3D of a triangle mesh is affine per triangle. Exact composition splits a curve
where the map changes, which is at a triangle edge -- but not at every triangle edge: across an
interior edge whose two triangles have the *same* affine map (a planar region with an affine UV
map, e.g. a subdivided flat face) nothing changes, and a piece crossing it is still the affine
image of one map. :func:`split_edges` keeps only the edges where the map changes (island
boundary, non-manifold edges, and interior edges whose two maps differ by more than ``rel`` of
the model size); :func:`merge_collinear` joins chains of collinear split edges into one segment
(the halves of a subdivided edge); :class:`SegmentGrid` bins the segments in a uniform UV grid
with their data stored in cell order (contiguous reads), and :meth:`SegmentGrid.crossings`
intersects Bézier curves with them exactly (Bézier–line roots).
"""
from __future__ import annotations

import numpy as np

from . import bezier as bz

__all__ = ["components", "split_edges", "merge_collinear", "SegmentGrid"]


def components(n, i, j):
    """Connected components of ``n`` nodes joined by the pairs ``i, j (K,)``: ``(n,)`` label
    of every node (the smallest node of its component). Vectorised union–find (hooking and
    pointer jumping)."""
    parent = np.arange(n)
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    while i.size:
        pi, pj = parent[i], parent[j]
        diff = pi != pj
        if not diff.any():
            break
        i, j, pi, pj = i[diff], j[diff], pi[diff], pj[diff]
        np.minimum.at(parent, np.maximum(pi, pj), np.minimum(pi, pj))
        while True:                                     # pointer jumping to the roots
            nxt = parent[parent]
            if np.array_equal(nxt, parent):
                break
            parent = nxt
    return parent


def split_edges(uv, corners, jac, size, rel=1e-12, ids=None):
    """UV edges ``(E, 2, 2)`` where the island's map changes.

    uv ``(n, 3, 2)`` welded corner UVs (a shared edge is bit-identical on both sides), corners
    ``(n, 3, 3)``, jac ``(n, 2, 3)`` the per-triangle affine maps. An interior edge shared by
    exactly two triangles is dropped when each triangle's map sends the other's opposite corner
    to its 3D position within ``rel * size`` (then the two maps coincide: they already agree on
    the shared edge). Every other edge (boundary, non-manifold, a fold or a kink) is kept.
    ``ids (n, 3)``: welded corner ids (equal id = equal UV), for a faster integer sort."""
    a = uv.reshape(-1, 2)
    b = uv[:, [1, 2, 0]].reshape(-1, 2)
    flip = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    p = np.where(flip[:, None], b, a)
    q = np.where(flip[:, None], a, b)
    if ids is not None:
        ia, ib = ids.ravel(), ids[:, [1, 2, 0]].ravel()
        key = np.minimum(ia, ib) * (int(ids.max()) + 1) + np.maximum(ia, ib)
        o = np.argsort(key, kind="stable")
        ks = key[o]
        new = np.ones(o.size, bool)
        new[1:] = ks[1:] != ks[:-1]
        ps, qs = p[o], q[o]
    else:
        o = np.lexsort((q[:, 1], q[:, 0], p[:, 1], p[:, 0]))
        ps, qs = p[o], q[o]
        new = np.ones(o.size, bool)
        new[1:] = np.any(ps[1:] != ps[:-1], 1) | np.any(qs[1:] != qs[:-1], 1)
    first = np.flatnonzero(new)
    cnt = np.diff(np.append(first, o.size))
    keep = cnt != 2
    two = np.flatnonzero(cnt == 2)
    if two.size:
        e1, e2 = o[first[two]], o[first[two] + 1]
        t1, t2 = e1 // 3, e2 // 3
        c1, c2 = (e1 % 3 + 2) % 3, (e2 % 3 + 2) % 3             # the opposite corners

        def dev(ta, tb, cb):                                     # map of ta at tb's corner cb
            X = corners[ta, 0] + np.einsum("ki,kij->kj", uv[tb, cb] - uv[ta, 0], jac[ta])
            return np.linalg.norm(X - corners[tb, cb], axis=1)
        same = np.maximum(dev(t1, t2, c2), dev(t2, t1, c1)) <= rel * size
        keep[two] = ~same
    g = first[keep]
    return np.stack([ps[g], qs[g]], 1)


def merge_collinear(E, rel=1e-12):
    """Chains of collinear edges ``E (E, 2, 2)`` joined into single segments ``(E', 2, 2)``.

    A vertex where exactly two edges meet, pointing in opposite directions within ``rel``
    (sine of the angle), is passed through; every chain of edges passed through this way
    becomes the segment between its two end vertices (the inner vertices lie on it within
    ``rel`` of its length)."""
    m = E.shape[0]
    if m < 2:
        return E
    pts = E.reshape(-1, 2)
    _, vid = np.unique(pts, axis=0, return_inverse=True)
    vid = vid.ravel()
    deg = np.bincount(vid)
    o = np.argsort(vid, kind="stable")
    vs = vid[o]
    two = np.flatnonzero((deg[vs] == 2) & np.r_[vs[1:] == vs[:-1], False])   # first of a pair
    i, j = o[two], o[two + 1]                         # endpoint slots of the two edges
    ei, ej = i // 2, j // 2
    di = pts[i ^ 1] - pts[i]                          # from the vertex to each edge's other end
    dj = pts[j ^ 1] - pts[j]
    cr = di[:, 0] * dj[:, 1] - di[:, 1] * dj[:, 0]
    dot = np.einsum("kj,kj->k", di, dj)
    ni, nj = np.linalg.norm(di, axis=1), np.linalg.norm(dj, axis=1)
    through = (np.abs(cr) <= rel * ni * nj) & (dot < 0) & (ei != ej)
    if not through.any():
        return E
    lab = components(m, ei[through], ej[through])
    # the ends of a chain are the vertices that occur once in it
    key = lab[np.repeat(np.arange(m), 2)] * (deg.size + 1) + vid
    uk, inv, kc = np.unique(key, return_inverse=True, return_counts=True)
    end = kc[inv.ravel()] == 1
    slot = np.flatnonzero(end)
    cl = lab[slot // 2]
    oc = np.argsort(cl, kind="stable")
    slot, cl = slot[oc], cl[oc]
    ncl = np.bincount(cl, minlength=m)
    roots = np.flatnonzero(lab == np.arange(m))
    good = roots[ncl[roots] == 2]                      # a chain with two ends (always, but safe)
    bad = np.isin(lab, roots[ncl[roots] != 2])
    st = np.searchsorted(cl, good)
    merged = np.stack([pts[slot[st]], pts[slot[st + 1]]], 1)
    return np.concatenate([merged, E[bad]])


class SegmentGrid:
    """Split segments ``(E, 2, 2)`` of an island binned in a uniform UV grid.

    The cell is ``density A / L`` (A the island's UV area -- default its box --, L the total
    segment length; for a triangulation of edge length h, A / L ~ h / 3), clamped to
    [ext/2048, ext]; segments longer than a cell are binned by
    sub-segments of at most one cell (collinear, endpoints interpolated), so binning stays
    linear. Per cell the entries are stored contiguously: ends ``a, b (K, 2)`` (their boxes
    and directions are recomputed from them, bit-identically)."""

    def __init__(self, E, lo, hi, area=None, density=2.0):
        self.lo = np.asarray(lo, float)
        ext = np.maximum(np.asarray(hi, float) - self.lo, 1e-300)
        A0, B0 = E[:, 0], E[:, 1]
        L = float(np.linalg.norm(B0 - A0, axis=1).sum())
        area = ext[0] * ext[1] if area is None else float(area)
        cell = density * area / max(L, 1e-300)
        cell = min(max(cell, float(ext.max()) / 2048), float(ext.max()))
        self.cell = cell
        self.G = G = np.maximum(1, np.ceil(ext / cell).astype(np.int64))
        span = np.abs(B0 - A0).max(1)
        m = np.maximum(1, np.ceil(span / cell).astype(np.int64))
        own = np.repeat(np.arange(E.shape[0]), m)
        k = np.arange(own.size) - np.repeat(np.cumsum(m) - m, m)
        f0 = (k / m[own])[:, None]
        f1 = ((k + 1) / m[own])[:, None]
        a = np.where(f0 == 0, A0[own], A0[own] + f0 * (B0[own] - A0[own]))
        b = np.where(f1 == 1, B0[own], A0[own] + f1 * (B0[own] - A0[own]))
        slo, shi = np.minimum(a, b), np.maximum(a, b)
        c0 = self._cell(slo)
        c1 = self._cell(shi)
        nx, ny = c1[:, 0] - c0[:, 0] + 1, c1[:, 1] - c0[:, 1] + 1
        cnt = nx * ny
        rep = np.repeat(np.arange(a.shape[0]), cnt)
        loc = np.arange(rep.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        cid = (c0[rep, 1] + loc // nx[rep]) * G[0] + c0[rep, 0] + loc % nx[rep]
        order = np.argsort(cid, kind="stable")
        self.start = np.searchsorted(cid[order], np.arange(G[0] * G[1] + 1))
        r = rep[order]
        self.a, self.b = a[r], b[r]             # boxes and directions are recomputed exactly
        self.seg = own[r]                       # the entry's segment (index into E)
        self.n_segments = E.shape[0]
        self._band = None

    def line_candidates(self, a, values, limit=None):
        """Segments that may meet the lines ``coordinate a == values (L,)``: ``(line (K,),
        segment (K,))`` -- every segment whose ``a`` range holds the value is among them
        (possibly several times), found in the line's row (``a`` = 1) or column (``a`` = 0)
        of cells; ``None`` when that is more than ``limit`` entries (scan all segments)."""
        values = np.asarray(values, dtype=float)
        G0, G1 = int(self.G[0]), int(self.G[1])
        with np.errstate(invalid="ignore"):
            r = np.clip(np.floor((np.nan_to_num(values) - self.lo[a]) / self.cell),
                        0, self.G[a] - 1).astype(np.int64)
        if self._band is None:                        # entries per column, per row
            per = np.diff(self.start).reshape(G1, G0)
            self._band = (per.sum(0), per.sum(1))
        if limit is not None and int(self._band[a][r].sum()) > limit:
            return None
        if a == 1:                                    # a row: one contiguous range of cells
            s0, s1 = self.start[r * G0], self.start[(r + 1) * G0]
            cnt = s1 - s0
            line = np.repeat(np.arange(values.size), cnt)
            ent = np.repeat(s0 - np.cumsum(cnt) + cnt, cnt) + np.arange(line.size)
            return line, self.seg[ent]
        cid = (np.arange(G1)[None, :] * G0 + r[:, None]).ravel()      # a column: (L * G1,)
        s0 = self.start[cid]
        cnt = self.start[cid + 1] - s0
        line = np.repeat(np.repeat(np.arange(values.size), G1), cnt)
        ent = np.repeat(s0 - np.cumsum(cnt) + cnt, cnt) + np.arange(line.size)
        return line, self.seg[ent]

    def _cell(self, p):
        return np.clip(np.floor((p - self.lo) / self.cell).astype(np.int64), 0, self.G - 1)

    def _halves(self, C, max_cells=2.0, depth=10):
        """Halves of curves ``C (N, k+1, 2)`` until each control box spans at most
        ``max_cells`` cells: ``(pieces (M, k+1, 2), parent (M,), t0 (M,), t1 (M,))``."""
        par = np.arange(C.shape[0])
        ta, tb = np.zeros(par.size), np.ones(par.size)
        out = []
        S = C
        for _ in range(depth):
            big = (S.max(1) - S.min(1)).max(1) > max_cells * self.cell
            if not big.any():
                break
            sm = ~big
            out.append((S[sm], par[sm], ta[sm], tb[sm]))
            L, R = bz.subdivide(S[big], 0.5)
            m = 0.5 * (ta[big] + tb[big])
            S = np.concatenate([L, R])
            par = np.concatenate([par[big], par[big]])
            ta, tb = np.concatenate([ta[big], m]), np.concatenate([m, tb[big]])
        out.append((S, par, ta, tb))
        return tuple(np.concatenate(x) for x in zip(*out))

    def crossings(self, C):
        """Parameters where Bézier curves ``C (N, k+1, 2)`` (k <= 3) cross a segment:
        ``(curve (R,), t (R,))`` (unsorted; a crossing at a shared end may appear twice)."""
        from .mesh import _bernstein_roots, _bez_eval
        S, par, ta, tb = self._halves(C)
        lo, hi = S.min(1), S.max(1)
        c0, c1 = self._cell(lo), self._cell(hi)
        nx, ny = c1[:, 0] - c0[:, 0] + 1, c1[:, 1] - c0[:, 1] + 1
        nc = nx * ny
        own = np.repeat(np.arange(S.shape[0]), nc)
        loc = np.arange(own.size) - np.repeat(np.cumsum(nc) - nc, nc)
        cid = (c0[own, 1] + loc // nx[own]) * self.G[0] + c0[own, 0] + loc % nx[own]
        s0 = self.start[cid]
        cnt = self.start[cid + 1] - s0
        own2 = np.repeat(own, cnt)
        ent = np.repeat(s0 - np.cumsum(cnt) + cnt, cnt) + np.arange(own2.size)
        ea, eb = self.a[ent], self.b[ent]
        slo, shi = np.minimum(ea, eb), np.maximum(ea, eb)       # exactly the binned boxes
        hlo, hhi = lo[own2], hi[own2]
        ov = np.flatnonzero((slo[:, 0] <= hhi[:, 0]) & (slo[:, 1] <= hhi[:, 1])
                            & (shi[:, 0] >= hlo[:, 0]) & (shi[:, 1] >= hlo[:, 1]))
        # a pair met in several cells is kept once: in the cell of its boxes' common low corner
        rc = self._cell(np.maximum(slo[ov], hlo[ov]))
        ov = ov[(rc[:, 1] * self.G[0] + rc[:, 0]) == np.repeat(cid, cnt)[ov]]
        own2, a, d = own2[ov], ea[ov], eb[ov] - ea[ov]
        if own2.size == 0:
            return np.zeros(0, np.int64), np.zeros(0)
        P = S[own2]
        f = (P[..., 1] - a[:, None, 1]) * d[:, None, 0] - (P[..., 0] - a[:, None, 0]) * d[:, None, 1]
        st = (f.min(1) <= 0) & (f.max(1) >= 0)                 # the control polygon straddles
        # ... and its projection on the segment meets it: the curve lies in the control hull, so
        # a crossing beyond an end of the segment (its line only) needs no root (kept with a
        # margin far wider than the on-segment tolerance below: the same crossings, bit for bit)
        dd = np.maximum(np.einsum("kj,kj->k", d, d), 1e-300)
        sc = ((P[..., 0] - a[:, None, 0]) * d[:, None, 0] + (P[..., 1] - a[:, None, 1]) * d[:, None, 1]) / dd[:, None]
        st &= (sc.max(1) >= -1e-6) & (sc.min(1) <= 1 + 1e-6)
        f, own2, a, d = f[st], own2[st], a[st], d[st]
        roots, rk = _bernstein_roots(f)
        o = own2[rk]
        X = _bez_eval(S[o], roots)
        dd = d[rk]
        s = np.einsum("kj,kj->k", X - a[rk], dd) / np.maximum(np.einsum("kj,kj->k", dd, dd), 1e-300)
        on = (s >= -1e-9) & (s <= 1 + 1e-9)
        o, r = o[on], roots[on]
        return par[o], ta[o] + r * (tb[o] - ta[o])
