"""Blender data -> TextArt core objects (surfaces, camera, lights, scene).

``surfaces_from_object(obj)`` rebuilds each NURBS spline of a SURFACE object as a core
:class:`~textart_addon.core.NurbsSurface` in world space that evaluates to exactly what Blender
draws. Blender exposes no knot vectors for surfaces: they are rebuilt from ``order``,
``use_endpoint``, ``use_bezier`` and ``use_cyclic`` as Blender's ``calcknots``
(``blenkernel/intern/curve.cc``) does; a cyclic direction wraps ``order - 1`` extra basis
functions onto the control points ``i mod n``.

The knot helpers are pure Python/numpy so they are testable without Blender; ``bpy`` is
imported only inside the functions that need it.
"""
from __future__ import annotations

import numpy as np

from ..core.errors import GeometryError, InputError, RenderError
from ..core.geometry.surface import NurbsSurface

__all__ = ["blender_knots", "blender_empty_reason", "blender_param_range", "spline_to_surface",
           "surfaces_from_object", "surfaces_from_objects", "camera_from_object", "light_from_object",
           "lights_from_objects", "normalised_energy", "default_light", "first_light", "open_blend",
           "check_drawable", "page_size_for", "scene_from_context", "scene_from_blend"]

A4_LONG_MM = 297.0


def _report(report, name, reason):
    if report is None:
        return
    if callable(report) and not isinstance(report, list):
        report(f"{name}: {reason}")
    else:
        report.append((name, reason))


# ---------------------------------------------------------------------------- knots (no bpy)
def blender_knots(pnts, order, endpoint=False, bezier=False, cyclic=False):
    """Blender's knot vector of one direction, as ``calcknots`` in ``curve.cc`` builds it.

    Returns ``(pnts + order + (order - 1 if cyclic else 0),)`` floats. The knots belong to the
    basis over ``pnts + order - 1`` wrapped points when cyclic, else over ``pnts`` points.
    """
    pnts, order = int(pnts), int(order)
    repeat_inner = order - 1 if bezier else 1
    if endpoint:
        head = order - (1 if cyclic else 0)
    else:
        head = min(2, repeat_inner) if bezier else 1
    tail = 2 * order - 1 if cyclic else (order if endpoint else 0)
    count = pnts + order + (order - 1 if cyclic else 0)
    knots = np.zeros(count)
    r = head
    current = 0.0
    offset = 1 if (endpoint and cyclic) else 0
    if offset:
        knots[0] = current
        current += 1.0
    for i in range(offset, count - tail):
        knots[i] = current
        r -= 1
        if r == 0:
            current += 1.0
            r = repeat_inner
    tail_index = count - tail
    for i in range(tail):
        knots[tail_index + i] = current + (knots[i] - knots[0])
    return knots


def blender_empty_reason(pnts, order, endpoint=False, bezier=False, cyclic=False, axis="u"):
    """Why Blender evaluates this direction to an empty surface, or None when it is valid."""
    if pnts < 2:
        return f"needs at least 2 points in {axis} (has {pnts})"
    if pnts < order:
        return f"order {order} in {axis} needs at least {order} points (has {pnts})"
    if bezier and cyclic and pnts % (order - 1) != 0:
        return (f"Bézier + cyclic in {axis} needs a point count divisible by order-1 = {order - 1} "
                f"(has {pnts})")
    if bezier and not cyclic and not endpoint and pnts <= order:
        return f"Bézier in {axis} without endpoint needs more than {order} points (has {pnts})"
    return None


def blender_param_range(pnts, order, endpoint=False, bezier=False, cyclic=False):
    """``(t0, t1)``: the parameter range Blender samples (``BKE_nurb_makeFaces``)."""
    k = blender_knots(pnts, order, endpoint, bezier, cyclic)
    t0 = k[order - 1]
    t1 = k[pnts + order - 1] if cyclic else k[pnts]
    return float(t0), float(t1)


