"""Pen passes: every stroke and fill of a :class:`~..drawing.Drawing` as polylines of one pen.

Geometry is in page mm (origin bottom-left, y up) and exact up to ``tol``:

* curves are flattened so that every chord is within ``tol`` of its cubic (uniform subdivision
  with the second-difference bound ``|B - chord| <= (6/8) max|Δ²P| / n²``);
* a constant-width stroke of width ``w`` and a pen ``p`` becomes ``n = ⌈w/p⌉`` parallel offsets
  at the signed distances ``d_k = -(w-p)/2 + k (w-p)/(n-1)`` (adjacent passes at most ``p``
  apart, the outer ink edge exactly at ``w/2``).  The offsets at ``±r`` are the boundary of the
  polyline's round buffer of radius ``r`` (GEOS, round joins within ``tol``): the exact offset
  curve with its self-intersections trimmed, so no pass crosses itself or strays outside the
  stroke's ink band;
* filled regions (filled glyphs: their contours combined by the even-odd rule, the emboldening
  outline as an outer / the erosion as an inner parallel body ``R ⊕ w/2``; variable-width strokes:
  the union of the swept round pen of their widths) are covered by concentric passes (the
  boundaries of ``R ⊖ (p/2 + k p)``) or by hatch lines at the pen pitch inside ``R ⊖ p/2`` plus
  that ring; a variable-width stroke also keeps its centreline (its thin ends)."""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError


def _shapely():
    try:
        import shapely
    except ImportError:
        from . import missing_vpype
        raise missing_vpype() from None
    return shapely


