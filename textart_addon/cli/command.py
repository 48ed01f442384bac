"""The batch command line (``scripts/textart_batch.py``): argparse flags -> options -> the core
pipeline (:mod:`textart_addon.core.pipeline`) -> files + stats; ``--blend`` through the Blender
adapter (:mod:`textart_addon.blender.batch`).  The engine knows nothing of argparse."""
from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time

import numpy as np

from ..core.errors import TextArtError, InputError
from .inputs import check_files
from .report import quiet_stdout, user_warnings
from ..core.pipeline import (STYLES, VISIBILITY_METHODS, BLENDER_DEPTH_RESOLUTION, style_function,
                             style_options, build_scene, render, add_outline, write_outputs,
                             write_temporaries, commit_temporaries, discard_temporaries,
                             resolve_page, parse_frames, frame_path)


def parse_option_value(text, default=None):
    """Convert the text of ``--opt key=value`` to the type of ``default``."""
    t = text.strip()
    low = t.lower()
    if isinstance(default, bool) or (default is None and low in ("true", "false", "yes", "no", "on", "off")):
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise InputError(f"option value {text!r} must be true or false.")
    if isinstance(default, int) and not isinstance(default, bool):
        try:
            return int(t)
        except ValueError:
            raise InputError(f"option value {text!r} must be an integer.") from None
    if isinstance(default, float):
        try:
            return float(t)
        except ValueError:
            raise InputError(f"option value {text!r} must be a number.") from None
    if isinstance(default, str):
        return t
    if low in ("none", "null"):
        return None
    try:
        return json.loads(t)
    except ValueError:
        return t


def parse_opts(items, style):
    """``--opt key=value`` list -> dict (types from the style's declared defaults)."""
    declared = style_options(style)
    out = {}
    for item in items or ():
        if "=" not in item:
            raise InputError(f"--opt needs KEY=VALUE, got {item!r}.")
        k, v = item.split("=", 1)
        k = k.strip().replace("-", "_")
        if not k:
            raise InputError(f"--opt needs KEY=VALUE, got {item!r}.")
        default = declared[k][0] if k in declared else None
        out[k] = parse_option_value(v, default)
    return out


def _zoomed(scene, args):
    """The scene seen through the ``--zoom`` / ``--zoom-center`` close-up camera (exact crop)."""
    zoom, center = getattr(args, "zoom", None), getattr(args, "zoom_center", None)
    if zoom is None and center is None:
        return scene
    zoom = 1.0 if zoom is None else float(zoom)
    if not (np.isfinite(zoom) and zoom > 0):
        raise InputError(f"--zoom must be a positive number, got {zoom}.")
    if center is not None and not np.all(np.isfinite(center)):
        raise InputError(f"--zoom-center must be two numbers (mm), got {list(center)}.")
    from dataclasses import replace
    from ..core.styles.text.render import zoomed_camera
    return replace(scene, camera=zoomed_camera(scene.camera, zoom, center))


# ---------------------------------------------------------------------------- CLI
class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise InputError(message[:1].upper() + message[1:] + ("" if message.endswith(".") else "."))


