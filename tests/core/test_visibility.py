import numpy as np
import pytest

from textart_addon.core import models
from textart_addon.core.scene.camera import Camera
from textart_addon.core.geometry.tessellate import tessellate, choose_resolution
from textart_addon.core.scene.visibility import (DepthMap, zbuffer, raycast_visible, map_shape,
                                           view_cosines)
from textart_addon.core.errors import RenderError


def _pixel_rays(cam, shape):
    """World rays (origin, unit direction) through every pixel centre, shape (H, W, 3)."""
    H, W = shape
    w, h = cam.page_size
    X, Y = np.meshgrid((np.arange(W) + 0.5) * w / W, (np.arange(H) + 0.5) * h / H)
    P = cam.page_matrix
    n1 = P[0, :3][None, None] - X[..., None] * P[2, :3][None, None]
    n2 = P[1, :3][None, None] - Y[..., None] * P[2, :3][None, None]
    d = np.cross(n1, n2)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    d *= np.sign(d @ cam.forward)[..., None]
    if cam.is_ortho:
        # origin: solve the two plane equations with depth 0
        A = np.stack([n1, n2, np.broadcast_to(cam.depth_row[:3], n1.shape)], -2)
        b = -np.stack([P[0, 3] - X * P[2, 3], P[1, 3] - Y * P[2, 3],
                       np.full(X.shape, cam.depth_row[3])], -1)
        o = np.linalg.solve(A, b[..., None])[..., 0]
    else:
        o = np.broadcast_to(cam.eye, d.shape)
    return o, d


@pytest.mark.parametrize("ortho", [False, True])
def test_sphere_zbuffer_matches_analytic_depth(ortho):
    sph = models.load("sphere")
    cam = Camera.from_view(sph, (0.3, -1.0, 0.4), ortho=ortho, page=(120, 100), margin_mm=10)
    dm = zbuffer(sph, cam, resolution=240)
    H, W = dm.shape
    assert (H, W) == (200, 240)
    o, d = _pixel_rays(cam, (H, W))
    oc = o - 0.0                                  # sphere centre 0, radius 1
    b = -np.sum(d * oc, -1)
    disc = b * b - (np.sum(oc * oc, -1) - 1.0)
    hit = disc > 0
    t = b - np.sqrt(np.where(hit, disc, 0))
    X = o + t[..., None] * d
    analytic = np.where(hit, cam.depth(X), np.inf)
    # inside the silhouette shrunk by 2 pixels
    px_world = cam.pixel_size_world(X, max(H, W))
    ray_dist = np.sqrt(np.maximum(np.sum(oc * oc, -1) - b * b, 0))  # ray's closest distance to centre
    inner = hit & (ray_dist < 1 - 2 * px_world)
    assert inner.sum() > 0.5 * np.pi * (0.8 * min(H, W) / 2) ** 2 * 0.5
    err = np.abs(dm.depth[inner] - analytic[inner])
    assert np.all(err <= px_world[inner]), (err.max(), px_world[inner].min())
    assert np.median(err) < 0.3 * np.median(px_world[inner])
    # outside the silhouette (grown by 2 pixels) the map is background
    outer = ray_dist > 1 + 2 * px_world
    assert np.all(np.isinf(dm.depth[outer]))


def test_depthmap_conventions_row0_bottom_and_outside():
    cam = Camera.look_at((0, 0, 10), (0, 0, 0), up=(0, 1, 0), ortho_scale=2, page=(100, 100))
    D = np.full((10, 10), np.inf)
    D[:5] = 9.0                                   # bottom half: a wall at depth 9 (z = 1)
    D[0, 0] = 1e10                                # Blender's background value
    dm = DepthMap(D, cam, offset=0.0, scale=1.0, interpolation="nearest")
    pts = np.array([[0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [0.5, -0.5, 1.5], [-0.95, -0.95, 0.0],
                    [5, 0, 0]])
    np.testing.assert_array_equal(dm.visible(pts), [False, True, True, True, False])
    dm2 = DepthMap(D, cam, offset=0.0, scale=1.0, outside=True)
    assert dm2.visible(pts[4:])[0]
    # the offset pushes toward the viewer: a point 0.05 behind the wall becomes visible
    p = np.array([[0.5, -0.5, 0.95]])
    assert not DepthMap(D, cam, offset=0.0, scale=1.0).visible(p)[0]
    assert DepthMap(D, cam, offset=0.1, scale=1.0).visible(p)[0]
    with pytest.raises(RenderError):
        map_shape((100, 100), 1)


def test_teapot_tessellation_is_adaptive_and_skips_degenerate():
    tp = models.load("teapot")
    cam = Camera.from_view(tp, (1, -2, 1), page=(200, 200))
    segs = [choose_resolution(s, cam, 1000) for s in tp]
    assert min(min(s) for s in segs) < max(max(s) for s in segs)      # per-surface resolution
    coarse = [choose_resolution(s, cam, 200) for s in tp]
    assert sum(map(sum, coarse)) < sum(map(sum, segs))
    m = tessellate(tp, cam, 1000)
    c = m.corners()
    area = np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)
    assert area.min() > 0
    assert m.boundary.shape == m.triangles.shape and m.boundary.any()


