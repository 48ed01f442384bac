"""PostScript / EPS writer.

Coordinates are page millimetres (the prologue scales by 72/25.4), origin bottom-left as in the
drawing, so no flip is needed.  Round caps and joins as in the SVG writer; cubic chains use
``curveto``; variable-width strokes are filled outlines (``fill``, nonzero rule).
``%%BoundingBox`` / ``%%HiResBoundingBox``: the whole page for PS, the ink box for EPS (in points)."""
from __future__ import annotations

import math

import numpy as np

from . import PathItems, clean_name
from . import fmt
from . import fmt_many
from . import outline_items
from . import render_items_chunks
from . import write_chunks_atomic
from . import write_text_atomic

PT_PER_MM = 72.0 / 25.4


def _rgb(c):
    return f"{fmt(c[0], 4)} {fmt(c[1], 4)} {fmt(c[2], 4)} rgb"


def ps_bytes(drawing, eps=False, packed=None):
    """The PostScript (or EPS) program of ``drawing`` as UTF-8 bytes (validated; ``packed``:
    its :meth:`~..drawing.Drawing.packed` result, when the caller already has it)."""
    return b"".join(ps_chunks(drawing, eps, packed))


def ps_chunks(drawing, eps=False, packed=None):
    """The PostScript (or EPS) program as an iterator of UTF-8 byte chunks (bounded memory);
    validation and layout happen before it returns."""
    from ..compound import compound_fills          # filled text: counters are holes
    drawing, packed = compound_fills(drawing, packed)
    P = drawing.validate(packed)
    w, h = drawing.page_size
    if eps:
        bb = drawing.bbox(P)
        lo = np.maximum(bb[0], 0.0) if drawing.background is None else np.zeros(2)
        hi = np.minimum(bb[1], [w, h]) if drawing.background is None else np.array([w, h])
        if np.any(hi <= lo):
            lo, hi = np.zeros(2), np.array([w, h])
    else:
        lo, hi = np.zeros(2), np.array([w, h])
    blo, bhi = lo * PT_PER_MM, hi * PT_PER_MM
    L = ["%!PS-Adobe-3.0 EPSF-3.0" if eps else "%!PS-Adobe-3.0",
         "%%Creator: TextArt",
         f"%%Title: {clean_name(drawing.title, line=True)}",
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
    S = len(P)
    order = np.argsort(P.layer, kind="stable")
    rank = np.empty(S, np.int64)
    rank[order] = np.arange(S)
    var = P.variable_width()
    cw = P.const_width()
    cs = fmt_many(P.color.reshape(-1), 4)
    col = [f"{r} {g} {b} rgb\n" for r, g, b in zip(cs[0::3], cs[1::3], cs[2::3])]
    fl = np.flatnonzero(P.has_fill)
    fs = fmt_many(P.fill[fl].reshape(-1), 4)
    fil = dict(zip(fl.tolist(), (f"{r} {g} {b} rgb\n" for r, g, b in zip(fs[0::3], fs[1::3], fs[2::3]))))
    items = PathItems()
    for k, name in enumerate(P.layer_names):
        sel = np.flatnonzero(P.layer[order] == k)
        if sel.size:
            items.add(int(sel[0]), -1, 0, 0, False, True, [f"% layer: {clean_name(name, line=True)}\n"], [""])
    cst = ~var
    cnt = np.diff(P.start)
    fi = np.flatnonzero(P.has_fill)                  # fill pass (constant and variable width)
    if fi.size:
        items.add(rank[fi], 0, P.start[fi], cnt[fi], P.cubic[fi], True,
                  [fil[i] for i in fi.tolist()], ["h\nf\n"] * fi.size)
    ws = np.flatnonzero(cst & (cw > 0))
    if ws.size:
        wstr = fmt_many(cw[ws])
        items.add(rank[ws], 1, P.start[ws], cnt[ws], P.cubic[ws], P.closed[ws],
                  [f"{col[i]}{wv} w\n" for i, wv in zip(ws.tolist(), wstr)],
                  ["h\ns\n" if z else "s\n" for z in P.closed[ws].tolist()])
    extra = []
    vi = np.flatnonzero(var)
    if vi.size:
        outline_items(P, rank, vi, items, None, None,
                      lambda i, j: col[i] if j == 0 else "",
                      lambda i, j, k: "h\nf\n" if j == k - 1 else "h\n", extra)
    pts = np.concatenate([P.pts] + extra) if extra else P.pts
    return render_items_chunks(items, pts, lambda q: q, ("",), _POST, _ps_codes,
                               preamble="\n".join(L) + "\n",
                               postamble="\n".join(["grestore", "showpage", "%%Trailer", "%%EOF"]) + "\n")


_POST = (" ", " m\n", " c\n", " l\n")


def _ps_codes(l, cubic, closed):
    y = np.where(l == 0, 1, np.where(cubic, np.where(l % 3 == 0, 2, 0), 3))
    post = np.stack([np.zeros_like(y), y], 1)
    return np.zeros_like(post), post


def ps_string(drawing, eps=False, packed=None):
    """The PostScript (or EPS) program of ``drawing`` as a string (validated)."""
    return ps_bytes(drawing, eps, packed).decode("utf-8")


def write_ps(drawing, path_or_stream, eps=False, packed=None):
    """Write ``drawing`` as PostScript (``eps=True``: EPS) to a path (atomically) or a stream.
    ``packed``: ``drawing.packed()`` if the caller has it (saves packing again)."""
    if hasattr(path_or_stream, "write"):
        return write_text_atomic(path_or_stream, ps_string(drawing, eps=eps, packed=packed))
    return write_chunks_atomic(path_or_stream, ps_chunks(drawing, eps=eps, packed=packed))


__all__ = ["write_ps", "ps_string", "ps_bytes", "ps_chunks", "PT_PER_MM"]
