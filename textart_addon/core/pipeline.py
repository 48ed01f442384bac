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

import importlib
import json
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from .errors import TextArtError, InputError, OutputError
from .scene.camera import Camera, page_size as _page_size
from .scene.lights import Light, Scene

DEFAULT_VIEW = (1.0, -2.0, 1.0)
VISIBILITY_METHODS = ("zbuffer", "cycles", "bvh")
BLENDER_DEPTH_RESOLUTION = 1000       # default pixels (larger side) of the Cycles / BVH depth map
DEFAULT_LIGHT = (1.0, -1.0, 1.5)
MAX_FRAMES = 100_000                  # --frames refuses more (a typo such as 1-99999999)


@dataclass
class StyleSpec:
    name: str
    module: str
    function: str
    options_attr: str | None = None     # dict {name: (default, help)} in the module
    help: str = ""


STYLES = {
    "text": StyleSpec("text", "textart_addon.core.styles.text.render", "render_text", "TEXT_OPTIONS",
                      "half-toned text on the surfaces (paper 000)"),
    "hatch": StyleSpec("hatch", "textart_addon.core.styles.hatch.render", "render_hatch", None,
                       "adaptive isoparametric hatching (paper 001)"),
    "boundary": StyleSpec("boundary", "textart_addon.core.styles.boundary", "render_boundary", "BOUNDARY_OPTIONS",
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
        from .scene.camera import sample_surfaces
        q = probe.project(sample_surfaces(surfaces, 16))
        ext = q.max(0) - q.min(0)
        size = (max(pw, ph), min(pw, ph)) if ext[0] > ext[1] else (min(pw, ph), max(pw, ph))
    else:
        size = resolve_page(page, width, height)
    cam = Camera.from_view(surfaces, view, ortho=ortho, page=size, margin_mm=margin_mm)
    names = [getattr(s, "name", None) or f"{model or 'surface'}{i}" for i, s in enumerate(surfaces)]
    return Scene(surfaces, cam, [Light.directional(light)], names=names,
                 meta={"model": model, "view": view.tolist(), "light": light.tolist(), "ortho": bool(ortho)})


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


def add_outline(drawing, scene, depth_map=None, width=0.35, resolution=None, **options):
    """``--outline``: append the visible silhouettes and boundaries of the scene
    (:func:`textart_addon.core.styles.outline.outline_drawing`) to ``drawing`` as the layer 'outline'.
    Returns the outline stats (without seconds)."""
    from .styles.outline import outline_drawing, merge_outline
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


def commit_temporaries(temps):
    """Move every ``(tmp, path)`` of ``temps`` into place, all or nothing
    (:func:`textart_addon.core.files.commit_all`: on failure every target is as it was)."""
    from .files import commit_all
    commit_all(temps)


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
        out.append(range(a, b + 1, step))
    n = sum(len(r) for r in out)              # counted before any list is made
    if n > MAX_FRAMES:
        raise InputError(f"--frames {text!r} asks for {n} frames; the limit is {MAX_FRAMES}.")
    return list(dict.fromkeys(f for r in out for f in r))


def frame_path(path, frame):
    """``path`` with every run of ``#`` replaced by the zero-padded ``frame`` (Blender's
    ``####`` convention); unchanged when it has no ``#``."""
    if not path or "#" not in path:
        return path
    import re
    return re.sub(r"#+", lambda m: f"{int(frame):0{len(m.group(0))}d}", path)


__all__ = ["STYLES", "StyleSpec", "register_style", "style_function", "style_options",
           "build_scene", "render", "write_outputs", "write_temporaries", "commit_temporaries",
           "discard_temporaries", "add_outline", "resolve_page", "parse_frames", "frame_path",
           "DEFAULT_VIEW", "DEFAULT_LIGHT", "VISIBILITY_METHODS", "BLENDER_DEPTH_RESOLUTION"]
