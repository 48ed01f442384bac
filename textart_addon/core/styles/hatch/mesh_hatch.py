"""Hatching of UV islands of triangle meshes (paper 001, Algorithm 1, on the second surface kind
:class:`~textart_addon.core.geometry.mesh.MeshSurface`).

Iso-curves of an island are its iso-lines ``u = c`` (direction 'u'; 'v': ``v = c``; 'uv' both)
clipped to the island: on a mesh they are exactly piecewise linear in 3D (straight in every
triangle), so their page images are polylines (perspective keeps lines straight) and the drawn
strokes are exact, split at every triangle edge (:meth:`MeshSurface.iso_intervals`).

Algorithm 1, level by level (all pairs of one level in one batch): a pair of neighbouring curves
``(c0, c1)`` with the running-parameter interval where they are active is sampled at ``R``
parameters; σ = ‖P(C0(r)) − P(C1(r))‖² is measured in the image plane between the points of
equal running parameter; Ψ = σ − (2 ξ δ̂)², δ̂ the smaller shader spacing of the two curves
(times white noise, one factor per pair). The middle curve ``(c0 + c1) / 2`` is inserted over
the samples where Ψ > 0 (and where the island continues between the curves although one of them
has left it: there σ is estimated from the middle curve, σ ≈ 4 ‖P(C_in) − P(C_mid)‖²); the
recursion continues on both halves over that sub-interval only. Samples are discrete here (the
mesh's σ is only piecewise rational, no global Bernstein form), at about ``sample_mm`` page mm.
"""
from __future__ import annotations

import numpy as np

from ...drawing import Drawing
from ...errors import InputError

__all__ = ["render_mesh_hatch"]


def _curve_samples(surf, fixed_axis, c, r, mask=None):
    """Points (P, R, 3), normals, inside (P, R) of iso-lines fixed_axis = c (P,) at r (R,)
    (only where ``mask (P, R)``; elsewhere zeros and not inside)."""
    P, R = c.size, r.size
    if mask is None:
        mask = np.ones((P, R), bool)
    pi, ri = np.nonzero(mask)
    cc, rr = c[pi], r[ri]
    u, v = (cc, rr) if fixed_axis == 0 else (rr, cc)
    tri, b = surf.locate(u, v)
    ok = tri >= 0
    X = np.zeros((cc.size, 3))
    N = np.zeros((cc.size, 3))
    t = np.where(ok, tri, 0)
    X[ok] = surf._map(t[ok], np.stack([u[ok], v[ok]], 1))
    n = np.einsum("kc,kcj->kj", b[ok], surf.corner_normals[t[ok]])
    N[ok] = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    Xd, Nd, okd = np.zeros((P, R, 3)), np.zeros((P, R, 3)), np.zeros((P, R), bool)
    Xd[pi, ri], Nd[pi, ri], okd[pi, ri] = X, N, ok
    return Xd, Nd, okd


