"""Blender MESH objects (and modified NURBS surfaces) drawn through their evaluated mesh and UV
map (blender/mesh.py, issue 10): results lie on the evaluated mesh, the source is unchanged."""
import numpy as np
import pytest


def _add_camera_light(bpy):
    bpy.ops.object.camera_add(location=(1.5, -6.0, 2.0), rotation=(np.radians(75), 0, np.radians(14)))
    bpy.context.scene.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', location=(3, -3, 5))


def _on_mesh_distance(bpy, obj, points):
    """Distance of world points to the evaluated mesh, triangulated as Blender draws it (its
    loop triangles; BVHTree.FromObject may split non-planar quads along the other diagonal)."""
    from mathutils.bvhtree import BVHTree
    dg = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    me.calc_loop_triangles()
    M = np.array(obj.matrix_world)
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]
    tris = [tuple(t.vertices) for t in me.loop_triangles]
    ev.to_mesh_clear()
    bvh = BVHTree.FromPolygons([tuple(c) for c in co], tris)
    return np.array([bvh.find_nearest(tuple(p))[3] for p in points])


def _snapshot(obj):
    me = obj.data
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    return len(me.vertices), co, [l.name for l in me.uv_layers]


@pytest.mark.parametrize("what", ["suzanne", "uvsphere", "bent_plane"])
def test_text_lies_on_the_evaluated_mesh(blank, bpy_mod, what):
    bpy = bpy_mod
    from textart_addon.blender import convert
    from textart_addon.core.styles.text.render import render_text
    if what == "suzanne":
        bpy.ops.mesh.primitive_monkey_add(size=2.0)
        o = bpy.context.active_object
        m = o.modifiers.new("sub", "SUBSURF")
        m.levels = m.render_levels = 2
    elif what == "uvsphere":
        bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0)
        o = bpy.context.active_object
    else:
        bpy.ops.mesh.primitive_grid_add(x_subdivisions=40, y_subdivisions=10, size=2.0)
        o = bpy.context.active_object
        o.scale = (2.0, 0.6, 1.0)
        o.rotation_euler = (np.radians(90), 0.0, 0.0)          # standing: the plane in local XZ
        bpy.ops.object.transform_apply(rotation=True, scale=True)
        m = o.modifiers.new("bend", "SIMPLE_DEFORM")
        m.deform_method = 'BEND'
        m.angle = np.radians(120)
        m.deform_axis = 'Z'                    # bends x around z: out of the plane
    bpy.ops.object.shade_smooth()
    _add_camera_light(bpy)
    before = _snapshot(o)
    scene, sources = convert.scene_from_context(bpy.context)
    assert all(getattr(s, "kind", None) == "mesh" for s in scene.surfaces)
    if what == "suzanne":
        assert sum(s.n_triangles for s in scene.surfaces) == 15744
    d, st = render_text(scene, lines=20, points3d=True)
    assert st["glyphs"] > 50
    P = np.concatenate([s.points3d[::3] for s in d.strokes])      # on-curve nodes
    size = float(np.linalg.norm(np.ptp(np.concatenate([s.corners.reshape(-1, 3) for s in scene.surfaces]), axis=0)))
    pick = P[np.linspace(0, len(P) - 1, min(len(P), 3000)).astype(int)]
    dist = _on_mesh_distance(bpy, o, pick)
    assert dist.max() <= 1e-6 * size, dist.max() / size
    after = _snapshot(o)
    assert after[0] == before[0] and np.array_equal(after[1], before[1]) and after[2] == before[2]


def test_mesh_without_uv_map_is_reported_or_projected(blank, bpy_mod):
    bpy = bpy_mod
    from textart_addon.blender.mesh import trimesh_from_object
    from textart_addon.core.errors import InputError
    import bmesh
    bm = bmesh.new()
    bmesh.ops.create_icosphere(bm, subdivisions=3, radius=1.0)
    me = bpy.data.meshes.new("ico")
    bm.to_mesh(me)
    bm.free()
    o = bpy.data.objects.new("ico", me)
    bpy.context.scene.collection.objects.link(o)
    assert len(me.uv_layers) == 0
    before = _snapshot(o)
    with pytest.raises(InputError, match="no UV map"):
        trimesh_from_object(o)
    m = trimesh_from_object(o, projection="smart")
    assert m.n_triangles == len(me.polygons) > 100
    assert _snapshot(o)[2] == [] and len(bpy.data.objects) == 1
    assert np.array_equal(_snapshot(o)[1], before[1])


