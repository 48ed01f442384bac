"""Text style end to end (paper 000): layout → cull → exact composition → shading → Drawing.

Stages of :func:`text_style` (each a function: ``_layout_stage``, ``_cull_stage``, ...):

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

import re
import time
from dataclasses import dataclass

import numpy as np

from ...drawing import Drawing, index_ranges as _ranges
from ...errors import InputError, LayoutError, RenderError
from ...options import TextOptions
from ...scene import shading as _sh
from ...scene.lights import Light
from .. import StyleResult
from ...geometry import bezier as bz
from ...geometry.compose import compose_curves, compose_to_cubics, grouped_positions
from ...geometry.merge import merge_patches, merged_name
from .font import load_font, default_text, Font
from .layout import plan_layout, words_of
from .pinned import PinnedLayout, as_pinned, layout_digest

__all__ = ["text_style", "render_text", "compose_glyph_segments", "fig10_params", "zoomed_camera"]

def zoomed_camera(camera, zoom=1.0, center=None):
    """The camera cropped in page space: page point ``center`` (mm; default the page centre)
    goes to the page centre and the picture is magnified ``zoom`` times about it. Exact (a
    similarity applied to the projective page matrix); depth is unchanged."""
    from ...scene.camera import Camera
    k = float(zoom)
    if not (np.isfinite(k) and k > 0):
        raise InputError(f"zoom must be a positive number, got {zoom}")
    w, h = camera.page_size
    if center is None:
        cx, cy = 0.5 * w, 0.5 * h
    else:
        try:
            cx, cy = (float(x) for x in center)
        except (TypeError, ValueError):
            raise InputError(f"zoom_center must be (x_mm, y_mm), got {center!r}") from None
        if not (np.isfinite(cx) and np.isfinite(cy)):
            raise InputError(f"zoom_center must be finite, got {center!r}")
    if k == 1.0 and center is None:
        return camera
    Z = np.array([[k, 0.0, 0.5 * w - k * cx], [0.0, k, 0.5 * h - k * cy], [0.0, 0.0, 1.0]])
    return Camera(Z @ camera.page_matrix, camera.depth_row, camera.page_size, camera.is_ortho,
                  camera.eye, camera.forward, getattr(camera, "up", None))


# ----------------------------------------------------------------------------- composition
def compose_glyph_segments(surface, ctrl_uv, degree, tol, page_matrix, mode="cubic"):
    """Compose glyph segments exactly with ``surface`` and approximate them on the page.

    ctrl_uv (S, 4, 2) control points in (u, v) (lines use [:2]); degree (S,) 1|3. Every segment
    is split at the surface's knot lines and composed exactly by the kernel (batched by patch:
    degree (p+q)k rational Béziers), mapped to the page exactly by the projective
    ``page_matrix`` (3, 4) and approximated by cubics with a guaranteed bound ``tol`` mm (or by
    polylines, returned as line-cubics).

    Returns (cubics (K, 4, 2), segment (K,) source segment, t (K,) start parameter on it,
    t_end (K,), number of exact pieces) sorted by (segment, t).
    """
    r = _compose_surface(surface, ctrl_uv, degree, tol, page_matrix, mode, False)
    cubs, seg, t0, t1, _w = _merge_by_segment([r], ctrl_uv.shape[0])
    return cubs, seg, t0, t1, r["pieces"]


_COMPOSE_CHUNK = 1 << 17      # glyph segments composed at a time (bounded memory)


def _compose_surface(surface, ctrl_uv, degree, tol, page_matrix, mode="cubic", world=False,
                     owned=False):
    """Output cubics of glyph segments on one surface, per degree group (not merged):
    dict(parts=[(seg (K,), cubics (K,4,2), t (K,2), world (K,4,3)|None), ...], pieces=int).
    ``owned``: ``ctrl_uv`` is the caller's scratch copy (clipped in place, not copied)."""
    (u0, u1), (v0, v1) = surface.domain
    C = ctrl_uv if owned else ctrl_uv.copy()
    np.clip(C[..., 0], u0, u1, out=C[..., 0])
    np.clip(C[..., 1], v0, v1, out=C[..., 1])
    parts, n_pieces = [], 0
    # one call per degree: split_curves finds roots only for the segments whose hull crosses a
    # knot line and places the others in their patch directly
    groups = [(k, np.flatnonzero(degree == k)) for k in (1, 3)]
    # bounded chunks: the composed degree-(m+n)k pieces of a whole dense page would take GBs
    groups = [(k, sel[a:a + _COMPOSE_CHUNK]) for k, sel in groups
              for a in range(0, sel.size, _COMPOSE_CHUNK)]
    for k, sel in groups:
        if sel.size == 0:
            continue
        if mode == "cubic":
            Ck = C.take(sel, axis=0)
            fit = compose_to_cubics(surface, Ck if k + 1 == Ck.shape[1] else np.ascontiguousarray(Ck[:, :k + 1]),
                                    tol, page_matrix, world=world,
                                    validate=False)             # clipped to the domain above
            n_pieces += fit.n_pieces
            parts.append((sel.take(fit.curve_index), fit.cubics, fit.t_range, fit.world))
            continue
        batch = compose_curves(surface, C[sel, : k + 1])
        n_pieces += len(batch)
        tr = batch.t_range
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
        t = tr[pi, :1] + sr * (tr[pi, 1:] - tr[pi, :1])
        seg = sel[batch.curve_index[pi]]
        w3 = None
        if world:                                    # vertices on the surface, straight handles
            uv = _segment_points(C, degree, np.repeat(seg, 2), t.ravel())
            X = surface.evaluate(uv[:, 0], uv[:, 1]).reshape(-1, 2, 3)
            w3 = np.stack([X[:, 0], X[:, 0] + (X[:, 1] - X[:, 0]) / 3,
                           X[:, 0] + 2 * (X[:, 1] - X[:, 0]) / 3, X[:, 1]], axis=1)
        parts.append((seg, cubs, t, w3))
    return {"parts": parts, "pieces": n_pieces}


def _merge_by_segment(results, n_segments):
    """Merge per-group outputs (each sorted by segment then t; a segment lies in one group) into
    one array sorted by (segment, t) by scattering, without a sort. Returns
    (cubics (K,4,2), seg (K,), t0 (K,), t1 (K,), world (K,4,3)|None)."""
    parts = [p for r in results for p in r["parts"]]
    if not parts:
        z = np.zeros(0)
        return np.zeros((0, 4, 2)), z.astype(np.int64), z, z, None
    allseg = np.concatenate([p[0] for p in parts])
    pos_all = grouped_positions(allseg, n_segments)             # a segment lies in one part
    K = allseg.size
    src = np.empty(K, dtype=np.intp)                            # final slot -> item
    src[pos_all] = np.arange(K)
    has_w = all(p[3] is not None for p in parts)

    def gather(k):
        a = parts[0][k] if len(parts) == 1 else np.concatenate([p[k] for p in parts])
        return a.take(src, axis=0)
    tt = gather(2)
    segk = allseg.take(src).astype(np.int64, copy=False)
    return gather(1), segk, tt[:, 0], tt[:, 1], gather(3) if has_w else None


