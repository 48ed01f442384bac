"""Text style benchmark: teapot (32 patches), line height 1/50 of the model height, cosine shader,
visibility on, SVG written; glyph count, median time, peak memory; 10x glyphs growth ratio."""
import os
import sys
import tempfile
import time
import tracemalloc

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def add_arguments(parser):
    parser.add_argument("--model", default="teapot")
    parser.add_argument("--fraction", type=float, default=50.0, help="line height = model height / FRACTION")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--scale-test", type=float, default=10.0,
                        help="also run with this many times the glyphs (0 to skip)")


def _once(scene, line_height, depth_map, svg_path, **kw):
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.writers.svg import write_svg
    t = time.perf_counter()
    d, st = render_text(scene, line_height=line_height, shader="cosine", depth_map=depth_map, **kw)
    t_render = time.perf_counter() - t
    write_svg(d, svg_path)
    return t_render, time.perf_counter() - t, st


def _measure(scene, line_height, runs, svg_path, depth_map):
    times, renders, st = [], [], None
    for _ in range(max(1, runs)):
        r, total, st = _once(scene, line_height, depth_map, svg_path)
        times.append(total)
        renders.append(r)
    return float(np.median(times)), float(np.median(renders)), st


def run(args):
    from textart_addon.core import models
    from textart_addon.core.pipeline import build_scene
    from textart_addon.core.scene.visibility import zbuffer
    scene = build_scene(model=args.model)
    bb = scene.bbox()
    height = float(bb[1, 2] - bb[0, 2])
    lh = height / args.fraction
    tmp = tempfile.mkdtemp(prefix="bench_text_")
    svg = os.path.join(tmp, "text.svg")
    t = time.perf_counter()
    dm = zbuffer(scene.surfaces, scene.camera, resolution=500)
    t_z = time.perf_counter() - t
    med, med_render, st = _measure(scene, lh, args.runs, svg, dm)
    # the Blender layer's option: world control points on every stroke (render only)
    t = time.perf_counter()
    from textart_addon.core.styles.text.render import render_text
    render_text(scene, line_height=lh, shader="cosine", depth_map=dm, points3d=True)
    t_p3 = time.perf_counter() - t
    tracemalloc.start()
    _once(scene, lh, dm, svg)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    out = {
        "model": args.model, "line_height": lh, "glyphs": st["glyphs"],
        "glyphs_laid_out": st["glyphs_laid_out"], "segments": st["segments"],
        "cubics": st["cubics"], "strokes": st["strokes"],
        "zbuffer_seconds": t_z,
        "seconds_median": med + t_z, "seconds_render_median": med_render,
        "seconds_stages": st["seconds"], "svg_bytes": os.path.getsize(svg),
        "seconds_render_points3d": t_p3,
        "seconds_svg_median": med - med_render,
        "peak_memory_mb": peak / 2 ** 20, "goal_seconds": 1.0,
    }
    if args.scale_test and args.scale_test > 1:
        lh2 = lh / np.sqrt(args.scale_test)
        _once(scene, lh2, dm, svg)            # warm-up at this size too, as for the baseline
        med2, med2_render, st2 = _measure(scene, lh2, 1, svg, dm)
        out["scaled"] = {"line_height": lh2, "glyphs": st2["glyphs"], "seconds": med2,
                         "seconds_render": med2_render,
                         "glyph_ratio": st2["glyphs"] / max(st["glyphs"], 1),
                         "time_ratio": med2 / max(med, 1e-9),
                         "time_per_glyph_ratio": (med2 / st2["glyphs"]) / (med / max(st["glyphs"], 1))}
    try:
        os.remove(svg)
        os.rmdir(tmp)
    except OSError:
        pass
    return out


if __name__ == "__main__":
    import argparse
    import json
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    print(json.dumps(run(ap.parse_args()), indent=2))
