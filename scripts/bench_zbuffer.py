"""zbuffer: numpy z-buffer of the teapot (tessellation + rasterisation), median of several runs.

A component benchmark (not a user job): wall ms and CPU ms (``time.process_time``) of each
stage, since on a loaded machine the wall time mostly measures the other processes."""
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def add_arguments(parser):
    parser.add_argument("--model", default="teapot")
    parser.add_argument("--resolution", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--points", type=int, default=2000, help="points for the ray-cast timing")


def run(args):
    import numpy as np
    from textart_addon.core import models
    from textart_addon.core.scene.camera import Camera
    from textart_addon.core.geometry.tessellate import tessellate
    from textart_addon.core.scene.visibility import rasterize, zbuffer, raycast_visible, map_shape
    S = models.load(args.model)
    cam = Camera.from_view(S, (1, -2, 1), page=(200, 200))
    shape = map_shape(cam.page_size, args.resolution)
    tt, tr, ct, cr = [], [], [], []
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        m = tessellate(S, cam, resolution=args.resolution)
        t1, c1 = time.perf_counter(), time.process_time()
        D = rasterize(m.vertices, m.triangles, cam, shape, boundary=m.boundary)
        t2, c2 = time.perf_counter(), time.process_time()
        tt.append(t1 - t0)
        tr.append(t2 - t1)
        ct.append(c1 - c0)
        cr.append(c2 - c1)
    dm = zbuffer(S, cam, resolution=args.resolution, mesh=m)
    rng = np.random.default_rng(0)
    k = max(1, args.points // len(S))
    P = np.concatenate([s.evaluate(*rng.random((2, k))) for s in S])
    t0 = time.perf_counter()
    a = dm.visible(P)
    t1 = time.perf_counter()
    b = raycast_visible(S, cam, P)
    t2 = time.perf_counter()
    med = lambda x: float(np.median(x)) * 1000
    return {"model": args.model, "resolution": list(shape), "triangles": int(len(m.triangles)),
            "tessellate_ms": med(tt), "rasterize_ms": med(tr), "zbuffer_ms": med(np.add(tt, tr)),
            "tessellate_cpu_ms": med(ct), "rasterize_cpu_ms": med(cr), "zbuffer_cpu_ms": med(np.add(ct, cr)),
            "covered_pixels": int(np.isfinite(D).sum()), "lookup_ms_per_1000_points": (t1 - t0) * 1e6 / len(P),
            "raycast_ms_per_1000_points": (t2 - t1) * 1e6 / len(P), "points": int(len(P)),
            "agreement": float(np.mean(a == b)), "repeat": args.repeat}
