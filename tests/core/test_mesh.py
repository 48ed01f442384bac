"""Triangle meshes with a UV map (core/geometry/mesh.py): islands, point location, exact
composition, and the text style on UV islands (core/styles/text/mesh_layout.py)."""
import numpy as np
import pytest

from textart_addon.core import models
from textart_addon.core.errors import GeometryError, TextArtError
from textart_addon.core.geometry.mesh import TriMesh, plane_mesh, uv_sphere_mesh, _bez_eval
from textart_addon.core.geometry.surface import NurbsSurface
from textart_addon.core.scene.camera import Camera
from textart_addon.core.scene.lights import Light, Scene
from textart_addon.core.styles.text.render import render_text


@pytest.fixture(scope="module")
def suzanne():
    return models.load("suzanne")


def _scene(S, view=(0.3, -1, 0.4), light=(1, -1, 1.5), ortho=False, camera=None):
    cam = camera or Camera.from_view(S, view, ortho=ortho)
    return Scene(S, cam, [Light.directional(light)])


def _random_curves(s, n, spread, rng, k=3):
    (u0, u1), (v0, v1) = s.domain
    U, V = rng.uniform(u0, u1, 8 * n), rng.uniform(v0, v1, 8 * n)
    ok = s.inside(U, V)
    c = np.stack([U[ok][:n], V[ok][:n]], 1)
    return c[:, None] + rng.normal(0, spread, (len(c), k + 1, 2))


def test_suzanne_islands_and_point_location(suzanne):
    assert len(suzanne) == 5
    assert sum(s.n_triangles for s in suzanne) == 15744
    s = max(suzanne, key=lambda s: s.n_triangles)
    rng = np.random.default_rng(0)
    (u0, u1), (v0, v1) = s.domain
    U, V = rng.uniform(u0, u1, 20000), rng.uniform(v0, v1, 20000)
    tri, b = s.locate(U, V)
    ok = tri >= 0
    assert 0.3 < ok.mean() < 1.0
    rec = np.einsum("kc,kcj->kj", b[ok], s.uv[tri[ok]])
    assert np.abs(rec - np.stack([U, V], 1)[ok]).max() < 1e-12
    assert np.all(b[ok] >= -1e-9)
    # points outside: no triangle contains them (brute force on a subset)
    out = np.flatnonzero(~ok)[:200]
    for i in out:
        d = np.array([U[i], V[i]]) - s.uv[:, 0]
        bb = np.einsum("ki,kij->kj", d, s._inv)
        assert not np.any((bb[:, 0] >= 1e-9) & (bb[:, 1] >= 1e-9) & (bb.sum(1) <= 1 - 1e-9))


def test_composition_is_exact_and_splits_at_triangle_edges(suzanne):
    """Composed pieces lie on the piecewise-linear surface (<= 1e-9 of the model size) and
    every interior split point lies on an edge of the piece's triangle."""
    rng = np.random.default_rng(1)
    size = suzanne[0].mesh.size
    for s in suzanne:
        for k in (1, 3):
            C = _random_curves(s, 300, 0.004, rng, k)
            curve, tr, X, ok = s.compose(C)
            assert np.all(tr[:, 1] > tr[:, 0])
            # the pieces of every curve tile [0, 1]
            first = np.r_[True, curve[1:] != curve[:-1]]
            last = np.r_[curve[1:] != curve[:-1], True]
            assert np.all(tr[first, 0] == 0) and np.all(tr[last, 1] == 1)
            assert np.all(tr[~first, 0] == tr[np.flatnonzero(~first) - 1, 1])
            ss = rng.uniform(0, 1, (curve.size, 5))
            for j in range(5):
                P = _bez_eval(X, ss[:, j])
                uv = _bez_eval(C[curve], tr[:, 0] + ss[:, j] * (tr[:, 1] - tr[:, 0]))
                Y = s.evaluate(uv[:, 0], uv[:, 1])
                g = ok & np.isfinite(Y).all(1)
                assert g.mean() > 0.9
                assert np.abs(P[g] - Y[g]).max() <= 1e-9 * size
            # split points on an edge of the piece's triangle, sub-pieces inside it
            _, _, _, tri = s.split_curves(C)
            for end in (0, 1):
                uv = _bez_eval(C[curve], tr[:, end])
                inner = ok & ~(first if end == 0 else last)
                d = uv[inner] - s.uv[tri[inner], 0]
                b12 = np.einsum("ki,kij->kj", d, s._inv[tri[inner]])
                bary = np.stack([1 - b12.sum(1), b12[:, 0], b12[:, 1]], 1)
                assert np.all(np.abs(bary).min(1) <= 1e-9)
                assert np.all(bary >= -1e-9)
            uv = _bez_eval(C[curve], tr[:, 0] + 0.37 * (tr[:, 1] - tr[:, 0]))
            d = uv[ok] - s.uv[tri[ok], 0]
            b12 = np.einsum("ki,kij->kj", d, s._inv[tri[ok]])
            assert np.all(b12 >= -1e-9) and np.all(b12.sum(1) <= 1 + 1e-9)


