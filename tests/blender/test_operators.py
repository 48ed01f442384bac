"""Operators on NURBS primitives with a camera and a light: objects, splines, radii, replace, clear."""
import os

import numpy as np
import pytest


@pytest.fixture
def addon(bpy_mod):
    import textart_addon
    if not hasattr(bpy_mod.types.Scene, "textart"):
        textart_addon.register()
    yield bpy_mod


def _scene(bpy, sun_rotation=(0.0, 0.0, 0.0)):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    sphere = bpy.context.active_object
    bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(2.2, 0.5, 0.0))
    torus = bpy.context.active_object
    bpy.ops.mesh.primitive_cube_add(location=(-3, 3, 0), size=0.5)
    cube = bpy.context.active_object
    bpy.ops.object.camera_add(location=(0.8, -8, 1.0), rotation=(np.radians(85), 0, np.radians(5)))
    sc.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', rotation=sun_rotation)
    sun = bpy.context.active_object
    sc.render.resolution_x, sc.render.resolution_y = 800, 600
    s = sc.textart
    s.visibility = 'CYCLES'
    s.resolution = 500
    return sc, sphere, torus, cube, sun


def _radii(obj):
    out = []
    for sp in obj.data.splines:
        pts = sp.points if sp.type == 'POLY' else sp.bezier_points
        r = np.empty(len(pts), np.float32)
        pts.foreach_get("radius", r)
        co = np.empty(len(pts) * (4 if sp.type == 'POLY' else 3), np.float32)
        pts.foreach_get("co", co)
        out.append((co.reshape(len(pts), -1)[:, :3], r))
    P = np.concatenate([o[0] for o in out])
    R = np.concatenate([o[1] for o in out])
    return P, R


@pytest.mark.parametrize("style", ["TEXT", "HATCH"])
def test_generate_curves_width_follows_light(addon, style):
    bpy = addon
    sc, sphere, torus, cube, sun = _scene(bpy, sun_rotation=(np.radians(60), 0, 0))   # light from -y (camera side), above
    before = np.empty(len(sphere.data.splines[0].points) * 4, np.float32)
    sphere.data.splines[0].points.foreach_get("co", before)
    sc.textart.style = style
    sc.textart.width_mode = 'WIDTH'          # hatching: uniform spacing, width from the tone
    sc.textart.output = 'CURVES'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    coll = bpy.data.collections["TextArt"]
    objs = {o["textart_source"]: o for o in coll.objects}
    assert set(objs) == {sphere.name, torus.name}
    assert all(o.type == 'CURVE' and len(o.data.splines) > 10 for o in objs.values())
    o = objs[sphere.name]
    P, R = _radii(o)
    assert R.max() == pytest.approx(1.0, abs=1e-6) and o.data.bevel_depth > 0
    # points sit on the unit sphere (lines drawn on the surface)
    assert np.percentile(np.abs(np.linalg.norm(P, axis=1) - 1.0), 90) < 0.02
    light = np.array(sun.matrix_world)[:3, 2]
    cosang = P @ light / np.linalg.norm(P, axis=1)
    # darker -> wider lines
    dark, lit = R[cosang < 0.15].mean(), R[cosang > 0.6].mean()
    assert dark > 2.5 * lit and np.corrcoef(cosang, R)[0, 1] < -0.6
    # source objects untouched, user objects kept
    after = np.empty_like(before)
    sphere.data.splines[0].points.foreach_get("co", after)
    assert np.array_equal(before, after) and cube.name in bpy.data.objects
    # re-running replaces, never duplicates
    names = sorted(o.name for o in coll.objects)
    assert bpy.ops.textart.generate() == {'FINISHED'}
    assert sorted(o.name for o in coll.objects) == names


def test_radii_change_when_the_light_moves(addon):
    bpy = addon
    sc, sphere, torus, cube, sun = _scene(bpy, sun_rotation=(np.radians(60), 0, 0))
    sc.textart.style = 'TEXT'
    bpy.ops.textart.generate()
    o = next(o for o in bpy.data.collections["TextArt"].objects if o["textart_source"] == sphere.name)
    P1, R1 = _radii(o)
    side = P1[:, 0] > 0.3                               # the sphere's +x side
    m1 = R1[side].mean()
    sun.rotation_euler = (0, np.radians(80), 0)         # now lit from +x
    bpy.context.view_layer.update()
    bpy.ops.textart.generate()
    o = next(o for o in bpy.data.collections["TextArt"].objects if o["textart_source"] == sphere.name)
    P2, R2 = _radii(o)
    m2 = R2[P2[:, 0] > 0.3].mean()
    assert m2 < 0.8 * m1                                # lit side: thinner outlines


