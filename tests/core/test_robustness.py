"""Bad input gets a clear error (a TextArtError, one sentence) and loses nothing."""
import os
import stat
import warnings

import numpy as np
import pytest

from textart_addon.core import TextArtError, FontError, LayoutError, InputError, RenderError
from textart_addon.core.styles.text.font import load_font, default_font_path
from textart_addon.core.styles.text.layout import words_of
from textart_addon.cli import main
from textart_addon.core.pipeline import build_scene
from textart_addon.core.scene.visibility import map_shape


# ------------------------------------------------------------------------------------ CLI
def _cli(capsys, args):
    rc = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


@pytest.mark.parametrize("extra, needle", [
    (["--resolution", "100000000"], "--resolution must be at most"),
    (["--margin", "-1"], "--margin must be zero or a positive"),
    (["--margin", "nan"], "--margin must be zero or a positive"),
])
def test_cli_bad_numbers_exit_2(tmp_path, capsys, extra, needle):
    rc, err = _cli(capsys, ["--model", "sphere", "--style", "boundary", "--svg", str(tmp_path / "o.svg")] + extra)
    assert rc == 2 and len(err) == 1 and needle in err[0], err
    assert os.listdir(tmp_path) == []


def test_cli_same_path_for_two_outputs(tmp_path, capsys):
    p = str(tmp_path / "o.svg")
    rc, err = _cli(capsys, ["--model", "sphere", "--style", "boundary", "--svg", p, "--ps", p])
    assert rc == 2 and "--svg and --ps name the same file" in err[0], err
    assert os.listdir(tmp_path) == []


def test_cli_font_directory(tmp_path, capsys):
    rc, err = _cli(capsys, ["--model", "sphere", "--font", str(tmp_path), "--svg", str(tmp_path / "o.svg")])
    assert rc == 2 and "is a directory" in err[0], err


@pytest.mark.skipif(not (os.path.exists("/dev/full") and stat.S_ISCHR(os.stat("/dev/full").st_mode)),
                    reason="no /dev/full")
def test_cli_dev_full_is_an_error_and_stays_a_device(capsys):
    rc, err = _cli(capsys, ["--model", "sphere", "--style", "boundary", "--resolution", "100", "--svg", "/dev/full"])
    assert rc == 2 and "No space left" in err[0], err
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)        # not replaced by a regular file


def test_cli_dev_null_stays_a_device(capsys):
    rc, err = _cli(capsys, ["--model", "sphere", "--style", "boundary", "--resolution", "100", "--svg", "/dev/null"])
    assert rc == 0, err
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_depth_map_resolution_limit():
    with pytest.raises(RenderError, match="above the limit"):
        map_shape((210, 297), 10 ** 8)
    with pytest.raises(RenderError, match="above the limit"):
        map_shape((210, 297), (100, 10 ** 6))


def test_negative_margin_api():
    with pytest.raises(RenderError, match="margin"):
        build_scene(model="sphere", margin_mm=-5)


# ------------------------------------------------------------------------------------ fonts
def test_font_directory_and_truncated(tmp_path):
    with pytest.raises(FontError, match="is a directory"):
        load_font(str(tmp_path))
    data = open(default_font_path(), "rb").read()
    p = tmp_path / "t.ttf"
    p.write_bytes(data[:len(data) // 3])
    with pytest.raises(FontError, match=r"damaged or truncated \(\S"):
        load_font(str(p))


def test_truncated_woff2_is_not_blamed_on_brotli(tmp_path):
    src = os.path.join(os.path.dirname(__file__), "..", "..", ".venv", "lib", "python3.11", "site-packages",
                       "bpy", "5.0", "datafiles", "fonts", "Inter.woff2")
    if not os.path.exists(src):
        pytest.skip("no Blender fonts")
    data = open(src, "rb").read()
    p = tmp_path / "t.woff2"
    p.write_bytes(data[:len(data) // 2])
    with pytest.raises(FontError) as e:
        load_font(str(p))
    assert "brotli" not in str(e.value) and "damaged or truncated" in str(e.value)


# ------------------------------------------------------------------------------------ text
def test_invisible_characters_are_dropped_and_nbsp_does_not_break():
    assert words_of("a\u00a0b c\u200bd\x00e\ufeff \ud800 \ttab\nnl") == ["a\u00a0b", "cde", "\ufffd", "tab", "nl"]
    assert words_of("\u200b\u200d \x07") == []


def _sphere_text(**kw):
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.scene.visibility import zbuffer
    sc = build_scene(model="sphere")
    return render_text(sc, depth_map=zbuffer(sc.surfaces, sc.camera, resolution=100), lines=6, **kw)


def test_zero_width_only_text_is_empty():
    with pytest.raises(LayoutError, match="empty"):
        _sphere_text(text="\u200b\u200b\ufeff")


def test_zero_width_characters_draw_no_notdef_boxes():
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # a .notdef warning would fail here
        d1, s1 = _sphere_text(text="ab cd")
        d2, s2 = _sphere_text(text="a\u200bb c\u200dd")
    assert s1["glyphs"] == s2["glyphs"]


def test_word_longer_than_every_line():
    with pytest.raises(LayoutError, match="every word of the text is wider than the longest line"):
        _sphere_text(text="x" * 3000)
    with pytest.warns(UserWarning, match="wider than the longest line are left out"):
        d, st = _sphere_text(text="hello world " + "x" * 3000 + " more words here")
    assert st["glyphs"] >= 20          # the other words still fill the lines (was 5)


# ------------------------------------------------------------------------------------ geometry
def test_non_numeric_geometry_is_a_geometry_error():
    from textart_addon.core import NurbsSurface, GeometryError, compose_curve, models
    k = [0, 0, 1, 1]
    with pytest.raises(GeometryError, match="control points must be numbers"):
        NurbsSurface("abc", k, k, 1, 1)
    with pytest.raises(GeometryError, match="knots_u must be numbers"):
        NurbsSurface(np.zeros((2, 2, 3)), ["a", "b", "c", "d"], k, 1, 1)
    with pytest.raises(GeometryError, match="weights must be numbers"):
        NurbsSurface(np.zeros((2, 2, 3)), k, k, 1, 1, weights=[["x", 1], [1, 1]])
    with pytest.raises(GeometryError, match="must be numbers"):
        compose_curve(models.load("sphere")[0], [["a", "b"], [0, 0]])


def test_negative_stroke_width_is_refused_by_writers(tmp_path):
    from textart_addon.core import OutputError
    from textart_addon.core.drawing import Drawing
    from textart_addon.core.writers import write_svg
    d = Drawing((100, 100))
    d.add_polyline(np.array([[0, 0], [1, 1.0]]), width=-1)
    with pytest.raises(OutputError, match="negative width"):
        write_svg(d, str(tmp_path / "o.svg"))
    assert os.listdir(tmp_path) == []


def test_styles_leave_the_source_surfaces_unchanged():
    from textart_addon.core.styles.hatch.render import render_hatch
    from textart_addon.core.styles.text.render import render_text
    sc = build_scene(model="sphere")
    before = [(s.points.copy(), s.weights.copy(), s.knots_u.copy(), s.knots_v.copy()) for s in sc.surfaces]
    render_text(sc, lines=4, zbuffer_resolution=100)
    render_hatch(sc, density=0.05, zbuffer_resolution=100)
    for s, (P, W, ku, kv) in zip(sc.surfaces, before):
        assert np.array_equal(s.points, P) and np.array_equal(s.weights, W)
        assert np.array_equal(s.knots_u, ku) and np.array_equal(s.knots_v, kv)
