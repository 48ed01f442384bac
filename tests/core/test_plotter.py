"""Plotter mode (core/plotter, vpype): pen passes, vpype read-back, HPGL / G-code syntax, travel,
tone of the plotted raster."""
import json
import re
import subprocess
import sys

import numpy as np
import pytest

vp = pytest.importorskip("vpype")
shapely = pytest.importorskip("shapely")

from textart_addon.core import models
from textart_addon.core.drawing import Drawing
from textart_addon.core.plotter import PlotterOptions, plot, write_plot
from textart_addon.core.plotter import passes as ps
from textart_addon.core.plotter.machine import PX_PER_MM
from textart_addon.core.scene.camera import Camera
from textart_addon.core.scene.lights import Light, Scene
from textart_addon.core.styles.text.render import render_text
from textart_addon.core.styles.hatch.render import render_hatch, hatch_coverage
from textart_addon.core.options import HatchOptions


def _sphere(view=(0, -1, 0.3), light=(-1, -0.6, 0.8)):
    S = models.load("sphere")
    return Scene(S, Camera.from_view(S, view, ortho=True), [Light.directional(light)])


# ---------------------------------------------------------------------------- geometry
def test_offsets_cover_the_stroke_band_exactly():
    """A 1 mm stroke with a 0.3 mm pen: ceil(1/0.3) = 4 passes; their ink (pen-wide buffers)
    is the stroke's band within the tolerance, never wider."""
    t = np.linspace(0, np.pi, 60)
    line = np.stack([20 * t, 5 * np.sin(t)], 1)
    assert len(ps.offset_distances(1.0, 0.3)) == 4
    L, own = ps.constant_passes([line], [False], np.array([1.0]), 0.3, 0.005)
    ink = shapely.union_all([shapely.buffer(shapely.linestrings(P), 0.15, quad_segs=16) for P in L])
    band = shapely.buffer(shapely.linestrings(line), 0.5, quad_segs=16)
    assert shapely.area(shapely.difference(ink, band)) < 0.002 * shapely.area(band)
    assert shapely.area(shapely.difference(band, ink)) < 0.002 * shapely.area(band)
    # every pass is simple (no self-crossing) and at most w/2 - pen/2 from the centreline
    cl = shapely.linestrings(line)
    for P in L:
        g = shapely.linestrings(P)
        assert shapely.is_simple(g)
        assert shapely.hausdorff_distance(g, cl) <= 0.35 + 0.01


def test_closed_contour_offsets_are_both_sides():
    th = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    ring = np.stack([10 + 3 * np.cos(th), 10 + 3 * np.sin(th)], 1)
    L, _ = ps.constant_passes([ring], [True], np.array([0.6]), 0.3, 0.005)
    r = sorted(float(np.mean(np.hypot(P[:, 0] - 10, P[:, 1] - 10))) for P in L)
    assert len(L) == 2 and abs(r[0] - 2.85) < 0.01 and abs(r[1] - 3.15) < 0.01


def test_filled_glyph_is_even_odd_with_a_hole_and_concentric_passes():
    """An 'o' (outer and counter contours) fills as one region with a hole: no pass inside the
    counter; concentric passes every pen width."""
    th = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    outer = np.stack([4 * np.cos(th), 4 * np.sin(th)], 1)
    inner = np.stack([2 * np.cos(th), 2 * np.sin(th)], 1)[::-1]
    reg = ps.evenodd_region([outer, inner])
    assert abs(shapely.area(reg) - np.pi * (16 - 4)) < 0.1
    L, _ = ps.fill_passes(np.array([reg], dtype=object), 0.25, 0.005)
    radii = np.concatenate([np.hypot(P[:, 0], P[:, 1]) for P in L])
    assert radii.min() > 2.0 + 0.1 and radii.max() < 4.0 - 0.1
    assert 2 * 4 - 2 <= len(L) <= 2 * 4 + 2          # (4 - 2) / 0.25 = 8 rings in all
    Lh, _ = ps.fill_passes(np.array([reg], dtype=object), 0.25, 0.005, mode="hatch")
    rh = np.concatenate([np.hypot(P[:, 0], P[:, 1]) for P in Lh])
    assert rh.min() > 2.0 + 0.1 and len(Lh) > 20


