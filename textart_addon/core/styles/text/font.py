"""Outline fonts via fontTools: TrueType, OpenType/CFF, WOFF/WOFF2, Type 1.

A :class:`Font` gives glyph names for characters (missing ones map to the font's ``.notdef`` with
a warning), advance widths and pair kerning in font units, and glyph outlines as arrays of line
and cubic Bézier segments in font units (TrueType quadratics are degree-elevated exactly to
cubics), cached per glyph.

Outline arrays (:class:`GlyphOutline`):
    ``ctrl``    (S, 4, 2) control points; a line segment uses ``ctrl[s, :2]`` (the rest repeat
                its end point), a cubic uses all four.
    ``degree``  (S,) int, 1 or 3.
    ``contour`` (S,) int, index of the closed contour the segment belongs to; segments of one
                contour are consecutive and chained (end of s == start of s+1, last ends at first).
"""
from __future__ import annotations

import hashlib
import json
import os
import warnings
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ...errors import FontError, TextArtWarning
from ...geometry.bezier import basis

_MAX_MISSING_WARNINGS = 5      # distinct missing characters warned about one by one
FONTS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fonts")
DEFAULT_FONT = os.path.join(FONTS_DIR, "DejaVuSerif-Latin1.ttf")
DEFAULT_TEXT_FILE = os.path.join(FONTS_DIR, "sonnet130.txt")

_TYPE1_EXT = (".pfb", ".pfa", ".t1", ".ps")
_SFNT_EXT = (".ttf", ".otf", ".woff", ".woff2", ".ttc", ".otc")


def default_font_path() -> str:
    """Path of the bundled default font (DejaVu Serif, Latin-1 subset)."""
    return DEFAULT_FONT


def default_text() -> str:
    """Shakespeare's Sonnet CXXX, the text of every example of the paper."""
    with open(DEFAULT_TEXT_FILE, encoding="utf-8") as fh:
        return fh.read()


@dataclass
class GlyphOutline:
    """Outline of one glyph in font units; see the module docstring for the array layout."""
    name: str
    advance: float
    ctrl: np.ndarray
    degree: np.ndarray
    contour: np.ndarray
    bbox: tuple | None = None            # (xmin, ymin, xmax, ymax) of the control points

    @property
    def n_segments(self) -> int:
        return int(self.degree.shape[0])

    @property
    def n_contours(self) -> int:
        return int(self.contour.max()) + 1 if self.contour.size else 0

    @property
    def lines(self) -> np.ndarray:
        """(n, 2, 2) end points of the line segments."""
        return self.ctrl[self.degree == 1, :2]

    @property
    def cubics(self) -> np.ndarray:
        """(m, 4, 2) control points of the cubic segments."""
        return self.ctrl[self.degree == 3]

    def evaluate(self, samples: int = 8) -> np.ndarray:
        """(S, samples, 2) points on each segment (testing / previews)."""
        t = np.linspace(0.0, 1.0, samples)
        b = basis(3, t)                                                 # (samples, 4)
        pts = np.einsum("tk,skd->std", b, self.ctrl)
        lin = self.degree == 1
        if lin.any():
            p0, p1 = self.ctrl[lin, 0], self.ctrl[lin, 1]
            pts[lin] = p0[:, None] + t[None, :, None] * (p1 - p0)[:, None]
        return pts


_PEN_CLASS = []


