import io
import os
import shutil
import struct
import subprocess
import zlib

import numpy as np
import pytest

from textart_addon.core.drawing import Drawing
from textart_addon.core.errors import OutputError
from textart_addon.core.writers import write_svg, write_ps, write_png, svg_string, ps_string

HAVE_GS = shutil.which("gs") is not None
HAVE_RSVG = shutil.which("rsvg-convert") is not None
DPI = 72


def _drawing(background=None):
    d = Drawing((100, 80), background=background)
    ink = (1, 1, 1) if background else (0, 0, 0)
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    d.add_polyline(np.c_[50 + 30 * np.cos(t), 40 + 20 * np.sin(t)], width=0.8, color=ink if background else (0.8, 0, 0),
                   closed=True, layer="ellipse")
    d.add_cubic([[10, 10], [30, 70], [70, -20], [90, 60]], width=1.5, color=ink, layer="curve")
    x = np.linspace(10, 90, 40)
    d.add_polyline(np.c_[x, 20 + 5 * np.sin(x / 5)], widths=0.2 + 2 * np.abs(np.sin(x / 10)),
                   color=ink, layer="variable")
    d.add_polyline([[20, 50], [40, 70], [60, 50], [40, 55]], widths=[1, 3, 2, 4], color=ink,
                   layer="variable")
    pen = d.pen(layer="filled", width=0, fill=ink if background else (0, 0, 1))
    pen.moveTo((60, 60)); pen.qCurveTo((70, 75), (80, 60)); pen.lineTo((70, 55)); pen.closePath()
    return d


def test_svg_structure_layers_and_determinism(tmp_path):
    d = _drawing()
    s = svg_string(d)
    assert 'width="100mm" height="80mm" viewBox="0 0 100 80"' in s
    assert s.count('inkscape:groupmode="layer"') == 4
    for name in ("ellipse", "curve", "variable", "filled"):
        assert f'inkscape:label="{name}"' in s
    assert 'stroke-width="1.5"' in s and "C" in s and 'fill="#0000ff"' in s
    assert 'fill-rule="nonzero"' in s                     # variable width as outline
    # y is flipped: the cubic starts at page (10, 10) -> svg (10, 70)
    assert "M10 70C" in s
    p = tmp_path / "a.svg"
    write_svg(d, p)
    assert p.read_text() == s == svg_string(_drawing())
    buf = io.StringIO()
    write_svg(d, buf)
    assert buf.getvalue() == s


def test_eps_bounding_box_is_ink_box_in_points():
    d = Drawing((100, 100))
    d.add_polyline([[10, 20], [50, 60]], width=2.0)
    s = ps_string(d, eps=True)
    assert s.startswith("%!PS-Adobe-3.0 EPSF-3.0\n")
    k = 72 / 25.4
    line = [l for l in s.splitlines() if l.startswith("%%HiResBoundingBox:")][0]
    np.testing.assert_allclose([float(x) for x in line.split()[1:]], [9 * k, 19 * k, 51 * k, 61 * k],
                               atol=2e-3)
    line = [l for l in s.splitlines() if l.startswith("%%BoundingBox:")][0]
    assert [int(x) for x in line.split()[1:]] == [25, 53, 145, 173]
    page = ps_string(d)
    assert "%%BoundingBox: 0 0 284 284" in page and "setpagedevice" in page
    assert " c\n" not in page and "setlinewidth" in page and "setrgbcolor" in page


@pytest.mark.parametrize("bad", ["empty", "nan", "dir", "nodir"])
def test_bad_output_raises_and_leaves_no_file(tmp_path, bad):
    d = _drawing()
    target = tmp_path / "out.svg"
    if bad == "empty":
        d = Drawing((100, 100))
    elif bad == "nan":
        d.add_polyline([[0, 0], [np.nan, 3]])
    elif bad == "dir":
        target = tmp_path
    else:
        target = tmp_path / "missing" / "out.svg"
    for writer in (write_svg, write_ps):
        with pytest.raises(OutputError):
            writer(d, target)
    assert sorted(os.listdir(tmp_path)) == []


def test_failed_png_keeps_old_file_untouched(tmp_path):
    p = tmp_path / "x.png"
    p.write_bytes(b"old")
    with pytest.raises(OutputError):
        write_png(Drawing((10, 10)), p)
    assert p.read_bytes() == b"old" and os.listdir(tmp_path) == ["x.png"]