def test_flatten_many_is_flatten_of_each():
    """The batched flattening gives exactly the per-stroke polylines (cubic chains of several
    segments, short chains, polylines), every chord within the tolerance of its cubic."""
    rng = np.random.default_rng(5)
    pages = [rng.normal(0, 20, (3 * k + 1, 2)) for k in (1, 2, 5, 9)] + [rng.normal(0, 5, (3, 2)),
                                                                         rng.normal(0, 5, (7, 2))]
    cubic = [True, True, True, True, True, False]
    many = ps.flatten_many(pages, cubic, 0.01)
    for P, c, M in zip(pages, cubic, many):
        one = ps.flatten(P, c, 0.01)
        assert M.shape == one.shape and np.array_equal(M, one)
        assert np.array_equal(M[0], P[0]) and np.array_equal(M[-1], P[-1])
    C = pages[0]                                       # one cubic: dense samples vs the chords
    t = np.linspace(0, 1, 2001)[:, None]
    B = (1 - t) ** 3 * C[0] + 3 * t * (1 - t) ** 2 * C[1] + 3 * t ** 2 * (1 - t) * C[2] + t ** 3 * C[3]
    assert len(many[0]) > 10
    assert float(np.max(shapely.distance(shapely.points(B), shapely.linestrings(many[0])))) <= 0.01 + 1e-9


# ---------------------------------------------------------------------------- files
@pytest.fixture(scope="module")
def sphere_text():
    d, st = render_text(_sphere(), lines=14)       # widths 0.13 .. 1.5 mm (of the line height)
    return d, st


def _readback(path):
    doc = vp.read_multilayer_svg(str(path), quantization=0.1)
    return doc


def _check_svg(path, page, n_layers):
    doc = _readback(path)
    assert len(doc.layers) == n_layers
    text = open(path, encoding="utf-8").read()
    # only polylines / polygons / lines, every group unfilled
    tags = set(re.findall(r"<(\w+)[ >/]", text)) - {"svg", "metadata", "defs", "g", "rdf", "cc"}
    assert tags <= {"polyline", "polygon", "line", "RDF", "Work", "format", "source"}, tags
    assert re.findall(r'fill="([^"]*)"', text) and set(re.findall(r'fill="([^"]*)"', text)) == {"none"}
    x0, y0, x1, y1 = doc.bounds()
    W, H = page[0] * PX_PER_MM, page[1] * PX_PER_MM
    assert x0 >= -1e-6 and y0 >= -1e-6 and x1 <= W + 1e-6 and y1 <= H + 1e-6
    labels = re.findall(r'inkscape:label="([^"]*)"', text)
    assert all(re.match(r"^\d+ pen [0-9.]+mm", s) for s in labels), labels
    return doc


HPGL_CMD = re.compile(r"^(IN|DF|PS\d+|SP\d+|VS\d+|PU(-?\d+,-?\d+)?|PD(-?\d+,-?\d+(,-?\d+,-?\d+)*)?|PA|PR)$")


def _check_hpgl(path):
    text = open(path, encoding="ascii").read().strip()
    cmds = [c for c in text.split(";") if c]
    bad = [c for c in cmds if not HPGL_CMD.match(c)]
    assert not bad, bad[:3]
    assert cmds[:2] == ["IN", "DF"] and any(c.startswith("PD") for c in cmds)
    assert any(c.startswith("SP") for c in cmds)
    return cmds


GCODE = re.compile(r"^(G2[01]|G17|G9[01]|M2|G0[01] X-?\d+\.\d{4} Y-?\d+\.\d{4})$")


def _check_gcode(path, page):
    lines = open(path, encoding="ascii").read().strip().splitlines()
    bad = [l for l in lines if not GCODE.match(l)]
    assert not bad, bad[:3]
    assert lines[0] == "G21" and lines[-1] == "M2"
    xy = np.array([[float(v) for v in re.findall(r"[XY](-?\d+\.\d+)", l)] for l in lines if l.startswith("G0")])
    assert xy[:, 0].min() >= -1e-3 and xy[:, 0].max() <= page[0] + 1e-3
    assert xy[:, 1].min() >= -1e-3 and xy[:, 1].max() <= page[1] + 1e-3
    return xy


