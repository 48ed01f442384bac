import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "textart_batch.py")


def _run(args, cwd):
    return subprocess.run([sys.executable, SCRIPT] + args, cwd=cwd, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("args", [["--model", "nosuch"], ["--model", "sphere", "--style", "nostyle"],
                                  ["--model", "sphere", "--lines", "0"], ["--model", "sphere", "--bogus"],
                                  ["--model", "sphere", "--view", "0", "0", "0"],
                                  ["--model", "sphere", "--page", "B9"]])
def test_bad_input_exits_2_with_one_line_and_no_file(tmp_path, args):
    r = _run(args + ["--svg", "out.svg", "--stats", "s.json"], cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("textart: error: "), r.stderr
    assert os.listdir(tmp_path) == []


def test_unwritable_output_exits_2(tmp_path):
    r = _run(["--model", "sphere", "--style", "boundary", "--svg", str(tmp_path / "no" / "x.svg")], cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert os.listdir(tmp_path) == []


def test_boundary_style_from_other_cwd_writes_svg_ps_and_stats(tmp_path):
    r = _run(["--model", "teapot", "--style", "boundary", "--ortho", "--view", "0", "-1", "0.5",
              "--page", "A5-landscape", "--opt", "iso=1", "--resolution", "400",
              "--svg", "t.svg", "--ps", "t.eps", "--stats", "t.json"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    st = json.loads((tmp_path / "t.json").read_text())
    assert st["strokes"] > 50 and st["curves"] > 100 and st["style"] == "boundary"
    assert st["page_mm"] == [210.0, 148.0]
    assert {"scene", "render", "write", "total"} <= set(st["seconds"])
    svg = (tmp_path / "t.svg").read_text()
    assert 'width="210mm"' in svg and svg.count('inkscape:groupmode="layer"') >= 20
    assert (tmp_path / "t.eps").read_text().startswith("%!PS-Adobe-3.0 EPSF-3.0")
    assert sorted(os.listdir(tmp_path)) == ["t.eps", "t.json", "t.svg"]


def test_frames_and_frame_paths():
    from textart_addon.core.pipeline import parse_frames, frame_path
    from textart_addon.core.errors import InputError
    assert parse_frames("5") == [5]
    assert parse_frames("1-24") == list(range(1, 25))
    assert parse_frames("1-10:2") == [1, 3, 5, 7, 9]
    assert parse_frames("1,3-4,3") == [1, 3, 4]
    assert parse_frames("-2-1") == [-2, -1, 0, 1]
    for bad in ("", "a", "3-1", "1-5:0", "1-"):
        with pytest.raises(InputError):
            parse_frames(bad)
    assert frame_path("out_####.svg", 7) == "out_0007.svg"
    assert frame_path("f#/x_##.svg", 12) == "f12/x_12.svg"
    assert frame_path("plain.svg", 3) == "plain.svg" and frame_path(None, 3) is None


@pytest.mark.parametrize("args", [["--model", "sphere", "--frames", "1-3", "--svg", "o_####.svg"],
                                  ["--model", "sphere", "--save", "o.blend", "--svg", "o.svg"]])
def test_frames_and_save_need_a_blender_scene(tmp_path, args):
    r = _run(args, cwd=tmp_path)
    assert r.returncode == 2 and "needs a Blender scene" in r.stderr, r.stderr
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("vis", ["cycles", "bvh"])
def test_blender_visibility_needs_a_blender_scene(tmp_path, vis):
    r = _run(["--model", "sphere", "--visibility", vis, "--svg", "o.svg"], cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert f"--visibility {vis} needs a Blender scene" in lines[0] and "zbuffer" in lines[0]
    assert os.listdir(tmp_path) == []


def test_model_visibility_is_zbuffer(tmp_path):
    r = _run(["--model", "sphere", "--style", "boundary", "--visibility", "zbuffer", "--resolution", "200",
              "--stats", "s.json"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "s.json").read_text())["visibility"] == "zbuffer"
    r = _run(["--model", "sphere", "--visibility", "raytrace", "--svg", "o.svg"], cwd=tmp_path)
    assert r.returncode == 2 and "--visibility" in r.stderr and not (tmp_path / "o.svg").exists()


@pytest.mark.parametrize("with_thread", [False, True])
def test_exit_process_runs_atexit_flushes_and_keeps_the_status(tmp_path, with_thread):
    """The script's fast exit (no interpreter teardown) still runs the atexit handlers, flushes
    buffered output into a pipe and a file, and exits with the status; with another thread alive
    it takes the ordinary sys.exit path with the same result."""
    code = (
        "import atexit, sys, threading, time\n"
        "from textart_addon.cli.command import exit_process\n"
        f"if {with_thread}: threading.Thread(target=time.sleep, args=(0.2,)).start()\n"
        "atexit.register(lambda: print('atexit ran', end=''))\n"
        "f = open(sys.argv[1], 'w'); sys.stdout = f\n"
        "print('x' * 70000, end='')\n"
        "sys.stdout = sys.__stdout__; f.flush(); f.close()\n"
        "print('buffered-', end='')\n"
        "exit_process(3)\n")
    out = tmp_path / "o.txt"
    r = subprocess.run([sys.executable, "-c", code, str(out)], cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 3, r.stderr
    assert r.stdout == "buffered-atexit ran"
    assert out.read_text() == "x" * 70000


def test_successful_run_leaves_no_temporary_and_help_reaches_a_pipe_whole(tmp_path):
    """Whole runs through the fast exit: the output and stats are complete and nothing else is
    left in the output folder; ``--help`` into a pipe arrives whole (it is the parser's text)."""
    r = _run(["--model", "sphere", "--style", "hatch", "--density", "0.01", "--resolution", "200",
              "--svg", "s.svg", "--stats", "s.json"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path)) == ["s.json", "s.svg"]
    assert (tmp_path / "s.svg").read_text().rstrip().endswith("</svg>")
    st = json.loads((tmp_path / "s.json").read_text())
    assert st["style"] == "hatch" and st["curves"] > 0
    env = dict(os.environ, COLUMNS="80")
    h = subprocess.run([sys.executable, SCRIPT, "--help"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=60, env=env)
    os.environ["COLUMNS"], old = "80", os.environ.get("COLUMNS")
    try:
        from textart_addon.cli import build_parser
        want = build_parser().format_help()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old
    assert h.returncode == 0 and len(want) > 4000
    assert h.stdout == want


def test_profiling_the_script_still_writes_the_profile(tmp_path):
    """``python -m cProfile -o F scripts/textart_batch.py ...`` writes F after the script returns:
    with a profiler active the script exits the ordinary way."""
    prof = tmp_path / "run.prof"
    r = subprocess.run([sys.executable, "-m", "cProfile", "-o", str(prof), SCRIPT, "--model", "sphere",
                        "--style", "boundary", "--resolution", "200", "--svg", "s.svg"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    import pstats
    assert pstats.Stats(str(prof)).total_calls > 1000


def test_script_loads_without_gc_then_collects_as_usual():
    """The script switches the cyclic collector off only while its modules load: afterwards it is
    on again and the loaded objects are frozen (out of every later collection)."""
    code = ("import gc, runpy, sys\n"
            f"runpy.run_path({SCRIPT!r}, run_name='loaded')\n"
            "print(gc.isenabled(), gc.get_freeze_count() > 10000, 'numpy' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["True", "True", "True"]


def test_a_hatch_run_imports_only_what_it_needs(tmp_path):
    """Start-up is part of every run's cost (issue 13): a hatch run of a built-in model loads no
    font, plotter, farm, shapely/scipy or Blender module."""
    code = ("import runpy, sys\n"
            f"ns = runpy.run_path({SCRIPT!r}, run_name='loaded')\n"
            "rc = ns['main'](['--model', 'sphere', '--style', 'hatch', '--density', '0.01',\n"
            "                 '--resolution', '200', '--svg', sys.argv[1]])\n"
            "heavy = ('fontTools', 'vpype', 'dask', 'distributed', 'scipy', 'shapely', 'bpy',\n"
            "         'textart_addon.core.styles.text', 'textart_addon.farm.job')\n"
            "print(rc, sorted({m.split('.')[0] if not m.startswith('textart') else m\n"
            "                  for m in sys.modules if m.startswith(heavy)}))\n")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "h.svg")], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "0 []", r.stdout
