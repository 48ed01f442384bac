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