def test_batch_cli_draws_a_mesh_scene_with_the_cycles_depth_pass(blank, bpy_mod, tmp_path):
    """``--blend`` with a MESH object (Suzanne + subdivision): drawn through its evaluated
    mesh, hidden parts removed by Blender's own Cycles depth pass."""
    import json
    import os
    import subprocess
    import sys
    bpy = bpy_mod
    bpy.ops.mesh.primitive_monkey_add(size=2.0)
    o = bpy.context.active_object
    m = o.modifiers.new("sub", "SUBSURF")
    m.levels = m.render_levels = 1
    _add_camera_light(bpy)
    blend = tmp_path / "suz.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    stats = tmp_path / "s.json"
    r = subprocess.run([sys.executable, os.path.join(root, "scripts", "textart_batch.py"),
                        "--blend", str(blend), "--style", "text", "--lines", "15",
                        "--svg", str(tmp_path / "o.svg"), "--stats", str(stats)],
                       capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=root))
    assert r.returncode == 0, r.stderr
    st = json.loads(stats.read_text())
    assert st["visibility"] == "cycles" and st["glyphs"] > 100
    # --uv-map reaches the .blend's meshes: a missing map is one clear line, exit 2
    r = subprocess.run([sys.executable, os.path.join(root, "scripts", "textart_batch.py"),
                        "--blend", str(blend), "--uv-map", "Missing", "--visibility", "zbuffer",
                        "--svg", str(tmp_path / "m.svg")],
                       capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=root))
    err = [l for l in r.stderr.splitlines() if l.startswith("textart: error:")]
    assert r.returncode == 2 and len(err) == 1 and "no UV map named 'Missing'" in err[0], r.stderr
    assert not (tmp_path / "m.svg").exists()


@pytest.fixture
def addon(bpy_mod):
    import textart_addon
    if not hasattr(bpy_mod.types.Scene, "textart"):
        textart_addon.register()
    bpy_mod.ops.wm.read_factory_settings(use_empty=True)
    yield bpy_mod


def test_panel_picks_the_uv_map_and_the_projection(addon):
    """The Meshes panel's UV Map (by name, searched among the scene's maps) and UV Projection
    (Blender's unwrap of a temporary copy) reach the Generate job; a missing map is reported."""
    bpy = addon
    from textart_addon.blender.run import prepare
    from textart_addon.core.errors import InputError
    from textart_addon.ui import properties as P
    assert hasattr(bpy.types, "VIEW3D_PT_textart_meshes")
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=6, y_subdivisions=4, size=2.0)
    grid = bpy.context.active_object
    me = grid.data
    second = me.uv_layers.new(name="Second")
    uv = np.empty(len(me.loops) * 2)
    me.uv_layers["UVMap"].data.foreach_get("uv", uv)
    second.data.foreach_set("uv", 0.25 + 0.5 * uv)            # the second map: [0.25, 0.75]^2
    me.uv_layers.active = me.uv_layers["UVMap"]
    _add_camera_light(bpy)
    s = bpy.context.scene.textart
    s.visibility = 'ZBUFFER'
    assert "Second" in P._uv_map_search(s, bpy.context, "sec")

    def domains():
        job = prepare(bpy.context, s)
        return np.array([[d for d in sf.domain] for sf in job.scene.surfaces]), job

    d, _ = domains()
    assert np.allclose([d[:, 0, 0].min(), d[:, 0, 1].max()], [0.0, 1.0], atol=1e-6)
    s.uv_map = "Second"
    d, _ = domains()
    assert np.allclose([d[:, 0, 0].min(), d[:, 0, 1].max()], [0.25, 0.75], atol=1e-6)
    assert bpy.ops.textart.generate() == {'FINISHED'}
    s.uv_map = "Missing"
    with pytest.raises(InputError, match="no UV map named 'Missing'"):
        prepare(bpy.context, s)
    s.uv_map = ""
    # a mesh without a UV map: skipped (reported) by default, unwrapped on a copy when asked
    bpy.data.objects.remove(grid)
    import bmesh
    bm = bmesh.new()
    bmesh.ops.create_icosphere(bm, subdivisions=2, radius=1.0)
    ico_me = bpy.data.meshes.new("ico")
    bm.to_mesh(ico_me)
    bm.free()
    ico = bpy.data.objects.new("ico", ico_me)
    bpy.context.scene.collection.objects.link(ico)
    assert s.uv_projection == 'NONE'
    with pytest.raises(InputError, match="no UV map"):
        prepare(bpy.context, s)
    s.uv_projection = 'SMART'
    assert P.mesh_options(s).uv_projection == "smart"
    n_obj, n_me = len(bpy.data.objects), len(bpy.data.meshes)
    _, job = domains()
    assert sum(sf.n_triangles for sf in job.scene.surfaces) == len(ico_me.polygons)
    # the user's mesh has no UV map still; the temporary copy is gone
    assert len(ico_me.uv_layers) == 0
    assert (len(bpy.data.objects), len(bpy.data.meshes)) == (n_obj, n_me)


