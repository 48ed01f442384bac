"""Operator ``textart.export_plotter``: "Export for plotter" — the TextArt drawing as pen paths
(core/plotter, vpype): SVG with vpype / AxiDraw layers, HPGL or G-code by the file extension,
with the options of the batch CLI's plotter mode (``--pen``/``--pens``, fill, margin, speeds,
one file per pen)."""
from __future__ import annotations

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import TextArtError
from ..core.plotter.options import PlotterOptions as _O

_EXT = {".svg": "svg", ".hpgl": "hpgl", ".plt": "hpgl", ".gcode": "gcode", ".nc": "gcode"}


class TEXTART_OT_export_plotter(bpy.types.Operator, ExportHelper):
    """Export the TextArt drawing for a pen plotter: pen paths of one width per pen, tone as
    passes, optimised with vpype (SVG, HPGL or G-code by the extension)"""
    bl_idname = "textart.export_plotter"
    bl_label = "Export for Plotter"
    bl_options = {'REGISTER'}
    filename_ext = ".svg"
    filter_glob: StringProperty(default="*.svg;*.hpgl;*.plt;*.gcode;*.nc", options={'HIDDEN'})

    pens: StringProperty(name="Pens (mm)", default="0.3",
                         description="Pen width in mm, or several comma-separated (tone bands, one layer each)")
    fill: EnumProperty(name="Fill", default='CONCENTRIC', items=[
        ('CONCENTRIC', "Concentric", "Filled shapes as concentric passes"),
        ('HATCH', "Hatch", "Filled shapes as hatch lines at the pen pitch")])
    margin: FloatProperty(name="Margin (mm)", default=_O.margin, min=0.0, max=1000.0,
                          description="Nothing is drawn closer than this to the page edge")
    tolerance: FloatProperty(name="Tolerance (mm)", default=_O.tolerance, min=1e-4, max=1.0,
                             description="Flattening / offset tolerance")
    speed_down: FloatProperty(name="Pen-down speed (mm/s)", default=_O.speed_down, min=0.001, max=1e5,
                              description="For the time estimate (AxiDraw default)")
    speed_up: FloatProperty(name="Pen-up speed (mm/s)", default=_O.speed_up, min=0.001, max=1e5,
                            description="For the time estimate (AxiDraw default)")
    lift_time: FloatProperty(name="Lift time (s)", default=_O.lift_time, min=0.0, max=60.0,
                             description="Seconds per pen lift and per pen lower")
    split: BoolProperty(name="One file per pen", default=False,
                        description="Write NAME_pen1.ext, NAME_pen2.ext, ... (one layer each)")
    optimize: BoolProperty(name="Optimise travel", default=True,
                           description="vpype linemerge, reloop, linesort (2-opt where it pays)")
    hpgl_device: StringProperty(name="HPGL device", default=_O.hpgl_device)
    gcode_profile: StringProperty(name="G-code profile", default=_O.gcode_profile)

    @classmethod
    def poll(cls, context):
        from .operators import _poll_common
        return _poll_common(cls, context)

    def plotter_options(self):
        from ..core.plotter import parse_pens
        return _O(pens=parse_pens(self.pens), fill=self.fill.lower(), margin=self.margin,
                  tolerance=self.tolerance, speed_down=self.speed_down, speed_up=self.speed_up,
                  lift_time=self.lift_time, split=self.split, optimize=self.optimize,
                  hpgl_device=self.hpgl_device, gcode_profile=self.gcode_profile).validated()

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
            opts = self.plotter_options()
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
