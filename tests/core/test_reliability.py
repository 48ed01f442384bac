"""Issue 12: bad input never costs data (inputs never overwritten, outputs all or nothing, inputs
read within limits from regular files only), warnings as one summary line, names safe in every
file format, degrees validated."""
import os
import subprocess
import sys
import time
import xml.dom.minidom

import pytest

from textart_addon.core import GeometryError, NurbsSurface
from textart_addon.core.errors import InputError, OutputError
from textart_addon.core import files
from textart_addon.core.pipeline import parse_frames

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.path.join(ROOT, "scripts", "textart_batch.py")
FONT = os.path.join(ROOT, "textart_addon", "core", "styles", "text", "fonts", "DejaVuSerif-Latin1.ttf")


def cli(*args, cwd=None, timeout=120):
    t = time.perf_counter()
    r = subprocess.run([sys.executable, CLI, *map(str, args)], capture_output=True, text=True,
                       cwd=cwd, timeout=timeout)
    return r.returncode, r.stderr, time.perf_counter() - t


def one_error(err):
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("textart: error: "), err
    return lines[0]


def test_output_naming_an_input_is_refused_and_the_input_kept(tmp_path):
    font = tmp_path / "f.ttf"
    font.write_bytes(open(FONT, "rb").read())
    before = font.read_bytes()
    rc, err, _ = cli("--model", "sphere", "--font", font, "--svg", font)
    assert rc == 2 and "input file of --font" in one_error(err)
    assert font.read_bytes() == before
    blend = tmp_path / "s.blend"
    blend.write_bytes(b"BLENDER-not-really")
    rc, err, _ = cli("--blend", blend, "--svg", blend)
    assert rc == 2 and "input file of --blend" in one_error(err)
    assert blend.read_bytes() == b"BLENDER-not-really"
    link = tmp_path / "link.txt"
    text = tmp_path / "t.txt"
    text.write_text("hello world")
    os.link(text, link)                               # the same file under another name
    rc, err, _ = cli("--model", "sphere", "--text-file", text, "--svg", link)
    assert rc == 2 and "input file of --text-file" in one_error(err)
    assert text.read_text() == "hello world"


@pytest.mark.parametrize("second", ["--png", "--stats"])
def test_a_failing_output_leaves_every_other_output_untouched(tmp_path, second):
    old = tmp_path / "c.ps"
    old.write_text("old")
    rc, err, _ = cli("--model", "sphere", "--style", "hatch", "--svg", tmp_path / "b.svg",
                     "--ps", old, second, "/dev/full")
    assert rc == 2 and "/dev/full" in one_error(err)
    assert old.read_text() == "old" and not (tmp_path / "b.svg").exists()
    assert sorted(os.listdir(tmp_path)) == ["c.ps"]          # no temporary left behind


def test_commit_all_rolls_back_when_a_rename_fails(tmp_path, monkeypatch):
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    a.write_text("A old")
    temps = []
    for p, text in ((a, "A new"), (b, "B new")):
        t = tmp_path / f".tmp-{p.name}"
        t.write_text(text)
        temps.append((str(t), str(p)))
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        if str(dst) == str(b):
            raise OSError(28, "No space left on device")
        return real(src, dst)
    monkeypatch.setattr(files.os, "replace", flaky)
    with pytest.raises(OutputError, match="no output was changed"):
        files.commit_all(temps)
    monkeypatch.setattr(files.os, "replace", real)
    assert a.read_text() == "A old" and not b.exists()
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".textart-bak")]


