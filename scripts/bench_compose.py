"""Benchmark: exact composition of random cubic segments on Newell's teapot.

Used by ``scripts/bench.py compose`` (``add_arguments(parser)`` + ``run(args) -> dict``) and runnable
alone: ``python scripts/bench_compose.py [--segments 20000] [--runs 5]``.

Segments are glyph-like: a random start point in the (u, v) domain of a random patch and three
more control points within ``--seg-size`` (fraction of the patch's parameter box) of it, as text
layout produces. Reported: µs per segment for ``compose_curves`` (split + group + compose;
median of ``--runs``), the compose kernel alone, cubic pieces per segment at ``--tol`` × model
size, and the accuracy against pointwise surface evaluation.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

import _venv  # noqa: E402,F401  (this checkout's textart_addon)

from textart_addon.core.geometry import bezier as bz  # noqa: E402
from textart_addon.core.geometry import compose as cp  # noqa: E402


def _teapot():
    try:
        from textart_addon.core import models
        return models.load("teapot")
    except ImportError:
        pass
    from textart_addon.core.geometry.surface import NurbsSurface
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data",
                        "teapot.txt")
    rows = [ln.strip() for ln in open(path) if ln.strip() and not ln.startswith("#")]
    npatch = int(rows[0])
    idx = [[int(x) - 1 for x in r.split(",")] for r in rows[1:1 + npatch]]
    pts = np.array([[float(x) for x in r.split(",")] for r in rows[2 + npatch:]])
    kv = [0, 0, 0, 0, 1, 1, 1, 1]
    return [NurbsSurface(pts[np.array(i)].reshape(4, 4, 3), kv, kv, 3, 3) for i in idx]


def add_arguments(parser):
    parser.add_argument("--segments", type=int, default=20000, help="number of cubic segments")
    parser.add_argument("--runs", type=int, default=5, help="timed runs (median reported)")
    parser.add_argument("--tol", type=float, default=1e-3,
                        help="cubic approximation tolerance as a fraction of the model size")
    parser.add_argument("--seg-size", type=float, default=0.05,
                        help="segment extent as a fraction of a patch's parameter box")
    parser.add_argument("--seed", type=int, default=0)
    return parser


def _segments(surfaces, n, size, rng):
    """Per surface: array (n_s, 4, 2) of glyph-like cubic segments in its domain."""
    which = rng.integers(0, len(surfaces), n)
    out = []
    for si, S in enumerate(surfaces):
        m = int(np.count_nonzero(which == si))
        (u0, u1), (v0, v1) = S.domain
        lo = np.array([u0, v0])
        wid = np.array([u1 - u0, v1 - v0])
        start = rng.uniform(0, 1 - size, (m, 1, 2))
        c = start + size * rng.uniform(0, 1, (m, 4, 2))
        out.append(lo + c * wid)
    return out


def run(args):
    rng = np.random.default_rng(args.seed)
    surfaces = _teapot()
    segs = _segments(surfaces, args.segments, args.seg_size, rng)
    lo = np.min([S.bbox()[0] for S in surfaces], axis=0)
    hi = np.max([S.bbox()[1] for S in surfaces], axis=0)
    size = float(np.linalg.norm(hi - lo))
    tol = args.tol * size
    for S in surfaces:                     # warm the patch cache (extraction is done once)
        cp.patch_grid(S)

    def timed(fn):
        ts = []
        res = None
        for _ in range(args.runs):
            t = time.perf_counter()
            res = fn()
            ts.append(time.perf_counter() - t)
        return float(np.median(ts)), res

    t_full, batches = timed(lambda: [cp.compose_curves(S, c) for S, c in zip(surfaces, segs)])
    grids = [cp.patch_grid(S) for S in surfaces]
    locs = [cp.split_curves(g, c)[3] for g, c in zip(grids, segs)]
    t_kernel, _ = timed(lambda: [cp.compose_batch(g.patches[0], l) for g, l in zip(grids, locs)])
    t_sym, _ = timed(lambda: [cp.compose_batch(g.patches[0], l, "symbolic")
                              for g, l in zip(grids, locs)])
    t_cub, fits = timed(lambda: [b.to_cubics(tol) for b in batches])
    n = args.segments
    cubics = sum(len(f.cubics) for f in fits)
    pieces = sum(len(b) for b in batches)
    # accuracy against pointwise evaluation, and the cubic error measured densely
    s = np.linspace(0, 1, 65)
    err = 0.0
    cub_err = 0.0
    for S, b, c, f in zip(surfaces, batches, segs, fits):
        got = b.evaluate(s)
        t = b.t_range[:, :1] + s * (b.t_range[:, 1:] - b.t_range[:, :1])
        uv = bz.de_casteljau(c[b.curve_index][:, None], t)
        ref = S.evaluate(uv[..., 0], uv[..., 1])
        err = max(err, float(np.abs(got - ref).max()))
        sr = f.s_range
        ss = sr[:, :1] + s * (sr[:, 1:] - sr[:, :1])
        exact = bz.de_casteljau(b.homogeneous[f.piece_index][:, None], ss)
        exact = exact[..., :3] / exact[..., 3:]
        approx = bz.evaluate(f.cubics, s)
        cub_err = max(cub_err, float(np.linalg.norm(approx - exact, axis=-1).max()))
    return {
        "segments": n,
        "surfaces": len(surfaces),
        "composed_degree": int(batches[0].degree),
        "us_per_segment": 1e6 * t_full / n,
        "us_per_segment_kernel": 1e6 * t_kernel / n,
        "us_per_segment_symbolic_kernel": 1e6 * t_sym / n,
        "us_per_segment_cubic_fit": 1e6 * t_cub / n,
        "exact_pieces_per_segment": pieces / n,
        "cubic_pieces_per_segment": cubics / n,
        "tolerance": tol,
        "max_cubic_error_over_tol": cub_err / tol,
        "max_compose_error_rel": err / size,
        "model_size": size,
        "runs": args.runs,
        "seg_size": args.seg_size,
    }


def main(argv=None):
    p = add_arguments(argparse.ArgumentParser(description=__doc__.splitlines()[0]))
    print(json.dumps(run(p.parse_args(argv)), indent=2))


if __name__ == "__main__":
    main()
