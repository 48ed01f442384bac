"""Text layout on UV islands of triangle meshes (paper 000, Section 4.1.1, on a second surface
kind: :class:`~textart_addon.core.geometry.mesh.MeshSurface`).

* Strips (Eq. 4.1) over each island: the island is cut across the text direction into strips of
  equal Euclidean height. An island is not a rectangle, so the height is measured on several
  across iso-lines clipped to the island (``samples`` of them, evenly over the along range): the
  arc-length speed ds/dt at an across parameter t is the mean speed of the iso-lines that are on
  the island at t. Every arc length is exact on the mesh (the map is affine per triangle: the
  length is piecewise linear in the parameter, with breakpoints at the triangle edges).
* Runs: every strip's bottom, middle and top lines are clipped to the island; a *run* is a
  maximal interval where all three lie on the island (one strip may give several runs).
* Line breaking (Eq. 4.2) over the runs, the arc-length glyph placement per run (along the run's
  middle line, 3D arc length, exact inversion of the piecewise-linear s(t)), one line height for
  every island and object, as for NURBS surfaces. The result is the same :class:`Layout` as
  :func:`~.layout.plan_layout` gives, so the rest of the text style is shared.
"""
from __future__ import annotations

import numpy as np

from ...errors import LayoutError, InputError
from .layout import Layout, fill_lines, words_of

__all__ = ["plan_mesh_layout", "island_heights", "island_runs", "concat_layouts"]


# ----------------------------------------------------------------------------- across height
def _across_table(surf, across, samples=9):
    """Exact across arc length of an island: ``(t (M,), s (M,))`` piecewise linear, monotone."""
    along = 1 - across
    a0, a1 = surf.domain[along]
    vals = a0 + (a1 - a0) * (np.arange(samples) + 0.5) / samples
    it = surf.iso_intervals(across, vals)
    ins = it["tri"] >= 0
    if not ins.any():
        c0, c1 = surf.domain[across]
        return np.array([c0, c1]), np.zeros(2)
    grid = np.unique(np.concatenate([it["t0"][ins], it["t1"][ins]]))
    mid = 0.5 * (grid[:-1] + grid[1:])
    speed = np.where(ins, it["length"] / np.maximum(it["t1"] - it["t0"], 1e-300), 0.0)
    tot = np.zeros(mid.size)
    cnt = np.zeros(mid.size)
    for k in range(samples):                       # a handful of lines: one search each
        m = np.flatnonzero((it["line"] == k) & ins)
        if m.size == 0:
            continue
        j = np.searchsorted(it["t0"][m], mid, side="right") - 1
        jj = np.clip(j, 0, m.size - 1)
        on = (j >= 0) & (mid <= it["t1"][m][jj])
        tot += np.where(on, speed[m][jj], 0.0)
        cnt += on
    sp = np.where(cnt > 0, tot / np.maximum(cnt, 1), 0.0)
    s = np.concatenate([[0.0], np.cumsum(sp * np.diff(grid))])
    return grid, s


def island_heights(surfaces, directions, samples=9):
    """Eq. 4.1 heights (across the text) of every island and their across tables."""
    tabs = [_across_table(s, 1 if d == "u" else 0, samples) for s, d in zip(surfaces, directions)]
    return np.array([t[1][-1] for t in tabs]), tabs


