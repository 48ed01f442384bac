"""Boundary style: the visible isoparametric boundary (and optional interior iso) curves of
every patch, as polylines."""
from __future__ import annotations

import time

import numpy as np

from ..drawing import Drawing
from ..options import BoundaryOptions
from ..scene.visibility import zbuffer
from . import StyleResult


def render_boundary(scene, *, depth_map=None, progress=None, **options):
    """Keyword form of :func:`boundary_style` (fields of :class:`BoundaryOptions`)."""
    return boundary_style(scene, BoundaryOptions.from_kwargs(**options), depth_map=depth_map,
                          progress=progress)


def boundary_style(scene, options: BoundaryOptions, *, depth_map=None, progress=None) -> StyleResult:
    """Visible isoparametric boundary curves (plus ``options.iso`` interior ones per direction)
    of every patch as polylines -> StyleResult."""
    o = options
    line_width, iso, step_mm, color = o.line_width, o.iso, o.step_mm, o.line_color
    zbuffer_resolution = o.zbuffer_resolution
    t0 = time.perf_counter()
    cam = scene.camera
    if depth_map is None:
        depth_map = zbuffer(scene.surfaces, cam, resolution=zbuffer_resolution)
    t1 = time.perf_counter()
    d = Drawing(cam.page_size)
    n_curves = 0
    for k, (s, name) in enumerate(zip(scene.surfaces, scene.names)):
        (u0, u1), (v0, v1) = s.domain
        curves = []
        for val in np.linspace(u0, u1, int(iso) + 2):
            curves.append(("u", val))
        for val in np.linspace(v0, v1, int(iso) + 2):
            curves.append(("v", val))
        for ci, (dirn, val) in enumerate(curves):
            t = np.linspace(0, 1, 9)
            probe = s.evaluate(val, v0 + t * (v1 - v0)) if dirn == "u" else s.evaluate(u0 + t * (u1 - u0), val)
            L = np.linalg.norm(np.diff(cam.project(probe), axis=0), axis=1).sum()
            if not np.isfinite(L) or L < 1e-3:
                continue                                  # collapsed edge (pole)
            n = int(np.clip(np.ceil(L * 1.6 / step_mm), 16, 4000))
            t = np.linspace(0, 1, n)
            P = s.evaluate(val, v0 + t * (v1 - v0)) if dirn == "u" else s.evaluate(u0 + t * (u1 - u0), val)
            vis = depth_map.visible(P)
            n_curves += 1
            for a, b in _runs(vis):
                if b - a < 2:
                    continue
                interior = 0 < ci % (int(iso) + 2) < int(iso) + 1
                d.add_polyline(cam.project(P[a:b]), width=line_width * (0.6 if interior else 1.0),
                               color=color, layer=name, source=name, style="boundary",
                               points3d=P[a:b])
        if progress is not None:
            progress((k + 1) / len(scene.surfaces), f"boundary {name}")
    t2 = time.perf_counter()
    return StyleResult(d, {"strokes": len(d), "curves": n_curves,
                           "seconds": {"depth": t1 - t0, "curves": t2 - t1}})


def _runs(mask):
    """``[(start, stop)]`` of the True runs of a bool array."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    e = np.flatnonzero(np.diff(m.astype(np.int8)))
    return list(zip(e[::2], e[1::2]))


__all__ = ["boundary_style", "render_boundary"]
