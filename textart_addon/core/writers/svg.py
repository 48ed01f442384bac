"""SVG writer: mm page size + viewBox in mm, one Inkscape layer per drawing layer.

Page coordinates (origin bottom-left, y up) are flipped to SVG's (origin top-left, y down).
Constant-width strokes become ``<path>`` with ``stroke-width``; cubic chains use ``C``;
variable-width strokes become filled outline paths (``fill-rule="nonzero"``)."""
from __future__ import annotations

import numpy as np

from . import (PathItems, clean_name, fmt, fmt_many, hex_color, hex_colors, outline_items,
               render_items_chunks, write_chunks_atomic, write_text_atomic)


_PRE = ("", "M", "C", "L", " ")


def escape(text):
    """``&``, ``<``, ``>`` as entities (what ``xml.sax.saxutils.escape`` does; that module
    imports ``urllib.request``, 18 ms of every run's start-up)."""
    return text.replace("&", "&amp;").replace(">", "&gt;").replace("<", "&lt;")


def quoteattr(text):
    """``text`` escaped and quoted as an attribute value, byte for byte what
    ``xml.sax.saxutils.quoteattr`` returns."""
    text = escape(text).replace("\n", "&#10;").replace("\r", "&#13;").replace("\t", "&#9;")
    if '"' not in text:
        return f'"{text}"'
    if "'" not in text:
        return f"'{text}'"
    return '"' + text.replace('"', "&quot;") + '"'


def _svg_codes(l, cubic, closed):
    x = np.where(l == 0, 1, np.where(cubic, np.where((l - 1) % 3 == 0, 2, 4), np.where(l == 1, 3, 4)))
    pre = np.stack([x, np.full_like(x, 4)], 1)
    return pre, np.zeros_like(pre)


def svg_bytes(drawing, packed=None):
    """The SVG document of ``drawing`` as UTF-8 bytes (validated; ``packed``: its
    :meth:`~..drawing.Drawing.packed` result, when the caller already has it)."""
    return b"".join(svg_chunks(drawing, packed))