def _cover_island(surf, si, fixed_axis, cam, delta_fn, gap, o, rng):
    """Algorithm 1 on one island along one direction -> list of (c, mask (R,)) drawn curves and
    the running samples r (R,)."""
    (a0, a1) = surf.domain[fixed_axis]
    (r0, r1) = surf.domain[1 - fixed_axis]
    # running samples: about sample_mm page mm apart on the island's projected extent
    q = cam.project(surf.corners.reshape(-1, 3))
    ext = float(np.linalg.norm(q.max(0) - q.min(0)))
    R = int(np.clip(ext / float(o["sample_mm"]), 16, 1024))
    r = np.linspace(r0, r1, R)
    Pm = cam.page_matrix
    Xb, Nb, ib = _curve_samples(surf, fixed_axis, np.array([a0, a1]), r)
    curves = {}                                 # c -> drawn mask
    # pair arrays: lo, hi values, their samples (page points, δ, inside), active mask
    def page(X):
        h = X @ Pm[:, :3].T + Pm[:, 3]
        return h[..., :2] / h[..., 2:]
    def delta(X, N, ok):
        d = np.full(ok.shape, np.inf)
        if ok.any():
            d[ok] = delta_fn(X[ok], N[ok], np.full(int(ok.sum()), si))
        return d
    lo = {"c": np.array([a0]), "q": page(Xb[:1]), "d": delta(Xb[:1], Nb[:1], ib[:1]), "in": ib[:1]}
    hi = {"c": np.array([a1]), "q": page(Xb[1:]), "d": delta(Xb[1:], Nb[1:], ib[1:]), "in": ib[1:]}
    act = np.ones((1, R), bool)
    max_gap2 = float(o["max_gap_mm"]) ** 2
    for level in range(int(o["max_level"])):
        if act.shape[0] == 0:
            break
        cm = 0.5 * (lo["c"] + hi["c"])
        Xm, Nm, im = _curve_samples(surf, fixed_axis, cm, r, act)
        qm = page(Xm)
        dm = delta(Xm, Nm, im)
        both = lo["in"] & hi["in"]
        sig = np.sum((lo["q"] - hi["q"]) ** 2, axis=2)
        one_lo = lo["in"] & ~hi["in"] & im
        one_hi = hi["in"] & ~lo["in"] & im
        sig = np.where(one_lo, 4 * np.sum((lo["q"] - qm) ** 2, axis=2), sig)
        sig = np.where(one_hi, 4 * np.sum((hi["q"] - qm) ** 2, axis=2), sig)
        # neither curve on the island but the middle one is: the island lies between, split
        sig = np.where(~lo["in"] & ~hi["in"] & im, np.inf, sig)
        known = both | one_lo | one_hi | (~lo["in"] & ~hi["in"] & im)
        dhat = np.minimum(np.where(lo["in"], lo["d"], np.inf), np.where(hi["in"], hi["d"], np.inf))
        dhat = np.where(np.isfinite(dhat), dhat, dm)
        noise = 1.0 + float(o["noise"]) * rng.uniform(-1, 1, (act.shape[0], 1))
        with np.errstate(invalid="ignore"):
            psi = sig - (gap * dhat * noise) ** 2
        split = act & known & ((psi > 0) | (sig > max_gap2) | (level < int(o["min_level"])))
        split &= im | both                          # the middle curve has island to draw on
        # close one-sample holes so a stroke does not break at every sign flicker
        grow = split.copy()
        grow[:, 1:] |= split[:, :-1]
        grow[:, :-1] |= split[:, 1:]
        split = grow & act
        keep = split.any(axis=1)
        if not keep.any():
            break
        for c, m in zip(cm[keep].tolist(), (split & im)[keep]):
            if m.any():
                curves[c] = curves.get(c, np.zeros(R, bool)) | m
        k = np.flatnonzero(keep)
        mid = {"c": cm[k], "q": qm[k], "d": dm[k], "in": im[k]}
        sel = lambda D, idx: {key: val[idx] for key, val in D.items()}
        lo2 = {key: np.concatenate([lo[key][k], mid[key]]) for key in lo}
        hi2 = {key: np.concatenate([mid[key], hi[key][k]]) for key in hi}
        act = np.concatenate([split[k], split[k]])
        lo, hi = lo2, hi2
        if act.shape[0] > int(o["max_curves"]):
            raise InputError(f"hatching a mesh island needs more than {int(o['max_curves']):,} "
                             f"iso-line pairs; use a larger density")
    return curves, r


