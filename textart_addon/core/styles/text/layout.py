"""Text layout on surfaces (paper 000, Section 4.1.1).

* Strips (Eq. 4.1): each surface is cut across the text direction into strips of equal Euclidean
  height, measured along the iso-curve at the middle of the along-parameter (ū). The arc length is
  integrated by Gauss–Legendre on sub-intervals of every knot span and inverted by safeguarded
  Newton iterations on the cubic Hermite interpolant of s(t) (exact values and speeds at nodes).
* Line breaking (Eq. 4.2): the text is broken into lines, at word boundaries and without
  hyphenation, so that the cumulative text length at each break is the nearest word boundary to the
  text length proportional to the cumulative usable base-line arc length.
* Placement: glyphs advance by *arc length* along the line's mid-curve: each glyph's parameter
  range is the inverse arc-length image of [pen, pen + advance] × scale, so a glyph's world width
  equals its advance × scale wherever the parameterisation is uneven; its height fills the strip
  (font ascender..descender). The font → (u, v) map is affine per glyph, so every glyph Bézier
  stays a Bézier of the same degree in the parameter domain and its composition with the surface
  is exact.

Text size is one world line height for all surfaces: with ``lines=N`` the height is the one giving
the tallest surface N lines (the CLI's ``--lines``); every surface then gets floor(H / h) strips.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from ...errors import LayoutError, InputError
from ...geometry.bspline import basis_funs, basis_funs_derivs, find_span

__all__ = ["ArcLengthTable", "strip_cuts", "plan_layout", "Layout", "break_lines", "words_of"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def _breakpoints(surface, axis):
    knots = surface.knots_u if axis == 0 else surface.knots_v
    (a, b) = surface.domain[axis]
    k = knots[(knots > a) & (knots < b)]
    return np.unique(np.concatenate([[a], k, [b]]))


def _iso_curves(surface, direction, values):
    """Homogeneous control polygons of many iso-curves at once (as ``surface.iso_curve``):
    ``(Pw (L, n, 4), knots, degree)``."""
    values = np.asarray(values, dtype=float).reshape(-1)
    Pw = np.asarray(surface.homogeneous, dtype=float)
    if direction == "u":          # curves v -> S(value, v)
        ku, p, kc, dc = surface.knots_u, int(surface.degree_u), surface.knots_v, int(surface.degree_v)
        net = Pw                                                            # (nu, nv, 4)
    else:                         # curves u -> S(u, value)
        ku, p, kc, dc = surface.knots_v, int(surface.degree_v), surface.knots_u, int(surface.degree_u)
        net = Pw.transpose(1, 0, 2)                                         # (nv, nu, 4)
    if values.size == 0:
        return np.zeros((0, net.shape[1], 4)), np.asarray(kc, float).copy(), dc
    span = find_span(ku, p, values)
    N = basis_funs(ku, p, span, values)                                     # (L, p+1)
    rows = net[span[:, None] - p + np.arange(p + 1)]                        # (L, p+1, n, 4)
    return np.einsum("li,lijc->ljc", N, rows), np.asarray(kc, float).copy(), dc


class ArcLengthTable:
    """Arc length of iso-curves of ``surface`` along parameter ``axis`` (0 = u, 1 = v) at fixed
    values ``fixed`` (L,) of the other parameter.

    ``nodes`` (M+1,) sub-divide every knot span into ``sub`` equal parts; ``cum`` (L, M+1) is the
    arc length from the start of the domain to each node (8-point Gauss–Legendre per part),
    ``speed_l``, ``speed_r`` (L, M) = ‖∂S/∂t‖ at the two ends of every part (one-sided).
    """

    def __init__(self, surface, axis, fixed, sub=16):
        self.surface = surface
        self.axis = int(axis)
        fixed = np.atleast_1d(np.asarray(fixed, dtype=float))
        self.fixed = fixed
        # homogeneous control polygons of the iso-curves (1-D evaluation is far cheaper)
        iso_dir = "v" if self.axis == 0 else "u"
        self._Pw, self._knots, self._deg = _iso_curves(surface, iso_dir, fixed)
        L = fixed.size
        lines = np.arange(L)
        br = _breakpoints(surface, self.axis)
        parts = [np.linspace(br[i], br[i + 1], sub + 1)[:-1] for i in range(len(br) - 1)]
        self.nodes = np.concatenate(parts + [br[-1:]])
        a, b = self.nodes[:-1], self.nodes[1:]
        half = 0.5 * (b - a)
        x = (0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]        # (M, 8)
        # the same parameters on every line: basis functions once, all lines in one product
        eps = 1e-10 * (b - a)
        sp = self._shared_speed(np.concatenate([x.ravel(), a + eps, b - eps]))   # (L, 10 M)
        Mn = a.size
        sp_gl = sp[:, :8 * Mn].reshape(L, Mn, 8)
        seg = (sp_gl @ _GL_W) * half[None, :]
        self.cum = np.concatenate([np.zeros((L, 1)), np.cumsum(seg, axis=1)], axis=1)
        # one-sided speeds at the ends of every part (the speed may jump at a knot)
        self.speed_l = sp[:, 8 * Mn:9 * Mn]
        self.speed_r = sp[:, 9 * Mn:]

    def _shared_speed(self, t):
        """‖dC/dt‖ of every iso-curve at the same parameters t (T,) -> (L, T)."""
        p = self._deg
        t = np.ascontiguousarray(t, dtype=float)
        span = find_span(self._knots, p, t)
        D = basis_funs_derivs(self._knots, p, span, t, 1)                   # (T, 2, p+1)
        idx = span[:, None] - p + np.arange(p + 1)                          # (T, p+1)
        P = self._Pw[:, idx]                                                # (L, T, p+1, 4)
        A = np.matmul(D, P)                                                 # (L, T, 2, 4)
        w = A[..., 0, 3:4]
        C = A[..., 0, :3] / w
        d = (A[..., 1, :3] - A[..., 1, 3:4] * C) / w
        return np.sqrt(np.einsum("...i,...i->...", d, d))

    def _curve_speed(self, t, li):
        """‖dC/dt‖ of iso-curves ``li`` at params t (same shapes)."""
        p = self._deg
        t = np.ascontiguousarray(t, dtype=float)
        span = find_span(self._knots, p, t)
        D = basis_funs_derivs(self._knots, p, span, t, 1)                   # (..., 2, p+1)
        idx = span[..., None] - p + np.arange(p + 1)
        P = self._Pw[np.broadcast_to(np.asarray(li), t.shape)[..., None], idx]   # (..., p+1, 4)
        A = np.einsum("...kj,...jd->...kd", D, P)                           # (..., 2, 4)
        w = A[..., 0, 3:4]
        C = A[..., 0, :3] / w
        d = (A[..., 1, :3] - A[..., 1, 3:4] * C) / w
        return np.linalg.norm(d, axis=-1)

    @property
    def length(self):
        """(L,) total arc length of each iso-curve."""
        return self.cum[:, -1]

    def _hermite(self, li, k):
        h = self.nodes[k + 1] - self.nodes[k]
        return (self.cum[li, k], self.cum[li, k + 1], self.speed_l[li, k] * h, self.speed_r[li, k] * h)

    @staticmethod
    def _h(tau, s0, s1, d0, d1):
        t2, t3 = tau * tau, tau * tau * tau
        return (s0 * (2 * t3 - 3 * t2 + 1) + d0 * (t3 - 2 * t2 + tau)
                + s1 * (-2 * t3 + 3 * t2) + d1 * (t3 - t2))

    @staticmethod
    def _dh(tau, s0, s1, d0, d1):
        t2 = tau * tau
        return (s0 * (6 * t2 - 6 * tau) + d0 * (3 * t2 - 4 * tau + 1)
                + s1 * (-6 * t2 + 6 * tau) + d1 * (3 * t2 - 2 * tau))

    def s_of_t(self, t, line=0):
        """Arc length at parameters t of curve(s) ``line`` (broadcast)."""
        t, li = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(line))
        k = np.clip(np.searchsorted(self.nodes, t, side="right") - 1, 0, self.nodes.size - 2)
        h = self.nodes[k + 1] - self.nodes[k]
        tau = np.clip((t - self.nodes[k]) / h, 0.0, 1.0)
        return self._h(tau, *self._hermite(li, k))

    def s_exact(self, t, line=0):
        """Arc length at t by Gauss–Legendre from the node below t (no interpolation)."""
        t, li = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(line))
        shape = t.shape
        t, li = t.reshape(-1), li.reshape(-1).astype(np.int64)
        k = np.clip(np.searchsorted(self.nodes, t, side="right") - 1, 0, self.nodes.size - 2)
        a = self.nodes[k]
        half = 0.5 * (t - a)
        x = (a + half)[:, None] + half[:, None] * _GL_X[None, :]
        sp = self._curve_speed(x, np.broadcast_to(li[:, None], x.shape))
        return (self.cum[li, k] + (sp @ _GL_W) * half).reshape(shape)

    def t_of_s(self, s, line=0, refine=True):
        """Parameter at arc length s on curve(s) ``line`` (monotone inversion; s clamped):
        safeguarded Newton on the Hermite interpolant, then (``refine``) one Newton step on the
        exact Gauss–Legendre arc length."""
        s, li = np.broadcast_arrays(np.asarray(s, dtype=float), np.asarray(line))
        shape = s.shape
        s, li = s.reshape(-1), li.reshape(-1).astype(np.int64)
        L, M1 = self.cum.shape
        # one search in the concatenation of all (monotone) tables, offset per line
        span = float(self.cum[:, -1].max()) + 1.0
        flat = (self.cum + (np.arange(L) * span)[:, None]).reshape(-1)
        sc = np.clip(s, 0.0, self.cum[li, -1])
        pos = np.searchsorted(flat, sc + li * span, side="right") - 1 - li * M1
        k = np.clip(pos, 0, M1 - 2)
        s0, s1, d0, d1 = self._hermite(li, k)
        ds = s1 - s0
        tau = np.where(ds > 0, (sc - s0) / np.where(ds > 0, ds, 1.0), 0.0)
        lo, hi = np.zeros_like(tau), np.ones_like(tau)
        for _ in range(3):                      # safeguarded Newton on the Hermite cubic
            f = self._h(tau, s0, s1, d0, d1) - sc
            lo = np.where(f < 0, tau, lo)
            hi = np.where(f >= 0, tau, hi)
            df = self._dh(tau, s0, s1, d0, d1)
            step = np.where(df > 1e-14 * np.maximum(ds, 1e-300), f / np.where(df > 0, df, 1.0), np.inf)
            new = tau - step
            bad = ~((new >= lo) & (new <= hi))  # inclusive: an exact root (f = 0) is kept
            tau = np.where(bad, 0.5 * (lo + hi), new)
        t = self.nodes[k] + tau * (self.nodes[k + 1] - self.nodes[k])
        if refine and t.size:
            err = self.s_exact(t, li) - sc
            sp = self._curve_speed(t, li)
            ok = sp > 1e-12 * np.maximum(self.cum[li, -1], 1e-300)
            tn = t - np.where(ok, err / np.where(ok, sp, 1.0), 0.0)
            t = np.clip(tn, self.nodes[k], self.nodes[k + 1])
        return t.reshape(shape)


def strip_cuts(surface, n, axis_across=1, at=None, sub=16):
    """Eq. 4.1: parameters (n+1,) along ``axis_across`` cutting ``surface`` into n strips of equal
    arc length on the iso-curve at the middle ``at`` of the other parameter (default its middle)."""
    if n < 1:
        raise LayoutError(f"number of lines must be at least 1, got {n}")
    other = 1 - axis_across
    if at is None:
        at = 0.5 * sum(surface.domain[other])
    tab = ArcLengthTable(surface, axis_across, [at], sub=sub)
    return tab.t_of_s(np.linspace(0.0, tab.length[0], n + 1), 0)


# ----------------------------------------------------------------------------- text stream
_BREAKING_SPACE = re.compile(r"[^\S\u00a0\u2007\u202f]+")   # white space except no-break spaces
_INVISIBLE: dict = {}        # code point -> None (drop) / "\ufffd" (lone surrogate), per character seen
_CHECKED: set = set()        # code points already looked up


def clean_text(text):
    """``text`` without the characters that draw nothing: control characters other than white
    space (NUL, BEL, ...) and format characters (zero-width space / joiners, BOM, soft hyphen,
    bidi marks); lone surrogates become U+FFFD.

    Only the distinct characters of ``text`` are looked up in ``unicodedata`` (once per process
    each), not the whole code space."""
    new = {ord(c) for c in set(text)} - _CHECKED
    if new:
        import unicodedata
        for cp in new:
            ch = chr(cp)
            cat = unicodedata.category(ch)
            if (cat == "Cc" and not ch.isspace()) or cat == "Cf":
                _INVISIBLE[cp] = None
            elif cat == "Cs":
                _INVISIBLE[cp] = "\ufffd"
        _CHECKED.update(new)
    return text.translate(_INVISIBLE) if _INVISIBLE else text


def words_of(text):
    """Words of ``text`` split at white space (line ends count as spaces; no hyphenation; no-break
    spaces stay inside words), after :func:`clean_text`."""
    return [w for w in _BREAKING_SPACE.split(clean_text(text)) if w]


def break_lines(word_widths, space, capacities, repeat=False):
    """Eq. 4.2 line breaking at word boundaries.

    word_widths (W,) natural widths of the words (font units), space the width of one inter-word
    space, capacities (N,) usable lengths of the lines (same units, or any proportional unit when
    ``repeat`` is False). Returns a list of N (first_word, n_words) with first_word an index into
    the (cyclically repeated, when ``repeat``) word stream.

    The text length at a break is the width of the words so far plus one space between
    consecutive words of a line. Each break is the word boundary nearest to the target
    T · cumsum(C)_i / sum(C), where T is the whole text's length (``repeat=False``) or the total
    capacity (``repeat=True``: the text repeats cyclically to fill every line).
    """
    ww = np.asarray(word_widths, dtype=float)
    cap = np.asarray(capacities, dtype=float)
    if ww.size == 0:
        raise LayoutError("the text has no words to lay out")
    if not np.all(np.isfinite(ww)) or ww.min() <= 0 or not (np.isfinite(space) and space >= 0):
        raise LayoutError("some words of the text have no width (or a negative one): the letter "
                          "spacing is too negative for this font; use a letter_spacing nearer 0")
    n = cap.size
    if n == 0:
        return []
    total_cap = cap.sum()
    if repeat:
        # enough cycles of the word stream to cover the capacity (+ slack)
        per_cycle = ww.sum() + space * ww.size
        cycles = int(np.ceil((total_cap + n * (ww.max() + space)) / per_cycle)) + 1
        stream = np.tile(ww, cycles)
        T = total_cap
    else:
        stream = ww
        T = ww.sum() + space * max(ww.size - n, 0)   # text length without the n-1 line-end spaces
    # positions of word ends along the stream if every gap were counted: end_k = sum(w) + k*space.
    # Each line-start loses one gap, so the length of the text in lines 0..i is
    # end_{b_i} - (i) * space  (b_i = index of the last word of line i). Work greedily per line.
    ends = np.cumsum(stream) + space * np.arange(stream.size)
    targets = T * np.cumsum(cap) / total_cap
    out = []
    start = 0
    for i in range(n):
        remaining_lines = n - i - 1
        tgt = targets[i] + i * space            # in 'ends' coordinates
        if i == n - 1 and not repeat:
            last = stream.size - 1
        else:
            j = int(np.searchsorted(ends, tgt))
            cand = [c for c in (j - 1, j) if start - 1 <= c < stream.size]
            last = min(cand, key=lambda c: abs((ends[c] if c >= 0 else -space) - tgt)) if cand else start - 1
            if not repeat:
                # leave at least nothing negative; the last line takes the rest
                last = min(last, stream.size - 1)
        last = max(last, start - 1)
        out.append((start, last - start + 1))
        start = last + 1
    return out


# ----------------------------------------------------------------------------- layout
@dataclass
class Layout:
    """All glyphs of a text layout.

    Per glyph (G): ``surface`` (index), ``glyph`` (index into ``glyph_names``), ``line`` (index
    into the line arrays), ``affine`` (G, 2, 3) mapping font units (x, y) relative to the glyph's
    origin to (u, v): ``uv = A[:, :2] @ (x, y) + A[:, 2]``, ``center_uv`` (G, 2) centre of the
    glyph's parametric bounding box, ``char`` the character.
    Per line (N): ``line_surface``, ``line_across`` (N, 2) across-parameter range of the glyph
    box, ``line_mid`` across-parameter of the mid-curve, ``line_length`` usable world length,
    ``line_text`` text of the line, ``line_scale`` world units per font unit along the line.
    """
    glyph_names: list
    surface: np.ndarray
    glyph: np.ndarray
    line: np.ndarray
    affine: np.ndarray
    center_uv: np.ndarray
    chars: list
    line_surface: np.ndarray
    line_across: np.ndarray
    line_mid: np.ndarray
    line_length: np.ndarray
    line_capacity: np.ndarray
    line_text: list
    line_scale: np.ndarray
    line_height: float
    font_scale: float
    strips: list = field(default_factory=list)      # per surface: (axis_across, cuts array)
    word_lengths: list = field(default_factory=list)  # per line: natural text length (font units)
    line_flip: np.ndarray = None
    line_mirror: np.ndarray = None

    @property
    def n_glyphs(self):
        return int(self.glyph.shape[0])


def _as_list(x, n, what):
    if isinstance(x, (list, tuple, np.ndarray)):
        if len(x) != n:
            raise InputError(f"{what} was given for {len(x)} surfaces, but there are {n}")
        return list(x)
    return [x] * n


def plan_layout(surfaces, font, text, *, lines=None, line_height=None, direction="u",
                flip=False, mirror=False, margin=0.25, letter_spacing=0.0, word_spacing=1.0,
                repeat=True, sub=16, min_line_length=1.0, orient_lines=None,
                refine=False, max_word_gap=3.0, align="justify", max_glyphs=3_000_000):
    """Lay ``text`` out on ``surfaces`` (list of NurbsSurface) with ``font`` (a Font).

    lines: N lines on the tallest surface (default 30 when neither lines nor line_height);
    line_height: world height of one line (overrides lines). direction 'u' (text runs along u,
    strips stacked in v) or 'v'; flip rotates the text by 180° on the surface; mirror reverses the
    across direction (reading the text from the surface's other side); both may be per-surface
    lists. margin: left/right margin in line heights; letter_spacing (em fraction) added after
    each glyph; word_spacing multiplies the font's space width; repeat: repeat the text to fill
    every line (else Eq. 4.2 spreads the text once over all lines, stretching it along the lines).
    Lines shorter than ``min_line_length`` line heights are left empty.
    refine: exact (Gauss–Legendre Newton step) inversion of the glyph positions too (slower;
    the Hermite inversion with ``sub`` parts per knot span is accurate to ~1e-5 relative).
    max_word_gap: widest inter-word gap of a justified line, in (word_spacing-scaled) spaces;
    align: 'justify' (repeated text fills every line edge to edge by widening the gaps up to
    ``max_word_gap``; a line that would need wider gaps keeps normal spaces and is centred),
    'left' or 'center' (normal spaces, ragged; gaps shrink to 0.4 space only on an overfull
    line).
    max_glyphs: a layout estimated to place more glyph slots than this raises
    :class:`LayoutError` at once (instead of running for hours on, say, 100,000 lines).
    orient_lines: optional callable ``(surface_index, along_axis, mid (n,), flip, mirror) ->
    (flip (n,), mirror (n,))`` deciding the orientation of every line of a surface (e.g. from the
    camera, so text reads upright on every visible part of a surface).

    Stages: :func:`_surface_heights` (Eq. 4.1 heights) → :func:`_resolve_line_height` →
    :func:`_check_glyph_budget` → :func:`_strip_lines` (strips and line mid-curves) →
    :func:`_line_tables` (arc length along every line) → :func:`_line_orientation` →
    :func:`_word_tables` (glyphs of every distinct word) → :func:`_drop_wide_words` →
    :func:`break_lines` (Eq. 4.2) → :func:`_place_words` (pen positions, scales) →
    :func:`_glyph_instances` → :func:`_glyph_affines` (font units → (u, v) per glyph).
    """
    if isinstance(surfaces, (list, tuple)) is False:
        surfaces = [surfaces]
    ns = len(surfaces)
    if ns == 0:
        raise LayoutError("no surfaces to lay text on")
    dirs = _as_list(direction, ns, "direction")
    flips = _as_list(flip, ns, "flip")
    mirrors = _as_list(mirror, ns, "mirror")
    for d in dirs:
        if d not in ("u", "v"):
            raise InputError(f"text direction must be 'u' or 'v', got {d!r}")
    if align not in ("justify", "left", "center"):
        raise InputError(f"align must be 'justify', 'left' or 'center', got {align!r}")
    if not (np.isfinite(max_word_gap) and max_word_gap >= 1.0):
        raise InputError(f"max_word_gap must be a number >= 1 (in spaces), got {max_word_gap}")
    words = words_of(text if text is not None else "")
    if not words:
        raise LayoutError("the text is empty: nothing to lay out")
    extent = font.line_extent
    upm = font.units_per_em
    across_tabs, heights = _surface_heights(surfaces, dirs, sub)
    line_height = _resolve_line_height(heights, lines, line_height)
    scale = line_height / extent                       # world units per font unit
    _check_glyph_budget(surfaces, dirs, heights, line_height,
                        scale * _narrowest_pitch(font, text, letter_spacing * upm), max_glyphs)
    strips, L_surf, L_across, L_mid = _strip_lines(surfaces, dirs, flips, heights, across_tabs,
                                                   line_height)
    line_tab, line_local, lengths = _line_tables(surfaces, dirs, L_surf, L_mid, sub)
    L_flip, L_mirror = _line_orientation(dirs, flips, mirrors, L_surf, L_mid, orient_lines)
    marg = margin * line_height
    usable = lengths - 2 * marg
    (gid, gline, gx0, chars, g_names, g_adv, g_cen, line_text, line_scale, word_len,
     cap_font) = fill_lines(font, words, usable, scale, repeat, letter_spacing, word_spacing,
                            max_word_gap, align, min_line_length * line_height,
                            empty="every line is shorter than the margins")
    gsurf = L_surf[gline]
    A = _glyph_affines(surfaces, dirs, font, line_tab, line_local, lengths, L_across, L_flip,
                       L_mirror, line_scale, marg, gid, gline, gx0, gsurf, g_adv, refine)
    cen = np.einsum("gij,gj->gi", A[:, :, :2], g_cen[gid]) + A[:, :, 2]
    return Layout(
        glyph_names=g_names, surface=gsurf, glyph=gid, line=gline, affine=A,
        center_uv=cen, chars=chars, line_surface=L_surf, line_across=L_across, line_mid=L_mid,
        line_length=usable, line_capacity=cap_font, line_text=line_text,
        line_scale=line_scale, line_height=line_height, font_scale=scale,
        strips=strips, word_lengths=word_len, line_flip=L_flip, line_mirror=L_mirror)


def fill_lines(font, words, usable, scale, repeat, letter_spacing, word_spacing, max_word_gap,
               align, min_len, empty="every run of text is shorter than the margins"):
    """Eq. 4.2 over the runs and the justified pen positions: the very filling stages of
    :func:`plan_layout` and of the mesh layout (word tables, wide words, line breaks, word placement, glyph
    instances); only the line geometry differs between the surface kinds. Returns per glyph
    ``(gid, line, x0 font units)``, chars, the glyph tables, per line text / scale / natural
    length, capacities (font units)."""
    if align not in ("justify", "left", "center"):
        raise InputError(f"align must be 'justify', 'left' or 'center', got {align!r}")
    upm = font.units_per_em
    active = usable >= min_len
    cap_font = np.where(active, usable, 0.0) / scale
    ls = letter_spacing * upm
    wt = _word_tables(words, font, ls)
    space = font.advance(font.glyph_name(" ")) * word_spacing + ls
    act = np.flatnonzero(active)
    if act.size == 0:
        raise LayoutError(f"{empty}: use a smaller line height")
    words, word_id, wwidth = _drop_wide_words(words, wt["word_id"], wt["width"][wt["word_id"]],
                                              float(cap_font[act].max()))
    brk = break_lines(wwidth, space, cap_font[act], repeat=repeat)
    placed = _place_words(act, brk, words, word_id, wwidth, cap_font, space,
                          float(max_word_gap) * space, align, repeat, scale, usable.size)
    gid, gline, gx0, chars = _glyph_instances(wt, placed)
    return (gid, gline, gx0, chars, wt["g_names"], wt["g_adv"], wt["g_cen"], placed["line_text"],
            placed["line_scale"], placed["word_len"], cap_font)


def _along(d):
    """Parameter axis the text runs along: 0 for direction 'u', 1 for 'v'."""
    return 0 if d == "u" else 1


def _surface_heights(surfaces, dirs, sub):
    """Eq. 4.1: every surface's height across the text (arc length of the across iso-curve at
    the middle of the along parameter). Returns (across ArcLengthTables, heights (ns,))."""
    across_tabs = []
    heights = np.zeros(len(surfaces))
    for i, s in enumerate(surfaces):
        along = _along(dirs[i])
        mid = 0.5 * sum(s.domain[along])
        tab = ArcLengthTable(s, 1 - along, [mid], sub=sub)
        across_tabs.append(tab)
        heights[i] = tab.length[0]
    if not heights.max() > 0:
        raise LayoutError("no surface has any height across the text direction (degenerate "
                          "surfaces: a point or a curve); nothing to lay text on")
    return across_tabs, heights


def _resolve_line_height(heights, lines, line_height):
    """World line height: given, or the one giving the tallest surface ``lines`` (default 30)."""
    if line_height is None:
        if lines is None:
            lines = 30
        if int(lines) < 1:
            raise InputError(f"the number of lines must be at least 1, got {lines}")
        line_height = heights.max() / int(lines)
    line_height = float(line_height)
    if not (line_height > 0 and np.isfinite(line_height)):
        raise InputError(f"the line height must be a positive number, got {line_height}")
    return line_height


def _narrowest_pitch(font, text, extra):
    """Font units of the narrowest glyph step the text can make: the smallest advance of its
    characters (spaces included) plus the letter spacing ``extra``; at least 1/20 em."""
    # in text order: missing characters are then reported in the order the text has them
    chars = list(dict.fromkeys(c for c in (text or "") if c.isprintable())) or ["n"]
    adv = min(font.advance(font.glyph_name(c)) for c in chars[:4096])
    return max(adv + extra, 0.05 * font.units_per_em)


def _check_glyph_budget(surfaces, dirs, heights, line_height, pitch, max_glyphs):
    """Refuse absurd layouts before doing the work, with an estimate that is never low:
    lines × the longest line of each surface (5 across parameters) / the narrowest glyph step
    ``pitch`` (world units)."""
    n_lines = np.floor(heights / line_height * (1 + 1e-9))
    if not (n_lines.sum() > 0 and max_glyphs):
        return
    along_len = np.zeros(len(surfaces))
    for i, s in enumerate(surfaces):
        if n_lines[i] < 1:
            continue
        along = _along(dirs[i])
        a0, a1 = s.domain[1 - along]
        along_len[i] = ArcLengthTable(s, along, list(np.linspace(a0, a1, 5)), sub=2).length.max()
    estimate = float(np.sum(n_lines * along_len) / max(pitch, 1e-300))
    if estimate > max_glyphs:
        raise LayoutError(
            f"{int(n_lines.sum())} lines of text would place up to about {estimate:.3g} glyphs, "
            f"more than the limit of {int(max_glyphs):,}; use fewer lines or a larger line "
            f"height (or raise the limit: --opt max_glyphs=N)")


def _strip_lines(surfaces, dirs, flips, heights, across_tabs, line_height):
    """Strips and line mid-curves of every surface, lines in reading order. Returns (strips
    [(across axis, cut parameters (n+1,))] per surface, L_surf (nl,), L_across (nl, 2) the
    glyph box's across parameter range, L_mid (nl,) the mid-curve's across parameter)."""
    L_surf, L_across, L_mid = [], [], []
    strips = []
    for i, s in enumerate(surfaces):
        n = int(np.floor(heights[i] / line_height * (1 + 1e-9)))
        across = 1 - _along(dirs[i])
        if n < 1:
            strips.append((across, np.zeros(0)))
            continue
        H = heights[i]
        cuts_s = np.linspace(0.0, H, n + 1)
        pad = 0.5 * (H / n - line_height)
        lo_s, hi_s = cuts_s[:-1] + pad, cuts_s[1:] - pad
        # one inversion for the cuts, the glyph boxes' edges and the mid-curves (y_mid at the
        # strip middle; glyph y descender..ascender -> across parameter, affine)
        tt = across_tabs[i].t_of_s(np.concatenate([cuts_s, lo_s, hi_s, 0.5 * (lo_s + hi_s)]), 0)
        strips.append((across, tt[:n + 1]))
        lo, hi, mid = tt[n + 1:2 * n + 1], tt[2 * n + 1:3 * n + 1], tt[3 * n + 1:]
        order = np.arange(n)
        # reading order: top line first (across decreasing) unless flipped
        if not bool(flips[i]):
            order = order[::-1]
        for j in order:
            L_surf.append(i)
            L_across.append((lo[j], hi[j]))
            L_mid.append(mid[j])
    if not L_surf:
        raise LayoutError(f"the line height {line_height:.4g} is taller than every surface "
                          f"(tallest {heights.max():.4g}); use fewer lines or a smaller height")
    return (strips, np.asarray(L_surf), np.asarray(L_across, dtype=float).reshape(-1, 2),
            np.asarray(L_mid, dtype=float))


def _line_tables(surfaces, dirs, L_surf, L_mid, sub):
    """Arc length along every line's mid-curve, batched per surface. Returns (ArcLengthTable
    per surface or None, line_local (nl,) the line's row in its table, lengths (nl,))."""
    nl = L_surf.size
    line_tab = [None] * len(surfaces)
    line_local = np.zeros(nl, dtype=np.int64)
    lengths = np.zeros(nl)
    for i, s in enumerate(surfaces):
        sel = np.flatnonzero(L_surf == i)
        if sel.size == 0:
            continue
        tab = ArcLengthTable(s, _along(dirs[i]), L_mid[sel], sub=sub)
        line_tab[i] = tab
        line_local[sel] = np.arange(sel.size)
        lengths[sel] = tab.length
    return line_tab, line_local, lengths


