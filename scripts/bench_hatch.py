"""Hatching benchmark (paper 001): the teapot, z-buffer 1000², visibility on, SVG written.

Headline: the whole CLI process (``textart_batch.py --style hatch``: start-up, scene, z-buffer,
coverage, visibility, output, SVG written) as a child process, median of ``--runs`` after a
warm-up, with the stage seconds of its ``--stats`` beside it, CPU seconds and the OS peak RSS.
Counts: ``curves`` (every iso-curve of the coverage, hidden ones too) and ``drawn_curves``
(distinct curves with a visible stroke, the count to compare with IRIT's output).
Cases: ``--density`` values (default 0.0013 ≈ 1.4k drawn curves, 0.00013 ≈ 14k, 0.0000433 ≈ 40k).
"""
import bench_cli


def add_arguments(parser):
    parser.add_argument("--model", default="teapot")
    parser.add_argument("--density", type=float, nargs="+", default=[0.0013, 0.00013, 0.0000433],
                        help="ξ values (one case each)")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--resolution", type=int, default=1000, help="z-buffer pixels (larger side)")
    parser.add_argument("--output", default="polyline", choices=["polyline", "cubic"])
    return parser


def cli_args(model, density, resolution=1000, output="polyline"):
    return ["--model", model, "--style", "hatch", "--density", repr(float(density)),
            "--resolution", str(resolution), "--hatch-output", output]


def run(args):
    cases = []
    for xi in args.density:
        r = bench_cli.measure(cli_args(args.model, xi, args.resolution, args.output), runs=args.runs)
        r["density"] = xi
        r["drawn_curves"] = r["stats"].get("drawn_curves")
        r["curves"] = r["stats"].get("curves")
        r["us_per_drawn_curve_cpu"] = round(1e6 * r["cpu_s"] / max(r["drawn_curves"] or 1, 1), 1)
        cases.append(r)
    return {"model": args.model, "resolution": args.resolution, "cases": cases}


if __name__ == "__main__":
    import argparse
    import json
    ap = add_arguments(argparse.ArgumentParser(description=__doc__.splitlines()[0]))
    print(json.dumps(run(ap.parse_args()), indent=2))