# ----------------------------------------------------------------------------- runs
def island_runs(surf, along, lo, mid, hi, min_length=0.0):
    """Runs of the strips ``[lo_j, hi_j]`` (across params, (n,)) of one island.

    Returns a dict: ``strip (R,)``, ``start (R+1,)`` offsets into the node arrays ``t`` (along
    parameter) and ``s`` (exact 3D arc length along the middle line from the run's start)."""
    n = lo.size
    across = 1 - along
    it = surf.iso_intervals(along, np.concatenate([lo, mid, hi]))      # lines 0..3n-1
    ins = it["tri"] >= 0
    line = it["line"]
    strip_of = line % n
    # union of the three lines' breakpoints per strip
    key_s = np.concatenate([strip_of, strip_of])
    key_t = np.concatenate([it["t0"], it["t1"]])
    o = np.lexsort((key_t, key_s))
    ks, kt = key_s[o], key_t[o]
    keep = np.ones(ks.size, bool)
    keep[1:] = (ks[1:] != ks[:-1]) | (kt[1:] > kt[:-1])
    ks, kt = ks[keep], kt[keep]
    same = ks[1:] == ks[:-1]
    st, a, b = ks[:-1][same], kt[:-1][same], kt[1:][same]
    m = 0.5 * (a + b)
    (d0, d1) = surf.domain[along]
    span = (d1 - d0) + 1.0
    # each line's intervals in one flat, offset search
    flat0 = it["t0"] + line * span
    ok_all = np.ones(st.size, bool)
    speed_mid = np.zeros(st.size)
    for r in range(3):
        ln = st + r * n
        j = np.searchsorted(flat0, m + ln * span, side="right") - 1
        jj = np.clip(j, 0, max(flat0.size - 1, 0))
        on = (j >= 0) & (line[jj] == ln) & (m <= it["t1"][jj]) & ins[jj] if flat0.size else np.zeros(st.size, bool)
        ok_all &= on
        if r == 1:
            speed_mid = np.where(on, it["length"][jj] / np.maximum(it["t1"][jj] - it["t0"][jj], 1e-300), 0.0)
    # maximal runs of consecutive good intervals within a strip (touching end to end)
    good = np.flatnonzero(ok_all)
    if good.size == 0:
        return {"strip": np.zeros(0, np.int64), "start": np.zeros(1, np.int64),
                "t": np.zeros(0), "s": np.zeros(0)}
    brk = np.ones(good.size, bool)
    brk[1:] = (good[1:] != good[:-1] + 1) | (st[good[1:]] != st[good[:-1]])
    run = np.cumsum(brk) - 1
    R = int(run[-1]) + 1
    seg_len = speed_mid[good] * (b[good] - a[good])
    # nodes: the start of every run, then every interval's end
    first = np.flatnonzero(brk)
    cnt = np.bincount(run, minlength=R) + 1
    start = np.concatenate([[0], np.cumsum(cnt)])
    t = np.empty(int(start[-1]))
    s = np.empty(int(start[-1]))
    t[start[:-1]] = a[good[first]]
    s[start[:-1]] = 0.0
    pos = np.arange(good.size) - first[run] + start[run] + 1
    t[pos] = b[good]
    cs = np.cumsum(seg_len)
    base = np.concatenate([[0.0], cs])[first][run]
    s[pos] = cs - base
    strip = st[good[first]]
    length = s[start[1:] - 1]
    sel = np.flatnonzero(length >= min_length)
    if sel.size != R:                              # drop short runs, re-pack
        idx = np.concatenate([np.arange(start[r], start[r + 1]) for r in sel]) if sel.size else np.zeros(0, np.int64)
        newcnt = cnt[sel]
        start = np.concatenate([[0], np.cumsum(newcnt)])
        t, s, strip = t[idx], s[idx], strip[sel]
    return {"strip": strip, "start": start, "t": t, "s": s}


def _run_t_of_s(runs_t, runs_s, start, run, s):
    """Along parameter at arc length ``s`` on runs ``run`` (exact inversion of the piecewise
    linear s(t); s clamped to the run)."""
    R = start.size - 1
    L = runs_s[start[1:] - 1]
    big = float(L.max()) + 1.0 if R else 1.0
    off = np.repeat(np.arange(R) * big, np.diff(start))
    sc = np.clip(s, 0.0, L[run]) + run * big
    return np.interp(sc, runs_s + off, runs_t)


# ----------------------------------------------------------------------------- orientation
def _page_jacobian(camera, P, d):
    """Page image of unit world directions ``d (n, 3)`` at points ``P (n, 3)``."""
    Pm = camera.page_matrix
    q = P @ Pm[:, :3].T + Pm[:, 3]
    g = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    dq = g @ Pm[:, :3].T
    return (dq[:, :2] * q[:, 2:] - q[:, :2] * dq[:, 2:]) / (q[:, 2:] ** 2)


