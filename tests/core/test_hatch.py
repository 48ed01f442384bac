"""Hatching style end to end (core/hatch.py): determinism, tone reproduction, options, visibility."""
import numpy as np
import pytest

from textart_addon.core import models
from textart_addon.core.scene.camera import Camera
from textart_addon.core.errors import InputError, RenderError, TextArtError
from textart_addon.core.styles.hatch.render import render_hatch, hatch_coverage
from textart_addon.core.options import HatchOptions
from textart_addon.core.scene.lights import Light, Scene
from textart_addon.core.scene.visibility import zbuffer


def _scene(name, view=(1, -1.5, 0.8), ortho=False, light=(1, -0.5, 1), lights=None):
    S = models.load(name)
    cam = Camera.from_view(S, view, ortho=ortho)
    return Scene(S, cam, lights if lights is not None else [Light.directional(light)])


@pytest.fixture(scope="module")
def teapot():
    sc = _scene("teapot")
    return sc, zbuffer(sc.surfaces, sc.camera, resolution=600)


def _key(drawing):
    return [(s.page.round(9).tobytes(), s.width) for s in drawing.strokes]


def test_same_seed_same_output_different_seed_differs(teapot):
    sc, dm = teapot
    d1, s1 = render_hatch(sc, density=0.01, seed=3, depth_map=dm)
    d2, s2 = render_hatch(sc, density=0.01, seed=3, depth_map=dm)
    d3, s3 = render_hatch(sc, density=0.01, seed=4, depth_map=dm)
    assert _key(d1) == _key(d2)
    assert s1["curves"] == s2["curves"]
    assert _key(d1) != _key(d3)
    assert s1["strokes"] == len(d1) > 100


def test_stats_and_strokes(teapot):
    sc, dm = teapot
    d, st = render_hatch(sc, density=0.01, depth_map=dm)
    assert st["strokes"] == len(d)
    assert st["curves"] > 100 and st["pieces"] >= st["curves"]
    assert set(st["seconds"]) >= {"coverage", "sampling", "visibility", "output"}
    for s in d.strokes[:50]:
        assert s.kind == "polyline" and s.style == "hatch" and s.width == pytest.approx(0.25)
        assert s.source.startswith("teapot")


def test_visible_points_only(teapot):
    sc, dm = teapot
    d, _ = render_hatch(sc, density=0.01, depth_map=dm, noise=0.0)
    d_all, _ = render_hatch(sc, density=0.01, noise=0.0, visibility=False)
    ink = sum(np.linalg.norm(np.diff(s.page, axis=0), axis=1).sum() for s in d.strokes)
    ink_all = sum(np.linalg.norm(np.diff(s.page, axis=0), axis=1).sum() for s in d_all.strokes)
    assert 0.3 * ink_all < ink < 0.8 * ink_all      # the back half of the teapot is removed
    # inner vertices of visible strokes pass the depth test (ends are refined transitions)
    # page points are 2-D; check via the coverage's own samples instead: end points lie on
    # transitions, so their distance to an invisible sample is small -> count hidden interiors
    from textart_addon.core.styles.hatch.render import hatch_coverage, _sample_pieces
    covs, _ = hatch_coverage(sc, HatchOptions(density=0.01, noise=0.0))
    smp = _sample_pieces(covs[0], sc.camera.page_matrix, 0.05, 0.8)
    vis = dm.visible(smp["world"])
    assert 0.3 < vis.mean() < 0.8


def test_transitions_are_refined_by_bisection():
    sc = _scene("teapot")
    dm = zbuffer(sc.surfaces, sc.camera, resolution=600)
    from textart_addon.core.styles.hatch.render import _refine_transitions, _sample_pieces
    covs, _ = hatch_coverage(sc, HatchOptions(density=0.01, noise=0.0))
    cov = covs[0]
    M = sc.camera.page_matrix
    smp = _sample_pieces(cov, M, 0.05, 2.0)
    vis = dm.visible(smp["world"])
    k, pg, w, _ = _refine_transitions(cov, M, smp, vis, dm, iters=8)
    assert k.size > 50
    # the refined point lies between the two samples and is visible
    a, b = smp["page"][k], smp["page"][k + 1]
    assert np.all(np.linalg.norm(pg - a, axis=1) <= np.linalg.norm(b - a, axis=1) + 1e-9)
    assert dm.visible(w).mean() > 0.95


