"""Blender conventions (issue 11 item 7): File > Export entries, .eps kept, user presets via
Blender's preset system, a guard against a second Generate, visible warnings (no light, empty
String text, missing glyphs), a poll that does not scan the scene on every redraw."""
import os

import numpy as np
import pytest


def _scene(bpy, light=True):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    bpy.ops.object.camera_add(location=(0, -6, 0), rotation=(np.pi / 2, 0, 0))
    sc.camera = bpy.context.active_object
    if light:
        bpy.ops.object.light_add(type='SUN')
    sc.render.resolution_x, sc.render.resolution_y = 400, 400
    sc.textart.visibility, sc.textart.resolution = 'ZBUFFER', 300
    return sc


def test_file_export_menu_entries(addon):
    bpy = addon
    from textart_addon.ui import operators
    funcs = bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize()
    assert operators.menu_export in funcs

    class Layout:
        def __init__(self):
            self.ops = []

        def operator(self, idname, text=""):
            self.ops.append((idname, text))

    class Menu:
        layout = Layout()
    operators.menu_export(Menu, bpy.context)
    assert [i for i, _t in Menu.layout.ops] == ["textart.export_svg", "textart.export_ps"]


def test_eps_extension_is_kept(addon):
    from textart_addon.ui.operators import TEXTART_OT_export_ps

    class Op:                       # what ExportHelper.check reads
        filename_ext = ".ps"
        check_extension = True
        filepath = "/tmp/drawing.eps"
    assert TEXTART_OT_export_ps.check(Op, None) is False and Op.filepath == "/tmp/drawing.eps"
    Op.filepath = "/tmp/drawing.txt"
    TEXTART_OT_export_ps.check(Op, None)
    assert Op.filepath.endswith(".ps")


def test_eps_export_writes_eps(addon, tmp_path):
    bpy = addon
    _scene(bpy)
    out = tmp_path / "drawing.eps"
    assert bpy.ops.textart.export_ps(filepath=str(out)) == {'FINISHED'}
    head = out.read_bytes()[:40]
    assert head.startswith(b"%!PS-Adobe-3.0 EPSF")


def test_user_presets_add_apply_remove(addon):
    bpy = addon
    _scene(bpy)
    s = bpy.context.scene.textart
    s.style, s.lines, s.density = 'HATCH', 17, 0.0042
    name = "TextArt Test Preset 11"
    assert bpy.ops.textart.preset_add(name=name) == {'FINISHED'}
    path = bpy.utils.preset_find(name.replace(" ", "_"), "textart")
    try:
        assert path and os.path.isfile(path)
        assert os.path.dirname(path) == bpy.utils.user_resource('SCRIPTS', path="presets/textart")
        text = open(path).read()
        assert "s.lines = 17" in text and "s.style = 'HATCH'" in text and "last_stats" not in text
        s.style, s.lines, s.density = 'TEXT', 5, 0.01
        assert bpy.ops.script.execute_preset(filepath=path, menu_idname="TEXTART_MT_presets") == {'FINISHED'}
        assert (s.style, s.lines) == ('HATCH', 17) and s.density == pytest.approx(0.0042)
        # remove the active preset (the menu remembers the last applied one)
        assert bpy.ops.textart.preset_add(name=name, remove_name=True) == {'FINISHED'}
        assert not os.path.exists(path)
    finally:
        if path and os.path.exists(path):
            os.remove(path)


def test_second_generate_is_refused_while_one_runs(addon):
    bpy = addon
    from textart_addon.ui.operators import TEXTART_OT_generate
    _scene(bpy)
    assert bpy.ops.textart.generate.poll()
    TEXTART_OT_generate.running = True
    try:
        assert not bpy.ops.textart.generate.poll()
        assert not bpy.ops.textart.export_svg.poll()
    finally:
        TEXTART_OT_generate.running = False
    assert bpy.ops.textart.generate.poll()


def test_no_light_and_empty_text_are_reported(addon, capfd):
    bpy = addon
    sc = _scene(bpy, light=False)
    sc.textart.style = 'TEXT'
    assert bpy.ops.textart.generate() == {'FINISHED'}
    out = capfd.readouterr().out
    assert "no light" in out and "Warning" in out
    assert "warning" in sc.textart.last_stats and "no light" in sc.textart.last_stats
    sc.textart.text_source = 'STRING'
    sc.textart.text = "   "
    with pytest.raises(RuntimeError, match="String text is empty"):
        bpy.ops.textart.generate()
    sc.textart.text = "abc \u4e2d\u6587 " * 30                   # CJK: not in the bundled font
    assert bpy.ops.textart.generate() == {'FINISHED'}
    out = capfd.readouterr().out
    assert "Warning: TextArt: Font" in out and "no glyph for" in out, out[-800:]


def test_poll_does_not_scan_the_scene_every_redraw(addon, monkeypatch):
    bpy = addon
    from textart_addon.ui import operators
    _scene(bpy)
    for i in range(50):
        bpy.data.objects.new(f"empty{i}", None)
    calls = []
    real = operators._scan_surfaces
    monkeypatch.setattr(operators, "_scan_surfaces", lambda sc: calls.append(1) or real(sc))
    operators.invalidate_poll_cache()
    for _ in range(200):
        assert bpy.ops.textart.generate.poll()
    assert len(calls) == 1
    # deleting the only surface is noticed
    bpy.data.objects.remove(bpy.data.objects["SurfSphere"])
    assert not bpy.ops.textart.generate.poll()
    assert len(calls) == 2