def _segment_points(ctrl_uv, degree, seg, t):
    """(u, v) (n, 2) on source segments ``seg`` at parameters t."""
    c = ctrl_uv[seg]
    B = bz.basis(3, t)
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
    from ...geometry.bspline import find_span, basis_funs_derivs
    from .layout import _iso_curves
    n = mids.size
    a0, a1 = surface.domain[along]
    t = a0 + (a1 - a0) * (np.arange(samples) + 0.5) / samples
    # the lines' mid-curves as 1-D rational curves (one shared basis for all lines), and the
    # neighbouring curves a tiny step across for the across derivative (toward the interior)
    c0, c1 = surface.domain[1 - along]
    h = 1e-6 * (c1 - c0) * np.where(mids < 0.5 * (c0 + c1), 1.0, -1.0)
    iso = "v" if along == 0 else "u"
    Pw, knots, p = _iso_curves(surface, iso, np.concatenate([mids, mids + h]))
    span = find_span(knots, p, t)
    D = basis_funs_derivs(knots, p, span, t, 1)                          # (T, 2, p+1)
    A = np.matmul(D, Pw[:, span[:, None] - p + np.arange(p + 1)])       # (2n, T, 2, 4)
    X = A[..., 0, :3] / A[..., 0, 3:4]
    P = X[:n]
    d_along = (A[:n, :, 1, :3] - A[:n, :, 1, 3:4] * P) / A[:n, :, 0, 3:4]
    d_across = (X[n:] - P) / h[:, None, None]
    P = P.reshape(-1, 3)
    vis = depth_map.visible(P).reshape(n, samples).astype(float)
    # page Jacobian of the projective page map: d(x/w, y/w) = (dX w - X dw) / w^2
    Pm = camera.page_matrix
    q = P @ Pm[:, :3].T + Pm[:, 3]
    J = []
    for g in (d_along, d_across):                       # unit tangents: every sample weighs 1
        g = g.reshape(-1, 3)
        g = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-300)
        dq = g @ Pm[:, :3].T
        J.append(((dq[:, :2] * q[:, 2:] - q[:, :2] * dq[:, 2:]) / (q[:, 2:] ** 2)).reshape(n, samples, 2))
    J = J if along == 0 else J[::-1]                                     # (J_u, J_v)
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


def render_text(scene, *, depth_map=None, progress=None, **options):
    """Keyword form of :func:`text_style` (``options``: fields of :class:`TextOptions`, e.g.
    ``lines=12, shader='specular'``) -> ``(Drawing, stats)``."""
    return text_style(scene, TextOptions.from_kwargs(**options), depth_map=depth_map,
                      progress=progress)


def text_style(scene, options: TextOptions, *, depth_map=None, progress=None) -> StyleResult:
    """Render ``scene`` (surfaces + camera + lights) as half-toned text -> StyleResult.

    ``options`` (:class:`~textart_addon.core.options.TextOptions`): text (default Sonnet CXXX,
    repeated to fill the surfaces), font (a path or Font; default the bundled DejaVu Serif),
    lines (N lines on the tallest surface) or line_height (world height of a line), shader
    ('cosine' | 'specular' | 'diffuse' | 'silhouette' | 'distance' | callable), negative (wide
    outlines where lit, Fig. 7a), ... ``depth_map``: a DepthMap (None: the core z-buffer at
    ``zbuffer_resolution``).

    Stages (each a function below): :func:`_text_inputs`, the depth map, :func:`_merge_stage`,
    :func:`_layout_stage` (orientation + layout), :func:`_cull_stage`, :func:`_shade_stage`,
    :func:`_tone_stage` (widths / colours), then :func:`_compose_stage` and :func:`_emit_stage` in
    bounded chunks of glyphs (:func:`_compose_and_emit`)."""
    o = options
    clock = _Clock(progress)
    fnt, text = _text_inputs(scene, o)
    camera = zoomed_camera(scene.camera, o.zoom, o.zoom_center)
    clock.report(0.0, "depth map")
    if depth_map is None:       # of the input surfaces: merging does not change the geometry
        from ...scene.visibility import zbuffer
        depth_map = zbuffer(list(scene.surfaces), camera, resolution=int(o.zbuffer_resolution))
    clock.tick("zbuffer")
    ms = _merge_stage(scene, o)
    clock.tick("merge")
    clock.report(0.1, "layout")
    pinned = as_pinned(o.pinned_layout)
    if pinned is not None:       # the glyphs of an earlier frame, on this frame's surfaces
        lay = pinned.layout_for(ms.names, ms.surfaces)
    else:
        lay = _any_layout(ms.surfaces, fnt, text, camera, depth_map, o)
    clock.tick("layout")
    clock.report(0.25, "visibility")
    cull = _cull_stage(lay, ms, fnt, camera, depth_map, o)
    clock.tick("cull")
    clock.report(0.3, "shading")
    inten, rgb = _shade_stage(scene, ms.surfaces, cull, camera, o)
    clock.tick("shading")
    tone = _tone_stage(lay, cull, camera, inten, rgb, o)
    clock.report(0.4, "composition")
    drawing = Drawing(camera.page_size, background=tone.paper if o.dark else None,
                      title="TextArt text")
    counts = _compose_and_emit(drawing, lay, cull, ms, tone, fnt, camera, depth_map, o, clock)
    clock.tick("drawing")
    clock.report(1.0, "done")
    stats = _text_stats(lay, cull, ms, counts, tone, clock)
    stats["layout"] = "pinned" if pinned is not None else "computed"
    stats["layout_digest"] = layout_digest(lay, ms.names)
    drawing.meta["text_stats"] = stats
    drawing.meta["text_layout"] = (pinned if pinned is not None else       # for later frames
                                   PinnedLayout.of(lay, ms.names, ms.surfaces))
    # per drawn glyph: page position of its centre, requested ink amount (0..1), width, intensity
    keep = cull.keep
    drawing.meta["text_glyphs"] = {
        "page": camera.project(cull.centers[keep]) if keep.size else np.zeros((0, 2)),
        "ink": np.asarray(tone.f, dtype=float),
        "width": tone.wlo + (tone.wmax - tone.wlo) * np.clip(tone.f, 0, 1),
        "intensity": np.asarray(inten, dtype=float), "chars": [lay.chars[i] for i in keep],
    }
    return StyleResult(drawing, stats)


class _Clock:
    """Seconds per stage (``tick(name)`` adds the time since the last tick) and progress."""

    def __init__(self, progress):
        self.progress = progress
        self.start = self.t0 = time.perf_counter()
        self.secs = {}

    def tick(self, name):
        self.secs[name] = self.secs.get(name, 0.0) + time.perf_counter() - self.t0
        self.t0 = time.perf_counter()

    def report(self, frac, msg):
        if self.progress is not None:
            self.progress(float(frac), msg)


def _text_inputs(scene, o):
    """The font (loaded) and the text (default: the bundled sonnet); refuses empty input."""
    if not list(scene.surfaces):
        raise InputError("the scene has no surfaces to draw")
    fnt = o.font if isinstance(o.font, Font) else load_font(o.font)
    text = default_text() if o.text is None else o.text
    if not words_of(text):
        raise LayoutError("the text is empty: nothing to lay out")
    return fnt, text


