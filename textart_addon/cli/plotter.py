"""Batch-CLI flags of plotter mode (``--plotter``, ``--pen``/``--pens``, ``--hpgl``, ``--gcode``
...) -> :class:`textart_addon.core.plotter.PlotterOptions`; the run hook that turns the rendered
drawing into pen paths and writes the plotter files (``--svg`` / ``--png`` / ``--ps`` then show
the pen paths)."""
from __future__ import annotations

from ..core.errors import InputError


def add_arguments(ap):
    from ..core.plotter.options import PlotterOptions as O
    g = ap.add_argument_group("plotter (needs vpype)")
    g.add_argument("--plotter", action="store_true",
                   help="pen-plotter mode: pen paths of one width per pen (tone as passes), "
                        "optimised with vpype; --svg/--png/--ps show the pen paths")
    g.add_argument("--pen", type=float, metavar="MM", help=f"pen width in mm (default {O.pens[0]:g})")
    g.add_argument("--pens", metavar="MM,MM", help="several pens (tone bands -> one layer each), e.g. 0.2,0.5")
    g.add_argument("--plotter-fill", choices=("concentric", "hatch"), default=None,
                   help="filled shapes: concentric passes (default) or hatch lines at the pen pitch")
    g.add_argument("--hpgl", metavar="OUT", help="HPGL file (vpype's devices; implies --plotter)")
    g.add_argument("--gcode", metavar="OUT", help="G-code file (vpype-gcode; implies --plotter)")
    g.add_argument("--hpgl-device", default=None, help=f"vpype HPGL device (default {O.hpgl_device})")
    g.add_argument("--hpgl-paper", default=None, help="the device's paper name (default: smallest that fits)")
    g.add_argument("--gcode-profile", default=None, help=f"vpype-gcode profile (default {O.gcode_profile})")
    g.add_argument("--split-pens", action="store_true", help="one file per pen: OUT_pen1.svg, OUT_pen2.svg ...")
    g.add_argument("--plotter-margin", type=float, default=None, metavar="MM",
                   help="nothing is drawn closer than this to the page edge (default 0)")
    g.add_argument("--plotter-tolerance", type=float, default=None, metavar="MM",
                   help=f"flattening / offset tolerance (default {O.tolerance:g} mm)")
    g.add_argument("--speed-down", type=float, default=None, metavar="MM_S",
                   help=f"pen-down speed for the time estimate (default AxiDraw {O.speed_down:.1f} mm/s)")
    g.add_argument("--speed-up", type=float, default=None, metavar="MM_S",
                   help=f"pen-up speed (default AxiDraw {O.speed_up:.1f} mm/s)")
    g.add_argument("--lift-time", type=float, default=None, metavar="S",
                   help=f"seconds per pen lift and per pen lower (default {O.lift_time:g})")
    g.add_argument("--no-optimize", action="store_true", help="keep the drawing's order (no vpype sorting)")


def wanted(args):
    return bool(getattr(args, "plotter", False) or getattr(args, "hpgl", None) or getattr(args, "gcode", None))


def options(args):
    """:class:`PlotterOptions` from the flags (validated)."""
    from dataclasses import replace
    from ..core.plotter import PlotterOptions, parse_pens
    if args.pen is not None and args.pens:
        raise InputError("give either --pen or --pens, not both.")
    o = PlotterOptions()
    kw = {}
    if args.pen is not None:
        kw["pens"] = (args.pen,)
    if args.pens:
        kw["pens"] = parse_pens(args.pens)
    for flag, key in (("plotter_fill", "fill"), ("hpgl_device", "hpgl_device"), ("hpgl_paper", "hpgl_page"),
                      ("gcode_profile", "gcode_profile"), ("plotter_margin", "margin"),
                      ("plotter_tolerance", "tolerance"), ("speed_down", "speed_down"),
                      ("speed_up", "speed_up"), ("lift_time", "lift_time")):
        v = getattr(args, flag, None)
        if v is not None:
            kw[key] = v
    if args.split_pens:
        kw["split"] = True
    if args.no_optimize:
        kw["optimize"] = False
    return replace(o, **kw).validated()


def style_defaults(style, opts, options):
    """Plotter-mode defaults of the styles (only where the user gave nothing): hatch lines one
    (narrowest) pen wide.  Text keeps its widths (0.6 % .. 7 % of the line height): outlines
    thinner than the pen get one pass, so pick a pen of about a third of the widest outline."""
    if style == "hatch":
        options.setdefault("line_width", opts.pens[0])


def run(args, drawing, stats, popts, temps):
    """Pen paths of ``drawing`` written to temporary files of the requested outputs (appended
    to ``temps``, committed by the caller with the rest); stats['plotter'] filled.
    Returns the seconds spent."""
    import time
    from ..core.plotter import plot, plot_temporaries
    t = time.perf_counter()
    res = plot(drawing, popts)
    written = plot_temporaries(res, temps, svg=args.svg, hpgl=args.hpgl, gcode=args.gcode,
                               png=args.png, ps=args.ps, dpi=args.dpi)
    st = dict(res.stats)
    st["outputs"] = written
    stats["plotter"] = st
    stats["outputs"] = written
    return time.perf_counter() - t
