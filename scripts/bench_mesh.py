"""Mesh benchmark (issue 10): the built-in Suzanne (Blender's monkey, subdivision level 2, 15,744
triangles) as a user runs it -- ``textart_batch.py --model suzanne`` with text at 40 lines,
visibility (core z-buffer), SVG written; whole process wall time (median of runs) and OS peak RSS
of the process; hatching the same way; then, in one process, time per drawn glyph on Suzanne and
on the same surface flat-subdivided to 251,904 triangles (ratio: linear = 1)."""
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--lines", type=int, default=40)


def _cli(args_list, runs):
    """Median wall seconds and max OS peak RSS (MB) of ``textart_batch.py ARGS`` subprocesses."""
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    walls, rss = [], []
    for _ in range(max(1, runs)):
        t = time.perf_counter()
        p = subprocess.Popen([sys.executable, os.path.join(ROOT, "scripts", "textart_batch.py")]
                             + args_list, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, ru = os.wait4(p.pid, 0)
        walls.append(time.perf_counter() - t)
        p.returncode = os.waitstatus_to_exitcode(status)
        if p.returncode != 0:
            raise RuntimeError(f"textart_batch.py {' '.join(args_list)} failed: {p.stderr.read().decode()}")
        rss.append(ru.ru_maxrss / 1024.0)
    return float(np.median(walls)), float(max(rss)), walls


def _per_glyph(surfaces, lines, runs):
    from textart_addon.core.pipeline import build_scene
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.scene.visibility import zbuffer
    sc = build_scene(surfaces=surfaces)
    dm = zbuffer(sc.surfaces, sc.camera, resolution=500)
    render_text(sc, lines=lines, depth_map=dm)                 # warm-up
    ts, st = [], None
    for _ in range(max(1, runs)):
        t = time.perf_counter()
        _, st = render_text(sc, lines=lines, depth_map=dm)
        ts.append(time.perf_counter() - t)
    med = float(np.median(ts))
    return {"triangles": int(sum(s.n_triangles for s in sc.surfaces)), "glyphs": st["glyphs"],
            "segments": st["segments"], "pieces": st["pieces"], "cubics": st["cubics"],
            "seconds_render": med, "us_per_glyph": 1e6 * med / max(st["glyphs"], 1),
            "us_per_piece": 1e6 * med / max(st["pieces"], 1), "seconds_stages": st["seconds"]}


def run(args):
    from textart_addon.core import models
    tmp = tempfile.mkdtemp(prefix="bench_mesh_")
    svg = os.path.join(tmp, "suzanne.svg")
    out = {}
    w, rss, all_w = _cli(["--model", "suzanne", "--style", "text", "--lines", str(args.lines),
                          "--svg", svg], args.runs)
    out["text_whole_process"] = {"seconds_median": w, "runs": all_w, "peak_rss_mb": rss,
                                 "svg_bytes": os.path.getsize(svg), "goal_seconds": 1.5}
    w, rss, all_w = _cli(["--model", "suzanne", "--style", "hatch", "--svg", svg], args.runs)
    out["hatch_whole_process"] = {"seconds_median": w, "runs": all_w, "peak_rss_mb": rss,
                                  "svg_bytes": os.path.getsize(svg), "goal_seconds": 1.0}
    small = models.load("suzanne")
    big = small[0].mesh.subdivided(2).surfaces()
    a = _per_glyph(small, args.lines, args.runs)
    b = _per_glyph(big, args.lines, args.runs)
    out["per_glyph_small"], out["per_glyph_250k"] = a, b
    out["per_glyph_ratio"] = b["us_per_glyph"] / a["us_per_glyph"]
    # exact splitting at every triangle edge: a glyph crosses ~sqrt(T) times more edges, so the
    # pieces per glyph grow; the time per exact piece is the linear measure
    out["per_piece_ratio"] = b["us_per_piece"] / a["us_per_piece"]
    out["pieces_per_glyph"] = [a["pieces"] / max(a["glyphs"], 1), b["pieces"] / max(b["glyphs"], 1)]
    out["per_glyph_goal_ratio"] = 1.2
    for f in os.listdir(tmp):
        os.unlink(os.path.join(tmp, f))
    os.rmdir(tmp)
    return out
