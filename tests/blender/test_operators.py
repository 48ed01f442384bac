"""Operators on NURBS primitives with a camera and a light: objects, splines, radii, replace, clear."""
import os

import numpy as np
import pytest


def _scene(bpy, sun_rotation=(0.0, 0.0, 0.0)):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    sphere = bpy.context.active_object
    bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(2.2, 0.5, 0.0))
    torus = bpy.context.active_object
    bpy.ops.mesh.primitive_cube_add(location=(-3, 3, 0), size=0.5)
    cube = bpy.context.active_object
    cube.data.uv_layers.remove(cube.data.uv_layers[0])   # a mesh without UVs: reported, kept
    cube.data.update()
    bpy.ops.object.camera_add(location=(0.8, -8, 1.0), rotation=(np.radians(85), 0, np.radians(5)))
    sc.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', rotation=sun_rotation)
    sun = bpy.context.active_object
    sc.render.resolution_x, sc.render.resolution_y = 800, 600
    s = sc.textart
    s.visibility = 'CYCLES'
    s.resolution = 500
    s.output = 'CURVES'          # these tests read bevelled curves (AUTO may pick Curves objects)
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
    sc.textart.shadows = False       # lit from +x the torus shades the sphere's +x side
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


def _needs_gp_v3(bpy):
    if not hasattr(bpy.types, "GreasePencilDrawing"):
        pytest.skip("Grease Pencil v3 needs Blender 4.3+ (4.2: test_output_versions checks the error)")


def test_grease_pencil_output(addon):
    bpy = addon
    _needs_gp_v3(bpy)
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
    A = _gp_arrays(d)
    assert np.all(A["radius"] > 0) and np.all(A["opacity"] == 1.0)
    assert np.allclose(A["vertex_color"], (0, 0, 0, 1)) and "fill_opacity" not in A
    assert not any(m.grease_pencil.show_fill for m in objs[0].data.materials)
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
    assert s.style == 'HATCH' and s.density == pytest.approx(0.0015)


def test_half_width_is_bevel_depth_times_radius(addon):
    """Curve output: half-width in world units = bevel_depth x radius exactly (page plane and 3D)."""
    bpy = addon
    from textart_addon.core.scene.camera import Camera
    from textart_addon.core.drawing import Stroke
    from textart_addon.blender import output
    bpy.ops.wm.read_factory_settings(use_empty=True)
    coll = output.ensure_collection(bpy.context.scene)
    cam = Camera.look_at((0, -10, 0), (0, 0, 0), fov_deg=30, page=(200, 150))
    P3 = np.array([[-1, 0, 0], [0, 2, 0], [1, 4, 0]], float)          # growing depth
    w = np.array([0.2, 0.4, 0.6])
    flat = Stroke(cam.project(P3), widths=w)
    on3d = Stroke(cam.project(P3), widths=w, points3d=P3)
    for st, on_surface in ((flat, False), (on3d, True)):
        coll = output.ensure_collection(bpy.context.scene)     # clear_results removes it when empty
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


def _gp_arrays(d):
    """Attribute arrays of a Grease Pencil drawing: {name: ndarray}."""
    out = {}
    for a in d.attributes:
        n = len(a.data)
        if a.data_type == 'FLOAT_VECTOR':
            v = np.empty(n * 3, np.float32)
            a.data.foreach_get("vector", v)
            v = v.reshape(n, 3)
        elif a.data_type == 'FLOAT_COLOR':
            v = np.empty(n * 4, np.float32)
            a.data.foreach_get("color", v)
            v = v.reshape(n, 4)
        elif a.data_type in ('FLOAT', 'INT', 'BOOLEAN', 'INT8'):
            v = np.empty(n, {'FLOAT': np.float32, 'BOOLEAN': bool}.get(a.data_type, np.int32))
            a.data.foreach_get("value", v)
        else:
            continue
        out[a.name] = v
    return out


