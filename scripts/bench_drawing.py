"""Drawing / writer benchmark: stroke construction, validation, SVG, PS (and PNG via rsvg-convert)
on pickled stroke lists (make them with ``--make`` from the batch pipeline: teapot text --lines 40,
hatch --density 0.001, hatch --density 0.001 --hatch-mode width).  Median of ``--runs``.

    .venv/bin/python scripts/bench_drawing.py --make            # fixtures into --dir
    .venv/bin/python scripts/bench_drawing.py [--png] [--save-ref | --check-ref]
"""
import argparse
import hashlib
import json
import os
import pickle
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CASES = {
    "text": ["--model", "teapot", "--style", "text", "--lines", "40"],
    "hatch": ["--model", "teapot", "--style", "hatch", "--density", "0.001"],
    "hatchw": ["--model", "teapot", "--style", "hatch", "--density", "0.001", "--hatch-mode", "width"],
}
FIELDS = ("page", "kind", "width", "widths", "color", "fill", "closed", "layer", "source", "style")


def add_arguments(parser):
    parser.add_argument("--dir", default="/tmp/perf")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--make", action="store_true", help="render the fixtures first")
    parser.add_argument("--png", action="store_true", help="also time write_png at 150 dpi")
    parser.add_argument("--save-ref", action="store_true", help="store output digests as reference")
    parser.add_argument("--check-ref", action="store_true", help="compare outputs with the reference")
    parser.add_argument("--cases", default=",".join(CASES))


def make(dirname):
    from textart_addon.cli import command as cli_main
    orig = cli_main.write_outputs
    try:
        for name, argv in CASES.items():
            cap = {}
            cli_main.write_outputs = lambda drawing, **kw: (cap.setdefault("d", drawing), 0.0)[1]
            cli_main.main(argv + ["--svg", os.path.join(dirname, "unused.svg")])
            d = cap["d"]
            data = dict(page_size=d.page_size, background=d.background, title=d.title,
                        strokes=[{k: getattr(s, k) for k in FIELDS} for s in d.strokes])
            with open(os.path.join(dirname, f"{name}.pkl"), "wb") as f:
                pickle.dump(data, f)
    finally:
        cli_main.write_outputs = orig


def _median(fn, runs):
    ts, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def run(args):
    from textart_addon.core.drawing import Drawing, Stroke
    from textart_addon.core.writers import svg_string, ps_string, write_png
    os.makedirs(args.dir, exist_ok=True)
    if args.make:
        make(args.dir)
    ref_path = os.path.join(args.dir, "ref_digests.json")
    ref = json.load(open(ref_path)) if args.check_ref and os.path.exists(ref_path) else {}
    res, digests = {}, {}
    for name in args.cases.split(","):
        with open(os.path.join(args.dir, f"{name}.pkl"), "rb") as f:
            data = pickle.load(f)

        def build():
            d = Drawing(data["page_size"], background=data["background"], title=data["title"])
            for s in data["strokes"]:
                d.add(Stroke(**s))
            return d
        r = {"strokes": len(data["strokes"])}
        r["construct"], d = _median(build, args.runs)
        r["validate"], _ = _median(d.validate, args.runs)
        r["svg"], svg = _median(lambda: svg_string(d), args.runs)
        r["ps"], ps = _median(lambda: ps_string(d), args.runs)
        r["eps"], eps = _median(lambda: ps_string(d, eps=True), 1)
        P = d.validate()
        vi = np.flatnonzero(P.variable_width())
        if vi.size:                       # variable-width outline construction alone
            from textart_addon.core.writers.outline import flatten_packed, outlines

            def ol():
                q, s0, w = flatten_packed(P, vi)
                return outlines(q, s0, w, P.closed[vi])
            r["outline_strokes"] = int(vi.size)
            r["outline"], o = _median(ol, args.runs)
            r["outline_points"] = int(len(o[0]))
        if args.png:
            p = os.path.join(args.dir, f"{name}.png")
            r["png"], _ = _median(lambda: write_png(d, p, dpi=150), args.runs)
        r["svg_bytes"], r["ps_bytes"] = len(svg), len(ps)
        for k, v in (("svg", svg), ("ps", ps), ("eps", eps)):
            digests[f"{name}.{k}"] = hashlib.sha256(v.encode()).hexdigest()
            if ref:
                r[f"{k}_identical"] = ref.get(f"{name}.{k}") == digests[f"{name}.{k}"]
        for k, v in (("svg", svg), ("ps", ps)):
            with open(os.path.join(args.dir, f"{name}.out.{k}"), "w") as f:
                f.write(v)
        res[name] = r
    if args.save_ref:
        with open(ref_path, "w") as f:
            json.dump(digests, f, indent=1)
    print(json.dumps(res, indent=1))
    return res


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap)
    run(ap.parse_args())
