"""Dense Blender output: the teapot in text with ~13.9k glyphs, click to evaluated objects, per output type.

``python scripts/bench.py blender-dense [--lines N] [--repeat N] [--types auto,hair,curves,grease_pencil,auto_pinned]``
(needs bpy). Each run is ``bpy.ops.textart.generate()`` followed by Blender's own evaluation of
the new objects (``view_layer.update()`` + ``evaluated_depsgraph_get()``), i.e. what a click
costs until the viewport can draw. Reports medians of ``--repeat`` runs per output type and
the stage times of the operator's last run; goal <= 3 s for the default type ('auto').
Every click lays the text out anew (Layout: Per Frame); ``auto_pinned`` is the Automatic output
with the text layout pinned by an earlier click (Layout: Pinned, a later frame of an animation).
"""
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:            # make_teapot_blend lives next to this file
    sys.path.insert(0, HERE)


def add_arguments(parser):
    parser.add_argument("--lines", type=int, default=52, help="text lines (52: ~13.9k glyphs)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--types", default="auto,hair,curves,grease_pencil,auto_pinned")
    parser.add_argument("--visibility", choices=["cycles", "bvh", "zbuffer"], default="cycles")
    parser.add_argument("--resolution", type=int, default=1000)


def _evaluated_points(bpy, coll):
    dg = bpy.context.evaluated_depsgraph_get()
    n = 0
    for o in coll.objects:
        ev = o.evaluated_get(dg)
        if o.type == 'CURVE':
            n += sum(len(sp.points) + len(sp.bezier_points) for sp in o.data.splines)
        elif o.type == 'CURVES':
            n += len(ev.data.points)
        elif o.type == 'GREASEPENCIL':
            n += sum(len(d.drawing.attributes["position"].data) for la in o.data.layers for d in la.frames)
    return n


def run(args):
    try:
        import bpy
    except ImportError as exc:
        return {"error": f"the bpy module is needed ({exc})"}
    import textart_addon
    from make_teapot_blend import build_teapot_scene
    from textart_addon.blender import output
    build_teapot_scene()
    if not hasattr(bpy.types.Scene, "textart"):
        textart_addon.register()
    s = bpy.context.scene.textart
    s.style, s.lines = 'TEXT', int(args.lines)
    s.visibility, s.resolution = args.visibility.upper(), int(args.resolution)
    if hasattr(s, "frame_layout"):  # every click lays the text out (a pinned layout skips that:
        s.frame_layout = 'PER-FRAME'                     # measured apart, as 'auto_pinned')
    res = {"scene": "teapot (32 NURBS surface objects), text", "lines": args.lines,
           "auto_hair_points": output.AUTO_HAIR_POINTS, "goal_seconds_default_type": 3.0,
           "bpy": ".".join(map(str, bpy.app.version)), "types": {}}
    for typ in [t.strip().upper() for t in args.types.split(",") if t.strip()]:
        pinned = typ == "AUTO_PINNED"
        if pinned and not hasattr(s, "frame_layout"):
            continue
        if pinned:                  # Automatic output, the text layout pinned by a first click
            s.frame_layout = 'FIRST'
            bpy.ops.textart.generate()
        s.output = "AUTO" if pinned else typ
        times, stages, cpu = [], None, []
        for _ in range(max(1, args.repeat)):
            bpy.ops.textart.clear() if bpy.ops.textart.clear.poll() else None
            c0, t0 = time.process_time(), time.perf_counter()
            r = bpy.ops.textart.generate()
            t1 = time.perf_counter()
            bpy.context.view_layer.update()
            bpy.context.evaluated_depsgraph_get()
            t2, c2 = time.perf_counter(), time.process_time()
            cpu.append(c2 - c0)             # user + sys of this process, every thread
            if r != {'FINISHED'}:
                res["types"][typ] = {"error": f"generate returned {sorted(r)}"}
                break
            times.append((t2 - t0, t1 - t0))
        else:
            coll = bpy.data.collections["TextArt"]
            stats_line = s.last_stats
            res["types"][typ] = {
                "seconds_median": round(statistics.median(t for t, _ in times), 3),
                "operator_seconds_median": round(statistics.median(o for _, o in times), 3),
                "cpu_seconds_median": round(statistics.median(cpu), 3),
                "seconds_all": [round(t, 3) for t, _ in times],
                "object_types": sorted({o.type for o in coll.objects}),
                "points": _evaluated_points(bpy, coll),
                "panel": stats_line,
            }
        if hasattr(s, "frame_layout"):
            s.frame_layout = 'PER-FRAME'
    from textart_addon.blender import run as tr
    _o, _d, stats, _job = tr.generate(bpy.context, s)
    res["glyphs"] = stats.get("glyphs")
    res["stages_last_run"] = {k: round(v, 3) for k, v in stats.get("seconds", {}).items()}
    return res


if __name__ == "__main__":
    import argparse
    import json
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap)
    print(json.dumps(run(ap.parse_args()), indent=2))
