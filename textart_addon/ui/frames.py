"""Render Frames: the scene's frame range as SVG / PostScript / PNG files on local Dask workers.

The operator saves a copy of the open file for the workers, builds the batch CLI's arguments from
the panel's settings (:func:`cli_arguments`) and runs the same job as ``--frames A-B --workers N``
(:class:`textart_addon.farm.job.FrameJob`): one worker process per core renders one frame per
task.  Run from the UI it is modal: progress in the status bar (``wm.progress_*``) and the header,
Esc cancels (the workers are stopped; finished frames stay on disk).  From a script or in
background mode it runs to the end (``execute``).
"""
from __future__ import annotations

import os
import tempfile

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty

__all__ = ["TEXTART_OT_render_frames", "VIEW3D_PT_textart_frames", "classes", "cli_arguments"]

_KINDS = {".svg": "--svg", ".ps": "--ps", ".eps": "--ps", ".png": "--png"}


def cli_arguments(settings, out_path):
    """Batch CLI arguments (a list of str) for the panel ``settings`` writing ``out_path``
    (``####`` = frame).  The settings the CLI has are passed; the rest keep the CLI defaults."""
    s = settings
    ext = os.path.splitext(out_path)[1].lower()
    if ext not in _KINDS:
        from ..core.errors import InputError
        raise InputError(f"the output must end in .svg, .ps, .eps or .png, got {out_path!r}")
    argv = [_KINDS[ext], out_path, "--style", s.style.lower(), "--shader", s.shader,
            "--seed", str(int(s.seed)), "--visibility", s.visibility.lower(),
            "--resolution", str(int(s.resolution))]
    if s.style == 'TEXT':
        if s.lines > 0:
            argv += ["--lines", str(int(s.lines))]
        elif s.line_height > 0:
            argv += ["--line-height", repr(float(s.line_height))]
        if s.font_path:
            argv += ["--font", bpy.path.abspath(s.font_path)]
        if s.text_source == 'STRING' and s.text.strip():
            argv += ["--text", s.text]
        elif s.text_source == 'DATABLOCK' and s.text_block is not None:
            argv += ["--text", s.text_block.as_string()]
        argv += ["--frame-layout", getattr(s, "frame_layout", 'FIRST').lower()]  # pinned / per-frame
    else:
        argv += ["--density", repr(float(s.density))]
    if s.negative:
        argv.append("--negative")
    if s.outline:
        argv += ["--outline", "--outline-width", repr(float(s.outline_width))]
    return argv


def _frames_text(op, scene):
    a = op.frame_start if op.frame_start >= 0 else scene.frame_start
    b = op.frame_end if op.frame_end >= 0 else scene.frame_end
    return f"{a}-{b}" if b > a else str(a)


