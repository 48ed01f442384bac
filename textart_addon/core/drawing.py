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

from .errors import OutputError, InputError
from .geometry.bezier import basis


def _color(c, what):
    if c is None:
        return None
    if type(c) is tuple and len(c) == 3:              # fast path: (r, g, b) already in 0..1
        try:
            r, g, b = float(c[0]), float(c[1]), float(c[2])
        except (TypeError, ValueError):
            r = g = b = None
        if r is not None and 0.0 <= r <= 1.0 and 0.0 <= g <= 1.0 and 0.0 <= b <= 1.0:
            return (r, g, b)
    a = np.asarray(c, dtype=float).reshape(-1)
    if a.shape not in ((3,), (4,)) or not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be (r, g, b) in 0..1, got {c!r}.")
    return tuple(float(x) for x in np.clip(a[:3], 0.0, 1.0))


def _colors(c, n, what, allow_none=False):
    """``(rgb (n, 3), has (n,) bool)`` from one colour, None, or ``(n, 3|4)`` rows (NaN rows or
    None entries = no colour when ``allow_none``)."""
    if c is None:
        if not allow_none:
            raise InputError(f"{what} must be (r, g, b) in 0..1, got None.")
        return np.zeros((n, 3)), np.zeros(n, bool)
    if isinstance(c, (list, tuple)) and len(c) == n and n not in (3, 4) and any(x is None for x in c):
        has = np.array([x is not None for x in c])
        rgb = np.zeros((n, 3))
        if has.any():
            rgb[has], _ = _colors([x for x in c if x is not None], int(has.sum()), what)
        if not allow_none and not has.all():
            raise InputError(f"{what} must be (r, g, b) in 0..1, got None.")
        return rgb, has
    a = np.asarray(c, dtype=float)
    if a.ndim == 1:
        return np.tile(np.asarray(_color(tuple(a.tolist()) if a.size in (3, 4) else c, what)), (n, 1)), np.ones(n, bool)
    if a.ndim != 2 or a.shape[0] != n or a.shape[1] not in (3, 4):
        raise InputError(f"{what} must be (r, g, b) or one (r, g, b) row per stroke ({n}), got shape {a.shape}.")
    a = a[:, :3]
    has = ~np.all(np.isnan(a), axis=1) if allow_none else np.ones(n, bool)
    if not np.all(np.isfinite(a[has])):
        raise InputError(f"{what} must be finite (r, g, b) rows in 0..1.")
    return np.where(has[:, None], np.clip(np.nan_to_num(a), 0.0, 1.0), 0.0), has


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
        p = self.page
        if type(p) is not np.ndarray or p.dtype != np.float64 or p.ndim != 2 or p.shape[1] != 2:
            p = np.asarray(p, dtype=float).reshape(-1, 2)
        self.page = p
        kind = self.kind
        if kind != "polyline" and kind != "cubic":
            raise InputError(f"stroke kind must be 'polyline' or 'cubic', got {kind!r}.")
        n = len(p)
        if kind == "cubic" and (n - 1) % 3 != 0:
            raise InputError(f"a cubic stroke needs 3k+1 points, got {n}.")
        if type(self.width) is not float:
            self.width = float(self.width)
        if self.widths is not None:
            self.widths = np.asarray(self.widths, dtype=float).reshape(-1)
            ok = (n,) if kind == "polyline" else (n, (n - 1) // 3 + 1)
            if len(self.widths) not in ok:
                raise InputError(f"stroke has {len(self.widths)} widths for {n} points.")
        self.color = _color(self.color, "stroke colour")
        if self.fill is not None:
            self.fill = _color(self.fill, "fill colour")
        if type(self.closed) is not bool:
            self.closed = bool(self.closed)
        if type(self.layer) is not str:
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
        return _flatten(self.page, self.kind == "cubic", self.node_widths(), segments_per_cubic)

    def bbox(self):
        """``(2, 2)`` box of the control points grown by half the maximum width."""
        hw = self.max_width / 2 if (self.fill is None or self.max_width > 0) else 0.0
        return np.stack([self.page.min(0) - hw, self.page.max(0) + hw])


def _flatten(page, cubic, nw, segments_per_cubic=12):
    """Shared by :meth:`Stroke.flatten` and the writers (see there)."""
    if not cubic or len(page) < 4:
        return page.copy(), np.asarray(nw, dtype=float).copy()
    C = np.stack([page[0:-1:3], page[1::3], page[2::3], page[3::3]], 1)  # (k,4,2)
    t = np.linspace(0, 1, segments_per_cubic + 1)[:-1]
    b = basis(3, t)                                                                          # (s,4)
    P = np.einsum("sj,kjd->ksd", b, C).reshape(-1, 2)
    P = np.vstack([P, page[-1]])
    W = (nw[:-1, None] * (1 - t) + nw[1:, None] * t).reshape(-1)
    W = np.append(W, nw[-1])
    return P, W


_LIBC = []


def release_memory():
    """Give freed heap memory back to the OS (glibc ``malloc_trim``; a no-op elsewhere), so a
    big array freed while another is built does not count twice in the process's peak RSS."""
    if not _LIBC:
        try:
            import ctypes
            lib = ctypes.CDLL(None)           # the process's own symbols (libc on Linux)
            _LIBC.append(lib.malloc_trim if hasattr(lib, "malloc_trim") else None)
        except (OSError, AttributeError, ImportError):
            _LIBC.append(None)
    if _LIBC[0] is not None:
        _LIBC[0](0)


def _adjacent(arrays):
    """One view spanning ``arrays`` (C-contiguous, same dtype and row shape) when they lie end
    to end in memory of one base array, in order; else None."""
    if not arrays:
        return None
    base = arrays[0].base
    if base is None or any(a.base is not base or not a.flags.c_contiguous or a.dtype != arrays[0].dtype
                           or a.shape[1:] != arrays[0].shape[1:] for a in arrays):
        return None
    ptr = [a.__array_interface__["data"][0] for a in arrays]
    if any(ptr[i] + arrays[i].nbytes != ptr[i + 1] for i in range(len(arrays) - 1)):
        return None
    b = np.asarray(base)
    if b.dtype != arrays[0].dtype or not b.flags.c_contiguous:
        return None
    row = arrays[0].itemsize * int(np.prod(arrays[0].shape[1:], dtype=np.int64))
    o = (ptr[0] - b.__array_interface__["data"][0]) // row
    n = sum(len(a) for a in arrays)
    out = b.reshape((-1,) + arrays[0].shape[1:])[o:o + n]
    return out if out.__array_interface__["data"][0] == ptr[0] else None


def index_ranges(starts, counts):
    """Concatenated ``arange(starts[i], starts[i] + counts[i])`` (int64; the one copy, used by
    the drawing model, the writers and the text style)."""
    starts = np.asarray(starts, np.int64)
    counts = np.asarray(counts, np.int64)
    tot = int(counts.sum())
    if tot == 0:
        return np.zeros(0, np.int64)
    off = np.cumsum(counts) - counts
    return np.arange(tot, dtype=np.int64) + np.repeat(starts - off, counts)


_ranges = index_ranges


_ATTRS = __import__("operator").attrgetter("page", "kind", "closed", "width", "widths", "color",
                                           "fill", "layer")


class Packed:
    """All strokes of a drawing (or of one bulk block) in flat arrays, in stroke order.

    ``pts (N, 2)`` page points; ``start (S+1,)`` offsets (stroke i = ``pts[start[i]:start[i+1]]``);
    ``cubic, closed (S,) bool``; ``width (S,)``; ``wvals`` + ``wstart (S+1,)`` the per-vertex
    widths (empty range = none, see ``has_widths``); ``color (S, 3)``; ``fill (S, 3)`` +
    ``has_fill (S,)``; ``layer (S,)`` index into ``layer_names`` (first-use order);
    ``source``, ``style``: lists of str (or one str for all)."""

    __slots__ = ("pts", "start", "cubic", "closed", "width", "wvals", "wstart", "has_widths",
                 "color", "fill", "has_fill", "layer", "layer_names", "source", "style")

    def __len__(self):
        return len(self.cubic)

    @property
    def counts(self):
        return np.diff(self.start)

    def variable_width(self):
        """Per stroke: widths given and not constant (as :attr:`Stroke.variable_width`)."""
        S = len(self)
        out = np.zeros(S, bool)
        idx = np.flatnonzero(self.has_widths & (np.diff(self.wstart) > 0))
        if idx.size:
            a = self.wstart[idx]
            mx = np.maximum.reduceat(self.wvals, a)
            mn = np.minimum.reduceat(self.wvals, a)
            amax = np.maximum.reduceat(np.abs(self.wvals), a)
            out[idx] = (mx - mn) > 1e-12 * np.maximum(1.0, amax)
        return out

    def const_width(self):
        """Per stroke: the width a constant-width writer uses (first node width or ``width``)."""
        w = self.width.copy()
        m = self.has_widths & (np.diff(self.wstart) > 0)
        w[m] = self.wvals[self.wstart[:-1][m]]
        return w

    def max_width(self):
        w = self.width.copy()
        m = self.has_widths & (np.diff(self.wstart) > 0)
        if m.any():
            w[m] = np.maximum.reduceat(self.wvals, self.wstart[:-1][m]) if m.all() else \
                np.array([self.wvals[a:b].max() for a, b in zip(self.wstart[:-1][m], self.wstart[1:][m])])
        return w

    def node_widths(self, i):
        if not self.has_widths[i]:
            n = int(self.start[i + 1] - self.start[i])
            return np.full(n if not self.cubic[i] else (n - 1) // 3 + 1, float(self.width[i]))
        w = self.wvals[self.wstart[i]:self.wstart[i + 1]]
        if self.cubic[i] and len(w) == self.start[i + 1] - self.start[i] and len(w) > 1:
            return w[::3]
        return w

    def page(self, i):
        return self.pts[self.start[i]:self.start[i + 1]]

    def first_negative_width(self):
        """Index of the first stroke with a negative width (scalar or per vertex), or None."""
        bad = None
        if np.any(self.width < 0):
            bad = int(np.flatnonzero(self.width < 0)[0])
        if self.wvals.size and np.any(self.wvals < 0):
            r = np.flatnonzero(self.wvals < 0)[0]
            i = int(np.searchsorted(self.wstart, r, side="right") - 1)
            bad = i if bad is None else min(bad, i)
        return bad

    def check_finite(self):
        """Index of the first stroke with NaN/inf points or widths, or None."""
        bad = None
        if not np.all(np.isfinite(self.pts)):
            r = np.flatnonzero(~np.all(np.isfinite(self.pts), axis=1))[0]
            bad = int(np.searchsorted(self.start, r, side="right") - 1)
        if not np.all(np.isfinite(self.width)):
            i = int(np.flatnonzero(~np.isfinite(self.width))[0])
            bad = i if bad is None else min(bad, i)
        if not np.all(np.isfinite(self.wvals)):
            r = np.flatnonzero(~np.isfinite(self.wvals))[0]
            i = int(np.searchsorted(self.wstart, r, side="right") - 1)
            bad = i if bad is None else min(bad, i)
        return bad

    @staticmethod
    def from_strokes(strokes, layer_names=None):
        """Pack a list of :class:`Stroke` (layers indexed in ``layer_names``, extended in place)."""
        P = Packed()
        S = len(strokes)
        names = {} if layer_names is None else {n: i for i, n in enumerate(layer_names)}
        if S:
            pages, kinds, closed, width, ws, cols, fills, lays = zip(*map(_ATTRS, strokes))
        else:
            pages = kinds = closed = width = ws = cols = fills = lays = ()
        n = np.fromiter(map(len, pages), np.int64, S)
        P.start = np.zeros(S + 1, np.int64)
        np.cumsum(n, out=P.start[1:])
        P.pts = np.concatenate(pages).reshape(-1, 2) if S else np.zeros((0, 2))
        P.cubic = np.array(kinds, dtype=object) == "cubic" if S else np.zeros(0, bool)
        P.closed = np.array(closed, dtype=bool)
        P.width = np.array(width, dtype=float)
        P.has_widths = np.fromiter((w is not None for w in ws), bool, S)
        P.wstart = np.zeros(S + 1, np.int64)
        if P.has_widths.any():
            wn = np.fromiter((0 if w is None else len(w) for w in ws), np.int64, S)
            np.cumsum(wn, out=P.wstart[1:])
            P.wvals = np.concatenate([w for w in ws if w is not None])
        else:
            P.wvals = np.zeros(0)
        P.color = np.array(cols, dtype=float).reshape(S, 3)
        P.has_fill = np.fromiter((f is not None for f in fills), bool, S)
        P.fill = np.zeros((S, 3))
        if P.has_fill.any():
            P.fill[P.has_fill] = np.array([f for f in fills if f is not None], dtype=float).reshape(-1, 3)
        get = names.get
        lay = []
        for nm in lays:
            k = get(nm)
            if k is None:
                k = names[nm] = len(names)
                if layer_names is not None:
                    layer_names.append(nm)
            lay.append(k)
        P.layer = np.array(lay, dtype=np.int64)
        P.layer_names = list(names) if layer_names is None else layer_names
        P.source = [s.source for s in strokes]
        P.style = [s.style for s in strokes]
        return P

    @staticmethod
    def concat(parts, layer_names):
        P = Packed()
        parts = [p for p in parts if len(p)]
        if not parts:
            return Packed.from_strokes([], layer_names)
        P.pts = _adjacent([p.pts for p in parts])
        if P.pts is None:
            P.pts = np.concatenate([p.pts for p in parts])
        off = np.cumsum([0] + [len(p.pts) for p in parts])
        P.start = np.concatenate([[0]] + [p.start[1:] + o for p, o in zip(parts, off)])
        woff = np.cumsum([0] + [len(p.wvals) for p in parts])
        P.wstart = np.concatenate([[0]] + [p.wstart[1:] + o for p, o in zip(parts, woff)])
        P.wvals = np.concatenate([p.wvals for p in parts])
        for k in ("cubic", "closed", "width", "has_widths", "color", "fill", "has_fill", "layer"):
            setattr(P, k, np.concatenate([getattr(p, k) for p in parts]))
        P.layer_names = layer_names
        P.source = [x for p in parts for x in (p.source if isinstance(p.source, list) else [p.source] * len(p))]
        P.style = [x for p in parts for x in (p.style if isinstance(p.style, list) else [p.style] * len(p))]
        return P

    def stroke(self, i):
        """Stroke object of stroke i (arrays are copies)."""
        src = self.source[i] if isinstance(self.source, list) else self.source
        sty = self.style[i] if isinstance(self.style, list) else self.style
        st = Stroke.__new__(Stroke)
        st.page = self.pts[self.start[i]:self.start[i + 1]].copy()
        st.kind = "cubic" if self.cubic[i] else "polyline"
        st.width = float(self.width[i])
        st.widths = self.wvals[self.wstart[i]:self.wstart[i + 1]].copy() if self.has_widths[i] else None
        st.color = tuple(self.color[i].tolist())
        st.fill = tuple(self.fill[i].tolist()) if self.has_fill[i] else None
        st.closed = bool(self.closed[i])
        st.layer = self.layer_names[self.layer[i]]
        st.source = src
        st.style = sty
        st.points3d = None
        st.meta = {}
        return st


class _PackedExtra(Packed):
    """A bulk block that also carries per-stroke ``meta`` and per-point ``points3d`` (given to
    :meth:`Drawing.add_many`); they appear on the Stroke objects of :attr:`Drawing.strokes`.
    Writers never see them (:meth:`Drawing.packed` copies only the :class:`Packed` fields)."""

    __slots__ = ("meta", "p3")

    def stroke(self, i):
        st = Packed.stroke(self, i)
        m = self.meta
        if m is not None:
            if isinstance(m, dict):
                st.meta = {k: v[i] for k, v in m.items()}
            else:
                st.meta = dict(m[i]) if m[i] is not None else {}
        if self.p3 is not None:
            st.points3d = self.p3[self.start[i]:self.start[i + 1]].copy()
        return st


def _per_stroke(x, S, what, dtype=float):
    a = np.asarray(x, dtype=dtype)
    if a.ndim == 0:
        return np.full(S, a.item(), dtype=dtype)
    a = a.reshape(-1)
    if len(a) != S:
        raise InputError(f"{what} needs one value or one per stroke ({S}), got {len(a)}.")
    return a.copy()


class Drawing:
    """Strokes on a page ``(w_mm, h_mm)``; ``background`` RGB or None (transparent/white paper).

    Strokes come from :meth:`add` (a :class:`Stroke`) or in bulk from :meth:`add_many` (kept in
    packed arrays).  :attr:`strokes` is always the list of :class:`Stroke` in order; reading it
    turns bulk blocks into Stroke objects once (after that the Stroke objects are authoritative,
    so editing them is seen by the writers).  Writers use :meth:`packed`."""

    def __init__(self, page_size=(210.0, 297.0), background=None, title="TextArt"):
        from .scene.camera import page_size as _ps
        try:
            self.page_size = _ps(page_size)
        except Exception as e:  # RenderError from page_size -> the writers' error kind
            raise OutputError(str(e)) from None
        self.background = _color(background, "background colour")
        self.title = str(title)
        self._segs: list = []          # in order: lists of Stroke, or Packed bulk blocks
        self.meta: dict = {}

    # -- stroke list (compatible view) -------------------------------------------------
    @property
    def strokes(self) -> list:
        segs = self._segs
        if len(segs) == 1 and isinstance(segs[0], list):
            return segs[0]
        out = []
        for sg in segs:
            if isinstance(sg, list):
                out.extend(sg)
            else:
                out.extend(sg.stroke(i) for i in range(len(sg)))
        self._segs = [out]
        return out

    @strokes.setter
    def strokes(self, value):
        self._segs = [list(value)]

    def __len__(self):
        return sum(len(sg) for sg in self._segs)

    def __iter__(self):
        return iter(self.strokes)

    def _tail_list(self):
        if not self._segs or not isinstance(self._segs[-1], list):
            self._segs.append([])
        return self._segs[-1]

    def add(self, stroke: Stroke) -> Stroke:
        if not isinstance(stroke, Stroke):
            raise InputError(f"Drawing.add expects a Stroke, got {type(stroke).__name__}.")
        segs = self._segs
        (segs[-1] if segs and type(segs[-1]) is list else self._tail_list()).append(stroke)
        return stroke

    def add_polyline(self, pts, **attrs) -> Stroke:
        return self.add(Stroke(pts, kind="polyline", **attrs))

    def add_cubic(self, pts, **attrs) -> Stroke:
        return self.add(Stroke(pts, kind="cubic", **attrs))

    def extend(self, strokes):
        for s in strokes:
            self.add(s)

    def add_many(self, points, counts=None, *, kind="polyline", width=0.25, widths=None,
                 color=(0.0, 0.0, 0.0), fill=None, closed=False, layer="TextArt", source="",
                 style="", meta=None, points3d=None) -> range:
        """Add S strokes at once (packed; no Stroke objects are made).  Returns the range of
        their indices in :attr:`strokes`.

        ``points``: a list of ``(n_i, 2)`` arrays, or one ``(N, 2)`` array with ``counts (S,)``
        (stroke i = the next ``counts[i]`` rows).  ``kind``: 'polyline' | 'cubic' | bool array
        (True = cubic) per stroke.  ``width``: scalar or ``(S,)``.  ``widths``: None, a list of
        per-stroke arrays (None entries allowed), or one flat array aligned with the points
        (one width per vertex of every stroke).  ``color``: rgb or ``(S, 3)``.  ``fill``: None,
        rgb, ``(S, 3)`` with NaN rows for no fill, or a list with None entries.  ``closed``:
        bool or ``(S,)``.  ``layer``/``style``: one str; ``source``: str or list of S str.
        Validation is the same as :class:`Stroke` (kinds, 3k+1 points, width counts, colours);
        NaN coordinates are reported by :meth:`validate`, as for single strokes.
        ``meta``: None, a list of S dicts, or a dict of per-stroke sequences
        (``{'glyph': [...S], ...}``: stroke i gets ``{k: v[i]}``) -> :attr:`Stroke.meta`.
        ``points3d``: None or one ``(N, 3)`` array aligned with the points ->
        :attr:`Stroke.points3d` (the writers ignore both)."""
        if counts is None:
            chains = [np.asarray(p, dtype=float).reshape(-1, 2) for p in points]
            counts = np.fromiter(map(len, chains), np.int64, len(chains))
            pts = np.concatenate(chains) if chains else np.zeros((0, 2))
        else:
            pts = np.asarray(points, dtype=float).reshape(-1, 2)
            counts = np.asarray(counts, dtype=np.int64).reshape(-1)
            if np.any(counts < 0) or int(counts.sum()) != len(pts):
                raise InputError(f"add_many: counts sum to {int(counts.sum())} but there are {len(pts)} points.")
        S = len(counts)
        if S == 0:
            return range(len(self), len(self))
        if meta is None and points3d is None:
            P = Packed()
        else:
            P = _PackedExtra()
            if meta is not None:
                if isinstance(meta, dict):
                    meta = {str(k): v for k, v in meta.items()}
                    bad = [k for k, v in meta.items() if len(v) != S]
                    if bad:
                        raise InputError(f"add_many: meta[{bad[0]!r}] needs one value per stroke ({S}).")
                else:
                    meta = list(meta)
                    if len(meta) != S:
                        raise InputError(f"add_many: {len(meta)} meta dicts for {S} strokes.")
            P.meta = meta
            if points3d is not None:
                points3d = np.asarray(points3d, dtype=float)
                if points3d.shape != (len(pts), 3):
                    raise InputError(f"add_many: points3d must have shape ({len(pts)}, 3), got {points3d.shape}.")
            P.p3 = points3d
        P.pts = pts
        P.start = np.zeros(S + 1, np.int64)
        np.cumsum(counts, out=P.start[1:])
        if isinstance(kind, str):
            if kind not in ("polyline", "cubic"):
                raise InputError(f"stroke kind must be 'polyline' or 'cubic', got {kind!r}.")
            P.cubic = np.full(S, kind == "cubic")
        else:
            P.cubic = _per_stroke(kind, S, "kind", bool)
        badc = P.cubic & ((counts - 1) % 3 != 0)
        if badc.any():
            raise InputError(f"a cubic stroke needs 3k+1 points, got {int(counts[badc][0])}.")
        P.width = _per_stroke(width, S, "width")
        if widths is None:
            P.has_widths = np.zeros(S, bool)
            P.wvals, P.wstart = np.zeros(0), np.zeros(S + 1, np.int64)
        elif isinstance(widths, (list, tuple)) and any(w is None or np.ndim(w) > 0 for w in widths):
            if len(widths) != S:
                raise InputError(f"add_many: {len(widths)} width arrays for {S} strokes.")
            ws = [None if w is None else np.asarray(w, dtype=float).reshape(-1) for w in widths]
            P.has_widths = np.array([w is not None for w in ws])
            wn = np.array([0 if w is None else len(w) for w in ws], np.int64)
            P.wstart = np.zeros(S + 1, np.int64)
            np.cumsum(wn, out=P.wstart[1:])
            P.wvals = np.concatenate([w for w in ws if w is not None]) if P.has_widths.any() else np.zeros(0)
            nodes = np.where(P.cubic, (counts - 1) // 3 + 1, counts)
            bad = P.has_widths & (wn != counts) & ~(P.cubic & (wn == nodes))
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise InputError(f"stroke has {int(wn[i])} widths for {int(counts[i])} points.")
        else:
            w = np.asarray(widths, dtype=float).reshape(-1)
            if len(w) != len(pts):
                raise InputError(f"add_many: {len(w)} widths for {len(pts)} points (give one per vertex, or a list per stroke).")
            P.wvals, P.wstart, P.has_widths = w.copy(), P.start.copy(), np.ones(S, bool)
        P.color, _ = _colors(color, S, "stroke colour")
        P.fill, P.has_fill = _colors(fill, S, "fill colour", allow_none=True)
        P.closed = _per_stroke(closed, S, "closed", bool)
        layer = str(layer)
        names = self.layers()
        if layer not in names:
            names.append(layer)
        P.layer = np.zeros(S, np.int64)
        P.layer_names = [layer]
        if isinstance(source, str):
            P.source = str(source)
        else:
            P.source = [str(x) for x in source]
            if len(P.source) != S:
                raise InputError(f"add_many: {len(P.source)} sources for {S} strokes.")
        P.style = str(style)
        n0 = len(self)
        self._segs.append(P)
        return range(n0, n0 + S)

    def packed(self) -> Packed:
        """All strokes as one :class:`Packed` (layers in first-use order).  The points of
        consecutive bulk blocks are first moved into one buffer block by block (each block
        keeps a view of it), so packing a big drawing does not hold its points twice."""
        self._pool_points()
        names = []
        parts = []
        for sg in self._segs:
            if isinstance(sg, list):
                parts.append(Packed.from_strokes(sg, names))
            else:
                p = Packed.__new__(Packed)
                for k in Packed.__slots__:
                    setattr(p, k, getattr(sg, k))
                nm = sg.layer_names[0]
                if nm not in names:
                    names.append(nm)
                p.layer = np.full(len(sg), names.index(nm), np.int64)
                parts.append(p)
        if len(parts) == 1:
            parts[0].layer_names = names
            return parts[0]
        return Packed.concat(parts, names)

    def _pool_points(self):
        """Move the ``pts`` of consecutive bulk blocks into one array (copy one block, drop
        its own array, next): peak memory = the drawing's points + one block, not twice them."""
        run = []
        for sg in self._segs + [[]]:
            if not isinstance(sg, list) and len(sg):
                run.append(sg)
                continue
            if len(run) > 1 and _adjacent([b.pts for b in run]) is None:
                buf = np.empty((sum(len(b.pts) for b in run), 2))
                o = 0
                for b in run:
                    n = len(b.pts)
                    buf[o:o + n] = b.pts
                    b.pts = buf[o:o + n]
                    o += n
                    release_memory()          # the block's own array, freed just now
            run = []

    def layers(self) -> list[str]:
        seen = {}
        for sg in self._segs:
            if isinstance(sg, list):
                for s in sg:
                    seen.setdefault(s.layer, None)
            elif len(sg):
                seen.setdefault(sg.layer_names[0], None)
        return list(seen)

    def by_layer(self) -> dict:
        out = {name: [] for name in self.layers()}
        for s in self.strokes:
            out[s.layer].append(s)
        return out

    def bbox(self, packed=None):
        """``(2, 2)`` ink box in page mm (None for an empty drawing)."""
        P = self.packed() if packed is None else packed
        S = len(P)
        if not S:
            return None
        nonempty = np.diff(P.start) > 0
        if not nonempty.all():
            raise ValueError("zero-size array to reduction operation minimum which has no identity")
        lo = np.minimum.reduceat(P.pts, P.start[:-1], axis=0)
        hi = np.maximum.reduceat(P.pts, P.start[:-1], axis=0)
        mw = P.max_width()
        hw = np.where(~P.has_fill | (mw > 0), mw / 2, 0.0)[:, None]
        return np.stack([(lo - hw).min(0), (hi + hw).max(0)])

    def pen(self, transform=None, **attrs):
        """A fontTools-style pen adding one stroke per contour with ``attrs`` (see
        :class:`DrawingPen`)."""
        return __getattr__("DrawingPen")(self, transform=transform, **attrs)

    def validate(self, packed=None):
        """Raise :class:`OutputError` if the drawing cannot be written; returns :meth:`packed`."""
        w, h = self.page_size
        if not (w > 0 and h > 0):
            raise OutputError("page size must be positive.")
        if not len(self):
            raise OutputError("the drawing is empty: nothing to write.")
        P = self.packed() if packed is None else packed
        i = P.check_finite()
        if i is not None:
            raise OutputError(f"stroke {i} (layer {P.layer_names[P.layer[i]]!r}) has NaN or infinite coordinates or widths.")
        neg = P.first_negative_width()
        if neg is not None:
            raise OutputError(f"stroke {neg} (layer {P.layer_names[P.layer[neg]]!r}) has a negative width.")
        e = np.flatnonzero(np.diff(P.start) < 1)
        if e.size:
            i = int(e[0])
            raise OutputError(f"stroke {i} (layer {P.layer_names[P.layer[i]]!r}) has no points.")
        return P

    def stats(self):
        segs = 0
        for sg in self._segs:
            if isinstance(sg, list):
                segs += sum(s.n_segments for s in sg)
            else:
                c = np.diff(sg.start)
                segs += int(np.where(sg.cubic, (c - 1) // 3, c - 1).sum())
        return {"strokes": len(self), "layers": self.layers(), "segments": int(segs)}


def _pen_class():
    """:class:`DrawingPen`, made on first use (fontTools is imported only when a pen is used,
    not by every run that imports the drawing model)."""
    from fontTools.pens.basePen import BasePen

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

    return DrawingPen


_LAZY = {}


def __getattr__(name):
    """``DrawingPen`` and ``RecordingPen`` (fontTools) on first access."""
    if name == "DrawingPen":
        if name not in _LAZY:
            _LAZY[name] = _pen_class()
        return _LAZY[name]
    if name == "RecordingPen":
        from fontTools.pens.recordingPen import RecordingPen
        return RecordingPen
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Stroke", "Drawing", "DrawingPen", "Packed", "RecordingPen"]
