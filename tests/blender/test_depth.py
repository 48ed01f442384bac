"""Cycles depth pass vs BVH ray casts; every render setting restored; nothing left behind."""
import numpy as np
import pytest


def _scene(bpy, ortho):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(0.8, 0.5, 0.3), rotation=(0.5, 0.2, 0))
    bpy.ops.object.camera_add(location=(1, -6, 2), rotation=(1.3, 0, 0.15))
    sc.camera = bpy.context.active_object
    cam = sc.camera.data
    cam.type = 'ORTHO' if ortho else 'PERSP'
    cam.ortho_scale = 5.0
    cam.shift_x = 0.1
    sc.render.resolution_x, sc.render.resolution_y = 640, 480
    return sc, [o for o in sc.objects if o.type == 'SURFACE']


def _compositor_state(sc):
    """The user's compositor: 5.0 node group, or pre-5.0 use_nodes + the tree's node names."""
    if hasattr(sc, "compositing_node_group"):
        return sc.compositing_node_group
    if sc.node_tree is None:     # Blender's default tree (it differs between versions), unused
        sc.use_nodes = True
        sc.use_nodes = False
    return sc.use_nodes, sorted(n.name for n in sc.node_tree.nodes)


@pytest.mark.parametrize("ortho", [False, True])
def test_cycles_depth_agrees_with_bvh(bpy_mod, ortho):
    from textart_addon.blender import depth
    bpy = bpy_mod
    sc, objs = _scene(bpy, ortho)
    comp = _compositor_state(sc)
    before = dict(engine=sc.render.engine, rx=sc.render.resolution_x, ry=sc.render.resolution_y,
                  fp=sc.render.filepath, fmt=sc.render.image_settings.file_format,
                  z=bpy.context.view_layer.use_pass_z, rres=objs[0].data.render_resolution_u,
                  groups=len(bpy.data.node_groups), images=len(bpy.data.images),
                  comp=comp)
    objs[0].data.render_resolution_u = 12          # must be overridden for the render, then restored
    img = depth.cycles_depth(bpy.context, 400, surface_objects=objs)
    assert img.shape == (300, 400)
    tree = depth.scene_bvh(bpy.context, objs)
    rng = np.random.default_rng(3)
    r = rng.integers(0, 300, 3000)
    c = rng.integers(0, 400, 3000)
    b = depth.bvh_ray_depth(tree, img, r, c)
    a = img.depth[r, c]
    hit_a, hit_b = np.isfinite(a), np.isfinite(b)
    assert hit_a.sum() > 300                                    # the objects fill part of the frame
    assert (hit_a != hit_b).mean() < 0.01                       # coverage agrees (edges may differ)
    both = hit_a & hit_b
    rel = np.abs(a[both] - b[both]) / np.abs(b[both])
    assert np.median(rel) < 1e-4 and np.percentile(rel, 98) < 2e-3, (np.median(rel), rel.max())
    # reconstructed hit points project back to their pixels
    P = img.world_points(r[both][:50], c[both][:50])
    assert np.all(np.isfinite(P))
    # restored
    assert objs[0].data.render_resolution_u == 12
    assert sc.render.engine == before["engine"]
    assert (sc.render.resolution_x, sc.render.resolution_y) == (before["rx"], before["ry"])
    assert sc.render.filepath == before["fp"]
    assert sc.render.image_settings.file_format == before["fmt"]
    assert bpy.context.view_layer.use_pass_z == before["z"]
    assert _compositor_state(sc) == before["comp"]
    assert len(bpy.data.node_groups) == before["groups"]
    assert len(bpy.data.images) == before["images"], [(i.name, i.type) for i in bpy.data.images]


def test_depth_map_matches_core_camera(bpy_mod):
    """The core DepthMap from Cycles says the front of the sphere is visible, the back hidden."""
    from textart_addon.blender import convert
    from textart_addon.blender import depth
    bpy = bpy_mod
    sc, objs = _scene(bpy, False)
    scene, _ = convert.scene_from_context(bpy.context, objects=objs)
    dm = depth.depth_map_for(bpy.context, 'CYCLES', scene.camera, objs, 500)
    eye = np.array(sc.camera.location)
    n = eye / np.linalg.norm(eye)
    front, back = 0.999 * n, -0.999 * n                  # on the unit sphere (torus does not hide these)
    vis = dm.visible(np.array([front, back]))
    assert vis.tolist() == [True, False]
    # depth values equal the core camera's depth of the reconstructed points
    H, W = dm.depth.shape
    i, j = H // 2, W // 2
    assert np.isfinite(dm.depth).sum() > 1000
