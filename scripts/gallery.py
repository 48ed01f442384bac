#!/usr/bin/env python3
"""Reproduce the figures of both papers with the batch CLI.

    python scripts/gallery.py [--out out/gallery] [--only text|hatch|NAME...] [--dpi 100] [--jobs 2]

Every figure is one ``scripts/textart_batch.py`` command (listed in FIGURES and in the README); a
figure of several panels is also assembled into one sheet (``<figure>.svg`` / ``.png``) from
its panels. ``--readme DIR`` additionally writes small PNG sheets for the README into DIR.
"""
import argparse
import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import _venv  # noqa: E402

_venv.ensure()

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

T = "--style text"
H = "--style hatch"

# (figure, panel, paper, CLI arguments)
FIGURES = [
    # --- paper 000: Artistic Surface Rendering Using Layout of Text
    ("text_fig06", "a", "000", f"{T} --model sphere --shader silhouette --lines 30"),
    ("text_fig06", "b", "000", f"{T} --model sphere --shader cosine --lines 30"),
    ("text_fig07", "a", "000", f"{T} --model teapot --negative --lines 40"),
    ("text_fig07", "b", "000", f"{T} --model teapot --lines 40"),
    ("text_fig08", "a", "000", f"{T} --model teapot --shader silhouette --lines 40"),
    ("text_fig08", "b", "000", f"{T} --model teapot --shader silhouette --lines 40 --zoom 4 "
                               "--zoom-center 75 100"),
    ("text_fig09", "a", "000", f"{T} --model pawn --shader silhouette --lines 40"),
    ("text_fig09", "b", "000", f"{T} --model glass --shader distance --lines 40"),
    ("text_fig10", "a", "000", f"{T} --model teapot --lines 40 --text-color"),
    ("text_fig10", "b", "000", f"{T} --model teapot --lines 40 --text-color --zoom 4 "
                               "--zoom-center 150 120"),
    ("text_fig11", "a", "000", f"{T} --model teapot --lines 40 --text-dark"),
    ("text_fig12", "a", "000", f"{T} --model teapot --lines 12"),
    # --- paper 001: Line Art Rendering via a Coverage of Isoparametric Curves
    *[("hatch_fig01", p, "001", f"{H} --model sphere --hatch-constant --hatch-noise 0 --density {x}")
      for p, x in zip("abcd", ("0.04", "0.02", "0.01", "0.005"))],
    *[("hatch_fig02", p, "001", f"{H} --model sphere --density {x}")
      for p, x in zip("abcd", ("0.02", "0.01", "0.005", "0.0025"))],
    ("hatch_fig05", "a", "001", f"{H} --model teapot --density 0.004 --hatch-noise 0"),
    ("hatch_fig06", "a", "001", f"{H} --model teapot --density 0.004"),
    *[("hatch_fig07", p, "001", f"{H} --model teapot --density {x}")
      for p, x in zip("abcd", ("0.008", "0.004", "0.002", "0.001"))],
    *[("hatch_fig08", p, "001", f"{H} --model teapot --density 0.003 --shader specular "
                                f"--hatch-diffuse 0.5 --hatch-specular 0.9 --shininess {c}")
      for p, c in zip("abcd", ("3", "12", "50", "200"))],
    ("hatch_fig10", "a", "001", f"{H} --model cones --density 0.002 --light -1 -0.5 0.5"),
    ("hatch_fig11", "a", "001", f"{H} --model table --density 0.004 --hatch-reverse table.top "
                                "--hatch-object-density table.top=2"),
    ("hatch_fig12", "a", "001", f"{H} --model table --density 0.006 --shader silhouette --hatch-dir uv"),
    ("hatch_fig13", "a", "001", f"{H} --model table --density 0.006 --shader point "
                                "--hatch-point-light 0.8 -0.8 1.6 --negative --hatch-dir uv"),
    ("hatch_fig14", "a", "001", f"{H} --model table --density 0.004 --hatch-mode width"),
    # --- beyond the papers
    ("extra_outline", "a", "-", f"{H} --model table --density 0.004 --outline"),
    ("extra_outline", "b", "-", f"{T} --model teapot --outline"),
    ("extra_fill", "a", "-", f"{T} --model sphere --lines 30 --text-fill"),
    ("extra_taper", "a", "-", f"{H} --model teapot --density 0.003 --hatch-taper 2 --hatch-width 0.4"),
    ("extra_pawn", "a", "-", f"{H} --model pawn --density 0.003 --hatch-dir uv --outline"),
    # cast shadows (issue 16): without / with --shadows
    *[("extra_shadows", p, "-", f"{st} --model sphere_plane --light -1 1 1.4142 {sh}")
      for p, st, sh in (("a", f"{H} --density 0.004", "--no-shadows"), ("b", f"{H} --density 0.004", "--shadows"),
                        ("c", f"{T} --lines 60", "--no-shadows"), ("d", f"{T} --lines 60", "--shadows"))],
    *[("extra_shadows_table", p, "-", f"{st} --model table --light 1 -0.4 0.7 {sh}")
      for p, st, sh in (("a", f"{H} --density 0.003 --hatch-reverse table.top --hatch-object-density "
                              "table.top=2", "--no-shadows"),
                        ("b", f"{H} --density 0.003 --hatch-reverse table.top --hatch-object-density "
                              "table.top=2", "--shadows"),
                        ("c", f"{T} --lines 50", "--no-shadows"), ("d", f"{T} --lines 50", "--shadows"))],
    # pen plotter (vpype): the optimised pen paths, the PNG rendered with the pen width
    ("extra_plotter_text", "a", "-", f"{T} --model teapot --plotter --pen 0.1"),
    ("extra_plotter_text", "b", "-", f"{T} --model teapot --plotter"),           # the 0.3 mm default pen
    ("extra_plotter_hatch", "a", "-", f"{H} --model teapot --plotter --pen 0.3"),
]


