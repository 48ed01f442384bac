"""Blender operator on the teapot: text style, curve objects out, Cycles depth pass (goal <= 3 s).

``python scripts/bench.py blender [--blend FILE] [--style text|hatch] [--repeat N]`` (needs bpy).
Builds the 32-patch teapot scene of ``make_teapot_blend.py`` in memory unless ``--blend`` is given,
runs ``bpy.ops.textart.generate()`` and reports the median wall time and the stage times.
"""
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def add_arguments(parser):
    parser.add_argument("--blend", help="a .blend file (default: the teapot built in memory)")
    parser.add_argument("--style", choices=["text", "hatch"], default="text")
    parser.add_argument("--output-type", choices=["curves", "grease_pencil"], default="curves")
    parser.add_argument("--visibility", choices=["cycles", "bvh", "zbuffer"], default="cycles")
    parser.add_argument("--resolution", type=int, default=1000, help="depth map pixels (longer side)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--line-height", type=float, default=0.063,
                        help="text line height (world units): 0.063 is the text bench's 1x case "
                             "(about 9.8k glyphs on the teapot), not the panel's 12-line default")


def run(args):
    try:
        import bpy
    except ImportError as exc:
        return {"error": f"the bpy module is needed ({exc})"}
    import textart_addon
    if args.blend:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
    else:
        from make_teapot_blend import build_teapot_scene
        build_teapot_scene()
    if not hasattr(bpy.types.Scene, "textart"):
        textart_addon.register()
    s = bpy.context.scene.textart
    s.style = args.style.upper()
    s.output = args.output_type.upper()
    s.visibility = args.visibility.upper()
    s.resolution = args.resolution
    if args.style == "text" and args.line_height:
        s.line_height = args.line_height              # the text bench's glyph count
    from textart_addon.blender import run as tr
    times, last = [], None
    for _ in range(max(1, args.repeat)):
        t0 = time.perf_counter()
        res = bpy.ops.textart.generate()
        times.append(time.perf_counter() - t0)
        if res != {'FINISHED'}:
            return {"error": f"generate returned {sorted(res)}"}
    # one more run through the Python pipeline for the stage breakdown
    # (its progress calls give the worst Esc latency: the longest stretch without a call)
    calls = []
    t_start = time.perf_counter()
    objs, drawing, stats, job = tr.generate(
        bpy.context, s, progress=lambda f, m="": calls.append((time.perf_counter(), f, m)))
    t_end = time.perf_counter()
    marks = [(t_start, None, "start")] + calls + [(t_end, None, "end")]
    gaps = [(b[0] - a[0], f"{a[2]} -> {b[2]}") for a, b in zip(marks, marks[1:])]
    worst = max(gaps) if gaps else (0.0, "")
    coll = bpy.data.collections["TextArt"]
    n_splines = sum(len(o.data.splines) for o in coll.objects if o.type == 'CURVE')
    surfaces = sum(1 for o in bpy.context.scene.objects if o.type == 'SURFACE')
    return {
        "scene": args.blend or "teapot (32 NURBS surface objects, in memory)",
        "style": args.style, "output": args.output_type, "visibility": args.visibility,
        "depth_resolution": args.resolution, "surfaces": surfaces,
        "line_height": args.line_height if args.style == "text" else None,
        "objects": len(coll.objects), "splines": n_splines,
        "strokes": stats.get("strokes"), "glyphs": stats.get("glyphs"), "curves": stats.get("curves"),
        "seconds_median": statistics.median(times), "seconds_all": times,
        "stages": {k: round(v, 4) for k, v in stats.get("seconds", {}).items()},
        "goal_seconds": 3.0,
        "progress_calls": len(calls),
        "cancel_latency_worst_s": round(worst[0], 4), "cancel_latency_worst_stage": worst[1],
    }


if __name__ == "__main__":
    import argparse
    import json
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap)
    print(json.dumps(run(ap.parse_args()), indent=2))
