"""TextArt against IRIT's ``aisoshad`` (the papers' own C code): hatching the teapot, whole process.

IRIT cannot be built or run here (its licence forbids reusing its code), so its figures are
constants: **measured earlier on this machine** (issue 13 / docs DESIGN.md "Reference
implementation facts": ``aisoshad`` built from its public source with gcc -O2, the same 32
teapot patches, z-buffer 1000², visibility on, whole processes, distinct drawn curves).
TextArt is measured now: the batch CLI as a child process (start-up to SVG written), median of
``--runs`` after a warm-up; ``ratio`` = TextArt wall / IRIT wall (goal ≤ 2.0 at ~1.6k curves,
≤ 1.0 at ~15k and beyond).  On a loaded machine wall times grow with the other jobs while IRIT's
constants do not, so the CPU seconds (user + system) of the same runs are printed beside them.
"""
import bench_cli
import bench_hatch

# (density, IRIT drawn curves, IRIT seconds, TextArt CLI seconds before issue 13, goal ratio)
IRIT = [
    (0.0013, "~1.6k", 0.22, 1.19, 2.0),
    (0.00013, "~15k", 1.53, 3.15, 1.0),
]
EXTRA = [(0.00004, "~45k (no IRIT figure)", None, None, 1.0)]


def add_arguments(parser):
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--no-45k", action="store_true", help="skip the ~45k-curve check")


def run(args):
    rows = []
    for xi, n_irit, t_irit, t_before, goal in IRIT + ([] if args.no_45k else EXTRA):
        r = bench_cli.measure(bench_hatch.cli_args("teapot", xi), runs=args.runs)
        row = {"density": xi, "irit_drawn_curves": n_irit, "irit_s": t_irit,
               "textart_before_s": t_before, "textart_wall_s": r["wall_s"],
               "textart_wall_range_s": r["wall_range_s"], "textart_cpu_s": r["cpu_s"],
               "drawn_curves": r["stats"].get("drawn_curves"), "curves": r["stats"].get("curves"),
               "peak_rss_mb": r["peak_rss_mb"], "stages_s": r["stages_s"], "goal_ratio": goal}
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
    return {"irit_source": "constants measured earlier on this machine (issue 13, DESIGN.md)",
            "rows": rows}


def _table(rows):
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
    out.append("* IRIT: constants measured earlier on this machine (issue 13), not re-run here.")
    return "\n".join(out)


if __name__ == "__main__":
    import argparse
    import json
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    print(json.dumps(run(ap.parse_args()), indent=2))