def test_inputs_only_from_regular_files_within_limits(tmp_path):
    rc, err, dt = cli("--model", "sphere", "--text-file", "/dev/zero", "--svg", tmp_path / "z.svg")
    assert rc == 2 and "is a device" in one_error(err) and dt < 30
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    rc, err, dt = cli("--model", "sphere", "--text-file", fifo, "--svg", tmp_path / "z.svg", timeout=60)
    assert rc == 2 and "FIFO" in one_error(err)
    rc, err, _ = cli("--model", "sphere", "--font", "/dev/zero", "--svg", tmp_path / "z.svg")
    assert rc == 2 and "--font /dev/zero is a device" in one_error(err)
    rc, err, _ = cli("--blend", tmp_path, "--svg", tmp_path / "z.svg")
    assert rc == 2 and "is a directory" in one_error(err)
    big = tmp_path / "big.txt"
    with open(big, "wb") as f:
        f.truncate(17 * 2**20)                       # sparse: 17 MiB of zeros
    with pytest.raises(InputError, match="over the 16 MiB limit"):
        files.read_text_file(big)
    assert files.read_text_file(big, limit_mb=32).count("\0") == 17 * 2**20
    rc, err, _ = cli("--model", "sphere", "--text-file", big, "--svg", tmp_path / "z.svg")
    assert rc == 2 and "--max-input-mb" in one_error(err)
    assert not (tmp_path / "z.svg").exists()


def test_runaway_sizes_are_refused_before_work(tmp_path):
    rc, err, dt = cli("--model", "sphere", "--width", "1e9", "--height", "1e9", "--svg", tmp_path / "w.svg")
    assert rc == 2 and "10000 mm" in one_error(err) and dt < 30
    t = time.perf_counter()
    with pytest.raises(InputError, match="asks for 99999999 frames; the limit is 100000"):
        parse_frames("1-99999999")
    assert time.perf_counter() - t < 0.5
    assert parse_frames("1-5,3,10-12:2") == [1, 2, 3, 4, 5, 10, 12]


def test_missing_glyph_warnings_are_one_summary_line(tmp_path):
    rc, err, _ = cli("--model", "sphere", "--text", "héllo 😀 مرحبا wörld 漢字", "--lines", "8",
                     "--svg", tmp_path / "e.svg")
    lines = [l for l in err.splitlines() if l.strip()]
    assert rc == 0, err
    assert len(lines) == 1 and lines[0].startswith("textart: warning: font 'DejaVu Serif' has no glyph"), err
    assert "U+1F600" in lines[0] and "Warning" not in err and ".py" not in err


def test_control_characters_in_names_give_valid_files():
    from textart_addon.core.drawing import Drawing
    from textart_addon.core.writers import ps_string, svg_string
    d = Drawing((100, 100))
    d.title = "ti\x01tle\n"
    d.add_polyline([[0, 0], [10, 10]], width=0.3, layer="lay\x01er\nnext", source="ob\x1fj\ud800")
    xml.dom.minidom.parseString(svg_string(d).encode("utf-8"))       # raises if not XML
    ps = ps_string(d)
    comments = [l for l in ps.splitlines() if l.startswith("% layer") or l.startswith("%%Title")]
    assert comments == ["%%Title: ti\ufffdtle", "% layer: lay\ufffder next"]


@pytest.mark.parametrize("bad", ["3", None, 2.5, True, float("nan"), -1, [3]])
def test_degree_must_be_a_positive_integer(bad):
    import numpy as np
    P = np.zeros((4, 4, 3))
    k = [0, 0, 0, 0, 1, 1, 1, 1]
    with pytest.raises(GeometryError, match="degree_u must be a positive integer"):
        NurbsSurface(P, k, k, bad, 3)
    assert NurbsSurface(P, k, k, np.int64(3), 3.0).degree_v == 3