def _line_orientation(dirs, flips, mirrors, L_surf, L_mid, orient_lines):
    """Per-line (flip (nl,), mirror (nl,)): the surface's, or ``orient_lines``' decision."""
    L_flip = np.array([bool(flips[i]) for i in L_surf])
    L_mirror = np.array([bool(mirrors[i]) for i in L_surf])
    if orient_lines is not None:
        for i in range(len(dirs)):
            sel = np.flatnonzero(L_surf == i)
            if sel.size:
                f_, m_ = orient_lines(i, _along(dirs[i]), L_mid[sel], bool(flips[i]),
                                      bool(mirrors[i]))
                L_flip[sel] = np.asarray(f_, dtype=bool)
                L_mirror[sel] = np.asarray(m_, dtype=bool)
    return L_flip, L_mirror


def _word_tables(words, font, ls):
    """Glyph tables of every distinct word. Returns a dict: ``word_id`` (len(words),) distinct
    word of each word; per distinct word ``start``, ``count`` (its glyphs in ``gid`` / ``x`` /
    ``chars``), ``width`` (font units); ``gid`` / ``x`` / ``chars`` per word glyph (glyph
    index, pen offset, character); per glyph ``g_names``, ``g_adv`` (advance), ``g_cen``
    ``(g, 2)`` (bounding-box centre). Glyphs without outline (spaces) are left out."""
    upm = font.units_per_em
    names_index, g_names, g_adv, g_cen = {}, [], [], []
    wdict = {}
    word_id = np.empty(len(words), dtype=np.int64)
    W_gid, W_x, W_start, W_count, W_width, W_chars = [], [], [], [], [], []
    for wi, w in enumerate(words):
        k = wdict.get(w)
        if k is None:
            k = len(W_width)
            wdict[w] = k
            names, x, width = font.shape(w, ls)
            gids, xs, chs = [], [], []
            for c, (nm, xx) in enumerate(zip(names, x)):
                g = font.outline(nm)
                if g.n_segments == 0:
                    continue
                if nm not in names_index:
                    names_index[nm] = len(g_names)
                    g_names.append(nm)
                    g_adv.append(max(g.advance, 1e-3 * upm))
                    bb = g.bbox
                    g_cen.append((0.5 * (bb[0] + bb[2]), 0.5 * (bb[1] + bb[3])))
                gids.append(names_index[nm])
                xs.append(xx)
                chs.append(w[c])
            W_start.append(sum(W_count))
            W_count.append(len(gids))
            W_gid.extend(gids)
            W_x.extend(xs)
            W_chars.extend(chs)
            W_width.append(width)
        word_id[wi] = k
    if not g_names:
        raise LayoutError("no glyph could be placed: the text has no drawable characters")
    return {"word_id": word_id, "start": np.asarray(W_start, dtype=np.int64),
            "count": np.asarray(W_count, dtype=np.int64), "width": np.asarray(W_width, dtype=float),
            "gid": np.asarray(W_gid, dtype=np.int64), "x": np.asarray(W_x, dtype=float),
            "chars": W_chars, "g_names": g_names, "g_adv": np.asarray(g_adv),
            "g_cen": np.asarray(g_cen, dtype=float).reshape(-1, 2)}