def _canon(E):
    """Segments ``(E, 2, 2)`` as sorted rows (each with its lower end first)."""
    E = E.copy()
    flip = (E[:, 0, 0] > E[:, 1, 0]) | ((E[:, 0, 0] == E[:, 1, 0]) & (E[:, 0, 1] > E[:, 1, 1]))
    E[flip] = E[flip, ::-1]
    R = E.reshape(-1, 4)
    return R[np.lexsort(R.T[::-1])]


def test_planar_affine_regions_are_one_piece_and_stay_exact(suzanne):
    """Where neighbouring triangles share one affine map (a planar region with an affine UV
    map) the map does not change: curves are split only where it does. A flat-subdivided
    Suzanne (16x the triangles, the same piecewise-linear surface) has the same split segments
    and composes into the same pieces as Suzanne, exactly on the fine surface."""
    from textart_addon.core.geometry.mesh_index import split_edges, merge_collinear
    plane = plane_mesh(8, 6, size=(2.0, 1.5)).surfaces()[0]
    E = plane.edges()
    assert E.shape == (4, 2, 2)                      # only the island's boundary, 4 sides
    assert split_edges(plane.uv, plane.corners, plane.jac, plane.mesh.size).shape[0] == 28
    # a kink (the plane folded along x = 0) keeps its fold line as one merged segment
    m = plane_mesh(8, 6, size=(2.0, 1.5))
    P = m.positions.copy()
    P[:, 2] = np.abs(P[:, 0])
    fold = TriMesh(P, m.triangles, m.uvs).surfaces()[0].edges()
    assert fold.shape[0] == 6 + 1                    # 4 sides (two cut at the fold) + fold
    assert np.any(np.all(np.isclose(fold[:, :, 0], 0.5), 1))
    big = suzanne[0].mesh.subdivided(2).surfaces()
    assert sum(s.n_triangles for s in big) == 16 * 15744
    rng = np.random.default_rng(5)
    size = suzanne[0].mesh.size
    for s, f in zip(suzanne, big):
        assert f.edges().shape == s.edges().shape
        assert np.abs(_canon(f.edges()) - _canon(s.edges())).max() < 1e-12
        for k in (1, 3):
            C = _random_curves(s, 200, 0.01, rng, k)
            cs, ts, Xs, oks = s.compose(C)
            cf, tf, Xf, okf = f.compose(C)
            assert cs.size == cf.size and np.array_equal(cs, cf) and np.abs(ts - tf).max() < 1e-12
            assert np.array_equal(oks, okf)
            ss = rng.uniform(0, 1, cf.size)
            uv = _bez_eval(C[cf], tf[:, 0] + ss * (tf[:, 1] - tf[:, 0]))
            Y = f.evaluate(uv[:, 0], uv[:, 1])
            g = okf & np.isfinite(Y).all(1)
            assert g.mean() > 0.9
            assert np.abs(_bez_eval(Xf, ss)[g] - Y[g]).max() <= 1e-9 * size