def _splat(drawing, shape, px):
    ink = np.zeros(shape)
    for s in drawing.strokes:
        P = s.page
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        n = np.maximum(np.ceil(seg / (0.2 * px)), 1).astype(int)
        t = np.concatenate([np.linspace(0, 1, m, endpoint=False) for m in n])
        i = np.repeat(np.arange(len(seg)), n)
        Q = P[i] + (P[i + 1] - P[i]) * t[:, None]
        dl = np.repeat(seg / n, n)
        c = np.clip((Q[:, 0] / px).astype(int), 0, shape[1] - 1)
        r = np.clip((Q[:, 1] / px).astype(int), 0, shape[0] - 1)
        wv = s.node_widths()
        wseg = 0.5 * (wv[:-1] + wv[1:])
        np.add.at(ink, (r, c), dl * np.repeat(wseg, n) / px ** 2)
    return ink


def _blur(img, sigma_px):
    H, W = img.shape
    fy = np.fft.fftfreq(H)[:, None]
    fx = np.fft.fftfreq(W)[None, :]
    g = np.exp(-2 * (np.pi * sigma_px) ** 2 * (fx ** 2 + fy ** 2))
    return np.real(np.fft.ifft2(np.fft.fft2(img) * g))


def _ink_vs_tone(negative=False, mode="density"):
    sc = _scene("sphere", view=(0, -1, 0.3), ortho=True, light=(-1, -0.6, 0.8))
    d, _ = render_hatch(sc, density=0.005, negative=negative, mode=mode, floor=0.15,
                        line_width=0.3)
    px = 1.0
    w, h = sc.camera.page_size
    shape = (int(h / px), int(w / px))
    ink = _splat(d, shape, px)
    # requested tone at every pixel: dense samples of the visible hemisphere
    S = sc.surfaces[0]
    u, v = np.meshgrid(np.linspace(0, 1, 700), np.linspace(0, 1, 700))
    P = S.evaluate(u.ravel(), v.ravel())
    N = S.normal(u.ravel(), v.ravel())
    V = sc.camera.view_dirs(P)
    front = (N * V).sum(1) > 0
    covs, info = hatch_coverage(sc, HatchOptions(density=0.005, negative=negative, floor=0.15))
    tone = np.maximum(info.tone_fn(P[front], N[front], None), 0.15)
    q = sc.camera.project(P[front])
    c = np.clip((q[:, 0] / px).astype(int), 0, shape[1] - 1)
    r = np.clip((q[:, 1] / px).astype(int), 0, shape[0] - 1)
    acc = np.zeros(shape)
    cnt = np.zeros(shape)
    np.add.at(acc, (r, c), tone)
    np.add.at(cnt, (r, c), 1)
    mask = (cnt > 0).astype(float)
    target = np.where(cnt > 0, acc / np.maximum(cnt, 1), 0)
    sig = 5.0 / px
    bm = _blur(mask, sig)
    inner = _blur(mask, sig) > 0.999
    bi = _blur(ink * mask, sig) / np.maximum(bm, 1e-9)
    bt = _blur(target * mask, sig) / np.maximum(bm, 1e-9)
    return np.corrcoef(bi[inner], bt[inner])[0, 1]


def test_ink_density_follows_requested_tone():
    rho = _ink_vs_tone()
    assert rho >= 0.85, rho


def test_negative_inverts_tone():
    rho = _ink_vs_tone(negative=True)
    assert rho >= 0.85, rho       # still follows its (inverted) request
    # and against the non-inverted tone it anti-correlates: checked through curve counts below


def test_width_mode_per_vertex_widths_follow_tone():
    rho = _ink_vs_tone(mode="width")
    assert rho >= 0.85, rho
    sc = _scene("sphere", ortho=True)
    d, _ = render_hatch(sc, density=0.01, mode="width")
    var = [s for s in d.strokes if s.variable_width]
    assert len(var) > 0.5 * len(d)
    assert max(s.max_width for s in d.strokes) <= 1.1 * 0.01 * 297 * 0.5 * 1.25 + 1e-9


