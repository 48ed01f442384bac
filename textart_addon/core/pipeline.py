"""Batch pipeline: options -> Scene -> style -> Drawing -> files + stats (used by
``scripts/textart_batch.py``; see DESIGN.md "Batch CLI").

Styles are registered in :data:`STYLES` (module path + function, imported lazily).  A style module
declares its extra CLI options in one (or both) of two ways:

* ``add_cli_arguments(parser)`` + ``options_from_args(args) -> dict`` (dedicated flags), and/or
* a dict ``{name: (default, help)}`` named in its :class:`StyleSpec` (``options_attr``); those are
  given on the command line as ``--opt name=value`` (repeatable) and converted to the type of the
  default (bool: true/false/yes/no/1/0; int; float; None/str: JSON-ish literal, else the string).

``--opt`` is always accepted and passed through as ``**options``; the style validates names.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from .errors import TextArtError, InputError, OutputError
from .camera import Camera, page_size as _page_size
from .scene import Light, Scene

DEFAULT_VIEW = (1.0, -2.0, 1.0)
VISIBILITY_METHODS = ("zbuffer", "cycles", "bvh")
BLENDER_DEPTH_RESOLUTION = 1000       # default pixels (larger side) of the Cycles / BVH depth map
DEFAULT_LIGHT = (1.0, -1.0, 1.5)


@dataclass
class StyleSpec:
    name: str
    module: str
    function: str
    options_attr: str | None = None     # dict {name: (default, help)} in the module
    help: str = ""


STYLES = {
    "text": StyleSpec("text", "textart_addon.core.text_art", "render_text", "TEXT_OPTIONS",
                      "half-toned text on the surfaces (paper 000)"),
    "hatch": StyleSpec("hatch", "textart_addon.core.hatch", "render_hatch", None,
                       "adaptive isoparametric hatching (paper 001)"),
    "boundary": StyleSpec("boundary", "textart_addon.core.pipeline", "render_boundary", "BOUNDARY_OPTIONS",
                          "visible boundary (and optional iso) curves of every patch"),
}


def register_style(name, module, function, options_attr=None, help=""):
    """Add or replace a style of the batch CLI."""
    STYLES[name] = StyleSpec(name, module, function, options_attr, help)


def _style_module(spec):
    try:
        return importlib.import_module(spec.module)
    except ImportError as e:
        raise InputError(f"style {spec.name!r} is not available in this build ({e}).") from None


def style_function(style):
    if style not in STYLES:
        raise InputError(f"unknown style {style!r}; valid styles are: {', '.join(sorted(STYLES))}.")
    spec = STYLES[style]
    mod = _style_module(spec)
    fn = getattr(mod, spec.function, None)
    if fn is None:
        raise InputError(f"style {style!r} is not available in this build ({spec.module}.{spec.function} is missing).")
    return fn


def style_options(style):
    """``{name: (default, help)}`` declared by a style (empty if none or not importable)."""
    spec = STYLES.get(style)
    if spec is None or not spec.options_attr:
        return {}
    try:
        mod = importlib.import_module(spec.module)
    except ImportError:
        return {}
    return dict(getattr(mod, spec.options_attr, {}) or {})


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


# ---------------------------------------------------------------------------- scene
def resolve_page(page="A4", width=None, height=None):
    """Page size from ``--page`` / ``--width`` / ``--height`` (mm).  ``'auto'`` suffix handled by
    :func:`build_scene` (portrait or landscape to suit the picture)."""
    if width is not None or height is not None:
        if width is None or height is None:
            raise InputError("--width and --height must be given together (page size in mm).")
        try:
            return _page_size((width, height))
        except TextArtError as e:
            raise InputError(str(e)) from None
    try:
        return _page_size(page)
    except TextArtError as e:
        raise InputError(str(e)) from None


def _vec(v, what):
    if v is None:
        return None
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise InputError(f"{what} must be three numbers, not all zero, got {list(np.atleast_1d(v))}.")
    return a


def build_scene(model=None, surfaces=None, view=DEFAULT_VIEW, light=DEFAULT_LIGHT, ortho=False,
                page="A4-auto", width=None, height=None, margin_mm=10.0):
    """Scene of a built-in model (``models.load(model)``) or given ``surfaces``, seen from ``view``
    (direction toward the viewer), lit by a directional light toward ``light``.
    ``page='auto'`` (or 'A4-auto', 'A3-auto'…) picks portrait or landscape to fit the picture."""
    if surfaces is None:
        if not model:
            raise InputError("give a model name (--model NAME) or a blend file (--blend FILE).")
        from . import models
        surfaces = models.load(model)
    view = _vec(DEFAULT_VIEW if view is None else view, "--view")
    light = _vec(DEFAULT_LIGHT if light is None else light, "--light")
    auto = isinstance(page, str) and page.strip().lower().endswith("auto") and width is None
    if auto:
        base = page.strip()[:-4].rstrip("-_ ") or "A4"
        pw, ph = resolve_page(base)
        probe = Camera.from_view(surfaces, view, ortho=ortho, page=(pw, ph), margin_mm=0)
        from .camera import sample_surfaces
        q = probe.project(sample_surfaces(surfaces, 16))
        ext = q.max(0) - q.min(0)
        size = (max(pw, ph), min(pw, ph)) if ext[0] > ext[1] else (min(pw, ph), max(pw, ph))
    else:
        size = resolve_page(page, width, height)
    cam = Camera.from_view(surfaces, view, ortho=ortho, page=size, margin_mm=margin_mm)
    names = [getattr(s, "name", None) or f"{model or 'surface'}{i}" for i, s in enumerate(surfaces)]
    return Scene(surfaces, cam, [Light.directional(light)], names=names,
                 meta={"model": model, "view": view.tolist(), "light": light.tolist(), "ortho": bool(ortho)})


def scene_from_blend(path=None, view=None, light=None, ortho=False, page=None, frame=None):
    """Scene of a .blend file (None: the file open in Blender); needs bpy.  Delegates to
    ``textart_addon.ui.convert.scene_from_blend`` (the Blender layer)."""
    try:
        import bpy  # noqa: F401
        from ..ui import convert
    except ImportError as e:
        raise InputError(f"--blend needs Blender's bpy module ({e}); run inside 'blender -b' or install bpy.") from None
    fn = getattr(convert, "scene_from_blend", None)
    if fn is None:
        raise InputError("reading .blend files is not available in this build (ui.convert.scene_from_blend is missing).")
    kw = dict(view=view, light=light, ortho=ortho, page=page)
    if frame is not None:
        kw["frame"] = frame
    return fn(path, **kw)


# ---------------------------------------------------------------------------- boundary style
BOUNDARY_OPTIONS = {
    "line_width": (0.35, "line width in mm"),
    "iso": (0, "also draw this many interior iso curves per direction"),
    "step_mm": (0.4, "sampling step along the curves in page mm"),
    "zbuffer_resolution": (1200, "z-buffer resolution (pixels of the larger page side)"),
}


def render_boundary(scene, *, depth_map=None, progress=None, line_width=0.35, iso=0, step_mm=0.4,
                    zbuffer_resolution=1200, color=(0, 0, 0), **ignored):
    """Visible isoparametric boundary curves (plus ``iso`` interior ones per direction) of every
    patch as polylines -> ``(Drawing, stats)``."""
    from .drawing import Drawing
    from .visibility import zbuffer
    t0 = time.perf_counter()
    cam = scene.camera
    if depth_map is None:
        depth_map = zbuffer(scene.surfaces, cam, resolution=zbuffer_resolution)
    t1 = time.perf_counter()
    d = Drawing(cam.page_size)
    n_curves = 0
    for k, (s, name) in enumerate(zip(scene.surfaces, scene.names)):
        (u0, u1), (v0, v1) = s.domain
        curves = []
        for val in np.linspace(u0, u1, int(iso) + 2):
            curves.append(("u", val))
        for val in np.linspace(v0, v1, int(iso) + 2):
            curves.append(("v", val))
        for ci, (dirn, val) in enumerate(curves):
            t = np.linspace(0, 1, 9)
            probe = s.evaluate(val, v0 + t * (v1 - v0)) if dirn == "u" else s.evaluate(u0 + t * (u1 - u0), val)
            L = np.linalg.norm(np.diff(cam.project(probe), axis=0), axis=1).sum()
            if not np.isfinite(L) or L < 1e-3:
                continue                                  # collapsed edge (pole)
            n = int(np.clip(np.ceil(L * 1.6 / step_mm), 16, 4000))
            t = np.linspace(0, 1, n)
            P = s.evaluate(val, v0 + t * (v1 - v0)) if dirn == "u" else s.evaluate(u0 + t * (u1 - u0), val)
            vis = depth_map.visible(P)
            n_curves += 1
            for a, b in _runs(vis):
                if b - a < 2:
                    continue
                interior = 0 < ci % (int(iso) + 2) < int(iso) + 1
                d.add_polyline(cam.project(P[a:b]), width=line_width * (0.6 if interior else 1.0),
                               color=color, layer=name, source=name, style="boundary",
                               points3d=P[a:b])
        if progress is not None:
            progress((k + 1) / len(scene.surfaces), f"boundary {name}")
    t2 = time.perf_counter()
    return d, {"strokes": len(d), "curves": n_curves, "seconds": {"depth": t1 - t0, "curves": t2 - t1}}


def _runs(mask):
    """``[(start, stop)]`` of the True runs of a bool array."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    e = np.flatnonzero(np.diff(m.astype(np.int8)))
    return list(zip(e[::2], e[1::2]))


