"""What TextArt draws from a scene, as Blender renders it: objects disabled for rendering are
neither drawn nor occluders, collection instances are drawn, and the drawing's silhouette is
the object's own mask in Blender's render over random transforms (item 0)."""
import numpy as np
import pytest


def _camera(bpy, sc, res=(400, 400)):
    bpy.ops.object.camera_add(location=(0, -7, 0), rotation=(np.pi / 2, 0, 0))
    sc.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', rotation=(np.radians(50), 0, np.radians(20)))
    sc.render.resolution_x, sc.render.resolution_y = res


def _by_source(drawing, job):
    out = {}
    for st in drawing.strokes:
        out.setdefault(job.source_of.get(st.source, st.source), []).append(st)
    return out


@pytest.mark.parametrize("visibility", ["CYCLES", "BVH"])
def test_hide_render_objects_are_neither_drawn_nor_occluding(addon, visibility):
    bpy = addon
    from textart_addon.blender import run
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(0, 1.5, 0), rotation=(np.pi / 2, 0, 0))
    torus = bpy.context.active_object
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0.6, -1.0, 0))
    sphere = bpy.context.active_object            # in front of the torus: hides part of it
    _camera(bpy, sc)
    s = sc.textart
    s.style, s.visibility, s.resolution, s.output = 'TEXT', visibility, 300, 'CURVES'

    def glyphs_of_torus():
        _o, d, stats, job = run.generate(bpy.context, s, write=False)
        return len(_by_source(d, job).get(torus.name, [])), set(_by_source(d, job)), stats
    n_occluded, srcs, _ = glyphs_of_torus()
    assert srcs == {torus.name, sphere.name}
    sphere.hide_render = True
    n_hidden, srcs, stats = glyphs_of_torus()
    assert srcs == {torus.name}                         # not drawn
    bpy.data.objects.remove(sphere)
    n_alone, _srcs, _ = glyphs_of_torus()
    assert n_hidden == n_alone > 1.1 * n_occluded       # and not occluding, as Blender renders
    # a collection disabled for rendering counts the same
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0.6, -1.0, 0))
    sph2 = bpy.context.active_object
    coll = bpy.data.collections.new("Off")
    sc.collection.children.link(coll)
    for c in list(sph2.users_collection):
        c.objects.unlink(sph2)
    coll.objects.link(sph2)
    coll.hide_render = True
    n_coll, srcs, _ = glyphs_of_torus()
    assert srcs == {torus.name} and n_coll == n_alone


@pytest.mark.parametrize("visibility", ["CYCLES", "BVH"])
def test_collection_instances_are_drawn(addon, visibility):
    bpy = addon
    from textart_addon.blender import run
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    parts = bpy.data.collections.new("Parts")
    sc.collection.children.link(parts)
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    sphere = bpy.context.active_object
    for c in list(sphere.users_collection):
        c.objects.unlink(sphere)
    parts.objects.link(sphere)
    parts.instance_offset = (0.0, 0.0, 0.5)
    bpy.context.view_layer.layer_collection.children["Parts"].exclude = True   # only the instances show
    inst = bpy.data.objects.new("Inst", None)
    inst.instance_type = 'COLLECTION'
    inst.instance_collection = parts
    inst.location = (1.2, 0.0, 0.3)
    inst.scale = (0.8, 0.8, 0.8)
    sc.collection.objects.link(inst)
    _camera(bpy, sc)
    s = sc.textart
    s.style, s.visibility, s.resolution, s.output = 'HATCH', visibility, 300, 'CURVES'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    objs = list(bpy.data.collections["TextArt"].objects)
    assert [o["textart_source"] for o in objs] == ["Inst"]
    P = []
    for sp in objs[0].data.splines:
        co = np.empty(len(sp.points) * 4, np.float32)
        sp.points.foreach_get("co", co)
        P.append(co.reshape(-1, 4)[:, :3])
    P = np.concatenate(P)
    centre = np.array([1.2, 0.0, 0.3]) + 0.8 * np.array([0.0, 0.0, -0.5])
    r = np.linalg.norm(P - centre, axis=1)
    assert len(P) > 200 and np.percentile(np.abs(r - 0.8), 95) < 0.01
    # the lines are on the camera side only (the depth pass / ray casts see the instance)
    assert np.percentile(P[:, 1] - centre[1], 95) < 0.15