def test_iso_intervals_exact_length():
    m = plane_mesh(7, 5, size=(2.0, 1.5))
    s = m.surfaces()[0]
    it = s.iso_intervals(0, [0.3, 0.71])
    assert np.all(it["tri"] >= 0)
    L = np.bincount(it["line"], weights=it["length"])
    assert np.allclose(L, 2.0, atol=1e-12)
    it = s.iso_intervals(1, [0.5])
    assert np.isclose(it["length"].sum(), 1.5, atol=1e-12)


def test_iso_lines_through_the_segment_grid_equal_the_scan_of_all_segments(suzanne):
    """A few iso-lines take their candidate segments from the grid's rows / columns (sub-linear
    in the mesh); the result is the same as scanning every split segment, bit for bit."""
    rng = np.random.default_rng(5)
    islands = [s for s in suzanne if s.n_triangles > 500][:3] + uv_sphere_mesh(96, 48).surfaces()
    used = 0
    for s in islands:
        for axis in (0, 1):
            (d0, d1) = s.domain[1 - axis]
            vals = np.concatenate([rng.uniform(d0, d1, 5), [d0, d1, 0.5 * (d0 + d1)]])
            grid = s._segment_grid()
            used += grid.line_candidates(1 - axis, vals, limit=len(s.edges())) is not None
            fast = s.iso_intervals(axis, vals)
            grid.line_candidates = lambda *a, **k: None          # force the scan of all segments
            try:
                slow = s.iso_intervals(axis, vals)
            finally:
                del grid.line_candidates
            assert fast["line"].size > 10 * vals.size
            for k in ("line", "t0", "t1", "tri", "length"):
                assert np.array_equal(fast[k], slow[k]), (s.name, axis, k)
    assert used >= 6                                   # the grid path was taken (sphere: both axes)


def _nurbs_plane():
    P = np.array([[[-1.0, -0.75, 0], [-1.0, 0.75, 0]], [[1.0, -0.75, 0], [1.0, 0.75, 0]]])
    return NurbsSurface(P, [0, 0, 1, 1], [0, 0, 1, 1], 1, 1, name="Plane")


def test_planar_mesh_with_affine_uv_draws_like_the_nurbs_plane():
    nurbs = [_nurbs_plane()]
    mesh = plane_mesh(9, 7, size=(2.0, 1.5), name="Plane").surfaces()
    cam = Camera.from_view(nurbs, (0.2, -0.5, 1.0))
    kw = dict(lines=8, direction="u", orient="none", text="Shall I compare thee to a summer's day")
    dn, sn = render_text(_scene(nurbs, camera=cam), **kw)
    dm, sm = render_text(_scene(mesh, camera=cam), **kw)
    assert sn["glyphs"] == sm["glyphs"] > 50 and sn["strokes"] == sm["strokes"]
    gn, gm = dn.meta["text_glyphs"], dm.meta["text_glyphs"]
    assert np.abs(gn["page"] - gm["page"]).max() < 1e-9
    assert np.abs(gn["width"] - gm["width"]).max() < 1e-9
    assert gn["chars"] == gm["chars"]
    # the outlines: every stroke's flattened page points agree within the cubic tolerance
    for a, b in zip(dn.strokes, dm.strokes):
        pa, pb = a.flatten(24)[0], b.flatten(24)[0]
        assert np.abs(pa.min(0) - pb.min(0)).max() < 0.02 and np.abs(pa.max(0) - pb.max(0)).max() < 0.02
        A, B = pa[:-1], pa[1:]
        d = B - A
        t = np.clip(np.einsum("pij,ij->pi", pb[:, None] - A[None], d) / np.maximum((d * d).sum(1), 1e-300), 0, 1)
        near = np.linalg.norm(pb[:, None] - (A[None] + t[..., None] * d[None]), axis=2).min(1)
        assert near.max() < 0.02
        assert a.closed == b.closed and abs(a.width - b.width) < 1e-9


def _l_shaped_mesh():
    """An L-shaped planar island (3 unit squares), UV = (x, y) / 2."""
    P, T = [], []
    for (x0, y0) in ((0, 0), (1, 0), (0, 1)):
        base = len(P)
        P += [(x0, y0, 0), (x0 + 1, y0, 0), (x0 + 1, y0 + 1, 0), (x0, y0 + 1, 0)]
        T += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    P = np.array(P, float)
    T = np.array(T)
    # weld the shared vertices so the three squares form one island
    key, inv = np.unique(P, axis=0, return_inverse=True)
    T = inv.ravel()[T]
    return TriMesh(key, T, key[T][..., :2] / 2, None, name="L")