def orient_islands(surfaces, camera, depth_map, direction="auto", samples=400):
    """Per island ``(direction, flip, mirror)``: the text reads left to right, upright and
    unmirrored on the page where the island is visible (as ``render._auto_orient``), from the
    triangle centroids (at most ``samples``)."""
    out = []
    for s in surfaces:
        n = s.n_triangles
        pick = np.linspace(0, n - 1, min(n, samples)).astype(np.int64)
        uvc = s.uv[pick].mean(1)
        P = s.corners[pick].mean(1)
        Su, Sv = s.jac[pick, 0], s.jac[pick, 1]
        vis = depth_map.visible(P) if depth_map is not None else np.ones(P.shape[0], bool)
        w = vis.astype(float) if vis.any() else np.ones(P.shape[0])
        Ju, Jv = _page_jacobian(camera, P, Su), _page_jacobian(camera, P, Sv)
        if direction == "auto":
            hu = np.sum(w * (np.abs(Ju[:, 0]) - np.abs(Ju[:, 1])))
            hv = np.sum(w * (np.abs(Jv[:, 0]) - np.abs(Jv[:, 1])))
            dirn = "v" if hv > hu + 0.25 * (abs(hu) + abs(hv)) else "u"
        else:
            dirn = direction
        Jx, Jy = (Ju, Jv) if dirn == "u" else (Jv, Ju)
        det = Jx[:, 0] * Jy[:, 1] - Jx[:, 1] * Jy[:, 0]
        out.append((dirn, bool(np.sum(w * Jy[:, 1]) < 0), bool(np.sum(w * np.sign(det)) < 0)))
        del uvc
    return out


def _orient_runs(surf, along, runs, mids, camera, depth_map, f0, m0, samples=12):
    """Per run ``(flip, mirror)`` from its visible middle-line points (None camera: f0, m0)."""
    R = runs["strip"].size
    if camera is None or R == 0:
        return np.full(R, f0), np.full(R, m0)
    L = runs["s"][runs["start"][1:] - 1]
    fr = (np.arange(samples) + 0.5) / samples
    run = np.repeat(np.arange(R), samples)
    t = _run_t_of_s(runs["t"], runs["s"], runs["start"], run, np.tile(fr, R) * L[run])
    c = mids[runs["strip"][run]]
    u, v = (t, c) if along == 0 else (c, t)
    tri, _ = surf.locate(u, v)
    ok = tri >= 0
    tri = np.where(ok, tri, 0)
    P = surf._map(tri, np.stack([u, v], 1))
    vis = (depth_map.visible(P) if depth_map is not None else np.ones(P.shape[0], bool)) & ok
    Ja = _page_jacobian(camera, P, surf.jac[tri, along])
    Jc = _page_jacobian(camera, P, surf.jac[tri, 1 - along])
    det = Ja[:, 0] * Jc[:, 1] - Ja[:, 1] * Jc[:, 0]
    w = vis.astype(float)
    has = np.bincount(run, weights=w, minlength=R) > 0
    mir = np.bincount(run, weights=w * np.sign(det), minlength=R) < 0
    flp = np.bincount(run, weights=w * Jc[:, 1], minlength=R) < 0
    return np.where(has, flp, f0), np.where(has, mir, m0)