@dataclass
class _Merged:
    """The surfaces the text is laid on (input patches joined where they share a boundary)."""
    surfaces: list
    groups: list            # input indices of every surface
    maps: list | None       # merge_patches' maps (None: not merged)
    in_names: list
    in_domains: list
    names: list             # name of every surface
    sizes: np.ndarray       # visibility push size of every surface (largest input patch)
    meshes: bool = False    # triangle meshes (UV islands), not NURBS


def _merge_stage(scene, o):
    """Merge patches sharing whole boundaries (text flows across the seams) -> :class:`_Merged`."""
    surfaces = list(scene.surfaces)
    in_names = list(scene_names(scene, surfaces))
    in_sizes = [s.size for s in surfaces]
    groups = [[i] for i in range(len(surfaces))]
    maps = None
    in_domains = [s.domain for s in surfaces]
    is_mesh = [getattr(s, "kind", "nurbs") == "mesh" for s in surfaces]
    meshes = any(is_mesh)
    nurbs = [i for i, m in enumerate(is_mesh) if not m]       # NURBS patches (merged together)
    if o.merge and len(nurbs) > 1:
        merged, g, mp = merge_patches([surfaces[i] for i in nurbs], tol=float(o.merge_tol),
                                      names=[in_names[i] for i in nurbs], maps=True)
        rest = [i for i, m in enumerate(is_mesh) if m]        # mesh islands: as they are
        groups = [[nurbs[k] for k in gg] for gg in g] + [[i] for i in rest]
        maps = ([[(nurbs[k], A, c) for k, A, c in m] for m in mp]
                + [[(i, np.eye(2), np.zeros(2))] for i in rest])
        surfaces = list(merged) + [surfaces[i] for i in rest]
    names = [merged_name([in_names[k] for k in sorted(g)]) or in_names[g[0]] for g in groups]
    sizes = np.array([max(in_sizes[k] for k in g) for g in groups], dtype=float)
    return _Merged(surfaces, groups, maps, in_names, in_domains, names, sizes, meshes)


def _any_layout(surfaces, fnt, text, camera, depth_map, o):
    """The layout stage on NURBS surfaces (:func:`_layout_stage`), mesh UV islands
    (:func:`_mesh_layout`) or both: a scene mixing the two kinds is laid out per kind with one
    line height (the tallest surface or island of either kind gets ``lines`` lines) and the two
    layouts are joined (:func:`.mesh_layout.concat_layouts`)."""
    is_mesh = np.array([getattr(s, "kind", "nurbs") == "mesh" for s in surfaces], bool)
    if is_mesh.all():
        return _mesh_layout(surfaces, fnt, text, camera, depth_map, o)
    if not is_mesh.any():
        return _layout_stage(surfaces, fnt, text, camera, depth_map, o)
    from .layout import _surface_heights
    from .mesh_layout import concat_layouts, island_heights
    ia, ib = np.flatnonzero(~is_mesh), np.flatnonzero(is_mesh)
    SA, SB = [surfaces[i] for i in ia], [surfaces[i] for i in ib]
    lh = o.line_height
    if lh is None:
        lines = 30 if o.lines is None else int(o.lines)
        hA = _surface_heights(SA, _nurbs_orientation(SA, camera, depth_map, o)[0], 16)[1]
        hB = island_heights(SB, _mesh_orientation(SB, camera, depth_map, o)[0])[0]
        lh = max(float(hA.max()), float(hB.max())) / max(lines, 1)
    la = _layout_stage(SA, fnt, text, camera, depth_map, o, line_height=lh)
    lb = _mesh_layout(SB, fnt, text, camera, depth_map, o, line_height=lh)
    return concat_layouts([(la, ia), (lb, ib)], len(surfaces))


def _mesh_orientation(surfaces, camera, depth_map, o):
    """Per island ``(dirs, flips, mirrors)`` from the orientation options."""
    from .mesh_layout import orient_islands
    auto = o.orient == "auto"
    if auto or o.direction == "auto":
        ori = orient_islands(surfaces, camera, depth_map, o.direction)
        dirs = [d for d, _, _ in ori]
        flips = [f if auto else False for _, f, _ in ori]
        mirrors = [m if auto else False for _, _, m in ori]
    else:
        dirs = [o.direction] * len(surfaces)
        flips, mirrors = [False] * len(surfaces), [False] * len(surfaces)
    flips = [f ^ bool(o.flip) for f in flips]
    mirrors = [m ^ bool(o.mirror) for m in mirrors]
    return dirs, flips, mirrors


def _mesh_layout(surfaces, fnt, text, camera, depth_map, o, line_height=None):
    """Layout on UV islands (:func:`.mesh_layout.plan_mesh_layout`) with the orientation
    options of :func:`text_style` (``line_height``: overrides the options' lines)."""
    from .mesh_layout import plan_mesh_layout
    auto = o.orient == "auto"
    dirs, flips, mirrors = _mesh_orientation(surfaces, camera, depth_map, o)
    return plan_mesh_layout(surfaces, fnt, text, lines=o.lines,
                            line_height=o.line_height if line_height is None else line_height,
                            direction=dirs, flip=flips, mirror=mirrors, margin=float(o.margin),
                            letter_spacing=float(o.letter_spacing),
                            word_spacing=float(o.word_spacing), repeat=bool(o.repeat),
                            max_word_gap=float(o.max_word_gap), align=str(o.align),
                            max_glyphs=int(o.max_glyphs), camera=camera,
                            depth_map=depth_map, orient_runs=auto)


def _layout_stage(surfaces, fnt, text, camera, depth_map, o, line_height=None):
    """Orientation (per surface, then per line with ``orient='auto'``) and the layout
    (``line_height``: overrides the options' lines)."""
    dirs, flips, mirrors, orient_cb = _nurbs_orientation(surfaces, camera, depth_map, o)
    return plan_layout(surfaces, fnt, text, orient_lines=orient_cb, lines=o.lines,
                       line_height=o.line_height if line_height is None else line_height,
                       direction=dirs, flip=flips, mirror=mirrors,
                       margin=float(o.margin), letter_spacing=float(o.letter_spacing),
                       word_spacing=float(o.word_spacing), repeat=bool(o.repeat),
                       max_word_gap=float(o.max_word_gap), align=str(o.align),
                       max_glyphs=int(o.max_glyphs))


def _nurbs_orientation(surfaces, camera, depth_map, o):
    """Per surface ``(dirs, flips, mirrors, orient_lines callback | None)``."""
    dirs, flips, mirrors = [], [], []
    if o.orient == "auto" or o.direction == "auto":
        for d, f, m, _ in _auto_orient(surfaces, camera, depth_map, o.direction):
            dirs.append(d)
            flips.append(f if o.orient == "auto" else False)
            mirrors.append(m if o.orient == "auto" else False)
    else:
        dirs = [o.direction] * len(surfaces)
        flips = [False] * len(surfaces)
        mirrors = [False] * len(surfaces)
    flips = [f ^ bool(o.flip) for f in flips]
    mirrors = [m ^ bool(o.mirror) for m in mirrors]
    orient_cb = None
    if o.orient == "auto":
        def orient_cb(i, along, mids, f0, m0):
            return _orient_lines(surfaces[i], along, mids, camera, depth_map, f0, m0,
                                 bool(o.flip), bool(o.mirror))
    return dirs, flips, mirrors, orient_cb


