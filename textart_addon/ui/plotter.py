"""Operator ``textart.export_plotter``: "Export for plotter" — the TextArt drawing as pen paths
(core/plotter, vpype): SVG with vpype / AxiDraw layers, HPGL or G-code by the file extension.
Its options are the scene's plotter settings (``scene.textart.plotter_*``, generated from
:class:`~..core.plotter.options.PlotterOptions` like the batch CLI's ``--pen``/``--pens``,
fill, margin, speeds, one file per pen): the panel's Plotter section and this dialog show them."""
from __future__ import annotations

import os

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import TextArtError

_EXT = {".svg": "svg", ".hpgl": "hpgl", ".plt": "hpgl", ".gcode": "gcode", ".nc": "gcode"}
_FORMAT_EXT = {'SVG': ".svg", 'HPGL': ".hpgl", 'GCODE': ".gcode"}
#: the plotter settings in the panel / dialog, in order (None: a separator)
PLOTTER_PROPS = ("plotter_pen", "plotter_pens", "plotter_fill", "plotter_hatch_angle", None,
                 "plotter_margin", "plotter_tolerance", "plotter_optimize", "plotter_split", None,
                 "plotter_speed_down", "plotter_speed_up", "plotter_lift_time", None,
                 "plotter_hpgl_device", "plotter_hpgl_page", "plotter_gcode_profile")


def draw_plotter_settings(layout, s):
    """The plotter settings of ``s`` (scene.textart) into ``layout`` (panel and dialog)."""
    layout.use_property_split = True
    col = layout.column()
    for prop in PLOTTER_PROPS:
        if prop is None:
            col = layout.column()
            continue
        row = col.row()
        if prop == "plotter_pen":
            row.active = not s.plotter_pens.strip()
        elif prop == "plotter_hatch_angle":
            row.active = s.plotter_fill == 'HATCH'
        row.prop(s, prop)


class TEXTART_OT_export_plotter(bpy.types.Operator, ExportHelper):
    """Export the TextArt drawing for a pen plotter: pen paths of one width per pen, tone as
    passes, optimised with vpype (SVG, HPGL or G-code by the extension)"""
    bl_idname = "textart.export_plotter"
    bl_label = "Export for Plotter"
    bl_options = {'REGISTER'}
    filename_ext = ".svg"
    filter_glob: StringProperty(default="*.svg;*.hpgl;*.plt;*.gcode;*.nc", options={'HIDDEN'})

    def invoke(self, context, event):
        self.filename_ext = _FORMAT_EXT.get(context.scene.textart.plotter_format, ".svg")
        return ExportHelper.invoke(self, context, event)

    def check(self, context):
        return False             # keep the extension the user typed (it picks the format)

    def draw(self, context):
        draw_plotter_settings(self.layout, context.scene.textart)

    @classmethod
    def poll(cls, context):
        from .operators import _poll_common
        return _poll_common(cls, context)

    def execute(self, context):
        from ..blender import run
        from ..core.plotter import plot, write_plot
        path = bpy.path.abspath(self.filepath)
        kind = _EXT.get(os.path.splitext(path)[1].lower())
        if not path or os.path.isdir(path):
            self.report({'ERROR'}, "Choose a file name to export to")
            return {'CANCELLED'}
        if kind is None:
            self.report({'ERROR'}, "The file name must end in .svg, .hpgl/.plt or .gcode/.nc")
            return {'CANCELLED'}
        try:
            from .properties import plotter_options
            opts = plotter_options(context.scene.textart)
            drawing = run.drawing_for_export(context, context.scene.textart)
            res = plot(drawing, opts)
            files = write_plot(res, **{kind: path})
        except TextArtError as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        except OSError as err:
            self.report({'ERROR'}, f"Cannot write {path}: {err.strerror or err}")
            return {'CANCELLED'}
        a = res.stats["after"]
        self.report({'INFO'}, f"TextArt: wrote {', '.join(files)} ({len(res.layers)} pen layer(s), "
                              f"pen down {a['pen_down_mm'] / 1000:.1f} m, pen up {a['pen_up_mm'] / 1000:.1f} m, "
                              f"~{a['time_s'] / 60:.0f} min)")
        return {'FINISHED'}


def _menu(self, context):
    self.layout.operator(TEXTART_OT_export_plotter.bl_idname, text="TextArt for Plotter (.svg/.hpgl/.gcode)")


def register_menu():
    bpy.types.TOPBAR_MT_file_export.append(_menu)


def unregister_menu():
    bpy.types.TOPBAR_MT_file_export.remove(_menu)


classes = (TEXTART_OT_export_plotter,)