def blender_sample_params(pnts, order, resolution, endpoint=False, bezier=False, cyclic=False):
    """The ``pnts * resolution`` parameters at which Blender samples one direction."""
    t0, t1 = blender_param_range(pnts, order, endpoint, bezier, cyclic)
    tot = pnts * resolution
    step = (t1 - t0) / (tot if cyclic else tot - 1)
    return t0 + step * np.arange(tot)


def _wrap_index(n, order, cyclic):
    return np.arange(n + order - 1) % n if cyclic else np.arange(n)


def _trim_dead_tail(xyz, w, knots, order, axis):
    """Drop trailing basis functions with empty support (a last knot repeated more than
    ``order`` times, as Blender's endpoint + Bézier knots have): Blender's basis is zero there,
    so those control points never contribute."""
    extra = 0
    last = knots[-1]
    mult = int(np.sum(knots == last))
    if mult > order:
        extra = mult - order
    if extra:
        knots = knots[:-extra]
        keep = xyz.shape[axis] - extra
        xyz = np.take(xyz, np.arange(keep), axis=axis)
        w = np.take(w, np.arange(keep), axis=axis)
    return xyz, w, knots


def spline_arrays_to_surface(co, pnts_u, pnts_v, order_u, order_v, flags_u, flags_v, matrix=None,
                             name=None):
    """Core surface from raw spline data (testable without Blender).

    ``co``: ``(pnts_u * pnts_v, 4)`` Blender point coordinates ``(x, y, z, w)`` (xyz not
    premultiplied), index ``k = v * pnts_u + u``. ``flags_*``: dicts with ``endpoint``,
    ``bezier``, ``cyclic``. ``matrix``: optional 4x4 object-to-world matrix.
    Raises :class:`InputError` for splines Blender evaluates to nothing.
    """
    for pnts, order, fl, ax in ((pnts_u, order_u, flags_u, "u"), (pnts_v, order_v, flags_v, "v")):
        why = blender_empty_reason(pnts, order, axis=ax, **fl)
        if why:
            raise InputError(f"Blender draws nothing for this spline: {why}")
    co = np.asarray(co, dtype=float).reshape(pnts_v, pnts_u, 4).transpose(1, 0, 2)   # [u, v]
    xyz = co[..., :3]
    w = co[..., 3]
    if matrix is not None:
        M = np.asarray(matrix, dtype=float)
        xyz = xyz @ M[:3, :3].T + M[:3, 3]
    iu = _wrap_index(pnts_u, order_u, flags_u["cyclic"])
    iv = _wrap_index(pnts_v, order_v, flags_v["cyclic"])
    xyz = xyz[np.ix_(iu, iv)]
    w = w[np.ix_(iu, iv)]
    ku = blender_knots(pnts_u, order_u, **flags_u)
    kv = blender_knots(pnts_v, order_v, **flags_v)
    xyz, w, ku = _trim_dead_tail(xyz, w, ku, order_u, axis=0)
    xyz, w, kv = _trim_dead_tail(xyz, w, kv, order_v, axis=1)
    if np.any(w <= 0):
        raise InputError("Blender spline has a non-positive weight")
    weights = None if np.all(w == 1.0) else w
    return NurbsSurface(xyz, ku, kv, order_u - 1, order_v - 1, weights=weights, name=name)


def blender_flags_for(knots, degree, n):
    """``dict(endpoint, bezier)`` whose Blender knots equal ``knots`` (up to an affine map), or
    None when Blender cannot represent them (only clamped uniform / Bézier knots are)."""
    k = np.asarray(knots, dtype=float)
    order = degree + 1
    span = k[n] - k[degree]
    if span <= 0:
        return None
    for endpoint, bezier in ((True, False), (True, True), (False, False), (False, True)):
        if blender_empty_reason(n, order, endpoint, bezier, False):
            continue
        b = blender_knots(n, order, endpoint, bezier, False)
        bs = b[n] - b[degree]
        if bs <= 0 or len(b) != len(k):
            continue
        if np.allclose((k - k[degree]) / span, (b - b[degree]) / bs, atol=1e-9):
            return dict(endpoint=endpoint, bezier=bezier)
    return None


