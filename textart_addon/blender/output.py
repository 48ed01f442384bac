"""TextArt results -> Blender objects in the collection "TextArt".

One object per (source object, style): curve objects (POLY / BEZIER splines with a bevel; the
per-point radius is the stroke's half-width over ``bevel_depth``, so half-width =
``bevel_depth x radius`` exactly) or Grease Pencil v3 objects (per-point radius, vertex colour,
opacity). Every object made here carries ``obj["textart_source"]`` and ``obj["textart_style"]``;
re-running replaces exactly the tagged objects of the same source and style. Source objects and
untagged user objects are never modified or deleted.

Lines sit on the surfaces when the strokes carry their 3D points (``Stroke.points3d``); otherwise
the page is placed on the world XY plane (1 page mm = 1 mm).
"""
from __future__ import annotations

import numpy as np

from ..core.errors import OutputError

__all__ = ["COLLECTION", "ensure_collection", "tagged_objects", "clear_results", "stroke_geometry",
           "write_curves", "write_grease_pencil", "write_hair_curves", "write_results", "flatten_cubics",
           "style_tolerance"]

COLLECTION = "TextArt"
TAG_SOURCE = "textart_source"
TAG_STYLE = "textart_style"
TAG_SOURCE_ID = "textart_source_object"     # ID pointer to the source object (rename-safe)
PAGE_MM = 0.001               # world units per page millimetre when placed on the page plane


def ensure_collection(scene):
    import bpy
    coll = bpy.data.collections.get(COLLECTION)
    if coll is None:
        coll = bpy.data.collections.new(COLLECTION)
    if coll.name not in scene.collection.children and scene.collection.children.get(coll.name) is None:
        try:
            scene.collection.children.link(coll)
        except RuntimeError:
            pass
    return coll


def _source_matches(obj, source):
    """Is ``obj`` (a TextArt result) made from ``source`` (a Blender object, or a name)?

    Results remember their source by an ID pointer (``obj["textart_source_object"]``), so a
    renamed source still finds its results; results without a pointer (older files, or a
    source that was deleted) match by the name they were made with."""
    ptr = obj.get(TAG_SOURCE_ID)
    if not isinstance(source, str):
        if ptr is not None:
            return ptr == source
        return obj.get(TAG_SOURCE) == getattr(source, "name", None)
    if ptr is not None:
        return ptr.name == source
    return obj.get(TAG_SOURCE) == source


def tagged_objects(source=None, style=None):
    """TextArt-made objects (optionally of one source object -- a Blender object or a name --
    and / or style)."""
    import bpy
    out = []
    for obj in bpy.data.objects:
        if TAG_SOURCE not in obj.keys():
            continue
        if source is not None and not _source_matches(obj, source):
            continue
        if style is not None and obj.get(TAG_STYLE) != style:
            continue
        out.append(obj)
    return out


def _gp_collection():
    """``bpy.data`` collection of Grease Pencil v3 data-blocks (4.3-4.5: ``grease_pencils_v3``;
    5.0+: ``grease_pencils``), or None before 4.3 (legacy Grease Pencil only)."""
    import bpy
    if not hasattr(bpy.types, "GreasePencilDrawing"):
        return None
    return bpy.data.grease_pencils_v3 if hasattr(bpy.data, "grease_pencils_v3") else bpy.data.grease_pencils


def _remove_object(obj):
    import bpy
    data = obj.data
    bpy.data.objects.remove(obj, do_unlink=True)
    if data is not None and data.users == 0:
        if isinstance(data, bpy.types.Curve):
            bpy.data.curves.remove(data)
        elif isinstance(data, getattr(bpy.types, "Curves", ())) and hasattr(bpy.data, "hair_curves"):
            bpy.data.hair_curves.remove(data)
        elif _gp_collection() is not None and data.bl_rna.identifier.startswith("GreasePencil"):
            _gp_collection().remove(data)


def _remove_unused_materials():
    import bpy
    for m in list(bpy.data.materials):
        if m.get(TAG_STYLE) is not None and m.users == 0:
            bpy.data.materials.remove(m)


def remove_empty_collection():
    """Delete the "TextArt" collection when nothing is left in it."""
    import bpy
    coll = bpy.data.collections.get(COLLECTION)
    if coll is not None and not coll.objects and not coll.children:
        bpy.data.collections.remove(coll)
        return True
    return False


def clear_results(source=None, style=None):
    """Delete TextArt's tagged objects (all, or of one source / style). Returns the count.
    The "TextArt" collection goes too once it is empty."""
    objs = tagged_objects(source, style)
    for obj in objs:
        _remove_object(obj)
    _remove_unused_materials()
    remove_empty_collection()
    return len(objs)


# ----------------------------------------------------------------------------- geometry
def _node_half_widths(stroke, n_nodes, min_width):
    w = np.asarray(stroke.node_widths(), dtype=float).reshape(-1)
    if len(w) != n_nodes:
        w = np.full(n_nodes, stroke.max_width)
    w = np.maximum(w, min_width)
    return 0.5 * w