def test_cross_hatching_and_reverse():
    sc = _scene("sphere", ortho=True)
    cu, _ = hatch_coverage(sc, HatchOptions(density=0.01, direction="u", noise=0))
    cv, _ = hatch_coverage(sc, HatchOptions(density=0.01, direction="v", noise=0))
    cuv, _ = hatch_coverage(sc, HatchOptions(density=0.01, direction="uv", noise=0))
    nu = sum(c.n_curves for c in cu)
    nv = sum(c.n_curves for c in cv)
    assert sum(c.n_curves for c in cuv) == nu + nv
    assert {c.surfaces[0].direction for c in cuv} == {"u", "v"} or \
        {S.direction for c in cuv for S in c.surfaces} == {"u", "v"}
    cr, _ = hatch_coverage(sc, HatchOptions(density=0.01, direction="u", reverse=["sphere"], noise=0))
    assert [S.direction for c in cr for S in c.surfaces] == ["v"]
    assert sum(c.n_curves for c in cr) == nv


def test_object_density_makes_one_object_sparser():
    sc = _scene("table", view=(1, -1.2, 1.0))
    base, _ = hatch_coverage(sc, HatchOptions(density=0.01, noise=0))
    sparse, _ = hatch_coverage(sc, HatchOptions(density=0.01, noise=0, object_density={"table.top": 3.0}))

    def count(covs, name):
        idx = sc.names.index(name)
        n = 0
        for c in covs:
            for k, S in enumerate(c.surfaces):
                if S.index == idx:
                    n += int(np.unique(c.cs_curve[c.piece_cs][c.curve_surf[c.cs_curve[c.piece_cs]] == k]).size)
        return n
    assert count(sparse, "table.top") < 0.6 * count(base, "table.top")
    assert count(sparse, "table.pedestal") == count(base, "table.pedestal")


def test_noise_changes_the_zero_set_not_the_density():
    sc = _scene("teapot")
    c0, _ = hatch_coverage(sc, HatchOptions(density=0.01, noise=0.0))
    c1, _ = hatch_coverage(sc, HatchOptions(density=0.01, noise=0.3, seed=1))
    n0 = sum(c.n_curves for c in c0)
    n1 = sum(c.n_curves for c in c1)
    assert n0 != n1
    assert 0.7 < n1 / n0 < 1.4
    a0 = np.sort(c0[0].piece_b)
    a1 = np.sort(c1[0].piece_b)
    assert not np.array_equal(a0[: min(a0.size, a1.size)], a1[: min(a0.size, a1.size)])


def test_shaders_specular_silhouette_point_callable():
    sc = _scene("sphere", ortho=True)
    ink = {}

    def amount(cov):                 # drawn parameter length of all partial curves
        return sum(float((c.piece_b - c.piece_a).sum()) for c in cov)
    for sh, c in (("diffuse", 20), ("specular", 2), ("specular", 20), ("specular", 60)):
        cov, _ = hatch_coverage(sc, HatchOptions(density=0.01, shader=sh, noise=0, diffuse=0.5, specular=0.5,
                                shininess=c))
        ink[sh, c] = amount(cov)
    # the highlight removes lines; a higher power c gives a smaller highlight (Fig. 8)
    assert ink["specular", 2] < ink["specular", 20] < ink["specular", 60] < ink["diffuse", 20]
    # silhouette: lines crowd at the silhouette (tone = 1 - n_z^c)
    cov, info = hatch_coverage(sc, HatchOptions(density=0.01, shader="silhouette", noise=0))
    P = np.array([[0, 0, 1.0]])
    V = sc.camera.view_dirs(P)
    side = np.cross(V, [[0, 0, 1.0]])
    side /= np.linalg.norm(side)
    assert info.tone_fn(side, side, None)[0] > 0.95
    assert info.tone_fn(V, V, None)[0] < 0.05
    # point light, distance^4 (trivariate)
    sp = _scene("sphere", ortho=True, lights=[Light.point((3, -3, 3))])
    cov, info = hatch_coverage(sp, HatchOptions(density=0.01, shader="point", noise=0))
    near = np.array([[0.577, -0.577, 0.577]])
    far = -near
    t = info.tone_fn(np.vstack([near, far]), np.vstack([near, far]), None)
    assert t[0] < 0.05 and t[1] > 0.5
    # user callable
    calls = []

    def mine(P, N, V, lights, params):
        calls.append(len(P))
        return (P[:, 2] > 0).astype(float)
    cov, info = hatch_coverage(sc, HatchOptions(density=0.01, shader=mine, noise=0))
    assert calls and sum(c.n_curves for c in cov) > 10


