"""Text style end to end (paper 000): layout → cull → exact composition → shading → Drawing.

Stages of :func:`render_text`:

1. orientation: per surface the text direction / flip / mirror is chosen (``orient='auto'``) so
   that the text reads left to right and upright on the page where the surface is visible;
2. layout (:mod:`.layout`): Eq. 4.1 strips, Eq. 4.2 line breaking, arc-length glyph placement,
   one affine font → (u, v) map per glyph;
3. visibility: a glyph is kept iff the surface point at the centre of its parametric bounding box
   passes the depth test (``DepthMap.visible``; the core z-buffer when ``depth_map`` is None) —
   culled *before* composing;
4. composition: every glyph segment (line or cubic in (u, v)) is split at the surface's knot
   lines and composed exactly with the Bézier patch it lies in, batched per surface
   (``(N, k+1, 2)`` in, ``(N, (p+q)k+1, 4)`` homogeneous out);
5. output approximation: the composed rational pieces are mapped to the page *exactly* (the
   camera is a projective map of homogeneous control points) and approximated by Hermite cubics
   (or lines) within ``tolerance`` mm, bisecting where needed;
6. shading per symbol (:mod:`.shading`, Eqs. 4.6–4.9, colour) → outline width / colour.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .errors import InputError, LayoutError, RenderError
from .font import load_font, default_text, Font
from .layout import plan_layout

__all__ = ["render_text", "TEXT_OPTIONS", "compose_glyph_segments", "fig10_params"]

# extra options of render_text (name: (default, help)); also declared to the CLI pipeline
TEXT_OPTIONS = {
    "direction": ("auto", "text direction on every surface: 'u', 'v' or 'auto' (more horizontal on the page)"),
    "orient": ("auto", "'auto': flip/mirror each surface so text reads upright and unmirrored; 'none'"),
    "flip": (False, "rotate the text by 180 degrees on every surface (after orient)"),
    "mirror": (False, "mirror the text on every surface (after orient)"),
    "margin": (0.25, "left/right margin of every line, in line heights"),
    "letter_spacing": (0.0, "extra space after each glyph, in em"),
    "word_spacing": (1.0, "multiplier of the font's space width"),
    "repeat": (True, "repeat the text to fill every line (False: spread it once by Eq. 4.2)"),
    "min_width": (None, "outline width (mm) of the lightest tone (default: 0.6% of the line height on the page)"),
    "max_width": (None, "outline width (mm) of the darkest tone (default: 7% of the line height on the page)"),
    "tolerance": (0.01, "cubic approximation tolerance in page mm"),
    "output_curves": ("cubic", "'cubic' or 'polyline' output"),
    "fill": (False, "filled text: solid glyphs whose ink area follows the tone"),
    "dark": (False, "light text on a dark background (Fig. 11)"),
    "color": (False, "colour shading (Fig. 10: blue material, red specular)"),
    "clip_partial": (False, "draw the visible parts of symbols that cross the visibility boundary"),
    "zbuffer_resolution": (500, "core z-buffer resolution (the paper used 500x500)"),
    "light_distance": (1.5, "distance shader with only directional lights: point light this many "
                            "model sizes from the centre, toward the light"),
}


def add_cli_arguments(parser):
    """Dedicated batch-CLI flags of the text style (the rest via ``--opt key=value``)."""
    g = parser.add_argument_group("text style")
    g.add_argument("--line-height", type=float, help="world height of one line of text (overrides --lines)")
    g.add_argument("--text-direction", choices=("auto", "u", "v"), help="text along u, v or auto")
    g.add_argument("--text-flip", action="store_true", help="rotate the text 180 degrees")
    g.add_argument("--text-fill", action="store_true", help="filled glyphs (ink area follows the tone)")
    g.add_argument("--text-dark", action="store_true", help="light text on a dark background (Fig. 11)")
    g.add_argument("--text-color", action="store_true", help="colour shading (Fig. 10)")
    g.add_argument("--text-clip", action="store_true", help="clip partial symbols at the visibility boundary")
    g.add_argument("--min-width", type=float, help="outline width (mm) of the lightest tone")
    g.add_argument("--max-width", type=float, help="outline width (mm) of the darkest tone")
    g.add_argument("--no-repeat", action="store_true", help="lay the text out once (Eq. 4.2) instead of repeating it")


def options_from_args(args):
    """Options for :func:`render_text` from the flags of :func:`add_cli_arguments`."""
    out = {}
    g = lambda k: getattr(args, k, None)
    if g("line_height") is not None:
        out["line_height"] = float(g("line_height"))
    if g("text_direction"):
        out["direction"] = g("text_direction")
    for flag, key in (("text_flip", "flip"), ("text_fill", "fill"), ("text_dark", "dark"),
                      ("text_color", "color"), ("text_clip", "clip_partial")):
        if g(flag):
            out[key] = True
    if g("no_repeat"):
        out["repeat"] = False
    for k in ("min_width", "max_width"):
        if g(k) is not None:
            out[k] = float(g(k))
    return out


# ----------------------------------------------------------------------------- small helpers
def _bern(deg, t):
    """Bernstein basis (..., deg+1) at t (...)."""
    t = np.asarray(t, dtype=float)[..., None]
    i = np.arange(deg + 1)
    c = np.array([math.comb(deg, k) for k in range(deg + 1)], dtype=float)
    with np.errstate(invalid="ignore"):
        return c * t ** i * (1.0 - t) ** (deg - i)


# ----------------------------------------------------------------------------- composition
def compose_glyph_segments(surface, ctrl_uv, degree, tol, page_matrix, mode="cubic"):
    """Compose glyph segments exactly with ``surface`` and approximate them on the page.

    ctrl_uv (S, 4, 2) control points in (u, v) (lines use [:2]); degree (S,) 1|3. Every segment
    is split at the surface's knot lines and composed exactly by the kernel
    (:func:`compose.compose_curves`, batched by patch: degree (p+q)k rational Béziers), mapped to
    the page exactly by the projective ``page_matrix`` (3, 4) and approximated by cubics with a
    guaranteed bound ``tol`` mm (or by polylines, returned as line-cubics).

    Returns (cubics (K, 4, 2), segment (K,) source segment, t (K,) start parameter on it,
    t_end (K,), homogeneous world pieces list for visibility, piece ids) sorted by (segment, t).
    """
    from .compose import compose_curves
    (u0, u1), (v0, v1) = surface.domain
    C = ctrl_uv.copy()
    C[..., 0] = np.clip(C[..., 0], u0, u1)
    C[..., 1] = np.clip(C[..., 1], v0, v1)
    res_c, res_seg, res_t, res_t1, n_pieces = [], [], [], [], 0
    for k in (1, 3):
        sel = np.flatnonzero(degree == k)
        if sel.size == 0:
            continue
        batch = compose_curves(surface, C[sel, : k + 1])
        n_pieces += len(batch)
        tr = batch.t_range
        if mode == "cubic":
            fit = batch.to_cubics(tol, projection=page_matrix)
            pi = fit.piece_index
            cubs = fit.cubics
            sr = fit.s_range
        else:
            fit = batch.to_polylines(tol, projection=page_matrix)
            V, st = fit.vertices, fit.starts
            cnt = np.diff(st) - 1
            pi = np.repeat(np.arange(cnt.size), cnt)
            first = np.concatenate([[0], np.cumsum(cnt)[:-1]])
            local = np.arange(pi.size) - np.repeat(first, cnt)
            a_idx = st[:-1][pi] + local
            A, B = V[a_idx], V[a_idx + 1]
            cubs = np.stack([A, A + (B - A) / 3, A + 2 * (B - A) / 3, B], axis=1)
            frac = local / np.maximum(cnt[pi], 1)
            sr = np.stack([frac, frac + 1.0 / np.maximum(cnt[pi], 1)], 1)
        ci = batch.curve_index[pi]
        t0 = tr[pi, 0] + sr[:, 0] * (tr[pi, 1] - tr[pi, 0])
        t1 = tr[pi, 0] + sr[:, 1] * (tr[pi, 1] - tr[pi, 0])
        res_c.append(cubs)
        res_seg.append(sel[ci])
        res_t.append(t0)
        res_t1.append(t1)
    if not res_c:
        z = np.zeros(0)
        return np.zeros((0, 4, 2)), z.astype(np.int64), z, z, 0
    cubs = np.concatenate(res_c)
    seg = np.concatenate(res_seg)
    t0 = np.concatenate(res_t)
    t1 = np.concatenate(res_t1)
    order = np.lexsort((t0, seg))
    return cubs[order], seg[order], t0[order], t1[order], n_pieces


def _segment_points(ctrl_uv, degree, seg, t):
    """(u, v) (n, 2) on source segments ``seg`` at parameters t."""
    c = ctrl_uv[seg]
    B = _bern(3, t)
    uv = np.einsum("nk,nkd->nd", B, c)
    lin = degree[seg] == 1
    uv[lin] = c[lin, 0] + t[lin, None] * (c[lin, 1] - c[lin, 0])
    return uv


# ----------------------------------------------------------------------------- orientation
def _auto_orient(surfaces, camera, depth_map, direction, samples=9):
    """Per surface: (direction, flip, mirror, visible_fraction) so the text reads left-to-right,
    upright and unmirrored on the page where the surface is visible."""
    out = []
    for s in surfaces:
        (u0, u1), (v0, v1) = s.domain
        t = (np.arange(samples) + 0.5) / samples
        U, V = np.meshgrid(u0 + (u1 - u0) * t, v0 + (v1 - v0) * t, indexing="ij")
        U, V = U.ravel(), V.ravel()
        d = s.derivatives(U, V)
        P = d["S"]
        vis = depth_map.visible(P) if depth_map is not None else np.ones(P.shape[0], bool)
        if not vis.any():
            vis = np.ones(P.shape[0], bool)
        # page Jacobian of (u, v) ↦ page
        eps = 1e-4
        J = []
        pg = camera.project(P)
        for key in ("Su", "Sv"):
            pg2 = camera.project(P + eps * d[key] / np.maximum(np.linalg.norm(d[key], axis=1, keepdims=True), 1e-300))
            J.append((pg2 - pg) / eps)
        Ju, Jv = J
        w = vis.astype(float)
        if direction == "auto":
            hu = np.sum(w * (np.abs(Ju[:, 0]) - np.abs(Ju[:, 1])))
            hv = np.sum(w * (np.abs(Jv[:, 0]) - np.abs(Jv[:, 1])))
            # prefer 'u' (the paper's choice) unless v is clearly more horizontal
            dirn = "v" if hv > hu + 0.25 * (abs(hu) + abs(hv)) else "u"
        else:
            dirn = direction
        Jx, Jy = (Ju, Jv) if dirn == "u" else (Jv, Ju)            # text x, text y on the page
        det = Jx[:, 0] * Jy[:, 1] - Jx[:, 1] * Jy[:, 0]
        mirror = bool(np.sum(w * np.sign(det)) < 0)                # reverse along → unmirrored
        flip = bool(np.sum(w * Jy[:, 1]) < 0)                      # up points down → rotate 180°
        out.append((dirn, flip, mirror, float(vis.mean())))
    return out


def _orient_lines(surface, along, mids, camera, depth_map, f0, m0, user_flip, user_mirror,
                  samples=24):
    """Per line (mid-curve at across-parameter ``mids``): (flip, mirror) making the visible part
    of the line read left to right and upright on the page; lines with no visible sample keep the
    surface's choice (f0, m0)."""
    n = mids.size
    a0, a1 = surface.domain[along]
    t = a0 + (a1 - a0) * (np.arange(samples) + 0.5) / samples
    T = np.broadcast_to(t, (n, samples))
    M = np.broadcast_to(mids[:, None], (n, samples))
    U, V = (T, M) if along == 0 else (M, T)
    d = surface.derivatives(U.ravel(), V.ravel())
    P = d["S"]
    vis = depth_map.visible(P).reshape(n, samples).astype(float)
    pg = camera.project(P)
    J = []
    for key in ("Su", "Sv"):
        g = d[key] / np.maximum(np.linalg.norm(d[key], axis=1, keepdims=True), 1e-300)
        J.append(((camera.project(P + 1e-4 * g) - pg) / 1e-4).reshape(n, samples, 2))
    Jx, Jy = (J[0], J[1]) if along == 0 else (J[1], J[0])
    det = Jx[..., 0] * Jy[..., 1] - Jx[..., 1] * Jy[..., 0]
    has = vis.sum(axis=1) > 0
    mirror = np.where(has, (vis * np.sign(det)).sum(axis=1) < 0, m0)
    flip = np.where(has, (vis * Jy[..., 1]).sum(axis=1) < 0, f0)
    return flip ^ user_flip, mirror ^ user_mirror


