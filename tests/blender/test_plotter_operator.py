"""'Export for plotter' (textart.export_plotter): pen-path SVG / HPGL from a Blender scene."""
import re

import numpy as np
import pytest

pytest.importorskip("vpype")


@pytest.fixture
def addon(bpy_mod):
    import textart_addon
    if not hasattr(bpy_mod.types.Scene, "textart"):
        textart_addon.register()
    yield bpy_mod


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
    assert bpy.ops.textart.export_plotter(filepath=out, pens="0.2,0.5") == {'FINISHED'}
    doc = vp.read_multilayer_svg(out, quantization=0.1)
    assert 1 <= len(doc.layers) <= 2 and not doc.is_empty()
    text = open(out, encoding="utf-8").read()
    assert set(re.findall(r'fill="([^"]*)"', text)) == {"none"}
    hp = str(tmp_path / "plot.hpgl")
    assert bpy.ops.textart.export_plotter(filepath=hp) == {'FINISHED'}
    assert open(hp).read().startswith("IN;DF;")
    with pytest.raises(RuntimeError):
        bpy.ops.textart.export_plotter(filepath=str(tmp_path / "plot.hpgl"), pens="0.2,x")
