#!/usr/bin/env python3
"""Compare two gallery folders (``scripts/gallery.py --out A`` and ``--out B``) raster by raster.

    python scripts/gallery_diff.py A B [--max 0.002] [--json OUT]

For every PNG present in both folders: the mean absolute ink difference (ink = 1 - grey level,
in [0, 1]) over the pixels, and the largest one. PNGs are decoded through ``convert FILE ppm:-``
(ImageMagick). Exit status 1 when a figure differs by more than ``--max`` or has another size.
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np


def read_ink(path):
    """Ink ``(H, W)`` in [0, 1] of a PNG (1 = black)."""
    raw = subprocess.run(["convert", path, "ppm:-"], check=True, capture_output=True).stdout
    parts = raw.split(maxsplit=4)              # P6, width, height, maxval, data
    if parts[0] != b"P6":
        raise ValueError(f"{path}: expected a binary PPM from convert, got {parts[0]!r}")
    w, h, mx = int(parts[1]), int(parts[2]), int(parts[3])
    data = np.frombuffer(parts[4][:w * h * 3], np.uint8).reshape(h, w, 3)
    return 1.0 - data.mean(axis=2) / mx


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--max", type=float, default=0.002)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    names = sorted(set(n for n in os.listdir(args.a) if n.endswith(".png")) &
                   set(n for n in os.listdir(args.b) if n.endswith(".png")))
    rows, bad = [], 0
    for n in names:
        ia, ib = read_ink(os.path.join(args.a, n)), read_ink(os.path.join(args.b, n))
        if ia.shape != ib.shape:
            rows.append({"figure": n, "size_a": ia.shape, "size_b": ib.shape})
            bad += 1
            print(f"{n:28s} size {ia.shape} != {ib.shape}")
            continue
        d = np.abs(ia - ib)
        r = {"figure": n, "mean_abs_ink_diff": float(d.mean()), "max_abs_ink_diff": float(d.max())}
        rows.append(r)
        flag = "" if r["mean_abs_ink_diff"] <= args.max else "  > max"
        bad += bool(flag)
        print(f"{n:28s} mean {r['mean_abs_ink_diff']:.6f}  max {r['max_abs_ink_diff']:.3f}{flag}")
    print(f"{len(names)} figures compared, {bad} over {args.max}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