@dataclass
class _Culled:
    """The glyphs kept for drawing: ``centers (G, 3)`` of every laid-out glyph, ``keep (K,)``
    indices of the kept ones, their ``normals (K, 3)`` and input patch ``patch_of (K,)`` (or
    None)."""
    centers: np.ndarray
    keep: np.ndarray
    normals: np.ndarray
    patch_of: np.ndarray | None


def _cull_stage(lay, ms, fnt, camera, depth_map, o):
    """Depth test of the centre of every glyph's parametric box (culled before composing)."""
    surfaces = ms.surfaces
    G = lay.n_glyphs
    centers = np.zeros((G, 3))
    for i, s in enumerate(surfaces):
        sel = np.flatnonzero(lay.surface == i)
        if sel.size:
            centers[sel] = s.evaluate(lay.center_uv[sel, 0], lay.center_uv[sel, 1])
    # push toward the viewer by a fraction of the glyph's own surface size (thin parts of
    # small objects in a big scene must not see through themselves)
    push = depth_map.push_distances(centers, ms.sizes[lay.surface]) if G else None
    vis = depth_map.visible(centers, push=push)
    if o.clip_partial:
        # also compose glyphs whose centre is hidden but a corner of their box is visible
        vis = vis | _corners_visible(lay, surfaces, fnt, depth_map, push)
    # off-page glyphs (close-ups) are not composed: centre farther than 4 line heights outside
    if G:
        pg = camera.project(centers)
        lh_mm = lay.line_height * np.asarray(camera.mm_per_world(centers), dtype=float)
        pw, ph = camera.page_size
        mg = 4.0 * lh_mm
        vis &= ((pg[:, 0] > -mg) & (pg[:, 0] < pw + mg) & (pg[:, 1] > -mg) & (pg[:, 1] < ph + mg))
    keep = np.flatnonzero(vis)
    normals = np.zeros((keep.size, 3))                             # of the kept glyphs only
    ks = lay.surface[keep]
    for i, s in enumerate(surfaces):
        sel = np.flatnonzero(ks == i)
        if sel.size:
            normals[sel] = s.normal(lay.center_uv[keep[sel], 0], lay.center_uv[keep[sel], 1])
    return _Culled(centers, keep, normals, _input_patches(lay, ms, keep))


def _input_patches(lay, ms, keep):
    """Merged surfaces spanning several input names: every kept glyph's input patch (its name
    goes to the strokes' meta['patch'] and, "[i]" stripped, meta['object']); else None."""
    if ms.maps is None or not any(len({ms.in_names[k] for k in g}) > 1 for g in ms.groups):
        return None
    ks = lay.surface[keep]
    patch_of = np.full(keep.size, -1, dtype=np.int64)
    for i, members in enumerate(ms.maps):
        sel = np.flatnonzero(ks == i)
        if sel.size == 0 or len(members) == 1:
            patch_of[sel] = members[0][0]
            continue
        uv = lay.center_uv[keep[sel]]
        left = np.ones(sel.size, dtype=bool)
        for k, A, c in members:
            (a0, a1), (b0, b1) = ms.in_domains[k]
            box = A @ np.array([[a0, a1], [b0, b1]]) + c[:, None]
            lo, hi = box.min(axis=1), box.max(axis=1)
            m = left & np.all((uv >= lo) & (uv <= hi), axis=1)
            patch_of[sel[m]] = k
            left &= ~m
        patch_of[sel[left]] = members[0][0]
    return patch_of


def _shade_stage(scene, surfaces, cull, camera, o):
    """Intensity ``(K,)`` of every kept glyph (Eqs. 4.6-4.9) and, in colour mode, its unclipped
    shaded colour ``(K, 3)`` (else None)."""
    shader = o.shader
    params = o.shading_params()
    use_color = bool(o.color_shading)
    if use_color and shader in ("cosine", "specular", "distance", "diffuse"):
        params = fig10_params(params)
    P, N = cull.centers[cull.keep], cull.normals
    V = camera.view_dirs(P)
    lights = [l for l in scene.lights if getattr(l, "kind", "directional") != "ambient"]
    amb = float(getattr(scene, "ambient_total", 0.0) or 0.0)
    if amb:
        params = params.with_(ambient=params.ambient + amb)
    if shader == "distance" and not any(getattr(l, "kind", "") == "point" for l in lights):
        # Eq. 4.9 needs a point light: put one toward each directional light
        bb = np.array([s.bbox() for s in surfaces])
        lo, hi = bb[:, 0].min(axis=0), bb[:, 1].max(axis=0)
        c, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
        lights = [Light.point(c + float(o.light_distance) * size * np.asarray(l.direction),
                              color=l.color, energy=l.energy) if l.kind == "directional" else l
                  for l in lights]
    if not cull.keep.size:
        return np.zeros(0), None
    inten = _sh.shade(shader, P, N, V, lights, params)
    rgb = (_sh.shade_rgb(shader, P, N, V, lights, params.with_(clip=False))
           if use_color else None)                                # unclipped: keeps the hue
    return inten, rgb


@dataclass
class _Tone:
    """Ink amount ``f (K,)`` per kept glyph, outline widths (mm), ink / paper colours."""
    f: np.ndarray
    wmin: float
    wmax: float
    wlo: float              # thinnest drawn width (colour mode: the colour floor)
    ink: tuple
    paper: tuple
    col: np.ndarray | None  # per-glyph colour (K, 3) in colour mode
    page_h: np.ndarray      # page line height (mm) of every kept glyph
    ref_h: float


def _tone_stage(lay, cull, camera, inten, rgb, o):
    """Widths and colours from the intensities -> :class:`_Tone`."""
    page_h = _page_line_heights(lay, cull.keep, cull.centers, camera)
    ref_h = float(np.median(page_h)) if page_h.size else 1.0
    wmin = float(o.min_width) if o.min_width is not None else 0.006 * ref_h
    wmax = float(o.max_width) if o.max_width is not None else 0.07 * ref_h
    if not (0 <= wmin <= wmax):
        raise InputError(f"widths must satisfy 0 <= min_width <= max_width (--min-width, "
                         f"--max-width), got {wmin:g}, {wmax:g}")
    dark = bool(o.dark)
    # ink amount f in [0, 1]: on white paper ink is dark, so more ink where darker (Fig. 7b);
    # on a dark background ink is light, so more ink where lit (Fig. 11). negative swaps.
    f = (inten if dark else 1.0 - inten)
    if o.negative:
        f = 1.0 - f
    ink = (1.0, 1.0, 1.0) if dark else (0.0, 0.0, 0.0)
    paper = (0.0, 0.0, 0.0) if dark else (1.0, 1.0, 1.0)
    wlo, col = wmin, None
    if rgb is not None:
        # colour ink follows the shaded colour (shade_rgb) at full strength: its hue, scaled so
        # the brightest channel is 1 (on white paper slightly darkened). The tone is still
        # carried by the width, but the width has a floor (``color_floor`` x max width) so that
        # the lit strokes -- where the specular highlight is -- stay wide enough to show colour.
        sat = rgb - 0.6 * rgb.min(axis=1, keepdims=True)       # more saturated: red reads red
        hue = sat / np.maximum(sat.max(axis=1, keepdims=True), 1e-6)
        col = hue if dark else np.clip(hue * 0.85, 0, 1)
        wlo = max(wmin, float(o.color_floor) * wmax)
    return _Tone(f, wmin, wmax, wlo, ink, paper, col, page_h, ref_h)