# ----------------------------------------------------------------------------- main entry
def fig10_params(params):
    """Colour terms of Fig. 10: blue ambient/diffuse material, red specular highlight."""
    return params.with_(ambient_color=(0.05, 0.1, 0.4), diffuse_color=(0.1, 0.25, 0.8),
                        specular_color=(1.0, 0.1, 0.0),
                        specular=params.specular if params.specular > 0 else 0.9,
                        shininess=12.0 if params.shininess == 20.0 else params.shininess)


def render_text(scene, *, text=None, font=None, lines=None, line_height=None, shader="cosine",
                negative=False, seed=0, depth_map=None, progress=None, **options):
    """Render ``scene`` (surfaces + camera + lights) as half-toned text. Returns (Drawing, stats).

    text: the text (default Sonnet CXXX, repeated to fill the surfaces); font: a path or Font
    (default: the bundled DejaVu Serif); lines: N lines on the tallest surface (default 30);
    line_height: world height of a line (overrides lines); shader: 'cosine' | 'specular' |
    'diffuse' | 'silhouette' | 'distance' | callable; negative: wide outlines where lit (Fig. 7a);
    depth_map: a DepthMap (None: the core z-buffer at ``zbuffer_resolution``). Other options:
    :data:`TEXT_OPTIONS` plus ``shading`` (a ShadingParams) and any ShadingParams field by name.
    """
    from . import shading as _sh
    from .drawing import Drawing
    unknown = [k for k in options if k not in TEXT_OPTIONS and k not in _SHADING_FIELDS
               and k not in ("shading", "params", "light_color")]
    if unknown:
        raise InputError(f"unknown text option(s): {', '.join(sorted(unknown))}")
    opt = {k: options.get(k, v[0]) for k, v in TEXT_OPTIONS.items()}
    t_start = time.perf_counter()
    secs = {}

    def tick(name, t0):
        secs[name] = secs.get(name, 0.0) + time.perf_counter() - t0
        return time.perf_counter()

    def report(frac, msg):
        if progress is not None:
            progress(float(frac), msg)

    surfaces = list(scene.surfaces)
    camera = scene.camera
    if not surfaces:
        raise InputError("the scene has no surfaces to draw")
    fnt = font if isinstance(font, Font) else load_font(font)
    if text is None:
        text = default_text()
    if not isinstance(text, str) or not text.split():
        raise LayoutError("the text is empty: nothing to lay out")
    if opt["output_curves"] not in ("cubic", "polyline"):
        raise InputError(f"output_curves must be 'cubic' or 'polyline', got {opt['output_curves']!r}")
    tol = float(opt["tolerance"])
    if not tol > 0:
        raise InputError(f"tolerance must be positive, got {tol}")

    # ---- visibility map
    t0 = time.perf_counter()
    report(0.0, "depth map")
    if depth_map is None:
        from .visibility import zbuffer
        depth_map = zbuffer(surfaces, camera, resolution=int(opt["zbuffer_resolution"]))
    t0 = tick("zbuffer", t0)

    # ---- orientation and layout
    report(0.1, "layout")
    dirs, flips, mirrors = [], [], []
    if opt["orient"] == "auto" or opt["direction"] == "auto":
        ori = _auto_orient(surfaces, camera, depth_map, opt["direction"])
        for d, f, m, _ in ori:
            dirs.append(d)
            flips.append(f if opt["orient"] == "auto" else False)
            mirrors.append(m if opt["orient"] == "auto" else False)
    else:
        dirs = [opt["direction"]] * len(surfaces)
        flips = [False] * len(surfaces)
        mirrors = [False] * len(surfaces)
    flips = [f ^ bool(opt["flip"]) for f in flips]
    mirrors = [m ^ bool(opt["mirror"]) for m in mirrors]
    orient_cb = None
    if opt["orient"] == "auto":
        def orient_cb(i, along, mids, f0, m0):
            return _orient_lines(surfaces[i], along, mids, camera, depth_map, f0, m0,
                                 bool(opt["flip"]), bool(opt["mirror"]))
    lay = plan_layout(surfaces, fnt, text, orient_lines=orient_cb, lines=lines, line_height=line_height, direction=dirs,
                      flip=flips, mirror=mirrors, margin=float(opt["margin"]),
                      letter_spacing=float(opt["letter_spacing"]),
                      word_spacing=float(opt["word_spacing"]), repeat=bool(opt["repeat"]))
    t0 = tick("layout", t0)

    # ---- cull: centre of every glyph's parametric bounding box
    report(0.25, "visibility")
    G = lay.n_glyphs
    centers = np.zeros((G, 3))
    normals = np.zeros((G, 3))
    for i, s in enumerate(surfaces):
        sel = np.flatnonzero(lay.surface == i)
        if sel.size:
            cu, cv = lay.center_uv[sel, 0], lay.center_uv[sel, 1]
            centers[sel] = s.evaluate(cu, cv)
            normals[sel] = s.normal(cu, cv)
    vis = depth_map.visible(centers)
    if opt["clip_partial"]:
        # also compose glyphs whose centre is hidden but a corner of their box is visible
        vis = vis | _corners_visible(lay, surfaces, fnt, depth_map)
    keep = np.flatnonzero(vis)
    t0 = tick("cull", t0)

    # ---- shading
    report(0.3, "shading")
    params = options.get("shading") or options.get("params") or _sh.ShadingParams()
    fields = {k: options[k] for k in _SHADING_FIELDS if k in options and options[k] is not None}
    if fields:
        params = params.with_(**fields)
    use_color = bool(opt["color"])
    if use_color and shader in ("cosine", "specular", "distance", "diffuse"):
        params = fig10_params(params)
    P, N = centers[keep], normals[keep]
    V = camera.view_dirs(P)
    lights = [l for l in scene.lights if getattr(l, "kind", "directional") != "ambient"]
    amb = float(getattr(scene, "ambient_total", 0.0) or 0.0)
    if amb:
        params = params.with_(ambient=params.ambient + amb)
    if shader == "distance" and not any(getattr(l, "kind", "") == "point" for l in lights):
        # Eq. 4.9 needs a point light: put one toward each directional light
        from .scene import Light
        bb = np.array([s.bbox() for s in surfaces])
        lo, hi = bb[:, 0].min(axis=0), bb[:, 1].max(axis=0)
        c, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
        lights = [Light.point(c + float(opt["light_distance"]) * size * np.asarray(l.direction),
                              color=l.color, energy=l.energy) if l.kind == "directional" else l
                  for l in lights]
    if keep.size:
        inten = _sh.shade(shader, P, N, V, lights, params)
        rgb = _sh.shade_rgb(shader, P, N, V, lights, params) if use_color else None
    else:
        inten, rgb = np.zeros(0), None
    t0 = tick("shading", t0)

    # ---- widths / colours
    page_h = _page_line_heights(lay, keep, centers, camera)
    ref_h = float(np.median(page_h)) if page_h.size else 1.0
    wmin = float(opt["min_width"]) if opt["min_width"] is not None else 0.006 * ref_h
    wmax = float(opt["max_width"]) if opt["max_width"] is not None else 0.07 * ref_h
    if not (0 <= wmin <= wmax):
        raise InputError(f"widths must satisfy 0 <= min_width <= max_width, got {wmin}, {wmax}")
    dark = bool(opt["dark"])
    # ink amount f in [0, 1]: on white paper ink is dark, so more ink where darker (Fig. 7b);
    # on a dark background ink is light, so more ink where lit (Fig. 11). negative swaps.
    f = (inten if dark else 1.0 - inten)
    if negative:
        f = 1.0 - f
    ink = (1.0, 1.0, 1.0) if dark else (0.0, 0.0, 0.0)
    paper = (0.0, 0.0, 0.0) if dark else (1.0, 1.0, 1.0)
    if rgb is not None:
        # colour ink: the hue of the shaded colour at full strength (the tone is carried by the
        # width); on white paper slightly darkened so thin lit strokes stay visible
        hue = rgb / np.maximum(rgb.max(axis=1, keepdims=True), 1e-6)
        col = hue if dark else np.clip(hue * 0.85, 0, 1)
    else:
        col = None

    # ---- compose the kept glyphs
    report(0.4, "composition")
    lib = _glyph_library(fnt, lay.glyph_names)
    gk = lay.glyph[keep]
    nseg = lib["count"][gk]
    S_total = int(nseg.sum())
    seg_glyph = np.repeat(np.arange(keep.size), nseg)             # index into keep
    first = np.concatenate([[0], np.cumsum(nseg)[:-1]])
    seg_src = lib["start"][gk][seg_glyph] + (np.arange(S_total) - first[seg_glyph])
    A = lay.affine[keep][seg_glyph]                                # (S, 2, 3)
    ctrl_f = lib["ctrl"][seg_src]                                  # (S, 4, 2)
    ctrl_uv = np.einsum("sij,skj->ski", A[:, :, :2], ctrl_f) + A[:, None, :, 2]
    deg = lib["degree"][seg_src]
    seg_contour = lib["contour"][seg_src]
    seg_surf = lay.surface[keep][seg_glyph]
    cub_all, seg_all, vis_all = [], [], []
    Pm = camera.page_matrix
    n_pieces = 0
    for i, s in enumerate(surfaces):
        sel = np.flatnonzero(seg_surf == i)
        if sel.size == 0:
            continue
        cubs, sg, tt0, tt1, npc = compose_glyph_segments(s, ctrl_uv[sel], deg[sel], tol, Pm,
                                                         opt["output_curves"])
        n_pieces += npc
        cub_all.append(cubs)
        seg_all.append(sel[sg])
        if opt["clip_partial"]:
            # visibility of every output piece at the surface point of its middle
            uv = _segment_points(ctrl_uv[sel], deg[sel], sg, 0.5 * (tt0 + tt1))
            (u0, u1), (v0, v1) = s.domain
            X = s.evaluate(np.clip(uv[:, 0], u0, u1), np.clip(uv[:, 1], v0, v1))
            vis_all.append(depth_map.visible(X))
    t0 = tick("compose+approximate", t0)
    t0 = time.perf_counter()
    report(0.85, "drawing")
    drawing = Drawing(camera.page_size, background=paper if dark else None,
                      title="TextArt text")
    n_strokes = 0
    if cub_all:
        cubs = np.concatenate(cub_all)
        segk = np.concatenate(seg_all)                              # already in segment order
        order = np.argsort(segk, kind="stable")
        cubs, segk = cubs[order], segk[order]
        cid = seg_glyph[segk] * 1000 + seg_contour[segk]           # contour identity
        g_of = seg_glyph[segk]
        vis_piece = np.concatenate(vis_all)[order] if opt["clip_partial"] else None
        n_strokes = _emit(drawing, cubs, cid, g_of, keep, lay, f, wmin, wmax, ink, paper, col,
                          bool(opt["fill"]), vis_piece, opt["output_curves"], fnt, lib)
    t0 = tick("drawing", t0)
    report(1.0, "done")
    stats = {
        "strokes": int(n_strokes),
        "glyphs": int(keep.size),
        "glyphs_laid_out": int(G),
        "lines": int(sum(1 for t in lay.line_text if t)),
        "segments": int(S_total),
        "pieces": int(n_pieces),
        "cubics": int(sum(c.shape[0] for c in cub_all)),
        "line_height": float(lay.line_height),
        "page_line_height_mm": ref_h,
        "widths_mm": [wmin, wmax],
        "seconds": secs,
        "seconds_total": time.perf_counter() - t_start,
    }
    drawing.meta["text_stats"] = stats
    # per drawn glyph: page position of its centre, requested ink amount (0..1), width, intensity
    drawing.meta["text_glyphs"] = {
        "page": camera.project(centers[keep]) if keep.size else np.zeros((0, 2)),
        "ink": np.asarray(f, dtype=float), "width": wmin + (wmax - wmin) * np.clip(f, 0, 1),
        "intensity": np.asarray(inten, dtype=float), "chars": [lay.chars[i] for i in keep],
    }
    return drawing, stats