def test_text_stays_inside_its_island():
    S = _l_shaped_mesh().surfaces()
    assert len(S) == 1
    sc = _scene(S, view=(0.0, -0.3, 1.0))
    d, st = render_text(sc, lines=10, direction="u", orient="none", points3d=True)
    assert st["glyphs"] > 50
    for s in d.strokes:
        X = s.points3d
        inside = ((X[:, 0] <= 1 + 1e-9) | (X[:, 1] <= 1 + 1e-9)) & np.all(X[:, :2] >= -1e-9, 1) \
            & np.all(X[:, :2] <= 2 + 1e-9, 1)
        assert inside.all()
    # the glyph boxes leave the notch empty: no glyph centre in (1, 2) x (1, 2)
    g = sc.camera.project(np.array([[1.5, 1.5, 0.0]]))[0]
    dist = np.linalg.norm(d.meta["text_glyphs"]["page"] - g, axis=1)
    assert dist.min() > 0.2 * st["page_line_height_mm"] * 2


def _splat(drawing, shape, px):
    ink = np.zeros(shape)
    for s in drawing.strokes:
        P = s.flatten()[0]
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        n = np.maximum(np.ceil(seg / (0.2 * px)), 1).astype(int)
        t = np.concatenate([np.linspace(0, 1, m, endpoint=False) for m in n])
        i = np.repeat(np.arange(len(seg)), n)
        Q = P[i] + (P[i + 1] - P[i]) * t[:, None]
        c = np.clip((Q[:, 0] / px).astype(int), 0, shape[1] - 1)
        r = np.clip((Q[:, 1] / px).astype(int), 0, shape[0] - 1)
        np.add.at(ink, (r, c), np.repeat(seg / n, n) * s.width / px ** 2)
    return ink


def _blur(img, sigma_px):
    H, W = img.shape
    fy, fx = np.fft.fftfreq(H)[:, None], np.fft.fftfreq(W)[None, :]
    g = np.exp(-2 * (np.pi * sigma_px) ** 2 * (fx ** 2 + fy ** 2))
    return np.real(np.fft.ifft2(np.fft.fft2(img) * g))


def test_text_ink_density_follows_tone_on_a_lit_uv_sphere_mesh():
    S = uv_sphere_mesh(64, 32).surfaces()
    sc = _scene(S, view=(0, -1, 0.3), light=(-1, -0.6, 0.8), ortho=True)
    d, st = render_text(sc, lines=16, min_width=0.05, max_width=1.6)
    g = d.meta["text_glyphs"]
    px = 0.5
    w, h = sc.camera.page_size
    ink = _splat(d, (int(h / px), int(w / px)), px)
    b = _blur(ink, 0.6 * st["page_line_height_mm"] / px)
    c = np.clip((g["page"][:, 0] / px).astype(int), 0, ink.shape[1] - 1)
    r = np.clip((g["page"][:, 1] / px).astype(int), 0, ink.shape[0] - 1)
    inner = np.hypot(*(g["page"] - np.median(g["page"], 0)).T)
    sel = inner < np.quantile(inner, 0.7)
    rho = np.corrcoef(g["ink"][sel], b[r, c][sel])[0, 1]
    assert rho >= 0.85, rho


