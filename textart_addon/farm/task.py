"""Worker side of the frame farm: one Dask task renders one frame through the serial CLI's own
code path (:func:`textart_addon.cli.command.run` with ``--frames F``), in a worker process that
imports bpy and keeps the .blend open between its tasks.  Outputs are written by the CLI's
writers (temporary file + rename), so a worker killed mid-frame leaves no partial output."""
from __future__ import annotations

import copy
import os
import sys
import time

__all__ = ["render_frame", "render_after_layout", "layout_of", "prefetch_depth", "warm_up",
           "open_session"]

# the farm's own flags are cleared in the per-frame arguments (a task never starts a farm)
FARM_FLAGS = ("workers", "scheduler", "resume", "retries", "connect_timeout")

_open = {"key": None}          # the .blend this worker process has open: (path, mtime, size)


def _file_key(path):
    st = os.stat(path)
    return (os.path.abspath(path), st.st_mtime_ns, st.st_size)


def open_session(path):
    """Open ``path`` in this process's Blender unless it is open already (same file, unchanged);
    returns the seconds spent (0 when reused)."""
    t = time.perf_counter()
    from ..core.errors import InputError
    try:
        key = _file_key(path)
    except OSError as e:
        raise InputError(f"the worker cannot read blend file {path}: {e.strerror or e}") from None
    if _open["key"] == key:
        return 0.0
    _open["key"] = None
    _prefetched().clear()
    _drop_blender_script_paths()
    try:
        import bpy  # noqa: F401
    except ImportError as e:
        raise InputError(f"the worker has no bpy module ({e}); install bpy==the project's "
                         f"version in the workers' Python") from None
    from ..blender.convert import open_blend
    open_blend(path)
    _open["key"] = key
    return time.perf_counter() - t


def _drop_blender_script_paths():
    """A worker spawned by a process that had imported bpy inherits its ``sys.path``, where
    Blender's ``bpy/5.0/scripts/modules`` (the Python half of bpy, needing ``_bpy``) would shadow
    the bpy module itself (``bpy/__init__.so``); those entries are dropped until bpy is imported
    (it adds them again)."""
    if "bpy" in sys.modules:
        return
    import glob
    pkgs = [os.path.join(os.path.abspath(p), "bpy") + os.sep for p in sys.path
            if p and any(glob.glob(os.path.join(glob.escape(p), "bpy", "__init__*" + ext))
                         for ext in (".so", ".pyd"))]
    sys.path[:] = [p for p in sys.path
                   if not any(os.path.abspath(p or ".").startswith(w) for w in pkgs)]


def quiet_stdout():
    """Blender's C code prints progress ('Read blend', 'Saved: ...exr') on file descriptor 1; a
    worker keeps it off its standard output while it opens and renders (the CLI's own guard)."""
    from ..cli.report import quiet_stdout as quiet
    return quiet()


def frame_arguments(args, frame, layout=None, outputs=True):
    """The CLI arguments of one frame: ``args`` with ``--frames F``, the open file as the scene,
    no farm flags, the shared ``layout`` fields (e.g. ``line_height``); ``outputs=False``: no
    files (layout only)."""
    a = copy.copy(args)
    for k in FARM_FLAGS:
        if hasattr(a, k):
            setattr(a, k, None)
    a.frames, a.blend, a.stats, a.save = str(int(frame)), None, None, None
    a.want_layout = layout is None         # the layout frame returns its pinned text layout
    for k, v in (layout or {}).items():
        setattr(a, k, v)
    if not outputs:
        a.svg = a.ps = a.png = None
        a.stats = os.devnull
    return a


def _worker_name():
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return None