def stroke_geometry(stroke, camera, min_width=0.0, on_surface=True):
    """``(kind, nodes (m, 3), handles ((m,3),(m,3)) | None, half_widths (m,))`` in world units.

    kind is 'POLY' or 'BEZIER'. Half-widths are converted from page mm to world units at each
    point (``camera.mm_per_world``) when the points are on the surface."""
    page = np.asarray(stroke.page, dtype=float)
    P3 = None if stroke.points3d is None else np.asarray(stroke.points3d, dtype=float).reshape(-1, 3)
    cubic = stroke.kind == "cubic" and len(page) >= 4
    n_nodes = (len(page) - 1) // 3 + 1 if cubic else len(page)
    hw_mm = _node_half_widths(stroke, n_nodes, min_width)
    use3d = on_surface and P3 is not None and len(P3) in (len(page), n_nodes) and np.all(np.isfinite(P3))
    if use3d:
        pts = P3
        if cubic and len(P3) == len(page):
            nodes = pts[0::3]
            kind = 'BEZIER'
        else:
            nodes = pts if len(P3) == n_nodes else pts[0::3]
            kind = 'POLY'
        scale = np.asarray(camera.mm_per_world(nodes), dtype=float) if camera is not None else None
        if scale is None or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            scale = np.full(len(nodes), 1.0 / PAGE_MM)
        hw = hw_mm / scale
    else:
        pts = np.column_stack([page * PAGE_MM, np.zeros(len(page))])
        nodes = pts[0::3] if cubic else pts
        kind = 'BEZIER' if cubic else 'POLY'
        hw = hw_mm * PAGE_MM
    handles = None
    if kind == 'BEZIER':
        k = len(nodes) - 1
        right = np.empty_like(nodes)
        left = np.empty_like(nodes)
        right[:k] = pts[1::3][:k]
        left[1:] = pts[2::3][:k]
        left[0] = 2 * nodes[0] - right[0] if k else nodes[0]
        right[k] = 2 * nodes[k] - left[k] if k else nodes[k]
        if stroke.closed and k and np.allclose(nodes[0], nodes[-1]):
            left[0] = left[-1]
        handles = (left, right)
    return kind, nodes, handles, hw


def _color_key(c):
    return tuple(round(float(x), 3) for x in (c if c is not None else (0.0, 0.0, 0.0)))


def _material(color, style, gp=False):
    import bpy
    key = _color_key(color)
    name = "TextArt {} {:.3f} {:.3f} {:.3f}".format("GP" if gp else "Line", *key)
    mat = bpy.data.materials.get(name)
    if mat is None:
        mat = bpy.data.materials.new(name)
        mat[TAG_STYLE] = "material"
        mat.diffuse_color = (*key, 1.0)
        if gp:
            bpy.data.materials.create_gpencil_data(mat)
            mat.grease_pencil.color = (*key, 1.0)
            mat.grease_pencil.show_fill = False
        else:
            try:
                if mat.node_tree is None and bpy.app.version < (5, 0, 0):
                    mat.use_nodes = True
                bsdf = mat.node_tree.nodes.get("Principled BSDF") if mat.node_tree else None
                if bsdf is not None:
                    bsdf.inputs["Base Color"].default_value = (*key, 1.0)
                    bsdf.inputs["Roughness"].default_value = 1.0
            except (AttributeError, KeyError, TypeError):
                pass
    return mat


def _tag(obj, source, style):
    import bpy
    obj[TAG_SOURCE] = source
    obj[TAG_STYLE] = style
    src = bpy.data.objects.get(source) if source else None
    if src is not None:
        obj[TAG_SOURCE_ID] = src


def _object_name(source, style):
    return f"TextArt {style.title()} {source}" if source else f"TextArt {style.title()}"


def write_curves(strokes, camera, source, style, collection, min_width=0.0, width_scale=1.0,
                 on_surface=True):
    """One curve object holding ``strokes``; returns it (None when there is nothing to draw)."""
    import bpy
    geoms = []
    for st in strokes:
        g = stroke_geometry(st, camera, min_width, on_surface)
        if len(g[1]) >= 2:
            geoms.append((st, g))
    if not geoms:
        return None
    hw_max = max(float(np.max(g[3])) for _, g in geoms) * width_scale
    name = _object_name(source, style)
    cu = bpy.data.curves.new(name, 'CURVE')
    cu.dimensions = '3D'
    cu.bevel_mode = 'ROUND'
    cu.bevel_depth = hw_max if hw_max > 0 else 0.0
    cu.bevel_resolution = 1
    cu.use_fill_caps = False
    cu.fill_mode = 'FULL'
    cu.resolution_u = 4
    colors = []
    for st, (kind, nodes, handles, hw) in geoms:
        key = _color_key(st.color)
        if key not in colors:
            colors.append(key)
        radius = (hw * width_scale / hw_max) if hw_max > 0 else np.ones(len(nodes))
        sp = cu.splines.new(kind)
        n = len(nodes)
        if kind == 'POLY':
            sp.points.add(n - 1)
            co = np.column_stack([nodes, np.ones(n)]).astype(np.float32).ravel()
            sp.points.foreach_set("co", co)
            sp.points.foreach_set("radius", radius.astype(np.float32))
        else:
            sp.bezier_points.add(n - 1)
            bp = sp.bezier_points
            bp.foreach_set("handle_left_type", np.full(n, 3, dtype=np.int32))  # FREE
            bp.foreach_set("handle_right_type", np.full(n, 3, dtype=np.int32))
            bp.foreach_set("co", nodes.astype(np.float32).ravel())
            bp.foreach_set("handle_left", handles[0].astype(np.float32).ravel())
            bp.foreach_set("handle_right", handles[1].astype(np.float32).ravel())
            bp.foreach_set("radius", radius.astype(np.float32))
        sp.use_cyclic_u = bool(st.closed)
        sp.material_index = colors.index(key)
    obj = bpy.data.objects.new(name, cu)
    for key in colors:
        cu.materials.append(_material(key, style))
    _tag(obj, source, style)
    collection.objects.link(obj)
    return obj


