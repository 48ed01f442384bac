"""Animation frames: serial ``--frames`` vs ``--workers N`` local Dask workers (needs bpy + Dask).

``python scripts/bench.py frames [--frames 12] [--workers 2] [--repeat 3] [--line-height H]
[--visibility zbuffer]``
builds the 32-patch teapot turning about z (``make_teapot_blend.py --animate``), renders frames
1..F as SVG with the serial CLI and with the Dask farm, alternating the order in each repeat (same
run), checks that the farm's files are byte-identical to the serial ones, and reports whole-command
wall times (as a user runs them: process start, imports, cluster start included), medians, the
same-run speed-up, OS peak RSS and the Dask path's overheads per frame:

* ``cluster_s``: starting the local cluster (worker processes up);
* ``task_overhead_s``: per frame, worker time outside the CLI's own run (task wrapper, file reuse);
* ``dask_cpu_s_per_frame``: (farm CPU - serial CPU) / frames, user + system time of every process
  (the part of the overhead that does not depend on how busy the machine is);
* ``extra_core_s_per_frame``: (workers x farm wall - serial wall) / frames: the core-seconds each
  frame costs more on the Dask path than serially (cluster start, imports per worker, idle while
  frame 1 fixes the layout, scheduling);
* from the tasks' own clocks (``at_s`` in the summary; frames and depth passes rendered ahead):
  ``first_task_at_s`` (job start -> first task on a worker: cluster start, bpy import, .blend
  open), ``layout_at_s`` (-> layout frame done), ``worker_idle_s`` (summed over the workers: time
  between the first task's start and the last task's end in which a worker ran none) and
  ``tail_s`` (the last worker's finish after the first one's).

The acceptance line (issue 15: speed-up >= 1.6x) is printed on stderr and kept as ``"headline"``
in the JSON; ``load_average`` says how busy the machine was (the ratio only means something on
an otherwise idle machine: the farm needs both cores).
"""
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BATCH = os.path.join(HERE, "textart_batch.py")

_WRAP = ("import resource, subprocess, sys, time, json; t = time.perf_counter(); "
         "r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True); "
         "print(json.dumps({'rc': r.returncode, 'wall': time.perf_counter() - t, 'err': r.stderr[-400:], "
         "'peak_rss_mb': resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, "
         "'cpu': resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime "
         "+ resource.getrusage(resource.RUSAGE_CHILDREN).ru_stime}))")


def add_arguments(parser):
    parser.add_argument("--frames", type=int, default=12, help="frames 1..F (default 12)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--line-height", type=float, default=None,
                        help="fixed text line height (no first-frame layout step)")
    parser.add_argument("--visibility", choices=["cycles", "bvh", "zbuffer"], default=None,
                        help="hidden-line test (default: the CLI's, Cycles' depth pass)")
    parser.add_argument("--keep", help="keep the outputs in this folder")


def _timed(cmd, env):
    """Run ``cmd`` in a fresh wrapper process: wall seconds, exit status, OS peak RSS (MB) of
    the largest process of the command (worker processes included)."""
    r = subprocess.run([sys.executable, "-c", _WRAP] + cmd, capture_output=True, text=True, env=env)
    return json.loads(r.stdout)


def _identical(a, b, n):
    return all(open(os.path.join(a, f"f_{i:04d}.svg"), "rb").read()
               == open(os.path.join(b, f"f_{i:04d}.svg"), "rb").read() for i in range(1, n + 1))


def run(args):
    try:
        import distributed  # noqa: F401
        import importlib.util
        if importlib.util.find_spec("bpy") is None:
            raise ImportError("no bpy module")
    except ImportError as exc:
        return {"error": f"bpy and dask[distributed] are needed ({exc})"}
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT] + [p for p in os.environ.get(
        "PYTHONPATH", "").split(os.pathsep) if p]))
    work = args.keep or tempfile.mkdtemp(prefix="textart-bench-frames-")
    os.makedirs(work, exist_ok=True)
    try:
        blend = os.path.join(work, "teapot_anim.blend")
        subprocess.run([sys.executable, os.path.join(HERE, "make_teapot_blend.py"), "--output", blend,
                        "--animate", str(args.frames)], check=True, capture_output=True, env=env)
        base = [sys.executable, BATCH, "--blend", blend, "--frames", f"1-{args.frames}"]
        if args.line_height:
            base += ["--line-height", repr(args.line_height)]
        if args.visibility:
            base += ["--visibility", args.visibility]
        rows = []
        load0 = os.getloadavg()[0]
        for rep in range(max(1, args.repeat)):
            got = {}
            for mode in (("serial", "farm") if rep % 2 == 0 else ("farm", "serial")):
                out = os.path.join(work, mode)
                shutil.rmtree(out, ignore_errors=True)
                os.makedirs(out)
                cmd = base + ["--svg", os.path.join(out, "f_####.svg"),
                              "--stats", os.path.join(out, "stats.json")]
                if mode == "farm":
                    cmd += ["--workers", str(args.workers)]
                got[mode] = _timed(cmd, env)
                if got[mode]["rc"] != 0:
                    return {"error": f"{mode} run failed: {got[mode]['err']}"}
                got[mode]["stats"] = json.load(open(os.path.join(out, "stats.json")))
            same = _identical(os.path.join(work, "serial"), os.path.join(work, "farm"), args.frames)
            rows.append(_row(got, args, same))
        out = _summary(rows, args, (load0, os.getloadavg()[0]))
        print(out["headline"], file=sys.stderr)
        return out
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


