"""Drawing -> pen layers: which pen draws what, as polylines in page mm (see :mod:`.passes`).

A :class:`PenLayer` is one pen (width, colour) with its polylines.  Tone bands: each stroke goes
to the widest pen not wider than it (fills: not wider than half their mean stem ``2A/P``), the
narrowest pen when none is; colour mode (more than one ink colour): one layer per colour (at most
``options.colors``, k-means in RGB) and pen.  Strokes in the paper colour are never drawn: filled
text's paper outlines erode its glyph regions geometrically instead, and counters are holes of
the even-odd glyph region."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import passes as ps


@dataclass
class PenLayer:
    id: int
    pen: float                      # mm
    color: tuple                    # rgb 0..1
    lines: list = field(default_factory=list)    # (n, 2) page mm, y up
    name: str = ""


def _same(c, paper):
    return c is not None and max(abs(a - b) for a, b in zip(c, paper)) < 0.5 / 255


def _pick_pen(size, pens):
    """Index of the widest pen <= size (else the narrowest)."""
    ok = [i for i, p in enumerate(pens) if p <= size * (1 + 1e-9)]
    return ok[-1] if ok else 0


def _glyph_groups(strokes, paper):
    """Runs of consecutive filled-text contours of one glyph: ``list of list of index``."""
    groups, cur, key, seen_counter = [], [], None, False
    for i, s in enumerate(strokes):
        k = (s.source, s.meta.get("glyph"), s.width, s.color)
        ink = not _same(s.fill, paper)
        if cur and (k != key or (ink and seen_counter)):
            groups.append(cur)
            cur, seen_counter = [], False
        cur.append(i)
        key = k
        seen_counter |= not ink
    if cur:
        groups.append(cur)
    return groups


def _kmeans_colors(cols, k):
    """Cluster index per colour ``cols (n, 3)`` and the centres (farthest-point start, 20 steps)."""
    u, inv = np.unique(np.round(np.asarray(cols) * 255).astype(int), axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    if len(u) <= k:
        return inv, u / 255.0
    U = u / 255.0
    w = np.bincount(inv, minlength=len(u)).astype(float)
    cen = [U[np.argmax(w)]]
    for _ in range(k - 1):
        d = np.min([np.sum((U - c) ** 2, 1) for c in cen], axis=0)
        cen.append(U[np.argmax(d * w)])
    C = np.array(cen)
    for _ in range(20):
        lab = np.argmin(((U[:, None] - C[None]) ** 2).sum(-1), 1)
        for j in range(k):
            m = lab == j
            if m.any():
                C[j] = (U[m] * w[m, None]).sum(0) / w[m].sum()
    lab = np.argmin(((U[:, None] - C[None]) ** 2).sum(-1), 1)
    return lab[inv], C


def plan(drawing, options):
    """``(layers: list of PenLayer, info dict)`` for ``drawing`` with validated ``options``."""
    drawing.validate()
    paper = tuple(drawing.background) if drawing.background is not None else (1.0, 1.0, 1.0)
    pens, tol = options.pen_widths, options.tolerance
    strokes = drawing.strokes
    items = []          # (pen index, rgb, (n, 2) line, drawing-order key)
    info = {"strokes_in": len(strokes), "paper_strokes_skipped": 0, "glyph_regions": 0,
            "fill_regions": 0, "offset_strokes": 0, "swept_strokes": 0}
    tf = [i for i, s in enumerate(strokes) if s.style == "text-fill" and s.fill is not None and s.closed]
    tfs = set(tf)
    flat = ps.flatten_many([s.page for s in strokes], [s.kind == "cubic" for s in strokes], tol)
    # ---- filled glyphs: even-odd region, emboldened / eroded by their outline, then filled
    regions, rcol, rkey = [], [], []
    for g in _glyph_groups([strokes[i] for i in tf], paper):
        ss = [strokes[tf[j]] for j in g]
        rings = [flat[tf[j]] for j in g]
        reg = ps.evenodd_region(rings)
        w = ss[0].width
        if w > 0:
            sign = -1.0 if _same(ss[0].color, paper) else 1.0
            reg = _buffer(reg, sign * w / 2, tol)
        ink = next((s.fill for s in ss if not _same(s.fill, paper)), ss[0].color)
        regions.append(reg)
        rcol.append(ink)
        rkey.append(tf[g[0]])
    info["glyph_regions"] = len(regions)
    # ---- other strokes
    cl_lines, cl_closed, cl_w, cl_col, cl_key = [], [], [], [], []
    sw_lines, sw_w, sw_col, sw_key = [], [], [], []
    for i, s in enumerate(strokes):
        if i in tfs:
            continue
        pts = flat[i]
        if s.fill is not None and not _same(s.fill, paper) and s.closed and len(pts) >= 3:
            regions.append(ps.evenodd_region([pts]))
            rcol.append(s.fill)
            rkey.append(i)
            info["fill_regions"] += 1
        if _same(s.color, paper):
            info["paper_strokes_skipped"] += 1
            continue
        if s.variable_width:
            pts, t = ps.flatten(s.page, s.kind == "cubic", tol, params=True)
            nw = s.node_widths()
            nw = np.interp(t, np.arange(len(nw), dtype=float), nw)
            sw_lines.append(pts)
            sw_w.append(nw)
            sw_col.append(s.color)
            sw_key.append(i)
        elif s.node_widths()[0] > 0:
            cl_lines.append(pts)
            cl_closed.append(s.closed)
            cl_w.append(float(s.node_widths()[0]))
            cl_col.append(s.color)
            cl_key.append(i)
    # constant widths: ⌈w / pen⌉ offsets with the pen of the stroke's band
    info["offset_strokes"] = len(cl_lines)
    cw = np.asarray(cl_w)
    for k, pen in enumerate(pens):
        sel = [i for i in range(len(cl_lines)) if _pick_pen(cw[i], pens) == k]
        if not sel:
            continue
        L, o = ps.constant_passes([cl_lines[i] for i in sel], [cl_closed[i] for i in sel],
                                  cw[sel], pen, tol)
        for line, j in zip(L, o.tolist()):
            items.append((k, cl_col[sel[j]], line, cl_key[sel[j]]))
    # variable widths: swept region filled + centreline
    info["swept_strokes"] = len(sw_lines)
    if sw_lines:
        sreg = ps.swept_regions(sw_lines, sw_w, tol)
        for j, (P, W) in enumerate(zip(sw_lines, sw_w)):
            k = _pick_pen(float(np.max(W)), pens)
            items.append((k, sw_col[j], P, sw_key[j]))
        regions += list(sreg)
        rcol += sw_col
        rkey += sw_key
    # fills, with the pen of half their mean stem width
    if regions:
        import shapely
        R = np.array(regions, dtype=object)
        A = shapely.area(R)
        Pm = np.maximum(shapely.length(shapely.boundary(R)), 1e-12)
        stem = 2 * A / Pm
        for k, pen in enumerate(pens):
            sel = np.flatnonzero([_pick_pen(x / 2, pens) == k for x in stem])
            if not sel.size:
                continue
            L, o = ps.fill_passes(R[sel], pen, tol, options.fill, options.hatch_angle)
            for line, j in zip(L, o.tolist()):
                items.append((k, rcol[sel[j]], line, rkey[sel[j]]))
    items.sort(key=lambda it: it[3])         # stable: the drawing's order, passes of a stroke together
    return _layers(items, pens, options.colors), info


def _buffer(reg, d, tol):
    import shapely
    return shapely.buffer(reg, d, quad_segs=ps.quad_segs(abs(d), tol))


def _layers(items, pens, max_colors):
    """Group ``(pen index, rgb, line, key)`` items into numbered :class:`PenLayer` s."""
    if not items:
        return []
    cols = np.array([it[1] for it in items], dtype=float)
    lab, C = _kmeans_colors(cols, max_colors)
    colour_mode = len(C) > 1
    keys = sorted({(int(l), it[0]) for l, it in zip(lab, items)})
    layers = {}
    for n, (c, k) in enumerate(keys, start=1):
        rgb = tuple(float(x) for x in C[c])
        hexc = "#%02x%02x%02x" % tuple(int(round(255 * x)) for x in rgb)
        name = f"{n} pen {pens[k]:g}mm" + (f" {hexc}" if colour_mode else "")
        layers[(c, k)] = PenLayer(n, pens[k], rgb, [], name)
    for l, it in zip(lab.tolist(), items):
        layers[(l, it[0])].lines.append(np.asarray(it[2], dtype=float))
    return [layers[k] for k in keys]


__all__ = ["PenLayer", "plan"]
