import shutil
import subprocess
import sys
import os

import numpy as np
import pytest

from textart_addon.core import pipeline
from textart_addon.core.styles.outline import (outline_drawing, silhouette_curves, boundary_curves,
                                        merge_outline)
from textart_addon.core.drawing import Drawing
from textart_addon.core.scene.visibility import zbuffer

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _g(surface, cam, uv):
    X = surface.evaluate(uv[:, 0], uv[:, 1])
    return np.sum(surface.normal(uv[:, 0], uv[:, 1]) * cam.view_dirs(X), axis=1)


def test_sphere_ortho_silhouette_is_the_projected_circle():
    sc = pipeline.build_scene(model="sphere", view=(0, 0, 1), ortho=True, page=(150, 150))
    cam = sc.camera
    c = cam.project(np.zeros(3))
    r = np.linalg.norm(cam.project(np.array([1.0, 0, 0])) - c)
    assert r > 50                                            # a real test: a big circle
    d, st = outline_drawing(sc, zbuffer(sc.surfaces, cam, 600))
    assert st["silhouettes"] >= 1 and st["boundaries"] == 0  # poles and the seam are not drawn
    P = np.concatenate([s.page for s in d.strokes])
    dist = np.linalg.norm(P - c, axis=1)
    assert np.abs(dist - r).max() < 0.05
    # the whole circle is visible and drawn: angular coverage > 99 %
    ang = np.sort(np.arctan2(P[:, 1] - c[1], P[:, 0] - c[0]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    assert gaps.max() < 0.01 * 2 * np.pi
    assert set(d.layers()) == {"outline"}


@pytest.mark.parametrize("model", ["sphere", "teapot"])
def test_perspective_silhouette_points_satisfy_n_dot_v_zero(model):
    sc = pipeline.build_scene(model=model)
    assert not sc.camera.is_ortho
    n_pts = 0
    for s in sc.surfaces:
        for uv in silhouette_curves(s, sc.camera):
            g = _g(s, sc.camera, uv)
            assert np.abs(g).max() < 1e-6
            n_pts += len(uv)
    assert n_pts > 100


def test_silhouette_of_a_sphere_in_perspective_is_a_closed_small_circle():
    # from eye E at distance D the contour is the circle of points X with X·E = 1 (unit sphere)
    sc = pipeline.build_scene(model="sphere", view=(0.3, -1, 0.5))
    cam = sc.camera
    curves = silhouette_curves(sc.surfaces[0], cam)
    X = np.concatenate([sc.surfaces[0].evaluate(c[:, 0], c[:, 1]) for c in curves])
    np.testing.assert_allclose(X @ cam.eye, 1.0, atol=1e-6)


def test_teapot_boundaries_exclude_the_collapsed_lid_top():
    sc = pipeline.build_scene(model="teapot")
    seen = 0
    for s, name in zip(sc.surfaces, sc.names):
        got = dict(boundary_curves(s, sc.camera))
        for k, uv in got.items():
            X = s.evaluate(uv[:, 0], uv[:, 1])
            assert np.linalg.norm(np.diff(X, axis=0), axis=1).sum() > 1e-6 * s.size
        if name.startswith("teapot.lid."):
            (u0, u1), (v0, v1) = s.domain
            top = s.evaluate(np.linspace(u0, u1, 9), np.full(9, v1))
            if np.ptp(top, axis=0).max() < 1e-9:           # the knob's top point
                seen += 1
                assert sorted(got) == ["u0", "u1", "v0"]
            else:
                assert sorted(got) == ["u0", "u1", "v0", "v1"]
    assert seen == 4


def test_surface_of_revolution_seam_is_not_a_boundary():
    sc = pipeline.build_scene(model="torus")
    assert boundary_curves(sc.surfaces[0], sc.camera) == []
    sc = pipeline.build_scene(model="sphere")
    assert boundary_curves(sc.surfaces[0], sc.camera) == []


def test_hidden_silhouettes_are_removed():
    # sphere seen from +z: its silhouette is the equator z = 0; the back half of a
    # sphere behind another one (two spheres along the view axis) is hidden
    from textart_addon.core.models import load
    from textart_addon.core.scene.lights import Scene
    from textart_addon.core.scene.camera import Camera
    a = load("sphere")[0]
    b = a.transformed(np.diag([0.5, 0.5, 0.5, 1.0]) @ np.array(
        [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -3.0], [0, 0, 0, 1]]))   # small sphere behind
    cam = Camera.look_at((0, 0, 10), (0, 0, 0), up=(0, 1, 0), ortho_scale=3.0, page=(100, 100))
    sc = Scene([a, b], cam)
    d, st = outline_drawing(sc, zbuffer(sc.surfaces, cam, 500))
    # the small sphere's silhouette (radius 0.5 world) lies wholly inside the big one: hidden
    c = cam.project(np.zeros(3))
    P = np.concatenate([s.page for s in d.strokes])
    r_big = np.linalg.norm(cam.project(np.array([1.0, 0, 0])) - c)
    assert np.abs(np.linalg.norm(P - c, axis=1) - r_big).max() < 0.05


def test_merge_keeps_layers_and_width():
    sc = pipeline.build_scene(model="sphere", page=(100, 100))
    d0 = Drawing(sc.page_size)
    d0.add_polyline([[1, 1], [2, 2]], layer="hatch")
    od, _ = outline_drawing(sc, width=0.5)
    merge_outline(d0, od)
    assert d0.layers() == ["hatch", "outline"]
    assert all(s.width == 0.5 for s in d0.strokes if s.layer == "outline")


def test_cli_outline_adds_an_svg_layer_and_renders(tmp_path):
    svg = tmp_path / "t.svg"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "textart_batch.py"), "--model",
                        "sphere", "--style", "boundary", "--outline", "--outline-width", "0.6",
                        "--svg", str(svg)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = svg.read_text()
    assert 'inkscape:label="outline"' in text
    assert 'inkscape:groupmode="layer"' in text
    if shutil.which("rsvg-convert"):
        png = tmp_path / "t.png"
        r = subprocess.run(["rsvg-convert", str(svg), "-o", str(png)], capture_output=True)
        assert r.returncode == 0 and png.stat().st_size > 1000


