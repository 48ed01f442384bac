"""DepthMap.visible_on_page (the hatching samples' depth test from their known page positions)
against visible_depth with the same push distances: the same answers and depths, perspective
and orthographic, page positions off the map and points behind the camera included."""
import numpy as np
import pytest

from textart_addon.core import models
from textart_addon.core.scene.camera import Camera
from textart_addon.core.scene.visibility import DepthMap, zbuffer


def _points(scene, n=400, seed=5):
    rng = np.random.default_rng(seed)
    pts, sizes = [], []
    for s in scene:
        (u0, u1), (v0, v1) = s.domain
        pts.append(s.evaluate(rng.uniform(u0, u1, n), rng.uniform(v0, v1, n)))
        sizes.append(np.full(n, s.size))
    return np.concatenate(pts), np.concatenate(sizes)


@pytest.mark.parametrize("ortho", [False, True])
def test_visible_on_page_matches_visible_depth(ortho):
    scene = models.load("table")
    cam = Camera.from_view(scene, (1, -2, 1), ortho=ortho, page=(297, 210))
    dm = zbuffer(scene, cam, resolution=600)
    P, sz = _points(scene)
    P = np.concatenate([P, P[:50] + 3.0 * cam.forward])           # some behind other things
    sz = np.concatenate([sz, sz[:50]])
    push = dm.push_distances(P, sz)
    vis0, z0, _ = dm.visible_depth(P, push=push)
    vis1, z1, push1 = dm.visible_on_page(P, cam.project(P), sz, chunk=97)
    assert np.array_equal(push1, push)
    fin = np.isfinite(z0)
    assert np.array_equal(fin, np.isfinite(z1)) and np.array_equal(np.isnan(z0), np.isnan(z1))
    assert np.allclose(z1[fin], z0[fin], rtol=0, atol=1e-9 * dm.scale)
    # the same answers except where the pushed depth is within rounding of the map's
    d = cam.depth(P + push[:, None] * cam.view_dirs(P))
    near = np.abs(d - np.where(fin, z0, 0.0)) < 1e-9 * dm.scale
    assert np.array_equal(vis1[~near], vis0[~near])
    assert 0.2 < vis0.mean() < 0.95                               # both kinds occur


def test_visible_on_page_falls_back_without_a_central_projection():
    """A page matrix that does not send the eye to 0 (not a camera's) takes visible_depth: the
    page positions given are not used."""
    sph = models.load("sphere")
    cam = Camera.from_view(sph, (0.3, -1.0, 0.4), page=(120, 100), margin_mm=10)
    dm = zbuffer(sph, cam, resolution=120)
    assert dm._ray_invariant()
    P, sz = _points(sph, 200)
    bad = Camera(cam.page_matrix + np.array([[0, 0, 0, 5.0], [0] * 4, [0] * 4]), cam.depth_row,
                 cam.page_size, cam.is_ortho, cam.eye, cam.forward, cam.up)
    dmb = DepthMap(dm.depth, bad, scale=dm.scale)
    assert not dmb._ray_invariant()
    vis, z, push = dmb.visible_on_page(P, np.full((len(P), 2), -1.0), sz)
    v0, z0, _ = dmb.visible_depth(P, push=dmb.push_distances(P, sz))
    assert np.array_equal(vis, v0) and np.array_equal(z, z0, equal_nan=True)
