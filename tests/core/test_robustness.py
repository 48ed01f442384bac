"""Bad input gets a clear error (a TextArtError, one sentence) and loses nothing."""
import os
import stat
import warnings

import numpy as np
import pytest

from textart_addon.core import TextArtError, FontError, LayoutError, InputError, RenderError
from textart_addon.core.font import load_font, default_font_path
from textart_addon.core.layout import words_of
from textart_addon.core.pipeline import main, build_scene
from textart_addon.core.visibility import map_shape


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
    from textart_addon.core.text_art import render_text
    from textart_addon.core.visibility import zbuffer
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