def _row(got, args, same):
    s, f = got["serial"], got["farm"]
    per = [p for p in f["stats"]["per_frame"] if p["status"] == "ok"]
    secs = f["stats"]["seconds"]
    return {"serial_s": s["wall"], "farm_s": f["wall"], "speedup": s["wall"] / f["wall"],
            "identical": same, "serial_rss_mb": s["peak_rss_mb"], "farm_rss_mb": f["peak_rss_mb"],
            "cluster_s": secs.get("cluster"), "layout_s": secs.get("layout"),
            "task_overhead_s": statistics.median(p["seconds"]["task"] - p["seconds"].get("run", 0)
                                                 for p in per),
            "frame_task_s": statistics.median(p["seconds"]["task"] for p in per),
            "serial_frame_s": statistics.median(sum(v for k, v in p["seconds"].items() if "." not in k)
                                                for p in s["stats"]["per_frame"]),
            "extra_core_s_per_frame": (args.workers * f["wall"] - s["wall"]) / args.frames,
            "serial_cpu_s": s["cpu"], "farm_cpu_s": f["cpu"],
            "dask_cpu_s_per_frame": (f["cpu"] - s["cpu"]) / args.frames,
            "retries": sum(f["stats"]["retries"].values()), **_busy(f["stats"])}


def _busy(summary):
    """Idle and tail time of the workers, from the tasks' start / end (see the module doc)."""
    spans = {}
    lay = summary.get("layout", {}).get("frame")
    layout_end = None
    for p in summary["per_frame"]:
        if p.get("at_s"):
            spans.setdefault(p["pid"], []).append(p["at_s"])
            if p["frame"] == lay:
                layout_end = p["at_s"][1]
        if p.get("prefetch_at_s"):
            spans.setdefault(p.get("prefetch_pid"), []).append(p["prefetch_at_s"])
    if not spans:
        return {}
    t0 = min(a for v in spans.values() for a, _ in v)
    t1 = max(b for v in spans.values() for _, b in v)
    busy = {w: sum(b - a for a, b in v) for w, v in spans.items()}
    ends = sorted(max(b for _, b in v) for v in spans.values())
    return {"first_task_at_s": t0, "layout_at_s": layout_end,
            "worker_idle_s": sum((t1 - t0) - b for b in busy.values()),
            "tail_s": ends[-1] - ends[0]}


def _headline(med, rows, args, load):
    """The acceptance line: same-run speed-up (median of the repeats) and the Dask path's cost."""
    ratios = ", ".join(f"{r['speedup']:.2f}" for r in rows)
    return (f"frames: {args.frames} teapot frames, serial {med['serial_s']:.2f} s vs "
            f"{args.workers} local workers {med['farm_s']:.2f} s (whole commands, medians of "
            f"{len(rows)}): speed-up {med['speedup']:.2f}x (same-run ratios "
            f"{ratios}; goal >= 1.6x); Dask path "
            f"{med['dask_cpu_s_per_frame']:+.3f} CPU-s per frame (serial {med['serial_cpu_s']:.1f}, "
            f"farm {med['farm_cpu_s']:.1f} CPU-s), {med['extra_core_s_per_frame']:+.3f} core-s per "
            f"frame; first task at {med.get('first_task_at_s', float('nan')):.2f} s, workers idle "
            f"{med.get('worker_idle_s', float('nan')):.2f} s, tail {med.get('tail_s', float('nan')):.2f} s; "
            f"identical: {all(r['identical'] for r in rows)}; load {load[0]:.1f} -> "
            f"{load[1]:.1f}")


def _summary(rows, args, load=(0.0, 0.0)):
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]
           if isinstance(rows[0][k], (int, float)) and not isinstance(rows[0][k], bool)
           and all(r[k] is not None for r in rows)}
    return {"headline": _headline(med, rows, args, load),
            "frames": args.frames, "workers": args.workers, "repeat": len(rows),
            "line_height": args.line_height, "visibility": args.visibility or "cycles (default)",
            "cpus": os.cpu_count(),
            "all_identical": all(r["identical"] for r in rows), "median": med, "runs": rows,
            "load_average": {"start": load[0], "end": load[1]},
            "when": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())}
