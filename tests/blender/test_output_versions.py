"""Output on every bpy of the matrix (4.2, 4.5, 5.0): Grease Pencil v3 (4.3+) or a clean error
before anything is deleted (4.2), all-or-nothing replacement, rename-safe sources (ID pointer),
Clear removes the empty collection, native Curves (hair) objects, the depth pass ran."""
import numpy as np
import pytest


def _scene(bpy):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    sphere = bpy.context.active_object
    bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(2.2, 0.5, 0.0))
    torus = bpy.context.active_object
    bpy.ops.object.camera_add(location=(0.8, -8, 1.0), rotation=(np.radians(85), 0, np.radians(5)))
    sc.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', rotation=(np.radians(60), 0, 0))
    sc.render.resolution_x, sc.render.resolution_y = 800, 600
    s = sc.textart
    s.visibility, s.resolution, s.style, s.output = 'CYCLES', 300, 'HATCH', 'CURVES'
    return sc, sphere, torus


def _results(bpy):
    coll = bpy.data.collections.get("TextArt")
    return {} if coll is None else {o.name: (o.type, o.data.name, o.get("textart_source"))
                                    for o in coll.objects}


def _gp_v3(bpy):
    return hasattr(bpy.types, "GreasePencilDrawing")


def _legacy_gp_count(bpy):
    """Legacy (pre-v3) Grease Pencil data-blocks: bpy.data.grease_pencils before 5.0."""
    if bpy.app.version >= (5, 0, 0):
        return 0
    return len(bpy.data.grease_pencils)


def test_grease_pencil_on_every_version(addon):
    """4.3+: v3 Grease Pencil objects (4.3-4.5 data in bpy.data.grease_pencils_v3, no legacy
    data-block left behind). 4.2: a clean error, and the previous results are all still there."""
    bpy = addon
    sc, sphere, torus = _scene(bpy)
    assert bpy.ops.textart.generate() == {'FINISHED'}
    before = _results(bpy)
    assert len(before) == 2 and {t for t, _d, _s in before.values()} == {'CURVE'}
    sc.textart.output = 'GREASE_PENCIL'
    if not _gp_v3(bpy):
        with pytest.raises(RuntimeError, match="4.3"):
            bpy.ops.textart.generate()
        assert _results(bpy) == before                          # nothing deleted or added
        assert all(o.data is not None and len(o.data.splines) > 10
                   for o in bpy.data.collections["TextArt"].objects)
        return
    assert bpy.ops.textart.generate() == {'FINISHED'}
    got = _results(bpy)
    assert {t for t, _d, _s in got.values()} == {'GREASEPENCIL'} and len(got) == 2
    assert _legacy_gp_count(bpy) == 0
    for o in bpy.data.collections["TextArt"].objects:
        d = o.data.layers[0].frames[0].drawing
        assert len(d.strokes) > 10
        pos = np.empty(len(d.attributes["position"].data) * 3, np.float32)
        d.attributes["position"].data.foreach_get("vector", pos)
        if o["textart_source"] == sphere.name:
            r = np.linalg.norm(pos.reshape(-1, 3), axis=1)
            assert np.percentile(np.abs(r - 1), 90) < 0.02
    if hasattr(bpy.data, "grease_pencils_v3"):
        assert len(bpy.data.grease_pencils_v3) == 2


