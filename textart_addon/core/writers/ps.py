"""PostScript / EPS writer.

Coordinates are page millimetres (the prologue scales by 72/25.4), origin bottom-left as in the
drawing, so no flip is needed.  Round caps and joins as in the SVG writer; cubic chains use
``curveto``; variable-width strokes are filled outlines (``fill``, nonzero rule).
``%%BoundingBox`` / ``%%HiResBoundingBox``: the whole page for PS, the ink box for EPS (in points)."""
from __future__ import annotations

import math

import numpy as np

from . import fmt, stroke_outline, write_text_atomic

PT_PER_MM = 72.0 / 25.4


def _path(pts, kind, closed):
    out = [f"{fmt(pts[0][0])} {fmt(pts[0][1])} m"]
    if kind == "cubic" and len(pts) >= 4:
        for i in range(1, len(pts) - 1, 3):
            a, b, c = pts[i], pts[i + 1], pts[i + 2]
            out.append(f"{fmt(a[0])} {fmt(a[1])} {fmt(b[0])} {fmt(b[1])} {fmt(c[0])} {fmt(c[1])} c")
    else:
        for p in pts[1:]:
            out.append(f"{fmt(p[0])} {fmt(p[1])} l")
        if len(pts) == 1 and not closed:
            out.append(f"{fmt(pts[0][0])} {fmt(pts[0][1])} l")
    if closed:
        out.append("h")
    return out


def _rgb(c):
    return f"{fmt(c[0], 4)} {fmt(c[1], 4)} {fmt(c[2], 4)} rgb"


def ps_string(drawing, eps=False):
    """The PostScript (or EPS) program of ``drawing`` as a string (validated)."""
    drawing.validate()
    w, h = drawing.page_size
    if eps:
        bb = drawing.bbox()
        lo = np.maximum(bb[0], 0.0) if drawing.background is None else np.zeros(2)
        hi = np.minimum(bb[1], [w, h]) if drawing.background is None else np.array([w, h])
        if np.any(hi <= lo):
            lo, hi = np.zeros(2), np.array([w, h])
    else:
        lo, hi = np.zeros(2), np.array([w, h])
    blo, bhi = lo * PT_PER_MM, hi * PT_PER_MM
    L = ["%!PS-Adobe-3.0 EPSF-3.0" if eps else "%!PS-Adobe-3.0",
         "%%Creator: TextArt",
         f"%%Title: {drawing.title}",
         f"%%BoundingBox: {math.floor(blo[0])} {math.floor(blo[1])} {math.ceil(bhi[0])} {math.ceil(bhi[1])}",
         f"%%HiResBoundingBox: {fmt(blo[0], 3)} {fmt(blo[1], 3)} {fmt(bhi[0], 3)} {fmt(bhi[1], 3)}",
         "%%LanguageLevel: 2",
         "%%Pages: 1",
         "%%EndComments",
         "%%BeginProlog",
         "/m {moveto} bind def /l {lineto} bind def /c {curveto} bind def /h {closepath} bind def",
         "/rgb {setrgbcolor} bind def /w {setlinewidth} bind def /s {stroke} bind def /f {fill} bind def",
         "%%EndProlog",
         "%%BeginSetup"]
    if not eps:
        L.append(f"<< /PageSize [{fmt(w * PT_PER_MM, 3)} {fmt(h * PT_PER_MM, 3)}] >> setpagedevice")
    L += ["%%EndSetup", "%%Page: 1 1", "gsave", f"{fmt(PT_PER_MM, 8)} dup scale",
          "1 setlinecap 1 setlinejoin"]
    if drawing.background is not None:
        L += [_rgb(drawing.background), f"0 0 {fmt(w)} {fmt(h)} rectfill"]
    for name, strokes in drawing.by_layer().items():
        L.append(f"% layer: {name.replace(chr(10), ' ')}")
        for s in strokes:
            if s.variable_width:
                if s.fill is not None:
                    L.append(_rgb(s.fill))
                    L += _path(s.page, s.kind, True)
                    L.append("f")
                P, W = s.flatten()
                polys = stroke_outline(P, W, closed=s.closed)
                if polys:
                    L.append(_rgb(s.color))
                    for poly in polys:
                        L += _path(poly, "polyline", True)
                    L.append("f")
                continue
            width = s.node_widths()[0] if s.widths is not None and len(s.widths) else s.width
            if s.fill is not None:
                L.append(_rgb(s.fill))
                L += _path(s.page, s.kind, True)
                L.append("f")
            if width > 0:
                L += [_rgb(s.color), f"{fmt(width)} w"]
                L += _path(s.page, s.kind, s.closed)
                L.append("s")
    L += ["grestore", "showpage", "%%Trailer", "%%EOF"]
    return "\n".join(L) + "\n"


def write_ps(drawing, path_or_stream, eps=False):
    """Write ``drawing`` as PostScript (``eps=True``: EPS) to a path (atomically) or a stream."""
    return write_text_atomic(path_or_stream, ps_string(drawing, eps=eps))


__all__ = ["write_ps", "ps_string", "PT_PER_MM"]