def test_grease_pencil_output(addon):
    bpy = addon
    sc, sphere, torus, cube, sun = _scene(bpy, sun_rotation=(np.radians(60), 0, 0))
    sc.textart.style = 'HATCH'
    sc.textart.output = 'GREASE_PENCIL'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    objs = [o for o in bpy.data.collections["TextArt"].objects]
    assert {o.type for o in objs} == {'GREASEPENCIL'} and len(objs) == 2
    d = objs[0].data.layers[0].frames[0].drawing
    assert len(d.strokes) > 10
    r = np.array([p.radius for p in d.strokes[0].points])
    assert np.all(r > 0)
    # switching back to curves replaces the GP results of the same style
    sc.textart.output = 'CURVES'
    bpy.ops.textart.generate()
    assert {o.type for o in bpy.data.collections["TextArt"].objects} == {'CURVE'}


def test_export_and_clear(addon, tmp_path):
    bpy = addon
    sc, sphere, torus, cube, sun = _scene(bpy)
    sc.textart.style = 'HATCH'
    sc.textart.visibility = 'ZBUFFER'
    bpy.ops.textart.generate()
    svg, ps = tmp_path / "a.svg", tmp_path / "a.ps"
    assert bpy.ops.textart.export_svg(filepath=str(svg)) == {'FINISHED'}
    assert bpy.ops.textart.export_ps(filepath=str(ps)) == {'FINISHED'}
    assert svg.read_text().count("<path") > 10 and ps.read_bytes().startswith(b"%!PS")
    # a user object inside the TextArt collection survives Clear
    user = bpy.data.objects.new("mine", None)
    bpy.data.collections["TextArt"].objects.link(user)
    assert bpy.ops.textart.clear() == {'FINISHED'}
    assert [o.name for o in bpy.data.collections["TextArt"].objects] == ["mine"]
    assert sphere.name in bpy.data.objects and cube.name in bpy.data.objects
    assert not bpy.ops.textart.clear.poll()


def test_poll_and_errors(addon):
    bpy = addon
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert not bpy.ops.textart.generate.poll()          # no surface
    bpy.ops.surface.primitive_nurbs_surface_sphere_add()
    assert not bpy.ops.textart.generate.poll()          # no camera
    bpy.ops.object.camera_add(location=(0, -5, 0), rotation=(np.pi / 2, 0, 0))
    bpy.context.scene.camera = bpy.context.active_object
    assert bpy.ops.textart.generate.poll()
    bpy.context.scene.textart.font_path = "/nonexistent/font.ttf"
    with pytest.raises(RuntimeError, match="(?i)font"):
        bpy.ops.textart.generate()                      # reported as an error, not a crash


def test_presets(addon):
    bpy = addon
    bpy.ops.wm.read_factory_settings(use_empty=True)
    s = bpy.context.scene.textart
    bpy.ops.textart.apply_preset(preset='CROSS_HATCH')
    assert s.style == 'HATCH' and s.cross_hatch
    bpy.ops.textart.apply_preset(preset='SONNET')
    assert s.style == 'TEXT' and s.lines == 24
    bpy.ops.textart.apply_preset(preset='ENGRAVING')
    assert s.style == 'HATCH' and s.density == pytest.approx(0.008)


def test_half_width_is_bevel_depth_times_radius(addon):
    """Curve output: half-width in world units = bevel_depth x radius exactly (page plane and 3D)."""
    bpy = addon
    from textart_addon.core.camera import Camera
    from textart_addon.core.drawing import Stroke
    from textart_addon.ui import output
    bpy.ops.wm.read_factory_settings(use_empty=True)
    coll = output.ensure_collection(bpy.context.scene)
    cam = Camera.look_at((0, -10, 0), (0, 0, 0), fov_deg=30, page=(200, 150))
    P3 = np.array([[-1, 0, 0], [0, 2, 0], [1, 4, 0]], float)          # growing depth
    w = np.array([0.2, 0.4, 0.6])
    flat = Stroke(cam.project(P3), widths=w)
    on3d = Stroke(cam.project(P3), widths=w, points3d=P3)
    for st, on_surface in ((flat, False), (on3d, True)):
        obj = output.write_curves([st], cam, "x", "test", coll, on_surface=on_surface)
        pts = obj.data.splines[0].points
        r = np.array([p.radius for p in pts])
        got = obj.data.bevel_depth * r
        if on_surface:
            want = w / 2 / cam.mm_per_world(P3)
            co = np.array([p.co[:3] for p in pts])
            assert np.allclose(co, P3, atol=1e-6)
        else:
            want = w / 2 * output.PAGE_MM
        assert np.allclose(got, want, rtol=1e-6), (got, want)
        output.clear_results("x", "test")
    assert "x" not in [o.get("textart_source") for o in bpy.data.objects]