def object_from_surface(surface, name, collection=None):
    """A Blender SURFACE object (identity transform) drawing the core ``surface``.

    Only 4x4 nets of Bézier / clamped-uniform knots are supported (Blender's Python API cannot
    size a surface net, so a 4x4 primitive is reshaped). Raises :class:`InputError` otherwise."""
    import bpy
    S = surface
    nu, nv = S.points.shape[:2]
    fu = blender_flags_for(S.knots_u, S.degree_u, nu)
    fv = blender_flags_for(S.knots_v, S.degree_v, nv)
    if (nu, nv) != (4, 4) or fu is None or fv is None:
        raise InputError(f"surface {name!r} ({nu}x{nv}, degrees {S.degree_u}/{S.degree_v}) cannot be "
                         "made a Blender surface here: only 4x4 nets with clamped knots are supported")
    bpy.ops.surface.primitive_nurbs_surface_surface_add(location=(0, 0, 0), rotation=(0, 0, 0))
    obj = bpy.context.active_object
    obj.name = obj.data.name = name
    sp = obj.data.splines[0]
    sp.order_u, sp.order_v = S.degree_u + 1, S.degree_v + 1
    sp.use_endpoint_u, sp.use_bezier_u = fu["endpoint"], fu["bezier"]
    sp.use_endpoint_v, sp.use_bezier_v = fv["endpoint"], fv["bezier"]
    sp.use_cyclic_u = sp.use_cyclic_v = False
    co = np.concatenate([S.points, S.weights[..., None]], axis=2).transpose(1, 0, 2)   # [v, u]
    sp.points.foreach_set("co", co.astype(np.float32).ravel())
    if collection is not None:
        for c in list(obj.users_collection):
            c.objects.unlink(obj)
        collection.objects.link(obj)
    return obj


# ---------------------------------------------------------------------------- bpy side
def _flags(spline, axis):
    return dict(endpoint=bool(getattr(spline, f"use_endpoint_{axis}")),
                bezier=bool(getattr(spline, f"use_bezier_{axis}")),
                cyclic=bool(getattr(spline, f"use_cyclic_{axis}")))


def spline_to_surface(spline, matrix=None, name=None):
    """One Blender NURBS surface spline -> core :class:`NurbsSurface` (``matrix``: 4x4 or None)."""
    if spline.type != 'NURBS':
        raise InputError(f"spline type {spline.type} is not a NURBS surface")
    pu, pv = spline.point_count_u, spline.point_count_v
    co = np.empty(len(spline.points) * 4, dtype=np.float32)
    spline.points.foreach_get("co", co)
    return spline_arrays_to_surface(co.astype(float), pu, pv, spline.order_u, spline.order_v,
                                    _flags(spline, "u"), _flags(spline, "v"), matrix=matrix,
                                    name=name)


def _matrix(obj, depsgraph=None):
    src = obj.evaluated_get(depsgraph) if depsgraph is not None else obj
    return np.array(src.matrix_world, dtype=float)


def surfaces_from_object(obj, depsgraph=None, report=None, world=True):
    """World-space core surfaces of a Blender SURFACE object, one per valid NURBS spline.

    Splines Blender draws as nothing (too few points for the order, bad Bézier counts) are
    skipped and described in ``report`` (a list that receives ``(name, reason)`` pairs, or a
    callable receiving one string). A non-SURFACE object raises :class:`InputError`.
    """
    if obj is None or obj.type != 'SURFACE':
        raise InputError(f"object {getattr(obj, 'name', obj)!r} is not a NURBS surface "
                         f"(type {getattr(obj, 'type', None)})")
    M = _matrix(obj, depsgraph) if world else None
    out = []
    for i, spline in enumerate(obj.data.splines):
        label = obj.name if len(obj.data.splines) == 1 else f"{obj.name}[{i}]"
        try:
            out.append(spline_to_surface(spline, M, name=label))
        except (InputError, GeometryError) as err:     # unsupported or broken (NaN) splines
            _report(report, label, f"skipped: {err}")
    return out


def is_instancer(obj):
    """An object that instances a collection (Add > Collection Instance)."""
    return (obj.type == 'EMPTY' and obj.instance_type == 'COLLECTION'
            and obj.instance_collection is not None)