# ---------------------------------------------------------------------------- render + write
def render(scene, style="boundary", *, text=None, font=None, lines=None, shader="cosine",
           density=None, negative=False, seed=0, depth_map=None, progress=None, **options):
    """Call the style's entry point -> ``(Drawing, stats)``."""
    fn = style_function(style)
    kw = dict(shader=shader, negative=negative, seed=seed, depth_map=depth_map, progress=progress)
    if style == "text":
        kw.update(text=text, font=font, lines=lines)
    elif style == "hatch":
        if density is not None:
            kw["density"] = density
    elif style == "boundary":
        kw = dict(depth_map=depth_map, progress=progress)
    kw.update(options)
    return fn(scene, **kw)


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
    from .text_art import zoomed_camera
    return replace(scene, camera=zoomed_camera(scene.camera, zoom, center))


def add_outline(drawing, scene, depth_map=None, width=0.35, resolution=None, **options):
    """``--outline``: append the visible silhouettes and boundaries of the scene
    (:func:`textart_addon.core.outline.outline_drawing`) to ``drawing`` as the layer 'outline'.
    Returns the outline stats (without seconds)."""
    from .outline import outline_drawing, merge_outline
    if not (np.isfinite(width) and width > 0):
        raise InputError(f"--outline-width must be a positive number of mm, got {width}.")
    if resolution is not None:
        options.setdefault("zbuffer_resolution", int(resolution))
    od, ost = outline_drawing(scene, depth_map, width=float(width), **options)
    merge_outline(drawing, od)
    return {k: v for k, v in ost.items() if k != "seconds"}


