"""Stable animation in Blender (issue 11): Generate pins the text layout of the first frame, so a
later frame re-composes the same glyphs onto the moved / deformed surfaces; Per Frame and
Re-layout lay it out anew; the pin is stored in the scene (saved with the file)."""
import numpy as np


def _scene(bpy):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    sphere = bpy.context.active_object
    bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(2.2, 0.5, 0.0))
    bpy.ops.object.camera_add(location=(0.8, -8, 1.0), rotation=(np.radians(85), 0, np.radians(5)))
    sc.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', rotation=(np.radians(60), 0, 0))
    sc.render.resolution_x, sc.render.resolution_y = 800, 600
    sc.frame_start, sc.frame_end = 1, 5
    sphere.keyframe_insert("location", frame=1)
    sphere.keyframe_insert("scale", frame=1)
    sphere.location, sphere.scale = (0.3, -0.2, 0.4), (1.3, 1.0, 0.75)
    sphere.keyframe_insert("location", frame=5)
    sphere.keyframe_insert("scale", frame=5)
    sc.frame_set(1)
    s = sc.textart
    s.style, s.lines, s.visibility, s.resolution = 'TEXT', 14, 'ZBUFFER', 500
    s.output = 'HAIR'
    return sc, sphere


def _sphere_points(bpy, sphere):
    """World positions (N, 3) of the sphere's result (a Curves object)."""
    obj = next(o for o in bpy.data.collections["TextArt"].objects
               if o.get("textart_source") == sphere.name)
    a = obj.data.attributes["position"].data
    P = np.empty(len(a) * 3, np.float32)
    a.foreach_get("vector", P)
    M = np.array(obj.matrix_world)
    return P.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]


def _on_sphere(P, sphere):
    Minv = np.linalg.inv(np.array(sphere.matrix_world))
    q = P @ Minv[:3, :3].T + Minv[:3, 3]
    return float(np.abs(np.linalg.norm(q, axis=1) - 1.0).max())


def test_generate_pins_the_first_frames_layout(addon, tmp_path):
    bpy = addon
    from textart_addon.blender.run import generate, PIN_KEY
    sc, sphere = _scene(bpy)
    assert sc.textart.frame_layout == 'FIRST'                  # the default
    _, _, st1, _ = generate(bpy.context)
    assert st1["layout"] == "computed" and PIN_KEY in sc.keys()
    assert sc[PIN_KEY + "_frame"] == 1 and sc[PIN_KEY + "_glyphs"] == st1["glyphs_laid_out"]
    assert _on_sphere(_sphere_points(bpy, sphere), sphere) < 1e-3
    sc.frame_set(5)
    assert bpy.ops.textart.generate() == {'FINISHED'}
    assert "pinned layout" in sc.textart.last_stats
    _, _, st5, _ = generate(bpy.context)
    assert st5["layout"] == "pinned"
    assert st5["layout_digest"] == st1["layout_digest"]        # every glyph at the same (u, v)
    assert st5["glyphs_laid_out"] == st1["glyphs_laid_out"] > 300
    err = _on_sphere(_sphere_points(bpy, sphere), sphere)      # on frame 5's stretched sphere
    assert err < 1e-3, err
    # the pin is saved with the file and re-used after opening it
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "pinned.blend"))
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "pinned.blend"))
    sc = bpy.context.scene
    _, _, st, _ = generate(bpy.context)
    assert st["layout"] == "pinned" and st["layout_digest"] == st1["layout_digest"]
    # Per Frame: a new layout on the stretched sphere
    sc.textart.frame_layout = 'PER-FRAME'
    _, _, pf, _ = generate(bpy.context)
    assert pf["layout"] == "computed" and pf["layout_digest"] != st1["layout_digest"]
    # Re-layout forgets the pin: the next Generate lays out (and pins) frame 5
    sc.textart.frame_layout = 'FIRST'
    assert bpy.ops.textart.relayout() == {'FINISHED'} and PIN_KEY not in sc.keys()
    assert bpy.ops.textart.relayout.poll() is False
    _, _, re, _ = generate(bpy.context)
    assert re["layout"] == "computed" and sc[PIN_KEY + "_frame"] == 5
    assert re["layout_digest"] == pf["layout_digest"]
    # changing a text option lays out anew too
    sc.textart.lines = 10
    _, _, ln, _ = generate(bpy.context)
    assert ln["layout"] == "computed" and ln["glyphs_laid_out"] < re["glyphs_laid_out"]
    bpy.ops.wm.read_factory_settings(use_empty=True)


class _Layout:
    """Records what a panel draws (headless Blender has no UI to draw into)."""
    def __init__(self, log):
        self.log, self.use_property_split, self.active = log, False, True

    def column(self, **kw):
        return _Layout(self.log)

    row = column

    def prop(self, data, name, **kw):
        assert name in data.bl_rna.properties, name
        self.log.append(("prop", name))

    def operator(self, idname, **kw):
        assert kw.get("icon", "NONE") in ('NONE', 'FILE_REFRESH')
        self.log.append(("operator", idname))

    def label(self, text="", icon='NONE', **kw):
        self.log.append(("label", text))


def test_text_panel_shows_the_pin(addon):
    bpy = addon
    from textart_addon.ui import panels
    sc, sphere = _scene(bpy)
    log = []
    panels.VIEW3D_PT_textart_text.draw(type("P", (), {"layout": _Layout(log)})(), bpy.context)
    assert ("prop", "frame_layout") in log and ("operator", "textart.relayout") in log
    assert not [x for x in log if x[0] == "label"]                  # nothing pinned yet
    assert bpy.ops.textart.generate() == {'FINISHED'}
    log.clear()
    panels.VIEW3D_PT_textart_text.draw(type("P", (), {"layout": _Layout(log)})(), bpy.context)
    (label,) = [t for k, t in log if k == "label"]
    assert label.startswith("Pinned at frame 1: ") and int(label.split(": ")[1].split()[0]) > 300
    bpy.ops.wm.read_factory_settings(use_empty=True)