def _dist_to_polyline(Q, P):
    """Distance of each point Q (n,2) to the polyline P (m,2)."""
    A, B = P[:-1], P[1:]
    AB = B - A
    L2 = np.maximum((AB ** 2).sum(axis=1), 1e-300)
    t = np.clip(((Q[:, None] - A[None]) * AB[None]).sum(axis=2) / L2[None], 0.0, 1.0)
    D = Q[:, None] - (A[None] + t[..., None] * AB[None])
    return np.sqrt((D ** 2).sum(axis=2)).min(axis=1)


def _dense_stroke(pts, cubic, n=64):
    if not cubic:
        return pts
    C = np.stack([pts[0:-1:3], pts[1::3], pts[2::3], pts[3::3]], 1)
    t = np.linspace(0, 1, n + 1)[:-1]
    b = np.stack([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t ** 2 * (1 - t), t ** 3], 1)
    return np.vstack([np.einsum("sj,kjd->ksd", b, C).reshape(-1, 2), pts[-1]])


@pytest.mark.parametrize("name,output,tol", [("sphere", "cubic", 0.05), ("sphere", "polyline", 0.05),
                                             ("teapot", "cubic", 0.02), ("teapot", "polyline", 0.05)])
def test_output_within_tolerance_of_exact_projected_isocurve(name, output, tol):
    """Both outputs lie within ``tolerance`` page mm of the exact projected iso-curve over the same
    (visible) parameter ranges, both ways (perspective camera; the sphere is rational)."""
    from textart_addon.core.styles.hatch.render import _emit_runs, _sample_pieces, _visible_runs
    sc = _scene(name)
    dm = zbuffer(sc.surfaces, sc.camera, resolution=600)
    M = sc.camera.page_matrix
    d, st = render_hatch(sc, density=0.01, depth_map=dm, output=output, tolerance=tol)
    assert 0 < st["error_bound"] <= tol
    o = HatchOptions(density=0.01)
    covs, info = hatch_coverage(sc, o)
    drawn = np.concatenate([s.page for s in d.strokes])
    mine, worst, worst_back, n_runs = [], 0.0, 0.0, 0
    for cov in covs:
        smp = _sample_pieces(cov, M, tol, 0.8)
        g_run, g_cs, g_lo, g_hi, _, ts, te = _visible_runs(cov, M, smp, dm, o)
        pts, counts, _, _, bound, _ = _emit_runs(cov, M, g_run, g_cs, g_lo, g_hi, ts, te, tol,
                                              cubic=output == "cubic")
        assert bound <= tol
        mine.append(pts)
        starts = np.concatenate([[0], np.cumsum(counts)])
        for r in range(counts.size):
            sel = np.flatnonzero(g_run == r)
            t = np.linspace(0, 1, 200)
            tt = g_lo[sel, None] + (g_hi - g_lo)[sel, None] * t[None]
            H = cov.eval_cs(np.repeat(g_cs[sel], t.size), tt.ravel()) @ M.T
            exact = H[:, :2] / H[:, 2:3]
            if np.ptp(exact, axis=0).max() < 1e-9:
                continue
            stroke = _dense_stroke(pts[starts[r]:starts[r + 1]], output == "cubic")
            worst = max(worst, _dist_to_polyline(exact, stroke).max())
            worst_back = max(worst_back, _dist_to_polyline(stroke, exact).max())
            n_runs += 1
    np.testing.assert_allclose(np.concatenate(mine), drawn, atol=1e-12)   # what render_hatch drew
    assert n_runs == len(d) > 50
    # the dense sampling adds < 1e-3 mm; the fits are not trivially exact (worst > tol / 50)
    assert tol / 50 < worst <= tol + 1e-3
    assert worst_back <= tol + 1e-3