def _drop_wide_words(words, word_id, wwidth, longest):
    """Leave out (with one warning) the words wider than the longest line: squeezed, they would
    only be a smear. Returns (words, word_id, wwidth) of the kept words."""
    fits = wwidth <= longest
    if fits.all():
        return words, word_id, wwidth
    if not fits.any():
        raise LayoutError(f"every word of the text is wider than the longest line (the shortest "
                          f"word has {min(len(w) for w in words)} characters); use shorter words, "
                          f"fewer lines or a smaller line height")
    drop = sorted({words[k] for k in np.flatnonzero(~fits)}, key=len)
    warnings.warn(f"{len(drop)} word(s) wider than the longest line are left out (e.g. "
                  f"{drop[0][:20] + ('…' if len(drop[0]) > 20 else '')!r}).", stacklevel=3)
    return [w for w, f in zip(words, fits) if f], word_id[fits], wwidth[fits]


def _line_fit(widths, cap, space, max_gap, align, repeat):
    """Gap and along-scale of one line of words ``widths (count,)`` in capacity ``cap`` (font
    units): keep glyph proportions, spread the slack into the inter-word gaps within limits;
    compress / stretch along the line only when the gaps cannot absorb it. Returns
    (gap, sx, natural length)."""
    count = widths.size
    natural = widths.sum() + space * (count - 1)
    gap = space
    ragged = align != "justify"
    if repeat and count > 1:
        need = (cap - widths.sum()) / (count - 1)
        if align == "justify" and need > max_gap:
            ragged = True           # too few words for the strip: normal spaces, centred
        gap = max(need, 0.4 * space) if not ragged else max(min(need, space), 0.4 * space)
        sx = cap / (widths.sum() + gap * (count - 1))
    else:
        sx = cap / natural if natural > 0 else 1.0
    if repeat and sx > 1.0:
        sx = 1.0                    # never stretch glyphs: place a short line instead
    return gap, sx, natural