def instance_surfaces(obj, depsgraph=None, report=None, _matrix_above=None, _depth=0):
    """World-space surfaces of the SURFACE objects a collection instance shows (nested
    instances included): ``matrix_world`` of the instancer @ translation(-instance_offset) @
    the object's own ``matrix_world``. Names are ``"<instancer>/<object>[i]"``. Objects of the
    collection that do not render (``hide_render``) are left out, as Blender's render does."""
    M0 = _matrix(obj, depsgraph) if _matrix_above is None else _matrix_above
    coll = obj.instance_collection
    T = np.eye(4)
    T[:3, 3] = -np.asarray(coll.instance_offset, dtype=float)
    out = []
    for child in coll.all_objects:
        if child.hide_render or _depth > 8:
            continue
        M = M0 @ T @ np.array(child.matrix_world, dtype=float)
        if is_instancer(child):
            out += [(f"{obj.name}/{n}", s) for n, s in
                    instance_surfaces(child, depsgraph, report, M, _depth + 1)]
            continue
        if child.type != 'SURFACE':
            continue
        for i, spline in enumerate(child.data.splines):
            label = f"{obj.name}/{child.name}" + ("" if len(child.data.splines) == 1 else f"[{i}]")
            try:
                out.append((label, spline_to_surface(spline, M, name=label)))
            except (InputError, GeometryError) as err:
                _report(report, label, f"skipped: {err}")
    return out


def surfaces_from_objects(objects, depsgraph=None, report=None, mesh=None):
    """``(surfaces, names, sources)`` for every SURFACE object, collection instance (the source
    of an instanced surface is the instancer) and MESH object in ``objects`` (NURBS surfaces
    and mesh islands are drawn together); the others are reported, one line per kind. ``mesh``: a
    :class:`~textart_addon.core.options.MeshOptions` (UV map, projection; None: defaults)."""
    from .mesh import needs_mesh_path, surfaces_from_mesh_object    # issue 10: meshes (mesh.py)
    surfaces, names, sources = [], [], []
    others = {}
    # SURFACE objects without modifiers keep the exact NURBS path; MESH objects and modified
    # SURFACE objects go through their evaluated mesh; the styles draw both kinds in one drawing
    for obj in objects:
        if is_instancer(obj):
            got = instance_surfaces(obj, depsgraph, report)
            if not got:
                _report(report, obj.name, "skipped: the instanced collection has no NURBS surface")
            for label, srf in got:
                surfaces.append(srf)
                names.append(label)
                sources.append(obj.name)
            continue
        if needs_mesh_path(obj):                   # MESH objects, SURFACE objects with modifiers
            try:
                got = surfaces_from_mesh_object(obj, depsgraph, *_mesh_args(mesh))
            except (InputError, GeometryError) as err:
                _report(report, obj.name, f"skipped: {err}")
                continue
            surfaces += got
            names += [s.name for s in got]
            sources += [obj.name] * len(got)
            continue
        if obj.type != 'SURFACE':
            others.setdefault(obj.type, []).append(obj.name)
            continue
        got = surfaces_from_object(obj, depsgraph, report=report)
        if not got:
            _report(report, obj.name, "skipped: no drawable NURBS spline")
        for s in got:
            surfaces.append(s)
            names.append(s.name)
            sources.append(obj.name)
    for typ, objs in others.items():          # one line per object type, not one per object
        if len(objs) == 1:
            _report(report, objs[0], f"skipped: a {typ} object, not a NURBS surface")
        else:
            _report(report, _names_shown(objs), f"skipped: {len(objs)} {typ} objects, not NURBS surfaces")
    return surfaces, names, sources


def _mesh_args(mesh):
    """``(uv_map, projection, max_triangles)`` of MeshOptions ``mesh`` (None: defaults)."""
    if mesh is None:
        return None, None, None
    return mesh.uv_map, mesh.uv_projection, mesh.max_triangles


def _names_shown(names, n=3):
    return ", ".join(names[:n]) + (f" and {len(names) - n} more" if len(names) > n else "")


