"""Plotter mode in the batch CLI: the flags come from
:class:`textart_addon.core.plotter.options.PlotterOptions` (``cli/flags.py`` GROUPS); this module
builds the options, sets the styles' plotter defaults and writes the plotter files (``--svg`` /
``--png`` / ``--ps`` then show the pen paths)."""
from __future__ import annotations


def options(args):
    """:class:`PlotterOptions` from the given flags (validated by the model)."""
    from ..core.plotter.options import PlotterOptions
    from .flags import flag_values
    return PlotterOptions.from_kwargs(**flag_values(args, PlotterOptions))


def style_defaults(style, popts, options):
    """Plotter-mode defaults of the styles (only where the user left the default): hatch lines
    one (narrowest) pen wide.  Text keeps its widths (0.6 % .. 7 % of the line height): outlines
    thinner than the pen get one pass, so pick a pen of about a third of the widest outline."""
    if style == "hatch" and "line_width" in options.specs():
        if options.line_width == options.spec("line_width").default:
            return options.replace(line_width=popts.pen_widths[0])
    return options


def run(args, drawing, stats, popts, out, temps, frame=None):
    """Pen paths of ``drawing`` written to temporary files of the requested outputs (appended
    to ``temps``, committed by the caller with the rest); stats['plotter'] filled.  ``frame``
    (a ``--blend`` scene's frame number): '#' runs of the paths become it.
    Returns the seconds spent."""
    import time
    from ..core.plotter import plot, plot_temporaries
    from ..core.pipeline import frame_path
    t = time.perf_counter()
    res = plot(drawing, popts)
    fp = (lambda p: p) if frame is None else (lambda p: frame_path(p, frame))
    written = plot_temporaries(res, temps, svg=fp(out.svg), hpgl=fp(popts.hpgl), gcode=fp(popts.gcode),
                               png=fp(out.png), ps=fp(out.ps), dpi=out.dpi)
    st = dict(res.stats)
    st["outputs"] = written
    stats["plotter"] = st
    stats["outputs"] = written
    return time.perf_counter() - t