def _place_words(act_idx, brk, words, word_id, wwidth, cap_font, space, max_gap, align, repeat,
                 scale, nl):
    """Word instances of every line from the line breaks ``brk`` [(first, count)] of the active
    lines ``act_idx``. Returns a dict: ``line`` / ``word`` / ``pen`` per instance (line, distinct
    word, pen position in font units), ``line_text``, ``line_scale`` (nl,) world units per font
    unit along each line, ``word_len`` (nl,) natural text length."""
    nw = len(words)
    line_text = [""] * nl
    line_scale = np.zeros(nl)
    word_len = [0.0] * nl
    I_line, I_word, I_pen = [], [], []
    for li, (first, count) in zip(act_idx, brk):
        if count <= 0:
            continue
        idx = (first + np.arange(count)) % nw
        widths = wwidth[idx]
        cap = cap_font[li]
        gap, sx, word_len[li] = _line_fit(widths, cap, space, max_gap, align, repeat)
        used = (widths.sum() + gap * (count - 1)) * sx
        line_scale[li] = scale * sx
        line_text[li] = " ".join(words[k] for k in idx)
        lead = 0.0 if align == "left" else 0.5 * (cap - used) / sx
        I_line.append(np.full(count, li))
        I_word.append(word_id[idx])
        I_pen.append(np.concatenate([[0.0], np.cumsum(widths + gap)[:-1]]) + lead)
    if not I_line:
        raise LayoutError("no line received any text")
    return {"line": np.concatenate(I_line), "word": np.concatenate(I_word),
            "pen": np.concatenate(I_pen), "line_text": line_text, "line_scale": line_scale,
            "word_len": word_len}