@dataclass
class _Composed:
    """The kept glyphs' segments composed with their surfaces and approximated on the page."""
    lib: dict               # glyph library (_glyph_library)
    n_segments: int
    seg_glyph: np.ndarray   # (S,) kept glyph of every segment
    seg_contour: np.ndarray  # (S,) contour of every segment
    seg_surf: np.ndarray    # (S,) surface of every segment
    cubs: np.ndarray        # (C, 4, 2) page cubics sorted by (segment, t)
    segk: np.ndarray        # (C,) their segment
    w3: np.ndarray | None   # (C, 4, 3) world control points (points3d) or None
    vis_piece: np.ndarray | None   # (C,) visibility of every piece (clip_partial)
    n_pieces: int


def _glyph_segments(lay, keep, lib):
    """Every kept glyph's outline segments in (u, v): ``(seg_glyph (S,), ctrl_uv (S, 4, 2),
    degree (S,), contour (S,), surface (S,))`` through each glyph's affine font -> (u, v) map."""
    gk = lay.glyph[keep]
    nseg = lib["count"][gk]
    S_total = int(nseg.sum())
    seg_glyph = np.repeat(np.arange(keep.size), nseg)             # index into keep
    first = np.concatenate([[0], np.cumsum(nseg)[:-1]])
    # gathers by take (rows copied whole: several times faster than fancy indexing)
    seg_src = lib["start"][gk].take(seg_glyph) + (np.arange(S_total) - first.take(seg_glyph))
    # contiguous operands: the 6 affine rows gathered per segment (6, S), the font's x and y
    # control coordinates (S, 4) each; u = (a x + b y) + c as before, in place
    A = np.ascontiguousarray(lay.affine[keep].reshape(-1, 6).T).take(seg_glyph, axis=1)  # (6, S)
    fx, fy = lib["ctrl_x"].take(seg_src, axis=0), lib["ctrl_y"].take(seg_src, axis=0)   # (S, 4)
    ctrl_uv = np.empty((S_total, 4, 2))
    tmp = np.empty_like(fx)
    for c in (0, 1):
        acc = np.multiply(A[3 * c, :, None], fx)
        acc += np.multiply(A[3 * c + 1, :, None], fy, out=tmp)
        acc += A[3 * c + 2, :, None]
        ctrl_uv[..., c] = acc
    return (seg_glyph, ctrl_uv, lib["degree"].take(seg_src), lib["contour"].take(seg_src),
            lay.surface[keep].take(seg_glyph))


def _compose_stage(lay, keep, lib, surfaces, camera, depth_map, o, clock):
    """Exact composition of the glyphs ``keep`` (a chunk of the kept ones), batched per
    surface -> :class:`_Composed`."""
    seg_glyph, ctrl_uv, deg, seg_contour, seg_surf = _glyph_segments(lay, keep, lib)
    S_total = seg_glyph.size
    results, n_pieces = [], 0
    nsurf = max(len(surfaces), 1)
    for i, s in enumerate(surfaces):
        sel = np.flatnonzero(seg_surf == i)
        if sel.size == 0:
            continue
        clock.report(0.4 + 0.45 * i / nsurf, f"composition: surface {i + 1} of {nsurf}")
        args = (ctrl_uv.take(sel, axis=0), deg.take(sel), float(o.tolerance), camera.page_matrix,
                o.output_curves,
                bool(o.points3d))
        if hasattr(s, "compose_glyph_segments"):           # a surface kind's own exact composition
            r = s.compose_glyph_segments(*args)
        else:
            r = _compose_surface(s, *args, owned=True)      # args[0]: a fresh gather
        r["parts"] = [(sel.take(sg),) + tuple(rest) for sg, *rest in r["parts"]]
        n_pieces += r["pieces"]
        results.append(r)
    cubs, segk, tt0, tt1, w3 = _merge_by_segment(results, S_total)
    results = r = None                                             # merged: free the parts
    vis_piece = None
    on_surface = np.isfinite(cubs[:, 0, 0])  # pieces off a UV island come back NaN: clipped
    if not on_surface.all():
        vis_piece = on_surface
    if o.clip_partial and segk.size:
        # visibility of every output piece at the surface point of its middle
        uv = _segment_points(ctrl_uv, deg, segk, 0.5 * (tt0 + tt1))
        X = np.zeros((segk.size, 3))
        ss = seg_surf[segk]
        for i, s in enumerate(surfaces):
            m = np.flatnonzero(ss == i)
            if m.size:
                (u0, u1), (v0, v1) = s.domain
                X[m] = s.evaluate(np.clip(uv[m, 0], u0, u1), np.clip(uv[m, 1], v0, v1))
        vis_piece = depth_map.visible(X) & (on_surface if vis_piece is not None else True)
    return _Composed(lib, S_total, seg_glyph, seg_contour, seg_surf, cubs, segk, w3, vis_piece,
                     n_pieces)


def _emit_stage(drawing, lay, keep, f, col, patch_names, ms, comp, tone, fnt, camera, o):
    """Strokes of the glyphs ``keep`` (a chunk; ``f``, ``col``, ``patch_names`` theirs) added
    to ``drawing``: fill widths (filled text) and :func:`_emit` -> number of strokes."""
    if not comp.segk.size:
        return 0
    fill_width = None
    if o.fill:
        if o.fill_rule == "threshold":
            fill_width = _threshold_fill_widths(f, tone.wmax)
        else:
            cell = _cell_areas(lay, keep, ms.surfaces, camera, fnt)
            fill_width, cal = _fill_widths(
                comp.cubs, comp.seg_glyph[comp.segk], comp.seg_contour[comp.segk], keep.size,
                comp.lib, lay.glyph[keep], cell, f, tone.page_h, float(o.fill_bold_max),
                float(o.fill_erode_max))
            drawing.meta["text_fill"] = cal
    return _emit(drawing, comp.cubs, comp.segk, comp.seg_glyph, comp.seg_contour, comp.seg_surf,
                 keep, lay, f, tone.wlo, tone.wmax, tone.ink, tone.paper, col, bool(o.fill),
                 comp.vis_piece, o.output_curves, comp.lib, ms.names, comp.w3, fill_width,
                 patch_names)