def render_size(scene):
    """``(W, H, pixel_aspect_x, pixel_aspect_y)`` of the scene's final render size."""
    r = scene.render
    pct = r.resolution_percentage / 100.0
    W = max(1, int(round(r.resolution_x * pct)))
    H = max(1, int(round(r.resolution_y * pct)))
    return W, H, float(r.pixel_aspect_x), float(r.pixel_aspect_y)


def page_size_for(scene, long_side_mm=A4_LONG_MM):
    """Page ``(w_mm, h_mm)`` with the render's displayed aspect and the given longer side."""
    W, H, ax, ay = render_size(scene)
    w, h = W * ax, H * ay
    s = long_side_mm / max(w, h)
    return (w * s, h * s)


def _fit_page(scene, page):
    """A page with the render's aspect (the camera image must not be stretched) whose longer side
    is the longer side of ``page`` (a size in mm or a name like 'A4')."""
    from ..core.scene.camera import page_size
    w, h = page_size(page)
    return page_size_for(scene, max(w, h))


def camera_matrix(cam_obj, depsgraph, scene):
    """Blender's world -> clip matrix (4x4 numpy) of ``cam_obj`` for the scene's render size."""
    W, H, ax, ay = render_size(scene)
    cam_eval = cam_obj.evaluated_get(depsgraph)
    P = cam_eval.calc_matrix_camera(depsgraph, x=W, y=H, scale_x=ax, scale_y=ay)
    V = cam_eval.matrix_world.inverted()
    return np.array(P @ V, dtype=float)


def camera_from_object(cam_obj, depsgraph, scene, page=None):
    """Core Camera from a Blender camera object (perspective/ortho, shift, sensor fit, aspect)."""
    from ..core.scene.camera import Camera
    if cam_obj is None or cam_obj.type != 'CAMERA':
        raise RenderError("the scene has no camera; add one or set scene.camera")
    if page is None:
        page = page_size_for(scene)
    view = np.array(cam_obj.evaluated_get(depsgraph).matrix_world.normalized().inverted(), dtype=float)
    return Camera.from_matrix(camera_matrix(cam_obj, depsgraph, scene), page=page, view_matrix=view)


def light_from_object(light_obj, depsgraph=None, ref_energy=None):
    """Core Light from a Blender light: SUN -> directional (toward the light = the object's +Z),
    POINT/SPOT/AREA -> point light at the object's location.

    Energy: Blender's sun strength (W/m², default 1) and point power (W, default 1000) are on
    different scales, and the core shaders multiply by ``Light.energy`` directly, so the energy
    is normalised: ``energy / ref_energy`` (``ref_energy`` None: the light's own, giving 1.0).
    Pass the first light's energy as ``ref_energy`` for the others (see :func:`lights_from_objects`).
    Point lights get no distance fall-off here (that is the 'distance' shader's job). The colour
    passes through."""
    from ..core.scene.lights import Light
    if light_obj is None or light_obj.type != 'LIGHT':
        raise InputError(f"object {getattr(light_obj, 'name', light_obj)!r} is not a light")
    M = _matrix(light_obj, depsgraph)
    data = light_obj.data
    color = tuple(float(c) for c in data.color)
    energy = normalised_energy(data, ref_energy)
    if data.type == 'SUN':
        d = M[:3, 2]
        n = np.linalg.norm(d)
        if n == 0:
            raise InputError(f"sun {light_obj.name!r} has a degenerate orientation")
        return Light(kind="directional", direction=d / n, color=color, energy=energy)
    return Light(kind="point", position=M[:3, 3].copy(), color=color, energy=energy)


def _raw_energy(data):
    return float(getattr(data, "energy", 1.0))


def normalised_energy(data, ref_energy=None):
    """A Blender light's energy relative to ``ref_energy`` (None: its own -> 1.0); a light of
    zero (or negative) reference energy counts as 1.0 so nothing divides by zero."""
    e = max(0.0, _raw_energy(data))
    ref = e if ref_energy is None else float(ref_energy)
    if not np.isfinite(ref) or ref <= 0:
        return 1.0 if ref_energy is None else e
    return e / ref