def test_grease_pencil_filled_text(addon):
    """Filled glyphs as GP fills: materials with show_fill (ink) and fill holdouts (counters),
    one material per combination reused across objects and runs; per-point radius, vertex
    colour and opacity; fills after the strokes they cut; points on the surface."""
    bpy = addon
    _needs_gp_v3(bpy)
    sc, sphere, torus, cube, sun = _scene(bpy, sun_rotation=(np.radians(60), 0, 0))
    s = sc.textart
    s.style, s.output, s.text_fill, s.visibility = 'TEXT', 'GREASE_PENCIL', True, 'ZBUFFER'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    objs = {o["textart_source"]: o for o in bpy.data.collections["TextArt"].objects}
    assert set(objs) == {sphere.name, torus.name}
    gp_mats = sorted(m.name for m in bpy.data.materials if m.name.startswith("TextArt GP"))
    for src, o in objs.items():
        assert o.type == 'GREASEPENCIL'
        d = o.data.layers[0].frames[0].drawing
        A = _gp_arrays(d)
        n_pts, n_str = len(A["position"]), len(d.strokes)
        assert n_str > 50 and n_pts > 20 * n_str          # flattened smooth glyph outlines
        assert np.all(A["radius"] > 0) and np.all(A["opacity"] == 1.0)
        mats = list(o.data.materials)
        g = [m.grease_pencil for m in mats]
        mi = A["material_index"]
        assert mi.min() >= 0 and mi.max() < len(mats)
        # ink strokes carry the line colour per point; paper strokes (erosion) are holdouts
        ink_line = np.repeat(np.array([gi.show_stroke and not gi.use_stroke_holdout for gi in g])[mi],
                             [len(st.points) for st in d.strokes])
        assert ink_line.mean() > 0.2 and np.allclose(A["vertex_color"][ink_line], (0, 0, 0, 1))
        assert np.allclose(A["vertex_color"][~ink_line], (1, 1, 1, 1))
        ink_fill = np.array([gi.show_fill and not gi.use_fill_holdout for gi in g])[mi]
        hole = np.array([gi.show_fill and gi.use_fill_holdout for gi in g])[mi]
        assert ink_fill.sum() > 0.5 * n_str and hole.sum() > 5      # sonnet: many counters (o, e, a)
        assert all(tuple(gi.fill_color) == (0, 0, 0, 1) for gi in g if gi.show_fill and not gi.use_fill_holdout)
        assert np.all(A["fill_opacity"][ink_fill | hole] == 1.0)
        assert np.allclose(A["fill_color"][ink_fill], (0, 0, 0, 1))
        assert np.all(np.diff(hole.astype(int)) >= 0)                 # holes drawn last
        assert np.all(A["cyclic"])                                     # glyph contours are closed
        if src == sphere.name:
            r = np.linalg.norm(A["position"], axis=1)
            assert np.percentile(np.abs(r - 1.0), 90) < 0.02
    # one material per combination, shared by both objects, reused when regenerating
    assert len(gp_mats) == len(set(m.name for o in objs.values() for m in o.data.materials))
    assert bpy.ops.textart.generate() == {'FINISHED'}
    assert sorted(m.name for m in bpy.data.materials if m.name.startswith("TextArt GP")) == gp_mats


def test_flatten_cubics_follows_the_tolerance():
    from textart_addon.blender.output import flatten_cubics
    rng = np.random.default_rng(5)
    k = 12
    page = np.cumsum(rng.normal(0, 0.6, (3 * k + 1, 2)), axis=0)       # a glyph-sized chain (mm)
    P3 = np.column_stack([page, 0.5 * page[:, 0]])
    nw = rng.uniform(0.1, 0.5, k + 1)
    C = np.stack([page[0:-1:3], page[1::3], page[2::3], page[3::3]], 1)
    t = np.linspace(0, 1, 400)[:, None, None]
    dense = ((1 - t) ** 3 * C[:, 0] + 3 * t * (1 - t) ** 2 * C[:, 1] + 3 * t ** 2 * (1 - t) * C[:, 2]
             + t ** 3 * C[:, 3]).reshape(-1, 2)
    counts = []
    for tol in (0.05, 0.01, 0.002):
        P, W, Q = flatten_cubics(page, tol, nw, P3)
        assert np.allclose(P[[0, -1]], page[[0, -1]]) and np.allclose(W[[0, -1]], nw[[0, -1]])
        assert np.allclose(Q[:, :2], P) and np.allclose(Q[:, 2], 0.5 * P[:, 0])
        # distance of every exact curve point to the polyline
        a, b = P[:-1], P[1:]
        ab = b - a
        s = np.clip(np.einsum("mnd,nd->mn", dense[:, None] - a, ab) / np.maximum((ab ** 2).sum(1), 1e-300), 0, 1)
        dist = np.linalg.norm(dense[:, None] - (a + s[..., None] * ab), axis=2).min(1)
        assert dist.max() <= tol * 1.001, (tol, dist.max())
        assert dist.max() > 0.1 * tol                 # not needlessly fine
        counts.append(len(P))
    assert counts[0] < counts[1] < counts[2]
    assert counts[2] / counts[1] == pytest.approx(np.sqrt(5), rel=0.25)