def _exact_strokes(surf, fixed_axis, curves, r):
    """Exact clipped iso-line pieces of the drawn curves: list of ``(points (n, 3), triangles
    (n,), (start_tapers, end_tapers))`` -- an end tapers where Algorithm 1's zero set ends the
    curve while the island goes on (not at the island's outline)."""
    if not curves:
        return []
    cs = np.array(sorted(curves))
    it = surf.iso_intervals(1 - fixed_axis, cs)
    out = []
    ins = it["tri"] >= 0
    for li, c in enumerate(cs.tolist()):
        m = curves[c]
        sel = np.flatnonzero((it["line"] == li) & ins)
        if sel.size == 0:
            continue
        # drawn running ranges from the sample mask (runs of True, to the neighbouring samples)
        d = np.diff(np.concatenate([[0], m.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
        for s0, s1 in zip(starts.tolist(), ends.tolist()):
            lo_r = r[max(s0 - 1, 0)] if s0 > 0 else r[0]
            hi_r = r[min(s1 + 1, r.size - 1)]
            lo_r = 0.5 * (lo_r + r[s0]) if s0 > 0 else lo_r
            hi_r = 0.5 * (hi_r + r[s1]) if s1 < r.size - 1 else hi_r
            t0 = np.clip(it["t0"][sel], lo_r, hi_r)
            t1 = np.clip(it["t1"][sel], lo_r, hi_r)
            g = t1 > t0
            if not g.any():
                continue
            idx = sel[g]
            a, b = t0[g], t1[g]
            a_in, b_in = it["t0"][sel][g] < a, it["t1"][sel][g] > b      # cut by the zero set
            # consecutive intervals that touch form one polyline
            brk = np.flatnonzero(a[1:] > b[:-1] + 1e-15) + 1
            for grp in np.split(np.arange(a.size), brk):
                tt = np.concatenate([a[grp[:1]], b[grp]])
                tri = np.concatenate([it["tri"][idx[grp[:1]]], it["tri"][idx[grp]]])
                uv = np.stack([np.full(tt.size, c), tt], 1) if fixed_axis == 0 else np.stack([tt, np.full(tt.size, c)], 1)
                out.append((surf._map(tri, uv), tri, (bool(a_in[grp[0]]), bool(b_in[grp[-1]]))))
    return out


def render_mesh_hatch(scene, options, *, depth_map=None, progress=None, nurbs_too=False):
    """Hatch the mesh islands of ``scene`` -> StyleResult (``options``: :class:`HatchOptions`;
    used by :func:`~.render.hatch_style` for mesh surfaces). Honoured: density, direction
    (u / v / uv cross-hatching), reverse and object_density (per island or object), every
    shader and tone map, floor, noise, min/max level, max_gap, mode (density / width,
    width_noise), taper_mm, wobble, line width / colour, layer, visibility and its z-buffer
    resolution, vis_step, min_run_mm, max_curves, seed. The strokes are exact polylines (also
    with output 'cubic'); the grazing-angle refinements of the NURBS path are refused."""
    import time
    from .render import delta_function
    from .. import StyleResult
    t_all = time.perf_counter()
    o = options
    xi = float(o.density)
    cam = scene.camera
    Lp = float(max(cam.page_size))
    delta_fn, tone_fn = delta_function(scene, o)
    max_gap = o.max_gap if o.max_gap is not None else max(0.1, xi / float(o.floor))
    prm = {"sample_mm": 0.8, "max_gap_mm": float(max_gap) * Lp, "noise": o.noise,
           "max_level": o.max_level, "min_level": o.min_level, "max_curves": o.max_curves}
    rng = np.random.default_rng(int(o.seed))
    sec = {}
    t0 = time.perf_counter()
    if not nurbs_too:                     # in a mixed scene they refine its NURBS part
        _refuse_nurbs_only(o)
    dirs = [0, 1] if o.direction == "uv" else [0 if o.direction == "u" else 1]
    strokes, n_curves = [], 0
    for si, s in enumerate(scene.surfaces):
        swap, factor = _object_settings(s, si, scene.names[si], o)
        for fa in dirs:
            fa = 1 - fa if swap else fa
            if progress is not None:
                progress(0.6 * si / max(len(scene.surfaces), 1), f"hatching island {si + 1}")
            curves, r = _cover_island(s, si, fa, cam, delta_fn, 2.0 * xi * factor * Lp, prm, rng)
            n_curves += len(curves)
            strokes += [(si, X, tri, te) for X, tri, te in _exact_strokes(s, fa, curves, r)]
    sec["coverage"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if o.visibility and depth_map is None:
        from ...scene.visibility import zbuffer
        depth_map = zbuffer(scene.surfaces, cam, resolution=int(o.zbuffer_resolution))
    sec["zbuffer"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    drawing = Drawing(page_size=cam.page_size)
    pts, counts, widths, srcs, p3 = _visible_polylines(scene, strokes, cam,
                                                       depth_map if o.visibility else None,
                                                       o, tone_fn, xi, Lp, rng)
    if counts.size and float(o.wobble) > 0:
        from .render import _wobble
        st = np.concatenate([[0], np.cumsum(counts)])
        pts = pts.copy()
        for i in range(counts.size):
            pts[st[i]:st[i + 1]] = _wobble(pts[st[i]:st[i + 1]], float(o.wobble),
                                           float(o.wobble_length), rng)
    if counts.size:
        drawing.add_many(pts, counts, kind="polyline", width=float(o.line_width), widths=widths,
                         color=o.line_color, layer=o.layer, source=srcs, style="hatch",
                         points3d=p3)
    sec["visibility+output"] = time.perf_counter() - t0
    sec["total"] = time.perf_counter() - t_all
    stats = {"strokes": int(counts.size), "curves": int(n_curves), "pieces": len(strokes),
             "density": xi, "error_bound": 0.0, "surface_kind": "mesh", "seconds": sec}
    drawing.meta["hatch"] = stats
    return StyleResult(drawing, stats)


def _visible_polylines(scene, strokes, cam, depth_map, o, tone_fn, xi, Lp, rng):
    """Subdivide every exact stroke to ``vis_step`` mm, depth-test the vertices and keep the
    visible runs (two visible ends). Returns (points (n, 2), counts, widths | None, sources)."""
    step = float(o.vis_step)
    width_mode = o.mode == "width"
    max_w = float(o.max_width) if o.max_width is not None else 1.1 * xi * Lp * 0.5
    allX, allN, own, src = [], [], [], []
    taper = float(o.taper_mm)
    tapf = []
    for k, (si, X, tri, (ts, te)) in enumerate(strokes):
        q = cam.project(X)
        seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
        n = np.maximum(np.ceil(seg / (min(step, 0.25 * taper) if taper > 0 and (ts or te) else step)),
                       1).astype(np.int64)
        i = np.repeat(np.arange(seg.size), n)
        t = (np.arange(i.size) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
        Y = np.concatenate([X[i] + (X[i + 1] - X[i]) * t[:, None], X[-1:]])
        if taper > 0:                     # Section V: ramps at Algorithm 1's zero-set ends
            from .render import _taper_factor
            sl = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(cam.project(Y), axis=0), axis=1))])
            tapf.append(_taper_factor(sl, sl[-1], ts, te, taper))
        allX.append(Y)
        own.append(np.full(len(Y), k))
        src.append(si)
        if width_mode:
            s = scene.surfaces[si]
            allN.append(np.concatenate([s.corner_normals[tri[1:]][i].mean(1), s.corner_normals[tri[-1:]].mean(1)]))
    if not allX:
        return np.zeros((0, 2)), np.zeros(0, np.int64), None, [], None
    X = np.concatenate(allX)
    own = np.concatenate(own)
    vis = depth_map.visible(X) if depth_map is not None else np.ones(len(X), bool)
    q = cam.project(X)
    # runs of visible vertices within one stroke, at least two vertices and min_run_mm long
    brk = np.ones(len(X), bool)
    brk[1:] = (own[1:] != own[:-1]) | (vis[1:] != vis[:-1])
    rid = np.cumsum(brk) - 1
    cnt = np.bincount(rid)
    rv = vis[brk]
    step_len = np.zeros(len(X))
    step_len[1:] = np.where(brk[1:], 0.0, np.linalg.norm(np.diff(q, axis=0), axis=1))
    run_len = np.bincount(rid, weights=step_len)
    good = rv & (cnt >= 2) & (run_len >= float(o.min_run_mm))
    keep = good[rid]
    names = scene.names
    run_owner = own[brk][good]
    counts = cnt[good]
    widths = None
    if width_mode:
        N = np.concatenate(allN)
        N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
        tone = tone_fn(X[keep], N[keep], None)
        noise = 1.0 + float(o.width_noise) * rng.uniform(-1, 1, len(strokes))
        widths = max_w * np.clip(tone, 0, 1) * np.repeat(noise[run_owner], counts)
    if taper > 0:
        f = np.concatenate(tapf)[keep]
        widths = (widths if widths is not None else np.full(f.size, float(o.line_width))) * f
    return q[keep], counts, widths, [names[src[k]] for k in run_owner.tolist()], X[keep]


def _object_settings(surf, index, name, o):
    """``(swap direction, density factor)`` of an island from ``reverse`` and
    ``object_density`` (patterns match the island's name or its object's name)."""
    from .render import _matches
    names = {str(name), str(getattr(surf, "object_name", name))}
    swap = any(_matches(n, index, list(o.reverse or ())) for n in names)
    factor = 1.0
    for pat, f in dict(o.object_density or {}).items():
        if any(_matches(n, index, [pat]) for n in names):
            factor = float(f)
    if not (np.isfinite(factor) and factor > 0):
        raise InputError(f"object density factor for {name!r} must be positive, got {factor}.")
    return swap, factor


#: options of the NURBS path's visibility refinements: no meaning for mesh islands
_NURBS_ONLY = ("grazing_bias", "grazing_max_tan", "grazing_cos", "seg_len")


def _refuse_nurbs_only(o):
    """One clear line when a NURBS-only refinement is set for meshes (defaults pass)."""
    changed = [f for f in _NURBS_ONLY if getattr(o, f) != type(o).spec(f).default]
    if changed:
        raise InputError(f"{', '.join(changed)} {'refines' if len(changed) == 1 else 'refine'} "
                         f"the visibility of NURBS hatching only; "
                         f"mesh islands are depth-tested per vertex (vis_step): leave "
                         f"{'it' if len(changed) == 1 else 'them'} at the default")


def hatch_mixed(scene, options, nurbs_style, *, depth_map=None, progress=None):
    """Hatch a scene mixing NURBS surfaces and mesh islands: one depth map of every surface
    (each kind hides the other), the NURBS surfaces by ``nurbs_style`` (the NURBS path of
    :func:`~.render.hatch_style`), the islands by :func:`render_mesh_hatch`, one drawing (NURBS
    strokes first). ξ is a fraction of the page, so both kinds get the same density."""
    import dataclasses
    from .. import StyleResult
    o = options
    is_mesh = [getattr(s, "kind", "nurbs") == "mesh" for s in scene.surfaces]
    if o.visibility and depth_map is None:
        from ...scene.visibility import zbuffer
        depth_map = zbuffer(scene.surfaces, scene.camera, resolution=int(o.zbuffer_resolution))

    def part(want):
        idx = [i for i, m in enumerate(is_mesh) if m == want]
        return dataclasses.replace(scene, surfaces=[scene.surfaces[i] for i in idx],
                                   names=[scene.names[i] for i in idx])
    ra = nurbs_style(part(False), o, depth_map=depth_map, progress=progress)
    rb = render_mesh_hatch(part(True), o, depth_map=depth_map, progress=progress, nurbs_too=True)
    d = ra.drawing
    d.extend(rb.drawing.strokes)
    sa, sb = ra.stats, rb.stats
    stats = dict(sa)
    for k in ("strokes", "curves", "pieces"):
        stats[k] = int(sa.get(k, 0)) + int(sb.get(k, 0))
    stats["drawn_curves"] = int(sa.get("drawn_curves", 0)) + int(sb.get("strokes", 0) > 0 and sb.get("curves", 0))
    stats["surface_kind"] = "mixed"
    stats["nurbs"], stats["mesh"] = sa, sb
    d.meta["hatch"] = stats
    return StyleResult(d, stats)
