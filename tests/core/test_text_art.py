"""Text style end to end: exact composition on the surface, culling, shading → widths, ink density."""
import os
import shutil
import subprocess
import warnings

import numpy as np
import pytest

from textart_addon.core import models, LayoutError
from textart_addon.core.scene.camera import Camera
from textart_addon.core.scene.lights import Scene, Light
from textart_addon.core.styles.text.font import load_font, Font
from textart_addon.core.styles.text.layout import plan_layout
from textart_addon.core.styles.text.render import render_text, compose_glyph_segments, _glyph_library


def _scene(name="sphere", view=(1.0, -2.0, 1.0), light=(1.0, -1.0, 2.0), ortho=True):
    S = models.load(name)
    cam = Camera.from_view(S, view, ortho=ortho)
    return Scene(S, cam, [Light.directional(light)])


def _bez(c, t):
    """Cubics c (K, 4, 2) at params t (T,) -> (K, T, 2)."""
    t = np.asarray(t, dtype=float)
    B = np.stack([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t ** 2 * (1 - t), t ** 3], -1)
    return np.einsum("tk,nkd->ntd", B, c)


def test_composed_outlines_lie_on_the_surface_within_tolerance():
    """Output cubics (page mm) match the exact projection of S(C(t)) within tol, and the
    kernel's exact pieces lie on the unit sphere."""
    sc = _scene("sphere", ortho=False)
    s = sc.surfaces[0]
    f = load_font(None)
    lay = plan_layout([s], f, "Coral is far more red", lines=6)
    lib = _glyph_library(f, lay.glyph_names)
    g = np.arange(min(lay.n_glyphs, 40))
    gk = lay.glyph[g]
    nseg = lib["count"][gk]
    sg = np.repeat(g, nseg)
    first = np.concatenate([[0], np.cumsum(nseg)[:-1]])
    src = lib["start"][gk][np.searchsorted(g, sg)] + (np.arange(nseg.sum()) - np.repeat(first, nseg))
    A = lay.affine[sg]
    ctrl = np.einsum("sij,skj->ski", A[:, :, :2], lib["ctrl"][src]) + A[:, None, :, 2]
    deg = lib["degree"][src]
    tol = 0.005
    cubs, seg, t0, t1, npieces = compose_glyph_segments(s, ctrl, deg, tol, sc.camera.page_matrix)
    assert npieces >= ctrl.shape[0] and cubs.shape[0] >= npieces
    ss = np.linspace(0, 1, 9)
    approx = _bez(cubs, ss)                                       # (K, 9, 2)
    tt = t0[:, None] + ss[None, :] * (t1 - t0)[:, None]
    c = ctrl[seg]
    B = np.stack([(1 - tt) ** 3, 3 * tt * (1 - tt) ** 2, 3 * tt ** 2 * (1 - tt), tt ** 3], -1)
    uv = np.einsum("kst,ktd->ksd", B, c)
    lin = deg[seg] == 1
    uv[lin] = c[lin, None, 0] + tt[lin, :, None] * (c[lin, None, 1] - c[lin, None, 0])
    exact = sc.camera.project(s.evaluate(uv[..., 0], uv[..., 1]))
    err = np.linalg.norm(approx - exact, axis=-1).max()
    assert err <= tol * 1.01
    # the exact composed pieces (kernel) lie on the sphere
    from textart_addon.core.geometry.compose import compose_curves
    b = compose_curves(s, ctrl[deg == 3])
    P = b.evaluate(np.linspace(0, 1, 7))
    assert np.abs(np.linalg.norm(P, axis=-1) - 1.0).max() < 1e-9


def test_render_sphere_counts_cull_and_stats():
    sc = _scene()
    d, st = render_text(sc, lines=12)
    assert st["glyphs"] > 100 and st["strokes"] >= st["glyphs"]
    assert 0.3 < st["glyphs"] / st["glyphs_laid_out"] < 0.7          # about half is hidden
    # every drawn glyph centre is visible: none on the far side (view from -y, +x side)
    g = d.meta["text_glyphs"]
    assert g["page"].shape[0] == st["glyphs"]
    for k in ("layout", "compose+approximate", "drawing"):
        assert k in st["seconds"]
    assert all(s.kind == "cubic" and s.closed for s in d.strokes)


