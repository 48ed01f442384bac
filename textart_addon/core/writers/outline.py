"""Vectorised outlines of variable-width polylines, all strokes at once on packed arrays.

Each vertex is offset by ±n·w/2 along the join direction (the bisector of the incoming and
outgoing segment normals) scaled by the miter factor ``1/cos(turn/2)`` clamped to
``miter_limit``; at turns sharper than ``round_turn_deg`` the outer side gets a round join (arc
points every ``arc_step_deg``) and the inner side the clamped miter point.  Open strokes get
round caps (a few arc points), closed strokes two rings (left side forwards, right side
backwards: fill with the nonzero rule), single points a circle."""
from __future__ import annotations

import numpy as np

from ..drawing import index_ranges as _ranges
from ..geometry.bezier import basis


def flatten_packed(P, idx, segments_per_cubic=12):
    """Polyline approximations of the strokes ``idx`` of a :class:`~..drawing.Packed`:
    ``(pts (M, 2), start (len(idx)+1,), widths (M,))`` (cubics sampled uniformly, widths
    interpolated linearly between on-curve nodes, as ``drawing._flatten``)."""
    idx = np.asarray(idx, np.int64)
    a = P.start[idx]
    n = P.start[idx + 1] - a
    cub = P.cubic[idx] & (n >= 4)
    # node widths per stroke (every control point's width given -> every third)
    wa = P.wstart[idx]
    wn = P.wstart[idx + 1] - wa
    hasw = P.has_widths[idx] & (wn > 0)
    nodes = np.where(cub, (n - 1) // 3 + 1, n)
    every3 = hasw & cub & (wn == n) & (n > 1)
    nodes_w = np.where(hasw, np.where(every3, (wn - 1) // 3 + 1, wn), nodes)
    node_off = np.zeros(len(idx) + 1, np.int64)
    np.cumsum(nodes_w, out=node_off[1:])
    j = np.arange(node_off[-1]) - np.repeat(node_off[:-1], nodes_w)
    step = np.repeat(np.where(every3, 3, 1), nodes_w)
    wsrc = np.repeat(wa, nodes_w) + j * step
    NW = np.where(np.repeat(hasw, nodes_w), P.wvals[np.minimum(wsrc, max(len(P.wvals) - 1, 0))]
                  if len(P.wvals) else 0.0, np.repeat(P.width[idx], nodes_w))
    s = int(segments_per_cubic)
    k = (n - 1) // 3
    m = np.where(cub, k * s + 1, n)
    start = np.zeros(len(idx) + 1, np.int64)
    np.cumsum(m, out=start[1:])
    pts = np.empty((int(start[-1]), 2))
    W = np.empty(int(start[-1]))
    pl = ~cub
    if pl.any():
        src = _ranges(a[pl], n[pl])
        dst = _ranges(start[:-1][pl], n[pl])
        pts[dst] = P.pts[src]
        W[dst] = NW[_ranges(node_off[:-1][pl], n[pl])]
    if cub.any():
        ci = np.flatnonzero(cub)
        kc = k[ci]
        # segment q of stroke ci: control points a + 3q .. a + 3q + 3
        qn = np.arange(int(kc.sum())) - np.repeat(np.cumsum(kc) - kc, kc)
        sa = np.repeat(a[ci], kc) + 3 * qn
        C = np.stack([P.pts[sa], P.pts[sa + 1], P.pts[sa + 2], P.pts[sa + 3]], 1)   # (K, 4, 2)
        t = np.linspace(0, 1, s + 1)[:-1]
        b = basis(3, t)                                                 # (s, 4)
        Q = np.einsum("sj,kjd->ksd", b, C).reshape(-1, 2)
        nb = np.repeat(node_off[:-1][ci], kc) + qn              # node index of each segment start
        WQ = (NW[nb][:, None] * (1 - t) + NW[nb + 1][:, None] * t).reshape(-1)
        dst = _ranges(start[:-1][ci], kc * s)
        pts[dst] = Q
        W[dst] = WQ
        last = start[1:][ci] - 1
        pts[last] = P.pts[a[ci] + n[ci] - 1]
        W[last] = NW[node_off[1:][ci] - 1]
    return pts, start, W


def outlines(pts, start, widths, closed, arc_step_deg=30.0, miter_limit=2.0, round_turn_deg=35.0):
    """Outline polygons of packed polylines ``pts[start[i]:start[i+1]]`` with full widths
    ``widths`` (per point) and ``closed (S,)``.

    Returns ``(poly_pts (M, 2), poly_start (K+1,), owner (K,), sub (K,))``: polygon j is
    ``poly_pts[poly_start[j]:poly_start[j+1]]``, belongs to stroke ``owner[j]`` and is its
    ``sub[j]``-th polygon (0, or 1 for the second ring of a closed stroke).  Strokes that reduce
    to a point of zero width give no polygon."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    start = np.asarray(start, np.int64)
    W = np.maximum(np.asarray(widths, dtype=float).reshape(-1), 0.0) / 2.0
    closed = np.asarray(closed, bool)
    S = len(start) - 1
    N = len(pts)
    sid = np.repeat(np.arange(S), np.diff(start))
    # drop consecutive duplicates (the first point of each stroke is always kept)
    keep = np.ones(N, bool)
    if N > 1:
        same = np.linalg.norm(np.diff(pts, axis=0), axis=1) <= 1e-9
        keep[1:] = ~same | (sid[1:] != sid[:-1])
    cnt = np.bincount(sid[keep], minlength=S).astype(np.int64)
    Pk, Wk, sk = pts[keep], W[keep], sid[keep]
    st = np.zeros(S + 1, np.int64)
    np.cumsum(cnt, out=st[1:])
    # closed strokes: drop a last point equal to the first
    last = st[1:] - 1
    first = st[:-1]
    dropl = closed & (cnt > 2)
    if dropl.any():
        dl = dropl.copy()
        dl[dropl] = np.linalg.norm(Pk[first[dropl]] - Pk[last[dropl]], axis=1) < 1e-9
        if dl.any():
            k2 = np.ones(len(Pk), bool)
            k2[last[dl]] = False
            Pk, Wk, sk = Pk[k2], Wk[k2], sk[k2]
            cnt = cnt - dl
            st = np.zeros(S + 1, np.int64)
            np.cumsum(cnt, out=st[1:])
    ring = closed & (cnt >= 3)
    step = np.radians(arc_step_deg)
    n = len(Pk)
    first, last = st[:-1], st[1:] - 1
    # segment i: from vertex i to the next one of the same stroke (wrapping for rings)
    nxt = np.arange(1, n + 1)
    if S:
        nxt[last[cnt > 0]] = np.where(ring, first, last)[cnt > 0]
    d = Pk[np.minimum(nxt, n - 1)] - Pk if n else np.zeros((0, 2))
    L = np.hypot(d[:, 0], d[:, 1])
    valid = L > 0
    t_out = np.where(valid[:, None], d / np.where(valid, L, 1.0)[:, None], 0.0)
    prv = np.arange(-1, n - 1)
    if S:
        prv[first[cnt > 0]] = np.where(ring, last, first)[cnt > 0]
    t_in = t_out[np.maximum(prv, 0)] if n else t_out
    # open ends: the end vertex continues the last segment, the start the first
    is_last = np.zeros(n, bool)
    is_first = np.zeros(n, bool)
    ok = cnt > 0
    is_last[last[ok]] = ~ring[ok]
    is_first[first[ok]] = ~ring[ok]
    t_out = np.where(is_last[:, None], t_in, t_out)
    t_in = np.where(is_first[:, None], t_out, t_in)
    a = np.stack([-t_in[:, 1], t_in[:, 0]], 1)                 # incoming normal (left)
    b = np.stack([-t_out[:, 1], t_out[:, 0]], 1)
    m = a + b
    mn = np.hypot(m[:, 0], m[:, 1])
    m = np.where((mn < 1e-9)[:, None], t_in, m / np.where(mn < 1e-9, 1.0, mn)[:, None])
    c_half = np.maximum(np.einsum("ij,ij->i", m, a), 1e-6)
    miter = np.minimum(1.0 / c_half, miter_limit)
    cosang = np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0)
    turn = np.arccos(cosang)
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    sharp = turn >= np.radians(round_turn_deg)
    n_arc = np.where(sharp, np.maximum(1, np.ceil(turn / step)).astype(np.int64), 0)
    mp = m * (Wk * miter)[:, None]

    def side(sgn):
        outer = sharp & ((cross <= 0) if sgn > 0 else (cross > 0))
        c = np.where(outer, n_arc + 1, 1)
        off = np.cumsum(c) - c
        rv = np.repeat(np.arange(n), c)
        j = np.arange(int(c.sum())) - np.repeat(off, c)
        A0 = np.arctan2(sgn * a[:, 1], sgn * a[:, 0])
        A1 = np.arctan2(sgn * b[:, 1], sgn * b[:, 0])
        dA = (A1 - A0 + np.pi) % (2 * np.pi) - np.pi
        ang = A0[rv] + dA[rv] * j / np.maximum(n_arc[rv], 1)
        o = outer[rv]
        q = Pk[rv] + sgn * mp[rv]
        arc = Pk[rv] + Wk[rv][:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
        q = np.where(o[:, None], arc, q)
        return q, sk[rv]

    lq, ls = side(+1.0)
    rq, rs = side(-1.0)
    ncap = max(2, int(np.ceil(np.pi / step)))
    op = np.flatnonzero(~ring & (cnt >= 2))
    tj = np.arange(1, ncap) / ncap                              # interior cap points
    a_end = np.arctan2(b[last[op], 1], b[last[op], 0])
    ang = a_end[:, None] - np.pi * tj
    ec = Pk[last[op]][:, None] + Wk[last[op]][:, None, None] * np.stack([np.cos(ang), np.sin(ang)], 2)
    a_st = np.arctan2(-a[first[op], 1], -a[first[op], 0])
    ang = a_st[:, None] - np.pi * tj
    sc = Pk[first[op]][:, None] + Wk[first[op]][:, None, None] * np.stack([np.cos(ang), np.sin(ang)], 2)
    dots = np.flatnonzero((cnt == 1) & (Wk[np.minimum(first, max(n - 1, 0))] > 0)) if n else np.zeros(0, np.int64)
    nd = max(8, int(np.ceil(2 * np.pi / step)))
    td = np.linspace(0, 2 * np.pi, nd, endpoint=False)
    dc = Pk[first[dots]][:, None] + Wk[first[dots]][:, None, None] * np.stack([np.cos(td), np.sin(td)], 1)[None]
    # assemble: key (stroke, sub, part, position); parts 0 left, 1 end cap, 2 right reversed,
    # 3 start cap; rings: sub 0 = left, sub 1 = right reversed.
    rsub = ring[rs].astype(np.int64)
    gl, gr = np.arange(len(lq)), np.arange(len(rq))
    keys_s = np.concatenate([ls, np.repeat(op, ncap - 1), rs,
                             np.repeat(op, ncap - 1), np.repeat(dots, nd)])
    keys_sub = np.concatenate([np.zeros(len(lq), np.int64), np.zeros(len(op) * (ncap - 1), np.int64), rsub,
                               np.zeros(len(op) * (ncap - 1), np.int64), np.zeros(len(dots) * nd, np.int64)])
    keys_part = np.concatenate([np.zeros(len(lq), np.int64), np.ones(len(op) * (ncap - 1), np.int64),
                                np.full(len(rq), 2, np.int64), np.full(len(op) * (ncap - 1), 3, np.int64),
                                np.zeros(len(dots) * nd, np.int64)])
    keys_pos = np.concatenate([gl, np.arange(len(op) * (ncap - 1)), -gr, np.arange(len(op) * (ncap - 1)),
                               np.arange(len(dots) * nd)])
    allp = np.concatenate([lq, ec.reshape(-1, 2), rq, sc.reshape(-1, 2), dc.reshape(-1, 2)])
    # strokes reduced to one point emit no side points (their dot is the circle)
    single = np.concatenate([cnt[ls] == 1, np.zeros(len(op) * (ncap - 1), bool), cnt[rs] == 1,
                             np.zeros(len(op) * (ncap - 1), bool), np.zeros(len(dots) * nd, bool)])
    isdot = np.concatenate([np.zeros(len(allp) - len(dots) * nd, bool), np.ones(len(dots) * nd, bool)])
    sel = ~single | isdot
    order = np.lexsort((keys_pos[sel], keys_part[sel], keys_sub[sel], keys_s[sel]))
    allp = allp[sel][order]
    ko = keys_s[sel][order] * 2 + keys_sub[sel][order]
    brk = np.flatnonzero(np.diff(ko)) + 1 if len(ko) else np.zeros(0, np.int64)
    pstart = np.concatenate([[0], brk, [len(ko)]]).astype(np.int64) if len(ko) else np.zeros(1, np.int64)
    head = ko[pstart[:-1]] if len(ko) else np.zeros(0, np.int64)
    return allp, pstart, head // 2, head % 2
