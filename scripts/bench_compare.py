"""TextArt against IRIT's ``aisoshad`` (the papers' own C code): hatching the teapot, whole process.

TextArt: the batch CLI as a child process (start-up to SVG written), ``--runs`` timed runs after a
warm-up.  ``ratio`` = TextArt / IRIT (goal ≤ 2.0 at ~1.6k drawn curves, ≤ 1.0 at ~15k and beyond).

**With** ``--irit PATH`` (or ``TEXTART_IRIT=PATH``; PATH = an ``aisoshad`` executable built by the
user from IRIT's public source — IRIT is not part of TextArt, its licence forbids reusing its
code): ``aisoshad`` runs in the same benchmark, whole process, alternated with TextArt run by run
(pair i runs TextArt first when i is even, IRIT first when odd), on the same 32 teapot patches
written from TextArt's own geometry and default camera (``irit_scene.py``: IRIT's ``.itd`` text
format), z-buffer 1000², visibility on.  Before timing, ``aisoshad``'s adaptive distance ``-D``
is calibrated per case (untimed runs) until its *distinct drawn* curves (its output repeats each
surface's first piece; pieces of one isocurve count once) are within 1 % of TextArt's
``drawn_curves``; the drawn length per picture diagonal of both pictures is reported beside it
(rule: within 2 % and 10 %).  Reported: medians of wall and CPU seconds and of OS peak RSS, the
median of the per-pair ratios (``ratio_wall``, ``ratio_cpu``) and the ratio of the medians.

**Without** it: IRIT's figures are constants measured on an earlier machine (issue 13; that
machine was ~40 % faster than today's: TextArt's 1.6k run was 0.48–0.54 s there, 0.66 s here), so
those ratios are not same-machine figures.  On a loaded machine wall times grow with the other
jobs while the constants do not: the CPU seconds of the same runs are printed beside them.
"""
import os
import shutil
import statistics
import subprocess
import tempfile
import time

import bench_cli
import bench_hatch

# (density, IRIT drawn curves, IRIT seconds, TextArt CLI seconds before issue 13, goal ratio)
IRIT = [
    (0.0013, "~1.6k", 0.22, 1.19, 2.0),
    (0.00013, "~15k", 1.53, 3.15, 1.0),
]
EXTRA = [(0.00004, "~45k (no IRIT figure)", None, None, 1.0)]
IRIT_CONSTANTS_SOURCE = ("constants measured on an earlier machine, ~40 % faster than today's "
                         "(issue 13, DESIGN.md); not re-run here")

# aisoshad's settings (its usage text / manual / .cfg): -r 1 cosine (diffuse) shader with the
# light -l (TextArt's default light in IRIT's view space), -d 0 iso-u curves (TextArt's default
# --hatch-dir u), -M 1 one forced subdivision (TextArt's min_level 1), -R 1 its default noise,
# -s 1 shader power (its default 2 draws ~28 % less length at the same curve count than TextArt's
# tone map; 1 matches within a few %), -t 0.01 its cfg's z-translation of the strokes, -F 0 20
# its default polygon fineness for the z-buffer, -f 0 64 its default visibility samples per
# curve, -Z 1000 a 1000² z-buffer with the visibility test.  -D (the adaptive distance, view
# units: the picture's larger side spans 2) is calibrated per case; these are the start values.
IRIT_FLAGS = ["-r", "1", "-d", "0", "-M", "1", "-R", "1", "-s", "1", "-t", "0.01",
              "-F", "0", "20", "-f", "0", "64", "-Z", "1000"]
IRIT_D0 = {0.0013: 0.00456, 0.00013: 0.000472, 0.00004: 0.00014}
# The settings file aisoshad insists on reading (it exits when none is found): ours, with the
# same values (the flags above override it anyway); written next to the scene, IRIT_PATH -> it.
IRIT_CFG = {"RenderModel": "1", "AdapDir": "0", "AdapIsoColor": "15", "MinSubdiv": "1",
            "ZBufSize": "1000", "SampPerCurve": "64", "PolyOpti": "0", "VisibTest": "TRUE",
            "SymbInterp": "FALSE", "MoreVerbose": "FALSE", "VariableWidth": "FALSE",
            "ViewSpace": "TRUE", "BinaryOutput": "FALSE", "LightSrcDir": '"1,0,0"',
            "FineNess": "20", "AdapIsoWidth": "0.001", "WidthScale": "1.0", "CosinePower": "1.0",
            "ShaderPower": "1.0", "RandomDist": "1.0", "SrfZTrans": "0.01", "AdapDistance": "1.0"}