def _segment_pen(glyph_set):
    """A :class:`_SegmentPen` (its class made on first use: fontTools is imported only when a
    font is actually read, not by every run that merely imports the text style)."""
    if not _PEN_CLASS:
        try:                                  # fontTools is a hard dependency of core
            from fontTools.pens.basePen import BasePen
        except ImportError as exc:           # pragma: no cover
            raise ImportError("textart core needs fontTools (pip install fonttools)") from exc

        class _SegmentPen(BasePen):
            """Collects closed contours of lines and cubics. ``BasePen._qCurveToOne`` elevates each
            quadratic to the exact cubic (P0, P0 + 2/3 (Q - P0), P2 + 2/3 (Q - P2), P2); implied
            on-curve points of TrueType and all-off-curve contours are resolved by BasePen."""

            def __init__(self, glyph_set):
                super().__init__(glyph_set)
                self.ctrl, self.degree, self.contour = [], [], []
                self._ci = -1
                self._start = None
                self._open = False

            def _moveTo(self, pt):
                if self._open:
                    self._close()
                self._ci += 1
                self._start = pt
                self._open = True

            def _lineTo(self, pt):
                cur = self._getCurrentPoint()
                if cur is None or (pt[0] == cur[0] and pt[1] == cur[1]):
                    return
                self.ctrl.append((cur, pt, pt, pt))
                self.degree.append(1)
                self.contour.append(self._ci)

            def _curveToOne(self, p1, p2, p3):
                cur = self._getCurrentPoint()
                if cur == p1 == p2 == p3:
                    return
                self.ctrl.append((cur, p1, p2, p3))
                self.degree.append(3)
                self.contour.append(self._ci)

            def _close(self):
                cur = self._getCurrentPoint()
                if self._start is not None and cur is not None and tuple(cur) != tuple(self._start):
                    self._lineTo(self._start)
                self._open = False

            def _closePath(self):
                self._close()

            def _endPath(self):                  # open contours do not occur in text fonts: close them
                self._close()

            def arrays(self):
                if not self.degree:
                    return (np.zeros((0, 4, 2)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
                ctrl = np.asarray(self.ctrl, dtype=float).reshape(-1, 4, 2)
                deg = np.asarray(self.degree, dtype=np.int64)
                cont = np.asarray(self.contour, dtype=np.int64)
                # renumber contours 0..n-1 (empty contours dropped)
                _, cont = np.unique(cont, return_inverse=True)
                return ctrl, deg, cont

        _PEN_CLASS.append(_SegmentPen)
    return _PEN_CLASS[0](glyph_set)


def _have_brotli():
    try:
        import brotli  # noqa: F401
        return True
    except ImportError:
        return False


def _check_font_path(path):
    """A readable regular file within the font size limit (a directory, device or FIFO is
    refused with the right reason), else :class:`FontError`."""
    from ...files import DEFAULT_LIMITS_MB, check_input_file
    from ...errors import InputError
    try:
        check_input_file(path, "font file", DEFAULT_LIMITS_MB["font"])
    except InputError as e:
        raise FontError(str(e)[:1].upper() + str(e)[1:]) from None


def _detect_format(path: str) -> str:
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
    except OSError as exc:
        raise FontError(f"Cannot read font file {path!r}: {exc.strerror or exc}.") from None
    if len(head) < 4:
        raise FontError(f"Font file {path!r} is empty or truncated.")
    tag = head[:4]
    if tag in (b"\x00\x01\x00\x00", b"true", b"OTTO", b"wOFF", b"wOF2", b"ttcf"):
        return "sfnt"
    if head[:1] == b"\x80" or head.startswith(b"%!PS-AdobeFont") or head.startswith(b"%!FontType1"):
        return "type1"
    ext = os.path.splitext(path)[1].lower()
    if ext in _TYPE1_EXT and b"%!" in head:
        return "type1"
    raise FontError(f"Font file {path!r} is not a TrueType, OpenType, WOFF/WOFF2 or Type 1 font.")


class Font:
    """One outline font. Use :func:`load_font` (cached) rather than the constructor."""

    def __init__(self, path: str | None = None):
        path = os.fspath(path) if path is not None else DEFAULT_FONT
        _check_font_path(path)
        self.path = path
        kind = _detect_format(path)
        self._outlines: dict[str, GlyphOutline] = {}
        self._kern_cache: dict[tuple[str, str], float] = {}
        self._warned: set[str] = set()
        self._kern_pairs: dict[tuple[str, str], float] = {}
        self._gpos_subtables = []
        try:
            if kind == "sfnt" and self._init_frozen(path):
                pass
            elif kind == "sfnt":
                self._init_sfnt(path)
            else:
                self._init_type1(path)
        except FontError:
            raise
        except Exception as exc:        # fontTools raises many kinds of errors on bad files
            why = str(exc).strip().rstrip(".") or type(exc).__name__
            raise FontError(f"Cannot read font {os.path.basename(path)!r}: the file is damaged or "
                            f"truncated ({why}).") from None
        if self.units_per_em <= 0:
            raise FontError(f"Font {os.path.basename(path)!r} has a non-positive em size.")

    # -- loading -------------------------------------------------------------------------------
    def _init_sfnt(self, path):
        from fontTools.ttLib import TTFont
        try:
            import io
            with open(path, "rb") as fh:
                data = io.BytesIO(fh.read())
            tt = TTFont(data, fontNumber=0)
            _ = tt["head"], tt["hmtx"], tt["cmap"]
        except Exception as exc:
            if "brotli" in str(exc).lower() and not _have_brotli():
                raise FontError("Reading WOFF2 fonts needs the 'brotli' Python package.") from None
            raise
        if "glyf" in tt:
            self.format = "truetype"
        elif "CFF " in tt or "CFF2" in tt:
            self.format = "cff"
        else:
            raise FontError(f"Font {os.path.basename(path)!r} has no outlines (no glyf or CFF table).")
        if getattr(tt, "flavor", None):
            self.format_detail = tt.flavor
        else:
            self.format_detail = None
        self._tt = tt
        self.units_per_em = float(tt["head"].unitsPerEm)
        self._glyph_set = tt.getGlyphSet()
        self._glyph_names = set(tt.getGlyphOrder())
        self._cmap = tt.getBestCmap() or {}
        self._hmtx = tt["hmtx"].metrics
        hhea = tt["hhea"] if "hhea" in tt else None
        os2 = tt["OS/2"] if "OS/2" in tt else None
        if hhea is not None and hhea.ascent > 0:
            self.ascender, self.descender = float(hhea.ascent), float(hhea.descent)
        elif os2 is not None:
            self.ascender, self.descender = float(os2.sTypoAscender), float(os2.sTypoDescender)
        else:
            self.ascender, self.descender = 0.8 * self.units_per_em, -0.2 * self.units_per_em
        self.name = self._sfnt_name(tt) or os.path.basename(path)
        if "kern" in tt:
            for sub in getattr(tt["kern"], "kernTables", []):
                table = getattr(sub, "kernTable", None)
                if getattr(sub, "format", 0) == 0 and table:
                    for k, v in table.items():
                        self._kern_pairs.setdefault(tuple(k), float(v))
        if "GPOS" in tt:
            self._gpos_subtables = self._collect_gpos_pairs(tt["GPOS"].table)

    def _init_frozen(self, path):
        """Read the font's tables from its frozen copy (``FONT.npz`` next to it, written by
        :func:`freeze_font`; the bundled font has one) when it was made from these very bytes:
        no fontTools import, no table parsing.  Returns False when there is none."""
        frozen = os.path.splitext(path)[0] + ".npz"
        if not os.path.isfile(frozen):
            return False
        with open(path, "rb") as fh:
            digest = hashlib.sha256(fh.read()).hexdigest()
        with np.load(frozen, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode("utf-8"))
            if meta.get("sha256") != digest or meta.get("version") != _FROZEN_VERSION:
                return False
            arrays = {k: z[k] for k in z.files if k != "meta"}
        names = meta["glyphs"]
        self.format, self.format_detail = meta["format"], meta["format_detail"]
        self.units_per_em = float(meta["units_per_em"])
        self.ascender, self.descender = float(meta["ascender"]), float(meta["descender"])
        self.name = meta["name"]
        self._glyph_names = set(names)
        self._cmap = dict(zip(arrays["cmap_code"].tolist(), [names[i] for i in arrays["cmap_glyph"].tolist()]))
        self._hmtx = {n: (float(a),) for n, a in zip(names, arrays["advance"].tolist())}
        self._kern_pairs = {(names[i], names[j]): v for i, j, v in zip(
            arrays["kern_left"].tolist(), arrays["kern_right"].tolist(), arrays["kern_value"].tolist())}
        self._frozen = (names, arrays)
        return True

    def __getattr__(self, attr):
        """A font read from its frozen tables parses the file with fontTools only when code
        asks for fontTools' own objects (``_tt``, ``_glyph_set``)."""
        if attr in ("_tt", "_glyph_set") and self.__dict__.get("_frozen") is not None:
            parsed = _parsed(self.path)
            self._tt, self._glyph_set = parsed._tt, parsed._glyph_set
            return self.__dict__[attr]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {attr!r}")

    def _frozen_outline(self, name):
        """The :class:`GlyphOutline` of ``name`` from the frozen tables (None: not frozen)."""
        if self.__dict__.get("_frozen") is None:
            return None
        names, a = self._frozen
        i = names.index(name)
        s0, s1 = a["seg_start"][i], a["seg_start"][i + 1]
        ctrl = a["ctrl"][s0:s1].astype(float)
        deg, cont = a["degree"][s0:s1].astype(np.int64), a["contour"][s0:s1].astype(np.int64)
        bbox = tuple(a["bbox"][i].tolist()) if s1 > s0 else None
        ctrl.setflags(write=False)
        return GlyphOutline(name, self.advance(name), ctrl, deg, cont, bbox)

    @staticmethod
    def _sfnt_name(tt):
        try:
            return tt["name"].getDebugName(4) or tt["name"].getDebugName(1)
        except Exception:
            return None

    @staticmethod
    def _collect_gpos_pairs(gpos):
        """Pair-adjustment subtables (lookup type 2, also inside extension lookups 9) used by the
        'kern' feature (all type-2 lookups when there is no 'kern' feature)."""
        if gpos is None or gpos.LookupList is None:
            return []
        indices = None
        if gpos.FeatureList is not None:
            kern = [fr.Feature.LookupListIndex for fr in gpos.FeatureList.FeatureRecord
                    if fr.FeatureTag == "kern"]
            if kern:
                indices = sorted({i for lst in kern for i in lst})
        lookups = gpos.LookupList.Lookup
        if indices is None:
            indices = range(len(lookups))
        out = []
        for i in indices:
            lk = lookups[i]
            subs = []
            for st in lk.SubTable:
                if lk.LookupType == 9:
                    if st.ExtensionLookupType != 2:
                        continue
                    st = st.ExtSubTable
                elif lk.LookupType != 2:
                    continue
                subs.append(st)
            if subs:
                out.append(subs)
        return out

    def _init_type1(self, path):
        from fontTools import t1Lib
        t1 = t1Lib.T1Font(path)
        t1.parse()
        font = t1.font
        self.format = "type1"
        self.format_detail = os.path.splitext(path)[1].lower().lstrip(".")
        self._t1 = t1
        fm = font.get("FontMatrix", [0.001, 0, 0, 0.001, 0, 0])
        self.units_per_em = float(round(1.0 / fm[0])) if fm[0] else 1000.0
        self._glyph_set = t1.getGlyphSet()
        self._charstrings = font["CharStrings"]
        self._glyph_names = set(self._charstrings.keys())
        self._hmtx = None
        enc = font.get("Encoding")
        self._t1_encoding = enc if isinstance(enc, list) else None
        self._cmap = {}
        self.name = font.get("FontName") or os.path.basename(path)
        self.ascender = self.descender = None
        afm_path = os.path.splitext(path)[0] + ".afm"
        if os.path.isfile(afm_path):
            try:
                from fontTools import afmLib
                afm = afmLib.AFM(afm_path)
                self._kern_pairs = {tuple(k): float(v) for k, v in afm._kerning.items()}
                try:
                    a, d = float(afm.Ascender), float(afm.Descender)
                    if a > 0 > d:
                        self.ascender, self.descender = a, d
                except (AttributeError, KeyError):
                    pass
            except Exception:                # a broken AFM only loses kerning
                self._kern_pairs = {}
        if self.ascender is None:
            bb = font.get("FontBBox", [0, -0.2 * self.units_per_em, 0, 0.8 * self.units_per_em])
            asc = [self.outline(g).bbox[3] for g in ("d", "h", "l", "b") if self._has(g)
                   and self.outline(g).bbox]
            desc = [self.outline(g).bbox[1] for g in ("p", "q", "g", "y") if self._has(g)
                    and self.outline(g).bbox]
            self.ascender = float(max(asc)) if asc else float(bb[3])
            self.descender = float(min(desc)) if desc else float(bb[1])

    # -- glyphs --------------------------------------------------------------------------------
    def _has(self, name):
        return name in self._glyph_names

    @property
    def line_extent(self) -> float:
        """ascender − descender in font units: the height one line of text occupies."""
        return float(self.ascender - self.descender)

    @property
    def missing(self) -> list:
        """The characters asked for that the font has no glyph for (drawn as .notdef)."""
        return sorted(self._warned)

    def glyph_name(self, char: str) -> str:
        """Glyph name for one character; a missing one gives '.notdef' and a warning."""
        cp = ord(char)
        if self.format == "type1":
            name = self._t1_name(cp)
        else:
            name = self._cmap.get(cp)
        if name is None or not self._has(name):
            if char not in self._warned:
                self._warned.add(char)
                n = len(self._warned)
                group = f"font {self.name!r} has no glyph for these characters (drawn as .notdef)"
                if n <= _MAX_MISSING_WARNINGS:
                    warnings.warn(TextArtWarning(f"Font {self.name!r} has no glyph for {char!r} "
                                                 f"(U+{cp:04X}); drawing .notdef instead.",
                                                 group, f"{char!r} U+{cp:04X}"), stacklevel=2)
                elif n == _MAX_MISSING_WARNINGS + 1:     # CJK text in a Latin font: one line, not thousands
                    warnings.warn(TextArtWarning(f"Font {self.name!r} lacks more glyphs; they are drawn "
                                                 f"as .notdef without further warnings (Font.missing "
                                                 f"lists them).", group, "more"), stacklevel=2)
            return ".notdef"
        return name

    def _t1_name(self, cp):
        from fontTools import agl
        cands = []
        if cp in agl.UV2AGL:
            cands.append(agl.UV2AGL[cp])
        cands += [f"uni{cp:04X}", f"u{cp:04X}", f"u{cp:05X}"]
        if cp < 256 and self._t1_encoding is not None and self._t1_encoding[cp] not in (None, ".notdef"):
            cands.append(self._t1_encoding[cp])
        for c in cands:
            if self._has(c):
                return c
        return None

    def advance(self, name: str) -> float:
        """Advance width of a glyph in font units."""
        if self._hmtx is not None:
            m = self._hmtx.get(name)
            return float(m[0]) if m is not None else 0.5 * self.units_per_em
        if not self._has(name):
            return 0.5 * self.units_per_em
        cs = self._glyph_set[name]
        if not hasattr(cs, "width"):            # Type 1: the width is known once interpreted
            from fontTools.pens.basePen import NullPen
            cs.draw(NullPen())
        return float(cs.width)

    def kerning(self, left: str, right: str) -> float:
        """Pair kerning (font units, usually negative) from the kern table, GPOS pair
        adjustment (formats 1 and 2, XAdvance of the first glyph) or the Type 1 AFM."""
        key = (left, right)
        v = self._kern_cache.get(key)
        if v is not None:
            return v
        v = self._kern_pairs.get(key)
        if v is None:
            v = 0.0
            for subs in self._gpos_subtables:
                r = self._gpos_pair(subs, left, right)
                if r is not None:
                    v += r
        self._kern_cache[key] = v
        return v

    @staticmethod
    def _gpos_pair(subs, left, right):
        for st in subs:
            cov = st.Coverage.glyphs
            if left not in cov:
                continue
            if st.Format == 1:
                ps = st.PairSet[cov.index(left)]
                for rec in ps.PairValueRecord:
                    if rec.SecondGlyph == right:
                        val = getattr(rec, "Value1", None)
                        return float(getattr(val, "XAdvance", 0) or 0) if val is not None else 0.0
                continue                    # not in this subtable: try the next one
            if st.Format == 2:
                c1 = st.ClassDef1.classDefs.get(left, 0) if st.ClassDef1 else 0
                c2 = st.ClassDef2.classDefs.get(right, 0) if st.ClassDef2 else 0
                rec = st.Class1Record[c1].Class2Record[c2]
                val = getattr(rec, "Value1", None)
                return float(getattr(val, "XAdvance", 0) or 0) if val is not None else 0.0
        return None

    def outline(self, name: str) -> GlyphOutline:
        """Glyph outline (cached); an unknown name gives the .notdef outline."""
        g = self._outlines.get(name)
        if g is not None:
            return g
        if not self._has(name):
            if name != ".notdef":
                return self.outline(".notdef")
            g = GlyphOutline(name, 0.5 * self.units_per_em, np.zeros((0, 4, 2)),
                             np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), None)
            self._outlines[name] = g
            return g
        g = self._frozen_outline(name)
        if g is not None:
            self._outlines[name] = g
            return g
        pen = _segment_pen(self._glyph_set)
        try:
            self._glyph_set[name].draw(pen)
            if pen._open:
                pen._close()
        except Exception as exc:
            raise FontError(f"Cannot read the outline of glyph {name!r} in font {self.name!r}: {exc}.") from None
        ctrl, deg, cont = pen.arrays()
        bbox = None
        if deg.size:
            pts = ctrl.reshape(-1, 2)
            bbox = (float(pts[:, 0].min()), float(pts[:, 1].min()),
                    float(pts[:, 0].max()), float(pts[:, 1].max()))
        g = GlyphOutline(name, self.advance(name), ctrl, deg, cont, bbox)
        g.ctrl.setflags(write=False)
        self._outlines[name] = g
        return g

    def shape(self, text: str, letter_spacing: float = 0.0):
        """Glyph names and pen positions of a run of text (no line breaking).

        Returns (names list, x (n,) pen positions in font units, total advance). Kerning is
        applied between consecutive glyphs; ``letter_spacing`` (font units) is added after each
        glyph."""
        names = [self.glyph_name(c) for c in text]
        x = np.zeros(len(names))
        pos = 0.0
        for i, n in enumerate(names):
            x[i] = pos
            pos += self.advance(n) + letter_spacing
            if i + 1 < len(names):
                pos += self.kerning(n, names[i + 1])
        if names:
            pos -= letter_spacing
        return names, x, pos

    def __repr__(self):
        return f"Font({self.name!r}, {self.format}, upm={self.units_per_em:g})"


_FROZEN_VERSION = 1


def freeze_font(path, out=None):
    """Write the tables a text run reads from an sfnt font — names, metrics, cmap, advances,
    every non-zero pair kerning (kern table and GPOS, as :meth:`Font.kerning` sums them) and
    every glyph outline — to ``out`` (default ``FONT.npz`` next to it), with the SHA-256 of
    the font's bytes; :class:`Font` then reads the font from there (see ``Font._init_frozen``).
    Returns the path written."""
    out = out or os.path.splitext(path)[0] + ".npz"
    f = _parsed(path)
    names = sorted(f._glyph_names)
    idx = {n: i for i, n in enumerate(names)}
    codes = sorted(c for c, n in f._cmap.items() if n in idx)
    kl, kr, kv = [], [], []
    for a in names:
        for b in names:
            v = f.kerning(a, b)
            if v != 0.0:
                kl.append(idx[a]), kr.append(idx[b]), kv.append(v)
    outl = [f.outline(n) for n in names]
    start = np.cumsum([0] + [g.n_segments for g in outl])
    with open(path, "rb") as fh:
        digest = hashlib.sha256(fh.read()).hexdigest()
    meta = {"version": _FROZEN_VERSION, "sha256": digest, "glyphs": names, "format": f.format,
            "format_detail": f.format_detail, "units_per_em": f.units_per_em,
            "ascender": f.ascender, "descender": f.descender, "name": f.name}
    arrays = {
        "meta": np.frombuffer(json.dumps(meta).encode("utf-8"), np.uint8),
        "cmap_code": np.array(codes, np.int64), "cmap_glyph": np.array([idx[f._cmap[c]] for c in codes], np.int64),
        "advance": np.array([f.advance(n) for n in names]),
        "kern_left": np.array(kl, np.int64), "kern_right": np.array(kr, np.int64), "kern_value": np.array(kv),
        "seg_start": start.astype(np.int64),
        "ctrl": np.concatenate([g.ctrl for g in outl]).reshape(-1, 4, 2),
        "degree": np.concatenate([g.degree for g in outl]).astype(np.int8),
        "contour": np.concatenate([g.contour for g in outl]).astype(np.int32),
        "bbox": np.array([g.bbox if g.bbox else (0.0, 0.0, 0.0, 0.0) for g in outl]),
    }
    np.savez_compressed(out, **arrays)
    return out


def _parsed(path) -> Font:
    """A :class:`Font` read with fontTools, never from a frozen copy."""
    f = Font.__new__(Font)
    f._init_frozen = lambda p: False
    Font.__init__(f, path)
    return f


@lru_cache(maxsize=16)
def _load_cached(path: str, mtime: float) -> Font:
    return Font(path)


def load_font(path: str | os.PathLike | None = None) -> Font:
    """Load (and cache) a font; None gives the bundled default font."""
    if isinstance(path, Font):
        return path
    p = os.fspath(path) if path is not None else DEFAULT_FONT
    _check_font_path(p)
    return _load_cached(os.path.abspath(p), os.path.getmtime(p))


__all__ = ["Font", "GlyphOutline", "load_font", "default_font_path", "default_text",
           "DEFAULT_FONT", "freeze_font"]
