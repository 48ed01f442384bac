"""The bundled font's frozen tables (fonts/DejaVuSerif-Latin1.npz): made from these very bytes,
equal to what fontTools reads, and a text run with the default font never imports fontTools."""
import os
import shutil
import subprocess
import sys
import warnings

import numpy as np

from textart_addon.core.styles.text import font as F


def test_shipped_tables_equal_a_fresh_freeze(tmp_path):
    out = F.freeze_font(F.DEFAULT_FONT, str(tmp_path / "fresh.npz"))
    shipped = os.path.splitext(F.DEFAULT_FONT)[0] + ".npz"
    with np.load(out) as a, np.load(shipped) as b:
        assert sorted(a.files) == sorted(b.files)
        for k in a.files:
            assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k


def test_frozen_font_reads_like_fonttools():
    a = F.Font(F.DEFAULT_FONT)
    b = F._parsed(F.DEFAULT_FONT)
    assert a.__dict__.get("_frozen") is not None and b.__dict__.get("_frozen") is None
    assert (a.name, a.units_per_em, a.ascender, a.descender) == (b.name, b.units_per_em, b.ascender, b.descender)
    names = sorted(b._glyph_names)
    assert len(names) == 251
    for n in names:
        ga, gb = a.outline(n), b.outline(n)
        assert a.advance(n) == b.advance(n)
        assert np.array_equal(ga.ctrl, gb.ctrl) and np.array_equal(ga.degree, gb.degree)
        assert np.array_equal(ga.contour, gb.contour) and ga.bbox == gb.bbox
    kern = [(x, y) for x in names for y in names if b.kerning(x, y) != 0]
    assert len(kern) == 700
    assert all(a.kerning(x, y) == b.kerning(x, y) for x in names for y in names)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert [a.glyph_name(chr(c)) for c in range(0x2100)] == [b.glyph_name(chr(c)) for c in range(0x2100)]
    assert a._glyph_set is not None            # fontTools objects on request (parsed then)


def test_tables_of_other_bytes_are_ignored(tmp_path):
    ttf = tmp_path / "f.ttf"
    shutil.copy(F.DEFAULT_FONT, ttf)
    F.freeze_font(str(ttf))
    assert F.Font(str(ttf)).__dict__.get("_frozen") is not None
    with open(ttf, "ab") as fh:               # other bytes (a trailing pad): the tables are stale
        fh.write(b"\0\0\0\0")
    f = F.Font(str(ttf))
    assert f.__dict__.get("_frozen") is None and f.outline("o").n_segments > 0


def test_default_text_run_imports_no_fonttools(tmp_path):
    code = ("import sys; from textart_addon.core.pipeline import build_scene, render; "
            "d, st = render(build_scene(model='sphere'), 'text', lines=20); "
            "assert st['glyphs'] > 200, st['glyphs']; "
            "print(sorted(m for m in sys.modules if m.startswith('fontTools')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "[]"