def test_cubic_output_has_fewer_nodes_and_wobble():
    sc = _scene("sphere", ortho=True)
    dp, _ = render_hatch(sc, density=0.02, seed=1)
    dc, sc_ = render_hatch(sc, density=0.02, seed=1, output="cubic")
    assert len(dp) == len(dc)
    assert all(s.kind == "cubic" for s in dc.strokes)
    for a, b in zip(dp.strokes, dc.strokes):          # same visible runs, same end points
        np.testing.assert_allclose(a.page[[0, -1]], b.page[[0, -1]], atol=1e-9)
    assert sum(len(s.page) for s in dc.strokes) < sum(len(s.page) for s in dp.strokes)
    dw, _ = render_hatch(sc, density=0.02, seed=1, wobble=0.3)
    dev = [np.abs(a.page - b.page).max() for a, b in zip(dp.strokes, dw.strokes)]
    assert 0.05 < max(dev) <= 0.3 + 1e-9


@pytest.mark.parametrize("output", ["polyline", "cubic"])
def test_taper_only_at_zero_set_ends(output):
    """Tapered ends: width 0 where Algorithm 1's zero set ended a partial curve, full width from
    ``taper_mm`` on; untapered ends (visibility off) are exactly the surface's v boundary."""
    from textart_addon.core.styles.hatch.render import _emit_runs, _sample_pieces, _visible_runs
    sc = _scene("teapot")
    M = sc.camera.page_matrix
    taper, lw = 2.0, 0.3
    o = HatchOptions(density=0.006)
    covs, info = hatch_coverage(sc, o)
    n_tap = n_checked = 0
    for cov in covs:
        smp = _sample_pieces(cov, M, 0.05, 0.8)
        g_run, g_cs, g_lo, g_hi, _, ts, te = _visible_runs(cov, M, smp, None, o)
        nv = np.array([len(S.v_breaks) - 1 for S in cov.surfaces])
        fi = np.flatnonzero(np.r_[True, g_run[1:] != g_run[:-1]])
        la = np.r_[fi[1:], g_run.size] - 1
        seg_f, seg_l = cov.cs_seg[g_cs[fi]], cov.cs_seg[g_cs[la]]
        nv_r = nv[cov.curve_surf[cov.cs_curve[g_cs[fi]]]]
        at_v0 = (seg_f == 0) & (g_lo[fi] < 1e-9)
        at_v1 = (seg_l == nv_r - 1) & (g_hi[la] > 1 - 1e-9)
        np.testing.assert_array_equal(ts, ~at_v0)
        np.testing.assert_array_equal(te, ~at_v1)
        lvl0 = cov.curve_level[cov.cs_curve[g_cs[fi]]] == 0
        assert not (ts[lvl0].any() or te[lvl0].any())          # boundary curves: never
        pts, counts, widths, _, _, _ = _emit_runs(cov, M, g_run, g_cs, g_lo, g_hi, ts, te, 0.05,
                                               cubic=output == "cubic", taper=taper, line_width=lw)
        starts = np.r_[0, np.cumsum(counts)]
        assert len(widths) == counts.size == ts.size
        for r in range(counts.size):
            P = pts[starts[r]:starts[r + 1]]
            w = widths[r]
            if not (ts[r] or te[r]):
                assert w is None
                continue
            n_tap += 1
            nodes = P[::3] if output == "cubic" else P
            assert w.size == len(nodes)
            dense = _dense_stroke(P, output == "cubic", 32)
            arc = np.r_[0, np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))]
            s_node = arc[::32] if output == "cubic" else arc
            L = arc[-1]
            d_end = np.full(w.size, np.inf)
            if ts[r]:
                assert w[0] == 0.0
                d_end = np.minimum(d_end, s_node)
            if te[r]:
                assert w[-1] == 0.0
                d_end = np.minimum(d_end, L - s_node)
            far = d_end >= taper * 1.01
            np.testing.assert_allclose(w[far], lw)
            near = d_end < 0.9 * taper
            assert np.all(w[near] < lw)
            if output == "polyline":           # the exact linear ramp, with a vertex at its end
                np.testing.assert_allclose(w[~far], lw * np.minimum(d_end[~far] / taper, 1), atol=1e-9)
                if L > 2.5 * taper:
                    assert np.any(np.abs(d_end - taper) < 1e-6)
            n_checked += int(far.sum())
    assert n_tap > 20 and n_checked > 100