GP_MAX_SEGMENTS = 64          # per cubic when flattening for Grease Pencil
DEFAULT_TOLERANCE_MM = 0.02


def style_tolerance(style, options=None):
    """Page tolerance (mm) of a style run: its ``tolerance`` option, else the style's default
    (text: the cubic approximation tolerance; hatch: its output tolerance)."""
    if options and options.get("tolerance"):
        return float(options["tolerance"])
    from ..core.styles import STYLES
    st = STYLES.get(str(style).lower())
    if st is not None and "tolerance" in st.options.specs():
        return float(st.options.spec("tolerance").default)
    return DEFAULT_TOLERANCE_MM


def flatten_cubics(page, tol_mm, node_widths=None, points3d=None, max_segments=GP_MAX_SEGMENTS):
    """Polyline of a cubic Bézier chain ``page (3k+1, 2)`` (page mm) whose chords stay within
    ``tol_mm`` of the curve: cubic ``i`` gets ``n_i = ceil(sqrt(0.75 M_i / tol))`` chords, where
    ``M_i`` is the largest second difference of its control points (the chord error on a
    parameter step h is at most ``h^2/8 max|B''| <= 0.75 M h^2``). ``node_widths (k+1,)`` are
    interpolated linearly; ``points3d (3k+1, 3)`` (world control points) are sampled at the same
    parameters. Returns ``(P (m, 2), W (m,) | None, P3 (m, 3) | None)``."""
    page = np.asarray(page, dtype=float)
    k = (len(page) - 1) // 3
    C = np.stack([page[0:3 * k:3], page[1::3][:k], page[2::3][:k], page[3::3][:k]], 1)   # (k,4,2)
    M = np.maximum(np.linalg.norm(C[:, 0] - 2 * C[:, 1] + C[:, 2], axis=1),
                   np.linalg.norm(C[:, 1] - 2 * C[:, 2] + C[:, 3], axis=1))
    n = np.clip(np.ceil(np.sqrt(0.75 * M / max(float(tol_mm), 1e-9))), 1, max_segments).astype(int)
    seg = np.repeat(np.arange(k), n)
    first = np.concatenate([[0], np.cumsum(n)[:-1]])
    t = (np.arange(len(seg)) - first[seg]) / n[seg]
    s_ = 1.0 - t
    B = np.stack([s_ ** 3, 3 * t * s_ ** 2, 3 * t ** 2 * s_, t ** 3], 1)                 # (m,4)
    P = np.vstack([np.einsum("mj,mjd->md", B, C[seg]), page[3 * k]])
    W = None
    if node_widths is not None:
        nw = np.asarray(node_widths, dtype=float).reshape(-1)
        if len(nw) == k + 1:
            W = np.append(nw[seg] * s_ + nw[seg + 1] * t, nw[-1])
    P3 = None
    if points3d is not None and len(points3d) == len(page):
        Q = np.asarray(points3d, dtype=float)
        C3 = np.stack([Q[0:3 * k:3], Q[1::3][:k], Q[2::3][:k], Q[3::3][:k]], 1)
        P3 = np.vstack([np.einsum("mj,mjd->md", B, C3[seg]), Q[3 * k]])
    return P, W, P3


def _gp_material(stroke_key, fill_key, stroke_holdout=False, fill_holdout=False):
    """Grease Pencil material (created once per combination, then reused): stroke colour
    (``None``: no stroke), fill colour (``None``: no fill); a holdout cuts the paper colour out
    of what lies below (holes of glyphs, eroding paper strokes) instead of painting it."""
    import bpy

    def part(key, hold):
        if key is None:
            return "-"
        return "holdout" if hold else "{:.3f} {:.3f} {:.3f}".format(*key)
    name = f"TextArt GP stroke {part(stroke_key, stroke_holdout)} fill {part(fill_key, fill_holdout)}"
    mat = bpy.data.materials.get(name)
    if mat is not None and mat.grease_pencil is not None:
        return mat
    mat = bpy.data.materials.new(name)
    mat[TAG_STYLE] = "material"
    bpy.data.materials.create_gpencil_data(mat)
    g = mat.grease_pencil
    g.show_stroke = stroke_key is not None
    if stroke_key is not None:
        g.color = (*stroke_key, 1.0)
        g.use_stroke_holdout = bool(stroke_holdout)
    g.show_fill = fill_key is not None
    if fill_key is not None:
        g.fill_color = (*fill_key, 1.0)
        g.use_fill_holdout = bool(fill_holdout)
    mat.diffuse_color = (*(fill_key or stroke_key or (0.0, 0.0, 0.0)), 1.0)
    return mat


