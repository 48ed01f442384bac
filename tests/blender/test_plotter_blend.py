"""Plotter mode on a Blender scene in the batch CLI (``--blend FILE --plotter``): the teapot .blend
(scripts/make_teapot_blend.py) to HPGL, G-code and SVG pen paths; per-frame paths with ####."""
import importlib.util
import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("vpype")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "textart_batch.py")
_spec = importlib.util.spec_from_file_location("_plotter_checks", os.path.join(ROOT, "tests", "core", "test_plotter.py"))
checks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(checks)


@pytest.fixture(scope="module")
def teapot_blend(tmp_path_factory):
    out = tmp_path_factory.mktemp("blend") / "teapot.blend"
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "make_teapot_blend.py"),
                           "--output", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and out.is_file(), proc.stderr[-2000:]
    return out


def _run(args):
    return subprocess.run([sys.executable, SCRIPT] + args, capture_output=True, text=True, timeout=600)


def test_blend_plotter_files(teapot_blend, tmp_path):
    o = tmp_path / "tp"
    p = _run(["--blend", str(teapot_blend), "--style", "hatch", "--visibility", "zbuffer", "--plotter",
              "--pen", "0.3", "--svg", f"{o}.svg", "--hpgl", f"{o}.hpgl", "--gcode", f"{o}.gcode",
              "--stats", f"{o}.json"])
    assert p.returncode == 0, p.stderr[-2000:]
    st = json.load(open(f"{o}.json"))
    pl = st["plotter"]
    assert pl["layers"] == ["1 pen 0.3mm"]
    assert pl["after"]["pen_down_mm"] > 1000
    assert pl["after"]["pen_up_mm"] <= 0.40 * pl["before"]["pen_up_mm"]
    checks._check_svg(f"{o}.svg", st["page_mm"], 1)
    checks._check_hpgl(f"{o}.hpgl")
    checks._check_gcode(f"{o}.gcode", st["page_mm"])
    assert sorted(os.path.basename(x) for x in st["outputs"]) == ["tp.gcode", "tp.hpgl", "tp.svg"]


def test_blend_plotter_frames_need_frame_numbers(teapot_blend, tmp_path):
    o = tmp_path / "f"
    base = ["--blend", str(teapot_blend), "--style", "hatch", "--visibility", "zbuffer", "--density", "0.01",
            "--plotter", "--frames", "1-2"]
    bad = _run(base + ["--hpgl", f"{o}.hpgl"])
    assert bad.returncode == 2 and bad.stderr.startswith("textart: error: --frames 1-2")
    assert "--hpgl" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert not os.listdir(tmp_path)
    p = _run(base + ["--hpgl", f"{o}_####.hpgl"])
    assert p.returncode == 0, p.stderr[-2000:]
    assert sorted(os.listdir(tmp_path)) == ["f_0001.hpgl", "f_0002.hpgl"]
    for f in ("f_0001.hpgl", "f_0002.hpgl"):
        checks._check_hpgl(tmp_path / f)
