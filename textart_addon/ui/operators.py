"""Operators: textart.generate, textart.export_svg, textart.export_ps, textart.clear, presets."""
from __future__ import annotations

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import TextArtError


_SURFACE_CACHE = {}       # scene pointer -> (len(bpy.data.objects), has drawable objects)


def _scan_surfaces(scene):
    """One pass over the scene's objects: is there a SURFACE or MESH object (drawn through its
    UV map) or a collection instance?"""
    return any(o.type in ('SURFACE', 'MESH') or (o.type == 'EMPTY' and o.instance_collection is not None)
               for o in scene.objects)


def _has_surfaces(context):
    """Cached :func:`_scan_surfaces`: poll runs on every redraw, so the scene is scanned only
    after a depsgraph update (:func:`invalidate_poll_cache`) or when the object count changed."""
    scene = context.scene
    key = scene.as_pointer()
    n = len(bpy.data.objects)
    got = _SURFACE_CACHE.get(key)
    if got is None or got[0] != n:
        got = (n, _scan_surfaces(scene))
        _SURFACE_CACHE[key] = got
    return got[1]


@bpy.app.handlers.persistent
def invalidate_poll_cache(*_args):
    """depsgraph_update_post / load_post handler: objects may have been added or removed."""
    _SURFACE_CACHE.clear()


def _poll_common(cls, context):
    if context.scene is None or not hasattr(context.scene, "textart"):
        cls.poll_message_set("No scene with TextArt settings")
        return False
    if TEXTART_OT_generate.running:
        cls.poll_message_set("TextArt is generating; wait or press Esc to cancel it")
        return False
    if not _has_surfaces(context):
        cls.poll_message_set("The scene has no NURBS surface or mesh object (Add > Surface, Add > Mesh)")
        return False
    if context.scene.camera is None:
        cls.poll_message_set("The scene has no active camera")
        return False
    return True


def _warnings(stats, job=None):
    """Warnings worth showing the user: the scene's (no light: a default light is used) and
    the style's (missing glyphs, words too wide), each once."""
    out = []
    meta = getattr(getattr(job, "scene", None), "meta", None) or {}
    for w in list(meta.get("warnings", [])) + list(stats.get("warnings", [])):
        if w not in out:
            out.append(str(w))
    return out


def _stats_line(stats):
    secs = stats.get("seconds", {})
    parts = [f"{stats.get('strokes', 0)} strokes"]
    for k in ("glyphs", "curves"):
        if k in stats:
            parts.append(f"{stats[k]} {k}")
    if "total" in secs:
        parts.append(f"{secs['total']:.2f} s")
    if stats.get("layout") == "pinned":
        parts.append("pinned layout")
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
    running = False             # class-wide: a modal Generate is under way (no second one)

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
        warns = _warnings(stats, job)
        for w in warns:                                      # no light, missing glyphs, ...
            self.report({'WARNING'}, f"TextArt: {w}")
        line = _stats_line(stats)
        if warns:
            line = f"{line} | {len(warns)} warning(s): {warns[0]}"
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
        if TEXTART_OT_generate.running:
            self.report({'WARNING'}, "TextArt is already generating (Esc cancels it)")
            return {'CANCELLED'}
        settings = context.scene.textart
        try:
            job = run.prepare(context, settings)
        except TextArtError as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        self._run = run.BackgroundRun(job).start()
        TEXTART_OT_generate.running = True
        wm = context.window_manager
        wm.progress_begin(0, 100)
        if context.window is not None:
            self._timer = wm.event_timer_add(0.1, window=context.window)
        if context.workspace is not None:
            context.workspace.status_text_set("TextArt: generating… (Esc to cancel)")
        return {'RUNNING_MODAL'}

    def _cleanup(self, context):
        TEXTART_OT_generate.running = False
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
                                        if k in ("convert", "depth", "style", "output", "evaluate"))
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

    def check(self, context):
        """Keep a typed ``.eps`` (ExportHelper would turn ``drawing.eps`` into ``drawing.ps``)."""
        if self.filepath.lower().endswith(".eps"):
            return False
        return ExportHelper.check(self, context)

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
        from ..blender.output import COLLECTION, TAG_SOURCE
        coll = bpy.data.collections.get(COLLECTION)       # only TextArt's own collection is looked at
        if coll is None or not any(TAG_SOURCE in o.keys() for o in coll.objects):
            cls.poll_message_set("There are no TextArt results to clear")
            return False
        return True

    def execute(self, context):
        from ..blender.output import clear_results
        n = clear_results(style=None if self.style == 'ALL' else self.style.lower())
        self.report({'INFO'}, f"TextArt: removed {n} object(s)")
        return {'FINISHED'}


class TEXTART_OT_relayout(bpy.types.Operator):
    """Forget the pinned text layout: the next Generate lays the text out anew (and pins that)"""
    bl_idname = "textart.relayout"
    bl_label = "Re-layout Text"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        from ..blender.run import PIN_KEY
        if PIN_KEY not in context.scene.keys():
            cls.poll_message_set("No text layout is pinned")
            return False
        return True

    def execute(self, context):
        from ..blender.run import unpin_layout
        unpin_layout(context.scene)
        self.report({'INFO'}, "TextArt: the next Generate lays the text out anew")
        return {'FINISHED'}


def menu_export(self, context):
    """File > Export entries."""
    self.layout.operator(TEXTART_OT_export_svg.bl_idname, text="TextArt SVG (.svg)")
    self.layout.operator(TEXTART_OT_export_ps.bl_idname, text="TextArt PostScript (.ps/.eps)")


classes = (TEXTART_OT_generate, TEXTART_OT_export_svg, TEXTART_OT_export_ps, TEXTART_OT_clear,
           TEXTART_OT_relayout)