class TEXTART_OT_render_frames(bpy.types.Operator):
    """Render the frame range to numbered files on local worker processes (Esc cancels)"""
    bl_idname = "textart.render_frames"
    bl_label = "Render Frames"
    bl_options = {'REGISTER'}

    filepath: StringProperty(name="Output", subtype='FILE_PATH', default="//textart/frame_####.svg",
                             description="Files to write; #### is the frame number; .svg, .ps, "
                                         ".eps or .png")
    workers: IntProperty(name="Workers", default=0, min=0, max=64,
                         description="Worker processes (0: one per core)")
    frame_start: IntProperty(name="Start", default=-1, min=-1,
                             description="First frame (-1: the scene's start)")
    frame_end: IntProperty(name="End", default=-1, min=-1,
                           description="Last frame (-1: the scene's end)")
    resume: BoolProperty(name="Resume", default=False,
                         description="Skip frames whose files exist and are complete")

    _job = None
    _timer = None
    last_summary = None          # the summary dict of the last job (scripts, tests)

    @classmethod
    def poll(cls, context):
        return context.scene is not None and cls._job is None

    # -------------------------------------------------------------- set-up
    def _start(self, context):
        from ..cli.command import build_parser
        from ..core.pipeline import parse_frames
        from ..farm.job import FrameJob
        from ..farm.options import FarmOptions
        from ..farm.cli import _check
        scene = context.scene
        out = bpy.path.abspath(self.filepath)
        if "#" not in out:
            root, ext = os.path.splitext(out)
            out = root + "_####" + ext
        os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
        fd, blend = tempfile.mkstemp(prefix="textart-frames-", suffix=".blend")
        os.close(fd)
        self._blend = blend
        bpy.ops.wm.save_as_mainfile(filepath=blend, copy=True, check_existing=False)
        argv = ["--blend", blend, "--frames", _frames_text(self, scene)]
        argv += cli_arguments(scene.textart, out)
        args = build_parser().parse_args(argv)
        frames = parse_frames(args.frames)
        _check(args, frames)
        opts = FarmOptions(workers=self.workers or None, resume=self.resume)
        job = FrameJob(args, frames, args.style, opts)
        job.start()
        return job

    def _finish(self, context, job):
        job.close()
        s = job.summary()
        type(self).last_summary = s
        for p in (self._blend, self._blend + "1"):
            try:
                os.unlink(p)
            except OSError:
                pass
        n_ok, n_fail = len(s["rendered"]), len([f for f, e in s["failed"].items() if e != "cancelled"])
        msg = (f"TextArt frames: {n_ok} rendered, {len(s['skipped'])} skipped"
               + (f", {n_fail} failed" if n_fail else "") + (" (cancelled)" if s["cancelled"] else "")
               + f", {s['seconds'].get('total', 0.0):.1f} s")
        if n_fail:
            from ..farm.cli import failure_message
            bad = {int(f): e for f, e in s["failed"].items() if e != "cancelled"}
            self.report({'WARNING'}, msg + ": " + failure_message(bad))
        else:
            self.report({'INFO'}, msg)
        context.scene.textart.last_stats = msg
        return s

    def _fail(self, e):
        from ..core.errors import TextArtError
        if isinstance(e, (TextArtError, OSError, RuntimeError)):
            self.report({'ERROR'}, " ".join(str(e).split()))
            return {'CANCELLED'}
        raise e

    # -------------------------------------------------------------- blocking
    def execute(self, context):
        try:
            job = self._start(context)
        except Exception as e:              # noqa: BLE001 - one report, not a traceback
            return self._fail(e)
        try:
            job.wait()
        except KeyboardInterrupt:
            job.cancel()
        type(self).last_summary = self._finish(context, job)
        return {'FINISHED'}

    # -------------------------------------------------------------- modal
    def invoke(self, context, event):
        if context.window_manager is None or not context.window_manager.windows:
            return self.execute(context)
        try:
            job = self._start(context)
        except Exception as e:              # noqa: BLE001
            return self._fail(e)
        cls = type(self)
        cls._job = job
        wm = context.window_manager
        wm.progress_begin(0, max(1, job.total))
        self._timer = wm.event_timer_add(0.25, window=context.window)
        wm.modal_handler_add(self)
        self._header(context, job)
        return {'RUNNING_MODAL'}

    def _header(self, context, job):
        if context.area is not None:
            context.area.header_text_set(f"TextArt frames: {job.finished}/{job.total} (Esc cancels)")

    def _end_modal(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        if context.area is not None:
            context.area.header_text_set(None)
        job, type(self)._job = type(self)._job, None
        return job

    def modal(self, context, event):
        job = type(self)._job
        if event.type == 'ESC':
            job.cancel()
            self._finish(context, self._end_modal(context))
            return {'CANCELLED'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        job.poll(0.0)
        context.window_manager.progress_update(job.finished)
        self._header(context, job)
        if job.done:
            self._finish(context, self._end_modal(context))
            return {'FINISHED'}
        return {'RUNNING_MODAL'}

    def cancel(self, context):              # Blender closes the window / file
        job = type(self)._job
        if job is not None:
            job.cancel()
            self._end_modal(context)


class VIEW3D_PT_textart_frames(bpy.types.Panel):
    bl_label = "Frames"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "TextArt"
    bl_parent_id = "VIEW3D_PT_textart"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        sc = context.scene
        col = self.layout.column(align=True)
        col.label(text=f"Frames {sc.frame_start}-{sc.frame_end}, one process per core")
        col.operator(TEXTART_OT_render_frames.bl_idname, icon='RENDER_ANIMATION')


classes = (TEXTART_OT_render_frames, VIEW3D_PT_textart_frames)