# ----------------------------------------------------------------------------- layout
def plan_mesh_layout(surfaces, font, text, *, lines=None, line_height=None, direction="u",
                     flip=False, mirror=False, margin=0.25, letter_spacing=0.0, word_spacing=1.0,
                     repeat=True, min_line_length=1.0, max_word_gap=3.0, align="justify",
                     max_glyphs=3_000_000, camera=None, depth_map=None, orient_runs=False,
                     samples=9):
    """Lay ``text`` out on mesh islands (list of MeshSurface); the options mean what they mean
    in :func:`~.layout.plan_layout` (``direction``, ``flip``, ``mirror``: one value or one per
    island). ``orient_runs`` (with ``camera``): flip / mirror every run so that its visible part
    reads upright. Returns a :class:`Layout` whose ``line_*`` arrays are per run."""
    ns = len(surfaces)
    if ns == 0:
        raise LayoutError("no surfaces to lay text on")
    as_list = lambda x: list(x) if isinstance(x, (list, tuple, np.ndarray)) else [x] * ns
    dirs, flips, mirrors = as_list(direction), as_list(flip), as_list(mirror)
    for d in dirs:
        if d not in ("u", "v"):
            raise InputError(f"text direction must be 'u' or 'v', got {d!r}")
    words = words_of(text if text is not None else "")
    if not words:
        raise LayoutError("the text is empty: nothing to lay out")
    extent, upm = font.line_extent, font.units_per_em
    heights, tabs = island_heights(surfaces, dirs, samples)
    if not heights.max() > 0:
        raise LayoutError("no UV island has any height across the text direction")
    if line_height is None:
        lines = 30 if lines is None else lines
        if int(lines) < 1:
            raise InputError(f"the number of lines must be at least 1, got {lines}")
        line_height = heights.max() / int(lines)
    line_height = float(line_height)
    if not (line_height > 0 and np.isfinite(line_height)):
        raise InputError(f"the line height must be a positive number, got {line_height}")
    scale = line_height / extent
    marg = margin * line_height

    # strips and runs of every island
    R_surf, R_lo, R_hi, R_mid, R_len, R_flip, R_mirror = [], [], [], [], [], [], []
    R_t, R_s, R_cnt, strips = [], [], [], []
    for i, s in enumerate(surfaces):
        along = 0 if dirs[i] == "u" else 1
        H = heights[i]
        n = int(np.floor(H / line_height * (1 + 1e-9)))
        if n < 1:
            strips.append((1 - along, np.zeros(0)))
            continue
        grid, cum = tabs[i]
        cuts_s = np.linspace(0.0, H, n + 1)
        pad = 0.5 * (H / n - line_height)
        lo_s, hi_s = cuts_s[:-1] + pad, cuts_s[1:] - pad
        tt = np.interp(np.concatenate([cuts_s, lo_s, hi_s, 0.5 * (lo_s + hi_s)]), cum, grid)
        strips.append((1 - along, tt[:n + 1]))
        lo, hi, mid = tt[n + 1:2 * n + 1], tt[2 * n + 1:3 * n + 1], tt[3 * n + 1:]
        runs = island_runs(s, along, lo, mid, hi, min_length=min_line_length * line_height + 2 * marg)
        R = runs["strip"].size
        if R == 0:
            continue
        L = runs["s"][runs["start"][1:] - 1]
        if orient_runs:
            fr, mr = _orient_runs(s, along, runs, mid, camera, depth_map, bool(flips[i]), bool(mirrors[i]))
        else:
            fr, mr = np.full(R, bool(flips[i])), np.full(R, bool(mirrors[i]))
        # reading order: top strip first (across decreasing) unless flipped, runs left to right
        o = np.lexsort((np.arange(R), -runs["strip"] if not flips[i] else runs["strip"]))
        for r in o.tolist():
            a, b = runs["start"][r], runs["start"][r + 1]
            R_t.append(runs["t"][a:b])
            R_s.append(runs["s"][a:b])
            R_cnt.append(b - a)
            j = runs["strip"][r]
            R_surf.append(i)
            R_lo.append(lo[j])
            R_hi.append(hi[j])
            R_mid.append(mid[j])
            R_len.append(L[r])
            R_flip.append(fr[r])
            R_mirror.append(mr[r])
    if not R_surf:
        raise LayoutError(f"the line height {line_height:.4g} leaves no run of text on any UV island "
                          f"(tallest {heights.max():.4g}); use fewer lines or a smaller height")
    start = np.concatenate([[0], np.cumsum(R_cnt)])
    run_t, run_s = np.concatenate(R_t), np.concatenate(R_s)
    L_surf = np.asarray(R_surf)
    lengths = np.asarray(R_len)
    L_flip, L_mirror = np.asarray(R_flip, bool), np.asarray(R_mirror, bool)
    usable = lengths - 2 * marg
    nl = L_surf.size
    em = line_height * upm / extent
    estimate = float(np.sum(np.maximum(usable, 0)) / max(0.5 * em, 1e-300))
    if max_glyphs and estimate > max_glyphs:
        raise LayoutError(f"{nl} runs of text would place about {estimate:.3g} glyphs, more than the "
                          f"limit of {int(max_glyphs):,}; use fewer lines or a larger line height")
    fill = fill_lines(font, words, usable, scale, repeat, letter_spacing, word_spacing,
                      max_word_gap, align, min_line_length * line_height)
    gid, gline, gx0, chars, g_names, g_adv, g_cen, line_text, line_scale, word_len, cap_font = fill
    G = gid.size
    gsurf = L_surf[gline]
    gadv = g_adv[gid]
    rev_along = L_flip[gline] ^ L_mirror[gline]
    rev_across = L_flip[gline]
    sxw = line_scale[gline]
    s0 = marg + gx0 * sxw
    s1 = s0 + gadv * sxw
    Lg = lengths[gline]
    s0 = np.where(rev_along, Lg - s0, s0)
    s1 = np.where(rev_along, Lg - s1, s1)
    tt = _run_t_of_s(run_t, run_s, start, np.concatenate([gline, gline]), np.concatenate([s0, s1]))
    t0, t1 = tt[:G], tt[G:]
    L_across = np.stack([R_lo, R_hi], 1).astype(float)
    lo_a, hi_a = L_across[gline, 0], L_across[gline, 1]
    ext_a = (hi_a - lo_a) / extent
    a_across = np.where(rev_across, -ext_a, ext_a)
    b_across = np.where(rev_across, hi_a + font.descender * ext_a, lo_a - font.descender * ext_a)
    A = np.zeros((G, 2, 3))
    along_of = np.array([0 if d == "u" else 1 for d in dirs])[gsurf]
    r = np.arange(G)
    A[r, along_of, 0] = (t1 - t0) / gadv
    A[r, along_of, 2] = t0
    A[r, 1 - along_of, 1] = a_across
    A[r, 1 - along_of, 2] = b_across
    cen = np.einsum("gij,gj->gi", A[:, :, :2], g_cen[gid]) + A[:, :, 2]
    return Layout(
        glyph_names=g_names, surface=gsurf, glyph=gid, line=gline, affine=A, center_uv=cen,
        chars=chars, line_surface=L_surf, line_across=L_across, line_mid=np.asarray(R_mid, float),
        line_length=usable, line_capacity=cap_font, line_text=line_text, line_scale=line_scale,
        line_height=line_height, font_scale=scale, strips=strips, word_lengths=word_len,
        line_flip=L_flip, line_mirror=L_mirror)


