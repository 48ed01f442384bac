"""scripts/irit_scene.py: TextArt's teapot written in IRIT's .itd text format (for ``bench.py compare
--irit``), and the reading of aisoshad-style output.  The .itd is parsed here independently of
the writer: 32 Bézier surfaces whose control points (u varying fastest) are the model's, and a
view matrix that maps world points where TextArt's camera puts them on the page."""
import importlib.util
import os
import re

import numpy as np
import pytest

from textart_addon.core import models

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def irit_scene():
    spec = importlib.util.spec_from_file_location(
        "irit_scene", os.path.join(ROOT, "scripts", "irit_scene.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _numbers(s):
    return [float(x) for x in s.split()]


def _parse_surfaces(text):
    """(name, kind, nu, nv, ptype, points (nv*nu, d)) of every [SURFACE ...] block."""
    out = []
    for m in re.finditer(r"\[OBJECT (\w+)\s*\[SURFACE (\w+) (\d+) (\d+) (E3|P3)\s*((?:\[[^\[\]]*\]\s*)+)\]",
                         text):
        pts = np.array([_numbers(p) for p in re.findall(r"\[([^\[\]]*)\]", m.group(6))])
        out.append((m.group(1), m.group(2), int(m.group(3)), int(m.group(4)), m.group(5), pts))
    return out


def _parse_view_mat(text):
    m = re.search(r"\[OBJECT VIEW_MAT\s*\[MATRIX([^\]]*)\]", text)
    return np.array(_numbers(m.group(1))).reshape(4, 4)


@pytest.mark.parametrize("rational", [False, True])
def test_itd_has_the_32_teapot_patches_with_their_control_points(irit_scene, tmp_path, rational):
    path = tmp_path / "teapot.itd"
    scene, light = irit_scene.write_itd(str(path), "teapot", rational=rational)
    text = path.read_text()
    srfs = _parse_surfaces(text)
    assert len(srfs) == 32
    assert len({s[0] for s in srfs}) == 32
    ref = models.load("teapot")
    for (name, kind, nu, nv, ptype, pts), s in zip(srfs, ref):
        assert (kind, nu, nv, ptype) == ("BEZIER", 4, 4, "P3" if rational else "E3")
        assert pts.shape == (16, 4 if rational else 3)
        if rational:
            assert np.all(pts[:, 0] == 1.0)
            pts = pts[:, 1:] / pts[:, :1]
        # IRIT's mesh order: point (i, j) at i + j * nu, i the u index
        net = pts.reshape(nv, nu, 3).transpose(1, 0, 2)
        np.testing.assert_array_equal(net, s.points)
    assert np.isclose(np.linalg.norm(light), 1.0)


def test_view_matrix_maps_like_the_camera(irit_scene, tmp_path):
    path = tmp_path / "teapot.itd"
    scene, _ = irit_scene.write_itd(str(path), "teapot")
    M = _parse_view_mat(path.read_text())
    cam = scene.camera
    w, h = cam.page_size
    s = max(w, h) / 2
    rng = np.random.default_rng(3)
    P = np.concatenate([np.asarray(x.points).reshape(-1, 3) for x in scene.surfaces])
    P = np.concatenate([P, rng.uniform(P.min(0), P.max(0), (50, 3))])
    q = np.c_[P, np.ones(len(P))] @ M                        # row vectors, IRIT's convention
    view = q[:, :3] / q[:, 3:]
    page = cam.project(P)
    np.testing.assert_allclose(view[:, 0], (page[:, 0] - w / 2) / s, atol=1e-9)
    np.testing.assert_allclose(view[:, 1], (page[:, 1] - h / 2) / s, atol=1e-9)
    # z toward the viewer: nearer points have larger z (IRIT's z-buffer keeps the largest)
    depth = np.c_[P, np.ones(len(P))] @ cam.depth_row
    order = np.argsort(depth)
    dz, dd = np.diff(view[order, 2]), np.diff(depth[order])
    assert np.all(dz[dd > 1e-12] < 0) and np.all(np.abs(dz[dd <= 1e-12]) < 1e-9)
    # the picture fits IRIT's [-1, 1]^2 z-buffer square
    assert np.abs(view[:, :2]).max() < 1.0


def _curve_obj(pts, iso=None, width=False):
    head = "[OBJECT " + ("[width 0.001] " if width else "") + "[color 15]"
    if iso is not None:
        head += f" [IsoParam {iso}]"
    body = "\n".join("\t[" + " ".join(repr(float(v)) for v in p) + "]" for p in pts)
    kv = " ".join(["0"] * 4 + ["0.5"] * 4)
    return f"{head} NONE\n    [CURVE BSPLINE 4 4 E3\n\t[KV {kv}]\n{body}\n    ]\n]\n"


def test_summarize_output_counts_distinct_pieces_and_curves(irit_scene):
    line = lambda x0, y0, x1, y1: [[x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, 0.0]
                                   for t in (0, 1 / 3, 2 / 3, 1)]
    a1, a2 = line(0, 0, 0, 1), line(0, 2, 0, 3)          # surface A: curve u=0.5 in two pieces
    a3 = line(1, 0, 1, 1)                                  # surface A: curve u=0.25
    b1 = line(3, 0, 3, 4)                                  # surface B: curve u=0.5 (another one)
    doc = "".join([
        _curve_obj(a1, 0.5), _curve_obj(a1, 0.5, width=True),
        _curve_obj(a2, 0.5), _curve_obj(a1, 0.5, width=True),
        _curve_obj(a3, 0.25), _curve_obj(a1, 0.5, width=True),
        _curve_obj(b1, 0.5), _curve_obj(b1, 0.5, width=True),
    ])
    s = irit_scene.summarize_output(doc)
    assert s["objects"] == 8
    assert s["pieces"] == 4
    assert s["drawn_curves"] == 3
    assert s["length"] == pytest.approx(1 + 1 + 1 + 4)
    assert s["diagonal"] == pytest.approx(np.hypot(3, 4))
    assert s["length_per_diagonal"] == pytest.approx(7 / 5)


def test_summarize_svg_lengths(irit_scene):
    svg = ('<svg><path d="M0 0L3 0 3 4" fill="none"/>'
           '<path d="M10 0L10 1M10 2L10 3" fill="none"/></svg>')
    s = irit_scene.summarize_svg(svg)
    assert s["strokes"] == 3
    assert s["length"] == pytest.approx(7 + 1 + 1)
    assert s["diagonal"] == pytest.approx(np.hypot(10, 4))
    with pytest.raises(ValueError):
        irit_scene.summarize_svg('<svg><path d="M0 0C1 1 2 2 3 3"/></svg>')