def _random_setup(bpy, rng, style):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    obj = bpy.context.active_object
    par = bpy.data.objects.new("Parent", None)
    sc.collection.objects.link(par)
    par.rotation_euler = rng.uniform(-np.pi, np.pi, 3)
    par.scale = rng.uniform(0.7, 1.2, 3) * rng.choice([-1, 1], 3)
    par.location = rng.uniform(-0.3, 0.3, 3)
    obj.parent = par
    obj.rotation_euler = rng.uniform(-np.pi, np.pi, 3)
    obj.scale = rng.uniform(0.5, 1.3, 3) * rng.choice([-1, 1], 3)
    _camera(bpy, sc)
    s = sc.textart
    s.style, s.visibility, s.resolution, s.output = style, 'ZBUFFER', 400, 'CURVES'
    bpy.context.view_layer.update()
    return sc, obj


def _mask_box(mask):
    rows, cols = np.nonzero(mask)
    return np.array([cols.min(), rows.min(), cols.max() + 1, rows.max() + 1], float)


@pytest.mark.parametrize("style", ["TEXT", "HATCH"])
def test_silhouette_matches_blenders_render_over_random_transforms(addon, style):
    """Rotations about every axis, non-uniform and negative scales, a transformed parent: the
    drawing (core z-buffer visibility, so independent of the Cycles pass) fills the object's
    own mask in Blender's Cycles render of the same camera."""
    bpy = addon
    from textart_addon.blender import depth, run
    rng = np.random.default_rng(11 if style == "TEXT" else 12)
    for trial in range(3):
        sc, obj = _random_setup(bpy, rng, style)
        img = depth.cycles_depth(bpy.context, 400, surface_objects=[obj])
        mask = np.isfinite(img.depth)                       # row 0 = bottom, like the page
        _o, d, _stats, job = run.generate(bpy.context, sc.textart, write=False)
        w, h = job.scene.camera.page_size
        P = np.concatenate([np.asarray(st.page, float) for st in d.strokes])
        px = np.column_stack([P[:, 0] / w * mask.shape[1], P[:, 1] / h * mask.shape[0]])
        box = _mask_box(mask)
        got = np.array([px[:, 0].min(), px[:, 1].min(), px[:, 0].max(), px[:, 1].max()])
        size = box[2:] - box[:2]
        # same extent in both directions (a squashed drawing fails the height)
        assert np.all(np.abs(got - box) < 0.06 * size.max() + 3), (trial, got, box)
        # every drawn point lies on the mask (within 3 pixels: line widths, glyph overhang)
        grown = _dilate(mask, 3)
        c = np.clip(px.astype(int), 0, [mask.shape[1] - 1, mask.shape[0] - 1])
        assert grown[c[:, 1], c[:, 0]].mean() > 0.995, trial
        # and the drawing covers the mask: most mask pixels have a drawn point near them
        drawn = np.zeros_like(mask)
        drawn[c[:, 1], c[:, 0]] = True
        near = _dilate(drawn, 12 if style == "TEXT" else 8)
        assert near[mask].mean() > 0.9, (trial, near[mask].mean())


def _dilate(m, r):
    out = m.copy()
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            if di * di + dj * dj <= r * r:
                out |= np.roll(np.roll(m, di, 0), dj, 1)
    return out


