"""The batch command line (``scripts/textart_batch.py``): argparse flags -> options -> the core
pipeline (:mod:`textart_addon.core.pipeline`) -> files + stats; ``--blend`` through the Blender
adapter (:mod:`textart_addon.blender.batch`).  The engine knows nothing of argparse."""
from __future__ import annotations

import argparse
import os
import sys
import time


from ..core.errors import TextArtError, InputError
from .inputs import check_files
from .report import quiet_stdout, user_warnings
from ..core.options import PageOptions, OutputOptions, OutlineOptions
from ..core.pipeline import (VISIBILITY_METHODS, BLENDER_DEPTH_RESOLUTION, build_scene, render,
                             add_outline, write_temporaries, commit_temporaries,
                             discard_temporaries, resolve_page, parse_frames, frame_path)
from ..core.styles import STYLES, get_style
from .flags import add_option_flags, flag_values, opt_values


def parse_opts(items, style):
    """``--opt key=value`` list -> ``{field: value}`` typed by the style's options class."""
    return opt_values(items, get_style(style).options)


def _zoomed(scene, page):
    """The scene seen through the ``--zoom`` / ``--zoom-center`` close-up camera (exact crop)."""
    if page.zoom is None and page.zoom_center is None:
        return scene
    from dataclasses import replace
    from ..core.styles.text.render import zoomed_camera
    return replace(scene, camera=zoomed_camera(scene.camera, 1.0 if page.zoom is None else page.zoom,
                                               page.zoom_center))


# ---------------------------------------------------------------------------- CLI
class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise InputError(message[:1].upper() + message[1:] + ("" if message.endswith(".") else "."))


def build_parser():
    """The batch CLI's parser: the source / style / --opt flags written here, every option flag
    generated from the typed options (:mod:`textart_addon.cli.flags`)."""
    ap = _Parser(prog="textart_batch.py",
                 description="Render NURBS surfaces as half-toned text or hatching (SVG / PS / PNG).")
    src = ap.add_argument_group("scene")
    src.add_argument("--model", help="built-in model: teapot, sphere, torus, pawn, glass, cones, table")
    src.add_argument("--blend", metavar="FILE", help="a .blend file (needs bpy); every visible SURFACE object")
    src.add_argument("--mesh", metavar="FILE",
                     help="a mesh file (OBJ, PLY, STL, glTF/GLB, FBX, USD; needs bpy): drawn on its UV islands")
    src.add_argument("--frames", metavar="RANGE",
                     help="with a Blender scene: render frames (5, 1-24, 1-10:2); '####' in output paths = frame")
    src.add_argument("--save", metavar="OUT.blend",
                     help="with a Blender scene: save a copy with the result curves in a 'TextArt' collection")
    sty = ap.add_argument_group("style")
    sty.add_argument("--style", default=None,
                     help=" | ".join(STYLES) + " (default: text if available)")
    sty.add_argument("--text-file", metavar="FILE", help="read the text from a UTF-8 file")
    sty.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                     help="any option of the style by its name (repeatable), typed and checked "
                          "like the flags")
    groups = add_option_flags(ap, {"scene": src, "style": sty})
    groups["output"].add_argument("--max-input-mb", type=float, default=None, metavar="MIB",
                                  help="largest input file read, in MiB (default: text 16, font 64, "
                                       "scene/mesh 4096)")
    from .shadows import add_arguments as _shadow_flags
    _shadow_flags(ap)
    return ap


def _default_style():
    for s in ("text", "hatch", "boundary"):
        try:
            get_style(s).entry()
            return s
        except TextArtError:
            continue
    return "boundary"


