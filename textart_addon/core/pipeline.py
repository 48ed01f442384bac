"""Batch pipeline: options -> Scene -> style -> Drawing -> files + stats (used by the batch CLI,
:mod:`textart_addon.cli`).

Styles come from the one registry, :mod:`textart_addon.core.styles` (``STYLES``); their options
are the typed options of :mod:`textart_addon.core.options`.
"""
from __future__ import annotations

import json
import os
import time

import numpy as np

from .errors import TextArtError, InputError, OutputError
from .options import OutlineOptions
from .geometry.columns import col_max, col_min
from .scene.camera import Camera, page_size as _page_size, sample_surfaces
from .scene.lights import Light, Scene
from .styles import STYLES, get_style, render_style, StyleResult

DEFAULT_VIEW = (1.0, -2.0, 1.0)
VISIBILITY_METHODS = ("zbuffer", "cycles", "bvh")
BLENDER_DEPTH_RESOLUTION = 1000       # default pixels (larger side) of the Cycles / BVH depth map
DEFAULT_LIGHT = (1.0, -1.0, 1.5)
MAX_FRAMES = 100_000                  # --frames refuses more (a typo such as 1-99999999)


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
    pts = None
    if auto:
        base = page.strip()[:-4].rstrip("-_ ") or "A4"
        pw, ph = resolve_page(base)
        pts = sample_surfaces(surfaces, 24)           # the fitting samples, shared by both steps
        # the picture's aspect ratio: the unfitted camera's (fitting only scales and shifts it)
        q = Camera.view_probe(pts, view, ortho=ortho, page=(pw, ph)).project(pts)
        ext = col_max(q) - col_min(q)
        size = (max(pw, ph), min(pw, ph)) if ext[0] > ext[1] else (min(pw, ph), max(pw, ph))
    else:
        size = resolve_page(page, width, height)
    cam = Camera.from_view(surfaces, view, ortho=ortho, page=size, margin_mm=margin_mm, points=pts)
    names = [getattr(s, "name", None) or f"{model or 'surface'}{i}" for i, s in enumerate(surfaces)]
    return Scene(surfaces, cam, [Light.directional(light)], names=names,
                 meta={"model": model, "view": view.tolist(), "light": light.tolist(), "ortho": bool(ortho)})


# ---------------------------------------------------------------------------- render + write
def render(scene, style="boundary", options=None, *, depth_map=None, progress=None,
           **kwargs) -> StyleResult:
    """Render ``scene`` with the registered style ``style``: an options object of the style
    (``STYLES[style].options``), or its fields as keyword arguments -> ``StyleResult``."""
    return render_style(scene, style, options, depth_map=depth_map, progress=progress, **kwargs)


def add_outline(drawing, scene, options=None, *, depth_map=None, resolution=None, **kwargs):
    """``--outline``: append the visible silhouettes and boundaries of the scene
    (:func:`textart_addon.core.styles.outline.outline_style`, ``options`` an
    :class:`OutlineOptions` or its fields as keywords) to ``drawing`` as the layer 'outline'.
    ``resolution``: the depth map's when none is given.  Returns the outline stats (without
    seconds)."""
    from .styles.outline import outline_style, merge_outline
    if resolution is not None:
        kwargs.setdefault("zbuffer_resolution", int(resolution))
    if options is None:
        options = OutlineOptions.from_kwargs(**kwargs)
    elif kwargs:
        options = options.replace(**kwargs)
    od, ost = outline_style(scene, options, depth_map=depth_map)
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
    from .writers import write_svg, write_ps, check_path, temp_dir_for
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
                from .writers import write_png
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
    """Remove every temporary file of ``temps`` (a failed run leaves nothing behind)."""
    from .files import unlink_quietly
    unlink_quietly(tmp for tmp, _ in temps)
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


__all__ = ["STYLES", "get_style", "StyleResult",
           "build_scene", "render", "write_outputs", "write_temporaries", "commit_temporaries",
           "discard_temporaries", "add_outline", "resolve_page", "parse_frames", "frame_path",
           "DEFAULT_VIEW", "DEFAULT_LIGHT", "VISIBILITY_METHODS", "BLENDER_DEPTH_RESOLUTION"]
