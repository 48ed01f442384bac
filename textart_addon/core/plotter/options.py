"""Plotter options: one frozen dataclass (until the project's typed options model lands).

Every field has a default, bounds and a unit in :data:`FIELDS` (used by the CLI and the Blender
operator to declare their flags / properties, and by :meth:`PlotterOptions.validated`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from ..errors import InputError

# AxiDraw defaults (AxiDraw software: speed_pendown 25 %, speed_penup 75 % of the 8.6979 in/s
# high-resolution XY limit = 220.9 mm/s; a pen lift and a pen lower each take ~0.15 s at the
# default servo rates).  Acceleration is not modelled: the estimate is a lower bound.
AXIDRAW_MAX_MM_S = 8.6979 * 25.4


@dataclass(frozen=True)
class PlotterOptions:
    pens: tuple = (0.3,)                 # pen widths in mm (several: tone bands -> one layer each)
    fill: str = "concentric"             # filled shapes: 'concentric' passes or 'hatch' lines
    hatch_angle: float = 45.0            # degree, fill='hatch'
    tolerance: float = 0.05              # mm: flattening of curves and offsets (round joins)
    colors: int = 6                      # colour mode: at most this many colour layers
    margin: float = 0.0                  # mm: nothing is drawn closer than this to the page edge
    optimize: bool = True                # vpype linemerge + reloop + linesort per layer
    merge_tolerance: float = 0.05        # mm: vpype linemerge tolerance
    two_opt_max_lines: int = 3000        # linesort --two-opt on layers of at most this many lines
    two_opt_max_blocks: int = 6000       # big layers: at most this many blocks for the 2-opt
    block_gap: float = 1.0               # mm: big layers: 2-opt over the blocks between longer jumps
    or_opt: bool = True                  # big layers: Or-opt moves of lines next to nearer ones
    seam_rounds: int = 3                 # closed lines start nearest the pen, then linesort again
    speed_down: float = 0.25 * AXIDRAW_MAX_MM_S    # mm/s pen down
    speed_up: float = 0.75 * AXIDRAW_MAX_MM_S      # mm/s pen up
    lift_time: float = 0.15              # s per pen lift and per pen lower
    split: bool = False                  # one file per pen (layer): OUT_pen1.svg, ...
    hpgl_device: str = "hp7475a"         # vpype HPGL device (vpype's built-in configs)
    hpgl_page: str = "auto"              # vpype paper name of the device ('auto': from the page)
    gcode_profile: str = "gcodemm"       # vpype-gcode gwrite profile

    def validated(self):
        """A copy with normalised types; raises :class:`InputError` on bad values."""
        try:
            pens = tuple(sorted(float(p) for p in (self.pens if hasattr(self.pens, "__iter__") else [self.pens])))
        except (TypeError, ValueError):
            raise InputError(f"pen widths must be numbers of mm, got {self.pens!r}.") from None
        if not pens or not all(math.isfinite(p) and 0.01 <= p <= 10 for p in pens):
            raise InputError(f"pen widths must be between 0.01 and 10 mm, got {list(self.pens)}.")
        if len(set(pens)) != len(pens):
            raise InputError(f"pen widths must differ, got {list(self.pens)}.")
        if self.fill not in ("concentric", "hatch"):
            raise InputError(f"plotter fill must be 'concentric' or 'hatch', got {self.fill!r}.")
        for name, lo, hi in (("tolerance", 1e-4, 1.0), ("margin", 0.0, 1e4), ("merge_tolerance", 0.0, 10.0),
                             ("speed_down", 1e-3, 1e5), ("speed_up", 1e-3, 1e5), ("lift_time", 0.0, 60.0),
                             ("hatch_angle", -360.0, 360.0)):
            v = getattr(self, name)
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise InputError(f"plotter {name} must be a number, got {v!r}.") from None
            if not (math.isfinite(v) and lo <= v <= hi):
                raise InputError(f"plotter {name} must be between {lo:g} and {hi:g}, got {v:g}.")
        if int(self.colors) < 1:
            raise InputError(f"plotter colors must be at least 1, got {self.colors}.")
        return replace(self, pens=pens, colors=int(self.colors), seam_rounds=max(0, int(self.seam_rounds)),
                       two_opt_max_lines=int(self.two_opt_max_lines),
                       two_opt_max_blocks=int(self.two_opt_max_blocks))


def parse_pens(text):
    """``'0.2,0.5'`` -> ``(0.2, 0.5)`` (InputError on bad text)."""
    try:
        vals = tuple(float(x) for x in str(text).replace(" ", "").split(",") if x)
    except ValueError:
        raise InputError(f"--pens must be comma-separated pen widths in mm (e.g. 0.2,0.5), got {text!r}.") from None
    if not vals:
        raise InputError(f"--pens must be comma-separated pen widths in mm (e.g. 0.2,0.5), got {text!r}.")
    return vals


FIELDS = {f.name: f.default for f in fields(PlotterOptions)}

__all__ = ["PlotterOptions", "parse_pens", "AXIDRAW_MAX_MM_S", "FIELDS"]