def test_files_read_back_with_expected_layers(sphere_text, tmp_path):
    d, _ = sphere_text
    r = plot(d, PlotterOptions(pens=(0.2, 0.5)))
    assert len(r.layers) == 2
    files = write_plot(r, svg=tmp_path / "a.svg", hpgl=tmp_path / "a.hpgl", gcode=tmp_path / "a.gcode")
    assert len(files) == 3
    doc = _check_svg(tmp_path / "a.svg", d.page_size, 2)
    # pen widths on the layers (vpype's vp_pen_width, in px)
    pw = sorted(round(float(doc.layers[k].property("vp_pen_width")) / PX_PER_MM, 3) for k in doc.layers)
    assert pw == [0.2, 0.5]
    _check_hpgl(tmp_path / "a.hpgl")
    _check_gcode(tmp_path / "a.gcode", d.page_size)
    # one file per pen
    r2 = plot(d, PlotterOptions(pens=(0.2, 0.5), split=True))
    files = write_plot(r2, svg=tmp_path / "b.svg", hpgl=tmp_path / "b.hpgl")
    assert sorted(p.rsplit("/", 1)[-1] for p in map(str, files)) == ["b_pen1.hpgl", "b_pen1.svg", "b_pen2.hpgl", "b_pen2.svg"]
    for k in (1, 2):
        _check_svg(tmp_path / f"b_pen{k}.svg", d.page_size, 1)


def test_filled_and_colour_text_have_no_fills_and_colour_layers(tmp_path):
    sc = _sphere()
    d, _ = render_text(sc, lines=10, fill=True)
    assert any(s.fill == (1.0, 1.0, 1.0) for s in d.strokes)        # white counters in the drawing
    r = plot(d, PlotterOptions(pens=(0.15,)))
    assert r.stats["glyph_regions"] > 50
    write_plot(r, svg=tmp_path / "f.svg")
    _check_svg(tmp_path / "f.svg", d.page_size, 1)
    dc, _ = render_text(sc, lines=10, color=True)
    rc = plot(dc, PlotterOptions(pens=(0.2,), colors=3))
    write_plot(rc, svg=tmp_path / "c.svg")
    doc = _check_svg(tmp_path / "c.svg", dc.page_size, len(rc.layers))
    assert 2 <= len(rc.layers) <= 3
    assert len({str(doc.layers[k].property("vp_color")) for k in doc.layers}) == len(rc.layers)


def test_margin_crops_and_bad_options_fail():
    d = Drawing((100.0, 80.0))
    d.add_polyline([[-10, 40], [110, 40]], width=0.3)
    r = plot(d, PlotterOptions(pens=(0.3,), margin=5))
    x0, y0, x1, y1 = r.document.bounds()
    assert abs(x0 / PX_PER_MM - 5) < 1e-6 and abs(x1 / PX_PER_MM - 95) < 1e-6
    from textart_addon.core.errors import InputError
    for bad in (dict(pens=(0,)), dict(pens=(0.3, 0.3)), dict(fill="zigzag"), dict(speed_up=-1)):
        with pytest.raises(InputError):
            plot(d, PlotterOptions(**bad))


# ---------------------------------------------------------------------------- tone
def _raster(drawing, shape, px):
    """Ink coverage per pixel of pen-width strokes: segment length x pen width / pixel area,
    sampled every quarter pixel along the segments, saturated at 1 (overlapping passes do not
    ink twice)."""
    P = drawing.packed()
    seg = np.diff(P.pts, axis=0)
    own = np.searchsorted(P.start, np.arange(len(P.pts) - 1), side="right") - 1
    ok = np.ones(len(seg), bool)
    ok[P.start[1:-1] - 1] = False                    # no segment across two strokes
    seg, p0, wd = seg[ok], P.pts[:-1][ok], P.width[own[ok]]
    ln = np.hypot(seg[:, 0], seg[:, 1])
    n = np.maximum(1, np.ceil(ln / (0.25 * px))).astype(int)
    k = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n) + 0.5) / np.repeat(n, n)
    Q = p0[k] + seg[k] * t[:, None]
    ink = np.zeros(shape)
    c = np.clip((Q[:, 0] / px).astype(int), 0, shape[1] - 1)
    r = np.clip((Q[:, 1] / px).astype(int), 0, shape[0] - 1)
    np.add.at(ink, (r, c), (ln / n * wd)[k] / px ** 2)
    return np.minimum(ink, 1.0)


def _blur(img, sigma_px):
    H, W = img.shape
    fy = np.fft.fftfreq(H)[:, None]
    fx = np.fft.fftfreq(W)[None, :]
    g = np.exp(-2 * (np.pi * sigma_px) ** 2 * (fx ** 2 + fy ** 2))
    return np.real(np.fft.ifft2(np.fft.fft2(img) * g))