def test_rotated_sphere_primitive_is_drawn_as_blender_draws_it(addon):
    """Issue 11 item 0: primitive_nurbs_surface_sphere_add(rotation=(θ, 0, 0)) itself builds a
    flattened control net (its local net spans only ±cos θ along y), so Blender's own mesh and
    render are a squashed sphere; TextArt draws exactly that. The same rotation set on the
    object after adding gives a round sphere in Blender and in the drawing."""
    bpy = addon
    from textart_addon.blender import depth, run
    for how in ("operator", "object"):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        sc = bpy.context.scene
        rot = (np.radians(60), 0, 0)
        if how == "operator":
            bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0), rotation=rot)
        else:
            bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
            bpy.context.active_object.rotation_euler = rot
        obj = bpy.context.active_object
        _camera(bpy, sc)
        sc.textart.style, sc.textart.visibility = 'HATCH', 'ZBUFFER'
        bpy.context.view_layer.update()
        img = depth.cycles_depth(bpy.context, 400, surface_objects=[obj])
        box = _mask_box(np.isfinite(img.depth))
        _o, d, _s, job = run.generate(bpy.context, sc.textart, write=False)
        w, h = job.scene.camera.page_size
        P = np.concatenate([np.asarray(st.page, float) for st in d.strokes])
        height = (P[:, 1].max() - P[:, 1].min()) / h * 400
        width = (P[:, 0].max() - P[:, 0].min()) / w * 400
        assert height == pytest.approx(box[3] - box[1], rel=0.05)    # hatch stops short of
        assert width == pytest.approx(box[2] - box[0], rel=0.05)     # the limb by a line or so
        ratio = height / width
        assert ratio == pytest.approx(0.55 if how == "operator" else 1.0, abs=0.05), (how, ratio)


@pytest.mark.parametrize("deg", [30, 60, 89])
def test_sphere_rotated_about_x_matches_a_hand_rotated_control_net(addon, deg):
    """Issue 11 item 0 as TextArt's own test: the reporter's symptom (height ~ |cos θ|) would
    come from TextArt applying the object transform wrongly or projecting rotated objects
    wrongly. A unit sphere whose control net is rotated by hand (object transform identity) and
    the same sphere rotated by its object transform give the same core surface (|p| = 1), and both
    are drawn round (page height / width = 1 within 3 %) by a camera on -y."""
    bpy = addon
    from textart_addon.blender import convert, run
    th = np.radians(deg)
    R = np.array([[1, 0, 0], [0, np.cos(th), -np.sin(th)], [0, np.sin(th), np.cos(th)]])
    boxes = {}
    for how in ("net", "object"):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        sc = bpy.context.scene
        bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
        obj = bpy.context.active_object
        pts = obj.data.splines[0].points
        co = np.empty(len(pts) * 4, np.float32)
        pts.foreach_get("co", co)
        co = co.reshape(-1, 4).astype(float)
        if how == "net":                                # rotate the control points by hand
            co[:, :3] = co[:, :3] @ R.T
            pts.foreach_set("co", co.astype(np.float32).ravel())
            obj.data.update_tag()
        else:
            obj.rotation_euler = (th, 0.0, 0.0)
        _camera(bpy, sc)
        sc.textart.style, sc.textart.visibility = 'HATCH', 'ZBUFFER'
        bpy.context.view_layer.update()
        (surf,) = convert.surfaces_from_object(obj)
        u = np.linspace(*surf.domain[0], 23)
        v = np.linspace(*surf.domain[1], 17)
        U, V = np.meshgrid(u, v)
        X = surf.evaluate(U.ravel(), V.ravel())
        assert np.abs(np.linalg.norm(X, axis=1) - 1.0).max() < 1e-5, how
        boxes[how] = X
        _o, d, _s, job = run.generate(bpy.context, sc.textart, write=False)
        P = np.concatenate([np.asarray(st.page, float) for st in d.strokes])
        ext = P.max(axis=0) - P.min(axis=0)
        assert ext[1] / ext[0] == pytest.approx(1.0, abs=0.03), (how, ext)
        assert ext[0] > 0.3 * min(job.scene.camera.page_size), ext    # ~119 of 297 mm
    # the object transform gives the very surface the hand-rotated net describes
    assert np.abs(boxes["net"] - boxes["object"]).max() < 1e-5