CURVES_TOL, LENGTH_TOL = 0.02, 0.10     # the matching rules of issue 13
CALIBRATE_TOL, CALIBRATE_RUNS = 0.01, 8


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--no-45k", action="store_true", help="skip the ~45k-curve check")
    parser.add_argument("--irit", default=os.environ.get("TEXTART_IRIT") or None, metavar="PATH",
                        help="an aisoshad executable (IRIT, built by you; not bundled): run it in "
                             "the same benchmark, alternated with TextArt (default: $TEXTART_IRIT)")
    parser.add_argument("--irit-rational", action="store_true",
                        help="give IRIT the patches as rational (P3) surfaces: exact perspective, "
                             "slower (default: polynomial E3, IRIT projects each control point)")


def run(args):
    irit = getattr(args, "irit", None)
    if irit:
        return _run_with_irit(args, irit)
    rows = []
    for xi, n_irit, t_irit, t_before, goal in IRIT + ([] if args.no_45k else EXTRA):
        r = bench_cli.measure(bench_hatch.cli_args("teapot", xi), runs=args.runs)
        row = _textart_keys(xi, n_irit, t_irit, t_before, goal, r)
        if t_irit:
            row["ratio_wall"] = round(r["wall_s"] / t_irit, 2)
            row["ratio_cpu"] = round(r["cpu_s"] / t_irit, 2)
            row["ratio_before"] = round(t_before / t_irit, 2)
        else:       # IRIT's time per curve at ~15k, scaled to this count: an estimate only
            n15 = next((x["drawn_curves"] for x in rows if x["density"] == 0.00013), None)
            if n15 and row["drawn_curves"]:
                est = 1.53 * row["drawn_curves"] / 15000.0
                row["irit_estimate_s"] = round(est, 2)
                row["ratio_wall_vs_estimate"] = round(r["wall_s"] / est, 2)
                row["ratio_cpu_vs_estimate"] = round(r["cpu_s"] / est, 2)
        rows.append(row)
    print(_table(rows), flush=True)
    return {"irit_source": IRIT_CONSTANTS_SOURCE, "rows": rows}


def _textart_keys(xi, n_irit, t_irit, t_before, goal, r):
    return {"density": xi, "irit_drawn_curves": n_irit, "irit_s": t_irit,
            "textart_before_s": t_before, "textart_wall_s": r["wall_s"],
            "textart_wall_range_s": r["wall_range_s"], "textart_cpu_s": r["cpu_s"],
            "drawn_curves": r["stats"].get("drawn_curves"), "curves": r["stats"].get("curves"),
            "peak_rss_mb": r["peak_rss_mb"], "stages_s": r["stages_s"], "goal_ratio": goal}


# ----------------------------------------------------------------------------- IRIT in the run
def _run_irit_once(exe, workdir, itd, out, D, light, extra=()):
    """One whole ``aisoshad`` process (read the scene, z-buffer, coverage, visibility, write the
    strokes) -> dict(wall, cpu, rss_mb).  Its warnings on stderr are discarded."""
    cmd = [exe, "-o", out, *IRIT_FLAGS, "-l", *(repr(float(x)) for x in light),
           "-D", repr(float(D)), *extra, itd]
    env = dict(os.environ, IRIT_PATH=workdir + os.sep)
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, cwd=workdir, env=env, stdin=subprocess.DEVNULL,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    rc = os.waitstatus_to_exitcode(status)
    if rc != 0 or not os.path.exists(out):
        tail = err.decode(errors="replace").strip().splitlines()[-3:]
        raise RuntimeError(f"{' '.join(cmd)} failed ({rc}): {' | '.join(tail)}")
    return {"wall": wall, "cpu": ru.ru_utime + ru.ru_stime, "rss_mb": ru.ru_maxrss / 1024.0}


def _irit_summary(path):
    import irit_scene
    with open(path, encoding="ascii", errors="replace") as f:
        return irit_scene.summarize_output(f.read())


def _calibrate(exe, workdir, itd, out, light, target, D):
    """Untimed ``aisoshad`` runs adjusting ``-D`` until its distinct drawn curves are within
    CALIBRATE_TOL of ``target`` (its count is close to ∝ 1/D).  Returns (D, summary, tries)."""
    tries = []
    best = None
    for _ in range(CALIBRATE_RUNS):
        _run_irit_once(exe, workdir, itd, out, D, light)
        s = _irit_summary(out)
        n = s["drawn_curves"]
        tries.append([float(f"{D:.6g}"), n])
        if best is None or abs(n / target - 1) < abs(best[1]["drawn_curves"] / target - 1):
            best = (D, s)
        if n and abs(n / target - 1) <= CALIBRATE_TOL:
            break
        D = D * (n / target if n else 0.5)
    D, s = best
    if tries[-1][0] != float(f"{D:.6g}"):       # leave the best run's output in ``out``
        _run_irit_once(exe, workdir, itd, out, D, light)
    return D, s, tries


