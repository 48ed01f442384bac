"""Plotter options, declared in the project's typed options model (:mod:`..options.base`): every
field has a default, bounds, unit and help; the batch-CLI flags (``--plotter``, ``--pen``,
``--pens``, ``--hpgl`` ...) are generated from them (``cli/flags.py`` lists this class) and the
Blender operator's properties take their defaults and limits from them."""
from __future__ import annotations

import math

from ..errors import InputError
from ..options.base import Options, options_class, opt

# AxiDraw defaults (AxiDraw software: speed_pendown 25 %, speed_penup 75 % of the 8.6979 in/s
# high-resolution XY limit = 220.9 mm/s; a pen lift and a pen lower each take ~0.15 s at the
# default servo rates).  Acceleration is not modelled: the estimate is a lower bound.
AXIDRAW_MAX_MM_S = 8.6979 * 25.4


def parse_pens(text):
    """``'0.2,0.5'`` (or a sequence of numbers) -> ``(0.2, 0.5)`` (InputError on bad text)."""
    if isinstance(text, (tuple, list)):
        items = list(text)
    else:
        items = [x for x in str(text).replace(" ", "").split(",") if x]
    try:
        vals = tuple(float(x) for x in items)
    except (TypeError, ValueError):
        vals = ()
    if not vals:
        raise InputError(f"--pens must be comma-separated pen widths in mm (e.g. 0.2,0.5), got {text!r}.")
    return vals


@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class PlotterOptions(Options):
    """Pen-plotter output (core/plotter, vpype): pens, fills, travel optimisation, files."""
    _label = "plotter"
    plotter: bool = opt(False, "pen-plotter mode: pen paths of one width per pen (tone as passes), "
                               "optimised with vpype; --svg/--png/--ps then show the pen paths",
                        flag="--plotter", cli={"action": "store_true"})
    pen: float = opt(None, "pen width (one pen)", unit="mm", kind="float", lo=0.01, hi=10.0,
                     flag="--pen", cli={"metavar": "MM"})
    pens: str = opt(None, "several pens, comma-separated (tone bands -> one layer each), e.g. 0.2,0.5",
                    kind="str", flag="--pens", cli={"metavar": "MM,MM"})
    fill: str = opt("concentric", "filled shapes: concentric passes or hatch lines at the pen pitch",
                    choices=("concentric", "hatch"), flag="--plotter-fill")
    hatch_angle: float = opt(45.0, "angle of fill='hatch' lines", unit="degree", lo=-360.0, hi=360.0)
    tolerance: float = opt(0.05, "flattening of curves and of offsets (round joins)", unit="mm",
                           lo=1e-4, hi=1.0, flag="--plotter-tolerance")
    colors: int = opt(6, "colour mode: at most this many colour layers (k-means)", lo=1, hi=64)
    margin: float = opt(0.0, "nothing is drawn closer than this to the page edge", unit="mm",
                        lo=0.0, hi=1e4, flag="--plotter-margin")
    optimize: bool = opt(True, "optimise the travel with vpype (linemerge, reloop, linesort)",
                         flag="--no-optimize", cli={"action": "store_false"})
    merge_tolerance: float = opt(0.05, "vpype linemerge / reloop tolerance", unit="mm", lo=0.0, hi=10.0)
    optimize_seconds: float = opt(120.0, "time budget of the tour improvement rounds (2-opt, relocation) "
                                  "per drawing; they also stop when a round gains < 0.5 %",
                                  unit="s", lo=0.0, hi=1e5)
    two_opt_max_blocks: int = opt(6000, "vpype 2-opt over blocks (runs between long jumps) on layers "
                                  "of at most this many blocks", lo=0, hi=10**7)
    block_gap: float = opt(1.0, "blocks end at pen-up jumps longer than this", unit="mm", lo=0.0, hi=1e4)
    speed_down: float = opt(0.25 * AXIDRAW_MAX_MM_S, "pen-down speed for the time estimate (AxiDraw)",
                            unit="mm/s", lo=1e-3, hi=1e5, flag="--speed-down")
    speed_up: float = opt(0.75 * AXIDRAW_MAX_MM_S, "pen-up speed for the time estimate (AxiDraw)",
                          unit="mm/s", lo=1e-3, hi=1e5, flag="--speed-up")
    lift_time: float = opt(0.15, "seconds per pen lift and per pen lower", unit="s", lo=0.0, hi=60.0,
                           flag="--lift-time")
    split: bool = opt(False, "one file per pen: OUT_pen1.svg, OUT_pen2.svg ...", flag="--split-pens",
                      cli={"action": "store_true"})
    hpgl: str = opt(None, "HPGL file (vpype's devices; implies --plotter)", kind="str", flag="--hpgl",
                    cli={"metavar": "OUT"})
    gcode: str = opt(None, "G-code file (vpype-gcode; implies --plotter)", kind="str", flag="--gcode",
                     cli={"metavar": "OUT"})
    hpgl_device: str = opt("hp7475a", "vpype HPGL device", flag="--hpgl-device")
    hpgl_page: str = opt("auto", "the HPGL device's paper ('auto': the smallest that fits)",
                         flag="--hpgl-paper")
    gcode_profile: str = opt("gcodemm", "vpype-gcode gwrite profile", flag="--gcode-profile")

    def __post_init__(self):
        if isinstance(self.pens, (tuple, list)) or isinstance(self.pens, (int, float)) and not isinstance(self.pens, bool):
            vals = self.pens if isinstance(self.pens, (tuple, list)) else (self.pens,)
            object.__setattr__(self, "pens", ",".join(repr(float(x)) if isinstance(x, (int, float)) else str(x)
                                                      for x in vals))
        super().__post_init__()

    def check(self):
        if self.pen is not None and self.pens is not None:
            raise InputError("give either --pen or --pens, not both.")
        ws = self.pen_widths
        if not all(math.isfinite(p) and 0.01 <= p <= 10 for p in ws):
            raise InputError(f"--pens must be between 0.01 and 10 mm, got {self.pens}.")
        if len(set(ws)) != len(ws):
            raise InputError(f"--pens must differ, got {self.pens}.")

    @property
    def enabled(self):
        """Plotter mode asked for (``--plotter``, or a plotter file)."""
        return bool(self.plotter or self.hpgl or self.gcode)

    @property
    def pen_widths(self):
        """The pens (mm), narrowest first."""
        if self.pens is not None:
            return tuple(sorted(parse_pens(self.pens)))
        return (0.3 if self.pen is None else float(self.pen),)

    def validated(self):
        return self


FIELDS = {n: s.default for n, s in PlotterOptions.specs().items()}

__all__ = ["PlotterOptions", "parse_pens", "AXIDRAW_MAX_MM_S", "FIELDS"]
