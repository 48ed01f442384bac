"""Gallery of the mesh surface kind (issue 10): docs/img/mesh_*.png.

Suzanne (subdivided, its UVs) in both styles and a lit UV sphere from the core's built-in
meshes; a text plane bent by a Simple Deform modifier and a subdivided cube from Blender scenes
(bpy module: MESH objects read as their evaluated meshes, blender/mesh.py).

    .venv/bin/python scripts/mesh_gallery.py [OUT_DIR]
"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


def _core(out):
    from textart_addon.core.pipeline import build_scene
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.styles.hatch.render import render_hatch
    from textart_addon.core.writers.png import write_png
    sc = build_scene(model="suzanne", view=(0.35, -1.0, 0.35))
    write_png(render_text(sc, lines=40)[0], os.path.join(out, "mesh_suzanne_text.png"), dpi=60)
    write_png(render_hatch(sc, density=0.004)[0], os.path.join(out, "mesh_suzanne_hatch.png"), dpi=60)
    sc = build_scene(model="uvsphere", view=(0.3, -1.0, 0.4), light=(-1, -0.6, 0.8))
    write_png(render_text(sc, lines=24)[0], os.path.join(out, "mesh_uvsphere_text.png"), dpi=60)


def _blender(out):
    import bpy
    import numpy as np
    from textart_addon.blender import convert
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.styles.hatch.render import render_hatch
    from textart_addon.core.writers.png import write_png

    def shoot(name, style, view=None, **kw):
        bpy.ops.object.camera_add(location=(0.0, -7.0, 4.0), rotation=(np.radians(60), 0, 0))
        bpy.context.scene.camera = bpy.context.active_object
        bpy.ops.object.light_add(type='SUN', location=(3, -3, 5), rotation=(0.6, 0.3, 0.4))
        scene, _ = convert.scene_from_context(bpy.context, view=view)
        d = (render_text if style == "text" else render_hatch)(scene, **kw)[0]
        write_png(d, os.path.join(out, name), dpi=60)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=60, y_subdivisions=12, size=2.0)
    o = bpy.context.active_object
    o.scale = (2.0, 0.5, 1.0)
    o.rotation_euler = (np.radians(90), 0.0, 0.0)              # standing: the plane in local XZ
    bpy.ops.object.transform_apply(rotation=True, scale=True)
    m = o.modifiers.new("bend", "SIMPLE_DEFORM")       # bends x around z: out of the plane
    m.deform_method, m.angle, m.deform_axis = 'BEND', np.radians(150), 'Z'
    shoot("mesh_bent_plane_text.png", "text", view=(1.0, -0.8, 0.5), lines=8, text="A text plane bent by a Simple "
          "Deform modifier: the evaluated mesh and its UV map carry the text.")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_cube_add(size=2.0)
    o = bpy.context.active_object
    m = o.modifiers.new("sub", "SUBSURF")
    m.levels = 2
    bpy.ops.object.shade_smooth()
    shoot("mesh_subdivided_cube_hatch.png", "hatch", density=0.004, direction="uv")


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(HERE), "docs", "img")
    os.makedirs(out, exist_ok=True)
    _core(out)
    try:
        import bpy  # noqa: F401
    except ImportError:
        print("bpy not installed: the Blender pictures are skipped")
    else:
        _blender(out)
    print("written to", out)