def _check_frame_paths(args, out, frames):
    """With several frames every output path needs '####' for the frame number."""
    if frames is not None and len(frames) > 1:
        for flag, p in (("svg", out.svg), ("ps", out.ps), ("png", out.png),
                        ("hpgl", getattr(args, "hpgl", None)), ("gcode", getattr(args, "gcode", None))):
            if p and "#" not in p:
                ext = os.path.splitext(p)[1] or "." + flag
                raise InputError(f"--frames {args.frames} renders {len(frames)} frames: put #### in the "
                                 f"--{flag} path for the frame number (e.g. out_####{ext}).")


def style_options(args, style, page, text=None):
    """The style's options object from its flags, the text (``--text`` / ``--text-file``) and
    ``--opt`` (validated once, by the options class)."""
    cls = style.options
    kw = flag_values(args, cls)
    if text is not None and "text" in cls.specs():
        kw["text"] = text
    kw.update(opt_values(args.opt, cls))
    pinned = getattr(args, "pinned_layout", None)       # a farm's frame task: the first frame's
    if pinned is not None and "pinned_layout" in cls.specs():
        kw["pinned_layout"] = pinned                    # layout (PinnedLayout or its bytes)
    if page.resolution is not None and "zbuffer_resolution" in cls.specs():
        kw.setdefault("zbuffer_resolution", page.resolution)
    return cls.from_kwargs(**kw)


def run(args, in_blender=False):
    """Execute parsed CLI args; returns the stats dict.  Raises TextArtError on bad input."""
    t_start = time.perf_counter()
    if args.blend and (args.model or getattr(args, "mesh", None)):
        raise InputError("give --blend alone (not with --model or --mesh).")
    blend_mode = bool(args.blend) or (in_blender and not args.model)
    if (args.frames or args.save) and not blend_mode:
        flag = "--frames" if args.frames else "--save"
        raise InputError(f"{flag} needs a Blender scene (--blend FILE, or run inside Blender).")
    out = OutputOptions.from_kwargs(**flag_values(args, OutputOptions))
    from . import plotter as _plotter
    popts = _plotter.options(args)
    if not (out.svg or out.ps or out.png or out.stats or popts.enabled or (blend_mode and args.save)):
        raise InputError("no output requested: give --svg, --ps, --png or --stats"
                         + (" or --save." if blend_mode else "."))
    page = PageOptions.from_kwargs(**flag_values(args, PageOptions))
    outline = OutlineOptions.from_kwargs(**flag_values(args, OutlineOptions))
    if getattr(args, "text", None) and getattr(args, "text_file", None):
        raise InputError("give either --text or --text-file, not both.")
    vis = page.visibility
    if vis in ("cycles", "bvh") and not blend_mode:
        raise InputError(f"--visibility {vis} needs a Blender scene (--blend FILE, or run inside Blender); "
                         f"built-in models use --visibility zbuffer.")
    if vis in ("cycles", "bvh") and page.view is not None:
        raise InputError(f"--visibility {vis} renders from the scene camera, which --view replaces; "
                         f"use --visibility zbuffer with --view.")
    style = get_style(args.style or _default_style())
    style.entry()                               # fails early when the style is not available
    frames = parse_frames(args.frames) if args.frames else None
    _check_frame_paths(args, out, frames)
    text = check_files(args, frames)           # inputs readable, outputs clobber nothing
    options = style_options(args, style, page, text)
    if popts.enabled:
        options = _plotter.style_defaults(style.name, popts, options)
    from .shadows import shadow_options
    shadow_opts = shadow_options(args)          # validated up front (bad values exit 2)
    from ..farm.options import farm_requested, FarmOptions
    if farm_requested(args):
        FarmOptions.from_args(args)             # bounds first
        if popts.enabled:
            raise InputError("--plotter renders in this process: drop --workers / --scheduler / "
                             "--resume / --retries (or render the frames first, then plot them).")
        if not (blend_mode and frames):
            raise InputError("--workers / --scheduler / --resume / --retries render animation "
                             "frames: give --frames RANGE with a Blender scene (--blend FILE).")
        from ..farm.cli import run_frames
        return run_frames(args, style.name, frames, t_start)
    if blend_mode:
        with quiet_stdout():               # Blender's C code logs to fd 1
            return _run_blend(args, style.name, options, page, out, outline, frames, t_start,
                              popts if popts.enabled else None)
    return _run_model(args, style.name, options, page, out, outline, shadow_opts, t_start,
                      popts if popts.enabled else None)