def write_grease_pencil(strokes, camera, source, style, collection, frame=1, min_width=0.0,
                        width_scale=1.0, on_surface=True, opacity=1.0, tolerance=None,
                        paper=(1.0, 1.0, 1.0)):
    """One Grease Pencil v3 object holding ``strokes`` (Blender 4.3+); returns it or None.

    Cubic chains are flattened within ``tolerance`` page mm (default: :func:`style_tolerance`).
    Per point: ``radius`` (half-width in world units), ``vertex_color``, ``opacity``; per
    stroke: ``material_index``, ``cyclic`` and, for filled strokes, ``fill_color`` /
    ``fill_opacity``. Materials: one per (stroke colour, fill colour) combination with
    ``show_fill`` for filled strokes; the ``paper`` colour is drawn as a holdout (a glyph's
    counter shows what is behind it). Holdout fills come after the other strokes."""
    import bpy
    gps = _gp_collection()
    if gps is None:
        raise OutputError("Grease Pencil output needs Blender 4.3 or newer; use Curves instead")
    tol = float(tolerance) if tolerance else style_tolerance(style)
    paper_key = _color_key(paper) if paper is not None else None
    got = _gp_polylines(strokes, camera, min_width, on_surface, tol)
    if got is None:
        return None
    strokes, pos, rad, sizes = got
    rad = rad * width_scale
    # one material per (stroke colour, fill colour, holdouts); keys per stroke, not per point
    skeys = [_color_key(st.color) for st in strokes]
    mkeys = []
    for st, sk in zip(strokes, skeys):
        skey = sk if st.max_width > 0 else None
        fkey = _color_key(st.fill) if st.fill is not None else None
        if skey is None and fkey is None:
            skey = sk
        mkeys.append((skey, fkey, skey is not None and skey == paper_key,
                      fkey is not None and fkey == paper_key))
    hole = np.array([k[3] for k in mkeys], dtype=bool)
    if hole.any() and not hole[np.argmax(hole):].all():     # holes after what they cut (stable)
        order = np.argsort(hole, kind="stable")
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        idx = _ranges(starts[order], sizes[order])
        pos, rad, sizes = pos[idx], rad[idx], sizes[order]
        ol = order.tolist()
        strokes, skeys, mkeys = [strokes[i] for i in ol], [skeys[i] for i in ol], [mkeys[i] for i in ol]
    mats = list(dict.fromkeys(mkeys))
    mindex = {k: i for i, k in enumerate(mats)}
    mat_idx = np.fromiter((mindex[k] for k in mkeys), np.int32, len(mkeys))
    scol = np.array(skeys, dtype=np.float32).reshape(-1, 3)
    vcol = np.repeat(np.column_stack([scol, np.ones(len(scol), np.float32)]), sizes, axis=0)
    fcol = np.zeros((len(strokes), 4), dtype=np.float32)
    has_fill = np.array([k[1] is not None for k in mkeys], dtype=bool)
    if has_fill.any():
        fcol[has_fill, :3] = [mkeys[i][1] for i in np.flatnonzero(has_fill).tolist()]
        fcol[has_fill, 3] = 1.0
    fopa = has_fill.astype(np.float32)
    name = _object_name(source, style)
    gp = gps.new(name)
    layer = gp.layers.new("Lines")
    drawing = layer.frames.new(int(frame)).drawing
    drawing.add_strokes([int(x) for x in sizes])
    pos = pos.astype(np.float32)
    rad = rad.astype(np.float32)
    attrs = drawing.attributes

    def attr(name_, type_, domain):
        a = attrs.get(name_)
        return a if a is not None else attrs.new(name_, type_, domain)
    attr("position", 'FLOAT_VECTOR', 'POINT').data.foreach_set("vector", pos.ravel())
    attr("radius", 'FLOAT', 'POINT').data.foreach_set("value", rad)
    attr("opacity", 'FLOAT', 'POINT').data.foreach_set("value", np.full(len(pos), opacity, np.float32))
    attr("vertex_color", 'FLOAT_COLOR', 'POINT').data.foreach_set("color", vcol.ravel())
    attr("material_index", 'INT', 'CURVE').data.foreach_set("value", mat_idx)
    if fopa.any():
        attr("fill_color", 'FLOAT_COLOR', 'CURVE').data.foreach_set("color", fcol.ravel())
        attr("fill_opacity", 'FLOAT', 'CURVE').data.foreach_set("value", fopa)
    cyc = np.array([bool(st.closed) for st in strokes])
    if cyc.any():
        attr("cyclic", 'BOOLEAN', 'CURVE').data.foreach_set("value", cyc)
    drawing.tag_positions_changed()
    for mkey in mats:
        gp.materials.append(_gp_material(*mkey))
    obj = bpy.data.objects.new(name, gp)
    _tag(obj, source, style)
    collection.objects.link(obj)
    return obj


