"""Layout: arc length (Eq. 4.1 strips), Eq. 4.2 line breaking, arc-length glyph placement."""
import os

import numpy as np
import pytest

from textart_addon.core import models, LayoutError
from textart_addon.core.styles.text.font import load_font, default_text, Font
from textart_addon.core.styles.text.layout import ArcLengthTable, strip_cuts, break_lines, plan_layout, words_of


def _polyline_length(surface, axis, fixed, t0, t1, n=4001):
    t = np.linspace(t0, t1, n)
    f = np.full_like(t, fixed)
    P = surface.evaluate(t, f) if axis == 0 else surface.evaluate(f, t)
    return np.linalg.norm(np.diff(P, axis=0), axis=1).sum()


def test_arc_length_sphere_meridian_and_inverse():
    s = models.load("sphere")[0]
    tab = ArcLengthTable(s, 1, [0.3])
    assert tab.length[0] == pytest.approx(np.pi, rel=1e-9)
    target = np.linspace(0, np.pi, 13)
    t = tab.t_of_s(target)
    for ti, si in zip(t[1:-1], target[1:-1]):
        assert _polyline_length(s, 1, 0.3, 0.0, ti) == pytest.approx(si, rel=2e-6)
    np.testing.assert_allclose(tab.s_of_t(t), target, atol=1e-5)
    assert np.all(np.diff(t) > 0)


def test_equal_strip_heights_on_teapot_body():
    body = [s for s in models.load("teapot") if "body" in (s.name or "")]
    assert body
    for s in body[:2]:
        cuts = strip_cuts(s, 12, axis_across=1)
        h = np.array([_polyline_length(s, 1, 0.5, a, b) for a, b in zip(cuts[:-1], cuts[1:])])
        assert np.ptp(h) / h.mean() < 0.02
        # the parameterisation is uneven: equal parameter steps would not be equal heights
        uni = np.linspace(0, 1, 13)
        hu = np.array([_polyline_length(s, 1, 0.5, a, b) for a, b in zip(uni[:-1], uni[1:])])
        assert np.ptp(hu) / hu.mean() > np.ptp(h) / h.mean()


@pytest.mark.parametrize("repeat", [False, True])
def test_line_breaking_follows_eq_4_2_within_one_word(repeat):
    rng = np.random.default_rng(3)
    ww = rng.uniform(200, 3000, size=400)
    space = 500.0
    caps = rng.uniform(5000, 40000, size=37)
    brk = break_lines(ww, space, caps, repeat=repeat)
    assert len(brk) == caps.size
    stream = np.tile(ww, 50)
    lens = np.array([stream[a:a + n].sum() + space * max(n - 1, 0) for a, n in brk])
    T = lens.sum() if repeat else ww.sum() + space * (ww.size - caps.size)
    cum_text = np.cumsum(lens)
    cum_target = (caps.sum() if repeat else T) * np.cumsum(caps) / caps.sum()
    # every break is within one word (+ its space) of the Eq. 4.2 target
    assert np.all(np.abs(cum_text - cum_target)[:-1] <= ww.max() + space)
    # consecutive words, nothing lost or repeated
    starts = [a for a, n in brk]
    assert starts[0] == 0 and all(brk[i][0] + brk[i][1] == brk[i + 1][0] for i in range(len(brk) - 1))
    if not repeat:
        assert brk[-1][0] + brk[-1][1] == ww.size


def test_glyph_world_width_matches_advance_on_uneven_parameterisation():
    """Rational sphere: uneven speed along u; each glyph's world width on its line's mid-curve
    equals advance × line scale."""
    s = models.load("sphere")[0]
    f = load_font(None)
    lay = plan_layout([s], f, default_text(), lines=12, direction="u")
    adv = np.array([f.outline(lay.glyph_names[g]).advance for g in lay.glyph])
    A = lay.affine
    u0 = A[:, 0, 2]
    u1 = u0 + A[:, 0, 0] * adv
    mid = lay.line_mid[lay.line]
    rng = np.random.default_rng(0)
    for i in rng.choice(lay.n_glyphs, 25, replace=False):
        w = _polyline_length(s, 0, mid[i], u0[i], u1[i], n=801)
        assert w == pytest.approx(adv[i] * lay.line_scale[lay.line[i]], rel=1e-3)
    # the parameter widths of equal glyphs differ although the world widths are equal
    e = [i for i in range(lay.n_glyphs) if lay.chars[i] == "e"]
    du = np.abs(A[e, 0, 0])
    assert du.max() / du.min() > 1.2