def _shared_depth_resolution(args, page, style):
    """Pixels of the one depth map a style shares with its outlines (or the objects of --save):
    ``--opt zbuffer_resolution``, else ``--resolution``, else 1200 (not the style's own
    default)."""
    given = opt_values(args.opt, get_style(style).options).get("zbuffer_resolution")
    return int(given or page.resolution or 1200)


def _mesh_options(args):
    """MeshOptions of ``--uv-map`` / ``--uv-projection`` (and ``--opt max_triangles``)."""
    from ..core.options import MeshOptions
    return MeshOptions.from_kwargs(**flag_values(args, MeshOptions))


def _run_model(args, style, options, page, out, outline, shadow_opts, t_start, plotter=None):
    """A built-in model: scene, style, outline overlay, files (all or none), stats."""
    secs = {}
    t = time.perf_counter()
    surfaces = None
    if getattr(args, "mesh", None):             # Blender's importers (bpy), then the core
        mo = _mesh_options(args)
        try:
            import bpy  # noqa: F401
        except ImportError:
            raise InputError("--mesh needs the bpy module (pip install bpy).") from None
        from ..blender.mesh import load_mesh_file
        with quiet_stdout():               # Blender's importers log to fd 1
            surfaces = load_mesh_file(args.mesh, projection=mo.uv_projection, uv_map=mo.uv_map,
                                      max_triangles=mo.max_triangles)
        if args.model:                          # a built-in model and a mesh file: one drawing
            from ..core import models
            surfaces = list(models.load(args.model)) + list(surfaces)
    scene = build_scene(model=args.model, surfaces=surfaces, view=page.view, light=page.light,
                        ortho=page.ortho, page=page.page, width=page.width, height=page.height,
                        margin_mm=page.margin)
    scene = _zoomed(scene, page)
    if shadow_opts.enabled and style != "boundary":
        from ..core.scene.shadow import cast_shadows
        options = options.replace(shadows=cast_shadows(scene, shadow_opts))
    secs["scene"] = time.perf_counter() - t
    depth_map = None
    if outline.enabled and style != "boundary":
        # one depth map for the style and its outlines
        from ..core.scene.visibility import zbuffer
        t = time.perf_counter()
        depth_map = zbuffer(scene.surfaces, scene.camera,
                            resolution=_shared_depth_resolution(args, page, style))
        secs["zbuffer"] = time.perf_counter() - t
    t = time.perf_counter()
    drawing, st = render(scene, style, options, depth_map=depth_map)
    secs["render"] = time.perf_counter() - t
    for k, v in (st.get("seconds") or {}).items():
        secs[f"render.{k}"] = v
    if outline.enabled:
        t = time.perf_counter()
        st["outline"] = add_outline(drawing, scene, outline, depth_map=depth_map,
                                    resolution=page.resolution)
        secs["outline"] = time.perf_counter() - t
    stats = {k: v for k, v in st.items() if k != "seconds"}
    if options.get("shadows") is not None:
        stats["shadows"] = options["shadows"].stats()
        secs["render.shadow_maps"] = stats["shadows"]["seconds"]
    stats.setdefault("strokes", len(drawing))
    stats.update(style=style, model=" + ".join(x for x in (args.model, getattr(args, "mesh", None)) if x) or args.blend or "<blender scene>", visibility="zbuffer",
                 page_mm=list(drawing.page_size), outputs=[p for p in (out.svg, out.ps, out.png) if p])
    temps = []                  # every output, the stats included, committed all or none
    try:
        t = time.perf_counter()
        if plotter is not None:
            from . import plotter as _plotter
            secs["plotter"] = _plotter.run(args, drawing, stats, plotter, out, temps)
        else:
            write_temporaries(drawing, temps, svg=out.svg, ps=out.ps, png=out.png, dpi=out.dpi)
            secs["write"] = time.perf_counter() - t
        secs["total"] = time.perf_counter() - t_start
        stats["seconds"] = secs
        if out.stats:
            write_temporaries(None, temps, stats=out.stats, stats_data=stats)
        commit_temporaries(temps)
    finally:
        discard_temporaries(temps)
    return stats