def write_outputs(drawing, svg=None, ps=None, png=None, dpi=150, stats=None, stats_data=None):
    """Write every requested file; all or none: each is written to a temporary file first and
    the set is renamed into place only when every writer succeeded.  ``ps`` ending in ``.eps``
    writes EPS.  Returns the seconds spent."""
    t0 = time.perf_counter()
    temps = []
    try:
        write_temporaries(drawing, temps, svg=svg, ps=ps, png=png, dpi=dpi, stats=stats,
                          stats_data=stats_data)
        commit_temporaries(temps)
    finally:
        discard_temporaries(temps)
    return time.perf_counter() - t0


def write_temporaries(drawing, temps, svg=None, ps=None, png=None, dpi=150, stats=None,
                      stats_data=None):
    """Write the requested files to temporary files next to their targets, appending
    ``(tmp, path)`` to ``temps`` (commit with :func:`commit_temporaries`, or
    :func:`discard_temporaries` on failure).  ``drawing`` may be None when only stats are
    written."""
    from .writers import write_svg, write_ps, write_png, check_path, temp_dir_for
    import tempfile
    jobs = []
    for path, kind in ((svg, "svg"), (ps, "ps"), (png, "png"), (stats, "stats")):
        if path:
            jobs.append((check_path(path), kind))
    if not jobs:
        return temps
    packed = None
    if drawing is not None and any(k != "stats" for _, k in jobs):
        packed = drawing.validate()          # pack once; every writer reuses it
    try:
        for path, kind in jobs:
            fd, tmp = tempfile.mkstemp(prefix=".textart-", suffix="." + kind, dir=temp_dir_for(path))
            os.close(fd)
            temps.append((tmp, path))
            if kind == "svg":
                write_svg(drawing, tmp, packed=packed)
            elif kind == "ps":
                write_ps(drawing, tmp, eps=path.lower().endswith((".eps", ".epsf", ".epsi")),
                         packed=packed)
            elif kind == "png":
                write_png(drawing, tmp, dpi=dpi, packed=packed)
            else:
                data = dict(stats_data or {})
                with open(tmp, "w", encoding="utf-8") as f:
                    json.dump(_jsonable(data), f, indent=2, sort_keys=True)
                    f.write("\n")
    except OSError as e:
        raise OutputError(f"cannot write output: {e.strerror or e}.") from None
    return temps