def svg_chunks(drawing, packed=None):
    """The SVG document of ``drawing`` as an iterator of UTF-8 byte chunks (bounded memory:
    the numbers are formatted a chunk of strokes at a time).  Validation and the layout of
    the document happen before it returns, so errors come before anything is written."""
    from ..compound import compound_fills          # filled text: counters are holes
    drawing, packed = compound_fills(drawing, packed)
    P = drawing.validate(packed)
    w, h = drawing.page_size
    lines = ['<?xml version="1.0" encoding="UTF-8" standalone="no"?>',
             f'<svg xmlns="http://www.w3.org/2000/svg" '
             f'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
             f'version="1.1" width="{fmt(w)}mm" height="{fmt(h)}mm" viewBox="0 0 {fmt(w)} {fmt(h)}">',
             f"<title>{escape(clean_name(drawing.title))}</title>"]
    if drawing.background is not None:
        lines.append(f'<rect id="background" x="0" y="0" width="{fmt(w)}" height="{fmt(h)}" '
                     f'fill="{hex_color(drawing.background)}" stroke="none"/>')
    S = len(P)
    # Inkscape layers per style (the drawing's layers) with a sub-layer per source object
    src = P.source if isinstance(P.source, list) else [P.source] * S
    src_names = list(dict.fromkeys(src))
    src_pos = {x: i for i, x in enumerate(src_names)}
    src_idx = (np.fromiter(map(src_pos.__getitem__, src), np.int64, S) if len(src_names) > 1
               else np.zeros(S, np.int64))
    order = np.lexsort((src_idx, P.layer)) if S else np.zeros(0, np.int64)   # stable per key
    rank = np.empty(S, np.int64)
    rank[order] = np.arange(S)
    var = P.variable_width()
    cw = P.const_width()
    col = hex_colors(P.color)
    fil = hex_colors(P.fill)
    items = PathItems()
    # layer groups as empty items around their strokes
    lay_sorted = P.layer[order]
    src_sorted = src_idx[order]
    for k, name in enumerate(P.layer_names):
        sel = np.flatnonzero(lay_sorted == k)
        if not sel.size:
            continue
        items.add(int(sel[0]), -3, 0, 0, False, True,
                  [f'<g id="layer{k + 1}" inkscape:groupmode="layer" inkscape:label={quoteattr(clean_name(name))} '
                   f'stroke-linecap="round" stroke-linejoin="round">\n'], [""])
        items.add(int(sel[-1]), 1 << 41, 0, 0, False, True, [""], ["</g>\n"])
        subs = np.unique(src_sorted[sel])
        for j in subs.tolist():
            sname = src_names[j] if src_names else ""
            if not sname or sname == name or len(subs) < 2 and len(src_names) < 2:
                continue
            ss = sel[src_sorted[sel] == j]
            items.add(int(ss[0]), -2, 0, 0, False, True,
                      [f'<g id="layer{k + 1}-{j + 1}" inkscape:groupmode="layer" '
                       f'inkscape:label={quoteattr(clean_name(sname))}>\n'], [""])
            items.add(int(ss[-1]), 1 << 40, 0, 0, False, True, [""], ["</g>\n"])
    # constant width: stroked (with or without fill), or fill only
    cst = ~var
    ws = np.flatnonzero(cst & (cw > 0))
    if ws.size:
        wstr = fmt_many(cw[ws])
        z = P.closed[ws].tolist()
        hf = P.has_fill[ws].tolist()
        tails = [f'{"Z" if zc else ""}" fill="{fil[i] if f else "none"}" stroke="{col[i]}" stroke-width="{wv}"/>\n'
                 for i, zc, f, wv in zip(ws.tolist(), z, hf, wstr)]
        items.add(rank[ws], 0, P.start[ws], np.diff(P.start)[ws], P.cubic[ws], P.closed[ws],
                  ['<path d="'] * ws.size, tails)
    fo = np.flatnonzero(cst & ~(cw > 0) & P.has_fill)
    if fo.size:
        tails = [f'{"Z" if zc else ""}" fill="{fil[i]}" stroke="none"/>\n'
                 for i, zc in zip(fo.tolist(), P.closed[fo].tolist())]
        items.add(rank[fo], 0, P.start[fo], np.diff(P.start)[fo], P.cubic[fo], P.closed[fo],
                  ['<path d="'] * fo.size, tails)
    extra = []
    vi = np.flatnonzero(var)
    if vi.size:
        outline_items(P, rank, vi, items,
                      lambda i: '<path d="', lambda i: f'Z" fill="{fil[i]}" stroke="none"/>\n',
                      lambda i, j: '<path d="' if j == 0 else "",
                      lambda i, j, k: "Z" + (f'" fill="{col[i]}" fill-rule="nonzero" stroke="none"/>\n'
                                             if j == k - 1 else ""),
                      extra)
    pts = np.concatenate([P.pts] + extra) if extra else P.pts
    pre = "\n".join(lines) + "\n"
    return render_items_chunks(items, pts, lambda q: np.stack([q[:, 0], h - q[:, 1]], 1), _PRE,
                               ("",), _svg_codes, preamble=pre, postamble="</svg>\n")


def svg_string(drawing, packed=None):
    """The SVG document of ``drawing`` as a string (validated)."""
    return svg_bytes(drawing, packed).decode("utf-8")


def write_svg(drawing, path_or_stream, packed=None):
    """Write ``drawing`` as SVG to a path (atomically) or a text stream; returns the path.
    ``packed``: ``drawing.packed()`` if the caller has it (saves packing again)."""
    if hasattr(path_or_stream, "write"):
        return write_text_atomic(path_or_stream, svg_string(drawing, packed))
    return write_chunks_atomic(path_or_stream, svg_chunks(drawing, packed))


__all__ = ["write_svg", "svg_string", "svg_bytes", "svg_chunks"]