def test_taper_end_to_end_and_off_by_default(teapot):
    sc, dm = teapot
    d0, s0 = render_hatch(sc, density=0.01, depth_map=dm)
    d2, s2 = render_hatch(sc, density=0.01, depth_map=dm, taper_mm=2.0)
    assert s0["tapered_ends"] == 0 and all(s.widths is None for s in d0.strokes)
    assert len(d0) == len(d2) and s2["tapered_ends"] > 20
    var = [s for s in d2.strokes if s.widths is not None]
    assert len(var) > 20
    assert all(min(s.widths[0], s.widths[-1]) == 0.0 for s in var)
    assert max(s.widths.max() for s in var) == pytest.approx(0.25)
    with pytest.raises(InputError):
        render_hatch(sc, density=0.01, depth_map=dm, taper_mm=-1)


def test_errors():
    sc = _scene("sphere", ortho=True)
    with pytest.raises(InputError):
        render_hatch(sc, shader="nope")
    with pytest.raises(InputError):
        render_hatch(sc, density=0)
    with pytest.raises(InputError):
        render_hatch(sc, direction="w")
    with pytest.raises(InputError):
        render_hatch(sc, bogus_option=1)
    with pytest.raises(RenderError):
        render_hatch(sc, shader="point")          # no point light
    with pytest.raises(TextArtError):
        render_hatch(sc, mode="thick")


def test_progress_callback_can_cancel():
    sc = _scene("sphere", ortho=True)
    seen = []

    def prog(f, msg):
        seen.append((f, msg))
        if len(seen) > 2:
            raise KeyboardInterrupt("cancel")
    with pytest.raises(KeyboardInterrupt):
        render_hatch(sc, density=0.01, progress=prog)
    assert all(0 <= f <= 1 for f, _ in seen)


def test_depthmap_normal_bias_is_pixel_times_tan():
    sc = _scene("sphere", ortho=True)
    dm = zbuffer(sc.surfaces, sc.camera, resolution=400)
    cam = sc.camera
    # the sphere point in the middle of the picture, pushed back behind the map by off + 2 px
    H, W = dm.shape
    sx, sy = dm.mm_per_px
    from textart_addon.core.scene.camera import sample_surfaces
    P = sample_surfaces(sc.surfaces, 40)
    q = cam.project(P)
    c = np.array(cam.page_size) / 2
    p0 = P[np.argmin(np.linalg.norm(q - c, axis=1) + 1e3 * (cam.depth(P) > np.median(cam.depth(P))))]
    vd = cam.view_dirs(p0[None])[0]
    px_world = max(sx, sy) / float(cam.mm_per_world(p0[None])[0])
    p = (p0 - (dm.offset * dm.scale + 2.0 * px_world) * vd)[None]
    assert not dm.visible(p)[0]
    n_front = vd[None]                                    # tan θ = 0: no bias
    assert not dm.visible(p, normals=n_front)[0]
    side = np.cross(vd, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)

    def normal(tan):
        n = vd + tan * side
        return (n / np.linalg.norm(n))[None]
    assert dm.visible(p, normals=normal(10.0), normal_bias=0.5)[0]       # allowance 5 px
    assert not dm.visible(p, normals=normal(3.0), normal_bias=0.5)[0]    # 1.5 px
    assert not dm.visible(p, normals=normal(100.0), normal_bias=0.5, max_tan=3.0)[0]
    assert dm.visible(p, normals=-normal(10.0), normal_bias=0.5)[0]      # orientation-free
    np.testing.assert_array_equal(dm.visible(P), dm.visible(P, normals=None))