@pytest.mark.parametrize("path", [None, "/usr/share/fonts/type1/urw-base35/NimbusRoman-Regular.t1",
                                  "/usr/share/fonts/opentype/urw-base35/NimbusSans-Regular.otf"])
def test_type1_truetype_cff_lay_out(path):
    if path and not os.path.isfile(path):
        pytest.skip("font not installed")
    f = Font(path) if path else load_font(None)
    s = models.load("sphere")[0]
    lay = plan_layout([s], f, "Coral is far more red than her lips' red", lines=8)
    assert lay.n_glyphs > 100
    # glyph boxes lie in their strip: the across-range of each line is inside the domain
    assert np.all(lay.line_across >= 0) and np.all(lay.line_across <= 1)
    assert set("Coral") <= set(lay.chars)


def test_one_line_height_on_every_patch():
    tea = models.load("teapot")
    f = load_font(None)
    lay = plan_layout(tea, f, default_text(), lines=20)
    # the tallest patch has exactly 20 lines, every other patch floor(H/h)
    per = np.bincount(lay.line_surface, minlength=len(tea))
    assert per.max() == 20
    heights = np.array([ArcLengthTable(s, 1, [0.5]).length[0] for s in tea])
    np.testing.assert_array_equal(per, np.floor(heights / lay.line_height * (1 + 1e-9)).astype(int))
    r = lay.line_scale[lay.line_scale > 0] / lay.font_scale
    assert r.max() <= 1.0 + 1e-12 and np.median(r) > 0.97


def test_layout_errors():
    s = models.load("sphere")[0]
    f = load_font(None)
    with pytest.raises(LayoutError):
        plan_layout([s], f, "   ", lines=5)
    with pytest.raises(LayoutError):
        plan_layout([s], f, "text", line_height=100.0)
    assert words_of("a  b\nc") == ["a", "b", "c"]


def test_word_gaps_alignment_and_max_word_gap():
    """A plane strip about 1.8 long words wide: 'justify' with a generous max_word_gap sets the
    line flush at both margins; with max_word_gap=1 the gap stays one space and the line is
    centred; 'left' starts at the margin; 'center' has equal margins."""
    from textart_addon.core.geometry.surface import NurbsSurface
    P = np.array([[[0, 0, 0], [0, 1, 0]], [[12, 0, 0], [12, 1, 0]]], dtype=float)
    s = NurbsSurface(P, [0, 0, 1, 1], [0, 0, 1, 1], 1, 1)
    font = load_font()
    text = "mmmmm i"

    def ends(**kw):
        lay = plan_layout([s], font, text, line_height=1.0, direction="u", margin=0.25, **kw)
        adv = np.array([font.outline(n).advance for n in lay.glyph_names])[lay.glyph]
        a = lay.affine
        u0 = a[:, 0, 2]
        u1 = a[:, 0, 0] * adv + a[:, 0, 2]
        x = 12.0 * np.array([u0.min(), u1.max()])
        gaps = np.sort(12.0 * (u0[1:] - u1[:-1]))[-1]                   # widest glyph gap
        return x, gaps, lay
    space = font.advance(font.glyph_name(" ")) * (1.0 / font.line_extent)
    x, gap, lay = ends(align="justify", max_word_gap=100.0)
    assert x[0] == pytest.approx(0.25, abs=1e-6) and x[1] == pytest.approx(12 - 0.25, abs=1e-6)
    assert gap > 3 * space
    x, gap, _ = ends(align="justify", max_word_gap=1.0)
    assert gap == pytest.approx(space, rel=1e-6)
    assert x[0] - 0.25 == pytest.approx(12 - 0.25 - x[1], abs=1e-6) and x[0] > 1.0
    x, gap, _ = ends(align="left")
    assert x[0] == pytest.approx(0.25, abs=1e-6) and gap == pytest.approx(space, rel=1e-6)
    x, _, _ = ends(align="center")
    assert x[0] - 0.25 == pytest.approx(12 - 0.25 - x[1], abs=1e-6)
    with pytest.raises(Exception):
        plan_layout([s], font, text, line_height=1.0, align="right")


def test_absurd_line_counts_fail_fast_with_a_clear_error():
    from textart_addon.core import models
    from textart_addon.core.errors import LayoutError
    from textart_addon.core.styles.text.font import load_font
    from textart_addon.core.styles.text.layout import plan_layout
    # refused from an estimate before any work (the layout itself would run for hours)
    with pytest.raises(LayoutError, match=r"100000 lines of text would place up to about .* glyphs"):
        plan_layout(models.load("sphere"), load_font(), "a few words", lines=100000)