def _blend_session(path):
    try:
        import bpy  # noqa: F401
        from ..blender.batch import BlendSession
    except ImportError as e:
        raise InputError(f"--blend needs Blender's bpy module ({e}); run inside 'blender -b' or install bpy.") from None
    return BlendSession(path)


def _run_blend(args, style, options, page_opts, out, outline, frames, t_start, plotter=None):
    """The Blender-scene branch of :func:`run`: every visible SURFACE object, the scene camera
    (or ``--view``) and first light (or ``--light``), at each of ``frames`` (None: the current
    frame); outputs per frame (``####`` -> frame number), optional ``--save`` copy of the file.
    All files are written at the end, all or none."""
    from ..core.scene.visibility import zbuffer
    secs = {}
    t = time.perf_counter()
    session = _blend_session(args.blend)
    if args.save:
        session.check_save_path(args.save)
    po = page_opts
    if frames:                  # checked at the first frame asked for, not the file's current one
        session.scene.frame_set(int(frames[0]))
    session.check(po.view)
    secs["open"] = time.perf_counter() - t
    page = None if (po.width is None and po.page in (None, "A4-auto")) else resolve_page(
        "A4" if po.page == "A4-auto" else po.page, po.width, po.height)
    if po.page not in (None, "A4-auto") and str(po.page).lower().endswith("auto"):
        page = resolve_page(str(po.page)[:-4].rstrip("-_ ") or "A4")
    vis = po.visibility or ("zbuffer" if po.view is not None else "cycles")
    multi = frames is not None and len(frames) > 1
    per_frame_stats = bool(out.stats and "#" in out.stats)
    warned = []
    frame_stats = []
    temps = []
    pin = None                  # the first frame's text layout
    if args.save and "points3d" in options.specs() and not options.get("points3d"):
        options = options.replace(points3d=True)    # saved curves: exact points on the surfaces
    try:
        for f in (frames or [None]):
            t = time.perf_counter()
            scene, source_of = session.scene_at(f, view=po.view, light=po.light, ortho=po.ortho,
                                                page=page, mesh=_mesh_options(args))
            fr = int(session.scene.frame_current if f is None else f)
            for w in scene.meta.get("warnings", []):
                if w not in warned:
                    warned.append(w)
                    print(f"textart: warning: {w}.", file=sys.stderr)
            fsecs = {"scene": time.perf_counter() - t}
            dm = None
            if vis != "zbuffer":  # Blender's own render (or ray casts) through the scene camera
                t = time.perf_counter()
                dm = session.depth_map(scene, source_of, vis,
                                       int(po.resolution or BLENDER_DEPTH_RESOLUTION))
                fsecs["depth"] = time.perf_counter() - t
            elif args.save:      # one depth map for the style and for lifting strokes onto the surfaces
                t = time.perf_counter()
                dm = zbuffer(scene.surfaces, scene.camera,
                             resolution=_shared_depth_resolution(args, po, style))
                fsecs["zbuffer"] = time.perf_counter() - t
            from .shadows import blend_options
            t = time.perf_counter()
            fopts, caster = blend_options(args, session, scene, style, options)
            drawing, st = render(scene, style, fopts, depth_map=dm)
            fsecs["render"] = time.perf_counter() - t
            options = _frame_layout(options, style, multi, st, drawing)
            if outline.enabled:
                t = time.perf_counter()
                st["outline"] = add_outline(drawing, scene, outline, depth_map=dm,
                                            resolution=po.resolution)
                fsecs["outline"] = time.perf_counter() - t
            for k, v in (st.get("seconds") or {}).items():
                fsecs[f"render.{k}"] = v
            fst = {k: v for k, v in st.items() if k != "seconds"}
            if caster is not None:
                fst["shadows"] = caster.stats()
            fst.setdefault("strokes", len(drawing))
            outs = [frame_path(p, fr) for p in (out.svg, out.ps, out.png)]
            fst.update(frame=fr, style=style, visibility=getattr(dm, "method", None) or vis, model=args.blend or session.source_file or "<blender scene>",
                       page_mm=list(drawing.page_size), outputs=[p for p in outs if p],
                       camera=scene.meta.get("camera_object"), light=scene.meta.get("light_object"))
            t = time.perf_counter()
            if plotter is not None:            # pen paths of this frame (cli/plotter.py)
                from . import plotter as _plotter
                fsecs["plotter"] = _plotter.run(args, drawing, fst, plotter, out, temps, frame=fr)
            else:
                write_temporaries(drawing, temps, svg=outs[0], ps=outs[1], png=outs[2], dpi=out.dpi)
                fsecs["write"] = time.perf_counter() - t
            if args.save:
                t = time.perf_counter()
                session.add_results(drawing, scene.camera, style, source_of, depth_map=dm,
                                    frame=fr if multi else None)
                fsecs["objects"] = time.perf_counter() - t
            fst["seconds"] = fsecs
            pin = drawing.meta.get("text_layout") if pin is None else pin
            if per_frame_stats:
                write_temporaries(None, temps, stats=frame_path(out.stats, fr), stats_data=fst)
            frame_stats.append(fst)
        total = {"style": style, "visibility": vis, "model": frame_stats[0]["model"], "frames": [s["frame"] for s in frame_stats],
                 "page_mm": frame_stats[-1]["page_mm"], "warnings": warned}
        for key in ("strokes", "glyphs", "curves"):
            if any(key in s for s in frame_stats):
                total[key] = int(sum(s.get(key, 0) for s in frame_stats))
        total["outputs"] = [p for s in frame_stats for p in s["outputs"]]
        if multi or out.stats and not per_frame_stats:
            total["per_frame"] = frame_stats
        stats = dict(frame_stats[0]) if not multi else total
        if not multi:
            stats["warnings"] = warned
        if args.save:
            t = time.perf_counter()
            session.save(args.save)
            secs["save"] = time.perf_counter() - t
            stats["saved"] = os.path.abspath(args.save)
        secs["total"] = time.perf_counter() - t_start
        stats["seconds"] = dict(stats.get("seconds") or {}, **secs)
        if out.stats and not per_frame_stats:
            write_temporaries(None, temps, stats=out.stats, stats_data=stats)
        commit_temporaries(temps)
    finally:
        discard_temporaries(temps)       # no-op after a successful commit
    if (getattr(args, "want_layout", False) and pin is not None
            and options.get("frame_layout") == "first"):
        stats["pinned_layout"] = pin.to_bytes()     # a farm's layout frame (never in a file)
    return stats