@pytest.mark.parametrize("view,res,need", [((1, -2, 1), 1000, 0.99), ((-1, 1.5, 2), 1000, 0.99),
                                           ((0.2, -1, 0.1), 1000, 0.98), ((0.2, -1, 0.1), 2000, 0.99)])
def test_raycast_and_zbuffer_agree_on_teapot(view, res, need):
    # the grazing view (0.2, -1, 0.1) has many points within a pixel of a silhouette: 98.4 % at
    # 1000 px, 99.3 % at 2000 px
    tp = models.load("teapot")
    cam = Camera.from_view(tp, view, page=(200, 200))
    dm = zbuffer(tp, cam, resolution=res)
    rng = np.random.default_rng(7)
    P = np.concatenate([s.evaluate(*rng.random((2, 250))) for s in tp])
    a = dm.visible(P)
    b = raycast_visible(tp, cam, P)
    agree = np.mean(a == b)
    assert agree >= need, agree
    assert 0.3 < b.mean() < 0.7            # a real mix of visible and hidden points


def test_raycast_simple_occluder_and_view_cosines():
    sph = models.load("sphere")
    cam = Camera.look_at((0, -10, 0), (0, 0, 0), fov_deg=30, page=(100, 100))
    pts = np.array([[0, -1, 0], [0, 1, 0], [np.cos(0.2), -np.sin(0.2), 0], [0, -3, 0], [0, 3, 0]], float)
    vis = raycast_visible(sph, cam, pts)
    np.testing.assert_array_equal(vis, [True, False, True, True, False])
    c = view_cosines(cam, pts[:2], np.array([[0, -1, 0], [0, 1, 0]], float))
    assert c[0] > 0.99 and c[1] < -0.99


def test_per_surface_push_sees_thin_parts_right():
    """A push of 1 % of the *scene* lets the underside of a plate (thinner than that) show through
    its top; a push of 1 % of each point's own surface does not.  Truth: exact ray casts with a
    tiny offset."""
    from textart_addon.core.scene.camera import Camera as _Cam
    scene = models.load("table")
    cam = _Cam.from_view(scene, (1, -2, 1), page=(297, 210))
    dm = zbuffer(scene, cam, resolution=1200)
    rng = np.random.default_rng(3)
    pts, sizes = [], []
    for s in scene:
        (u0, u1), (v0, v1) = s.domain
        pts.append(s.evaluate(rng.uniform(u0, u1, 150), rng.uniform(v0, v1, 150)))
        sizes.append(np.full(150, s.size))
    P, sz = np.concatenate(pts), np.concatenate(sizes)
    truth = raycast_visible(scene, cam, P, offset=0.002)
    plain = np.mean(dm.visible(P) == truth)
    push = dm.push_distances(P, sz)
    assert np.all(push <= dm.offset * dm.scale + 1e-15) and np.all(push > 0)
    per_surface = np.mean(dm.visible(P, push=push) == truth)
    assert per_surface >= 0.95, per_surface
    assert per_surface > plain + 0.05, (plain, per_surface)


def test_depthmap_in_place_and_bilinear_pairs_match_the_padded_construction():
    """``copy=False`` uses the caller's buffer (background and NaN become inf in it); the
    bilinear lookup's (depth or 0, covered) pairs equal np.pad(edge) + where + stack."""
    rng = np.random.default_rng(3)
    d = rng.uniform(1, 2, (7, 9))
    d[2, 3], d[6, 8], d[0, 0], d[4, 1] = np.inf, np.nan, 1e10, -np.inf
    cam = Camera.from_view(models.load("sphere"), (0, -1, 0), page=(90, 70))
    a = DepthMap(d.copy(), cam)
    buf = d.copy()
    b = DepthMap(buf, cam, copy=False)
    assert b.depth is buf and np.isinf(buf[[2, 6, 0, 4], [3, 8, 0, 1]]).all()
    assert np.array_equal(a.depth, b.depth) and a.scale == b.scale
    p = np.pad(a.depth, ((0, 1), (0, 1)), mode="edge")
    ok = np.isfinite(p)
    want = np.stack([np.where(ok, p, 0.0), ok.astype(float)], -1)
    assert np.array_equal(b._pairs(), want)
    q = rng.uniform(-5, 95, (200, 2))
    assert np.array_equal(a.lookup(q), b.lookup(q), equal_nan=True)


def test_bilinear_lookups_are_the_same_numbers_before_and_after_the_pair_table():
    """The bilinear lookup gathers from the map until PAIRS_AFTER points per pixel were looked
    up, then from the pair table: bit for bit the same depths, edges, background and off-page
    points included."""
    S = models.load("teapot")
    cam = Camera.from_view(S, (1, -2, 1), page=(120, 90))
    dm = zbuffer(S, cam, resolution=300)
    H, W = dm.depth.shape
    rng = np.random.default_rng(7)
    q = np.concatenate([rng.uniform(-2, 122, (4000, 2)) * [1, 0.75],
                        [[0, 0], [120, 90], [119.99, 89.99], [60, 45], [np.nan, 3]]])
    plain = DepthMap(dm.depth, cam)
    assert plain.PAIRS_AFTER * H * W > len(q)
    first = plain.lookup(q)
    assert getattr(plain, "_zo", None) is None                      # gathered from the map
    paired = DepthMap(dm.depth, cam)
    paired.PAIRS_AFTER = 0.0
    second = paired.lookup(q)
    assert paired._zo is not None                                   # gathered from the pairs
    assert np.array_equal(first, second, equal_nan=True)
    assert np.isinf(first).any() and np.isfinite(first).any() and np.isnan(first).any()