def test_bad_meshes_give_one_clear_error():
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    T = np.array([[0, 1, 2], [1, 3, 2]])
    uv = P[T][..., :2]
    with pytest.raises(GeometryError, match="no faces"):
        TriMesh(P, np.zeros((0, 3), int), np.zeros((0, 3, 2)))
    bad = P.copy()
    bad[1, 0] = np.nan
    with pytest.raises(GeometryError, match="NaN or infinite"):
        TriMesh(bad, T, uv)
    with pytest.raises(GeometryError, match="one point"):
        TriMesh(P, T, np.zeros((2, 3, 2)))
    with pytest.raises(GeometryError, match="no UV map"):
        TriMesh(P, T, None)
    with pytest.raises(GeometryError, match="limit"):
        TriMesh(P, T, uv, max_triangles=1)
    # zero-area and zero-UV-area triangles are dropped and counted
    T2 = np.array([[0, 1, 2], [1, 3, 2], [0, 1, 1], [0, 3, 1]])
    uv2 = P[T2][..., :2]
    uv2[3] = [[0, 0], [0.5, 0.5], [1, 1]]
    m = TriMesh(P, T2, uv2)
    assert m.n_triangles == 2 and m.dropped == {"zero_area": 1, "zero_uv_area": 1}
    with pytest.raises(GeometryError, match="zero area"):
        TriMesh(P, T2[2:3], uv2[2:3])


def test_mirrored_overlapping_islands_are_drawn_apart():
    """Two halves of a plane whose UVs lie on top of each other (mirrored): two islands, each
    with its own point location; text lands on both halves."""
    P = np.array([[-1, 0, 0], [0, 0, 0], [0, 1, 0], [-1, 1, 0], [1, 0, 0], [1, 1, 0]], float)
    T = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    uv = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]],
                   [[1, 0], [0, 0], [0, 1]], [[1, 0], [0, 1], [1, 1]]], float)
    S = TriMesh(P, T, uv, name="mirror").surfaces()
    assert len(S) == 2
    sc = _scene(S, view=(0, -0.2, 1))
    d, st = render_text(sc, lines=8, points3d=True)
    xs = np.concatenate([s.points3d[:, 0] for s in d.strokes])
    assert (xs < -0.1).sum() > 100 and (xs > 0.1).sum() > 100
    assert {s.source for s in d.strokes} == {"mirror[0]", "mirror[1]"}


# ----------------------------------------------------------------------------- hatching
def _hatch_ink_vs_tone(mode="density"):
    from textart_addon.core.styles.hatch.render import render_hatch, delta_function
    S = uv_sphere_mesh(64, 32).surfaces()
    sc = _scene(S, view=(0, -1, 0.3), light=(-1, -0.6, 0.8), ortho=True)
    d, st = render_hatch(sc, density=0.005, floor=0.15, line_width=0.3, mode=mode)
    px = 1.0
    w, h = sc.camera.page_size
    shape = (int(h / px), int(w / px))
    ink = np.zeros(shape)
    for s in d.strokes:
        P = s.page
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        n = np.maximum(np.ceil(seg / (0.2 * px)), 1).astype(int)
        t = np.concatenate([np.linspace(0, 1, m, endpoint=False) for m in n])
        i = np.repeat(np.arange(len(seg)), n)
        Q = P[i] + (P[i + 1] - P[i]) * t[:, None]
        wv = s.node_widths()
        c = np.clip((Q[:, 0] / px).astype(int), 0, shape[1] - 1)
        r = np.clip((Q[:, 1] / px).astype(int), 0, shape[0] - 1)
        np.add.at(ink, (r, c), np.repeat(seg / n, n) * np.repeat(0.5 * (wv[:-1] + wv[1:]), n) / px ** 2)
    # requested tone on dense samples of the visible hemisphere
    s = S[0]
    rng = np.random.default_rng(0)
    b = rng.dirichlet((1, 1, 1), (s.n_triangles, 160))
    P = np.einsum("tkc,tcj->tkj", b, s.corners).reshape(-1, 3)
    N = np.einsum("tkc,tcj->tkj", b, s.corner_normals).reshape(-1, 3)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    front = (N * sc.camera.view_dirs(P)).sum(1) > 0
    from textart_addon.core.options import HatchOptions
    _, tone_fn = delta_function(sc, HatchOptions.from_kwargs(floor=0.15))
    tone = np.maximum(tone_fn(P[front], N[front], None), 0.15)
    q = sc.camera.project(P[front])
    c = np.clip((q[:, 0] / px).astype(int), 0, shape[1] - 1)
    r = np.clip((q[:, 1] / px).astype(int), 0, shape[0] - 1)
    acc, cnt = np.zeros(shape), np.zeros(shape)
    np.add.at(acc, (r, c), tone)
    np.add.at(cnt, (r, c), 1)
    mask = (cnt > 0).astype(float)
    target = np.where(cnt > 0, acc / np.maximum(cnt, 1), 0)
    sig = 5.0 / px
    bm = _blur(mask, sig)
    inner = bm > 0.999
    bi = _blur(ink * mask, sig) / np.maximum(bm, 1e-9)
    bt = _blur(target * mask, sig) / np.maximum(bm, 1e-9)
    return np.corrcoef(bi[inner], bt[inner])[0, 1], st