def test_nurbs_surfaces_and_meshes_are_drawn_together(addon):
    """A scene with a NURBS sphere and a UV-sphere mesh: both drawn by one Generate (one result
    object each), the NURBS sphere through its exact surface, the mesh through its UV map."""
    bpy = addon
    from textart_addon.blender import convert
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(radius=1.0, location=(-1.2, 0, 0))
    nurbs = bpy.context.active_object
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0, location=(1.2, 0, 0))
    mesh = bpy.context.active_object
    _add_camera_light(bpy)
    scene, sources = convert.scene_from_context(bpy.context)
    kinds = {o: {getattr(s, "kind", "nurbs") for s, so in zip(scene.surfaces, sources) if so == o}
             for o in set(sources)}
    assert kinds == {nurbs.name: {"nurbs"}, mesh.name: {"mesh"}}
    s = bpy.context.scene.textart
    s.visibility, s.output = 'ZBUFFER', 'CURVES'
    for style in ('TEXT', 'HATCH'):
        s.style = style
        assert bpy.ops.textart.generate() == {'FINISHED'}
        coll = bpy.data.collections["TextArt"]
        got = {o["textart_source"] for o in coll.objects if o.get("textart_style", style.lower()) == style.lower()}
        assert {nurbs.name, mesh.name} <= got, (style, got)


@pytest.mark.parametrize("ext", [".fbx", ".usdc"])
def test_fbx_and_usd_files_are_read_through_blenders_importers(blank, bpy_mod, tmp_path, ext):
    """FBX and USD made with Blender's own exporters come back through ``--mesh`` with the
    same triangles, UV islands and surface (Suzanne with a subdivision modifier applied)."""
    import os
    import subprocess
    import sys
    bpy = bpy_mod
    from textart_addon.blender.mesh import load_mesh_file, trimesh_from_object
    bpy.ops.mesh.primitive_monkey_add(size=2.0)
    o = bpy.context.active_object
    m = o.modifiers.new("sub", "SUBSURF")
    m.levels = m.render_levels = 1
    ref = trimesh_from_object(o)
    ref_s = ref.surfaces()
    path = str(tmp_path / f"suzanne{ext}")
    if ext == ".fbx":
        assert bpy.ops.export_scene.fbx(filepath=path, use_mesh_modifiers=True) == {'FINISHED'}
    else:
        assert bpy.ops.wm.usd_export(filepath=path, export_subdivision='TESSELLATE') == {'FINISHED'}
    got = load_mesh_file(path)
    assert sum(s.n_triangles for s in got) == ref.n_triangles
    assert len(got) == len(ref_s)
    # the same surface: every imported vertex on the reference mesh's vertex set (FBX / USD
    # may re-order and re-axis internally, but the world positions agree)
    A = np.unique(np.round(np.concatenate([s.corners.reshape(-1, 3) for s in got]), 5), axis=0)
    B = np.unique(np.round(np.concatenate([s.corners.reshape(-1, 3) for s in ref_s]), 5), axis=0)
    assert A.shape == B.shape and np.abs(A - B).max() < 1e-4
    ua = np.sort(np.concatenate([s.uv.reshape(-1, 2) for s in got]), axis=0)
    ub = np.sort(np.concatenate([s.uv.reshape(-1, 2) for s in ref_s]), axis=0)
    assert np.abs(ua - ub).max() < 1e-5
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    r = subprocess.run([sys.executable, os.path.join(root, "scripts", "textart_batch.py"),
                        "--model", "sphere", "--mesh", path, "--style", "text", "--lines", "12",
                        "--svg", str(tmp_path / "o.svg")],
                       capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=root))
    assert r.returncode == 0, r.stderr
    svg = (tmp_path / "o.svg").read_text()
    assert svg.count("<path") > 100
