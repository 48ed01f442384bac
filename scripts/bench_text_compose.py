#!/usr/bin/env python3
"""Composition through the whole text pipeline: µs per glyph segment of render_text's
``compose+approximate`` stage (split at knot lines, exact composition, page projection, cubic
fit with its guaranteed bound, the merge back into segment order, render_text's own array work).

    python scripts/bench_text_compose.py [--runs 5] [--line-height 0.063] [--against DIR]

Every run is a fresh process, as a user runs the CLI (cold caches, first-touch memory counted):
teapot, cosine shader, z-buffer 500, the given line height (0.063 ≈ 9.8k glyphs, 223k segments).
Reported: the median over ``--runs`` of the stage's µs per segment (wall), the median of the same
stage in a second, warm render of the same process, and the process CPU time of the cold render;
``cpu_*``: the same stage timed by process CPU time in a second process (the number to trust on a
busy machine, where wall time also counts the other processes' turns).
``--against DIR``: another checkout (e.g. the commit before a change) run alternately with this
one, pair by pair, and the median of the per-pair ratios.
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CHILD = r"""
import json, resource, sys, time
from textart_addon.core.pipeline import build_scene
from textart_addon.core.scene.visibility import zbuffer
import textart_addon.core.styles.text.render as R
from textart_addon.core.styles.text.render import render_text
lh = float(sys.argv[1])
if sys.argv[2] == "cpu":          # stage seconds as process CPU time (robust on a busy machine)
    R.time = type("T", (), {"perf_counter": staticmethod(time.process_time)})
scene = build_scene(model="teapot")
dm = zbuffer(scene.surfaces, scene.camera, resolution=500)
out = {}
for key in ("cold", "warm"):
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    d, st = render_text(scene, line_height=lh, shader="cosine", depth_map=dm)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    out[key] = {"stage": st["seconds"]["compose+approximate"], "segments": st["segments"],
                "cpu": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
                "sys": r1.ru_stime - r0.ru_stime, "total": sum(st["seconds"].values())}
print(json.dumps(out))
"""


def _child(root, lh):
    env = dict(os.environ, PYTHONPATH=root, TEXTART_NO_REEXEC="1")
    out = {}
    for mode in ("wall", "cpu"):
        r = subprocess.run([sys.executable, "-c", CHILD, str(lh), mode], env=env, cwd=root,
                           capture_output=True, text=True, check=True)
        res = json.loads(r.stdout.strip().splitlines()[-1])
        out.update(res if mode == "wall" else {"cpu_" + k: v for k, v in res.items()})
    return out


def _summary(runs):
    us = lambda k, f: float(np.median([1e6 * r[k][f] / r[k]["segments"] for r in runs]))
    return {"segments": runs[0]["cold"]["segments"],
            "us_per_segment_cold": us("cold", "stage"), "us_per_segment_warm": us("warm", "stage"),
            "cpu_us_per_segment_cold": us("cpu_cold", "stage"),
            "cpu_us_per_segment_warm": us("cpu_warm", "stage"),
            "render_cpu_seconds_cold": float(np.median([r["cold"]["cpu"] for r in runs])),
            "render_sys_seconds_cold": float(np.median([r["cold"]["sys"] for r in runs])),
            "runs": len(runs)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--line-height", type=float, default=0.063)
    ap.add_argument("--against", help="another checkout, run alternately (same-run ratios)")
    args = ap.parse_args(argv)
    mine, other = [], []
    for _ in range(max(1, args.runs)):
        mine.append(_child(ROOT, args.line_height))
        if args.against:
            other.append(_child(os.path.abspath(args.against), args.line_height))
    out = {"this": _summary(mine), "line_height": args.line_height, "goal_us_per_segment": 2.0}
    if args.against:
        out["against"] = _summary(other)
        out["against_dir"] = args.against
        for k in ("cold", "warm", "cpu_cold", "cpu_warm"):
            ratios = [a[k]["stage"] / b[k]["stage"] for a, b in zip(mine, other)]
            out[f"ratio_{k}_median"] = float(np.median(ratios))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