def test_plotted_text_tone_follows_request(sphere_text):
    d, st = sphere_text
    r = plot(d, PlotterOptions(pens=(0.1,)))
    pd = r.pen_drawing()
    px = 0.25
    w, h = d.page_size
    ink = _raster(pd, (int(h / px), int(w / px)), px)
    g = d.meta["text_glyphs"]
    rad = max(1, int(round(0.6 * st["page_line_height_mm"] / px)))
    ii = np.pad(ink, ((1, 0), (1, 0))).cumsum(0).cumsum(1)
    H, W = ink.shape
    xs = np.clip((g["page"][:, 0] / px).astype(int), rad, W - rad - 2)
    ys = np.clip((g["page"][:, 1] / px).astype(int), rad, H - rad - 2)
    cov = (ii[ys + rad + 1, xs + rad + 1] - ii[ys - rad, xs + rad + 1] - ii[ys + rad + 1, xs - rad]
           + ii[ys - rad, xs - rad]) / (2 * rad + 1) ** 2
    c = np.median(g["page"], 0)
    inner = np.hypot(*(g["page"] - c).T)
    sel = inner < np.quantile(inner, 0.7)
    rho = np.corrcoef(g["ink"][sel], cov[sel])[0, 1]
    assert rho >= 0.85, rho


@pytest.mark.parametrize("mode", ["density", "width"])
def test_plotted_hatch_tone_follows_request(mode):
    sc = _sphere()
    d, _ = render_hatch(sc, density=0.005, mode=mode, floor=0.15, line_width=0.3)
    r = plot(d, PlotterOptions(pens=(0.3,)))
    pd = r.pen_drawing()
    px = 1.0
    w, h = sc.camera.page_size
    shape = (int(h / px), int(w / px))
    ink = _raster(pd, shape, px)
    S = sc.surfaces[0]
    u, v = np.meshgrid(np.linspace(0, 1, 700), np.linspace(0, 1, 700))
    P = S.evaluate(u.ravel(), v.ravel())
    N = S.normal(u.ravel(), v.ravel())
    front = (N * sc.camera.view_dirs(P)).sum(1) > 0
    _, info = hatch_coverage(sc, HatchOptions(density=0.005, floor=0.15))
    tone = np.maximum(info.tone_fn(P[front], N[front], None), 0.15)
    q = sc.camera.project(P[front])
    c = np.clip((q[:, 0] / px).astype(int), 0, shape[1] - 1)
    rr = np.clip((q[:, 1] / px).astype(int), 0, shape[0] - 1)
    acc, cnt = np.zeros(shape), np.zeros(shape)
    np.add.at(acc, (rr, c), tone)
    np.add.at(cnt, (rr, c), 1)
    mask = (cnt > 0).astype(float)
    target = np.where(cnt > 0, acc / np.maximum(cnt, 1), 0)
    bm = _blur(mask, 5.0)
    inner = bm > 0.999
    rho = np.corrcoef((_blur(ink * mask, 5.0) / np.maximum(bm, 1e-9))[inner],
                      (_blur(target * mask, 5.0) / np.maximum(bm, 1e-9))[inner])[0, 1]
    assert rho >= 0.85, rho


# ---------------------------------------------------------------------------- travel, CLI
def test_optimisation_cuts_pen_up_travel_on_hatch():
    S = models.load("teapot")
    sc = Scene(S, Camera.from_view(S, (1, -2, 1)), [Light.directional((1, -1, 1.5))])
    d, _ = render_hatch(sc)
    r = plot(d, PlotterOptions(pens=(0.25,)))
    b, a = r.stats["before"], r.stats["after"]
    assert a["pen_up_mm"] <= 0.40 * b["pen_up_mm"], (a["pen_up_mm"], b["pen_up_mm"])
    assert abs(a["pen_down_mm"] - b["pen_down_mm"]) <= 0.01 * b["pen_down_mm"]
    assert a["time_s"] < b["time_s"]


def test_cli_plotter_outputs_and_stats(tmp_path):
    out = tmp_path / "t"
    cmd = [sys.executable, "scripts/textart_batch.py", "--model", "sphere", "--style", "hatch",
           "--density", "0.01", "--plotter", "--pens", "0.2,0.5", "--svg", f"{out}.svg",
           "--hpgl", f"{out}.hpgl", "--gcode", f"{out}.gcode", "--stats", f"{out}.json"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""
    st = json.load(open(f"{out}.json"))["plotter"]
    for k in ("pen_down_mm", "pen_up_mm", "time_s"):
        assert st["after"][k] > 0
    _check_svg(f"{out}.svg", json.load(open(f"{out}.json"))["page_mm"], len(st["layers"]))
    _check_hpgl(f"{out}.hpgl")
    bad = subprocess.run(cmd[:-8] + ["--pens", "0.2,x", "--svg", f"{out}2.svg"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("textart: error: --pens")
    assert len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "t2.svg").exists()
