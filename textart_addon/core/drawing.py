"""Drawing model: strokes in page millimetres (origin bottom-left, y up), in layers.

A :class:`Stroke` is a polyline (``kind='polyline'``, ``page (n, 2)``) or a chain of cubic Béziers
(``kind='cubic'``, ``page (3k+1, 2)``: on-curve, ctrl, ctrl, on-curve, …).  Width is one number
(``width`` mm) or per vertex (``widths``: ``(n,)`` for a polyline, ``(k+1,)`` per on-curve node or
``(3k+1,)`` per control point for a cubic chain); writers draw variable-width strokes as filled
outlines.  ``fill`` (RGB or None) fills the closed/open path; ``width == 0`` with a fill draws the
fill only.  Order is the order of addition (deterministic); layers are listed in first-use order.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from fontTools.pens.basePen import BasePen
from fontTools.pens.recordingPen import RecordingPen

from .errors import OutputError, InputError


def _color(c, what):
    if c is None:
        return None
    a = np.asarray(c, dtype=float).reshape(-1)
    if a.shape not in ((3,), (4,)) or not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be (r, g, b) in 0..1, got {c!r}.")
    return tuple(float(x) for x in np.clip(a[:3], 0.0, 1.0))


@dataclass
class Stroke:
    """One path of the drawing (see module docstring)."""
    page: np.ndarray
    kind: str = "polyline"
    width: float = 0.25
    widths: np.ndarray | None = None
    color: tuple = (0.0, 0.0, 0.0)
    fill: tuple | None = None
    closed: bool = False
    layer: str = "TextArt"
    source: str = ""
    style: str = ""
    points3d: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.page = np.asarray(self.page, dtype=float).reshape(-1, 2)
        if self.kind not in ("polyline", "cubic"):
            raise InputError(f"stroke kind must be 'polyline' or 'cubic', got {self.kind!r}.")
        if self.kind == "cubic" and (len(self.page) - 1) % 3 != 0:
            raise InputError(f"a cubic stroke needs 3k+1 points, got {len(self.page)}.")
        self.width = float(self.width)
        if self.widths is not None:
            self.widths = np.asarray(self.widths, dtype=float).reshape(-1)
            n = len(self.page)
            ok = {n} if self.kind == "polyline" else {n, (n - 1) // 3 + 1}
            if len(self.widths) not in ok:
                raise InputError(f"stroke has {len(self.widths)} widths for {n} points.")
        self.color = _color(self.color, "stroke colour")
        self.fill = _color(self.fill, "fill colour")
        self.closed = bool(self.closed)
        self.layer = str(self.layer)
        if self.points3d is not None:
            self.points3d = np.asarray(self.points3d, dtype=float)

    @property
    def n_segments(self):
        n = len(self.page)
        return (n - 1) // 3 if self.kind == "cubic" else n - 1

    @property
    def variable_width(self):
        return self.widths is not None and len(self.widths) > 0 and np.ptp(self.widths) > 1e-12 * max(1.0, float(np.max(np.abs(self.widths))))

    def node_widths(self):
        """Widths at the on-curve nodes (polyline vertices or Bézier end points)."""
        if self.widths is None:
            n = len(self.page) if self.kind == "polyline" else self.n_segments + 1
            return np.full(n, self.width)
        if self.kind == "cubic" and len(self.widths) == len(self.page) and len(self.page) > 1:
            return self.widths[::3]
        return self.widths

    @property
    def max_width(self):
        return float(np.max(self.widths)) if self.widths is not None and len(self.widths) else self.width

    def is_finite(self):
        return bool(np.all(np.isfinite(self.page)) and np.isfinite(self.width)
                    and (self.widths is None or np.all(np.isfinite(self.widths))))

    def flatten(self, segments_per_cubic=12):
        """``(points (m, 2), widths (m,))`` polyline approximation (cubics sampled uniformly)."""
        nw = self.node_widths()
        if self.kind == "polyline" or len(self.page) < 4:
            return self.page.copy(), np.asarray(nw, dtype=float).copy()
        k = self.n_segments
        C = np.stack([self.page[0:-1:3], self.page[1::3], self.page[2::3], self.page[3::3]], 1)  # (k,4,2)
        t = np.linspace(0, 1, segments_per_cubic + 1)[:-1]
        b = np.stack([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t ** 2 * (1 - t), t ** 3], 1)     # (s,4)
        P = np.einsum("sj,kjd->ksd", b, C).reshape(-1, 2)
        P = np.vstack([P, self.page[-1]])
        W = (nw[:-1, None] * (1 - t) + nw[1:, None] * t).reshape(-1)
        W = np.append(W, nw[-1])
        return P, W

    def bbox(self):
        """``(2, 2)`` box of the control points grown by half the maximum width."""
        hw = self.max_width / 2 if (self.fill is None or self.max_width > 0) else 0.0
        return np.stack([self.page.min(0) - hw, self.page.max(0) + hw])


class Drawing:
    """Strokes on a page ``(w_mm, h_mm)``; ``background`` RGB or None (transparent/white paper)."""

    def __init__(self, page_size=(210.0, 297.0), background=None, title="TextArt"):
        from .camera import page_size as _ps
        try:
            self.page_size = _ps(page_size)
        except Exception as e:  # RenderError from page_size -> the writers' error kind
            raise OutputError(str(e)) from None
        self.background = _color(background, "background colour")
        self.title = str(title)
        self.strokes: list[Stroke] = []
        self.meta: dict = {}

    def __len__(self):
        return len(self.strokes)

    def __iter__(self):
        return iter(self.strokes)

    def add(self, stroke: Stroke) -> Stroke:
        if not isinstance(stroke, Stroke):
            raise InputError(f"Drawing.add expects a Stroke, got {type(stroke).__name__}.")
        self.strokes.append(stroke)
        return stroke

    def add_polyline(self, pts, **attrs) -> Stroke:
        return self.add(Stroke(pts, kind="polyline", **attrs))

    def add_cubic(self, pts, **attrs) -> Stroke:
        return self.add(Stroke(pts, kind="cubic", **attrs))

    def extend(self, strokes):
        for s in strokes:
            self.add(s)

    def layers(self) -> list[str]:
        seen = {}
        for s in self.strokes:
            seen.setdefault(s.layer, None)
        return list(seen)

    def by_layer(self) -> dict:
        out = {name: [] for name in self.layers()}
        for s in self.strokes:
            out[s.layer].append(s)
        return out

    def bbox(self):
        """``(2, 2)`` ink box in page mm (None for an empty drawing)."""
        if not self.strokes:
            return None
        b = np.array([s.bbox() for s in self.strokes])
        return np.stack([b[:, 0].min(0), b[:, 1].max(0)])

    def pen(self, transform=None, **attrs):
        """A fontTools-style pen adding one stroke per contour with ``attrs`` (see
        :class:`DrawingPen`)."""
        return DrawingPen(self, transform=transform, **attrs)

    def validate(self):
        """Raise :class:`OutputError` if the drawing cannot be written."""
        w, h = self.page_size
        if not (w > 0 and h > 0):
            raise OutputError("page size must be positive.")
        if not self.strokes:
            raise OutputError("the drawing is empty: nothing to write.")
        for i, s in enumerate(self.strokes):
            if not s.is_finite():
                raise OutputError(f"stroke {i} (layer {s.layer!r}) has NaN or infinite coordinates or widths.")
            if len(s.page) < 1:
                raise OutputError(f"stroke {i} (layer {s.layer!r}) has no points.")

    def stats(self):
        return {"strokes": len(self.strokes), "layers": self.layers(),
                "segments": int(sum(s.n_segments for s in self.strokes))}


class DrawingPen(BasePen):
    """fontTools pen (moveTo/lineTo/qCurveTo/curveTo/closePath/endPath) that adds strokes to a
    :class:`Drawing`.  ``transform``: None, a 2×3 affine matrix ``[[a, b, tx], [c, d, ty]]``
    or a callable ``(n, 2) -> (n, 2)`` applied to every point (e.g. font units -> page mm).
    Quadratic segments become exact cubics.  A contour of straight lines only becomes a polyline
    stroke; any curve makes the whole contour a cubic chain (lines as degree-elevated cubics)."""

    def __init__(self, drawing, transform=None, **attrs):
        super().__init__(glyphSet=None)
        self.drawing = drawing
        self.attrs = attrs
        if transform is None:
            self._tf = lambda p: p
        elif callable(transform):
            self._tf = transform
        else:
            M = np.asarray(transform, dtype=float).reshape(2, 3)
            self._tf = lambda p: p @ M[:, :2].T + M[:, 2]
        self._pts = None
        self._curved = False
        self.added: list[Stroke] = []

    def _moveTo(self, pt):
        self._flush(False)
        self._pts = [tuple(pt)]
        self._curved = False

    def _lineTo(self, pt):
        last = self._pts[-1]
        a = last if len(self._pts) == 1 else last[-1]
        b = tuple(pt)
        self._pts += [("L", a, b)]

    def _curveToOne(self, p1, p2, p3):
        self._pts += [("C", tuple(p1), tuple(p2), tuple(p3))]
        self._curved = True

    def _closePath(self):
        # close with a straight segment when the last point differs from the first
        if self._pts and len(self._pts) > 1:
            start = self._pts[0]
            last = self._pts[-1][-1]
            if tuple(last) != tuple(start) and self._curved:
                self._lineTo(start)
        self._flush(True)

    def _endPath(self):
        self._flush(False)

    def _flush(self, closed):
        pts, self._pts = self._pts, None
        if not pts or len(pts) < 2:
            return
        start = pts[0]
        if not self._curved:
            P = [start] + [seg[2] for seg in pts[1:]]
            arr = np.array(P, dtype=float)
            if closed and len(arr) > 2 and np.allclose(arr[0], arr[-1]):
                arr = arr[:-1]
            kind = "polyline"
        else:
            P = [start]
            for seg in pts[1:]:
                if seg[0] == "L":
                    a, b = np.array(seg[1], float), np.array(seg[2], float)
                    P += [tuple(a + (b - a) / 3), tuple(a + 2 * (b - a) / 3), tuple(b)]
                else:
                    P += [seg[1], seg[2], seg[3]]
            arr = np.array(P, dtype=float)
            kind = "cubic"
        arr = np.asarray(self._tf(arr), dtype=float)
        s = Stroke(arr, kind=kind, closed=closed, **self.attrs)
        self.drawing.add(s)
        self.added.append(s)


__all__ = ["Stroke", "Drawing", "DrawingPen", "RecordingPen"]