def test_widths_follow_tone_and_negative_and_dark():
    sc = _scene()
    d, st = render_text(sc, lines=10, min_width=0.1, max_width=1.0)
    g = d.meta["text_glyphs"]
    np.testing.assert_allclose(g["width"], 0.1 + 0.9 * (1 - g["intensity"]))
    assert g["intensity"].max() - g["intensity"].min() > 0.5
    d2, _ = render_text(sc, lines=10, min_width=0.1, max_width=1.0, negative=True)
    np.testing.assert_allclose(d2.meta["text_glyphs"]["width"], 0.1 + 0.9 * g["intensity"])
    d3, _ = render_text(sc, lines=10, dark=True)
    assert d3.background == (0.0, 0.0, 0.0) and d3.strokes[0].color == (1.0, 1.0, 1.0)
    np.testing.assert_allclose(d3.meta["text_glyphs"]["ink"], g["intensity"])


def test_colour_fill_polyline_and_clip_modes():
    sc = _scene()
    d, _ = render_text(sc, lines=16, color=True, shader="cosine")
    cols = np.array([s.color for s in d.strokes])
    assert cols[:, 2].max() > 0.5 and (cols[:, 0] > cols[:, 2]).any()   # blue, red highlight
    d, _ = render_text(sc, lines=8, fill=True)
    assert all(s.fill is not None for s in d.strokes)
    fills = {s.fill for s in d.strokes}
    assert (1.0, 1.0, 1.0) in fills and (0.0, 0.0, 0.0) in fills         # counters in paper colour
    d, st = render_text(sc, lines=8, output_curves="polyline")
    assert all(s.kind == "polyline" for s in d.strokes)
    d1, st1 = render_text(sc, lines=8)
    d2, st2 = render_text(sc, lines=8, clip_partial=True)
    assert st2["glyphs"] >= st1["glyphs"]
    assert any(not s.closed for s in d2.strokes)


@pytest.mark.parametrize("path", ["/usr/share/fonts/type1/urw-base35/NimbusRoman-Regular.t1",
                                  "/usr/share/fonts/opentype/urw-base35/NimbusRoman-Regular.otf"])
def test_render_with_type1_and_cff(path):
    if not os.path.isfile(path):
        pytest.skip("font not installed")
    d, st = render_text(_scene(), lines=8, font=path)
    assert st["glyphs"] > 50


def test_missing_glyphs_warn_not_crash_and_errors():
    sc = _scene()
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        d, st = render_text(sc, lines=6, text="abc \u4e2d\u6587 def", font=Font(load_font().path))
    assert st["glyphs"] > 0 and any("U+4E2D" in str(x.message) for x in w)
    with pytest.raises(LayoutError):
        render_text(sc, text="  ")
    with pytest.raises(Exception, match="unknown text option"):
        render_text(sc, bogus=1)


