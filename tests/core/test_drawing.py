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