def build_parser():
    ap = _Parser(prog="textart_batch.py",
                 description="Render NURBS surfaces as half-toned text or hatching (SVG / PS / PNG).")
    src = ap.add_argument_group("scene")
    src.add_argument("--model", help="built-in model: teapot, sphere, torus, pawn, glass, cones, table")
    src.add_argument("--blend", metavar="FILE", help="a .blend file (needs bpy); every visible SURFACE object")
    src.add_argument("--frames", metavar="RANGE",
                     help="with a Blender scene: render frames (5, 1-24, 1-10:2); '####' in output paths = frame")
    src.add_argument("--save", metavar="OUT.blend",
                     help="with a Blender scene: save a copy with the result curves in a 'TextArt' collection")
    src.add_argument("--view", nargs=3, type=float, metavar=("X", "Y", "Z"), help="direction toward the viewer")
    src.add_argument("--light", nargs=3, type=float, metavar=("X", "Y", "Z"), help="direction toward the light")
    src.add_argument("--ortho", action="store_true", help="orthographic view (default perspective)")
    src.add_argument("--page", default="A4-auto",
                     help="page size: A5, A4, A3, A2, Letter, Legal, Square, '-landscape'/'-auto' suffix (default A4-auto)")
    src.add_argument("--width", type=float, help="page width in mm (with --height)")
    src.add_argument("--height", type=float, help="page height in mm (with --width)")
    src.add_argument("--margin", type=float, default=10.0, help="page margin in mm (default 10)")
    src.add_argument("--zoom", type=float, default=None,
                     help="close-up (papers' enlarged regions, Fig. 8b/12): magnify the picture FACTOR times")
    src.add_argument("--zoom-center", type=float, nargs=2, default=None, metavar=("X_MM", "Y_MM"),
                     help="with --zoom: page point (mm, origin bottom-left) of the un-zoomed picture "
                          "that becomes the page centre")
    src.add_argument("--resolution", type=int, default=None,
                     help="depth map resolution in pixels of the larger side (z-buffer, Cycles depth pass, ray casts)")
    src.add_argument("--visibility", choices=VISIBILITY_METHODS, default=None,
                     help="hidden-line test: zbuffer (TextArt's numpy z-buffer), cycles (Blender's Cycles "
                          "depth pass) or bvh (ray casts against Blender's meshes); default cycles for "
                          "Blender scenes seen by the scene camera, zbuffer otherwise")
    sty = ap.add_argument_group("style")
    sty.add_argument("--style", default=None, help="text | hatch | boundary (default: text if available)")
    sty.add_argument("--shader", default="cosine",
                     help="cosine | specular | silhouette | distance | diffuse (both styles); "
                          "point (hatch: distance^4 point light, with --hatch-point-light) "
                          "(default cosine)")
    sty.add_argument("--text", help="the text to lay out")
    sty.add_argument("--text-file", metavar="FILE", help="read the text from a UTF-8 file")
    sty.add_argument("--font", metavar="FILE", help="font file (TTF/OTF/WOFF/WOFF2/Type 1)")
    sty.add_argument("--lines", type=int, help="lines of text on the tallest surface")
    sty.add_argument("--density", type=float, help="hatching ξ as a fraction of the picture's larger side")
    sty.add_argument("--negative", action="store_true", help="negative tones")
    sty.add_argument("--seed", type=int, default=0, help="random seed")
    sty.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                     help="style-specific option passed to the style (repeatable)")
    sty.add_argument("--outline", action="store_true",
                     help="also draw the visible silhouettes and patch boundaries (layer 'outline')")
    sty.add_argument("--outline-width", type=float, default=0.35, metavar="MM",
                     help="line width of --outline in mm (default 0.35)")
    out = ap.add_argument_group("output")
    out.add_argument("--svg", metavar="OUT")
    out.add_argument("--ps", metavar="OUT", help="PostScript (EPS when the name ends in .eps)")
    out.add_argument("--png", metavar="OUT")
    out.add_argument("--dpi", type=float, default=150, help="PNG resolution (default 150)")
    out.add_argument("--stats", metavar="OUT.json")
    out.add_argument("--max-input-mb", type=float, default=None, metavar="MIB",
                     help="largest input file read, in MiB (default: text 16, font 64, scene/mesh 4096)")
    from .shadows import add_arguments as _shadow_flags
    _shadow_flags(ap)
    from . import plotter as _plotter
    _plotter.add_arguments(ap)
    # style modules' own flags (lazy, optional)
    for spec in STYLES.values():
        try:
            mod = importlib.import_module(spec.module)
        except Exception:
            continue
        add = getattr(mod, "add_cli_arguments", None)
        if callable(add):
            try:
                add(ap)
            except Exception:
                pass
    return ap


def _default_style():
    for s in ("text", "hatch", "boundary"):
        try:
            style_function(s)
            return s
        except TextArtError:
            continue
    return "boundary"