def _read_png_gray(path):
    """Minimal PNG decoder (8-bit, colour types 0/2/4/6) -> float gray (H, W), 0 = black."""
    b = open(path, "rb").read()
    i, idat = 8, b""
    while i < len(b):
        n = struct.unpack(">I", b[i:i + 4])[0]
        tag, data = b[i + 4:i + 8], b[i + 8:i + 8 + n]
        i += 12 + n
        if tag == b"IHDR":
            W, H, depth, ctype = struct.unpack(">IIBB", data[:10])
            assert depth == 8
        elif tag == b"IDAT":
            idat += data
    ch = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(H, 1 + W * ch).astype(np.int32)
    out = np.zeros((H, W * ch), np.int32)
    prev = np.zeros(W * ch, np.int32)
    for y in range(H):
        f, line = raw[y, 0], raw[y, 1:].copy()
        if f == 1:
            line = line.reshape(W, ch)
            line = (np.cumsum(line, axis=0) & 255).reshape(-1)
        elif f == 2:
            line = (line + prev) & 255
        elif f in (3, 4):
            cur = line
            for x in range(W * ch):
                a = cur[x - ch] if x >= ch else 0
                up = prev[x]
                if f == 3:
                    cur[x] = (cur[x] + (a + up) // 2) & 255
                else:
                    c = prev[x - ch] if x >= ch else 0
                    p = a + up - c
                    pa, pb, pc = abs(p - a), abs(p - up), abs(p - c)
                    cur[x] = (cur[x] + (a if pa <= pb and pa <= pc else (up if pb <= pc else c))) & 255
            line = cur
        out[y] = line
        prev = line
    img = out.reshape(H, W, ch).astype(float) / 255
    rgb = img[..., :3] if ch >= 3 else img[..., :1]
    if ch in (2, 4):                 # composite on white
        a = img[..., -1:]
        rgb = rgb * a + (1 - a)
    if rgb.shape[-1] == 3:           # Ghostscript's gray devices use NTSC luminance
        return rgb @ np.array([0.299, 0.587, 0.114])
    return rgb[..., 0]


def _read_pgm(path):
    b = open(path, "rb").read()
    fields, pos = [], 0
    while len(fields) < 4:                      # magic, W, H, maxval; skip '#' comments
        while b[pos:pos + 1].isspace():
            pos += 1
        if b[pos:pos + 1] == b"#":
            pos = b.index(b"\n", pos) + 1
            continue
        end = pos
        while not b[end:end + 1].isspace():
            end += 1
        fields.append(b[pos:end])
        pos = end
    assert fields[0] == b"P5"
    W, H = int(fields[1]), int(fields[2])
    data = b[pos + 1:pos + 1 + W * H]
    return np.frombuffer(data, np.uint8).reshape(H, W).astype(float) / 255


def _gs(src, out, eps=False):
    cmd = ["gs", "-q", "-dSAFER", "-dBATCH", "-dNOPAUSE", "-sDEVICE=pgmraw", f"-r{DPI}",
           "-dTextAlphaBits=4", "-dGraphicsAlphaBits=4", f"-sOutputFile={out}"]
    if eps:
        cmd.append("-dEPSCrop")
    r = subprocess.run(cmd + [str(src)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "Error" not in r.stdout + r.stderr, r.stdout + r.stderr
    return _read_pgm(out)


def _blur(a, k=5):
    c = np.cumsum(np.cumsum(np.pad(a, k), 0), 1)
    return (c[2 * k:, 2 * k:] - c[:-2 * k, 2 * k:] - c[2 * k:, :-2 * k] + c[:-2 * k, :-2 * k]) / (2 * k) ** 2


@pytest.mark.skipif(not (HAVE_GS and HAVE_RSVG), reason="needs ghostscript and rsvg-convert")
@pytest.mark.parametrize("background", [None, (0.05, 0.05, 0.1)])
def test_ghostscript_raster_of_ps_matches_rsvg_raster_of_svg(tmp_path, background):
    d = _drawing(background)
    write_svg(d, tmp_path / "d.svg")
    write_ps(d, tmp_path / "d.ps")
    write_ps(d, tmp_path / "d.eps", eps=True)
    write_png(d, tmp_path / "d.png", dpi=DPI)
    svg = _read_png_gray(tmp_path / "d.png")
    ps = _gs(tmp_path / "d.ps", tmp_path / "ps.pgm")
    eps = _gs(tmp_path / "d.eps", tmp_path / "eps.pgm", eps=True)
    assert eps.shape[0] > 10 and eps.shape[1] > 10
    H, W = min(svg.shape[0], ps.shape[0]), min(svg.shape[1], ps.shape[1])
    assert abs(svg.shape[0] - ps.shape[0]) <= 1 and abs(svg.shape[1] - ps.shape[1]) <= 1
    a, b = 1 - svg[:H, :W], 1 - ps[:H, :W]          # ink
    if background is not None:
        a, b = 1 - a, 1 - b                        # light-on-dark: ink is the light part
    a, b = a - np.median(a), b - np.median(b)      # paper level (gray rounding of the background)
    assert a.mean() > 0.03
    assert abs(a.mean() - b.mean()) < 0.1 * a.mean()    # gs anti-aliasing thickens thin lines a little
    diff = np.abs(_blur(a) - _blur(b))[8:-8, 8:-8]      # page edges: 1-px size rounding
    assert diff.mean() < 0.01 and diff.max() < 0.25


@pytest.mark.skipif(not HAVE_GS, reason="needs ghostscript")
def test_ghostscript_accepts_eps_of_every_stroke_kind(tmp_path):
    d = _drawing()
    d.add_polyline([[5, 5]], width=1.0, layer="dot")
    d.add_cubic([[5, 75], [10, 78], [15, 72], [20, 75]], widths=[0.5, 2.0], closed=True, fill=(0, 1, 0))
    write_ps(d, tmp_path / "e.eps", eps=True)
    img = _gs(tmp_path / "e.eps", tmp_path / "e.pgm", eps=True)
    assert (img < 0.5).mean() > 0.01


def _area(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize("angle", [0.0, 0.7, 2.0])
def test_outline_of_straight_constant_width_stroke_has_exact_width(angle):
    from textart_addon.core.writers import stroke_outline
    w, L = 1.3, 25.0
    u = np.array([np.cos(angle), np.sin(angle)])
    pts = np.array([3.0, 4.0]) + np.linspace(0, L, 9)[:, None] * u
    polys = stroke_outline(pts, np.full(9, w))
    assert len(polys) == 1
    # two round caps of 6 chords each make a regular 12-gon of radius w/2: area 3 (w/2)^2
    assert _area(polys[0]) == pytest.approx(L * w + 3 * (w / 2) ** 2, rel=1e-12)
    n = np.array([-u[1], u[0]])
    off = (polys[0] - pts[0]) @ n
    assert off.max() == pytest.approx(w / 2, abs=1e-12) and off.min() == pytest.approx(-w / 2, abs=1e-12)


def test_outline_honours_per_vertex_widths():
    from textart_addon.core.writers import stroke_outline
    # straight: the two sides are exactly w_i apart at vertex i
    x = np.linspace(0, 40, 21)
    w = 0.2 + 2 * np.abs(np.sin(x / 7))
    pts = np.c_[x, 0.5 * x + 1]
    poly = stroke_outline(pts, w)[0]
    n = np.array([-0.5, 1.0]) / np.hypot(0.5, 1.0)
    for p, wi in zip(pts, w):
        d = poly - p
        side = d[np.abs(d @ np.array([n[1], -n[0]])) < 1e-9] @ n     # points on the normal through p
        assert side.max() - side.min() == pytest.approx(wi, abs=1e-9)
        assert side.max() == pytest.approx(wi / 2, abs=1e-9)
    # gently curved: left and right offsets of each vertex are w_i / cos(turn/2) apart
    t = np.linspace(0, 1.5, 31)
    pts = np.c_[20 * np.cos(t), 20 * np.sin(t)]
    w = np.linspace(0.3, 2.5, 31)
    poly = stroke_outline(pts, w)[0]
    r = np.hypot(poly[:, 0], poly[:, 1])
    ang = np.arctan2(poly[:, 1], poly[:, 0])
    half = np.cos((t[1] - t[0]) / 2)
    for ti, wi in zip(t[1:-1], w[1:-1]):
        on = np.abs(ang - ti) < 1e-9
        assert on.sum() == 2
        assert r[on].max() - r[on].min() == pytest.approx(wi / half, rel=1e-9)


def test_packed_outlines_match_single_stroke_outlines_and_have_no_spikes():
    from textart_addon.core.writers import stroke_outline
    from textart_addon.core.writers.outline import outlines
    rng = np.random.default_rng(3)
    strokes = [(rng.uniform(0, 50, (k, 2)), rng.uniform(0.1, 2.0, k), c)
               for k, c in ((5, False), (1, False), (7, True), (2, True), (12, False), (3, True))]
    strokes.append((np.array([[0, 0], [0, 0], [5, 0], [5, 0], [10, 2.0]]), np.array([1, 1, 2, 2, 1.0]), False))
    strokes.append((np.array([[0, 0], [10, 0], [0, 0.0]]), np.array([1, 1, 1.0]), False))   # 180° turn
    pts = np.concatenate([s[0] for s in strokes])
    start = np.cumsum([0] + [len(s[0]) for s in strokes])
    q, ps, owner, sub = outlines(pts, start, np.concatenate([s[1] for s in strokes]),
                                 np.array([s[2] for s in strokes]))
    got = {}
    for j in range(len(owner)):
        got.setdefault(int(owner[j]), []).append(q[ps[j]:ps[j + 1]])
    for i, (p, w, c) in enumerate(strokes):
        single = stroke_outline(p, w, closed=c)
        assert len(single) == len(got[i]) == (2 if c and len(p) >= 3 else 1)
        for a, b in zip(single, got[i]):
            np.testing.assert_array_equal(a, b)
        # every outline point is within miter_limit (2) half-widths of the centreline vertices
        for poly in got[i]:
            dist = np.min(np.linalg.norm(poly[:, None] - p[None], axis=2) / (w[None] / 2), axis=1)
            assert dist.max() <= 2.0 + 1e-9


def test_flatten_packed_matches_per_stroke_flatten():
    from textart_addon.core.drawing import _flatten
    from textart_addon.core.writers.outline import flatten_packed
    d = _drawing()
    d.add_cubic([[5, 75], [10, 78], [15, 72], [20, 75], [25, 70], [30, 75], [35, 79]], widths=[0.5, 2.0, 1.0])
    d.add_cubic([[5, 5], [10, 8], [15, 2], [20, 5]], widths=[0.5, 1, 1.5, 2.0])
    P = d.validate()
    idx = np.arange(len(P))
    pts, start, W = flatten_packed(P, idx)
    for i in idx.tolist():
        ep, ew = _flatten(P.page(i), bool(P.cubic[i]), P.node_widths(i))
        np.testing.assert_allclose(pts[start[i]:start[i + 1]], ep, atol=1e-12)
        np.testing.assert_allclose(W[start[i]:start[i + 1]], ew, atol=1e-12)


def test_writers_reuse_a_given_packed_drawing(monkeypatch):
    d = _drawing()
    s, p = svg_string(d), ps_string(d)
    P = d.packed()
    calls = []
    orig = type(d).packed
    monkeypatch.setattr(type(d), "packed", lambda self: calls.append(1) or orig(self))
    assert svg_string(d, packed=P) == s and ps_string(d, packed=P) == p and calls == []
    assert svg_string(d) == s and calls == [1]


def test_svg_sublayers_per_source_object_inside_style_layers():
    import xml.dom.minidom as minidom
    d = Drawing((100, 80))
    for k, (src, lay) in enumerate([("cup", "hatch"), ("saucer", "hatch"), ("cup", "hatch"),
                                    ("cup", "outline")]):
        d.add_polyline([[10, 10 + k], [90, 10 + k]], width=0.3, layer=lay, source=src)
    s = svg_string(d)
    doc = minidom.parseString(s)
    layers = [g for g in doc.getElementsByTagName("g")
              if g.getAttribute("inkscape:groupmode") == "layer"]
    top = [g.getAttribute("inkscape:label") for g in layers if g.parentNode.tagName == "svg"]
    assert top == ["hatch", "outline"]
    hatch = next(g for g in layers if g.getAttribute("inkscape:label") == "hatch")
    subs = [g.getAttribute("inkscape:label") for g in hatch.getElementsByTagName("g")]
    assert subs == ["cup", "saucer"]
    cup = hatch.getElementsByTagName("g")[0]
    assert len(cup.getElementsByTagName("path")) == 2          # both cup strokes, in order
    assert len(doc.getElementsByTagName("path")) == 4


def test_interleave_separators_str_bytes_and_nul():
    """interleave's one-join fast path (all str) and its fallbacks (bytes among the separators,
    a NUL inside one) give the same bytes as the plain concatenation."""
    from textart_addon.core.writers import interleave
    buf = b"1 2 3.5 -4"
    ends = [1, 3, 7, 10]
    for seps in (["<a>", "é", "", "\n", "</z>"], ["<a>", b"\xc3\xa9", "", "\n", "</z>"],
                 ["<a>", "x\0y", "", "\n", "</z>"], ["\0", "\0\0", "", "", "\0"]):
        want = b""
        starts = [0] + ends[:-1]
        for k, s in enumerate(seps):
            want += s.encode("utf-8") if isinstance(s, str) else s
            if k < len(ends):
                want += buf[starts[k]:ends[k]]
        assert interleave(seps, buf, ends) == want
