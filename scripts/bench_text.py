"""Text style benchmark: the teapot (32 patches), cosine shader, visibility on, SVG written.

Headline: the whole CLI process (``textart_batch.py --style text --line-height H``) as a child
process, median of ``--runs`` after a warm-up, with its stage seconds, CPU seconds and OS peak
RSS. Scaling cases 1× / 10× / 30× the glyphs (line heights 0.063, 0.019922, 0.011502: ≈ 9.8k,
98k, 296k glyphs), each run ``--runs`` times; per glyph: CPU µs of the whole process and of
the render stage, and the ratios to 1×.
"""
import bench_cli

SCALES = {"1x": 0.063, "10x": 0.019922, "30x": 0.011502}


def add_arguments(parser):
    parser.add_argument("--model", default="teapot")
    parser.add_argument("--scales", nargs="+", default=list(SCALES), choices=list(SCALES))
    parser.add_argument("--runs", type=int, default=3)


def run(args):
    out = {"model": args.model, "cases": {}}
    for name in args.scales:
        lh = SCALES[name]
        r = bench_cli.measure(["--model", args.model, "--style", "text", "--line-height", repr(lh)],
                              runs=args.runs)
        g = max(int(r["stats"].get("glyphs") or 0), 1)
        r["line_height"] = lh
        r["glyphs"] = g
        r["us_per_glyph_cpu"] = round(1e6 * r["cpu_s"] / g, 1)
        r["us_per_glyph_render"] = round(1e6 * r["stages_s"].get("render", 0.0) / g, 1)
        r["kb_per_glyph_rss"] = round(1024 * r["peak_rss_mb"] / g, 2)
        out["cases"][name] = r
    base = out["cases"].get("1x")
    if base:
        for name, r in out["cases"].items():
            r["per_glyph_cpu_ratio_to_1x"] = round(r["us_per_glyph_cpu"] / base["us_per_glyph_cpu"], 3)
            r["per_glyph_render_ratio_to_1x"] = round(r["us_per_glyph_render"] / max(base["us_per_glyph_render"], 1e-9), 3)
    return out


if __name__ == "__main__":
    import argparse
    import json
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    print(json.dumps(run(ap.parse_args()), indent=2))