def _textart_warmup(args_cli, workdir):
    """The untimed warm-up run of TextArt, keeping its SVG to measure the drawn length."""
    import irit_scene
    svg = os.path.join(workdir, "textart.svg")
    st = os.path.join(workdir, "textart_stats.json")
    env = dict(os.environ)
    env["PYTHONPATH"] = bench_cli.ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    subprocess.run([bench_cli.python(), bench_cli.BATCH, *args_cli, "--svg", svg, "--stats", st],
                   env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    import json
    with open(st) as f:
        stats = json.load(f)
    with open(svg, encoding="utf-8") as f:
        summary = irit_scene.summarize_svg(f.read())
    return stats, summary


def _med(xs, nd=3):
    return round(statistics.median(xs), nd)


def _run_with_irit(args, exe):
    import irit_scene
    exe = os.path.abspath(os.path.expanduser(exe))
    if not (os.path.isfile(exe) and os.access(exe, os.X_OK)):
        raise SystemExit(f"bench compare: --irit {exe}: not an executable file")
    workdir = tempfile.mkdtemp(prefix="textart_irit_")
    try:
        itd = os.path.join(workdir, "teapot.itd")
        _, light = irit_scene.write_itd(itd, "teapot", rational=args.irit_rational)
        with open(os.path.join(workdir, "aisoshad.cfg"), "w") as f:
            f.write("".join(f"{k}\t{v}\n" for k, v in IRIT_CFG.items()))
        out = os.path.join(workdir, "aisoshad_out.itd")
        rows = []
        for xi, n_const, t_const, t_before, goal in IRIT + ([] if args.no_45k else EXTRA):
            cli = bench_hatch.cli_args("teapot", xi)
            stats, ta_draw = _textart_warmup(cli, workdir)
            target = stats["drawn_curves"]
            D0 = IRIT_D0.get(xi, IRIT_D0[0.0013] * 0.0013 / xi)
            D, irit_draw, tries = _calibrate(exe, workdir, itd, out, light, target, D0)
            _run_irit_once(exe, workdir, itd, out, D, light)              # IRIT's warm-up
            ta, ir = [], []
            for i in range(max(1, args.runs)):
                order = ("t", "i") if i % 2 == 0 else ("i", "t")
                for who in order:
                    if who == "t":
                        ta.append(bench_cli.run_once(cli))
                    else:
                        ir.append(_run_irit_once(exe, workdir, itd, out, D, light))
            if _irit_summary(out)["drawn_curves"] != irit_draw["drawn_curves"]:
                raise RuntimeError("aisoshad's output changed between runs with the same -D")
            med = sorted(ta, key=lambda r: r["wall"])[len(ta) // 2]
            r = {"wall_s": _med([x["wall"] for x in ta]), "cpu_s": _med([x["cpu"] for x in ta]),
                 "wall_range_s": [round(min(x["wall"] for x in ta), 3),
                                  round(max(x["wall"] for x in ta), 3)],
                 "peak_rss_mb": _med([x["rss_mb"] for x in ta], 1),
                 "stages_s": {k: round(v, 3) for k, v in (med["stats"].get("seconds") or {}).items()},
                 "stats": med["stats"]}
            n_ir = irit_draw["drawn_curves"]
            row = _textart_keys(xi, n_ir, _med([x["wall"] for x in ir]), t_before, goal, r)
            pw = [a["wall"] / b["wall"] for a, b in zip(ta, ir)]
            pc = [a["cpu"] / b["cpu"] for a, b in zip(ta, ir)]
            lt, li = ta_draw["length_per_diagonal"], irit_draw["length_per_diagonal"]
            irit_cpu = _med([x["cpu"] for x in ir])
            row.update({
                "irit_constant_s": t_const, "irit_label": n_const,
                "irit_wall_range_s": [round(min(x["wall"] for x in ir), 3),
                                      round(max(x["wall"] for x in ir), 3)],
                "irit_cpu_s": irit_cpu,
                "irit_peak_rss_mb": _med([x["rss_mb"] for x in ir], 1),
                "irit_vs_constant": round(statistics.median([x["wall"] for x in ir]) / t_const, 2)
                if t_const else None,
                "irit_pieces": irit_draw["pieces"], "irit_objects": irit_draw["objects"],
                "irit_D": float(f"{D:.6g}"), "irit_calibration": tries,
                "textart_strokes": stats.get("strokes"),
                "ratio_wall": round(statistics.median(pw), 2),
                "ratio_cpu": round(statistics.median(pc), 2),
                "ratio_wall_runs": [round(x, 2) for x in pw],
                "ratio_cpu_runs": [round(x, 2) for x in pc],
                "ratio_wall_of_medians": round(r["wall_s"] / max(row["irit_s"], 1e-9), 2),
                "ratio_cpu_of_medians": round(r["cpu_s"] / max(irit_cpu, 1e-9), 2),
                "ratio_before": round(t_before / t_const, 2) if t_before and t_const else None,
                "curves_ratio": round(n_ir / target, 4),
                "length_per_diagonal": {"textart": round(lt, 2), "irit": round(li, 2),
                                        "ratio": round(li / lt, 4) if lt else None},
                "matched": {"curves_within_2pct": abs(n_ir / target - 1) <= CURVES_TOL,
                            "length_within_10pct": bool(lt) and abs(li / lt - 1) <= LENGTH_TOL},
            })
            rows.append(row)
        print(_table(rows, measured=True), flush=True)
        return {"irit_source": f"measured in this run: {exe}, alternated with TextArt "
                               f"({max(1, args.runs)} pairs per case)",
                "irit": {"executable": exe, "flags": IRIT_FLAGS + ["-l", "(light)", "-D", "(calibrated)"],
                         "light": [round(float(x), 6) for x in light],
                         "scene": "TextArt's 32 teapot patches and default camera, "
                                  + ("P3 (rational)" if args.irit_rational else "E3"),
                         "cfg": IRIT_CFG},
                "rows": rows}
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def _table(rows, measured=False):
    if measured:
        head = ("| hatch teapot | drawn curves TextArt / IRIT | length/diagonal TextArt / IRIT | "
                "TextArt wall (median, range) | IRIT wall (median, range) | ratio wall (pairs) | "
                "TextArt CPU | IRIT CPU | ratio CPU | IRIT then* |\n"
                "|---|---|---|---|---|---|---|---|---|---|")
        out = [head]
        for r in rows:
            lpd = r["length_per_diagonal"]
            then = f"{r['irit_constant_s']:.2f} s" if r["irit_constant_s"] else "–"
            out.append(
                f"| `--density {r['density']}` | {r['drawn_curves']} / {r['irit_drawn_curves']} "
                f"({r['curves_ratio']:.3f}) | {lpd['textart']:.0f} / {lpd['irit']:.0f} "
                f"({lpd['ratio']:.3f}) | {r['textart_wall_s']:.2f} s ({r['textart_wall_range_s'][0]:.2f}–"
                f"{r['textart_wall_range_s'][1]:.2f}) | {r['irit_s']:.2f} s ({r['irit_wall_range_s'][0]:.2f}–"
                f"{r['irit_wall_range_s'][1]:.2f}) | {r['ratio_wall']}× ({min(r['ratio_wall_runs'])}–"
                f"{max(r['ratio_wall_runs'])}) | {r['textart_cpu_s']:.2f} s | {r['irit_cpu_s']:.2f} s | "
                f"{r['ratio_cpu']}× | {then} |")
        out.append("* IRIT's constant from an earlier machine (issue 13). Ratios: medians of the "
                   "per-pair ratios, TextArt and aisoshad alternated in this run.")
        return "\n".join(out)
    head = ("| hatch teapot | drawn curves (IRIT / TextArt) | TextArt before | TextArt now (wall, "
            "median) | TextArt CPU | IRIT aisoshad* | ratio wall | ratio CPU |\n|---|---|---|---|---|---|---|---|")
    out = [head]
    for r in rows:
        irit = f"{r['irit_s']:.2f} s" if r["irit_s"] else (f"≈{r.get('irit_estimate_s', 0):.2f} s (est.)")
        rw = r.get("ratio_wall", r.get("ratio_wall_vs_estimate"))
        rc = r.get("ratio_cpu", r.get("ratio_cpu_vs_estimate"))
        before = f"{r['textart_before_s']:.2f} s" if r["textart_before_s"] else "–"
        out.append(f"| `--density {r['density']}` | {r['irit_drawn_curves']} / {r['drawn_curves']} | "
                   f"{before} | {r['textart_wall_s']:.2f} s ({r['textart_wall_range_s'][0]:.2f}–"
                   f"{r['textart_wall_range_s'][1]:.2f}) | {r['textart_cpu_s']:.2f} s | {irit} | "
                   f"{rw}× | {rc}× |")
    out.append("* IRIT: constants measured on an earlier, ~40 % faster machine (issue 13), not "
               "re-run here (give --irit PATH to run aisoshad in the same benchmark).")
    return "\n".join(out)


if __name__ == "__main__":
    import argparse
    import json
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    print(json.dumps(run(ap.parse_args()), indent=2))