def _glyph_instances(wt, placed):
    """Flatten word instances to glyphs: (glyph index (G,), line (G,), pen x in font units (G,),
    characters [G])."""
    I_word = placed["word"]
    cnt = wt["count"][I_word]
    G = int(cnt.sum())
    inst = np.repeat(np.arange(I_word.size), cnt)
    first_g = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    src = wt["start"][I_word][inst] + (np.arange(G) - first_g[inst])
    chars = [wt["chars"][k] for k in src.tolist()]
    return wt["gid"][src], placed["line"][inst], placed["pen"][inst] + wt["x"][src], chars


def _glyph_affines(surfaces, dirs, font, line_tab, line_local, lengths, L_across, L_flip,
                   L_mirror, line_scale, marg, gid, gline, gx0, gsurf, g_adv, refine):
    """Affine font-units → (u, v) map of every glyph ``(G, 2, 3)``: along the line by inverse
    arc length of [pen, pen + advance] (margins, flips and mirrors applied), across filling
    the strip from descender to ascender."""
    extent = font.line_extent
    gadv = g_adv[gid]
    A = np.zeros((gid.size, 2, 3))
    for i in range(len(surfaces)):
        sel = np.flatnonzero(gsurf == i)
        if sel.size == 0:
            continue
        along = _along(dirs[i])
        li = gline[sel]
        rev_along = L_flip[li] ^ L_mirror[li]
        rev_across = L_flip[li]
        sxw = line_scale[li]
        s0 = marg + gx0[sel] * sxw
        s1 = s0 + gadv[sel] * sxw
        s0 = np.where(rev_along, lengths[li] - s0, s0)
        s1 = np.where(rev_along, lengths[li] - s1, s1)
        loc = line_local[li]
        m = sel.size
        tt = line_tab[i].t_of_s(np.concatenate([s0, s1]), np.concatenate([loc, loc]),
                                refine=refine)
        t0, t1 = tt[:m], tt[m:]
        lo_a, hi_a = L_across[li, 0], L_across[li, 1]
        ext_a = (hi_a - lo_a) / extent
        # y = descender -> lo (or -> hi when the across direction is reversed)
        a_across = np.where(rev_across, -ext_a, ext_a)
        b_across = np.where(rev_across, hi_a + font.descender * ext_a,
                            lo_a - font.descender * ext_a)
        A[sel, along, 0] = (t1 - t0) / gadv[sel]
        A[sel, along, 2] = t0
        A[sel, 1 - along, 1] = a_across
        A[sel, 1 - along, 2] = b_across
    return A