def lights_from_objects(light_objs, depsgraph=None):
    """Core lights of Blender lights, energies normalised so the first is 1.0 and the others
    relative to it (a 1000 W point light and a strength-1 sun each give 1.0 when first)."""
    light_objs = list(light_objs)
    if not light_objs:
        return []
    ref = max(0.0, _raw_energy(light_objs[0].data)) or 1.0
    return [light_from_object(o, depsgraph, ref_energy=ref) for o in light_objs]


def default_light(camera):
    """A directional light from the viewer's upper left (used when the scene has no light)."""
    from ..core.scene.lights import Light
    fwd = np.asarray(camera.forward, dtype=float)
    up = getattr(camera, "up", None)
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=float)
    up = up - np.dot(up, fwd) * fwd
    if np.linalg.norm(up) < 1e-9:
        up = np.array([0.0, 1.0, 0.0]) - fwd[1] * fwd
    up /= np.linalg.norm(up)
    right = np.cross(fwd, up)
    d = -fwd + 0.6 * up - 0.6 * right
    return Light(kind="directional", direction=d / np.linalg.norm(d))


def _render_collections(view_layer):
    """Names of the collections whose objects Blender renders in ``view_layer``: not excluded,
    not disabled for rendering (the camera icon), and all their parents likewise."""
    out = set()

    def walk(lc):
        if lc.exclude or lc.collection.hide_render:
            return
        out.add(lc.collection.name)
        for ch in lc.children:
            walk(ch)
    walk(view_layer.layer_collection)
    return out


def renders(obj, view_layer=None, _colls=None):
    """Does Blender's render include ``obj``? Not ``hide_render``, and linked into at least one
    collection that renders (see :func:`_render_collections`). Objects that do not render are
    neither drawn nor occluders (the Cycles depth pass does not see them either)."""
    if obj.hide_render:
        return False
    if view_layer is None:
        return True
    colls = _colls if _colls is not None else _render_collections(view_layer)
    return any(c.name in colls for c in obj.users_collection)


def drawable(obj, view_layer=None):
    """Visible in the viewport and rendered (see :func:`renders`): what TextArt draws."""
    return _visible(obj, view_layer) and renders(obj, view_layer)


def _visible(obj, view_layer=None):
    try:
        return obj.visible_get(view_layer=view_layer) if view_layer is not None else obj.visible_get()
    except (RuntimeError, TypeError):
        return not obj.hide_get() and not obj.hide_render


def scene_from_context(context=None, objects=None, light_obj=None, view=None, light=None,
                       ortho=False, page=None, report=None, mesh=None):
    """Core Scene of a Blender scene.

    objects: SURFACE objects to draw (default: every visible one). light_obj: a Blender light
    (default: the first visible light). ``view`` (direction toward the viewer) and ``light``
    (direction toward a directional light) override the scene camera / light. With no light at
    all a directional light from the viewer's upper left is used and ``scene.meta['warnings']``
    says so. Light energies are normalised (the light used has energy 1.0).
    ``mesh``: MeshOptions of the MESH objects (UV map, projection).
    Returns ``(scene, sources)`` where ``sources[i]`` is the Blender object of surface ``i``.
    """
    import bpy
    from ..core.scene.lights import Scene, Light
    from ..core.scene.camera import Camera
    context = context or bpy.context
    bscene = context.scene
    depsgraph = context.evaluated_depsgraph_get()
    view_layer = getattr(context, "view_layer", None)
    if objects is None:
        objects = [o for o in bscene.objects if (o.type in ('SURFACE', 'MESH') or is_instancer(o))
                   and drawable(o, view_layer)]
    skipped = []                         # broken splines (NaN points, Blender's empty cases)
    surfaces, names, sources = surfaces_from_objects(objects, depsgraph, report=skipped, mesh=mesh)
    for name, reason in skipped:
        _report(report, name, reason)
    if not surfaces:
        raise InputError("there is nothing to draw: no visible NURBS surface or UV-mapped mesh"
                         + (f" ({skipped[0][0]}: {skipped[0][1]})" if skipped else ""))
    if page is None:
        page = page_size_for(bscene)
    elif view is None:
        page = _fit_page(bscene, page)
    if view is not None:
        camera = Camera.from_view(surfaces, np.asarray(view, dtype=float), ortho=ortho, page=page)
    else:
        camera = camera_from_object(bscene.camera, depsgraph, bscene, page=page)
    said = {name.split("[")[0] for name, reason in skipped if "no drawable" not in reason}
    warnings = [f"{name}: {reason}" for name, reason in skipped      # other object types are not news
                if not reason.startswith("skipped: a ") and not ("no drawable" in reason and name in said)]
    if light is not None:
        d = np.asarray(light, dtype=float)
        lights = [Light(kind="directional", direction=d / np.linalg.norm(d))]
    else:
        if light_obj is None:
            light_obj = first_light(bscene, view_layer)
        if light_obj is not None:
            lights = lights_from_objects([light_obj], depsgraph)
        else:
            lights = [default_light(camera)]
            warnings.append("the scene has no light; using a light from the viewer's upper left")
    meta = {"warnings": warnings, "light_object": getattr(light_obj, "name", None),
            "camera_object": None if view is not None else bscene.camera.name}
    return Scene(surfaces, camera, lights, names=names, meta=meta), sources