def _compose_and_emit(drawing, lay, cull, ms, tone, fnt, camera, depth_map, o, clock):
    """:func:`_compose_stage` then :func:`_emit_stage` in bounded chunks of kept glyphs (same
    strokes in the same order; filled text is calibrated over all glyphs: one chunk).  Returns
    the counts ``{strokes, segments, pieces, cubics}``."""
    lib = _glyph_library(fnt, lay.glyph_names)
    keep = cull.keep
    n = dict(strokes=0, segments=0, pieces=0, cubics=0)
    step = keep.size if o.fill else _GLYPH_CHUNK
    for c0 in range(0, keep.size, max(step, 1)):
        kc = slice(c0, c0 + step)
        comp = _compose_stage(lay, keep[kc], lib, ms.surfaces, camera, depth_map, o, clock)
        clock.tick("compose+approximate")
        clock.report(0.85, "drawing")
        pn = None if cull.patch_of is None else [ms.in_names[k] for k in cull.patch_of[kc]]
        n["strokes"] += _emit_stage(drawing, lay, keep[kc], tone.f[kc],
                                    None if tone.col is None else tone.col[kc], pn, ms, comp,
                                    tone, fnt, camera, o)
        clock.tick("drawing")
        n["segments"] += comp.n_segments
        n["pieces"] += comp.n_pieces
        n["cubics"] += int(comp.cubs.shape[0])
        comp = None
    return n


_GLYPH_CHUNK = 8192           # kept glyphs composed and emitted at a time (bounded memory)


def _text_stats(lay, cull, ms, counts, tone, clock):
    stats = {
        "strokes": int(counts["strokes"]),
        "glyphs": int(cull.keep.size),
        "glyphs_laid_out": int(lay.n_glyphs),
        "lines": int(sum(1 for t in lay.line_text if t)),
        "surfaces": len(ms.surfaces),
        "surfaces_in": int(sum(len(g) for g in ms.groups)),
        "merged": [list(map(int, g)) for g in ms.groups if len(g) > 1],
        "segments": int(counts["segments"]),
        "pieces": int(counts["pieces"]),
        "cubics": int(counts["cubics"]),
        "line_height": float(lay.line_height),
        "page_line_height_mm": tone.ref_h,
        "widths_mm": [tone.wmin, tone.wmax],
        "seconds": clock.secs,
    }
    clock.secs["total"] = time.perf_counter() - clock.start
    return stats


def _corners_visible(lay, surfaces, fnt, depth_map, push=None):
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
        vis |= depth_map.visible(P, push=push)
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
    ctrl = np.concatenate([o.ctrl for o in outs]) if outs else np.zeros((0, 4, 2))
    return {
        "count": cnt, "start": start,
        "ctrl": ctrl,
        "ctrl_x": np.ascontiguousarray(ctrl[..., 0]), "ctrl_y": np.ascontiguousarray(ctrl[..., 1]),
        "degree": np.concatenate([o.degree for o in outs]) if outs else np.zeros(0, np.int64),
        "contour": np.concatenate([o.contour for o in outs]) if outs else np.zeros(0, np.int64),
        "area": area,
    }


def _cubic_area2(c):
    """Twice the signed area swept from the origin by cubic Béziers c (n, 4, 2) (Green)."""
    t, w = np.polynomial.legendre.leggauss(6)
    t = 0.5 * (t + 1)
    w = 0.5 * w
    B = bz.basis(3, t)
    dB = bz.basis_derivative(3, t)
    P = np.einsum("sk,nkd->nsd", B, c)
    dP = np.einsum("sk,nkd->nsd", dB, c)
    return np.einsum("s,ns->n", w, P[..., 0] * dP[..., 1] - P[..., 1] * dP[..., 0])


def scene_names(scene, surfaces):
    """Surface/object name of every surface (``scene.names``, else ``surface.name``)."""
    names = getattr(scene, "names", None)
    if names is not None and len(names) == len(surfaces):
        return [str(n) for n in names]
    return [getattr(s, "name", None) or f"surface{i}" for i, s in enumerate(surfaces)]


def _cell_areas(lay, keep, surfaces, camera, fnt):
    """Page area (mm^2) of every kept glyph's cell -- advance x line height, i.e. the font box
    [0, advance] x [descender, ascender] -- as the quadrilateral of its four corners mapped
    through the glyph's affine (u, v) map, the surface and the camera."""
    adv = np.array([max(fnt.outline(n).advance, 1e-3 * fnt.units_per_em) for n in lay.glyph_names])
    gk = lay.glyph[keep]
    A = lay.affine[keep]                                             # (K, 2, 3)
    xs = np.stack([np.zeros(keep.size), adv[gk], adv[gk], np.zeros(keep.size)], 1)   # (K, 4)
    ys = np.broadcast_to(np.array([fnt.descender, fnt.descender, fnt.ascender, fnt.ascender],
                                  dtype=float), xs.shape)
    u = A[:, 0, 0, None] * xs + A[:, 0, 1, None] * ys + A[:, 0, 2, None]
    v = A[:, 1, 0, None] * xs + A[:, 1, 1, None] * ys + A[:, 1, 2, None]
    X = np.zeros((keep.size, 4, 3))
    ks = lay.surface[keep]
    for i, s in enumerate(surfaces):
        sel = np.flatnonzero(ks == i)
        if sel.size:
            (u0, u1), (v0, v1) = s.domain
            X[sel] = s.evaluate(np.clip(u[sel], u0, u1), np.clip(v[sel], v0, v1))
    q = camera.project(X.reshape(-1, 3)).reshape(-1, 4, 2)
    x, y = q[..., 0], q[..., 1]
    return 0.5 * np.abs((x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y).sum(1))