def _gp_polylines(strokes, camera, min_width, on_surface, tol):
    """Grease Pencil strokes as polylines: ``(strokes, positions (N, 3), half_widths (N,),
    sizes (S,))`` in world units, or None when nothing is left. Batched
    (:func:`_batch_polylines`) when every stroke is on the surface, else per stroke; closed
    strokes drop their doubled end point (GP draws them cyclic); strokes of < 2 points are
    left out."""
    strokes = [st for st in strokes if len(st.page) >= 2]
    got = _batch_polylines(strokes, camera, min_width, tol) if on_surface else None
    if got is None:
        polys = _polylines(strokes, camera, min_width, on_surface, tol)
        strokes = [p[0] for p in polys]
        if not polys:
            return None
        got = (np.concatenate([p[1] for p in polys]), np.concatenate([p[2] for p in polys]),
               np.array([len(p[1]) for p in polys], int))
    pos, hw, sizes = got
    if not len(sizes):
        return None
    sizes = np.asarray(sizes, dtype=np.int64)
    ends = np.cumsum(sizes) - 1
    first = ends - sizes + 1
    closed = np.array([bool(st.closed) for st in strokes], dtype=bool)
    dup = closed & (sizes > 2)
    dup[dup] = np.all(np.isclose(pos[first[dup]], pos[ends[dup]], rtol=1e-5, atol=1e-8), axis=1)
    keep = np.ones(len(pos), dtype=bool)
    keep[ends[dup]] = False
    sizes = sizes - dup
    pos, hw = pos[keep], hw[keep]
    ok = sizes >= 2
    if not ok.all():
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        idx = _ranges(starts[ok], sizes[ok])
        pos, hw, sizes = pos[idx], hw[idx], sizes[ok]
        strokes = [st for st, k in zip(strokes, ok.tolist()) if k]
    if not len(sizes):
        return None
    return strokes, pos, hw, sizes


