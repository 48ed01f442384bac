"""Operators: textart.generate, textart.export_svg, textart.export_ps, textart.clear, presets."""
from __future__ import annotations

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import TextArtError


def _has_surfaces(context):
    scene = context.scene
    return any(o.type == 'SURFACE' for o in scene.objects)


def _poll_common(cls, context):
    if context.scene is None or not hasattr(context.scene, "textart"):
        cls.poll_message_set("No scene with TextArt settings")
        return False
    if not _has_surfaces(context):
        cls.poll_message_set("The scene has no NURBS surface object (Add > Surface)")
        return False
    if context.scene.camera is None:
        cls.poll_message_set("The scene has no active camera")
        return False
    return True


def _stats_line(stats):
    secs = stats.get("seconds", {})
    parts = [f"{stats.get('strokes', 0)} strokes"]
    for k in ("glyphs", "curves"):
        if k in stats:
            parts.append(f"{stats[k]} {k}")
    if "total" in secs:
        parts.append(f"{secs['total']:.2f} s")
    return ", ".join(parts)


class TEXTART_OT_generate(bpy.types.Operator):
    """Draw the NURBS surfaces as line art into the "TextArt" collection"""
    bl_idname = "textart.generate"
    bl_label = "Generate TextArt"
    bl_options = {'REGISTER', 'UNDO'}

    run_modal: BoolProperty(name="Modal", default=True, options={'SKIP_SAVE', 'HIDDEN'},
                            description="Run in the background with Esc to cancel when invoked from the UI")

    _timer = None
    _run = None                 # run.BackgroundRun of the modal run

    @classmethod
    def poll(cls, context):
        return _poll_common(cls, context)

    # ---- synchronous (scripts, background mode)
    def execute(self, context):
        from ..blender import run
        settings = context.scene.textart
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            def progress(f, msg=""):
                wm.progress_update(int(100 * max(0.0, min(1.0, float(f)))))
            objs, drawing, stats, job = run.generate(context, settings, progress=progress)
        except TextArtError as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        finally:
            wm.progress_end()
        return self._done(context, settings, objs, stats, job)

    def _done(self, context, settings, objs, stats, job):
        for line in stats.get("skipped", []) or [f"{n}: {r}" for n, r in job.report]:
            self.report({'WARNING'}, f"TextArt: {line}")     # "<object>: skipped: <why>", ...
        line = _stats_line(stats)
        settings.last_stats = line
        if not objs:
            self.report({'WARNING'}, "Nothing visible to draw")
        else:
            self.report({'INFO'}, f"TextArt: {line}")
        return {'FINISHED'}

    # ---- interactive: prepare on the main thread, compute in a thread, Esc cancels
    def invoke(self, context, event):
        if bpy.app.background or not self.run_modal or context.window is None:
            return self.execute(context)
        if self._start(context) != {'RUNNING_MODAL'}:
            return {'CANCELLED'}
        context.window_manager.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def _start(self, context):
        """Prepare the job (main thread) and start the worker (:class:`run.BackgroundRun`)."""
        from ..blender import run
        settings = context.scene.textart
        try:
            job = run.prepare(context, settings)
        except TextArtError as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        self._run = run.BackgroundRun(job).start()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        if context.window is not None:
            self._timer = wm.event_timer_add(0.1, window=context.window)
        if context.workspace is not None:
            context.workspace.status_text_set("TextArt: generating… (Esc to cancel)")
        return {'RUNNING_MODAL'}

    def _cleanup(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        try:
            context.workspace.status_text_set(None)
        except AttributeError:
            pass

    def modal(self, context, event):
        state = self._run.step(event.type)
        if state == 'PASS':
            return {'PASS_THROUGH'}
        if state == 'RUNNING':
            context.window_manager.progress_update(int(100 * self._run.fraction))
            return {'RUNNING_MODAL'}
        self._cleanup(context)
        return self._conclude(context, state)

    def _conclude(self, context, state):
        """The worker has ended in ``state``: report, or write the result objects."""
        bg = self._run
        if state == 'CANCELLED':
            self.report({'WARNING'}, "TextArt cancelled; previous results are kept")
            return {'CANCELLED'}
        if state == 'ERROR':
            self.report({'ERROR'}, bg.error)
            return {'CANCELLED'}
        from ..blender import run
        settings = context.scene.textart
        drawing, stats = bg.result
        try:
            objs = run.finish(context, bg.job, drawing, settings)
        except TextArtError as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        stats["seconds"].update(bg.job.seconds)
        stats["seconds"]["total"] = sum(v for k, v in stats["seconds"].items()
                                        if k in ("convert", "depth", "style", "output"))
        return self._done(context, settings, objs, stats, bg.job)


class _ExportBase:
    bl_options = {'REGISTER'}

    @classmethod
    def poll(cls, context):
        return _poll_common(cls, context)

    def _write(self, context, writer):
        from ..blender import run
        settings = context.scene.textart
        path = bpy.path.abspath(self.filepath)
        if not path or os.path.isdir(path):
            self.report({'ERROR'}, "Choose a file name to export to")
            return {'CANCELLED'}
        try:
            drawing = run.drawing_for_export(context, settings)
            writer(drawing, path)
        except TextArtError as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        except OSError as err:
            self.report({'ERROR'}, f"Cannot write {path}: {err.strerror or err}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"TextArt: wrote {path} ({len(drawing.strokes)} strokes)")
        return {'FINISHED'}


class TEXTART_OT_export_svg(_ExportBase, bpy.types.Operator, ExportHelper):
    """Export the TextArt drawing as SVG (for Inkscape, plotters, print)"""
    bl_idname = "textart.export_svg"
    bl_label = "Export TextArt SVG"
    filename_ext = ".svg"
    filter_glob: StringProperty(default="*.svg", options={'HIDDEN'})

    def execute(self, context):
        from ..core.writers import write_svg
        return self._write(context, write_svg)


class TEXTART_OT_export_ps(_ExportBase, bpy.types.Operator, ExportHelper):
    """Export the TextArt drawing as PostScript (.ps) or EPS (.eps)"""
    bl_idname = "textart.export_ps"
    bl_label = "Export TextArt PostScript"
    filename_ext = ".ps"
    filter_glob: StringProperty(default="*.ps;*.eps", options={'HIDDEN'})

    def execute(self, context):
        from ..core.writers import write_ps
        eps = self.filepath.lower().endswith(".eps")
        return self._write(context, lambda d, p: write_ps(d, p, eps=eps))


class TEXTART_OT_clear(bpy.types.Operator):
    """Delete the objects TextArt made (never your own objects)"""
    bl_idname = "textart.clear"
    bl_label = "Clear TextArt"
    bl_options = {'REGISTER', 'UNDO'}

    style: EnumProperty(name="Style", default='ALL', items=[
        ('ALL', "All", "Results of every style"),
        ('TEXT', "Text", "Only text results"),
        ('HATCH', "Hatching", "Only hatching results"),
    ])

    @classmethod
    def poll(cls, context):
        from ..blender.output import tagged_objects
        if not tagged_objects():
            cls.poll_message_set("There are no TextArt results to clear")
            return False
        return True

    def execute(self, context):
        from ..blender.output import clear_results
        n = clear_results(style=None if self.style == 'ALL' else self.style.lower())
        self.report({'INFO'}, f"TextArt: removed {n} object(s)")
        return {'FINISHED'}


classes = (TEXTART_OT_generate, TEXTART_OT_export_svg, TEXTART_OT_export_ps, TEXTART_OT_clear)
