"""Mesh benchmark (issue 10): the built-in Suzanne (Blender's monkey, subdivision level 2, 15,744
triangles) as a user runs it -- ``textart_batch.py --model suzanne`` with text at 40 lines,
visibility (core z-buffer), SVG written; whole process wall time (median of runs) and OS peak RSS
of the process; hatching the same way; then, in one process, time per drawn glyph (CPU seconds of
the render / glyphs: the headline ratio; wall and the composition stage alone reported too) on
Suzanne and on the same surface flat-subdivided to 251,904 triangles (ratio: linear = 1), and the
one-off setup per mesh (islands, indices, z-buffer)."""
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
    parser.add_argument("--smooth", action="store_true",
                        help="also a UV sphere of 16k vs 262k triangles (every triangle its own map)")


def _cli(args_list, runs):
    """Median wall seconds, max OS peak RSS (MB), the wall runs and the median CPU seconds
    (user + sys of the child) of ``textart_batch.py ARGS`` subprocesses."""
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    walls, rss, cpu = [], [], []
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
        cpu.append(ru.ru_utime + ru.ru_stime)
    return float(np.median(walls)), float(max(rss)), walls, float(np.median(cpu))


def _prepared(surfaces, lines):
    """A scene of ``surfaces`` with its depth map, indices built and one warm-up render."""
    from textart_addon.core.pipeline import build_scene
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.scene.visibility import zbuffer
    sc = build_scene(surfaces=surfaces)
    dm = zbuffer(sc.surfaces, sc.camera, resolution=500)
    render_text(sc, lines=lines, depth_map=dm)                 # warm-up
    return sc, dm


def _timed(prep, lines):
    """One render of a prepared scene: ``(wall s, CPU s, composition-stage wall s, stats)``."""
    from textart_addon.core.styles.text.render import render_text
    sc, dm = prep
    t, c = time.perf_counter(), time.process_time()
    _, st = render_text(sc, lines=lines, depth_map=dm)
    return time.perf_counter() - t, time.process_time() - c, st["seconds"]["compose+approximate"], st


def _summary(sc, runs):
    """Medians of ``runs`` (list of ``_timed`` results) per render, per glyph, per piece."""
    wall, cpu, comp = (float(np.median([r[i] for r in runs])) for i in range(3))
    st = runs[-1][3]
    g = max(st["glyphs"], 1)
    return {"triangles": int(sum(s.n_triangles for s in sc.surfaces)), "glyphs": st["glyphs"],
            "segments": st["segments"], "pieces": st["pieces"], "cubics": st["cubics"],
            "seconds_render_wall": wall, "seconds_render_cpu": cpu,
            "us_per_glyph_wall": 1e6 * wall / g, "us_per_glyph_cpu": 1e6 * cpu / g,
            "us_per_glyph_compose": 1e6 * comp / g,
            "us_per_piece_cpu": 1e6 * cpu / max(st["pieces"], 1),
            "seconds_stages": st["seconds"]}


def _per_glyph(surfaces, lines, runs):
    """Text on ``surfaces`` in one process: the render (``render_text``: layout, cull, shading,
    composition, drawing) timed in wall and CPU seconds, and its composition stage alone, per
    drawn glyph (the depth map and the surfaces' indices are built before; warm-up run first)."""
    prep = _prepared(surfaces, lines)
    return _summary(prep[0], [_timed(prep, lines) for _ in range(max(1, runs))])


def _per_glyph_pair(small, big, lines, runs):
    """``_per_glyph`` of two meshes with their renders alternated (small, big, small, ...), so
    that both medians see the same machine load (a shared, noisy machine)."""
    pa, pb = _prepared(small, lines), _prepared(big, lines)
    ra, rb = [], []
    for _ in range(max(1, runs)):
        ra.append(_timed(pa, lines))
        rb.append(_timed(pb, lines))
    return _summary(pa[0], ra), _summary(pb[0], rb)


def _setup(mesh):
    """CPU seconds to make a mesh drawable: islands, welding, affine maps, split segments and
    both grids, the z-buffer (O(triangles), paid once per drawing, not per glyph)."""
    from textart_addon.core.geometry.mesh import TriMesh
    from textart_addon.core.pipeline import build_scene
    from textart_addon.core.scene.visibility import zbuffer
    c = time.process_time()
    m = TriMesh(mesh.positions, mesh.triangles, mesh.uvs, mesh.normals, name=mesh.name)
    S = m.surfaces()
    for s in S:
        s._segment_grid(), s._index()
    sc = build_scene(surfaces=S)
    zbuffer(sc.surfaces, sc.camera, resolution=500)
    return time.process_time() - c