def _fill_widths(cubs, g_of, con, n_glyphs, lib, gid, cell, f, line_mm, bold_max=0.4,
                 erode_max=0.8, steiner=True, samples=8):
    """Calibrated outline widths of filled glyphs (signed mm per kept glyph: > 0 an ink outline
    that emboldens, < 0 a paper-coloured outline that erodes).

    From the composed page cubics (sorted by glyph and contour) every glyph's page area ``A``
    and perimeter ``P`` are measured on the outlines flattened at ``samples`` chords per cubic
    (vectorised shoelace; counters count negatively). An outline of width ``w = 2 r`` centred on
    the contours grows the ink to the outer parallel body, ``A(r) = A + P r + chi pi r^2``
    (Steiner; ``chi`` = ink contours - counters, so the disk term of the round joins is counted
    once per outer contour), and a paper outline shrinks it to the inner one, ``A(-r)``. The
    width solves ``A(r) = f C`` for the requested ink fraction ``f`` of the glyph's cell area
    ``C`` (advance x line height on the page), clamped to ``[-erode_max * 2A/P, bold_max *
    line height]`` (2A/P is the mean stem width: eroding that much erases the glyph).

    Returns (widths (n_glyphs,), dict of the per-glyph numbers: area, perimeter, cell, chi,
    achieved model ink fraction, achievable range)."""
    t = np.arange(samples + 1) / samples
    B = bz.basis(3, t)                                               # (s+1, 4)
    x = cubs[..., 0] @ B.T                                           # (K, s+1)
    y = cubs[..., 1] @ B.T
    cr = (x[:, :-1] * y[:, 1:] - x[:, 1:] * y[:, :-1]).sum(1)
    ln = np.hypot(np.diff(x, axis=1), np.diff(y, axis=1)).sum(1)
    A = 0.5 * np.abs(np.bincount(g_of, weights=cr, minlength=n_glyphs))
    P = np.bincount(g_of, weights=ln, minlength=n_glyphs)
    # Euler characteristic: ink contours minus counters of every glyph
    flags, off = _contour_ink_flags(lib)
    first = np.ones(g_of.size, dtype=bool)
    first[1:] = (g_of[1:] != g_of[:-1]) | (con[1:] != con[:-1])
    gc = g_of[first]
    sign = np.where(flags[off[gid[gc]] + con[first]], 1.0, -1.0)
    chi = np.bincount(gc, weights=sign, minlength=n_glyphs) if steiner else np.zeros(n_glyphs)
    rho = np.clip(np.asarray(f, dtype=float), 0.0, 1.0)
    C = np.maximum(np.asarray(cell, dtype=float), 1e-300)
    Ps = np.maximum(P, 1e-300)
    a, pc = A / C, P / C
    # erosion (rho < a): inner parallel body, chi pi r^2 + P r + (A - rho C) = 0 for r = w/2 < 0
    c = A - rho * C
    disc = np.maximum(P * P - 4.0 * np.pi * chi * c, 0.0)
    r = -2.0 * c / np.maximum(P + np.sqrt(disc), 1e-300)
    # emboldening (rho > a): the outline's new ink lands on paper with probability (1 - ink),
    # d ink / dw = (P / 2C) (1 - ink) / (1 - a): ink(w) = 1 - (1 - a) exp(-P w / (2 C (1 - a)))
    # -- the first-order growth A + P w / 2 that saturates where the outlines overlap
    free = np.maximum(1.0 - a, 1e-9)
    wb = -2.0 * free / np.maximum(pc, 1e-300) * np.log(np.clip(1.0 - rho, 1e-6, None) / free)
    w = np.where(rho > a, wb, 2.0 * r)
    w_lo = -erode_max * 2.0 * A / Ps
    w_hi = bold_max * np.asarray(line_mm, dtype=float)
    w = np.clip(w, w_lo, w_hi)

    def model(ww):
        grow = 1.0 - free * np.exp(-pc * np.maximum(ww, 0.0) / (2.0 * free))
        rr = 0.5 * np.minimum(ww, 0.0)
        return np.where(ww > 0, grow, (A + P * rr + np.pi * chi * rr * rr) / C)
    cal = {"area": A, "perimeter": P, "cell": C, "chi": chi, "glyph_fraction": A / C,
           "model_ink": model(w), "achievable": np.stack([model(w_lo), model(w_hi)], 1),
           "width": w}
    return w, cal


def _threshold_fill_widths(f, wmax, threshold=0.35):
    """The old guessed rule of filled text (signed outline width per glyph): glyphs darker than
    ``threshold`` are emboldened (ink outline up to ``wmax``), lighter ones eroded (paper
    outline up to 0.6 ``wmax``)."""
    f = np.clip(np.asarray(f, dtype=float), 0.0, 1.0)
    bold = wmax * np.maximum(0.0, (f - threshold) / (1.0 - threshold))
    erode = wmax * 0.6 * np.maximum(0.0, (threshold - f) / threshold)
    return np.where(bold > 0, bold, -erode)


def _contour_ink_flags(lib):
    """Per library contour: True when it is ink (same orientation as the glyph's largest
    contour), False for a counter; and the offset of every library glyph's first contour."""
    areas = lib["area"]
    off = np.zeros(len(areas) + 1, dtype=np.int64)
    np.cumsum([a.size for a in areas], out=off[1:])
    flags = np.zeros(int(off[-1]), dtype=bool)
    for i, ar in enumerate(areas):
        if ar.size:
            main = ar[np.argmax(np.abs(ar))]
            flags[off[i]:off[i + 1]] = np.sign(ar) == np.sign(main)
    return flags, off


def _emit(drawing, cubs, segk, seg_glyph, seg_contour, seg_surf, keep, lay, f, wmin, wmax, ink,
          paper, col, fill, vis_piece, mode, lib, surf_names, w3=None, fill_width=None,
          patch_names=None):
    """Turn output cubics ordered by (segment, t) into strokes: one closed chain per glyph
    contour (or open chains of the visible runs when clipping), all added with one
    :meth:`Drawing.add_many` per style (packed arrays; no Stroke objects). Strokes carry
    ``source`` (the name of the surface the glyph lies on), ``meta['glyph']`` (glyph name),
    ``meta['char']`` and, with ``w3``, ``points3d`` (world control points: nodes exactly on the
    surface). With ``fill``: ``fill_width`` (per kept glyph, signed mm) is the outline width,
    drawn in ink (> 0, emboldening) or in the paper colour (< 0, erosion). Returns the number
    of strokes.

    Stages: :func:`_contour_chains` (packed chains per contour), :func:`_clip_chains` (visible
    runs), :func:`_stroke_meta` (names), then one ``add_many`` or :func:`_emit_filled`."""
    cubic = mode != "polyline"
    kind = "cubic" if cubic else "polyline"
    ch = _contour_chains(cubs, segk, seg_glyph, seg_contour, cubic, w3)
    owner = np.arange(ch["starts"].size)
    if vis_piece is not None and not vis_piece.all():
        ch, owner = _clip_chains(ch, cubs, w3, vis_piece, cubic)
        if not owner.size:
            return 0
    g = ch["glyph"][owner]                                         # kept glyph of every stroke
    meta, source = _stroke_meta(lay, keep, surf_names, patch_names, g)
    color = (np.clip(np.asarray(col, dtype=float)[:, :3], 0.0, 1.0)[g] if col is not None
             else np.asarray(ink, dtype=float))
    if fill:
        contour = seg_contour[segk[ch["starts"][owner]]]
        return _emit_filled(drawing, ch, g, contour, lay.glyph[keep], lib, f, wmin, wmax,
                            color, col is not None, paper, fill_width, meta, source, kind)
    width = (wmin + (wmax - wmin) * np.clip(f, 0, 1))[g]
    drawing.add_many(ch["points"], ch["counts"], kind=kind, width=width, color=color,
                     closed=ch["closed"], layer=_TEXT_LAYER, source=source, style="text",
                     meta=meta, points3d=ch["points3d"])
    return int(ch["counts"].size)


_TEXT_LAYER = "text"                      # Inkscape layer, like "hatch" and "outline"