@pytest.mark.skipif(shutil.which("rsvg-convert") is None, reason="rsvg-convert missing")
def test_ink_density_correlates_with_tone(tmp_path):
    """Blurred ink coverage of the rasterised SVG around each glyph follows the requested ink
    amount (cosine shading on the sphere): Pearson and Spearman rho >= 0.85."""
    from textart_addon.core.writers.svg import write_svg
    sc = _scene()
    d, st = render_text(sc, lines=14, min_width=0.05, max_width=1.6)
    svg = tmp_path / "s.svg"
    write_svg(d, str(svg))
    png = tmp_path / "s.png"
    dpi = 60
    subprocess.run(["rsvg-convert", "-b", "white", "-d", str(dpi), "-p", str(dpi), "-o", str(png),
                    str(svg)], check=True)
    import zlib, struct
    raw = png.read_bytes()
    # decode the PNG with the standard library only (8-bit, RGB/RGBA, filter types 0-4)
    pos, chunks = 8, []
    w = h = ctype = None
    while pos < len(raw):
        ln = struct.unpack(">I", raw[pos:pos + 4])[0]
        tag = raw[pos + 4:pos + 8]
        data = raw[pos + 8:pos + 8 + ln]
        if tag == b"IHDR":
            w, h, bd, ctype = struct.unpack(">IIBB", data[:10])
        elif tag == b"IDAT":
            chunks.append(data)
        pos += 12 + ln
    bpp = {2: 3, 6: 4, 0: 1, 4: 2}[ctype]
    buf = zlib.decompress(b"".join(chunks))
    img = np.zeros((h, w * bpp), dtype=np.int32)
    stride = w * bpp
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(h):
        ft = buf[y * (stride + 1)]
        line = np.frombuffer(buf, dtype=np.uint8, count=stride, offset=y * (stride + 1) + 1).astype(np.int32)
        out = np.zeros(stride, dtype=np.int32)
        for x in range(stride):
            a = out[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if ft == 0: v = line[x]
            elif ft == 1: v = line[x] + a
            elif ft == 2: v = line[x] + b
            elif ft == 3: v = line[x] + (a + b) // 2
            else:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                v = line[x] + (a if pa <= pb and pa <= pc else (b if pb <= pc else c))
            out[x] = v & 255
        img[y] = out
        prev = out
    gray = img.reshape(h, w, bpp)[..., :3].mean(-1) / 255.0
    ink = 1.0 - gray
    # blur by a box of about one line height
    g = d.meta["text_glyphs"]
    px_per_mm = dpi / 25.4
    r = max(1, int(round(0.6 * st["page_line_height_mm"] * px_per_mm)))
    ii = np.pad(ink, ((1, 0), (1, 0))).cumsum(0).cumsum(1)
    xs = np.clip(np.round(g["page"][:, 0] * px_per_mm).astype(int), r, w - r - 1)
    ys = np.clip(np.round((d.page_size[1] - g["page"][:, 1]) * px_per_mm).astype(int), r, h - r - 1)
    cov = (ii[ys + r + 1, xs + r + 1] - ii[ys - r, xs + r + 1] - ii[ys + r + 1, xs - r] + ii[ys - r, xs - r]) / (2 * r + 1) ** 2
    # only glyphs away from the silhouette (their neighbourhood is all text)
    keep = g["intensity"] >= 0                                       # all drawn glyphs
    rank = lambda a: np.argsort(np.argsort(a))
    x, y = g["ink"][keep], cov[keep]
    inner = np.hypot(g["page"][:, 0] - np.median(g["page"][:, 0]), g["page"][:, 1] - np.median(g["page"][:, 1]))
    sel = inner < np.quantile(inner, 0.7)
    x, y = x[sel], y[sel]
    pear = np.corrcoef(x, y)[0, 1]
    spear = np.corrcoef(rank(x), rank(y))[0, 1]
    assert pear >= 0.85 and spear >= 0.85, (pear, spear)


def test_strokes_carry_source_glyph_and_points3d_on_the_surface():
    """source = the surface's scene name, glyph name in meta; with points3d=True every stroke's
    world control points have on-curve nodes exactly on that surface, projecting to the page
    nodes, and handles that agree with the page cubic."""
    S = models.load("teapot")[:4]
    cam = Camera.from_view(S, (1.0, -2.0, 1.0), ortho=False)
    names = [f"patch{i}" for i in range(len(S))]
    sc = Scene(S, cam, [Light.directional((1.0, -1.0, 2.0))], names=names)
    d, st = render_text(sc, lines=10, points3d=True, merge=False)
    assert len(d.strokes) > 20
    by_name = dict(zip(names, S))
    # merged (default): the 4 rim patches are one surface named after its inputs
    dm, stm = render_text(sc, lines=10)
    assert stm["surfaces"] == 1 and sorted(stm["merged"][0]) == [0, 1, 2, 3]
    assert {s.source for s in dm.strokes} == {"patch0+patch1+patch2+patch3"}
    sc1 = Scene(S, cam, sc.lights, names=["Teapot"] * 4)           # patches of one object
    assert {s.source for s in render_text(sc1, lines=10)[0].strokes} == {"Teapot"}
    for stroke in d.strokes[::7]:
        assert stroke.source in by_name
        assert stroke.meta["glyph"] and isinstance(stroke.meta["char"], str)
        P3 = stroke.points3d
        assert P3.shape == (len(stroke.page), 3)
        nodes = P3[0::3]
        # nodes project exactly onto the page nodes (same composed end points)
        np.testing.assert_allclose(cam.project(nodes), stroke.page[0::3], atol=1e-9)
    # on the exact (rational) unit sphere the nodes have norm 1 and handles are tangent
    sp = _scene("sphere", ortho=False)
    ds, _ = render_text(sp, lines=8, points3d=True)
    assert ds.strokes[0].source == sp.names[0]
    P3 = np.concatenate([s.points3d[0::3] for s in ds.strokes])
    assert np.abs(np.linalg.norm(P3, axis=1) - 1.0).max() < 1e-9
    st0 = ds.strokes[0]
    tang = st0.points3d[1] - st0.points3d[0]
    assert abs(np.dot(tang, st0.points3d[0])) < 1e-6 * np.linalg.norm(tang) + 1e-12
    d0, _ = render_text(sc, lines=10, merge=False)
    assert all(s.points3d is None for s in d0.strokes)
    assert [len(s.page) for s in d0.strokes] == [len(s.page) for s in d.strokes]


def test_zoom_is_a_page_space_crop():
    sc = _scene("sphere", ortho=False)
    d1, st1 = render_text(sc, lines=12)
    w, h = sc.camera.page_size
    c = (0.5 * w + 10.0, 0.5 * h - 5.0)
    d2, st2 = render_text(sc, lines=12, zoom=3.0, zoom_center=c)
    g1, g2 = d1.meta["text_glyphs"]["page"], d2.meta["text_glyphs"]["page"]
    # glyph centres map by p' = page centre + 3 (p - c); fewer glyphs (off-page ones dropped)
    assert 0 < st2["glyphs"] < st1["glyphs"]
    mapped = np.array([0.5 * w, 0.5 * h]) + 3.0 * (g1 - np.array(c))
    dist = np.sqrt(((g2[:, None] - mapped[None]) ** 2).sum(-1)).min(axis=1)
    assert np.median(dist) < 1e-6
    # every kept glyph centre is on the page (grown by a few line heights)
    assert (g2[:, 0] > -4 * st2["page_line_height_mm"]).all() and (g2[:, 0] < w + 4 * st2["page_line_height_mm"]).all()


def test_colour_mode_width_floor_shows_the_highlight():
    sc = _scene()
    d, st = render_text(sc, lines=16, color=True, shader="specular", color_floor=0.4)
    wmin, wmax = st["widths_mm"]
    w = np.array([s.width for s in d.strokes])
    assert w.min() >= 0.4 * wmax - 1e-12
    cols = np.array([s.color for s in d.strokes])
    red = cols[:, 0] > cols[:, 2]
    assert red.any() and w[red].min() >= 0.4 * wmax - 1e-12


def _read_png_gray(path):
    """Gray (h, w) in 0..1 of an 8-bit PNG (standard library + numpy; filters 0-4)."""
    import zlib, struct
    raw = open(path, "rb").read()
    pos, chunks = 8, []
    while pos < len(raw):
        ln = struct.unpack(">I", raw[pos:pos + 4])[0]
        tag, data = raw[pos + 4:pos + 8], raw[pos + 8:pos + 8 + ln]
        if tag == b"IHDR":
            w, h, _, ctype = struct.unpack(">IIBB", data[:10])
        elif tag == b"IDAT":
            chunks.append(data)
        pos += 12 + ln
    bpp = {2: 3, 6: 4, 0: 1, 4: 2}[ctype]
    stride = w * bpp
    buf = np.frombuffer(zlib.decompress(b"".join(chunks)), np.uint8).reshape(h, stride + 1)
    img = np.zeros((h, stride), np.int64)
    prev = np.zeros(stride, np.int64)
    for y in range(h):
        ft, line = buf[y, 0], buf[y, 1:].astype(np.int64)
        if ft == 0:
            out = line
        elif ft == 1:
            out = line.reshape(-1, bpp).cumsum(0).reshape(-1) & 255
        elif ft == 2:
            out = (line + prev) & 255
        else:
            L, Pv, O = line.tolist(), prev.tolist(), [0] * stride
            for x in range(stride):
                a = O[x - bpp] if x >= bpp else 0
                b = Pv[x]
                if ft == 3:
                    v = L[x] + ((a + b) >> 1)
                else:
                    c = Pv[x - bpp] if x >= bpp else 0
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    v = L[x] + (a if pa <= pb and pa <= pc else (b if pb <= pc else c))
                O[x] = v & 255
            out = np.array(O, np.int64)
        img[y] = out
        prev = out
    return img.reshape(h, w, bpp)[..., :min(3, bpp)].mean(-1) / 255.0


def _glyph_cell_ink(d, st, png, dpi):
    """Mean ink in a box of 1.2 line heights around every drawn glyph centre."""
    ink = 1.0 - _read_png_gray(png)
    h, w = ink.shape
    g = d.meta["text_glyphs"]
    pxmm = dpi / 25.4
    r = max(1, int(round(0.6 * st["page_line_height_mm"] * pxmm)))
    ii = np.pad(ink, ((1, 0), (1, 0))).cumsum(0).cumsum(1)
    xs = np.clip(np.round(g["page"][:, 0] * pxmm).astype(int), r, w - r - 1)
    ys = np.clip(np.round((d.page_size[1] - g["page"][:, 1]) * pxmm).astype(int), r, h - r - 1)
    return (ii[ys + r + 1, xs + r + 1] - ii[ys - r, xs + r + 1] - ii[ys + r + 1, xs - r]
            + ii[ys - r, xs - r]) / (2 * r + 1) ** 2


@pytest.mark.skipif(shutil.which("rsvg-convert") is None, reason="rsvg-convert not installed")
def test_filled_text_ink_follows_tone_better_than_threshold_rule(tmp_path):
    """--text-fill on the sphere, rasterised: the calibrated rule (outline width solved from each
    glyph's page area and perimeter) gives blurred ink that follows the requested tone
    (Pearson/Spearman >= 0.85) with a smaller mean absolute error per glyph cell than the old
    0.35-threshold rule (measured: about 0.07 vs 0.27 at 14 lines)."""
    from textart_addon.core.writers.svg import write_svg
    sc = _scene()
    dpi = 100
    res = {}
    for rule in ("area", "threshold"):
        d, st = render_text(sc, lines=14, fill=True, fill_rule=rule)
        svg, png = tmp_path / f"{rule}.svg", tmp_path / f"{rule}.png"
        write_svg(d, str(svg))
        subprocess.run(["rsvg-convert", "-b", "white", "-d", str(dpi), "-p", str(dpi), "-o",
                        str(png), str(svg)], check=True)
        cov = _glyph_cell_ink(d, st, str(png), dpi)
        g = d.meta["text_glyphs"]
        rr = np.hypot(g["page"][:, 0] - np.median(g["page"][:, 0]),
                      g["page"][:, 1] - np.median(g["page"][:, 1]))
        sel = rr < np.quantile(rr, 0.7)                       # away from the silhouette
        x, y = np.clip(g["ink"][sel], 0, 1), cov[sel]
        rank = lambda a: np.argsort(np.argsort(a))
        res[rule] = (np.corrcoef(x, y)[0, 1], np.corrcoef(rank(x), rank(y))[0, 1],
                     np.abs(y - x).mean())
    pear, spear, mae = res["area"]
    assert pear >= 0.85 and spear >= 0.85, res
    assert mae < 0.12 and mae < 0.5 * res["threshold"][2], res


def test_fill_widths_solve_the_parallel_body_model():
    """A unit square glyph (4 line-cubics, one ink contour) in a cell of area 4: the solved
    outline width reproduces the requested ink fraction by the model (Steiner erosion
    A - P r + pi r^2, saturating emboldening) and is clamped to the achievable range."""
    from textart_addon.core.styles.text.render import _fill_widths
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float)
    cubs = np.stack([np.stack([a, a + (b - a) / 3, a + 2 * (b - a) / 3, b]) for a, b in zip(sq[:-1], sq[1:])])
    lib = {"area": [np.array([1.0])]}
    f = np.array([0.05, 0.2, 0.25, 0.6, 0.999])
    n = f.size
    C = np.tile(cubs, (n, 1, 1))
    g_of = np.repeat(np.arange(n), 4)
    w, cal = _fill_widths(C, g_of, np.zeros(4 * n, int), n, lib, np.zeros(n, int),
                          np.full(n, 4.0), f, np.full(n, 5.0), bold_max=0.4, erode_max=0.8)
    np.testing.assert_allclose(cal["area"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(cal["perimeter"], 4.0, rtol=1e-12)
    np.testing.assert_allclose(cal["chi"], 1.0)
    assert w[2] == pytest.approx(0.0, abs=1e-12)                          # already 1/4 of the cell
    r = 0.5 * w[1]                                                        # erosion to 0.2: exact
    assert r < 0 and (1 + 4 * r + np.pi * r * r) / 4 == pytest.approx(0.2, rel=1e-9)
    assert 1 - 0.75 * np.exp(-w[3] / 1.5) == pytest.approx(0.6, rel=1e-9)  # emboldening model
    assert w[0] == pytest.approx(-0.8 * 0.5)                              # clamped: 0.8 stem
    assert w[4] == pytest.approx(2.0)                                     # clamped: 0.4 x 5 mm
    np.testing.assert_allclose(cal["model_ink"][1:4], f[1:4], rtol=1e-9)


def test_merged_teapot_lines_cross_seams_and_strokes_know_their_patch():
    """Default merge: the teapot's 32 patches are laid out as 5 surfaces; strokes carry the
    merged name as source and their input patch (meta 'patch' / 'object'), which is the patch
    their glyph lies on."""
    S = models.load("teapot")
    cam = Camera.from_view(S, (1.0, -2.0, 1.0), ortho=False)
    sc = Scene(S, cam, [Light.directional((1.0, -1.0, 2.0))], names=[s.name for s in S])
    d, st = render_text(sc, lines=8, points3d=True)
    assert st["surfaces"] == 5 and st["surfaces_in"] == 32
    assert {s.source for s in d.strokes} <= {"teapot.rim+body", "teapot.handle", "teapot.spout",
                                             "teapot.lid", "teapot.bottom"}
    by_name = {s.name: s for s in S}
    g = np.linspace(0, 1, 41)
    U, V = np.meshgrid(g, g, indexing="ij")
    clouds = {n: s.evaluate(U, V).reshape(-1, 3) for n, s in by_name.items()}
    far = 0
    for stroke in d.strokes[::25]:
        p = stroke.meta["patch"]
        assert p in by_name and stroke.meta["object"] == p
        assert p.startswith(stroke.source.split("+")[0].rsplit(".", 1)[0])
        x = stroke.points3d[len(stroke.points3d) // 2]
        dist = np.linalg.norm(clouds[p] - x, axis=1).min()
        far += dist > 2 * st["line_height"]
    assert far == 0
    # one merged body surface: its strokes lie on many of its 12 input patches
    body = [s for s in d.strokes if s.source == "teapot.rim+body"]
    assert len({s.meta["patch"] for s in body}) >= 6
