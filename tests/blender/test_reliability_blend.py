"""Issue 12 in Blender scenes: Blender's own log lines stay off stdout; a NaN control point in a
.blend gives one warning line naming the object (not a silently missing patch)."""
import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.path.join(ROOT, "scripts", "textart_batch.py")
MAKE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_make_two_spheres.py")


@pytest.fixture(scope="module")
def blends(tmp_path_factory):
    d = tmp_path_factory.mktemp("rel")
    out = {}
    for kind in ("ok", "nan"):
        p = d / f"{kind}.blend"
        r = subprocess.run([sys.executable, MAKE, str(p), kind], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0 and p.is_file(), r.stderr[-2000:]
        out[kind] = p
    return out


def test_blender_log_lines_stay_off_stdout_and_nan_points_are_reported(blends, tmp_path):
    r = subprocess.run([sys.executable, CLI, "--blend", blends["ok"], "--style", "hatch",
                        "--svg", tmp_path / "a.svg"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == ""             # no "Read blend: …", no "Saved: …"
    r = subprocess.run([sys.executable, CLI, "--blend", blends["nan"], "--style", "hatch",
                        "--svg", tmp_path / "b.svg", "--stats", tmp_path / "b.json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout == "", r.stderr
    lines = r.stderr.splitlines()
    assert lines == ["textart: warning: SurfSphere.001: skipped: surface control point [3, 0] is NaN or infinite."]
    st = json.loads((tmp_path / "b.json").read_text())
    assert st["strokes"] > 10 and any("NaN" in w for w in st["warnings"])
