"""Plotter benchmark: teapot text -> optimised HPGL, the whole process as a user runs it
(``textart_batch.py --model teapot --plotter --pen P --hpgl OUT --stats ST``, default pen
0.3 mm as the CLI's): median wall and CPU time (user + sys of the child) of several runs, the
load average, OS peak RSS of the process, pen-down / pen-up lengths before and after the
optimisation (the issue's goal: pen-up <= 40 % of the unsorted drawing's) and the estimated plot
time (AxiDraw speeds)."""
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def add_arguments(parser):
    parser.add_argument("--model", default="teapot")
    parser.add_argument("--style", default="text")
    parser.add_argument("--pen", type=float, default=0.3, help="pen width in mm (default 0.3, the CLI's)")
    parser.add_argument("--runs", type=int, default=3)


def _once(args, tmp):
    hp, st = os.path.join(tmp, "plot.hpgl"), os.path.join(tmp, "stats.json")
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "textart_batch.py"), "--model", args.model,
           "--style", args.style, "--plotter", "--pen", str(args.pen), "--hpgl", hp, "--stats", st]
    env = dict(os.environ, PYTHONPATH=ROOT)
    t = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    cpu = ru.ru_utime + ru.ru_stime
    err = p.stderr.read().decode()
    p.stderr.close()
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode:
        raise RuntimeError(f"plotter run failed: {err.strip()}")
    with open(st) as f:
        stats = json.load(f)
    size = os.path.getsize(hp)
    os.remove(hp)
    os.remove(st)
    return wall, cpu, ru.ru_maxrss / 1024.0, stats, size


def run(args):
    tmp = tempfile.mkdtemp(prefix="bench_plotter_")
    walls, cpus, rss = [], [], []
    load = os.getloadavg()[0]
    for _ in range(max(1, args.runs)):
        w, c, r, stats, size = _once(args, tmp)
        walls.append(w)
        cpus.append(c)
        rss.append(r)
    os.rmdir(tmp)
    p = stats["plotter"]
    b, a = p["before"], p["after"]
    return {
        "model": args.model, "style": args.style, "pen_mm": args.pen, "runs": len(walls),
        "seconds_median": float(np.median(walls)), "seconds_runs": walls,
        "cpu_seconds_median": float(np.median(cpus)), "cpu_seconds_runs": cpus,
        "load_average_1min": [load, os.getloadavg()[0]],
        "peak_rss_mb_max": float(max(rss)), "hpgl_bytes": size,
        "strokes": stats.get("strokes"), "pen_lines": a["pen_lifts"],
        "pen_down_mm": a["pen_down_mm"],
        "pen_up_mm_unsorted": b["pen_up_mm"], "pen_up_mm_optimised": a["pen_up_mm"],
        "pen_up_ratio": a["pen_up_mm"] / b["pen_up_mm"] if b["pen_up_mm"] else 0.0,
        "plot_time_s_unsorted": b["time_s"], "plot_time_s_optimised": a["time_s"],
        "seconds_stages": {**stats["seconds"], **{f"plotter.{k}": v for k, v in p["seconds"].items()}},
    }


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    print(json.dumps(run(ap.parse_args()), indent=2))