def test_hatch_ink_density_follows_tone_on_a_lit_uv_sphere_mesh():
    rho, st = _hatch_ink_vs_tone()
    assert st["curves"] > 100
    assert rho >= 0.85, rho


def test_hatch_lines_stay_on_their_island_and_are_exact():
    """Every hatch vertex is the page image of a point on the L-shaped island (no line in its
    notch); with cross-hatching both directions are drawn."""
    from textart_addon.core.styles.hatch.render import render_hatch
    S = _l_shaped_mesh().surfaces()
    sc = _scene(S, view=(0.0, -0.3, 1.0))
    d, st = render_hatch(sc, density=0.004, direction="uv", visibility=False)
    assert st["curves"] > 50
    P = np.concatenate([s.page for s in d.strokes])
    # back to the plane z = 0: intersect the viewing rays with it
    cam = sc.camera
    Pm = cam.page_matrix
    # solve Pm @ (x, y, 0, 1) ~ (px, py, 1) for x, y
    A = np.stack([Pm[0, :2][None] - P[:, :1] * Pm[2, :2][None],
                  Pm[1, :2][None] - P[:, 1:] * Pm[2, :2][None]], 1)                 # (n, 2, 2)
    rhs = np.stack([P[:, 0] * Pm[2, 3] - Pm[0, 3], P[:, 1] * Pm[2, 3] - Pm[1, 3]], 1)
    xy = np.linalg.solve(A, rhs[..., None])[..., 0]
    assert np.all(xy >= -1e-6) and np.all(xy <= 2 + 1e-6)
    assert not np.any((xy[:, 0] > 1 + 1e-6) & (xy[:, 1] > 1 + 1e-6))
    ext = np.array([np.ptp(s.page, axis=0) for s in d.strokes])
    assert (ext[:, 0] > 3 * ext[:, 1]).sum() > 10 and (ext[:, 1] > 3 * ext[:, 0]).sum() > 10


def _mixed_scene(shift=1.2):
    """The NURBS unit sphere and a UV-sphere mesh of radius 0.8 in front of its right half."""
    M = np.eye(4)
    M[:3, :3] *= 0.8
    M[:3, 3] = (shift, -0.9, 0.0)
    mesh = uv_sphere_mesh(64, 32, name="MeshBall").transformed(M).surfaces()
    return list(models.load("sphere")), mesh


def _by_kind(d, nurbs_names):
    src = [s.source for s in d.strokes]
    n = sum(1 for x in src if x in nurbs_names)
    return n, len(src) - n


