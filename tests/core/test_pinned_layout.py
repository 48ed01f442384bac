"""Stable animation (issue 11): the text layout of the first frame pinned over later frames, so the
glyphs stick to a surface that moves and deforms (core side: the text style's ``pinned_layout``)."""
import pickle
import warnings

import numpy as np
import pytest

from textart_addon.core import models
from textart_addon.core.errors import InputError
from textart_addon.core.geometry.surface import NurbsSurface
from textart_addon.core.options import TextOptions
from textart_addon.core.scene.camera import Camera
from textart_addon.core.scene.lights import Light, Scene
from textart_addon.core.styles.text.pinned import PinnedLayout
from textart_addon.core.styles.text.render import text_style

# frame 2: the sphere stretched 1.3x along x, 0.8x along z and moved (an affine deformation:
# S2(u, v) = M S1(u, v) exactly, so a glyph that sticks has its centre at M @ its old centre)
M = np.array([[1.3, 0.0, 0.0, 0.25], [0.0, 1.0, 0.0, -0.1], [0.0, 0.0, 0.8, 0.15],
              [0.0, 0.0, 0.0, 1.0]])


def _torus():
    return models.load("torus")[0].transformed(np.array(
        [[0.5, 0, 0, 2.2], [0, 0.5, 0, 0], [0, 0, 0.5, 0], [0, 0, 0, 1.0]]))


def _scene(surfaces, names, cam):
    return Scene(surfaces, cam, [Light.directional((1.0, -1.0, 2.0))], names=names)


def _frames():
    """Frame 1 (sphere, torus) and frame 2 (torus, deformed sphere: other order), one camera."""
    sph, tor = models.load("sphere")[0], _torus()
    cam = Camera.from_view([sph.transformed(M), sph, tor], (1.0, -2.0, 1.0), ortho=False)
    f1 = _scene([sph, tor], ["Ball", "Ring"], cam)
    f2 = _scene([tor, sph.transformed(M)], ["Ring", "Ball"], cam)
    return f1, f2


def _centres(drawing, scene):
    """World centre of every laid-out glyph (G, 3) and its surface name."""
    pin = drawing.meta["text_layout"]
    lay = pin.layout
    X = np.zeros((lay.n_glyphs, 3))
    for i, s in enumerate(scene.surfaces):
        sel = lay.surface == i
        X[sel] = s.evaluate(lay.center_uv[sel, 0], lay.center_uv[sel, 1])
    return X, [pin.names[i] for i in lay.surface]


OPTS = TextOptions(lines=10, points3d=True, merge=False)


def test_pinned_glyphs_stick_to_a_moving_deforming_surface():
    f1, f2 = _frames()
    d1, st1 = text_style(f1, OPTS)
    pin = d1.meta["text_layout"]
    assert st1["layout"] == "computed" and pin.n_glyphs == st1["glyphs_laid_out"] > 200
    d2, st2 = text_style(f2, OPTS.replace(pinned_layout=pin))
    assert st2["layout"] == "pinned"
    assert st2["glyphs_laid_out"] == st1["glyphs_laid_out"]
    assert st2["line_height"] == st1["line_height"]
    # the same glyphs at the same (u, v) on the same surfaces (by name, not by index)
    l1, l2 = pin.layout, d2.meta["text_layout"].layout_for(["Ring", "Ball"], f2.surfaces)
    n1 = [pin.names[i] for i in l1.surface]
    n2 = [["Ring", "Ball"][i] for i in l2.surface]
    assert n1 == n2 and l1.glyph.tolist() == l2.glyph.tolist() and l1.chars == l2.chars
    assert np.array_equal(l1.center_uv, l2.center_uv)
    # ... so every glyph centre on the ball moved with the ball: X2 = M X1 exactly
    X1, names = _centres(d1, f1)
    lay2 = l2
    ball = np.array([n == "Ball" for n in names])
    X2 = f2.surfaces[1].evaluate(lay2.center_uv[ball, 0], lay2.center_uv[ball, 1])
    assert np.abs(X2 - (X1[ball] @ M[:3, :3].T + M[:3, 3])).max() < 1e-9
    # the curves lie on frame 2's surfaces: the ball's nodes on the ellipsoid M(unit sphere)
    Minv = np.linalg.inv(M)
    worst, n_ball = 0.0, 0
    for s in d2.strokes:
        if s.source != "Ball":
            continue
        nodes = np.asarray(s.points3d)[::3] if s.kind == "cubic" else np.asarray(s.points3d)
        q = nodes @ Minv[:3, :3].T + Minv[:3, 3]
        worst = max(worst, float(np.abs(np.linalg.norm(q, axis=1) - 1.0).max()))
        n_ball += 1
    assert n_ball > 100 and worst < 1e-6, (n_ball, worst)


