"""Fonts: TrueType (exact quadratic->cubic), CFF, WOFF2, Type 1; metrics, kerning, .notdef."""
import os
import warnings

import numpy as np
import pytest

from textart_addon.core import FontError
from textart_addon.core.styles.text.font import Font, load_font, default_font_path, default_text

URW = "/usr/share/fonts/type1/urw-base35"
T1 = os.path.join(URW, "NimbusRoman-Regular.t1")
OTF = "/usr/share/fonts/opentype/urw-base35/NimbusRoman-Regular.otf"
WOFF2 = os.path.join(os.path.dirname(__file__), "..", "..", ".venv", "lib", "python3.11",
                     "site-packages", "bpy", "5.0", "datafiles", "fonts", "Inter.woff2")


def _chained(g):
    """Consecutive segments of one contour join, and each contour is closed."""
    end = g.ctrl[np.arange(g.n_segments), g.degree]
    start = g.ctrl[:, 0]
    for c in range(g.n_contours):
        idx = np.flatnonzero(g.contour == c)
        assert np.all(np.diff(idx) == 1)
        nxt = np.roll(idx, -1)
        np.testing.assert_allclose(end[idx], start[nxt], atol=1e-9)


def test_default_font_and_text():
    f = load_font(None)
    assert f.format == "truetype" and f.units_per_em == 2048
    assert os.path.getsize(default_font_path()) < 200_000
    assert os.path.isfile(os.path.join(os.path.dirname(default_font_path()), "LICENSE-DejaVu.txt"))
    t = default_text()
    assert t.startswith("My mistress' eyes are nothing like the sun") and len(t.splitlines()) == 14


def test_truetype_quadratics_are_elevated_exactly():
    from fontTools.pens.recordingPen import DecomposingRecordingPen
    f = load_font(None)
    name = f.glyph_name("o")
    g = f.outline(name)
    assert set(g.degree.tolist()) == {3} or 3 in g.degree
    _chained(g)
    # each cubic must equal the original quadratic: its control points satisfy
    # C1 - C0 = 2/3 (Q - C0) and C2 - C3 = 2/3 (Q - C3) for one Q
    cub = g.cubics
    q_a = cub[:, 0] + 1.5 * (cub[:, 1] - cub[:, 0])
    q_b = cub[:, 3] + 1.5 * (cub[:, 2] - cub[:, 3])
    np.testing.assert_allclose(q_a, q_b, atol=1e-9)
    # and those Q are the off-curve points (or implied midpoints) of the glyf outline
    rec = DecomposingRecordingPen(f._glyph_set)
    f._glyph_set[name].draw(rec)
    offs = np.array([p for op, args in rec.value if op == "qCurveTo" for p in args[:-1]])
    d = np.linalg.norm(q_a[:, None, :] - offs[None, :, :], axis=-1).min(axis=1)
    assert np.all(d < 1e-9)


@pytest.mark.parametrize("path,fmt", [(T1, "type1"), (OTF, "cff"), (WOFF2, "truetype")])
def test_formats_load_with_metrics(path, fmt):
    if not os.path.isfile(path):
        pytest.skip(f"{path} not installed")
    f = Font(path)
    assert f.format == fmt
    assert f.ascender > 0 > f.descender
    g = f.outline(f.glyph_name("B"))
    assert g.n_contours == 3 and g.advance > 0.4 * f.units_per_em
    _chained(g)
    assert g.bbox[3] <= f.ascender + 1 and g.bbox[1] >= f.descender - 1


def test_type1_pfb_and_cff_agree():
    """The same URW design as Type 1 and as CFF: same advances and outlines (cubics)."""
    if not (os.path.isfile(T1) and os.path.isfile(OTF)):
        pytest.skip("urw-base35 not installed")
    a, b = Font(T1), Font(OTF)
    for ch in "aQ&":
        ga, gb = a.outline(a.glyph_name(ch)), b.outline(b.glyph_name(ch))
        assert ga.advance == gb.advance
        np.testing.assert_allclose(sorted(ga.ctrl.reshape(-1, 2).tolist()),
                                   sorted(gb.ctrl.reshape(-1, 2).tolist()), atol=1.0)


def test_kerning_from_gpos_kern_and_afm():
    f = load_font(None)                                   # GPOS pair adjustment
    assert f.kerning(f.glyph_name("A"), f.glyph_name("V")) < -50
    assert f.kerning(f.glyph_name("o"), f.glyph_name("o")) == 0
    if os.path.isfile(T1):
        t = Font(T1)                                      # AFM next to the .t1
        assert t.kerning("A", "V") == -128


def test_shape_applies_kerning_and_spacing():
    f = load_font(None)
    _, x, w = f.shape("AV")
    a, v = f.glyph_name("A"), f.glyph_name("V")
    assert x[1] == pytest.approx(f.advance(a) + f.kerning(a, v))
    assert w == pytest.approx(f.advance(a) + f.advance(v) + f.kerning(a, v))
    _, x2, w2 = f.shape("AV", letter_spacing=100)
    assert w2 == pytest.approx(w + 100)


def test_missing_glyph_gives_notdef_and_warning():
    f = Font(default_font_path())
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        assert f.glyph_name("\u4e2d") == ".notdef"
        assert f.glyph_name("\u4e2d") == ".notdef"
    assert len(w) == 1 and "U+4E2D" in str(w[0].message)
    assert f.outline(".notdef").n_segments > 0


def test_outline_cache_returns_same_object():
    f = load_font(None)
    assert f.outline("a") is f.outline("a")
    assert load_font(default_font_path()) is f


def test_unreadable_fonts_raise_font_error(tmp_path):
    bad = tmp_path / "bad.ttf"
    bad.write_bytes(b"\x00\x01\x00\x00" + b"garbage" * 10)
    with pytest.raises(FontError):
        Font(str(bad))
    txt = tmp_path / "x.ttf"
    txt.write_text("hello world, not a font")
    with pytest.raises(FontError, match="not a TrueType"):
        Font(str(txt))
    with pytest.raises(FontError, match="does not exist"):
        load_font(str(tmp_path / "missing.otf"))
    empty = tmp_path / "e.pfb"
    empty.write_bytes(b"")
    with pytest.raises(FontError):
        Font(str(empty))


def test_many_missing_glyphs_warn_a_few_times_not_thousands():
    from textart_addon.core.styles.text.font import Font
    f = Font()                      # a fresh instance (load_font's is shared and cached)
    cjk = "".join(chr(0x4E00 + i) for i in range(200))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        names = [f.glyph_name(c) for c in cjk]
    assert set(names) == {".notdef"}
    assert 2 <= len(w) <= 6 and "without further warnings" in str(w[-1].message)
    assert len(f.missing) >= 200