def _umask_mode():
    m = os.umask(0)
    os.umask(m)
    return 0o666 & ~m


def commit_temporaries(temps):
    """Rename every ``(tmp, path)`` of ``temps`` into place (normal file permissions)."""
    from .writers import replace_into
    mode = _umask_mode()
    try:
        for tmp, path in temps:
            try:
                os.chmod(tmp, mode)
            except OSError:
                pass
            replace_into(tmp, path)
    except OSError as e:
        raise OutputError(f"cannot write output: {e.strerror or e}.") from None
    temps.clear()


def discard_temporaries(temps):
    for tmp, _ in temps:
        try:
            os.unlink(tmp)
        except OSError:
            pass
    temps.clear()


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    return str(x)


# ---------------------------------------------------------------------------- frames
def parse_frames(text):
    """``--frames`` text -> list of frame numbers: ``5``, ``1-24``, ``1-10:2`` (step), or a
    comma list of those (``1,5,10-12``).  Raises :class:`InputError`."""
    out = []
    t = str(text).strip()
    if not t:
        raise InputError("--frames needs a frame number or range like 1-24.")
    for part in t.split(","):
        p = part.strip()
        try:
            rng, _, step = p.partition(":")
            step = int(step) if step else 1
            if "-" in rng[1:]:
                cut = rng.index("-", 1)
                a, b = int(rng[:cut]), int(rng[cut + 1:])
            else:
                a = b = int(rng)
        except ValueError:
            raise InputError(f"--frames {text!r} is not a frame number or range like 1-24 or 1-10:2.") from None
        if step < 1:
            raise InputError(f"--frames step must be a positive integer, got {step}.")
        if b < a:
            raise InputError(f"--frames range {p!r} ends before it starts.")
        out.extend(range(a, b + 1, step))
    if len(out) > 100000:
        raise InputError(f"--frames {text!r} asks for {len(out)} frames; that is too many.")
    return list(dict.fromkeys(out))