def _contour_chains(cubs, segk, seg_glyph, seg_contour, cubic, w3):
    """Packed chains, one per glyph contour, of output cubics ``(n, 4, 2)`` ordered by
    (segment, t). Returns a dict: ``starts``/``ends`` ``(C,)`` cubic ranges of the contours,
    ``glyph`` ``(C,)`` kept glyph of each, ``points`` ``(P, 2)`` (cubic chains
    ``[P0 | P1 P2 P3 | P1 P2 P3 ...]``, or the polyline vertices), ``points3d`` ``(P, 3)`` | None
    (the same of ``w3``), ``counts`` ``(C,)`` points per chain, ``closed`` ``(C,)``."""
    n = cubs.shape[0]
    g_of = seg_glyph[segk]
    con = seg_contour[segk]
    newc = np.empty(n, dtype=bool)
    newc[0] = True
    newc[1:] = (g_of[1:] != g_of[:-1]) | (con[1:] != con[:-1])
    starts = np.flatnonzero(newc)
    C = starts.size
    ends = np.append(starts[1:], n)
    lens = ends - starts
    big3 = None
    if cubic:
        m = np.ones(3 * n + C, dtype=bool)
        m[3 * starts + np.arange(C)] = False
        big = np.empty((3 * n + C, 2))
        big[m] = cubs[:, 1:].reshape(-1, 2)
        big[~m] = cubs[starts, 0]
        counts = 3 * lens + 1
        if w3 is not None:
            big3 = np.empty((3 * n + C, 3))
            big3[m] = w3[:, 1:].reshape(-1, 3)
            big3[~m] = w3[starts, 0]
    else:
        big = cubs[:, 0]
        big3 = w3[:, 0] if w3 is not None else None
        counts = lens
    return {"starts": starts, "ends": ends, "glyph": g_of[starts], "points": big,
            "points3d": big3, "counts": counts, "closed": np.ones(C, dtype=bool)}


def _run_chain(cc, cubic):
    """Points of one open chain of consecutive cubics ``cc (r, 4, D)``: ``(3r+1, D)`` for cubic
    output, ``(r+1, D)`` (the polyline's vertices) otherwise."""
    if cubic:
        return np.concatenate([cc[:1, 0], cc[:, 1:].reshape(-1, cc.shape[-1])])
    return np.concatenate([cc[:, 0], cc[-1:, 3]])


def _clip_chains(ch, cubs, w3, vis_piece, cubic):
    """Replace the partly visible contours of ``ch`` (:func:`_contour_chains`) by open chains of
    their visible runs (``vis_piece (n,)`` per output cubic). Returns ``(chains, owner)``:
    the new chains (same keys; ``closed`` False for the runs) and ``owner (S,)`` the contour of
    each."""
    starts, ends, counts = ch["starts"], ch["ends"], ch["counts"]
    big, big3 = ch["points"], ch["points3d"]
    pieces_p, pieces_3, cl, owner = [], [], [], []
    ok = np.minimum.reduceat(vis_piece.astype(np.int8), starts).astype(bool)
    cs = np.cumsum(np.concatenate([[0], counts]))
    for ci in range(starts.size):
        a, b = int(starts[ci]), int(ends[ci])
        if ok[ci]:
            pieces_p.append(big[cs[ci]:cs[ci + 1]])
            pieces_3.append(big3[cs[ci]:cs[ci + 1]] if big3 is not None else None)
            cl.append(True)
            owner.append(ci)
            continue
        for r0, r1 in _runs(vis_piece[a:b]):
            pieces_p.append(_run_chain(cubs[a + r0:a + r1], cubic))
            pieces_3.append(_run_chain(w3[a + r0:a + r1], cubic) if w3 is not None else None)
            cl.append(False)
            owner.append(ci)
    owner = np.asarray(owner, dtype=np.int64)
    if not owner.size:
        return ch, owner
    out = dict(ch)
    out["counts"] = np.fromiter(map(len, pieces_p), np.int64, len(pieces_p))
    out["points"] = np.concatenate(pieces_p)
    out["points3d"] = np.concatenate(pieces_3) if big3 is not None else None
    out["closed"] = np.asarray(cl, dtype=bool)
    return out, owner


def _stroke_meta(lay, keep, surf_names, patch_names, g):
    """Per stroke of kept glyphs ``g (S,)``: ``(meta, source)`` — meta lists ``glyph``, ``char``
    (and ``patch`` / ``object`` on merged surfaces of several inputs), source the surface names."""
    gname = [lay.glyph_names[i] for i in lay.glyph[keep].tolist()]
    gchar = [lay.chars[i] for i in keep.tolist()]
    snames = [surf_names[i] for i in lay.surface[keep].tolist()]
    gl = g.tolist()
    meta = {"glyph": [gname[i] for i in gl], "char": [gchar[i] for i in gl]}
    if patch_names is not None:            # merged surface of several inputs: the input patch
        meta["patch"] = [patch_names[i] for i in gl]
        objn = {n: re.sub(r"\[\d+\]$", "", n) for n in set(patch_names)}
        meta["object"] = [objn[n] for n in meta["patch"]]
    return meta, [snames[i] for i in gl]


def _emit_filled(drawing, ch, g, contour, gid_keep, lib, f, wmin, wmax, color, per_glyph_color,
                 paper, fill_width, meta, source, kind):
    """Filled text: every closed contour is filled (ink, or paper for counters) and outlined
    with its glyph's signed ``fill_width``; open (clipped) runs are drawn as plain text. Every
    glyph's ink contours come before its counters (a counter may come first in the font); one
    ``add_many`` per run of equal style, in order. Returns the number of strokes."""
    big, big3, counts, closed = ch["points"], ch["points3d"], ch["counts"], ch["closed"]
    flags, off = _contour_ink_flags(lib)
    is_ink = flags[off[gid_keep[g]] + contour]
    order = np.lexsort((np.arange(g.size), ~is_ink, g))
    if np.any(order != np.arange(g.size)):
        cs0 = np.concatenate([[0], np.cumsum(counts)])
        pidx = _ranges(cs0[:-1][order], counts[order])
        big = big[pidx]
        big3 = big3[pidx] if big3 is not None else None
        counts, closed, g, is_ink = counts[order], closed[order], g[order], is_ink[order]
        ol = order.tolist()
        meta = {k: [v[i] for i in ol] for k, v in meta.items()}
        source = [source[i] for i in ol]
        if per_glyph_color:
            color = color[order]
    col3 = np.broadcast_to(color, (g.size, 3))
    pap = np.broadcast_to(np.asarray(paper, dtype=float), (g.size, 3))
    fw = np.asarray(fill_width, dtype=float)[g]
    width = np.where(closed, np.abs(fw), (wmin + (wmax - wmin) * np.clip(f, 0, 1))[g])
    scol = np.where(closed[:, None], np.where((fw > 0)[:, None], col3, pap), col3)  # bold: ink
    fcol = np.where(closed[:, None], np.where(is_ink[:, None], col3, pap), np.nan)
    brk = np.flatnonzero(closed[1:] != closed[:-1]) + 1
    ra = np.concatenate([[0], brk])
    rb = np.append(brk, closed.size)
    cs = np.concatenate([[0], np.cumsum(counts)])
    for a, b in zip(ra.tolist(), rb.tolist()):
        p0, p1 = int(cs[a]), int(cs[b])
        drawing.add_many(big[p0:p1], counts[a:b], kind=kind, width=width[a:b], color=scol[a:b],
                         fill=fcol[a:b], closed=closed[a:b], layer=_TEXT_LAYER,
                         source=source[a:b], style="text-fill" if closed[a] else "text",
                         meta={k: v[a:b] for k, v in meta.items()},
                         points3d=big3[p0:p1] if big3 is not None else None)
    return int(counts.size)


def _runs(mask):
    """(start, end) runs of True in a boolean array."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    s = np.flatnonzero(d == 1)
    e = np.flatnonzero(d == -1)
    return list(zip(s.tolist(), e.tolist()))