@pytest.mark.parametrize("name", ["teapot", "table", "cones", "torus"])
def test_batched_tessellation_is_the_per_surface_one(name):
    """tessellate() evaluates and triangulates the grids in batches: the same mesh, number for
    number, as tessellate_surface + boundary_edges surface by surface."""
    from textart_addon.core.geometry.tessellate import tessellate_surface, boundary_edges
    S = models.load(name)
    cam = Camera.from_view(S, (1, -2, 1), page=(200, 150))
    for kw in (dict(camera=cam, resolution=1000), dict(camera=None, tol=0.02)):
        m = tessellate(S, **kw)
        P, T, B, UV, off = [], [], [], [], 0
        for s in S:
            p, t, uv = tessellate_surface(s, kw["camera"], kw.get("resolution", 1000), 0.25,
                                          kw.get("tol"), 12.0)
            P.append(p), T.append(t + off), B.append(boundary_edges(t, uv, s.domain)), UV.append(uv)
            off += len(p)
        assert m.vertices.tobytes() == np.concatenate(P).tobytes()
        assert np.array_equal(m.triangles, np.concatenate(T)) and m.triangles.dtype == np.int64
        assert np.array_equal(m.boundary, np.concatenate(B))
        assert np.array_equal(m.uv, np.concatenate(UV))


def test_rasterize_batches_do_not_change_the_depth_map():
    """rasterize() takes the triangles in batches (memory reuse): any batch size gives the
    same buffer, bit for bit, and it agrees with a direct per-pixel edge test of the mesh."""
    from textart_addon.core.scene.visibility import rasterize, map_shape
    S = models.load("teapot")
    cam = Camera.from_view(S, (1, -2, 1), page=(120, 90))
    m = tessellate(S, cam, 200)
    shape = map_shape(cam.page_size, 200)
    ref = rasterize(m.vertices, m.triangles, cam, shape, boundary=m.boundary, batch=len(m.triangles))
    for batch in (1, 7, 2048):
        got = rasterize(m.vertices, m.triangles, cam, shape, boundary=m.boundary, batch=batch)
        assert got.tobytes() == ref.tobytes()
    assert 0.2 < np.isfinite(ref).mean() < 0.9
    # no dilation: a pixel centre strictly inside a triangle (barycentrics > 1e-4) is covered, with a
    # depth no farther than that triangle's interpolated depth
    H, W = shape
    plain = rasterize(m.vertices, m.triangles, cam, shape, dilate=0.0)
    q = cam.project(m.vertices) * np.array([W / cam.page_size[0], H / cam.page_size[1]]) - 0.5
    d = cam.depth(m.vertices)
    rng_ = np.random.default_rng(3)
    for t in rng_.choice(len(m.triangles), 300, replace=False):
        a, b, c = q[m.triangles[t]]
        da, db, dc = d[m.triangles[t]]
        for j in range(max(0, int(np.floor(min(a[0], b[0], c[0])))), min(W, int(np.ceil(max(a[0], b[0], c[0]))) + 1)):
            for i in range(max(0, int(np.floor(min(a[1], b[1], c[1])))), min(H, int(np.ceil(max(a[1], b[1], c[1]))) + 1)):
                M = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
                l1, l2 = np.linalg.solve(M, [j - a[0], i - a[1]])
                l0 = 1 - l1 - l2
                if min(l0, l1, l2) > 1e-4:
                    z = 1.0 / (l0 / da + l1 / db + l2 / dc)       # perspective-correct depth
                    assert plain[i, j] <= z * (1 + 1e-9)


@pytest.mark.parametrize("name", ["teapot", "table"])
def test_grid_meshes_in_runs_are_the_joint_ones(name):
    """tessellate() triangulates the grids in runs of surfaces (memory reuse): any run length
    gives the arrays of all surfaces at once."""
    from textart_addon.core.geometry import tessellate as T
    S = models.load(name)
    cam = Camera.from_view(S, (1, -2, 1), page=(297, 210))
    segs = T.choose_resolutions(S, cam, 1000)
    grids = [(T._param_grid(s.knots_u, s.degree_u, a), T._param_grid(s.knots_v, s.degree_v, b))
             for s, (a, b) in zip(S, segs)]
    pts = T.grid_points(S, grids)
    one = T._grid_meshes(S, grids, np.concatenate(pts))
    assert len(one[0]) > 1000
    for batch in (1, 500, 4096):
        got = T._grid_meshes_batched(S, grids, pts, batch)
        assert all(a.dtype == b.dtype and np.array_equal(a, b) for a, b in zip(one, got))