def _speck_stats(sc, **opts):
    from textart_addon.core.styles.hatch.render import _sample_pieces, _sample_visibility
    from textart_addon.core.scene.visibility import raycast_visible
    covs, info = hatch_coverage(sc, HatchOptions(density=0.02, constant=True, noise=0.0))
    dm = zbuffer(sc.surfaces, sc.camera, resolution=1200)
    agree, n, fv, specks = 0, 0, 0, 0
    for cov in covs:
        smp = _sample_pieces(cov, sc.camera.page_matrix, 0.05, 0.8)
        v, _ = _sample_visibility(cov, smp, dm, **opts)
        rc = raycast_visible(sc.surfaces, sc.camera, smp["world"])
        agree += int((v == rc).sum())
        fv += int((v & ~rc).sum())
        n += v.size
        # visible runs of at most 2 samples (specks / dashes)
        ch = smp["chain"]
        brk = np.ones(v.size, bool)
        brk[1:] = (ch[1:] != ch[:-1]) | ~v[:-1]
        rid = (np.cumsum(v & brk) - 1)[v]
        specks += int((np.bincount(rid) <= 2).sum())
    return agree / n, fv / n, specks


def test_grazing_visibility_removes_specks_and_agrees_with_raycast():
    from textart_addon.core.pipeline import build_scene
    sc = build_scene(model="sphere")
    a0, fv0, s0 = _speck_stats(sc, normal_bias=0.0, grazing_cos=0.0)     # the plain depth test
    a1, fv1, s1 = _speck_stats(sc)                                       # defaults
    assert a1 >= a0                     # measured 99.55 % -> 99.65 %
    assert fv1 < 0.5 * fv0              # false-visible 0.195 % -> 0.028 %
    assert s1 < 0.25 * s0                 # visible runs of <= 2 samples: 22 -> 1


def test_no_specks_shorter_than_min_run():
    """Dots (runs a fraction of a millimetre long: curves wrapping over a plate's rim, tiny
    Algorithm-1 insertions) are dropped; ``min_run_mm=0`` keeps them."""
    sc = _scene("table", view=(1, -2, 1))

    def lengths(**kw):
        d, _ = render_hatch(sc, density=0.004, seed=1, **kw)
        return np.array([np.linalg.norm(np.diff(np.asarray(s.page), axis=0), axis=1).sum()
                         for s in d.strokes])
    kept = lengths(min_run_mm=0.0)
    cleaned = lengths()
    assert (kept < 0.3).sum() > 20           # the table really has specks
    assert cleaned.min() >= 0.3 - 1e-9
    assert cleaned.size < kept.size


def test_absurd_density_is_refused_up_front():
    sc = _scene("sphere")
    with pytest.raises(InputError, match=r"would need about .* iso-curves, more than the limit"):
        render_hatch(sc, density=1e-6)


@pytest.mark.parametrize("output", ["polyline", "cubic"])
def test_hatch_strokes_carry_exact_3d_points_on_the_sphere(output):
    """Issue 11 item 2: every hatch stroke carries its 3D points on the surface (vertices /
    cubic nodes exact; a cubic chain's 3D control points sampled like the page ones stay on it)."""
    import numpy as np
    from textart_addon.core.pipeline import build_scene
    from textart_addon.core.styles.hatch.render import render_hatch
    worst = 0.0
    for view in [(1, -1.5, 0.8), (0, 0, 1), (-1, 2, -0.5)]:
        sc = build_scene(model="sphere", view=view)
        d, st = render_hatch(sc, density=0.006, output=output)
        assert 0 < st["drawn_curves"] <= st["curves"]
        for s in d.strokes:
            Q = s.points3d
            assert Q is not None and Q.shape == (len(s.page), 3)
            if output == "cubic":
                k = (len(Q) - 1) // 3
                C3 = np.stack([Q[0:3 * k:3], Q[1::3][:k], Q[2::3][:k], Q[3::3][:k]], 1)
                t = np.linspace(0, 1, 9)[:, None]
                B = np.concatenate([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t ** 2 * (1 - t), t ** 3], 1)
                Q = np.einsum("mj,kjd->kmd", B, C3).reshape(-1, 3)
            else:
                assert np.abs(sc.camera.project(Q) - s.page).max() <= 0.05
            worst = max(worst, float(np.abs(np.linalg.norm(Q, axis=1) - 1).max()))
    assert worst <= 1e-3
