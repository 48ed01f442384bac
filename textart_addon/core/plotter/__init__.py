"""Pen-plotter output: any :class:`~..drawing.Drawing` as pen paths of one width per pen,
optimised and written with vpype (an optional dependency of the core: imported only here).

    from textart_addon.core.plotter import PlotterOptions, plot, write_plot
    result = plot(drawing, PlotterOptions(pens=(0.3,)))
    write_plot(result, svg="out.svg", hpgl="out.hpgl", gcode="out.gcode")
    result.stats["after"]["pen_up_mm"]

Steps: :mod:`.plan` (tone -> passes per pen, :mod:`.passes` geometry), :mod:`.machine` (vpype
Document, linemerge / reloop / linesort per layer, travel and time, SVG / HPGL / G-code)."""
from __future__ import annotations

import os
import tempfile
import time
from dataclasses import field

import numpy as np

from ..errors import InputError, OutputError
from ..records import record
from .options import PlotterOptions, parse_pens, AXIDRAW_MAX_MM_S


def missing_vpype():
    return InputError("plotter output needs vpype: install vpype==1.15.0 and vpype-gcode==0.13.0 "
                      "(pip install -r requirements.txt).")


def vpype_available():
    try:
        import vpype  # noqa: F401
        import shapely  # noqa: F401
        return True
    except ImportError:
        return False


@record
class PlotResult:
    """What :func:`plot` returns: the optimised vpype document, the pen layers it was made from,
    the page, the options and the stats (counts, travel, time estimate)."""
    document: object                 # vpype.Document (px, y down), optimised
    layers: list                     # PenLayer (page mm) before optimisation
    page_size: tuple
    options: PlotterOptions
    stats: dict = field(default_factory=dict)

    def pen_drawing(self):
        """A :class:`Drawing` of the optimised pen paths, each stroked with its pen's width and
        colour (what the plotter inks: for PNG / PS previews and tone tests)."""
        from ..drawing import Drawing
        from .machine import PX_PER_MM
        w, h = self.page_size
        d = Drawing(self.page_size, title="TextArt plotter")
        for lid in sorted(self.document.layers):
            lc = self.document.layers[lid]
            if not len(lc):
                continue
            pen = float(lc.property("vp_pen_width")) / PX_PER_MM
            c = lc.property("vp_color")
            rgb = (c.red / 255, c.green / 255, c.blue / 255) if c is not None else (0.0, 0.0, 0.0)
            pts = [np.stack([z.real / PX_PER_MM, h - z.imag / PX_PER_MM], 1) for z in lc.lines if len(z)]
            d.add_many(pts, kind="polyline", width=pen, color=rgb, layer=str(lc.property("vp_name")),
                       style="plotter")
        return d


def plot(drawing, options=None):
    """Plan, convert and optimise ``drawing`` -> :class:`PlotResult` (stats: ``before`` and
    ``after`` optimisation travel figures, per-stage seconds, the plan's counts)."""
    from .plan import plan
    from .machine import to_document, optimize, travel, vpype_modules
    vpype_modules()
    opts = (options or PlotterOptions()).validated()
    secs = {}
    t = time.perf_counter()
    layers, info = plan(drawing, opts)
    secs["passes"] = time.perf_counter() - t
    if not layers:
        raise OutputError("the drawing has nothing a pen can draw (empty, or only paper-coloured strokes).")
    t = time.perf_counter()
    doc = to_document(layers, drawing.page_size, opts.margin)
    before = travel(doc, opts)
    secs["document"] = time.perf_counter() - t
    oinfo = {}
    if opts.optimize:
        t = time.perf_counter()
        doc, oinfo = optimize(doc, opts)
        secs["optimize"] = time.perf_counter() - t
    after = travel(doc, opts)
    stats = dict(info, pens_mm=list(opts.pen_widths), layers=[L.name for L in layers],
                 before=before, after=after, optimize=oinfo, seconds=secs,
                 pen_up_ratio=after["pen_up_mm"] / before["pen_up_mm"] if before["pen_up_mm"] > 0 else 0.0)
    return PlotResult(doc, layers, tuple(drawing.page_size), opts, stats)


def split_path(path, lid, name):
    """``out.svg`` -> ``out_pen1.svg`` (layer id ``lid``)."""
    root, ext = os.path.splitext(path)
    return f"{root}_pen{lid}{ext}"


def plot_files(result, svg=None, hpgl=None, gcode=None):
    """``[(path, text)]`` of the requested plotter files (``options.split``: one per layer)."""
    from . import machine as m
    doc, o = result.document, result.options
    jobs = []
    parts = [(None, doc)] if not o.split else [(lid, m.layer_document(doc, lid)) for lid in sorted(doc.layers)]
    for lid, d in parts:
        for path, fn in ((svg, m.svg_text), (hpgl, lambda x: m.hpgl_text(x, o.hpgl_device, o.hpgl_page)),
                         (gcode, lambda x: m.gcode_text(x, o.gcode_profile))):
            if path:
                jobs.append((path if lid is None else split_path(path, lid, ""), fn(d)))
    return jobs


def plot_temporaries(result, temps, svg=None, hpgl=None, gcode=None, png=None, ps=None, dpi=150):
    """Write the requested files to temporary files next to their targets, appending
    ``(tmp, path)`` to ``temps`` (commit with :func:`..pipeline.commit_temporaries`).  PNG / PS:
    the pen paths stroked with the pen widths.  Returns the list of target paths."""
    from ..writers import check_path, temp_dir_for, write_png, write_ps
    files = plot_files(result, svg, hpgl, gcode)
    for p, _ in files + [(p, None) for p in (png, ps) if p]:
        check_path(p)
    try:
        for p, text in files:
            fd, tmp = tempfile.mkstemp(prefix=".textart-", suffix=".tmp", dir=temp_dir_for(p))
            temps.append((tmp, p))
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
        if png or ps:
            pd = result.pen_drawing()
            for p, fn in ((png, lambda d, x: write_png(d, x, dpi=dpi)),
                          (ps, lambda d, x: write_ps(d, x, eps=str(ps).lower().endswith(".eps")))):
                if p:
                    fd, tmp = tempfile.mkstemp(prefix=".textart-", suffix=".tmp", dir=temp_dir_for(p))
                    os.close(fd)
                    temps.append((tmp, p))
                    fn(pd, tmp)
    except OSError as e:
        raise OutputError(f"cannot write plotter output: {e.strerror or e}.") from None
    return [str(p) for p, _ in files] + [str(p) for p in (png, ps) if p]


def write_plot(result, svg=None, hpgl=None, gcode=None, png=None, ps=None, dpi=150):
    """Write the requested files, all or none; returns the list of paths written."""
    from ..pipeline import commit_temporaries, discard_temporaries
    temps = []
    try:
        out = plot_temporaries(result, temps, svg, hpgl, gcode, png, ps, dpi)
        commit_temporaries(temps)
    finally:
        discard_temporaries(temps)
    return out


__all__ = ["PlotterOptions", "PlotResult", "plot", "write_plot", "plot_temporaries", "plot_files", "parse_pens",
           "vpype_available", "missing_vpype", "AXIDRAW_MAX_MM_S"]