_SHADING_FIELDS = ("ambient", "diffuse", "specular", "shininess", "bias", "gamma",
                   "distance_ref", "two_sided", "ambient_color", "diffuse_color", "specular_color")


def _corners_visible(lay, surfaces, fnt, depth_map):
    G = lay.n_glyphs
    vis = np.zeros(G, dtype=bool)
    lib_bb = {}
    names = lay.glyph_names
    bb = np.array([fnt.outline(n).bbox for n in names])
    corners = np.array([[0, 1], [2, 1], [0, 3], [2, 3]])
    for c in corners:
        xy = np.stack([bb[lay.glyph, c[0]], bb[lay.glyph, c[1]]], -1)
        uv = np.einsum("gij,gj->gi", lay.affine[:, :, :2], xy) + lay.affine[:, :, 2]
        P = np.zeros((G, 3))
        for i, s in enumerate(surfaces):
            sel = np.flatnonzero(lay.surface == i)
            if sel.size:
                (u0, u1), (v0, v1) = s.domain
                P[sel] = s.evaluate(np.clip(uv[sel, 0], u0, u1), np.clip(uv[sel, 1], v0, v1))
        vis |= depth_map.visible(P)
    return vis


def _page_line_heights(lay, keep, centers, camera):
    """Page height (mm) of one line at each kept glyph (for default widths)."""
    if keep.size == 0:
        return np.zeros(0)
    mm = camera.mm_per_world(centers[keep])
    return lay.line_height * np.asarray(mm, dtype=float)