def test_camera_fit_keeps_a_spike_between_samples_on_the_page():
    """A narrow bump (one raised control point of a 120 × 120 net, between the fit's 24 × 24
    sample points) must still be on the page: the fit checks every Bézier patch's projected
    control hull (it used to leave the bump 42 mm off an 80 mm page)."""
    import numpy as np
    from textart_addon.core.scene.camera import Camera
    n = 120
    k = np.concatenate([[0, 0, 0], np.linspace(0, 1, n - 2), [1, 1, 1]])
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    P = np.stack([u, v, 0.2 * np.sin(3 * u)], -1)
    P[90, 90, 2] = 2.0
    s = NurbsSurface(P, k, k, 3, 3)
    t = np.linspace(0, 1, 3001)
    for ortho in (True, False):
        cam = Camera.from_view([s], (0.0, -1, 0.3), ortho=ortho, page=(100, 80), margin_mm=5)
        q = cam.project(s.evaluate(t[:, None], t[None, :]).reshape(-1, 3))
        assert q.min() >= 0 and np.all(q.max(0) <= [100, 80]), (q.min(0), q.max(0))


def test_extreme_weights_keep_the_cubic_fit_bound():
    """A rational piece whose end weights differ by 1e9 (its whole curve crowded into a tiny
    parameter interval) is reparametrised and fitted within the tolerance."""
    import numpy as np
    from textart_addon.core.geometry.compose import cubic_approximation
    h = np.array([[[0, 0, 0, 3.86e-05], [6e4, 3e4, 0, 6.08e4], [2.12e5, 0, 0, 1.06e5]]])
    fit = cubic_approximation(h, 0.05)
    assert fit.error_bound.max() <= 0.05 and len(fit.cubics) < 60
    assert fit.s_range[0, 0] == 0 and fit.s_range[-1, 1] == 1
    assert np.all(fit.s_range[1:, 0] == fit.s_range[:-1, 1])       # contiguous, exact ends
    # the pieces' ends are exact curve points: compare with the rational curve at s_range
    from textart_addon.core.geometry import bezier as bz
    X = bz.evaluate(h[0], fit.s_range[:, 0])
    np.testing.assert_allclose(fit.cubics[:, 0], X[:, :3] / X[:, 3:], rtol=0, atol=1e-9)


def test_hatch_distance_shader_works_with_a_point_light(tmp_path):
    """``--shader distance`` used to fail whenever the scene also had its directional light (the
    distance factor was applied to every light); directional lights are now unattenuated."""
    import json
    rc, err, _ = cli("--model", "sphere", "--style", "hatch", "--shader", "distance",
                     "--svg", tmp_path / "a.svg")
    assert rc == 2 and "--hatch-point-light" in one_error(err)
    rc, err, _ = cli("--model", "sphere", "--style", "hatch", "--shader", "distance",
                     "--hatch-point-light", 2, -2, 2, "--svg", tmp_path / "b.svg",
                     "--stats", tmp_path / "b.json")
    assert rc == 0, err
    assert json.loads((tmp_path / "b.json").read_text())["strokes"] > 50


def test_negative_letter_spacing_that_erases_words_is_a_clear_error():
    from textart_addon.core import pipeline
    from textart_addon.core.errors import LayoutError
    sc = pipeline.build_scene(model="sphere")
    with pytest.raises(LayoutError, match="letter spacing is too negative"):
        pipeline.render(sc, "text", text="ill lit", lines=4, letter_spacing=-1.0)


@pytest.mark.parametrize("model,kw", [("sphere", dict(lines=40)), ("pawn", dict(lines=25)),
                                       ("torus", dict(lines=30, repeat=False))])
def test_glyph_budget_is_checked_against_an_estimate_that_is_never_low(model, kw):
    """``max_glyphs`` is checked before any glyph is laid out, against an estimate; the estimate
    must never be below the real count (it was 5x low: max_glyphs=20000 laid out 96,611)."""
    from textart_addon.core import pipeline
    from textart_addon.core.errors import LayoutError
    sc = pipeline.build_scene(model=model)
    _, st = pipeline.render(sc, "text", **kw)
    laid = st["glyphs_laid_out"]
    assert laid > 100
    with pytest.raises(LayoutError, match="more than the limit"):
        pipeline.render(sc, "text", max_glyphs=laid - 1, **kw)