def test_text_and_hatching_draw_nurbs_and_meshes_together():
    """A scene mixing a NURBS surface and a mesh: both drawn in one drawing, one line height
    (the tallest surface or island of either kind gets ``lines`` lines), and each kind hides
    the other (one depth map of both)."""
    from textart_addon.core.styles.hatch.render import render_hatch
    from textart_addon.core.styles.text import render as R
    from textart_addon.core.styles.text.layout import _surface_heights
    from textart_addon.core.styles.text.mesh_layout import island_heights
    nurbs, mesh = _mixed_scene()
    names = {s.name for s in nurbs}
    cam = Camera.from_view(nurbs + mesh, (0.0, -1.0, 0.2))
    both, alone_n, alone_m = (_scene(S, camera=cam) for S in (nurbs + mesh, nurbs, mesh))
    d, st = render_text(both, lines=24, direction="u", orient="none")
    hn = _surface_heights(nurbs, ["u"], 16)[1].max()
    hm = island_heights(mesh, ["u"])[0].max()
    assert hn > hm
    assert st["line_height"] == pytest.approx(hn / 24, rel=1e-12)
    dm, sm = render_text(alone_m, lines=24, direction="u", orient="none", line_height=hn / 24)
    dn, sn = render_text(alone_n, lines=24, direction="u", orient="none")
    kn, km = _by_kind(d, names)
    assert kn > 100 and km > 100
    # the mesh ball in front hides part of the NURBS sphere; the mesh is not hidden by it
    assert kn < 0.85 * len(dn.strokes)
    assert abs(km - len(dm.strokes)) <= 0.03 * len(dm.strokes)   # (depth map samples differ)
    # hatching: both kinds, the NURBS sphere partly hidden by the mesh
    h, hs = render_hatch(both, density=0.004)
    hn_, hm_ = _by_kind(h, names)
    ha, _ = render_hatch(alone_n, density=0.004)
    hb, _ = render_hatch(alone_m, density=0.004)
    assert hs["surface_kind"] == "mixed" and hn_ > 50 and hm_ > 50
    ink = lambda strokes: sum(float(np.linalg.norm(np.diff(st.page, axis=0), axis=1).sum()) for st in strokes)
    assert ink([st for st in h.strokes if st.source not in names]) == pytest.approx(ink(hb.strokes), rel=0.05)
    assert ink([st for st in h.strokes if st.source in names]) < 0.9 * ink(ha.strokes)


def test_mesh_hatching_has_the_nurbs_refinements():
    """Mesh hatching honours reverse, object density, taper, wobble and min_run_mm, carries the
    exact 3D points of its strokes, and refuses the NURBS-only grazing refinements in one line."""
    from textart_addon.core.styles.hatch.render import render_hatch
    from textart_addon.core.errors import InputError
    S = uv_sphere_mesh(64, 32, name="Ball").surfaces()
    sc = _scene(S, view=(0.3, -1.0, 0.3))
    base, st = render_hatch(sc, density=0.004, seed=3)
    ink = lambda d: sum(float(np.linalg.norm(np.diff(s.page, axis=0), axis=1).sum()) for s in d.strokes)
    ext = lambda d: np.array([np.ptp(s.page, axis=0) for s in d.strokes])
    e0 = ext(base)
    assert (e0[:, 1] > e0[:, 0]).mean() > 0.7                  # iso-u lines: meridians, upright
    rev, _ = render_hatch(sc, density=0.004, seed=3, reverse=("Ball",))
    assert (ext(rev)[:, 0] > ext(rev)[:, 1]).mean() > 0.7       # swapped: parallels, level
    sparse, _ = render_hatch(sc, density=0.004, seed=3, object_density={"Ball": 2.0})
    assert 0.35 < ink(sparse) / ink(base) < 0.75
    # exact 3D points on the sphere, one per page vertex
    for s in base.strokes[:50]:
        assert s.points3d.shape == (len(s.page), 3)
        assert np.abs(np.linalg.norm(s.points3d, axis=1) - 1.0).max() < 0.01
    tap, _ = render_hatch(sc, density=0.004, seed=3, taper_mm=2.0)
    w = [s.node_widths() for s in tap.strokes]
    lo_end = sum(1 for x in w if min(x[0], x[-1]) < 0.05 * 0.25)
    assert lo_end > 10 and max(float(np.max(x)) for x in w) <= 0.25 + 1e-12
    wob, _ = render_hatch(sc, density=0.004, seed=3, wobble=0.3)
    assert len(wob.strokes) == len(base.strokes)
    d = max(float(np.abs(a.page - b.page).max()) for a, b in zip(wob.strokes, base.strokes))
    assert 0.05 < d <= 0.3 + 1e-9
    specks, _ = render_hatch(sc, density=0.004, seed=3, min_run_mm=3.0)
    assert all(float(np.linalg.norm(np.diff(s.page, axis=0), axis=1).sum()) >= 3.0 - 1e-9
               for s in specks.strokes)
    with pytest.raises(InputError, match="grazing_cos refines the visibility of NURBS hatching only"):
        render_hatch(sc, density=0.004, grazing_cos=0.2)
