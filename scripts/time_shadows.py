#!/usr/bin/env python3
"""What cast shadows cost: the teapot text and hatch jobs, whole CLI runs as a user runs them,
with and without ``--shadows``, interleaved (same-run ratio, medians of ``--runs``).

    python scripts/time_shadows.py [--runs 3] [--out FILE.json]

Two settings per style: the CLI defaults, and the settings of ``scripts/bench.py`` (text: line
height 1/50 of the model height; hatch: density 0.0013, z-buffer 1000).  Prints JSON with the
medians of wall time and of the stats' total, the ratios, and the shadow-map seconds.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import _venv  # noqa: E402

_venv.ensure()

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

JOBS = {
    "text": ["--model", "teapot", "--style", "text"],
    "hatch": ["--model", "teapot", "--style", "hatch"],
    "text_bench": ["--model", "teapot", "--style", "text", "--line-height", "0.063"],
    "hatch_bench": ["--model", "teapot", "--style", "hatch", "--density", "0.0013",
                    "--resolution", "1000"],
}


def _once(args, tmp):
    svg, st = os.path.join(tmp, "t.svg"), os.path.join(tmp, "t.json")
    env = dict(os.environ, PYTHONPATH=ROOT)
    t = time.perf_counter()
    subprocess.run([sys.executable, os.path.join(HERE, "textart_batch.py"), *args, "--svg", svg,
                    "--stats", st], check=True, env=env, capture_output=True)
    wall = time.perf_counter() - t
    s = json.load(open(st))
    return wall, s["seconds"]["total"], s["seconds"].get("render.shadow_maps", 0.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--only", nargs="*", default=None, help="job names: " + ", ".join(JOBS))
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    tmp = tempfile.mkdtemp(prefix="time_shadows_")
    res = {}
    for name, args in JOBS.items():
        if a.only and name not in a.only:
            continue
        rec = {"off": [], "on": []}
        for _ in range(max(1, a.runs)):
            rec["off"].append(_once(args + ["--no-shadows"], tmp))
            rec["on"].append(_once(args + ["--shadows"], tmp))
        med = {k: [statistics.median(x[i] for x in v) for i in range(3)] for k, v in rec.items()}
        res[name] = {"wall_off": med["off"][0], "wall_on": med["on"][0],
                     "total_off": med["off"][1], "total_on": med["on"][1],
                     "shadow_map_seconds": med["on"][2],
                     "ratio_wall": med["on"][0] / med["off"][0],
                     "ratio_total": med["on"][1] / med["off"][1], "runs": a.runs}
        print(name, json.dumps(res[name]), flush=True)
    for f in os.listdir(tmp):
        os.unlink(os.path.join(tmp, f))
    os.rmdir(tmp)
    text = json.dumps(res, indent=2, sort_keys=True)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