def concat_layouts(parts, n_surfaces):
    """One :class:`Layout` of several made on subsets of a scene's surfaces (a scene mixing
    NURBS surfaces and mesh islands): ``parts`` is a list of ``(layout, index (n_i,))`` where
    ``index`` maps the layout's surface numbers to the scene's. Glyph tables are united (by
    glyph name), lines renumbered; every part must have the same line height."""
    names = list(dict.fromkeys(n for lay, _ in parts for n in lay.glyph_names))
    pos = {n: k for k, n in enumerate(names)}
    lh = {round(lay.line_height, 12) for lay, _ in parts}
    if len(lh) != 1:
        raise LayoutError(f"layouts with different line heights cannot be joined: {sorted(lh)}")
    cat = lambda xs: np.concatenate(xs) if xs else np.zeros(0)
    G, L, strips = [], [], [None] * n_surfaces
    off = 0
    for lay, idx in parts:
        idx = np.asarray(idx, dtype=np.int64)
        remap = np.array([pos[n] for n in lay.glyph_names], dtype=np.int64)
        G.append((idx[lay.surface], remap[lay.glyph], lay.line + off))
        L.append(idx[lay.line_surface])
        for k, st in enumerate(lay.strips):
            strips[int(idx[k])] = st
        off += lay.line_surface.size
    lays = [lay for lay, _ in parts]
    flags = lambda f: (None if any(getattr(l, f) is None for l in lays)
                       else cat([np.asarray(getattr(l, f), bool) for l in lays]))
    return Layout(
        glyph_names=names, surface=cat([g[0] for g in G]).astype(np.int64),
        glyph=cat([g[1] for g in G]).astype(np.int64), line=cat([g[2] for g in G]).astype(np.int64),
        affine=cat([l.affine for l in lays]).reshape(-1, 2, 3),
        center_uv=cat([l.center_uv for l in lays]).reshape(-1, 2),
        chars=[c for l in lays for c in l.chars], line_surface=cat(L).astype(np.int64),
        line_across=cat([np.asarray(l.line_across, float).reshape(-1, 2) for l in lays]).reshape(-1, 2),
        line_mid=cat([np.asarray(l.line_mid, float) for l in lays]),
        line_length=cat([np.asarray(l.line_length, float) for l in lays]),
        line_capacity=cat([np.asarray(l.line_capacity, float) for l in lays]),
        line_text=[t for l in lays for t in l.line_text],
        line_scale=cat([np.asarray(l.line_scale, float) for l in lays]),
        line_height=lays[0].line_height, font_scale=lays[0].font_scale,
        strips=[st if st is not None else (0, np.zeros(0)) for st in strips],
        word_lengths=[w for l in lays for w in l.word_lengths],
        line_flip=flags("line_flip"), line_mirror=flags("line_mirror"))