def run(args, in_blender=False):
    """Execute parsed CLI args; returns the stats dict.  Raises TextArtError on bad input."""
    t_start = time.perf_counter()
    secs = {}
    if args.model and args.blend:
        raise InputError("give either --model or --blend, not both.")
    blend_mode = bool(args.blend) or (in_blender and not args.model)
    if (args.frames or args.save) and not blend_mode:
        flag = "--frames" if args.frames else "--save"
        raise InputError(f"{flag} needs a Blender scene (--blend FILE, or run inside Blender).")
    from . import plotter as _plotter
    plotter = _plotter.wanted(args)
    popts = _plotter.options(args) if plotter else None
    if plotter and blend_mode:
        raise InputError("--plotter works with built-in models here; in Blender use 'Export for plotter'.")
    if not (args.svg or args.ps or args.png or args.stats or plotter or (blend_mode and args.save)):
        raise InputError("no output requested: give --svg, --ps, --png or --stats"
                         + (" or --save." if blend_mode else "."))
    if args.lines is not None and args.lines < 1:
        raise InputError(f"--lines must be a positive integer, got {args.lines}.")
    if args.density is not None and not (np.isfinite(args.density) and args.density > 0):
        raise InputError(f"--density must be a positive number, got {args.density}.")
    if args.resolution is not None and args.resolution < 2:
        raise InputError(f"--resolution must be at least 2 pixels, got {args.resolution}.")
    from ..core.scene.visibility import MAX_RESOLUTION
    if args.resolution is not None and args.resolution > MAX_RESOLUTION:
        raise InputError(f"--resolution must be at most {MAX_RESOLUTION} pixels, got {args.resolution}.")
    if not (np.isfinite(args.margin) and args.margin >= 0):
        raise InputError(f"--margin must be zero or a positive number of mm, got {args.margin}.")
    if args.text and args.text_file:
        raise InputError("give either --text or --text-file, not both.")
    vis = getattr(args, "visibility", None)
    if vis not in (None,) + VISIBILITY_METHODS:
        raise InputError(f"--visibility must be one of {', '.join(VISIBILITY_METHODS)}, got {vis!r}.")
    if vis in ("cycles", "bvh") and not blend_mode:
        raise InputError(f"--visibility {vis} needs a Blender scene (--blend FILE, or run inside Blender); "
                         f"built-in models use --visibility zbuffer.")
    if vis in ("cycles", "bvh") and args.view is not None:
        raise InputError(f"--visibility {vis} renders from the scene camera, which --view replaces; "
                         f"use --visibility zbuffer with --view.")
    style = args.style or _default_style()
    fn = style_function(style)                  # fails early for unknown styles
    frames = parse_frames(args.frames) if args.frames else None
    if frames is not None and len(frames) > 1:
        for flag, p in (("svg", args.svg), ("ps", args.ps), ("png", args.png)):
            if p and "#" not in p:
                ext = os.path.splitext(p)[1] or "." + flag
                raise InputError(f"--frames {args.frames} renders {len(frames)} frames: put #### in the "
                                 f"--{flag} path for the frame number (e.g. out_####{ext}).")
    text = check_files(args, frames)           # inputs readable, outputs clobber nothing
    options = parse_opts(args.opt, style)
    mod = importlib.import_module(STYLES[style].module)
    ofa = getattr(mod, "options_from_args", None)
    if callable(ofa):
        options.update(ofa(args))
    if args.resolution is not None:
        options.setdefault("zbuffer_resolution", args.resolution)
    if plotter:
        _plotter.style_defaults(style, popts, options)
    from .shadows import shadow_options
    shadow_opts = shadow_options(args)          # validated up front (bad values exit 2)
    if blend_mode:
        with quiet_stdout():               # Blender's C code logs to fd 1
            return _run_blend(args, style, text, options, frames, t_start)
    t = time.perf_counter()
    scene = build_scene(model=args.model, view=args.view, light=args.light, ortho=args.ortho,
                        page=args.page, width=args.width, height=args.height, margin_mm=args.margin)
    scene = _zoomed(scene, args)
    if shadow_opts.enabled and style != "boundary":
        from ..core.scene.shadow import cast_shadows
        options["shadows"] = cast_shadows(scene, shadow_opts)
    secs["scene"] = time.perf_counter() - t
    depth_map = None
    if getattr(args, "outline", False) and style != "boundary":
        # one depth map for the style and its outlines
        from ..core.scene.visibility import zbuffer
        t = time.perf_counter()
        depth_map = zbuffer(scene.surfaces, scene.camera,
                            resolution=int(options.get("zbuffer_resolution") or 1200))
        secs["zbuffer"] = time.perf_counter() - t
    t = time.perf_counter()
    drawing, st = render(scene, style, text=text, font=args.font, lines=args.lines, shader=args.shader,
                         density=args.density, negative=args.negative, seed=args.seed,
                         depth_map=depth_map, **options)
    secs["render"] = time.perf_counter() - t
    for k, v in (st.get("seconds") or {}).items():
        secs[f"render.{k}"] = v
    if getattr(args, "outline", False):
        t = time.perf_counter()
        st["outline"] = add_outline(drawing, scene, depth_map=depth_map, width=args.outline_width,
                                    resolution=args.resolution)
        secs["outline"] = time.perf_counter() - t
    stats = {k: v for k, v in st.items() if k != "seconds"}
    if options.get("shadows") is not None:
        stats["shadows"] = options["shadows"].stats()
        secs["render.shadow_maps"] = stats["shadows"]["seconds"]
    stats.setdefault("strokes", len(drawing))
    stats.update(style=style, model=args.model or args.blend or "<blender scene>", visibility="zbuffer",
                 page_mm=list(drawing.page_size), outputs=[p for p in (args.svg, args.ps, args.png) if p])
    temps = []                  # every output, the stats included, committed all or none
    try:
        t = time.perf_counter()
        if plotter:
            secs["plotter"] = _plotter.run(args, drawing, stats, popts, temps)
        else:
            write_temporaries(drawing, temps, svg=args.svg, ps=args.ps, png=args.png, dpi=args.dpi)
            secs["write"] = time.perf_counter() - t
        secs["total"] = time.perf_counter() - t_start
        stats["seconds"] = secs
        if args.stats:
            write_temporaries(None, temps, stats=args.stats, stats_data=stats)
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