def test_failed_output_leaves_previous_results(addon, monkeypatch):
    """A failure while building the second object: the first new one is deleted again, the
    previous results (objects, data, names) and the user's objects are as they were."""
    bpy = addon
    from textart_addon.blender import output
    sc, sphere, torus = _scene(bpy)
    assert bpy.ops.textart.generate() == {'FINISHED'}
    before = _results(bpy)
    n_obj, n_cu, n_mat = len(bpy.data.objects), len(bpy.data.curves), len(bpy.data.materials)
    real = output.write_curves
    calls = []

    def failing(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise MemoryError("out of memory in the middle")
        return real(*a, **k)
    monkeypatch.setattr(output, "write_curves", failing)
    sc.textart.style = 'TEXT'
    sc.textart.output = 'CURVES'
    with pytest.raises(MemoryError):
        from textart_addon.blender import run
        run.generate(bpy.context, sc.textart)
    assert len(calls) == 2
    assert _results(bpy) == before
    assert (len(bpy.data.objects), len(bpy.data.curves), len(bpy.data.materials)) == (n_obj, n_cu, n_mat)
    # the same run without the fault replaces the hatch results of the same style only
    monkeypatch.setattr(output, "write_curves", real)
    sc.textart.style = 'HATCH'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    assert sorted(_results(bpy)) == sorted(before)


def test_results_follow_a_renamed_source(addon):
    bpy = addon
    sc, sphere, torus = _scene(bpy)
    assert bpy.ops.textart.generate() == {'FINISHED'}
    old = sorted(_results(bpy))
    sphere.name = "Ball"
    assert bpy.ops.textart.generate() == {'FINISHED'}
    got = _results(bpy)
    assert len(got) == 2, got                                   # replaced, not duplicated
    assert "TextArt Hatch Ball" in got and f"TextArt Hatch {torus.name}" in got
    assert not (set(old) & set(got)) - {f"TextArt Hatch {torus.name}"}
    ball = bpy.data.objects["TextArt Hatch Ball"]
    assert ball["textart_source_object"] == sphere and ball["textart_source"] == "Ball"


def test_clear_removes_the_empty_collection(addon):
    bpy = addon
    _scene(bpy)
    assert bpy.ops.textart.generate() == {'FINISHED'}
    assert "TextArt" in bpy.data.collections
    assert bpy.ops.textart.clear() == {'FINISHED'}
    assert "TextArt" not in bpy.data.collections
    assert not bpy.ops.textart.clear.poll()


def test_hair_curves_output(addon):
    """Native Curves object: POLY curves through the stroke points, radius = half-width in
    world units exactly as the bevelled curves give it, points on the sphere, one material."""
    bpy = addon
    sc, sphere, torus = _scene(bpy)
    sc.textart.output = 'CURVES'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    bev = next(o for o in bpy.data.collections["TextArt"].objects if o["textart_source"] == sphere.name)
    hw_bevel = []
    for sp in bev.data.splines:
        r = np.empty(len(sp.points), np.float32)
        sp.points.foreach_get("radius", r)
        hw_bevel.append(r * bev.data.bevel_depth)
    hw_bevel = np.concatenate(hw_bevel)
    n_splines = len(bev.data.splines)
    sc.textart.output = 'HAIR'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    objs = {o["textart_source"]: o for o in bpy.data.collections["TextArt"].objects}
    assert {o.type for o in objs.values()} == {'CURVES'}
    o = objs[sphere.name]
    cv = o.data
    n = len(cv.points)
    pos = np.empty(n * 3, np.float32)
    cv.attributes["position"].data.foreach_get("vector", pos)
    rad = np.empty(n, np.float32)
    cv.attributes["radius"].data.foreach_get("value", rad)
    assert len(cv.curves) == n_splines and n == len(hw_bevel)
    assert np.allclose(rad, hw_bevel, rtol=1e-5, atol=1e-9)
    r = np.linalg.norm(pos.reshape(-1, 3), axis=1)
    assert np.percentile(np.abs(r - 1), 90) < 0.02
    if hasattr(cv, "set_types"):
        ct = np.empty(len(cv.curves), np.int32)
        cv.attributes["curve_type"].data.foreach_get("value", ct)
        assert set(ct.tolist()) == {1}                               # POLY
    assert len(cv.materials) == 1 and cv.materials[0] is not None
    dg = bpy.context.evaluated_depsgraph_get()
    assert o.evaluated_get(dg).data is not None
    assert not [x for x in bpy.data.curves if x.users == 0]     # old bevelled data removed


def test_auto_output_switches_to_hair_curves_when_dense():
    from textart_addon.blender.output import resolve_output, AUTO_HAIR_POINTS

    class S:
        def __init__(self, n):
            self.page = np.zeros((n, 2))
    assert resolve_output('AUTO', [[S(10)] * 3]) == 'CURVES'
    assert resolve_output('AUTO', [[S(AUTO_HAIR_POINTS // 2 + 1)], [S(AUTO_HAIR_POINTS // 2)]]) == 'HAIR'
    assert resolve_output('GREASE_PENCIL', [[S(10 ** 6)]]) == 'GREASE_PENCIL'


def test_cycles_depth_pass_runs_on_every_version(addon):
    """The Cycles depth pass (5.0 node group or pre-5.0 File Output node), and stats say so."""
    bpy = addon
    from textart_addon.blender import run
    sc, sphere, torus = _scene(bpy)
    _objs, _d, stats, job = run.generate(bpy.context, sc.textart)
    assert stats["visibility"] == "cycles"
    assert not [r for r in job.report if r[0] == "Visibility"]
    sc.textart.visibility = 'BVH'
    _objs, _d, stats, _job = run.generate(bpy.context, sc.textart)
    assert stats["visibility"] == "bvh"


@pytest.mark.parametrize("view", [(0.8, -8, 1.0), (6, 3, -4), (-3, 5, 6)])
def test_hatch_curve_vertices_lie_on_the_sphere(addon, view):
    """Hatch and outline strokes carry their exact surface points (no back-projection from
    depth): every curve vertex of the unit sphere's hatching and of its outline (silhouette) is
    on the sphere, from any side."""
    bpy = addon
    sc, sphere, torus = _scene(bpy)
    bpy.data.objects.remove(torus)
    cam = sc.camera
    cam.location = view
    d = -np.asarray(view, float)
    cam.rotation_euler = (np.arctan2(np.hypot(d[0], d[1]), -d[2]), 0.0, np.arctan2(d[1], d[0]) - np.pi / 2)
    s = sc.textart
    s.style, s.output, s.visibility = 'HATCH', 'CURVES', 'CYCLES'
    s.outline = True
    assert bpy.ops.textart.generate() == {'FINISHED'}
    from textart_addon.blender.run import last_drawing
    outl = [st for st in last_drawing(bpy.context, s).strokes if st.style == "outline"]
    assert outl and all(st.points3d is not None for st in outl)
    assert len(bpy.data.collections["TextArt"].objects) == 1
    o = bpy.data.collections["TextArt"].objects[0]
    P = []
    for sp in o.data.splines:
        if sp.type == 'POLY':
            co = np.empty(len(sp.points) * 4, np.float32)
            sp.points.foreach_get("co", co)
            P.append(co.reshape(-1, 4)[:, :3])
        else:
            co = np.empty(len(sp.bezier_points) * 3, np.float32)
            sp.bezier_points.foreach_get("co", co)
            P.append(co.reshape(-1, 3))
    P = np.concatenate(P)
    err = np.abs(np.linalg.norm(P, axis=1) - 1.0)
    assert len(P) > 500 and err.max() <= 1e-3, err.max()
    # and they are on the camera's side of the sphere
    eye = np.asarray(view, float)
    assert np.all(P @ (eye / np.linalg.norm(eye)) > -0.05)


def test_batched_polylines_equal_the_per_stroke_flattening(bpy_mod):
    """The Curves (hair) writer's batched flattening gives exactly the per-stroke result
    (flatten_cubics + stroke_geometry) on text (cubic) and hatch (polyline) strokes."""
    from textart_addon.blender import output
    from textart_addon.core import models
    from textart_addon.core.scene.camera import Camera
    from textart_addon.core.scene.lights import Scene, Light
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.styles.hatch.render import render_hatch
    surfs = models.load("sphere")
    cam = Camera.from_view(surfs, np.array([0.3, -1.0, 0.4]))
    sc = Scene(surfs, cam, [Light(kind="directional", direction=np.array([0.2, -1.0, 0.6]))])
    for fn in (render_text, render_hatch):
        d, _st = fn(sc, points3d=True) if fn is render_text else fn(sc)
        strokes = [st for st in d.strokes if len(st.page) >= 2]
        assert strokes
        pos, hw, sizes = output._batch_polylines(strokes, cam, 0.05, 0.02)
        ref = output._polylines(strokes, cam, 0.05, True, 0.02)
        assert sizes.tolist() == [len(p[1]) for p in ref]
        assert np.allclose(pos, np.concatenate([p[1] for p in ref]), atol=1e-9)
        assert np.allclose(hw, np.concatenate([p[2] for p in ref]), rtol=1e-9, atol=1e-12)


def test_grease_pencil_polylines_batched_equal_the_per_stroke_path(bpy_mod):
    """Grease Pencil strokes are flattened in one batch (:func:`output._gp_polylines`): the same
    points, radii and strokes as flattening stroke by stroke and dropping every closed stroke's
    doubled end point (text: closed glyph contours; hatch: open lines)."""
    from textart_addon.blender import output
    from textart_addon.core import models
    from textart_addon.core.scene.camera import Camera
    from textart_addon.core.scene.lights import Scene, Light
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.styles.hatch.render import render_hatch
    surfs = models.load("sphere")
    cam = Camera.from_view(surfs, np.array([0.3, -1.0, 0.4]))
    sc = Scene(surfs, cam, [Light(kind="directional", direction=np.array([0.2, -1.0, 0.6]))])
    for fn in (render_text, render_hatch):
        d, _st = fn(sc, points3d=True) if fn is render_text else fn(sc)
        strokes, pos, hw, sizes = output._gp_polylines(d.strokes, cam, 0.05, True, 0.02)
        ref = []
        for st, nodes, w in output._polylines(d.strokes, cam, 0.05, True, 0.02):
            if st.closed and len(nodes) > 2 and np.allclose(nodes[0], nodes[-1]):
                nodes, w = nodes[:-1], w[:-1]
            if len(nodes) >= 2:
                ref.append((st, nodes, w))
        assert len(ref) > 50 and [id(r[0]) for r in ref] == [id(s) for s in strokes]
        assert sizes.tolist() == [len(r[1]) for r in ref]
        assert np.allclose(pos, np.concatenate([r[1] for r in ref]), atol=1e-9)
        assert np.allclose(hw, np.concatenate([r[2] for r in ref]), rtol=1e-9, atol=1e-12)
        if fn is render_text:
            assert sum(len(r[1]) for r in ref) < sum(len(p[1]) for p in output._polylines(
                d.strokes, cam, 0.05, True, 0.02))              # the doubled ends were dropped


def test_generate_timing_includes_blenders_evaluation(addon):
    """Issue 11 item 6: the reported time is click to evaluated objects -- it includes the
    writing of the objects and Blender's own evaluation of them (bevels), and the panel shows
    that total."""
    bpy = addon
    from textart_addon.blender import run
    sc, sphere, torus = _scene(bpy)
    sc.textart.output = 'CURVES'
    t0 = __import__("time").perf_counter()
    _o, _d, stats, _job = run.generate(bpy.context, sc.textart)
    wall = __import__("time").perf_counter() - t0
    secs = stats["seconds"]
    assert secs["evaluate"] > 0 and secs["output"] > 0
    assert secs["total"] >= secs["evaluate"] + secs["output"] + secs["style"]
    assert secs["total"] == pytest.approx(wall, rel=0.05, abs=0.02)
    assert bpy.ops.textart.generate() == {'FINISHED'}
    shown = float(sc.textart.last_stats.split(" s")[0].split(", ")[-1])
    assert shown > 0