def first_light(bscene, view_layer=None):
    """The scene's first visible light object (sun or point, in ``scene.objects`` order;
    spot and area lights count as point lights), or None."""
    return next((o for o in bscene.objects if o.type == 'LIGHT' and drawable(o, view_layer)), None)


def open_blend(path):
    """Open a .blend file (replacing Blender's current file); clear :class:`InputError` when the
    file is missing or not a .blend."""
    import os
    import bpy
    if not os.path.isfile(path):
        raise InputError(f"blend file {path} does not exist")
    try:
        with open(path, "rb") as f:
            head = f.read(12)
    except OSError as e:
        raise InputError(f"cannot read blend file {path}: {e.strerror or e}") from None
    if not (head.startswith(b"BLENDER") or head[:2] == b"\x1f\x8b" or head[:4] == b"\x28\xb5\x2f\xfd"):
        raise InputError(f"{path} is not a .blend file")
    try:
        # absolute: bpy 4.2 resolves a relative path against its own folder, not the cwd
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(str(path)), load_ui=False)
    except RuntimeError as e:
        msg = " ".join(str(e).split()) or "unknown error"
        raise InputError(f"cannot open blend file {path}: {msg}") from None


def check_drawable(bscene, view=None, view_layer=None):
    """Raise a clear error when the CLI cannot draw this scene: no visible SURFACE object
    (the message lists the object types found) or no camera and no ``view``."""
    objs = [o for o in bscene.objects if drawable(o, view_layer)]
    if not any(o.type in ('SURFACE', 'MESH') or is_instancer(o) for o in objs):
        from collections import Counter
        c = Counter(o.type for o in objs)
        found = ", ".join(f"{n} {t}" for t, n in sorted(c.items())) or "no visible objects"
        raise InputError(f"the scene has no visible NURBS surface (SURFACE) or mesh (MESH) object; found: {found}")
    if view is None and (bscene.camera is None or bscene.camera.type != 'CAMERA'):
        raise RenderError("the scene has no camera; pass --view X Y Z")


def scene_from_blend(path_or_none=None, view=None, light=None, ortho=False, page=None, report=None,
                     frame=None):
    """Core Scene for the batch CLI: open ``path_or_none`` (None: the already open file), draw
    every visible SURFACE object, seen by the scene camera (or ``view``) and lit by the first
    light (or ``light``, a direction toward the light). ``frame`` evaluates the scene at that
    frame (``scene.frame_set``: animated objects, cameras and lights move)."""
    import bpy
    if path_or_none:
        open_blend(path_or_none)
    bscene = bpy.context.scene
    if frame is not None:
        bscene.frame_set(int(frame))
    check_drawable(bscene, view, getattr(bpy.context, "view_layer", None))
    scene, _ = scene_from_context(bpy.context, view=view, light=light, ortho=ortho, page=page,
                                  report=report)
    return scene