def _run_blend(args, style, text, options, frames, t_start):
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
    session.check(args.view)
    secs["open"] = time.perf_counter() - t
    page = None if (args.width is None and args.page in (None, "A4-auto")) else resolve_page(
        "A4" if args.page == "A4-auto" else args.page, args.width, args.height)
    if args.page not in (None, "A4-auto") and str(args.page).lower().endswith("auto"):
        page = resolve_page(str(args.page)[:-4].rstrip("-_ ") or "A4")
    vis = args.visibility or ("zbuffer" if args.view is not None else "cycles")
    multi = frames is not None and len(frames) > 1
    per_frame_stats = bool(args.stats and "#" in args.stats)
    warned = []
    frame_stats = []
    temps = []
    try:
        for f in (frames or [None]):
            t = time.perf_counter()
            scene, source_of = session.scene_at(f, view=args.view, light=args.light, ortho=args.ortho,
                                                page=page)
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
                                       int(args.resolution or BLENDER_DEPTH_RESOLUTION))
                fsecs["depth"] = time.perf_counter() - t
            elif args.save:      # one depth map for the style and for lifting strokes onto the surfaces
                t = time.perf_counter()
                dm = zbuffer(scene.surfaces, scene.camera,
                             resolution=int(options.get("zbuffer_resolution") or 1200))
                fsecs["zbuffer"] = time.perf_counter() - t
            t = time.perf_counter()
            drawing, st = render(scene, style, text=text, font=args.font, lines=args.lines,
                                 shader=args.shader, density=args.density, negative=args.negative,
                                 seed=args.seed, depth_map=dm, **options)
            fsecs["render"] = time.perf_counter() - t
            if getattr(args, "outline", False):
                t = time.perf_counter()
                st["outline"] = add_outline(drawing, scene, depth_map=dm, width=args.outline_width,
                                            resolution=args.resolution)
                fsecs["outline"] = time.perf_counter() - t
            for k, v in (st.get("seconds") or {}).items():
                fsecs[f"render.{k}"] = v
            fst = {k: v for k, v in st.items() if k != "seconds"}
            fst.setdefault("strokes", len(drawing))
            outs = [frame_path(p, fr) for p in (args.svg, args.ps, args.png)]
            fst.update(frame=fr, style=style, visibility=vis, model=args.blend or session.source_file or "<blender scene>",
                       page_mm=list(drawing.page_size), outputs=[p for p in outs if p],
                       camera=scene.meta.get("camera_object"), light=scene.meta.get("light_object"))
            t = time.perf_counter()
            write_temporaries(drawing, temps, svg=outs[0], ps=outs[1], png=outs[2], dpi=args.dpi)
            fsecs["write"] = time.perf_counter() - t
            if args.save:
                t = time.perf_counter()
                session.add_results(drawing, scene.camera, style, source_of, depth_map=dm,
                                    frame=fr if multi else None)
                fsecs["objects"] = time.perf_counter() - t
            fst["seconds"] = fsecs
            if per_frame_stats:
                write_temporaries(None, temps, stats=frame_path(args.stats, fr), stats_data=fst)
            frame_stats.append(fst)
        total = {"style": style, "visibility": vis, "model": frame_stats[0]["model"], "frames": [s["frame"] for s in frame_stats],
                 "page_mm": frame_stats[-1]["page_mm"], "warnings": warned}
        for key in ("strokes", "glyphs", "curves"):
            if any(key in s for s in frame_stats):
                total[key] = int(sum(s.get(key, 0) for s in frame_stats))
        total["outputs"] = [p for s in frame_stats for p in s["outputs"]]
        if multi or args.stats and not per_frame_stats:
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
        if args.stats and not per_frame_stats:
            write_temporaries(None, temps, stats=args.stats, stats_data=stats)
        commit_temporaries(temps)
    finally:
        discard_temporaries(temps)       # no-op after a successful commit
    return stats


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


def main(argv=None):
    """CLI entry: returns the exit status (0 ok, 2 bad input, 1 internal error); prints one line
    ``textart: error: ...`` on stderr on failure."""
    args_list, in_blender = cli_argv(argv)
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


def _one_line(e):
    s = " ".join(str(e).split())
    return s or type(e).__name__
