"""Filled text as compound paths (core/compound.py): one fill per glyph whose counters are holes
(winding), no paper-coloured fills in SVG / PS, the Drawing itself unchanged."""
import re

import numpy as np

from textart_addon.core import models
from textart_addon.core.compound import compound_fills, glyph_runs
from textart_addon.core.scene.camera import Camera
from textart_addon.core.scene.lights import Light, Scene
from textart_addon.core.styles.text.render import render_text
from textart_addon.core.writers.ps import ps_string
from textart_addon.core.writers.svg import svg_string


def _filled(output_curves="polyline"):
    S = models.load("sphere")
    sc = Scene(S, Camera.from_view(S, (0, -1, 0.3), ortho=True), [Light.directional((-1, -0.6, 0.8))])
    d, _ = render_text(sc, lines=10, fill=True, output_curves=output_curves)
    return d


def _area(P):
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_keyhole_fill_has_the_area_of_ink_minus_counters():
    d = _filled("polyline")
    P = d.packed()
    runs = glyph_runs(P, (1.0, 1.0, 1.0))
    assert len(runs) > 40
    with_counter = [(a, b) for a, b in runs if b - a > 1]
    assert len(with_counter) > 10
    c, _ = compound_fills(d)
    fills = [s for s in c.strokes if s.fill is not None]
    assert len(fills) == len(runs)
    assert all(s.fill == (0.0, 0.0, 0.0) and s.width == 0 for s in fills)
    for (a, b), f in zip(runs, fills):
        want = sum(_area(P.page(j)) for j in range(a, b))      # counters wound the other way
        assert abs(_area(f.page) - want) <= 1e-9 + 1e-9 * abs(want)
        if any(tuple(P.fill[j]) == (1.0, 1.0, 1.0) for j in range(a, b)):      # has a counter
            assert abs(want) < sum(abs(_area(P.page(j))) for j in range(a, b)) - 1e-6
    # the outlines follow unfilled; the Drawing itself is unchanged (paper counters kept there)
    assert sum(1 for s in c.strokes if s.fill is None) == sum(1 for s in d.strokes if s.max_width > 0)
    assert any(s.fill == (1.0, 1.0, 1.0) for s in d.strokes)


def test_svg_and_ps_have_no_paper_coloured_fills():
    d = _filled("cubic")
    svg = svg_string(d)
    assert set(re.findall(r'fill="(#[0-9a-f]{6})"', svg)) == {"#000000"}
    assert len(re.findall(r'<path d="[^"]*" fill="#000000" stroke="none"', svg)) == len(glyph_runs(d.packed(), (1, 1, 1)))
    ps = ps_string(d)
    # every fill ('f') is preceded by its colour: never the paper's
    body = ps.split("%%EndSetup", 1)[1]
    colours_before_fill = re.findall(r"([\d.]+ [\d.]+ [\d.]+) rgb\n[^a-z]*(?:[ml c]\n[^a-z]*)*?h\nf\n", body)
    assert "1 1 1" not in colours_before_fill
    assert body.count("\nf\n") == len(glyph_runs(d.packed(), (1, 1, 1)))