# ---------------------------------------------------------------------------- flattening
def flatten(page, cubic, tol, params=False):
    """``(m, 2)`` polyline of a stroke's points ``page (n, 2)`` (a cubic chain when ``cubic``),
    every chord within ``tol`` mm of its curve.  ``params``: also return ``(m,)`` the chain
    parameter of every point (cubic i spans [i, i + 1]; a polyline's vertex index)."""
    page = np.asarray(page, dtype=float)
    if not cubic or len(page) < 4:
        return (page, np.arange(len(page), dtype=float)) if params else page
    C = np.stack([page[0:-1:3], page[1::3], page[2::3], page[3::3]], 1)       # (k, 4, 2)
    d2 = np.maximum(np.linalg.norm(C[:, 0] - 2 * C[:, 1] + C[:, 2], axis=1),
                    np.linalg.norm(C[:, 1] - 2 * C[:, 2] + C[:, 3], axis=1))
    n = np.maximum(1, np.ceil(np.sqrt(0.75 * d2 / tol))).astype(np.int64)      # segments per cubic
    tot = int(n.sum())
    seg = np.repeat(np.arange(len(C)), n)
    t = (np.arange(tot) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    b = np.stack([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t ** 2 * (1 - t), t ** 3], 1)
    P = np.einsum("sj,sjd->sd", b, C[seg])
    P = np.vstack([P, page[-1:]])
    return (P, np.append(seg + t, len(C))) if params else P


def flatten_many(pages, cubic, tol):
    """:func:`flatten` of many strokes at once: ``pages`` list of ``(n_i, 2)``, ``cubic`` list of
    bool -> list of ``(m_i, 2)`` polylines (one batched evaluation of all their cubics)."""
    out = [np.asarray(P, dtype=float) for P in pages]
    idx = [i for i, (P, c) in enumerate(zip(out, cubic)) if c and len(P) >= 4]
    if not idx:
        return out
    Cs = [np.stack([out[i][0:-1:3], out[i][1::3], out[i][2::3], out[i][3::3]], 1) for i in idx]
    k = np.array([len(C) for C in Cs])
    C = np.concatenate(Cs)                                                     # (K, 4, 2)
    d2 = np.maximum(np.linalg.norm(C[:, 0] - 2 * C[:, 1] + C[:, 2], axis=1),
                    np.linalg.norm(C[:, 1] - 2 * C[:, 2] + C[:, 3], axis=1))
    n = np.maximum(1, np.ceil(np.sqrt(0.75 * d2 / tol))).astype(np.int64)      # segments per cubic
    seg = np.repeat(np.arange(len(C)), n)
    t = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    b = np.stack([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t ** 2 * (1 - t), t ** 3], 1)
    P = np.einsum("sj,sjd->sd", b, C[seg])
    per = np.add.reduceat(n, np.concatenate([[0], np.cumsum(k)[:-1]]))        # segments per stroke
    ends = np.cumsum(per)
    P = np.insert(P, ends, np.array([out[i][-1] for i in idx]), axis=0)       # each stroke's end
    for i, part in zip(idx, np.split(P, ends + np.arange(1, len(ends) + 1))[:-1]):
        out[i] = part
    return out


def quad_segs(radius, tol):
    """Segments per quarter circle so that a round join of ``radius`` is within ``tol``."""
    r = float(radius)
    if r <= tol:
        return 1
    return int(min(64, max(1, math.ceil((math.pi / 2) / (2 * math.acos(1 - tol / r))))))


# ---------------------------------------------------------------------------- shapely helpers
def _rings_of(geoms):
    """``(lines: list of (m, 2), owner (L,))``: every boundary part of every geometry."""
    shapely = _shapely()
    geoms = np.asarray(geoms, dtype=object)
    parts, owner = shapely.get_parts(geoms, return_index=True)
    if not len(parts):
        return [], np.zeros(0, np.int64)
    xy, idx = shapely.get_coordinates(parts, return_index=True)
    cut = np.flatnonzero(np.diff(idx)) + 1
    lines = np.split(xy, cut)
    keep = np.unique(idx)
    return lines, np.asarray(owner)[keep]


def boundaries(geoms):
    """Boundary polylines of polygon geometries -> ``(lines, owner)``."""
    shapely = _shapely()
    g = np.asarray(geoms, dtype=object)
    ok = ~shapely.is_empty(g)
    if not ok.any():
        return [], np.zeros(0, np.int64)
    b = shapely.boundary(g[ok])
    lines, own = _rings_of(b)
    return lines, np.flatnonzero(ok)[own]


def _line_geoms(lines, closed):
    shapely = _shapely()
    out = []
    for L, c in zip(lines, closed):
        if len(L) < 2:
            L = np.vstack([L, L + 1e-9])
        if c and len(L) >= 3:
            out.append(shapely.linearrings(L))
        else:
            out.append(shapely.linestrings(L))
    return np.array(out, dtype=object)


# ---------------------------------------------------------------------------- strokes
def offset_distances(width, pen):
    """Signed offsets (mm) of the ``⌈width/pen⌉`` passes of a stroke of ``width``."""
    n = max(1, int(math.ceil(width / pen - 1e-9)))
    if n == 1:
        return np.zeros(1)
    return -(width - pen) / 2 + np.arange(n) * (width - pen) / (n - 1)


def constant_passes(lines, closed, widths, pen, tol):
    """Passes of constant-width strokes: ``lines`` list of ``(n, 2)``, ``closed`` and
    ``widths (S,)``.  Returns ``(passes: list of (m, 2), owner (L,))``."""
    shapely = _shapely()
    widths = np.asarray(widths, dtype=float)
    out, own = [], []
    radii_of = [np.unique(np.round(np.abs(offset_distances(w, pen)), 12)) for w in widths]
    # centrelines (odd pass counts, and every stroke thinner than 2 pens)
    for i, r in enumerate(radii_of):
        if r[0] == 0.0:
            L = lines[i]
            out.append(np.vstack([L, L[:1]]) if closed[i] and len(L) > 2 else L)
            own.append(i)
    # offsets at ±r: boundaries of the round buffers, batched by radius
    jobs = [(i, float(r)) for i, rs in enumerate(radii_of) for r in rs if r > 0]
    if jobs:
        idx = np.array([j[0] for j in jobs])
        rad = np.array([j[1] for j in jobs])
        geoms = _line_geoms([lines[i] for i in idx], [closed[i] for i in idx])
        q = quad_segs(rad.max(), tol)
        buf = shapely.buffer(geoms, rad, quad_segs=q)
        L, o = boundaries(buf)
        out += L
        own += idx[o].tolist()
    return out, np.asarray(own, np.int64)


# ---------------------------------------------------------------------------- regions
def swept_regions(lines, node_widths, tol):
    """Ink region of variable-width strokes: the union over segments of the convex hull of the
    two end discs (the swept round pen).  ``lines`` list of ``(n, 2)``, ``node_widths`` list of
    ``(n,)`` full widths.  Returns an object array of (multi)polygons."""
    shapely = _shapely()
    regs = []
    for P, W in zip(lines, node_widths):
        r = np.maximum(np.asarray(W, dtype=float) / 2, 0.0)
        if len(P) < 2 or not np.any(r > 0):
            regs.append(shapely.Polygon())
            continue
        q = quad_segs(r.max(), tol)
        discs = shapely.buffer(shapely.points(P), r, quad_segs=q)
        hulls = shapely.convex_hull(shapely.union(discs[:-1], discs[1:]))
        regs.append(shapely.union_all(hulls))
    return np.array(regs, dtype=object)


def evenodd_region(rings):
    """Even-odd region of closed contours (list of ``(n, 2)``): the symmetric difference of
    their (made valid) polygons — counters become holes, never white shapes."""
    shapely = _shapely()
    polys = [shapely.make_valid(shapely.Polygon(R)) for R in rings if len(R) >= 3]
    if not polys:
        return shapely.Polygon()
    reg = polys[0]
    for p in polys[1:]:
        reg = shapely.symmetric_difference(reg, p)
    return shapely.make_valid(reg)


def fill_passes(regions, pen, tol, mode="concentric", angle=45.0):
    """Pen paths filling polygon ``regions`` (object array) at the pen's pitch.
    Returns ``(passes, owner)``."""
    shapely = _shapely()
    regions = np.asarray(regions, dtype=object)
    out, own = [], []
    q = quad_segs(pen, tol)
    inset = 0.5 * pen
    cur = shapely.buffer(regions, -inset, quad_segs=q)
    alive = np.flatnonzero(~shapely.is_empty(cur))
    L, o = boundaries(cur[alive])
    out += L
    own += alive[o].tolist()
    if mode == "concentric":
        k = 1
        while alive.size:
            nxt = shapely.buffer(regions[alive], -(inset + k * pen), quad_segs=q)
            ok = ~shapely.is_empty(nxt)
            L, o = boundaries(nxt[ok])
            out += L
            own += alive[ok][o].tolist()
            alive = alive[ok]
            k += 1
            if k > 100000:
                break
        return out, np.asarray(own, np.int64)
    # hatch lines at the pen pitch inside R ⊖ p/2
    a = math.radians(angle)
    d = np.array([math.cos(a), math.sin(a)])
    nrm = np.array([-d[1], d[0]])
    for i in alive.tolist():
        g = cur[i]
        x0, y0, x1, y1 = shapely.bounds(g)
        corners = np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]])
        s = corners @ nrm
        t = corners @ d
        offs = np.arange(math.floor(s.min() / pen) * pen, s.max() + pen, pen)
        if not offs.size:
            continue
        A = offs[:, None] * nrm + (t.min() - 1) * d
        B = offs[:, None] * nrm + (t.max() + 1) * d
        mls = shapely.multilinestrings(list(np.stack([A, B], 1)))
        cut = shapely.intersection(mls, g)
        Lh, _ = _rings_of([cut])
        out += [x for x in Lh if len(x) >= 2]
        own += [i] * sum(1 for x in Lh if len(x) >= 2)
    return out, np.asarray(own, np.int64)


__all__ = ["flatten", "flatten_many", "quad_segs", "offset_distances", "constant_passes", "swept_regions",
           "evenodd_region", "fill_passes", "boundaries"]