def _frame_layout(options, style, multi, st, drawing):
    """One layout for a frame range: after the first frame of several, the text's line height
    (unless given) and, with ``frame_layout='first'``, its placement (the first frame's glyphs,
    re-composed onto every later frame's surfaces) are fixed -- as the Dask farm does."""
    if style != "text" or not multi:
        return options
    if options.get("line_height") is None and st.get("line_height"):
        options = options.replace(line_height=float(st["line_height"]))
    pin = drawing.meta.get("text_layout")
    if options.get("frame_layout") == "first" and options.get("pinned_layout") is None and pin:
        options = options.replace(pinned_layout=pin)
    return options


def in_blender():
    """True when running inside Blender (``blender -b FILE --python script``) or a process that
    already imported the bpy module: then the open file is the scene unless --model / --blend."""
    return "bpy" in sys.modules


def cli_argv(argv=None):
    """``(arguments, inside_blender)``: after ``--`` when run inside Blender
    (``blender -b FILE --python scripts/textart_batch.py -- ARGS``), else ``sys.argv[1:]``.
    ``argv`` given: those arguments (inside Blender when bpy is already imported)."""
    inside = in_blender()
    if argv is not None:
        return list(argv), inside
    a = list(sys.argv)
    if "--" in a:
        return a[a.index("--") + 1:], True
    if inside and a and not a[0].endswith(".py"):
        return [], True                 # blender ... --python script.py with no '--': no CLI args
    return a[1:], inside