def run(args):
    from textart_addon.core import models
    tmp = tempfile.mkdtemp(prefix="bench_mesh_")
    svg = os.path.join(tmp, "suzanne.svg")
    out = {"load_average_at_start": list(os.getloadavg())}
    w, rss, all_w, cpu = _cli(["--model", "suzanne", "--style", "text", "--lines", str(args.lines),
                               "--svg", svg], args.runs)
    out["text_whole_process"] = {"seconds_median": w, "runs": all_w, "peak_rss_mb": rss, "cpu_seconds_median": cpu,
                                 "svg_bytes": os.path.getsize(svg), "goal_seconds": 1.5}
    w, rss, all_w, cpu = _cli(["--model", "suzanne", "--style", "hatch", "--svg", svg], args.runs)
    out["hatch_whole_process"] = {"seconds_median": w, "runs": all_w, "peak_rss_mb": rss, "cpu_seconds_median": cpu,
                                  "svg_bytes": os.path.getsize(svg), "goal_seconds": 1.0}
    small = models.load("suzanne")
    # the same piecewise-linear surface with 16x the triangles (flat subdivision x2): planar
    # affine regions of 16 triangles, composed as one piece each (exact)
    big = small[0].mesh.subdivided(2).surfaces()
    a, b = _per_glyph_pair(small, big, args.lines, args.runs)
    out["per_glyph_small"], out["per_glyph_250k"] = a, b
    out["per_glyph_ratio"] = b["us_per_glyph_cpu"] / a["us_per_glyph_cpu"]          # headline
    out["per_glyph_ratio_wall"] = b["us_per_glyph_wall"] / a["us_per_glyph_wall"]
    out["per_glyph_ratio_compose"] = b["us_per_glyph_compose"] / a["us_per_glyph_compose"]
    out["pieces_per_glyph"] = [a["pieces"] / max(a["glyphs"], 1), b["pieces"] / max(b["glyphs"], 1)]
    out["per_glyph_goal_ratio"] = 1.2
    out["setup_cpu_seconds"] = {"small": _setup(small[0].mesh), "250k": _setup(big[0].mesh)}
    if args.smooth:
        # a mesh whose every triangle has its own map (a UV sphere): pieces per glyph grow with
        # the triangle density under exact splitting; the time per piece is the linear measure
        from textart_addon.core.geometry.mesh import uv_sphere_mesh
        sa, sb = _per_glyph_pair(uv_sphere_mesh(128, 64).surfaces(), uv_sphere_mesh(512, 256).surfaces(),
                                 args.lines, max(args.runs, 5))
        sm = {"small": sa, "big": sb,
              "per_piece_ratio": sb["us_per_piece_cpu"] / sa["us_per_piece_cpu"],     # the goal
              "per_glyph_ratio": sb["us_per_glyph_cpu"] / sa["us_per_glyph_cpu"],
              "per_piece_ratio_wall": sb["seconds_render_wall"] / max(sb["pieces"], 1)
                                      / (sa["seconds_render_wall"] / max(sa["pieces"], 1)),
              "pieces_per_glyph": [sa["pieces"] / max(sa["glyphs"], 1), sb["pieces"] / max(sb["glyphs"], 1)],
              "per_piece_goal_ratio": 1.2}
        out["smooth_sphere"] = sm
        print(f"smooth UV sphere {sa['triangles']:,} -> {sb['triangles']:,} triangles (CPU of the render, "
              f"medians of {max(args.runs, 5)} alternated renders): per exact piece {sm['per_piece_ratio']:.2f}x (goal <= 1.2x; "
              f"{sa['us_per_piece_cpu']:.2f} -> {sb['us_per_piece_cpu']:.2f} us), per glyph "
              f"{sm['per_glyph_ratio']:.2f}x ({sa['us_per_glyph_cpu']:.0f} -> {sb['us_per_glyph_cpu']:.0f} us; "
              f"pieces per glyph {sm['pieces_per_glyph'][0]:.1f} -> {sm['pieces_per_glyph'][1]:.1f})",
              file=sys.stderr)
    for f in os.listdir(tmp):
        os.unlink(os.path.join(tmp, f))
    os.rmdir(tmp)
    return out