def _ranges(starts, counts):
    """Concatenated ``arange(s, s + c)`` for every (s, c): (sum(counts),)."""
    counts = np.asarray(counts, dtype=np.int64)
    off = np.repeat(np.asarray(starts, dtype=np.int64) - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    return np.arange(int(counts.sum()), dtype=np.int64) + off


def _polylines(strokes, camera, min_width, on_surface, tol):
    """``[(stroke, nodes (m, 3), half_widths (m,))]``: every stroke as a polyline in world
    units, cubic chains flattened within ``tol`` page mm (:func:`flatten_cubics`)."""
    out = []
    for st in strokes:
        kind, nodes, _handles, hw = stroke_geometry(st, camera, min_width, on_surface)
        if kind == 'BEZIER':
            P3 = st.points3d if on_surface else None
            P, W, Q = flatten_cubics(st.page, tol, st.node_widths(), P3)
            fake = type(st)(P, kind="polyline", widths=W, color=st.color, closed=st.closed)
            fake.points3d = Q
            _kind, nodes, _h, hw = stroke_geometry(fake, camera, min_width, on_surface)
        if len(nodes) >= 2:
            out.append((st, nodes, hw))
    return out


def _batch_polylines(strokes, camera, min_width, tol):
    """:func:`_polylines` for many strokes in a few array operations (no per-stroke numpy):
    strokes on the surface (``points3d`` of one point per page point) only. Cubic chains are
    flattened like :func:`flatten_cubics` (same chord counts, parameters and width
    interpolation). Returns ``(positions (N, 3), half_widths (N,), sizes (S,))`` in world
    units, or None when some stroke does not qualify (then use :func:`_polylines`)."""
    if not strokes:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0, int)
    S = len(strokes)
    pages = [st.page for st in strokes]
    p3s = [st.points3d for st in strokes]
    if any(q is None for q in p3s):
        return None
    L = np.fromiter(map(len, pages), np.int64, S)
    if np.any(np.fromiter(map(len, p3s), np.int64, S) != L):
        return None
    Q = np.concatenate(p3s).astype(float, copy=False)
    if not np.all(np.isfinite(Q)):
        return None
    cubic = np.fromiter((st.kind == "cubic" for st in strokes), bool, S) & (L >= 4)
    NN = np.where(cubic, (L - 1) // 3 + 1, L)
    # node widths: one width per stroke repeated (no per-vertex widths: text), else the stroke's
    W = np.repeat(np.fromiter((st.width for st in strokes), float, S), NN)
    woff = np.concatenate([[0], np.cumsum(NN)[:-1]])
    for i in (i for i, st in enumerate(strokes) if st.widths is not None):
        st = strokes[i]
        w = np.asarray(st.node_widths(), dtype=float).reshape(-1)
        W[woff[i]:woff[i] + NN[i]] = w if len(w) == NN[i] else st.max_width
    W = np.maximum(W, min_width)
    off = np.concatenate([[0], np.cumsum(L)[:-1]])
    # per output piece: a cubic segment (n chords) or a polyline point (1 "chord" of t = 0)
    k = np.where(cubic, (L - 1) // 3, L - 1)                    # pieces before the end point
    piece_stroke = np.repeat(np.arange(len(pages)), k)
    j = np.arange(k.sum()) - np.repeat(np.concatenate([[0], np.cumsum(k)[:-1]]), k)
    pc = cubic[piece_stroke]
    start = off[piece_stroke] + np.where(pc, 3 * j, j)
    page_all = np.concatenate(pages)
    idx4 = np.minimum(start[:, None] + np.arange(4), len(page_all) - 1)
    C = page_all[idx4]                                          # (K, 4, 2)
    M = np.maximum(np.linalg.norm(C[:, 0] - 2 * C[:, 1] + C[:, 2], axis=1),
                   np.linalg.norm(C[:, 1] - 2 * C[:, 2] + C[:, 3], axis=1))
    n = np.clip(np.ceil(np.sqrt(0.75 * M / max(float(tol), 1e-9))), 1, GP_MAX_SEGMENTS).astype(int)
    n[~pc] = 1
    seg = np.repeat(np.arange(len(n)), n)
    first = np.concatenate([[0], np.cumsum(n)[:-1]])
    t = (np.arange(len(seg)) - first[seg]) / n[seg]
    s_ = 1.0 - t
    B = np.stack([s_ ** 3, 3 * t * s_ ** 2, 3 * t ** 2 * s_, t ** 3], 1)
    B[~pc[seg]] = (1.0, 0.0, 0.0, 0.0)                          # polyline points: the point itself
    Q4 = Q[idx4[seg]]                                           # (m, 4, 3)
    pos_s = np.einsum("mj,mjd->md", B, Q4)
    wa = W[woff[piece_stroke] + j][seg]
    wb = W[np.minimum(woff[piece_stroke] + j + 1, len(W) - 1)][seg]
    w_s = wa * s_ + wb * t
    # every stroke ends with its last point / node
    stroke_of = piece_stroke[seg]
    counts = np.bincount(stroke_of, minlength=len(pages)) + 1
    out_idx = np.arange(len(seg)) + stroke_of                   # one end point per earlier stroke
    total = int(counts.sum())
    pos = np.empty((total, 3))
    w = np.empty(total)
    pos[out_idx] = pos_s
    w[out_idx] = w_s
    ends = np.cumsum(counts) - 1
    pos[ends] = Q[off + L - 1]
    w[ends] = W[woff + NN - 1]
    scale = np.asarray(camera.mm_per_world(pos), dtype=float) if camera is not None else None
    if scale is None:
        scale = np.full(total, 1.0 / PAGE_MM)
    scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0 / PAGE_MM)
    return pos, 0.5 * w / scale, counts


def write_hair_curves(strokes, camera, source, style, collection, min_width=0.0, width_scale=1.0,
                      on_surface=True, tolerance=None):
    """One native Curves object (Blender's hair-curves type) holding ``strokes``; returns it or
    None. Every stroke is a POLY curve (cubic chains flattened within ``tolerance`` page mm);
    per point ``radius`` = half-width in world units (Cycles and EEVEE render curves with it);
    per curve ``material_index`` (one material per colour) and ``cyclic``. Written with
    ``foreach_set`` on the attributes: no per-point Python, no bevel to evaluate."""
    import bpy
    tol = float(tolerance) if tolerance else style_tolerance(style)
    strokes = [st for st in strokes if len(st.page) >= 2]
    got = _batch_polylines(strokes, camera, min_width, tol) if on_surface else None
    if got is None:
        polys = _polylines(strokes, camera, min_width, on_surface, tol)
        strokes = [p[0] for p in polys]
        got = (np.concatenate([p[1] for p in polys]) if polys else np.zeros((0, 3)),
               np.concatenate([p[2] for p in polys]) if polys else np.zeros(0),
               np.array([len(p[1]) for p in polys], int))
    pos, hw, sizes = got
    if not len(sizes):
        return None
    name = _object_name(source, style)
    cv = bpy.data.hair_curves.new(name)
    cv.add_curves([int(x) for x in sizes])
    pos = pos.astype(np.float32)
    rad = (hw * width_scale).astype(np.float32)
    colors, mat_idx = [], np.empty(len(strokes), np.int32)
    for i, st in enumerate(strokes):
        key = _color_key(st.color)
        if key not in colors:
            colors.append(key)
        mat_idx[i] = colors.index(key)
    attrs = cv.attributes

    def attr(name_, type_, domain):
        a = attrs.get(name_)
        return a if a is not None else attrs.new(name_, type_, domain)
    attr("position", 'FLOAT_VECTOR', 'POINT').data.foreach_set("vector", pos.ravel())
    attr("radius", 'FLOAT', 'POINT').data.foreach_set("value", rad)
    if hasattr(cv, "set_types"):            # 4.3+; writing 'curve_type' directly corrupts memory
        cv.set_types(type='POLY')           # (4.2: Catmull-Rom through the same points)
    if len(colors) > 1:
        attr("material_index", 'INT', 'CURVE').data.foreach_set("value", mat_idx)
    cyc = np.array([bool(st.closed) for st in strokes])
    if cyc.any():
        attr("cyclic", 'BOOLEAN', 'CURVE').data.foreach_set("value", cyc)
    for key in colors:
        cv.materials.append(_material(key, style))
    cv.update_tag()
    obj = bpy.data.objects.new(name, cv)
    _tag(obj, source, style)
    collection.objects.link(obj)
    return obj


def unproject(camera, page_xy, depth):
    """World points ``(N, 3)`` seen at page points ``(N, 2)`` mm with view depth ``(N,)``
    (inverts the core camera's page and depth rows)."""
    q = np.asarray(page_xy, dtype=float).reshape(-1, 2)
    d = np.asarray(depth, dtype=float).reshape(-1)
    PM = camera.page_matrix
    D = camera.depth_row
    A = np.empty((len(q), 3, 3))
    b = np.empty((len(q), 3))
    A[:, 0] = PM[0, :3] - q[:, :1] * PM[2, :3]
    A[:, 1] = PM[1, :3] - q[:, 1:] * PM[2, :3]
    A[:, 2] = D[:3]
    b[:, 0] = q[:, 0] * PM[2, 3] - PM[0, 3]
    b[:, 1] = q[:, 1] * PM[2, 3] - PM[1, 3]
    b[:, 2] = d - D[3]
    out = np.full((len(q), 3), np.nan)
    ok = np.isfinite(d) & np.all(np.isfinite(q), axis=1)
    if ok.any():
        out[ok] = np.linalg.solve(A[ok], b[ok][..., None])[..., 0]
    return out


def lift_strokes(strokes, camera, depth_map):
    """Give strokes without ``points3d`` 3D points on the visible surface: each page point is
    unprojected at the depth map's depth there (nearest covered pixel around the point).
    Points over background keep NaN and fall back to the page plane."""
    todo = [st for st in strokes if st.points3d is None]
    if not todo or depth_map is None:
        return 0
    allp = np.concatenate([np.asarray(st.page, float) for st in todo])
    z = depth_map.lookup(allp)
    bad = ~np.isfinite(z)
    if bad.any():          # glyph outlines overhang the silhouette: take the nearest covered pixel
        H, W = depth_map.depth.shape
        cr = depth_map.page_to_pixel(allp[bad])
        j = np.clip(np.rint(cr[:, 0]).astype(int), 0, W - 1)
        i = np.clip(np.rint(cr[:, 1]).astype(int), 0, H - 1)
        best = np.full(len(j), np.inf)
        for r in (1, 2, 3):
            for di in range(-r, r + 1):
                for dj in range(-r, r + 1):
                    zz = depth_map.depth[np.clip(i + di, 0, H - 1), np.clip(j + dj, 0, W - 1)]
                    best = np.where(np.isfinite(best), best, zz)
        z[bad] = best
    P = unproject(camera, allp, z)
    o = 0
    n_ok = 0
    for st in todo:
        n = len(st.page)
        Q = P[o:o + n]
        o += n
        if np.all(np.isfinite(Q)):
            st.points3d = Q
            n_ok += 1
    return n_ok


def assign_sources(strokes, known, kd_index):
    """Set ``stroke.meta['object']`` for strokes whose source is not a known surface name:
    the Blender object nearest (KD-tree of the objects' mesh vertices) to the stroke's middle
    3D point. ``kd_index``: ``(KDTree, [object names])``."""
    if kd_index is None:
        return
    tree, names = kd_index
    for st in strokes:
        if st.source in known or st.points3d is None:
            continue
        P = np.asarray(st.points3d, float)
        _co, idx, _d = tree.find(P[len(P) // 2])
        if idx is not None:
            st.meta["object"] = names[idx]


def object_kdtree(context, objects):
    """``(KDTree over the evaluated mesh vertices of objects, object name per vertex)``."""
    from mathutils.kdtree import KDTree
    depsgraph = context.evaluated_depsgraph_get()
    pts, owner = [], []
    for obj in objects:
        ev = obj.evaluated_get(depsgraph)
        me = ev.to_mesh()
        n = len(me.vertices)
        if n:
            co = np.empty(n * 3)
            me.vertices.foreach_get("co", co)
            M = np.array(ev.matrix_world, dtype=float)
            pts.append(co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3])
            owner += [obj.name] * n
        ev.to_mesh_clear()
    if not pts:
        return None
    P = np.concatenate(pts)
    tree = KDTree(len(P))
    for i, p in enumerate(P):
        tree.insert(p, i)
    tree.balance()
    return tree, owner


def _group_strokes(drawing, source_of):
    groups = {}
    for st in drawing.strokes:
        if st.source in source_of:
            src = source_of[st.source]
        elif st.source in source_of.values():
            src = st.source
        else:
            src = st.meta.get("object", "")
        groups.setdefault(src, []).append(st)
    return groups


def _previous_results(src, style, frame):
    """The objects a new result of ``src`` / ``style`` (/ ``frame``) replaces."""
    import bpy
    key = bpy.data.objects.get(src) if src else None
    olds = tagged_objects(key if key is not None else src, style)
    if frame is not None:
        olds = [o for o in olds if o.get(TAG_FRAME) == int(frame)]
    return olds


def write_results(context, drawing, camera, style, source_of, settings=None, output='CURVES',
                  min_width=0.0, width_scale=1.0, on_surface=True, frame=None, tolerance=None):
    """Group ``drawing``'s strokes by source object and write one object per source.

    ``source_of``: dict surface name -> Blender source object name (strokes whose ``source``
    is unknown go to an object with source ""). ``output``: 'CURVES' (bevelled curve objects),
    'HAIR' (a native Curves object with per-point radius), 'GREASE_PENCIL', or 'AUTO' (HAIR
    above :data:`AUTO_HAIR_POINTS` points, else CURVES).

    All or nothing: every new object is built first; only when all succeeded are the previous
    results of the same sources and style (matched by their source's ID pointer, so renamed
    sources are found) deleted and the new ones given their names. A failure deletes what was
    built and re-raises, leaving the previous results and the user's objects as they were.
    ``frame`` (int, for animations): only results of the same frame are replaced; the new
    objects are tagged ``obj["textart_frame"]``, named with the frame number and keyed to be
    visible (viewport and render) on that frame only. Returns the list of new objects."""
    import bpy
    scene = context.scene
    groups = _group_strokes(drawing, source_of)
    kind = resolve_output(output, groups.values())
    check_output(kind)                      # unsupported output: nothing touched
    had_coll = bpy.data.collections.get(COLLECTION) is not None
    coll = ensure_collection(scene)
    sources = sorted(set(source_of.values()) | set(groups))
    gp_frame = scene.frame_current if frame is None else int(frame)
    built = []
    try:
        for src in sources:
            strokes = groups.get(src)
            if not strokes:
                continue
            obj = _build(kind, strokes, camera, src, style, coll, gp_frame, min_width,
                         width_scale, on_surface, tolerance, drawing)
            if obj is not None:
                built.append((src, obj))
        olds = {src: _previous_results(src, style, frame) for src in sources}
    except BaseException:
        for _src, obj in built:
            _remove_object(obj)
        _remove_unused_materials()
        if not had_coll:
            remove_empty_collection()
        raise
    new_ids = {id(o) for _s, o in built}
    for src in sources:                     # swap: the previous results go, the new take their names
        for old in olds[src]:
            if id(old) not in new_ids:
                _remove_object(old)
    _remove_unused_materials()
    made = []
    for src, obj in built:
        obj.name = obj.data.name = _object_name(src, style)
        if frame is not None:
            _key_to_frame(obj, int(frame))
        made.append(obj)
    if not made and not had_coll:
        remove_empty_collection()
    return made


AUTO_HAIR_POINTS = 8000       # above this many curve points 'AUTO' writes a Curves object:
# Blender's bevel evaluation costs ~0.1 ms per point here (335k points: 17-49 s, 2 cores), so
# at 8k points it already takes about as long as drawing the sphere-and-torus scene itself


def resolve_output(output, stroke_groups=()):
    """The output kind 'AUTO' stands for: 'HAIR' when the strokes have more than
    :data:`AUTO_HAIR_POINTS` points (Blender's bevel evaluation dominates there), else 'CURVES'."""
    if output != 'AUTO':
        return output
    n = sum(len(st.page) for g in stroke_groups for st in g)
    return 'HAIR' if n > AUTO_HAIR_POINTS else 'CURVES'


def check_output(kind):
    """Raise :class:`OutputError` when this Blender cannot make ``kind`` objects."""
    import bpy
    if kind == 'GREASE_PENCIL' and _gp_collection() is None:
        raise OutputError("Grease Pencil output needs Blender 4.3 or newer; use Curves instead")
    if kind == 'HAIR' and not hasattr(bpy.data, "hair_curves"):
        raise OutputError("Curves (hair) output needs Blender 3.3 or newer; use Curves instead")
    if kind not in ('CURVES', 'HAIR', 'GREASE_PENCIL'):
        raise OutputError(f"unknown output type {kind!r}")


def _build(kind, strokes, camera, src, style, coll, gp_frame, min_width, width_scale, on_surface,
           tolerance, drawing):
    if kind == 'GREASE_PENCIL':
        return write_grease_pencil(strokes, camera, src, style, coll, frame=gp_frame,
                                   min_width=min_width, width_scale=width_scale,
                                   on_surface=on_surface, tolerance=tolerance,
                                   paper=drawing.background or (1.0, 1.0, 1.0))
    if kind == 'HAIR':
        return write_hair_curves(strokes, camera, src, style, coll, min_width=min_width,
                                 width_scale=width_scale, on_surface=on_surface,
                                 tolerance=tolerance)
    return write_curves(strokes, camera, src, style, coll, min_width=min_width,
                        width_scale=width_scale, on_surface=on_surface)


TAG_FRAME = "textart_frame"


def _key_to_frame(obj, frame):
    """Tag ``obj`` with ``frame`` and key it visible on that frame only (constant keys)."""
    obj[TAG_FRAME] = frame
    obj.name = f"{obj.name} {frame:04d}"
    for f, hidden in ((frame - 1, True), (frame, False), (frame + 1, True)):
        obj.hide_viewport = hidden
        obj.hide_render = hidden
        obj.keyframe_insert("hide_viewport", frame=f)
        obj.keyframe_insert("hide_render", frame=f)
    obj.hide_viewport = obj.hide_render = False
