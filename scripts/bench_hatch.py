"""Hatching benchmark (paper 001): the teapot with about 2,000 isocurves, visibility on, SVG written.

Reports the curve count, the median time of ``render_hatch`` with a depth map built once per camera
(the z-buffer is timed separately, as is the SVG writer), peak Python memory (tracemalloc) and the
growth when ξ is divided by 10 (about 10× the curves): ``time_ratio / curve_ratio`` ≈ 1 is linear.
"""
import os
import statistics
import sys
import tempfile
import time
import tracemalloc

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def add_arguments(parser):
    parser.add_argument("--model", default="teapot")
    parser.add_argument("--density", type=float, default=0.0013,
                        help="ξ (0.0013 gives about 2,000 curves on the teapot)")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--resolution", type=int, default=1000, help="z-buffer pixels (larger side)")
    parser.add_argument("--scale", type=float, default=10.0,
                        help="curve-count factor of the growth run (ξ / scale); 0 skips it")
    parser.add_argument("--svg", default=None, help="keep the SVG here (default: a temp file)")
    parser.add_argument("--output", default="polyline", choices=["polyline", "cubic"],
                        help="hatch output (both fitted to the exact curves within --tolerance)")
    parser.add_argument("--tolerance", type=float, default=0.05, help="page mm")
    parser.add_argument("--taper", type=float, default=None,
                        help="taper_mm (Section V zero-set tapers; default: render_hatch's)")
    return parser


def _scene(model):
    from textart_addon.core import models
    from textart_addon.core.scene.camera import Camera
    from textart_addon.core.scene.lights import Light, Scene
    S = models.load(model)
    cam = Camera.from_view(S, (1, -1.5, 0.8))
    return Scene(S, cam, [Light.directional((1, -0.5, 1))])


def _time(fn, runs):
    ts = []
    out = None
    for _ in range(max(1, runs)):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def run(args):
    from textart_addon.core.styles.hatch.render import render_hatch
    from textart_addon.core.scene.visibility import zbuffer
    from textart_addon.core.writers.svg import write_svg
    sc = _scene(args.model)
    kw = {"output": getattr(args, "output", "polyline"), "tolerance": getattr(args, "tolerance", 0.05)}
    if getattr(args, "taper", None) is not None:
        kw["taper_mm"] = args.taper
    t_zb, dm = _time(lambda: zbuffer(sc.surfaces, sc.camera, resolution=args.resolution), 1)
    render_hatch(sc, density=args.density, depth_map=dm, **kw)             # warm-up
    t, (drawing, st) = _time(lambda: render_hatch(sc, density=args.density, depth_map=dm, **kw), args.runs)
    path = args.svg or os.path.join(tempfile.mkdtemp(prefix="bench_hatch_"), "teapot_hatch.svg")
    t_svg, _ = _time(lambda: write_svg(drawing, path), 1)
    tracemalloc.start()
    render_hatch(sc, density=args.density, depth_map=dm, **kw)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    res = {
        "model": args.model, "density": args.density, "curves": st["curves"],
        "strokes": st["strokes"], "levels": st["levels"], "pairs": st["pairs"],
        "options": kw, "error_bound_mm": round(st["error_bound"], 5),
        "tapered_ends": st["tapered_ends"],
        "seconds_median": round(t, 4), "goal_seconds": 0.25, "meets_goal": bool(t <= 0.25),
        "stages": {k: round(v, 4) for k, v in st["seconds"].items()},
        "zbuffer_seconds": round(t_zb, 4), "zbuffer_resolution": args.resolution,
        "svg_seconds": round(t_svg, 4), "svg_bytes": os.path.getsize(path),
        "svg": path if args.svg else None,
        "peak_memory_mb": round(peak / 2 ** 20, 2), "runs": args.runs,
    }
    if args.scale and args.scale > 0:
        xi2 = args.density / args.scale
        t2, (_, st2) = _time(lambda: render_hatch(sc, density=xi2, depth_map=dm, **kw), max(1, args.runs // 2))
        cr = st2["curves"] / max(st["curves"], 1)
        tr = t2 / t
        res["growth"] = {"density": xi2, "curves": st2["curves"], "seconds_median": round(t2, 4),
                         "curve_ratio": round(cr, 2), "time_ratio": round(tr, 2),
                         "time_per_curve_ratio": round(tr / cr, 3)}
    if not args.svg:                      # the temporary SVG was only written to time it
        import shutil
        shutil.rmtree(os.path.dirname(path), ignore_errors=True)
    return res


if __name__ == "__main__":
    import argparse
    import json
    ap = add_arguments(argparse.ArgumentParser(description=__doc__.splitlines()[0]))
    print(json.dumps(run(ap.parse_args()), indent=2))