def render_frame(args, blend, frame, layout=None, outputs=True):
    """Render ``frame`` of ``blend`` as the serial CLI would (with ``layout`` fixed); returns
    ``{"frame", "ok", "error", "stats", "seconds": {"open", "run", "task"}, "pid", "worker"}``.
    Errors are returned (``ok`` False, one-line ``error``), not raised: a frame that fails is not
    retried; only a worker that dies is (by the scheduler)."""
    t0, c0, th0 = time.perf_counter(), time.process_time(), time.thread_time()
    e0 = time.time()
    rec = {"frame": int(frame), "ok": False, "error": None, "stats": None, "pid": os.getpid(),
           "worker": _worker_name(), "seconds": {}}
    try:
        with quiet_stdout():
            rec["seconds"]["open"] = open_session(blend)
            t = time.perf_counter()
            from ..cli.command import run
            n_pre = len(_prefetched())
            rec["stats"] = run(frame_arguments(args, frame, layout, outputs), in_blender=True)
            rec["depth_prefetched"] = len(_prefetched()) < n_pre
            rec["seconds"]["run"] = time.perf_counter() - t
        rec["ok"] = True
    except Exception as e:                 # noqa: BLE001 - every failure becomes the frame's error
        _open["key"] = None                # reopen the file for the next frame
        rec["error"] = _one_line(e)
        rec["error_type"] = type(e).__name__
    rec["seconds"]["task"] = time.perf_counter() - t0
    rec["at"] = [e0, time.time()]          # wall clock (epoch s): when it ran on its worker
    rec["cpu"] = {"process": time.process_time() - c0, "thread": time.thread_time() - th0}
    return rec


def layout_of(rec):
    """The layout a layout frame's record (:func:`render_frame`) fixes for the other frames:
    ``{"line_height": ..., "pinned_layout": bytes}`` (the pinned glyphs with ``--frame-layout
    first``), or None when that frame failed."""
    st = (rec.get("stats") or {}) if rec and rec.get("ok") else {}
    if st.get("line_height") is None:
        return None
    lay = {"line_height": float(st["line_height"])}
    if st.get("pinned_layout") is not None:
        lay["pinned_layout"] = st["pinned_layout"]
    return lay


def render_after_layout(args, blend, frame, layout_rec):
    """:func:`render_frame` with the layout of the layout frame's record ``layout_rec`` (a Dask
    dependency: this task starts when that frame is done).  When that frame failed: nothing
    rendered, ``{"no_layout": True}`` (the client lays out from the next frame)."""
    lay = layout_of(layout_rec)
    if lay is None:
        return {"frame": int(frame), "ok": False, "no_layout": True, "error": None,
                "pid": os.getpid(), "worker": _worker_name(), "seconds": {}}
    return render_frame(args, blend, frame, lay, True)


class _DepthReady(Exception):
    """Raised by the prefetch hook to stop the CLI right after the frame's depth pass."""


def _prefetched():
    if "bpy" not in sys.modules:
        return {}
    from ..blender.batch import PREFETCHED
    return PREFETCHED


def prefetch_depth(args, blend, frame):
    """Render ``frame``'s depth pass ahead of the frame (while the layout frame renders on
    another worker) and keep it in this process for the frame's task: the serial CLI's own path
    up to its depth pass (:meth:`~textart_addon.blender.batch.BlendSession.depth_map`), then
    stopped.  Returns ``{"frame", "ok", "seconds", "worker", "pid"}``; errors are left to the
    frame's own task (``ok`` False)."""
    t0, e0 = time.perf_counter(), time.time()
    rec = {"frame": int(frame), "ok": False, "pid": os.getpid(), "worker": _worker_name()}
    try:
        with quiet_stdout():
            open_session(blend)
            from ..blender import batch
            from ..cli.command import run

            def stop(key, dm):
                batch.PREFETCHED[key] = dm
                raise _DepthReady
            batch.ON_DEPTH.append(stop)
            try:
                run(frame_arguments(args, frame, None, False), in_blender=True)
            except _DepthReady:
                rec["ok"] = True
            finally:
                batch.ON_DEPTH.remove(stop)
    except Exception as e:                 # noqa: BLE001 - the frame's task will report it
        _open["key"] = None                # reopen: the scene is left at a frame that failed
        rec["error"] = _one_line(e)
    rec["seconds"] = time.perf_counter() - t0
    rec["at"] = [e0, time.time()]
    return rec


def warm_up(blend, args=None):
    """Import bpy, open ``blend``, import the pipeline and load the font ahead of this worker's
    first frame; returns seconds or the error text (the frames report errors themselves)."""
    t = time.perf_counter()
    try:
        with quiet_stdout():
            open_session(blend)
            from ..cli import command  # noqa: F401
            from ..core.styles.text.font import load_font
            from ..blender import depth  # noqa: F401
            if args is None or getattr(args, "style", None) in (None, "text"):
                load_font(getattr(args, "font", None))
        return time.perf_counter() - t
    except Exception as e:                 # noqa: BLE001
        _open["key"] = None
        return _one_line(e)


def _one_line(e):
    s = " ".join(str(e).split()).rstrip(".")
    return s or type(e).__name__