def frame_path(path, frame):
    """``path`` with every run of ``#`` replaced by the zero-padded ``frame`` (Blender's
    ``####`` convention); unchanged when it has no ``#``."""
    if not path or "#" not in path:
        return path
    import re
    return re.sub(r"#+", lambda m: f"{int(frame):0{len(m.group(0))}d}", path)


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
    if not (args.svg or args.ps or args.png or args.stats or (blend_mode and args.save)):
        raise InputError("no output requested: give --svg, --ps, --png or --stats"
                         + (" or --save." if blend_mode else "."))
    if args.lines is not None and args.lines < 1:
        raise InputError(f"--lines must be a positive integer, got {args.lines}.")
    if args.density is not None and not (np.isfinite(args.density) and args.density > 0):
        raise InputError(f"--density must be a positive number, got {args.density}.")
    if args.resolution is not None and args.resolution < 2:
        raise InputError(f"--resolution must be at least 2 pixels, got {args.resolution}.")
    from .visibility import MAX_RESOLUTION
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
    from .writers import check_path
    frames = parse_frames(args.frames) if args.frames else None
    if frames is not None and len(frames) > 1:
        for flag, p in (("svg", args.svg), ("ps", args.ps), ("png", args.png)):
            if p and "#" not in p:
                ext = os.path.splitext(p)[1] or "." + flag
                raise InputError(f"--frames {args.frames} renders {len(frames)} frames: put #### in the "
                                 f"--{flag} path for the frame number (e.g. out_####{ext}).")
    for p in (args.svg, args.ps, args.png, args.stats, args.save):
        if p:
            check_path(frame_path(p, frames[0] if frames else 0))
    seen = {}
    for flag, p in (("--svg", args.svg), ("--ps", args.ps), ("--png", args.png), ("--stats", args.stats),
                    ("--save", args.save)):
        if p:
            key = os.path.realpath(frame_path(p, frames[0] if frames else 0))
            if key in seen:
                raise InputError(f"{seen[key]} and {flag} name the same file {p}; give each output its own path.")
            seen[key] = flag
    text = args.text
    if args.text_file:
        try:
            with open(args.text_file, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise InputError(f"cannot read --text-file {args.text_file}: {e.strerror or e}.") from None
        except UnicodeDecodeError:
            raise InputError(f"--text-file {args.text_file} is not UTF-8 text.") from None
    if args.font and os.path.isdir(args.font):
        raise InputError(f"--font {args.font} is a directory, not a font file.")
    if args.font and not os.path.isfile(args.font):
        raise InputError(f"font file {args.font} does not exist.")
    options = parse_opts(args.opt, style)
    mod = importlib.import_module(STYLES[style].module)
    ofa = getattr(mod, "options_from_args", None)
    if callable(ofa):
        options.update(ofa(args))
    if args.resolution is not None:
        options.setdefault("zbuffer_resolution", args.resolution)
    if blend_mode:
        return _run_blend(args, style, text, options, frames, t_start)
    t = time.perf_counter()
    scene = build_scene(model=args.model, view=args.view, light=args.light, ortho=args.ortho,
                        page=args.page, width=args.width, height=args.height, margin_mm=args.margin)
    scene = _zoomed(scene, args)
    secs["scene"] = time.perf_counter() - t
    depth_map = None
    if getattr(args, "outline", False) and style != "boundary":
        # one depth map for the style and its outlines
        from .visibility import zbuffer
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
    stats.setdefault("strokes", len(drawing))
    stats.update(style=style, model=args.model or args.blend or "<blender scene>", visibility="zbuffer",
                 page_mm=list(drawing.page_size), outputs=[p for p in (args.svg, args.ps, args.png) if p])
    secs["write"] = write_outputs(drawing, svg=args.svg, ps=args.ps, png=args.png, dpi=args.dpi)
    secs["total"] = time.perf_counter() - t_start
    stats["seconds"] = secs
    if args.stats:
        write_outputs(drawing, stats=args.stats, stats_data=stats)
    return stats


def _blend_session(path):
    try:
        import bpy  # noqa: F401
        from ..ui.batch import BlendSession
    except ImportError as e:
        raise InputError(f"--blend needs Blender's bpy module ({e}); run inside 'blender -b' or install bpy.") from None
    return BlendSession(path)


def _run_blend(args, style, text, options, frames, t_start):
    """The Blender-scene branch of :func:`run`: every visible SURFACE object, the scene camera
    (or ``--view``) and first light (or ``--light``), at each of ``frames`` (None: the current
    frame); outputs per frame (``####`` -> frame number), optional ``--save`` copy of the file.
    All files are written at the end, all or none."""
    from .visibility import zbuffer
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


__all__ = ["STYLES", "StyleSpec", "register_style", "style_function", "style_options", "parse_opts",
           "parse_option_value", "build_scene", "scene_from_blend", "render", "render_boundary",
           "write_outputs", "add_outline", "build_parser", "run", "main", "BOUNDARY_OPTIONS", "resolve_page"]