@pytest.mark.latest_only
def test_every_preset_generates(addon):
    """Each built-in preset, applied to the NURBS sphere + torus scene, generates results of its
    style on both surfaces (Cycles depth pass, the default visibility)."""
    bpy = addon
    from textart_addon.ui.presets import PRESETS
    seen = {}
    for key, (label, _desc, values) in PRESETS.items():
        sc, sphere, torus, cube, sun = _scene(bpy, sun_rotation=(np.radians(60), 0, 0))
        assert bpy.ops.textart.apply_preset(preset=key) == {'FINISHED'}
        s = sc.textart
        assert s.style == values["style"] and s.visibility == 'CYCLES'
        assert bpy.ops.textart.generate() == {'FINISHED'}, label
        objs = {o["textart_source"]: o for o in bpy.data.collections["TextArt"].objects}
        assert set(objs) == {sphere.name, torus.name}, label
        assert all(o["textart_style"] == values["style"].lower() for o in objs.values())
        n = sum(len(o.data.splines) if o.type == 'CURVE' else len(o.data.curves)
                for o in objs.values())
        assert n > 250, (label, n)               # dense enough to read as a tone
        # the line colour of the preset reaches the materials
        col = tuple(round(c, 3) for c in values["color"])
        assert all(tuple(round(c, 3) for c in m.diffuse_color[:3]) == col
                   for o in objs.values() for m in o.data.materials), label
        seen[key] = (n, s.last_stats)
    assert "glyphs" in seen["SONNET"][1] and "curves" in seen["ENGRAVING"][1]
    # Sonnet writes 24 lines: more glyphs than 12 lines on the same scene (12 was the panel's
    # default; the default is now the CLI's 30, so the 12 is set here)
    sc = _scene(bpy, sun_rotation=(np.radians(60), 0, 0))[0]
    sc.textart.lines = 12
    bpy.ops.textart.generate()
    g12 = int(sc.textart.last_stats.split(" glyphs")[0].split(", ")[-1])
    g24 = int(seen["SONNET"][1].split(" glyphs")[0].split(", ")[-1])
    assert g24 > 2.5 * g12, (g12, g24)


def test_outlines_option_adds_silhouette_strokes(addon):
    bpy = addon
    sc, sphere, torus, cube, sun = _scene(bpy, sun_rotation=(np.radians(60), 0, 0))
    sc.textart.style = 'HATCH'
    sc.textart.output = 'CURVES'
    sc.textart.outline = False
    assert bpy.ops.textart.generate() == {'FINISHED'}
    coll = bpy.data.collections["TextArt"]
    plain = sum(len(o.data.splines) for o in coll.objects)
    sc.textart.outline = True
    assert bpy.ops.textart.generate() == {'FINISHED'}
    with_outline = sum(len(o.data.splines) for o in coll.objects)
    assert with_outline > plain
    # the added strokes (silhouette, boundaries) still sit on the surfaces
    objs = {o["textart_source"]: o for o in coll.objects}
    P, _ = _radii(objs[sphere.name])
    assert np.percentile(np.abs(np.linalg.norm(P, axis=1) - 1.0), 90) < 0.03