def test_cli_outline_width_must_be_positive(tmp_path):
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "textart_batch.py"), "--model",
                        "sphere", "--style", "boundary", "--outline", "--outline-width", "0",
                        "--svg", str(tmp_path / "x.svg")], capture_output=True, text=True)
    assert r.returncode == 2 and "outline-width" in r.stderr
    assert not (tmp_path / "x.svg").exists()


def test_sphere_silhouette_is_one_wholly_visible_stroke_across_the_seam():
    sc = pipeline.build_scene(model="sphere")           # perspective, default view
    d, st = outline_drawing(sc)
    assert st["samples"] > 1000 and st["visible_samples"] == st["samples"]
    assert len(d) == 1
    P = d.strokes[0].page
    assert np.linalg.norm(P[0] - P[-1]) < 0.02           # closed loop


def test_teapot_shared_patch_boundaries_are_drawn_once_and_smooth_seams_not_at_all():
    sc = pipeline.build_scene(model="teapot")
    d, st = outline_drawing(sc, silhouettes=False, crease_deg=0.0)   # 0: every shared edge is drawn
    assert st["shared_boundaries"] >= 40 and st["boundaries"] + st["shared_boundaries"] == 120
    assert st["smooth_seams"] == 0 and st["silhouettes"] == 0 and len(d) > 0
    d2, st2 = outline_drawing(sc, silhouettes=False)                    # default: 30 degrees
    # the teapot's patches meet smoothly (G1) except along the rim/lid, spout and handle joins
    assert st2["smooth_seams"] >= 30
    assert st2["boundaries"] == st["boundaries"] - st2["smooth_seams"]
    assert 0 < len(d2) < len(d)


@pytest.mark.parametrize("view", [(0.3, -1.0, 0.4), (2.0, 1.0, -1.5), (-1.0, 2.0, 3.0)])
def test_outline_and_boundary_strokes_carry_their_surface_points(view):
    """Issue 11: outline (silhouette, boundary) and boundary-style strokes carry the exact surface
    points of their curves, so Blender places them on the surface without back-projection from
    depth: on the unit sphere | |p| - 1 | <= 1e-3 at every point, from several views; the
    points project onto the stroke's page points."""
    from textart_addon.core.styles.boundary import render_boundary
    sc = pipeline.build_scene(model="sphere", view=view)
    dm = zbuffer(sc.surfaces, sc.camera, 600)
    d, st = outline_drawing(sc, dm)
    b, _ = render_boundary(sc, depth_map=dm)
    assert st["silhouettes"] >= 1 and len(d) >= 1 and len(b) >= 1
    for drawing in (d, b):
        for s in drawing.strokes:
            assert s.points3d is not None and len(s.points3d) == len(s.page)
            P = np.asarray(s.points3d)
            assert np.abs(np.linalg.norm(P, axis=1) - 1.0).max() <= 1e-3
            assert np.abs(sc.camera.project(P) - s.page).max() < 1e-9
