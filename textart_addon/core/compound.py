"""Filled text as compound paths for the writers: every filled glyph becomes ONE fill-only path
holding all its contours (ink contours and counters), filled by the nonzero winding rule, so its
counters are holes (no paper-coloured "counter" shapes over the ink); the contours' outlines
(emboldening in ink, erosion in the paper colour) follow as stroke-only paths.

The Drawing model has one chain per stroke, so the contours are joined by zero-width bridges:
contour 0, then for every further contour a straight segment from contour 0's start to its start,
the contour, and the same segment back.  Each bridge is traversed once each way, so it adds
nothing to the winding number anywhere: the filled area is exactly the even-odd / winding union
of the contours (counters are wound opposite to the ink contours, as in the font).

:func:`compound_fills` is applied by the SVG and PS writers (and so by PNG); the Drawing itself
(Blender output, the plotter) is left unchanged."""
from __future__ import annotations

import numpy as np

from .drawing import Drawing, Stroke


def _same(a, b):
    return max(abs(float(x) - float(y)) for x, y in zip(a, b)) < 0.5 / 255


def _as_cubic(pts, cubic):
    """A cubic chain ``(3k+1, 2)`` of a stroke's points (polylines: degree-elevated lines)."""
    if cubic:
        return pts
    a, b = pts[:-1], pts[1:]
    out = np.empty((3 * len(a) + 1, 2))
    out[0] = pts[0]
    out[1::3] = a + (b - a) / 3
    out[2::3] = a + 2 * (b - a) / 3
    out[3::3] = b
    return out


def _closed_chain(pts, cubic):
    """The contour's chain ending at its start point."""
    if np.allclose(pts[0], pts[-1]):
        return pts
    if cubic:
        return np.vstack([pts, _as_cubic(np.stack([pts[-1], pts[0]]), False)[1:]])
    return np.vstack([pts, pts[:1]])


def keyhole(chains, cubic):
    """One closed chain through every contour of ``chains`` (list of closed ``(n, 2)``), joined
    by back-and-forth bridges from the first contour's start."""
    p0 = chains[0][0]
    parts = [chains[0]]
    for c in chains[1:]:
        q0 = c[0]
        bridge = np.stack([p0, q0])
        back = np.stack([q0, p0])
        if cubic:
            parts += [_as_cubic(bridge, False)[1:], c[1:], _as_cubic(back, False)[1:]]
        else:
            parts += [bridge[1:], c[1:], back[1:]]
    return np.vstack(parts)


def glyph_runs(P, paper):
    """Runs of consecutive filled-text contours of one glyph in packed drawing ``P``:
    ``list of (first, last + 1)``.  A glyph is its ink contours then its counters (paper-filled);
    a run also ends where the source, width or outline colour changes."""
    sty = P.style if isinstance(P.style, list) else [P.style] * len(P)
    src = P.source if isinstance(P.source, list) else [P.source] * len(P)
    cand = np.flatnonzero(np.array([s == "text-fill" for s in sty], bool) & P.closed & P.has_fill)
    runs = []
    a = None
    seen_counter = False
    for i in cand.tolist():
        ink = not _same(P.fill[i], paper)
        key = (src[i], float(P.width[i]), tuple(P.color[i]))
        if a is not None and (i != prev + 1 or key != pkey or (ink and seen_counter)):
            runs.append((a, prev + 1))
            a = None
        if a is None:
            a, seen_counter = i, False
        seen_counter |= not ink
        prev, pkey = i, key
    if a is not None:
        runs.append((a, prev + 1))
    return runs


def compound_fills(drawing, packed=None):
    """``(drawing, packed)`` to write: unchanged when the drawing has no filled text, else a new
    Drawing (same page, background, title) whose filled glyphs are compound fills (see module
    docstring) and ``packed`` None."""
    P = drawing.validate(packed) if packed is None else packed
    sty = P.style
    if (sty != "text-fill") if isinstance(sty, str) else ("text-fill" not in sty):
        return drawing, P
    paper = tuple(drawing.background) if drawing.background is not None else (1.0, 1.0, 1.0)
    runs = glyph_runs(P, paper)
    if not runs:
        return drawing, P
    start = {a: b for a, b in runs}
    out = []
    i, S = 0, len(P)
    while i < S:
        b = start.get(i)
        if b is None:
            out.append(P.stroke(i))
            i += 1
            continue
        cubic = bool(P.cubic[i:b].any())
        chains = [_closed_chain(_as_cubic(P.page(j), P.cubic[j]) if cubic else P.page(j), cubic)
                  for j in range(i, b)]
        ink = next((tuple(P.fill[j]) for j in range(i, b) if not _same(P.fill[j], paper)),
                   tuple(P.fill[i]))
        first = P.stroke(i)
        out.append(Stroke(keyhole(chains, cubic), kind="cubic" if cubic else "polyline", width=0.0,
                          color=ink, fill=ink, closed=True, layer=first.layer, source=first.source,
                          style="text-fill"))
        for j in range(i, b):
            st = P.stroke(j)
            st.fill = None
            if st.max_width > 0:
                out.append(st)
        i = b
    d = Drawing(drawing.page_size, background=drawing.background, title=drawing.title)
    d.strokes = out
    d.meta = drawing.meta
    return d, None


__all__ = ["compound_fills", "keyhole", "glyph_runs"]