def command(args_str, svg, png, dpi):
    return [sys.executable, os.path.join(HERE, "textart_batch.py"), *shlex.split(args_str),
            "--svg", svg, "--png", png, "--dpi", str(dpi)]


def _svg_size(text):
    m = re.search(r'viewBox="([-\d.e ]+)"', text)
    x, y, w, h = (float(v) for v in m.group(1).split())
    return w, h


def sheet(panel_svgs, out_svg):
    """Assemble panel SVGs side by side (two columns for four panels) into one SVG."""
    bodies = []
    sizes = []
    for path in panel_svgs:
        with open(path, encoding="utf-8") as f:
            text = f.read()
        text = re.sub(r"<\?xml[^>]*\?>", "", text)
        text = re.sub(r"<!DOCTYPE[^>]*>", "", text)
        sizes.append(_svg_size(text))
        bodies.append(text)
    cols = 2 if len(bodies) == 4 else len(bodies)
    rows = (len(bodies) + cols - 1) // cols
    cw = max(w for w, _ in sizes)
    ch = max(h for _, h in sizes)
    parts = [f'<?xml version="1.0" encoding="UTF-8"?>\n<svg xmlns="http://www.w3.org/2000/svg" '
             f'width="{cols * cw}mm" height="{rows * ch}mm" viewBox="0 0 {cols * cw} {rows * ch}">\n'
             f'<rect width="100%" height="100%" fill="white"/>\n']
    for i, body in enumerate(bodies):
        x, y = (i % cols) * cw, (i // cols) * ch
        w, h = sizes[i]
        m = re.search(r"<svg\b[^>]*>", body)
        tag = re.sub(r'\s(width|height)="[^"]*"', "", m.group(0))
        tag = tag.replace("<svg", f'<svg x="{x}" y="{y}" width="{w}" height="{h}"', 1)
        body = body[:m.start()] + tag + body[m.end():]
        parts.append(body)
    parts.append("</svg>\n")
    with open(out_svg, "w", encoding="utf-8") as f:
        f.write("".join(parts))


def rasterise(svg, png, dpi):
    subprocess.run(["rsvg-convert", "--dpi-x", str(dpi), "--dpi-y", str(dpi), "-b", "white",
                    "-o", png, svg], check=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1].strip())
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "gallery"))
    ap.add_argument("--only", nargs="*", help="'text', 'hatch', 'extra' or figure names (e.g. hatch_fig07)")
    ap.add_argument("--dpi", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--readme", help="also write small sheets (PNG, 40 dpi) into this folder")
    ap.add_argument("--list", action="store_true", help="print the commands and exit")
    args = ap.parse_args(argv)
    todo = [f for f in FIGURES if not args.only or any(
        o in (f[0], f[0] + f[1]) or f[0].startswith(o + "_") for o in args.only)]
    if args.only and not todo:
        print(f"gallery: no figure matches {' '.join(args.only)} (see --list)", file=sys.stderr)
        return 2
    if args.list:
        for fig, panel, _, a in todo:
            print(f"{fig}{panel}: .venv/bin/python scripts/textart_batch.py {a} --svg OUT.svg --png OUT.png")
        return 0
    os.makedirs(args.out, exist_ok=True)

    def run(item):
        fig, panel, _, a = item
        base = os.path.join(args.out, f"{fig}{panel}")
        cmd = command(a, base + ".svg", base + ".png", args.dpi)
        r = subprocess.run(cmd, capture_output=True, text=True)
        status = "ok" if r.returncode == 0 else "FAILED: " + r.stderr.strip().splitlines()[-1]
        print(f"{fig}{panel}: {status}", flush=True)
        return item, r.returncode

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as ex:
        results = list(ex.map(run, todo))
    failed = [f"{i[0]}{i[1]}" for i, rc in results if rc]
    figs = {}
    for fig, panel, _, _ in todo:
        figs.setdefault(fig, []).append(os.path.join(args.out, f"{fig}{panel}.svg"))
    for fig, panels in figs.items():
        if any(not os.path.exists(p) for p in panels):
            continue
        if len(panels) > 1:
            sheet(panels, os.path.join(args.out, fig + ".svg"))
            rasterise(os.path.join(args.out, fig + ".svg"), os.path.join(args.out, fig + ".png"), args.dpi)
        if args.readme:
            os.makedirs(args.readme, exist_ok=True)
            src = os.path.join(args.out, fig + ".svg") if len(panels) > 1 else panels[0]
            rasterise(src, os.path.join(args.readme, fig + ".png"), 40 if len(panels) > 1 else 60)
    if failed:
        print("gallery: failed: " + ", ".join(failed), file=sys.stderr)
        return 1
    print(f"gallery: {len(todo)} panels in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