# glibc malloc: M_TRIM_THRESHOLD, M_MMAP_THRESHOLD (mallopt(3))
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def tune_malloc(mmap_mb=32, trim_mb=128):
    """Keep freed multi-MB numpy temporaries in the process heap for reuse (glibc only; a no-op
    elsewhere).  By default glibc maps every block above 128 KiB (its threshold only creeps up
    as such blocks are freed) and returns it to the system when freed, so each new fragment /
    sample array of a run starts on fresh pages -- a page fault per 4 KiB (a third of a 1.6k
    hatch run's system time).  Blocks up to ``mmap_mb`` MiB now come from the heap, which keeps
    up to ``trim_mb`` MiB of free memory at its top.  The peak RSS stays what the work needs
    (the freed memory is reused, not added to).  Returns True when applied."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError, ImportError):      # not glibc (musl has no mallopt)
        return False
    ok = mallopt(_M_MMAP_THRESHOLD, int(mmap_mb) << 20) == 1
    return bool(mallopt(_M_TRIM_THRESHOLD, int(trim_mb) << 20) == 1 and ok)


def main(argv=None):
    """CLI entry: returns the exit status (0 ok, 2 bad input, 1 internal error); prints one line
    ``textart: error: ...`` on stderr on failure."""
    args_list, in_blender = cli_argv(argv)
    if not in_blender:                  # the host application's allocator is not ours to tune
        tune_malloc()
    try:
        ap = build_parser()
        try:
            args = ap.parse_args(args_list)
        except SystemExit as e:           # --help
            return int(e.code or 0)
        with user_warnings():
            run(args, in_blender=in_blender)
        return 0
    except TextArtError as e:
        print(f"textart: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"textart: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("textart: error: interrupted.", file=sys.stderr)
        return 130
    except Exception as e:                # a bug: still one line unless TEXTART_DEBUG is set
        if os.environ.get("TEXTART_DEBUG"):
            raise
        print(f"textart: error: internal error ({type(e).__name__}: {_one_line(e)}); "
              f"set TEXTART_DEBUG=1 for a traceback.", file=sys.stderr)
        return 1


def exit_process(status):
    """End the batch process with ``status`` (the script's last call).  Outside Blender, with no
    other thread running, the interpreter's teardown is skipped: the ``atexit`` handlers run
    (temporary-file finalizers, logging) and the standard streams are flushed, then
    ``os._exit``.  The teardown only frees memory the OS takes back anyway (every module, every
    array: ~10 ms of a 1.6k hatch run).  Elsewhere -- bpy loaded, other threads, a profiler or
    tracer active (``python -m cProfile -o F`` writes F after the script returns): ``sys.exit``."""
    import atexit
    import threading
    run_exit = getattr(atexit, "_run_exitfuncs", None)
    if (run_exit is None or "bpy" in sys.modules or threading.active_count() > 1
            or sys.getprofile() is not None or sys.gettrace() is not None):
        sys.exit(status)
    run_exit()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):    # a closed pipe: nothing more can reach it
            pass
    os._exit(status)


def _one_line(e):
    s = " ".join(str(e).split())
    return s or type(e).__name__
