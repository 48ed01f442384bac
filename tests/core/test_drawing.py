import numpy as np
import pytest

from textart_addon.core.drawing import Drawing, Stroke, RecordingPen
from textart_addon.core.errors import InputError, OutputError


def test_pen_lines_become_closed_polyline_and_curves_cubic_chain():
    d = Drawing((100, 100))
    pen = d.pen(layer="glyphs", width=0.3, source="A")
    pen.moveTo((0, 0)); pen.lineTo((10, 0)); pen.lineTo((10, 10)); pen.closePath()
    pen.moveTo((0, 0)); pen.qCurveTo((5, 10), (10, 0)); pen.lineTo((20, 0)); pen.endPath()
    s0, s1 = d.strokes
    assert s0.kind == "polyline" and s0.closed and s0.page.shape == (3, 2)
    assert s1.kind == "cubic" and not s1.closed and s1.page.shape == (7, 2)
    # quadratic (0,0),(5,10),(10,0) as an exact cubic: controls at 2/3 toward the off-curve point
    np.testing.assert_allclose(s1.page[:4], [[0, 0], [10 / 3, 20 / 3], [20 / 3, 20 / 3], [10, 0]])
    np.testing.assert_allclose(s1.page[4:], [[40 / 3, 0], [50 / 3, 0], [20, 0]])
    assert d.layers() == ["glyphs"] and s1.source == "A"


def test_pen_transform_and_recording_pen_replay():
    rec = RecordingPen()
    rec.moveTo((0, 0)); rec.curveTo((1, 1), (2, 1), (3, 0)); rec.closePath()
    d = Drawing((50, 50))
    pen = d.pen(transform=[[2, 0, 5], [0, 2, 7]])
    rec.replay(pen)
    s = d.strokes[0]
    assert s.kind == "cubic" and s.closed
    np.testing.assert_allclose(s.page[0], [5, 7])
    np.testing.assert_allclose(s.page[3], [11, 7])
    assert len(s.page) == 7                     # closing line added as a cubic


def test_layers_in_first_use_order_and_widths():
    d = Drawing("A4")
    d.add_polyline([[0, 0], [1, 1]], layer="b")
    d.add_polyline([[0, 0], [1, 1], [2, 0]], layer="a", widths=[0.1, 0.5, 0.2])
    d.add_cubic([[0, 0], [1, 1], [2, 1], [3, 0]], layer="b", widths=[0.2, 0.4])
    assert d.layers() == ["b", "a"] and len(d) == 3
    assert d.strokes[1].variable_width and not d.strokes[0].variable_width
    P, W = d.strokes[2].flatten(segments_per_cubic=4)
    assert len(P) == 5 and W[0] == 0.2 and W[-1] == 0.4 and np.isclose(W[2], 0.3)
    with pytest.raises(InputError):
        d.add_polyline([[0, 0], [1, 1]], widths=[1, 2, 3])
    with pytest.raises(InputError):
        d.add_cubic([[0, 0], [1, 1], [2, 1]])
    b = d.bbox()
    np.testing.assert_allclose(b, [[-0.25, -0.25], [3.2, 1.25]])


def test_validate():
    with pytest.raises(OutputError):
        Drawing((100, 100)).validate()
    d = Drawing((100, 100))
    d.add_polyline([[0, 0], [np.nan, 1]])
    with pytest.raises(OutputError):
        d.validate()
    with pytest.raises(OutputError):
        Drawing((0, 100))


def _legacy_and_bulk():
    rng = np.random.default_rng(3)
    chains = [rng.uniform(0, 100, (3 * k + 1, 2)) for k in (1, 2, 5)]
    a, b = Drawing((100, 100)), Drawing((100, 100))
    for i, c in enumerate(chains):
        a.add_cubic(c, width=0.1 * (i + 1), color=(0.2 * i, 0, 0), closed=i == 1, layer="L",
                    source=f"s{i}", style="text")
    a.add_polyline([[1, 2], [3, 4], [5, 1]], widths=[0.1, 0.5, 0.2], layer="M", fill=(0, 0, 1))
    r = b.add_many(chains, kind="cubic", width=[0.1, 0.2, 0.3], color=[(0, 0, 0), (0.2, 0, 0), (0.4, 0, 0)],
                   closed=[False, True, False], layer="L", source=["s0", "s1", "s2"], style="text")
    b.add_many(np.array([[1, 2], [3, 4], [5, 1.0]]), [3], widths=np.array([0.1, 0.5, 0.2]),
               layer="M", fill=(0, 0, 1))
    return a, b, r


def test_add_many_matches_single_strokes_and_lazy_view():
    from textart_addon.core.writers import svg_string, ps_string
    a, b, r = _legacy_and_bulk()
    assert list(r) == [0, 1, 2] and len(b) == 4 and b.layers() == ["L", "M"]
    assert b.stats() == a.stats()
    np.testing.assert_allclose(b.bbox(), a.bbox())
    assert svg_string(b) == svg_string(a) and ps_string(b, eps=True) == ps_string(a, eps=True)
    s = b.strokes                                   # materialised once, then authoritative
    assert s is b.strokes and [x.source for x in s] == ["s0", "s1", "s2", ""]
    assert s[1].closed and s[1].kind == "cubic" and s[3].variable_width and s[3].fill == (0, 0, 1)
    np.testing.assert_array_equal(s[2].page, a.strokes[2].page)
    s[0].color = (0.0, 1.0, 0.0)
    assert 'stroke="#00ff00"' in svg_string(b)


def test_add_many_validation():
    d = Drawing((100, 100))
    with pytest.raises(InputError):
        d.add_many([np.zeros((3, 2))], kind="cubic")
    with pytest.raises(InputError):
        d.add_many(np.zeros((4, 2)), [2, 1])
    with pytest.raises(InputError):
        d.add_many([np.zeros((2, 2))], widths=[np.ones(3)])
    with pytest.raises(InputError):
        d.add_many([np.zeros((2, 2))] * 2, color=[(0, 0, np.nan), (0, 0, 0)])
    assert len(d) == 0
    d.add_many([[[0, 0], [np.nan, 1]]])
    with pytest.raises(OutputError, match="stroke 0"):
        d.validate()


def test_bulk_number_formatting_equals_fmt():
    from textart_addon.core.writers import fmt, fmt_many
    rng = np.random.default_rng(0)
    v = np.concatenate([rng.uniform(-500, 500, 20000), np.round(rng.uniform(-5, 5, 2000), 4) + 5e-5,
                        [0.0, -0.0, -4e-5, 5e-5, -5e-5, 1.03125, -1.03125, 9999.99995, 123456789.5, 1e13]])
    for nd in (1, 3, 4):
        assert fmt_many(v, nd) == [fmt(x, nd) for x in v]