def _glyph_library(fnt, names):
    outs = [fnt.outline(n) for n in names]
    cnt = np.array([o.n_segments for o in outs], dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    area = []
    for o in outs:
        a = np.zeros(o.n_contours)
        if o.n_segments:
            # signed area of each contour (Green: lines by their chord, cubics exactly)
            p0 = o.ctrl[np.arange(o.n_segments), 0]
            p1 = o.ctrl[np.arange(o.n_segments), o.degree]
            cr = p0[:, 0] * p1[:, 1] - p1[:, 0] * p0[:, 1]
            cub = o.degree == 3
            if cub.any():
                cr[cub] = _cubic_area2(o.ctrl[cub])
            np.add.at(a, o.contour, cr)
        area.append(0.5 * a)
    return {
        "count": cnt, "start": start,
        "ctrl": np.concatenate([o.ctrl for o in outs]) if outs else np.zeros((0, 4, 2)),
        "degree": np.concatenate([o.degree for o in outs]) if outs else np.zeros(0, np.int64),
        "contour": np.concatenate([o.contour for o in outs]) if outs else np.zeros(0, np.int64),
        "area": area,
    }


def _cubic_area2(c):
    """Twice the signed area swept from the origin by cubic Béziers c (n, 4, 2) (Green)."""
    t, w = np.polynomial.legendre.leggauss(6)
    t = 0.5 * (t + 1)
    w = 0.5 * w
    B = _bern(3, t)
    dB = 3 * np.stack([-(1 - t) ** 2, (1 - t) ** 2 - 2 * t * (1 - t),
                       2 * t * (1 - t) - t ** 2, t ** 2], -1)
    P = np.einsum("sk,nkd->nsd", B, c)
    dP = np.einsum("sk,nkd->nsd", dB, c)
    return np.einsum("s,ns->n", w, P[..., 0] * dP[..., 1] - P[..., 1] * dP[..., 0])


def _emit(drawing, cubs, cid, g_of, keep, lay, f, wmin, wmax, ink, paper, col, fill, vis_piece,
          mode, fnt, lib):
    """Turn ordered output cubics into strokes: one closed chain per glyph contour (or open
    chains of the visible runs when clipping)."""
    from .drawing import Stroke
    n = cubs.shape[0]
    brk = np.flatnonzero(np.diff(cid)) + 1
    starts = np.concatenate([[0], brk])
    ends = np.concatenate([brk, [n]])
    width = wmin + (wmax - wmin) * np.clip(f, 0, 1)                # per kept glyph
    count = 0
    names = lay.glyph_names
    gid_keep = lay.glyph[keep]
    # fill mode: the ink fraction of a solid glyph cell (approx) — strokes embolden above it and
    # erode (paper-coloured stroke) below it
    for a, b in zip(starts, ends):
        g = int(g_of[a])
        c = cubs[a:b]
        color = tuple(col[g]) if col is not None else ink
        w = float(width[g])
        runs = [(0, b - a)]
        if vis_piece is not None:
            v = vis_piece[a:b]
            if not v.all():
                runs = _runs(v)
        closed = len(runs) == 1 and runs[0] == (0, b - a)
        for r0, r1 in runs:
            cc = c[r0:r1]
            if mode == "polyline":
                pts = np.concatenate([cc[:, 0], cc[-1:, 3]])
                kind = "polyline"
                if closed:
                    pts = pts[:-1]
            else:
                pts = np.concatenate([cc[:1, 0], cc[:, 1:].reshape(-1, 2)])
                kind = "cubic"
            if fill and closed:
                contour = int(cid[a] % 1000)
                ar = lib["area"][int(gid_keep[g])]
                main = ar[np.argmax(np.abs(ar))] if ar.size else 1.0
                is_ink = np.sign(ar[contour]) == np.sign(main)
                fcol = color if is_ink else paper
                fw = float(f[g])
                # emboldening (ink stroke) for dark glyphs, erosion (paper stroke) for lit ones
                sw = (wmax * max(0.0, (fw - 0.35) / 0.65)) if True else 0.0
                ew = (wmax * 0.6 * max(0.0, (0.35 - fw) / 0.35))
                if sw > 0:
                    st = Stroke(pts, kind=kind, width=sw, color=color if is_ink else paper,
                                fill=fcol, closed=True, layer="TextArt text", source=names[int(gid_keep[g])],
                                style="text-fill")
                else:
                    st = Stroke(pts, kind=kind, width=ew, color=paper, fill=fcol, closed=True,
                                layer="TextArt text", source=names[int(gid_keep[g])], style="text-fill")
                drawing.add(st)
            else:
                drawing.add(Stroke(pts, kind=kind, width=w, color=color, closed=closed,
                                   layer="TextArt text", source=names[int(gid_keep[g])],
                                   style="text"))
            count += 1
    return count


def _runs(mask):
    """(start, end) runs of True in a boolean array."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    s = np.flatnonzero(d == 1)
    e = np.flatnonzero(d == -1)
    return list(zip(s.tolist(), e.tolist()))