def test_per_frame_layout_moves_the_glyphs():
    """Without the pin the deformed ball is laid out anew: the glyphs slide (what the pin fixes)."""
    f1, f2 = _frames()
    d1, _ = text_style(f1, OPTS)
    d2, st2 = text_style(f2, OPTS.replace(line_height=d1.meta["text_layout"].line_height))
    X1, n1 = _centres(d1, f1)
    X2, n2 = _centres(d2, f2)
    b1 = np.array([n == "Ball" for n in n1])
    b2 = np.array([n == "Ball" for n in n2])
    moved = X1[b1] @ M[:3, :3].T + M[:3, 3]
    same = b1.sum() == b2.sum() and np.abs(X2[b2] - moved).max() < 1e-6
    assert not same


def test_pinned_layout_round_trips_bytes_and_pickle(tmp_path):
    f1, _ = _frames()
    d1, _ = text_style(f1, OPTS)
    pin = d1.meta["text_layout"]
    for other in (PinnedLayout.from_bytes(pin.to_bytes()), pickle.loads(pickle.dumps(pin))):
        assert other.names == pin.names and other.line_height == pin.line_height
        for k in ("surface", "glyph", "line", "affine", "center_uv", "line_surface"):
            assert np.array_equal(getattr(other.layout, k), getattr(pin.layout, k)), k
        assert other.layout.chars == pin.layout.chars
    p = tmp_path / "layout.npz"
    pin.save(str(p))
    assert PinnedLayout.load(str(p)).n_glyphs == pin.n_glyphs
    assert len(pin.to_bytes()) < 128 * pin.n_glyphs         # small enough to send per frame
    # bytes are accepted as the option's value (what a farm task receives)
    d2, st = text_style(f1, OPTS.replace(pinned_layout=pin.to_bytes()))
    assert st["layout"] == "pinned" and len(d2) == len(d1)
    with pytest.raises(InputError):
        PinnedLayout.from_bytes(b"not a layout")


def test_pinned_layout_follows_a_reparameterised_domain_and_warns_on_new_surfaces():
    """A surface whose knots were rescaled (same geometry, domain [0, 2] x [0, 3]) keeps its
    glyphs at the same world points; a surface the pin does not know gets no text (warned)."""
    sph = models.load("sphere")[0]
    cam = Camera.from_view([sph], (1.0, -2.0, 1.0), ortho=False)
    d1, st1 = text_style(_scene([sph], ["Ball"], cam), OPTS)
    re = NurbsSurface(sph.points, 2.0 * sph.knots_u, 3.0 * sph.knots_v, sph.degree_u,
                      sph.degree_v, sph.weights if sph.is_rational else None)
    f2 = _scene([re, _torus()], ["Ball", "Ring"], cam)
    with pytest.warns(UserWarning, match="not in the pinned text layout"):
        d2, st2 = text_style(f2, OPTS.replace(pinned_layout=d1.meta["text_layout"]))
    X1, _ = _centres(d1, _scene([sph], ["Ball"], cam))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lay2 = d1.meta["text_layout"].layout_for(["Ball", "Ring"], f2.surfaces)
    X2 = re.evaluate(lay2.center_uv[:, 0], lay2.center_uv[:, 1])
    assert st2["glyphs_laid_out"] == st1["glyphs_laid_out"]
    assert np.abs(X2 - X1).max() < 1e-9
    assert not any(s.source == "Ring" for s in d2.strokes)


def test_layout_digest_names_the_placement():
    f1, f2 = _frames()
    d1, st1 = text_style(f1, OPTS)
    d2, st2 = text_style(f2, OPTS.replace(pinned_layout=d1.meta["text_layout"]))
    d3, st3 = text_style(f2, OPTS.replace(line_height=st1["line_height"]))
    assert st1["layout_digest"] == st2["layout_digest"] != st3["layout_digest"]
