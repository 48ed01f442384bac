"""Whole-process timing of the batch CLI (shared by the benchmarks): every headline figure is
the job as a user runs it — ``python scripts/textart_batch.py ...`` from interpreter start to
the output file written — run as a child process.

Per run: wall seconds, CPU seconds (user + system of the child) and the child's OS peak RSS
(``os.wait4`` rusage, ``ru_maxrss``), plus the stage seconds of its ``--stats`` JSON. Several
runs give medians (and the spread). Python's bytecode cache is allowed (as on a user's
machine; the first, untimed warm-up run writes it) unless ``bytecode=False``.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BATCH = os.path.join(HERE, "textart_batch.py")


def python():
    venv = os.path.join(ROOT, ".venv", "bin", "python")
    return venv if os.path.exists(venv) else sys.executable


def run_once(args, out_ext="svg", bytecode=True):
    """One CLI run with ``args`` (list of str) writing a temporary ``--svg`` (or ``--ps``) and
    ``--stats``. Returns dict(wall, cpu, user, sys, rss_mb, stats, bytes)."""
    tmp = tempfile.mkdtemp(prefix="textart_bench_")
    out = os.path.join(tmp, "out." + out_ext)
    st = os.path.join(tmp, "stats.json")
    flag = "--svg" if out_ext == "svg" else "--ps"
    cmd = [python(), BATCH] + list(args) + [flag, out, "--stats", st]
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {err.decode()[-500:]}")
    with open(st) as f:
        stats = json.load(f)
    size = os.path.getsize(out)
    for x in (out, st):
        os.remove(x)
    os.rmdir(tmp)
    return {"wall": wall, "cpu": ru.ru_utime + ru.ru_stime, "user": ru.ru_utime, "sys": ru.ru_stime,
            "rss_mb": ru.ru_maxrss / 1024.0, "stats": stats, "bytes": size}


def measure(args, runs=3, warmup=True, **kw):
    """Median of ``runs`` CLI runs (after an untimed warm-up): wall/cpu/rss medians and ranges,
    the stages (seconds of the run with the median wall time) and its stats."""
    if warmup:
        run_once(args, **kw)
    rs = [run_once(args, **kw) for _ in range(max(1, runs))]
    walls = [r["wall"] for r in rs]
    med = sorted(rs, key=lambda r: r["wall"])[len(rs) // 2]
    stats = {k: v for k, v in med["stats"].items() if k != "seconds"}
    return {
        "command": "python scripts/textart_batch.py " + " ".join(args),
        "runs": len(rs),
        "wall_s": round(statistics.median(walls), 3),
        "wall_range_s": [round(min(walls), 3), round(max(walls), 3)],
        "cpu_s": round(statistics.median([r["cpu"] for r in rs]), 3),
        "sys_s": round(statistics.median([r["sys"] for r in rs]), 3),
        "peak_rss_mb": round(statistics.median([r["rss_mb"] for r in rs]), 1),
        "output_bytes": med["bytes"],
        "stages_s": {k: round(v, 3) for k, v in (med["stats"].get("seconds") or {}).items()},
        "stats": stats,
    }
