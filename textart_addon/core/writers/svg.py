"""SVG writer: mm page size + viewBox in mm, one Inkscape layer per drawing layer.

Page coordinates (origin bottom-left, y up) are flipped to SVG's (origin top-left, y down).
Constant-width strokes become ``<path>`` with ``stroke-width``; cubic chains use ``C``;
variable-width strokes become filled outline paths (``fill-rule="nonzero"``)."""
from __future__ import annotations

from xml.sax.saxutils import escape, quoteattr

from . import fmt, hex_color, stroke_outline, write_text_atomic


def _path_d(pts, h, kind, closed):
    def xy(p):
        return f"{fmt(p[0])} {fmt(h - p[1])}"
    parts = [f"M{xy(pts[0])}"]
    if kind == "cubic" and len(pts) >= 4:
        for i in range(1, len(pts) - 1, 3):
            parts.append(f"C{xy(pts[i])} {xy(pts[i + 1])} {xy(pts[i + 2])}")
    else:
        if len(pts) > 1:
            parts.append("L" + " ".join(xy(p) for p in pts[1:]))
        elif not closed:
            parts.append(f"L{xy(pts[0])}")       # a dot: round caps draw it
    if closed:
        parts.append("Z")
    return "".join(parts)


def _stroke_elements(s, h):
    out = []
    if s.variable_width:
        P, W = s.flatten()
        polys = stroke_outline(P, W, closed=s.closed)
        if s.fill is not None:
            out.append(f'<path d="{_path_d(s.page, h, s.kind, True)}" fill="{hex_color(s.fill)}" stroke="none"/>')
        if polys:
            d = "".join(_path_d(poly, h, "polyline", True) for poly in polys)
            out.append(f'<path d="{d}" fill="{hex_color(s.color)}" fill-rule="nonzero" stroke="none"/>')
        return out
    d = _path_d(s.page, h, s.kind, s.closed)
    width = s.node_widths()[0] if s.widths is not None and len(s.widths) else s.width
    fill = hex_color(s.fill) if s.fill is not None else "none"
    if width > 0:
        out.append(f'<path d="{d}" fill="{fill}" stroke="{hex_color(s.color)}" '
                   f'stroke-width="{fmt(width)}"/>')
    elif s.fill is not None:
        out.append(f'<path d="{d}" fill="{fill}" stroke="none"/>')
    return out


def svg_string(drawing):
    """The SVG document of ``drawing`` as a string (validated)."""
    drawing.validate()
    w, h = drawing.page_size
    lines = ['<?xml version="1.0" encoding="UTF-8" standalone="no"?>',
             f'<svg xmlns="http://www.w3.org/2000/svg" '
             f'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
             f'version="1.1" width="{fmt(w)}mm" height="{fmt(h)}mm" viewBox="0 0 {fmt(w)} {fmt(h)}">',
             f"<title>{escape(drawing.title)}</title>"]
    if drawing.background is not None:
        lines.append(f'<rect id="background" x="0" y="0" width="{fmt(w)}" height="{fmt(h)}" '
                     f'fill="{hex_color(drawing.background)}" stroke="none"/>')
    for k, (name, strokes) in enumerate(drawing.by_layer().items()):
        lines.append(f'<g id="layer{k + 1}" inkscape:groupmode="layer" inkscape:label={quoteattr(name)} '
                     f'stroke-linecap="round" stroke-linejoin="round">')
        for s in strokes:
            lines.extend(_stroke_elements(s, h))
        lines.append("</g>")
    lines.append("</svg>")
    return "\n".join(lines) + "\n"


def write_svg(drawing, path_or_stream):
    """Write ``drawing`` as SVG to a path (atomically) or a text stream; returns the path."""
    return write_text_atomic(path_or_stream, svg_string(drawing))


__all__ = ["write_svg", "svg_string"]
