"""'Export for plotter' (textart.export_plotter): pen-path SVG / HPGL from a Blender scene."""
import re

import numpy as np
import pytest

pytest.importorskip("vpype")


def _scene(bpy):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    bpy.ops.object.camera_add(location=(0.8, -8, 1.0), rotation=(np.radians(85), 0, np.radians(5)))
    sc.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', rotation=(np.radians(60), 0, 0))
    sc.render.resolution_x, sc.render.resolution_y = 800, 600
    sc.textart.visibility = 'ZBUFFER'
    sc.textart.resolution = 400
    sc.textart.style = 'HATCH'
    return sc


def test_export_for_plotter_svg_and_hpgl(addon, tmp_path):
    import vpype as vp
    bpy = addon
    _scene(bpy)
    out = str(tmp_path / "plot.svg")
    sc = bpy.context.scene
    sc.textart.plotter_pens = "0.2,0.5"            # the panel's Plotter settings
    assert bpy.ops.textart.export_plotter(filepath=out) == {'FINISHED'}
    doc = vp.read_multilayer_svg(out, quantization=0.1)
    assert 1 <= len(doc.layers) <= 2 and not doc.is_empty()
    text = open(out, encoding="utf-8").read()
    assert set(re.findall(r'fill="([^"]*)"', text)) == {"none"}
    hp = str(tmp_path / "plot.hpgl")
    sc.textart.plotter_pens = ""
    sc.textart.plotter_pen = 0.35
    assert bpy.ops.textart.export_plotter(filepath=hp) == {'FINISHED'}
    assert open(hp).read().startswith("IN;DF;")
    sc.textart.plotter_pens = "0.2,x"
    with pytest.raises(RuntimeError, match="--pens"):
        bpy.ops.textart.export_plotter(filepath=str(tmp_path / "bad.hpgl"))
    assert not (tmp_path / "bad.hpgl").exists()


def test_plotter_settings_are_the_model(addon):
    """The panel's plotter settings build the model's PlotterOptions; the panel section and the
    dialog draw every one of them."""
    from textart_addon.core.plotter.options import PlotterOptions
    from textart_addon.ui import panels, plotter
    from textart_addon.ui.properties import MODEL_FIELDS, plotter_options
    bpy = addon
    _scene(bpy)
    s = bpy.context.scene.textart
    o = plotter_options(s)
    ref = PlotterOptions(pen=0.3)                  # Blender floats are 32-bit
    for f in PlotterOptions.specs():
        a, b = getattr(o, f), getattr(ref, f)
        assert (abs(a - b) <= 1e-6 * abs(b)) if isinstance(b, float) else a == b, f
    assert o.pen_widths == (0.3,) and o.fill == "concentric" and o.optimize
    s.plotter_pens = "0.5, 0.2"
    s.plotter_fill = 'HATCH'
    s.plotter_margin = 5.0
    s.plotter_split = True
    s.plotter_speed_down = 40.0
    o = plotter_options(s)
    assert o.pen_widths == (0.2, 0.5) and o.fill == "hatch" and o.margin == 5.0 and o.split
    assert abs(o.speed_down - 40.0) < 1e-6 and o.pen is None
    mine = {p for p, (cls, _) in MODEL_FIELDS.items() if cls is PlotterOptions}
    assert mine == {p for p in plotter.PLOTTER_PROPS if p}
    assert len(mine) >= 14
    assert "VIEW3D_PT_textart_plotter" in {c.bl_idname for c in panels.classes}
    assert hasattr(bpy.types, "VIEW3D_PT_textart_plotter")


class _Layout:
    """Records what a panel draws (headless Blender has no UI to draw into)."""
    def __init__(self, log):
        self.log, self.use_property_split, self.active = log, False, True

    def column(self, **kw):
        return _Layout(self.log)

    row = column

    def prop(self, data, name, **kw):
        assert name in data.bl_rna.properties, name           # a typo would only print in Blender
        self.log.append(("prop", name))

    def operator(self, idname, **kw):
        self.log.append(("operator", idname))


def test_plotter_panel_and_dialog_draw_every_setting(addon):
    from textart_addon.ui import panels, plotter
    bpy = addon
    _scene(bpy)
    log = []
    panel = type("P", (), {"layout": _Layout(log)})()
    panels.VIEW3D_PT_textart_plotter.draw(panel, bpy.context)
    drawn = [n for k, n in log if k == "prop"]
    assert drawn == [p for p in plotter.PLOTTER_PROPS if p] + ["plotter_format"]
    assert ("operator", "textart.export_plotter") in log
    log.clear()
    plotter.TEXTART_OT_export_plotter.draw(type("O", (), {"layout": _Layout(log)})(), bpy.context)
    assert [n for k, n in log if k == "prop"] == [p for p in plotter.PLOTTER_PROPS if p]
