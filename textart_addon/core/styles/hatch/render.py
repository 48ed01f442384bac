"""Hatching style of paper 001 end to end: shader functional δ -> Algorithm 1 coverage ->
visibility -> :class:`Drawing`.

Tone and δ.  A shader gives an illumination intensity ``s ∈ [0, 1]`` (1 = lit) at surface samples
(``core/shading.py``: ``'cosine'``, ``'diffuse'`` Eq. 1, ``'specular'`` Eq. 2 with power ``c``,
``'silhouette'`` Eq. 4, ``'distance'``; plus here ``'point'``: the trivariate ``δ(x, y, z)`` of a
point light with distance⁴ attenuation, Fig. 13; any Python callable).  The ink tone is
``t = 1 − s`` (for ``'silhouette'`` Eq. 4's value itself is the tone, so lines crowd at the
silhouettes, "enhancing" them); ``negative`` swaps ``t`` and ``1 − t`` (Fig. 13's "dark spots
represent the highlight").  δ maps the tone to a spacing: ``δ = 1 / max(t, floor)`` (``tone_map=
'inverse'``, ink density ∝ tone) or ``δ = 1 + (1/floor − 1)(1 − t)`` (``'linear'``, Eq. 1's δ ∝ s);
both give δ = 1 in the darkest tone — there neighbouring lines are at most ``2 ξ`` of the
picture's larger side apart (``density`` = ξ) — and ``1/floor`` in the lightest (sparse, finite).

Options: :class:`~textart_addon.core.options.HatchOptions` (every field with its default, bounds,
unit, help and CLI flag).  Notes on a few of them:

output        'polyline' | 'cubic';  tolerance (page mm).  Both are fitted to the exact
              visible iso-curve pieces (homogeneous Bézier segments restricted to the visible
              parameter intervals, :func:`compose.cubic_approximation` in page space): cubic
              output is within ``tolerance`` of the exact projected curve (guaranteed, Hermite
              cubics at equal parameters); polyline output is those cubics fitted within
              ``tolerance/2`` and cut into chords within ``tolerance/2`` (guaranteed ``≤
              tolerance``).  stats['error_bound'] is the largest guaranteed bound.  Not with
              ``wobble`` > 0 (a deliberate displacement).  In width mode cubic nodes / polyline
              vertices are at most ``vis_step`` mm apart and carry the tone's width.
max_width     width mode: the darkest width, default 1.1·ξ·L/2 (L the larger page side).
taper_mm      Section V: where Algorithm 1's zero set ends an inserted (partial) isocurve inside
              the surface (not at visibility cuts or surface boundaries) the width ramps
              linearly from 0 at the end to its value ``taper_mm`` page mm along the stroke
              (per-vertex widths; polylines get a vertex where the ramp ends, cubics nodes at
              most taper/4 apart in the ramp).  Default 0 (off; 2 is a good value).
grazing_bias  slope-scaled depth bias (pixels × tan θ, from the exact normal at each sample) that
              closes hidden gaps of a curve between visible samples, seen at grazing angles near
              silhouettes; grazing_cos drops visible stretches whose samples all see background
              and have |n·v| below it (back curves popping out behind a silhouette).
point_light   (x, y, z) world position of an extra point light ('point' shader, Fig. 13:
              intensity (d_ref / d)^point_gamma).

Paper figures (``B="python scripts/textart_batch.py --style hatch"``, add ``--svg/--png OUT``):

* Fig. 1  ``$B --model sphere --hatch-constant --hatch-noise 0 --density X``, X = 0.04 0.02 0.01 0.005
* Fig. 2  ``$B --model sphere --density X``, X = 0.02 0.01 0.005 0.0025
* Fig. 5/6 ``$B --model teapot --density 0.004 --hatch-noise 0`` / the same without ``--hatch-noise 0``
* Fig. 7  ``$B --model teapot --density X``, X = 0.008 0.004 0.002 0.001
* Fig. 8  ``$B --model teapot --density 0.003 --shader specular --hatch-diffuse 0.5
  --hatch-specular 0.9 --shininess C``, C = 3 12 50 200
* Fig. 10 ``$B --model cones --density 0.004``
* Fig. 11 ``$B --model table --density 0.004 --hatch-reverse table.top --hatch-object-density table.top=2``
* Fig. 12 ``$B --model table --density 0.006 --shader silhouette --hatch-dir uv``
* Fig. 13 ``$B --model table --density 0.006 --shader point --hatch-point-light 0.8 -0.8 1.6
  --negative --hatch-dir uv``
* Fig. 14 ``$B --model table --density 0.004 --hatch-mode width``
"""
from __future__ import annotations

import fnmatch
import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ...geometry import bezier as bz
from ...scene import shading
from ...geometry.compose import cubic_approximation
from .coverage import (Coverage, bern_restrict, bernstein, bernstein_deriv, cover,
                       orient_surface, patch_points_normals)
from ...drawing import Drawing
from ...errors import InputError, RenderError
from ...geometry.vnorm import vnorm
from ...options import HatchOptions
from .. import StyleResult

__all__ = ["hatch_style", "render_hatch", "hatch_coverage", "delta_function", "CoverageInfo"]


@dataclass(frozen=True)
class CoverageInfo:
    """What :func:`hatch_coverage` computed besides the coverages: the shader functional δ and
    the ink tone (both ``fn(points (K,3), normals (K,3), surface_index (K,)) -> (K,)``), ξ, the
    larger page side L (mm) and the random generator it used."""
    delta_fn: object
    tone_fn: object
    xi: float
    L: float
    rng: object


def _matches(name, index, patterns):
    for p in patterns:
        if isinstance(p, (int, np.integer)):
            if int(p) == index:
                return True
        elif fnmatch.fnmatchcase(str(name), str(p)) or str(name) == str(p) \
                or str(name).startswith(str(p) + "."):
            return True
    return False


# ----------------------------------------------------------------------------- shader -> δ
def delta_function(scene, options: HatchOptions):
    """``fn(points (K,3), normals (K,3), surface_index (K,)) -> δ (K,)`` for :func:`cover`, and
    ``tone_fn`` with the same signature giving the ink tone in [0, 1]."""
    o = options
    shader, negative = o.shader, o.negative
    cam = scene.camera
    lights = list(scene.lights)
    if o.point_light is not None:
        from ...scene.lights import Light
        lights.append(Light.point(o.point_light))
    params = o.params()
    if shader == "silhouette" and o.c is not None:
        params = params.with_(gamma=o.c)
    if scene.ambient_total:
        params = params.with_(ambient=params.ambient + scene.ambient_total)
    real_lights = [l for l in lights if getattr(l, "kind", "directional") != "ambient"]
    field = o.get("field")
    if shader == "point" or (shader == "distance" and params.distance_ref is None):
        pts = [l for l in real_lights if l.kind == "point"]
        if not pts and field is None:
            raise RenderError(f"the {shader} shader needs a point light: give one with "
                              f"--hatch-point-light X Y Z (option point_light) or a point light in the scene.")
        if pts:
            # a fixed reference distance for every batch: the nearest scene sample
            from ...scene.camera import sample_surfaces
            P = sample_surfaces(scene.surfaces, 16)
            dref = float(np.linalg.norm(P - np.asarray(pts[0].position)[None], axis=1).min())
            params = params.with_(distance_ref=max(dref, 1e-12))
    shadow_light = None
    if shader == "point" and field is None:
        shadow_light = [l for l in real_lights if l.kind == "point"][0]   # cast shadows: its own
        pos = np.asarray(shadow_light.position, dtype=float)
        dref, g = params.distance_ref, float(o["point_gamma"])

        def field(P):
            d = np.linalg.norm(P - pos[None], axis=1)
            return (dref / np.maximum(d, 1e-300)) ** g
    floor = float(o.floor)
    tone_map = o.tone_map
    constant = bool(o.constant) or o.mode == "width"

    def tone_fn(X, N, si):
        if field is not None:                      # trivariate δ(x, y, z)
            s = np.clip(np.asarray(field(X), dtype=float).reshape(-1), 0.0, 1.0)
            if shadow_light is not None and params.shadows is not None:
                s = s * shading.lit_fraction(params.shadows, shadow_light, X, N)
            t = 1.0 - s
        else:
            V = cam.view_dirs(X)
            s = shading.shade(shader, X, N, V, real_lights, params)
            t = s if shader == "silhouette" else 1.0 - s
        t = np.where(np.isfinite(t), t, 1.0)
        return 1.0 - t if negative else t

    def delta_fn(X, N, si):
        if constant:
            return np.ones(len(X))
        t = tone_fn(X, N, si)
        if tone_map == "inverse":
            return 1.0 / np.maximum(t, floor)
        return 1.0 + (1.0 / floor - 1.0) * (1.0 - t)

    return delta_fn, tone_fn


# ----------------------------------------------------------------------------- coverage
def hatch_coverage(scene, options: HatchOptions, progress=None):
    """Algorithm 1 over every surface of ``scene`` -> ``(list[Coverage], CoverageInfo)``.

    One :class:`Coverage` per group of (oriented) surfaces with equal degrees.  Work estimates
    (iso-curves of the darkest tone, curves forced by ``min_level``) are checked against
    ``max_curves`` before any work."""
    o = options
    xi = float(o.density)
    cam = scene.camera
    Lpage = float(max(cam.page_size))
    direction = o.direction
    delta_fn, tone_fn = delta_function(scene, o)
    rev = list(o["reverse"] or ())
    dens = dict(o["object_density"] or {})
    oriented = []
    for i, (S, name) in enumerate(zip(scene.surfaces, scene.names)):
        dirs = ["u", "v"] if direction == "uv" else [direction]
        swap = _matches(name, i, rev)
        factor = 1.0
        for pat, f in dens.items():
            if _matches(name, i, [pat]):
                factor = float(f)
        if not (np.isfinite(factor) and factor > 0):
            raise InputError(f"object density factor for {name!r} must be positive, got {factor}.")
        for d in dirs:
            dd = {"u": "v", "v": "u"}[d] if swap else d
            oriented.append(orient_surface(S, i, dd, cam.page_matrix, float(o["seg_len"]) * Lpage,
                                           reverse=swap, scale=factor))
    # refuse absurd densities up front: the darkest tone needs one curve per 2ξ of the page
    # across each surface's projected extent (an upper estimate of Algorithm 1's count)
    est = 0.0
    for OS in oriented:
        X = OS.patches.reshape(-1, 4) @ cam.page_matrix.T
        w = X[:, 2]
        ok = w > 0
        if ok.any():
            q = X[ok, :2] / w[ok, None]
            est += float(np.linalg.norm(q.max(axis=0) - q.min(axis=0))) / (2.0 * xi * Lpage / OS.scale)
    max_curves = int(o.max_curves)
    if max_curves > 0 and est > max_curves:
        raise InputError(f"density ξ = {xi:g} would need about {est:,.0f} iso-curves, more than the "
                         f"limit of {max_curves:,}; use a larger density (or raise the limit: --opt max_curves=N)")
    forced = len(oriented) * (2 ** int(o.min_level) + 1)    # curves of min_level's forced splits
    if max_curves > 0 and forced > max_curves:
        raise InputError(f"--hatch-min-level {o.min_level} forces at least {forced:,} iso-curves, "
                         f"more than the limit of {max_curves:,}; use a lower level (or raise the "
                         f"limit: --opt max_curves=N)")
    groups = {}
    for OS in oriented:
        groups.setdefault(OS.degrees, []).append(OS)
    rng = np.random.default_rng(o.seed)
    max_gap = o.max_gap
    if max_gap is None:         # "σ too large": beyond what δ̂ sampled on two curves can vouch for
        max_gap = max(0.1, xi / float(o.floor))
    max_gap_mm = float(max_gap) * Lpage
    covs = []
    for key in sorted(groups):
        def prog(level, n, _k=key):
            if progress is not None:
                progress(min(0.6, 0.05 + 0.04 * level), f"hatching level {level}: {n} pairs")
        covs.append(cover(groups[key], cam.page_matrix, delta_fn, 2.0 * xi * Lpage,
                          min_level=int(o["min_level"]), max_level=int(o["max_level"]),
                          max_gap=max_gap_mm, noise=float(o["noise"]), rng=rng, progress=prog))
    return covs, CoverageInfo(delta_fn, tone_fn, xi, Lpage, rng)


# ----------------------------------------------------------------------------- sampling
def _sample_pieces(cov, M, tol, vis_step):
    """Samples of every drawn piece, chained: returns dict of flat arrays.

    chain (P,), cs (P,), t (P,), page (P,2), world (P,3), chain_first/chain_last (P,) bool
    (first/last sample of its chain), piece (P,) and per piece a, ab, n, row0 (for
    :func:`_t_prev`); per chain: zs_start/zs_end (n_chains,) bool, the
    chain starts/ends where Algorithm 1's zero set of Ψ ended the (partial) isocurve, i.e. not
    on the surface's boundary in the curve parameter.  Samples serve the visibility test only;
    the drawn geometry is fitted to the exact curve (:func:`_fit_runs`)."""
    K = cov.piece_cs.size
    if K == 0:
        return None
    curve = cov.cs_curve[cov.piece_cs]
    seg = cov.cs_seg[cov.piece_cs]
    order = np.lexsort((cov.piece_a, seg, curve))
    cs = cov.piece_cs[order]
    a = cov.piece_a[order]
    b = cov.piece_b[order]
    curve, seg = curve[order], seg[order]
    # restricted control polygons (world homogeneous and projected) -> sample counts
    Rw = bern_restrict(cov.cs_cp[cs], a, b)                        # (K, r+1, 4)
    C = Rw @ M.T                                                   # (K, r+1, 3)
    xy = C[..., :2] / C[..., 2:3]
    d = xy.shape[1] - 1
    length = vnorm(np.diff(xy, axis=1), axis=2).sum(axis=1)
    if d >= 2:
        m2 = vnorm(xy[:, 2:] - 2 * xy[:, 1:-1] + xy[:, :-2], axis=2).max(axis=1)
        n_tol = np.sqrt(d * (d - 1) * m2 / (8.0 * tol))
    else:
        n_tol = np.ones(K)
    n = np.maximum(np.ceil(np.maximum(n_tol, length / vis_step)), 1).astype(np.intp)
    n = np.minimum(n, 4000)
    # chain breaks
    cont = np.zeros(K, dtype=bool)
    same = curve[1:] == curve[:-1]
    cont[1:] = same & (((seg[1:] == seg[:-1]) & (np.abs(a[1:] - b[:-1]) < 1e-9))
                       | ((seg[1:] == seg[:-1] + 1) & (a[1:] < 1e-9) & (b[:-1] > 1 - 1e-9)))
    chain = np.cumsum(~cont) - 1
    # per piece: n+1 samples, the first dropped when the piece continues the previous one
    cnt = n + 1 - cont
    tot = int(cnt.sum())
    pidx = np.repeat(np.arange(K), cnt)
    start = np.cumsum(cnt) - cnt
    # per sample, each piece's values gathered once ((b - a)[p] is b[p] - a[p], the same numbers)
    local = np.arange(tot)
    local -= (start - cont).take(pidx)                             # 0..n within the piece
    page, world = _eval_uniform(np.concatenate([Rw, C], axis=2), n, cont, start, tot,
                                projected=True, pidx=pidx, step=local)   # (P, 2), (P, 3)
    ab = b - a
    t = a.take(pidx) + ab.take(pidx) * (local / n.take(pidx))
    del local
    # chain ends where Algorithm 1's zero set (not the surface's v boundary) ended the curve
    nv = np.array([len(S.v_breaks) - 1 for S in cov.surfaces])[cov.curve_surf[curve]]
    last_piece = np.ones(K, dtype=bool)
    last_piece[:-1] = ~cont[1:]
    zs_start = ~((seg[~cont] == 0) & (a[~cont] < 1e-9))
    zs_end = ~((seg[last_piece] == nv[last_piece] - 1) & (b[last_piece] > 1 - 1e-9))
    ch = chain[pidx]
    first = np.ones(tot, dtype=bool)
    first[1:] = ch[1:] != ch[:-1]
    lastf = np.ones(tot, dtype=bool)
    lastf[:-1] = first[1:]
    return {"chain": ch, "cs": cs[pidx], "t": t, "piece": pidx, "a": a, "ab": ab, "n": n,
            "row0": start - cont, "page": page, "world": world,
            "n_chains": int(chain[-1]) + 1, "zs_start": zs_start, "zs_end": zs_end,
            "chain_first": first, "chain_last": lastf}


def _eval_uniform(ctrl, n, skip_first, start, total, projected=False, pidx=None, step=None,
                  chunk=1 << 16):
    """Bézier curves ``ctrl (K, r+1, D)`` at ``n[k] + 1`` equal parameter steps each (the first
    left out where ``skip_first``), as rows ``start[k]..`` of a ``(total, D)`` array.

    Curves with equal ``n`` share one Bernstein matrix: one matrix product per distinct ``n``
    (:func:`_uniform_table`), then one row gather puts every sample in place.  ``pidx, step``
    (optional, ``(total,)``): the curve and step of every row, when the caller has them.
    ``projected`` (``D = 7``: homogeneous world ``(x, y, z, w)`` then homogeneous page ``(X, Y,
    W)``): returns ``(page (total, 2), world (total, 3))``."""
    K = ctrl.shape[0]
    if pidx is None:
        pidx = np.repeat(np.arange(K), n + 1 - skip_first)
        step = np.arange(total) - (start - skip_first).take(pidx)
    if not projected:
        table, row0, stride = _uniform_table(ctrl, n)
        return table.take(row0.take(pidx) + step * stride.take(pidx), axis=0)
    (tp, tw), row0, stride = _uniform_table(ctrl, n, [((4, 5), 6), ((0, 1, 2), 3)])
    page, world = np.empty((total, 2)), np.empty((total, 3))
    for a in range(0, total, chunk):             # in chunks: the row indices stay small
        p = pidx[a:a + chunk]
        src = row0.take(p)
        src += step[a:a + chunk] * stride.take(p)
        tp.take(src, axis=0, out=page[a:a + chunk])
        tw.take(src, axis=0, out=world[a:a + chunk])
    return page, world


def _dehomogenise(V, cols, wcol, out=None):
    """``V[:, cols] / V[:, wcol:wcol+1]`` column by column (long strided loops instead of a
    broadcast over rows of two or three: the same quotients, a third of the time)."""
    out = np.empty((V.shape[0], len(cols))) if out is None else out
    w = V[:, wcol]
    for j, c in enumerate(cols):
        np.divide(V[:, c], w, out=out[:, j])
    return out


def _uniform_table(ctrl, n, split=None):
    """Every curve at its ``n[k] + 1`` steps: ``(table (Σ (n+1), D), row0 (K,), stride (K,))``,
    step ``j`` of curve ``k`` in row ``row0[k] + j · stride[k]``.  Per distinct step count ``m``
    one matrix product of the Bernstein matrix ``(m+1, r+1)`` with the group's control points
    coefficient-major ``(r+1, k·D)`` (each entry the same r+1-term dot product as
    ``matmul(B, ctrl[k])`` curve by curve), written step-major into the table.  ``split``:
    ``[(cols, wcol), ...]``: instead of one table, one per entry holding ``:func:`_dehomogenise`
    (values, cols, wcol)`` (narrower tables: no 7-column array of every step)."""
    K, r1, D = ctrl.shape
    order = np.argsort(n, kind="stable")
    cut = np.flatnonzero(np.diff(n[order])) + 1
    N = int((n + 1).sum())
    tables = [np.empty((N, D))] if split is None else [np.empty((N, len(c))) for c, _ in split]
    row0 = np.empty(K, dtype=np.intp)
    stride = np.empty(K, dtype=np.intp)
    off = 0
    for grp in np.split(order, cut):
        m, k = int(n[grp[0]]), grp.size
        B = _bernstein_matrix(r1 - 1, m)                          # (m+1, r+1)
        rows = slice(off, off + (m + 1) * k)
        X = ctrl[grp].transpose(1, 0, 2).reshape(r1, k * D)
        if split is None:
            np.matmul(B, X, out=tables[0][rows].reshape(m + 1, k * D))
        else:
            V = (B @ X).reshape(-1, D)
            for t, (cols, wcol) in zip(tables, split):
                _dehomogenise(V, cols, wcol, out=t[rows])
        row0[grp] = off + np.arange(k)
        stride[grp] = k
        off += (m + 1) * k
    return (tables[0] if split is None else tables), row0, stride


_BMAT: dict = {}


def _bernstein_matrix(d, m):
    """Bernstein basis ``(m+1, d+1)`` of degree ``d`` at ``s = i/m`` (cached)."""
    key = (d, m)
    B = _BMAT.get(key)
    if B is None:
        B = _BMAT[key] = bernstein(d, np.arange(m + 1) / m)
    return B


def _runs(flag, ch):
    """Maximal runs of ``flag`` within chains: ``(idx, rid, first, last)`` (sample indices, their
    run ids, first/last sample of each run)."""
    P = flag.size
    brk = np.ones(P, dtype=bool)
    brk[1:] = (ch[1:] != ch[:-1]) | ~flag[:-1]
    rid = np.cumsum(flag & brk) - 1
    idx = np.nonzero(flag)[0]
    r = rid[idx]
    # r is 0, 0, .., 1, .. (every run non-empty, in order): each run's first / last sample is
    # where r steps (what np.minimum.at / np.maximum.at over the runs gave, without them)
    if r.size:
        step = np.flatnonzero(r[1:] != r[:-1])
        first = idx[np.concatenate(([0], step + 1))].astype(np.intp, copy=False)
        last = idx[np.concatenate((step, [r.size - 1]))].astype(np.intp, copy=False)
    else:
        first = last = np.zeros(0, dtype=np.intp)
    return idx, r, first, last


def _all_per_run(r, n_runs, values):
    """``bool (n_runs,)``: every ``values[k]`` of run ``r[k]`` is True (runs ids ``r`` as from
    :func:`_runs`, each run non-empty); the result of ``np.logical_and.at`` on all-True."""
    return np.bincount(r[~values], minlength=n_runs) == 0


def _cs_sizes(cov, cs):
    """The size of the surface (control-net box diagonal) of every curve segment ``cs``: the
    depth test's push is a fraction of it (see :meth:`DepthMap.push_distances`)."""
    sizes = getattr(cov, "_cs_size", None)
    if sizes is None:
        sizes = np.empty(len(cov.surfaces))
        for k, S in enumerate(cov.surfaces):     # control-net box diagonal (contains the surface)
            X = S.patches[..., :3].reshape(-1, 3) / S.patches[..., 3:].reshape(-1, 1)
            sizes[k] = float(np.linalg.norm(X.max(axis=0) - X.min(axis=0)))
        sizes = sizes[cov.curve_surf[cov.cs_curve]]
        try:
            cov._cs_size = sizes
        except AttributeError:
            pass
    return sizes.take(cs)


def _sample_visibility(cov, smp, depth_map, normal_bias=0.5, max_tan=20.0, grazing_cos=0.1):
    """Visibility ``bool (P,)`` of the samples of :func:`_sample_pieces`, without the dashes the
    plain depth test (:meth:`DepthMap.visible`) leaves near silhouettes.  Returns ``(vis, vb)``.

    Two kinds of dashes, both fixed with the exact normal at each sample (its (patch, s, t) are
    known): (1) curves running on the back just behind a silhouette pop out in short stretches
    whose samples project outside the rasterised outline (map background) — a maximal visible
    stretch of a chain whose samples all see background and are all grazing (``|n·v| <
    grazing_cos``) is dropped (a front curve there is kept: it continues into samples on the
    map's surface); (2) front curves seen at grazing angles fail the test where the map's
    interpolated depth is less than the true depth by up to a pixel's worth of slope — a hidden
    stretch between visible samples of the same chain is made visible when every sample of it
    passes the test with the slope-scaled bias ``normal_bias × pixel × tan θ`` (``vb``; only
    computed for the samples of such gaps).
    Restricting the bias to such gaps keeps it from uncovering back-facing points just behind
    a silhouette or surfaces just behind an occluder, where the plain test is right."""
    W = smp["world"]
    vis, z, push = depth_map.visible_on_page(W, smp["page"], _cs_sizes(cov, smp["cs"]))
    if (normal_bias <= 0 and grazing_cos <= 0) or not vis.any():
        return vis, vis
    ch = smp["chain"]
    P = vis.size

    def normals(sel):                     # exact unit normals at the samples ``sel``
        return cov.points_normals(smp["cs"][sel], smp["t"][sel])[1]
    if grazing_cos > 0:
        idx, r, first, last = _runs(vis, ch)
        all_bg = _all_per_run(r, first.size, np.isinf(z[idx]))
        cand = idx[all_bg[r]]
        if cand.size:
            vd = depth_map.camera.view_dirs(W[cand])
            cosv = np.abs(np.sum(normals(cand) * vd, axis=1))
            lone = np.ones(P, dtype=bool)
            lone[cand] = cosv < grazing_cos
            all_lone = all_bg & _all_per_run(r, first.size, lone[idx])
            vis = vis.copy()
            vis[idx[all_lone[r]]] = False
    if normal_bias <= 0 or vis.all() or not vis.any():
        return vis, vis
    idx, r, first, last = _runs(~vis, ch)
    if idx.size == 0:
        return vis, vis
    fm = np.maximum(first - 1, 0)
    lp = np.minimum(last + 1, P - 1)
    left_ok = (first > 0) & (ch[fm] == ch[first]) & vis[fm]
    right_ok = (last < P - 1) & (ch[lp] == ch[last]) & vis[lp]
    gap = left_ok & right_ok
    cand = idx[gap[r]]
    vb = vis.copy()
    if cand.size == 0:
        return vis, vb
    vb[cand] = depth_map.visible(W[cand], normals=normals(cand), normal_bias=normal_bias,
                                 max_tan=max_tan, push=push[cand])
    all_b = gap & _all_per_run(r, first.size, vb[idx])
    out = vis.copy()
    out[idx[all_b[r]]] = True
    return out, vb


def _t_prev(smp, i):
    """Per sample ``i``: the parameter of the sample before it on sample ``i``'s curve segment
    (its own piece's previous step; 0.0 steps back to the piece's start ``a``, which is where
    a continuing piece meets the previous one)."""
    p = smp["piece"].take(i)
    loc = i - smp["row0"].take(p) - 1
    np.maximum(loc, 0, out=loc)
    return smp["a"].take(p) + smp["ab"].take(p) * (loc / smp["n"].take(p))


def _refine_transitions(cov, M, smp, vis, depth_map, iters=7):
    """Bisection between consecutive samples of a chain whose visibility differs.

    Returns (insert_after (T,), page (T,2), world (T,3), t (T,)) of the boundary points (visible
    side); ``t`` is the local parameter on the curve segment of sample ``insert_after + 1``."""
    ch = smp["chain"]
    diff = (vis[1:] != vis[:-1]) & (ch[1:] == ch[:-1])
    k = np.nonzero(diff)[0]
    if k.size == 0:
        return k, np.zeros((0, 2)), np.zeros((0, 3)), np.zeros(0)
    cs = smp["cs"][k + 1]
    lo = _t_prev(smp, k + 1)                # parameter of sample k on the segment of sample k+1
    hi = smp["t"][k + 1].copy()
    vis_lo = vis[k].copy()                  # visibility at lo
    sizes = _cs_sizes(cov, cs)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        H = cov.eval_cs(cs, mid)
        vm = depth_map.visible_on_page(_dehomogenise(H, (0, 1, 2), 3),
                                       _dehomogenise(H @ M.T, (0, 1), 2), sizes)[0]
        same = vm == vis_lo
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    tb = np.where(vis_lo, lo, hi)           # the visible side of the transition
    H = cov.eval_cs(cs, tb)
    ph = H @ M.T
    return k, ph[:, :2] / ph[:, 2:3], H[:, :3] / H[:, 3:4], tb


def _wobble(pts, amp, length, rng):
    """Low-amplitude smooth displacement normal to the polyline (hand-drawn look)."""
    if len(pts) < 2 or amp <= 0:
        return pts
    seg = vnorm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    tan = np.gradient(pts, axis=0)
    tn = vnorm(tan, axis=1, keepdims=True)
    tan = tan / np.where(tn > 0, tn, 1.0)
    nrm = np.stack([-tan[:, 1], tan[:, 0]], axis=1)
    ph = rng.uniform(0, 2 * np.pi, 3)
    lam = length * np.array([1.0, 0.43, 0.19])
    w = np.array([1.0, 0.4, 0.15])
    off = amp * (w[None] * np.sin(2 * np.pi * s[:, None] / lam[None] + ph[None])).sum(axis=1) / w.sum()
    return pts + off[:, None] * nrm


def _drop_specks(vis, chain, page, min_mm):
    """Drop visible runs shorter than ``min_mm`` on the page: specks.  They come from the depth
    test where a curve wraps over a silhouette (plate rims, the pedestal's edge: foreshortening
    packs several samples into a fraction of a millimetre) and from Algorithm 1 itself, which
    inserts a partial iso-curve wherever Ψ > 0, however small the interval; a dot there adds
    no tone, only noise.  ``min_mm`` (option ``min_run_mm``, default 0.3: about a line width) 0 keeps everything."""
    if min_mm <= 0 or vis.size == 0:
        return vis
    idx, r, first, last = _runs(vis, chain)
    if idx.size == 0:
        return vis
    seg = np.zeros(vis.size)
    seg[1:] = _chord_lengths(page)
    inner = idx[idx != first[r]]                  # samples after the first of their run
    # per run the sum of its segment lengths, in sample order from 0.0 (as np.add.at did)
    length = np.bincount(r[idx != first[r]], weights=seg[inner], minlength=first.size)
    drop = length < min_mm
    if not drop.any():
        return vis
    out = vis.copy()
    out[idx[drop[r]]] = False
    return out


def _chord_lengths(pts, nxt=None):
    """``vnorm(pts[nxt] - pts[nxt - 1], axis=1)`` of page points ``(N, 2)`` (``nxt`` default
    ``1..N-1``) by columns: the same sums of squares, without a reduction over rows of two."""
    sq = None
    for c in range(2):
        x = pts[:, c]
        d = x[1:] - x[:-1] if nxt is None else x.take(nxt) - x.take(nxt - 1)
        d *= d
        sq = d if sq is None else np.add(sq, d, out=sq)
    return np.sqrt(sq, out=sq)


def _visible_runs(cov, M, smp, depth_map, o):
    """Visible runs of the samples ``smp`` as exact parameter intervals (see
    :func:`_visible_intervals`); ``depth_map=None``: everything is visible."""
    P = smp["page"].shape[0]
    if depth_map is not None:
        vis, _ = _sample_visibility(cov, smp, depth_map, float(o["grazing_bias"]),
                                    float(o["grazing_max_tan"]), float(o["grazing_cos"]))
        vis = _drop_specks(vis, smp["chain"], smp["page"], float(o["min_run_mm"]))
        k_ins, _, _, t_ins = _refine_transitions(cov, M, smp, vis, depth_map)
    else:
        vis = _drop_specks(np.ones(P, dtype=bool), smp["chain"], smp["page"],
                           float(o["min_run_mm"]))
        k_ins = np.zeros(0, dtype=np.intp)
        t_ins = np.zeros(0)
    # merge the boundary points into the sample stream (after sample k), visible, exact (cs, t)
    order = _merge_order(P, k_ins)
    chain = np.concatenate([smp["chain"], smp["chain"][k_ins]])[order]
    vv = np.concatenate([vis, np.ones(k_ins.size, dtype=bool)])[order]
    cs_m = np.concatenate([smp["cs"], smp["cs"][k_ins + 1]])[order]
    t_m = np.concatenate([smp["t"], t_ins])[order]
    no = np.zeros(k_ins.size, dtype=bool)
    cfirst = np.concatenate([smp["chain_first"], no])[order]
    clast = np.concatenate([smp["chain_last"], no])[order]
    return _visible_intervals(chain, cs_m, t_m, vv, cfirst, clast, smp["zs_start"], smp["zs_end"])


def _merge_order(P, k_ins):
    """Order of ``concatenate([samples (P,), inserts])`` with insert ``j`` right after sample
    ``k_ins[j]`` (``k_ins`` ascending): the inverse of the positions, without a sort."""
    T = k_ins.size
    pos = np.empty(P + T, dtype=np.intp)
    pos[:P] = np.arange(P) + np.searchsorted(k_ins, np.arange(P), side="left")
    pos[P:] = k_ins + 1 + np.arange(T)
    order = np.empty(P + T, dtype=np.intp)
    order[pos] = np.arange(P + T)
    return order


def _visible_intervals(chain, cs, t, vis, chain_first, chain_last, zs_start, zs_end):
    """Exact parameter intervals of the visible runs of a (merged) sample stream.

    A run is a maximal stretch of visible points of one chain; between two consecutive points
    ``i-1, i`` the curve is the segment ``cs[i]`` over ``[t[i-1], t[i]]`` (``[0, t[i]]`` when the
    chain crosses into the next segment).  Returns ``(g_run, g_cs, g_lo, g_hi)`` (G,): one
    interval per (run, curve segment), in stroke order, and per run ``(run_chain, taper_start,
    taper_end)`` (R,): the run starts/ends at its chain's zero-set end (not at a visibility cut
    or the surface boundary)."""
    idx, r, first, last = _runs(vis, chain)
    e_ok = idx != first[r] if idx.size else np.zeros(0, dtype=bool)
    e = idx[e_ok]
    er = r[e_ok]
    if e.size == 0:
        z = np.zeros(0, dtype=np.intp)
        return z, z, np.zeros(0), np.zeros(0), z, np.zeros(0, bool), np.zeros(0, bool)
    ecs = cs[e]
    lo = np.where(cs[e - 1] == ecs, t[e - 1], 0.0)
    new = np.ones(e.size, dtype=bool)
    new[1:] = (er[1:] != er[:-1]) | (ecs[1:] != ecs[:-1])
    gs = np.flatnonzero(new)
    ge = np.append(gs[1:], e.size) - 1
    g_run, g_cs, g_lo, g_hi = er[gs], ecs[gs], lo[gs], t[e[ge]]
    ok = g_hi - g_lo > 1e-12
    g_run, g_cs, g_lo, g_hi = g_run[ok], g_cs[ok], g_lo[ok], g_hi[ok]
    used, g_run = np.unique(g_run, return_inverse=True)
    f, l = first[used], last[used]
    run_chain = chain[f]
    taper_start = chain_first[f] & zs_start[run_chain]
    taper_end = chain_last[l] & zs_end[run_chain]
    return g_run.astype(np.intp), g_cs, g_lo, g_hi, run_chain, taper_start, taper_end


def _poly_len(c):
    """Arc length estimate of cubics ``(K, 4, 2)``: mean of chord and control polygon."""
    chord = vnorm(c[:, 3] - c[:, 0], axis=1)
    poly = vnorm(np.diff(c, axis=1), axis=2).sum(axis=1)
    return 0.5 * (chord + poly)


def _run_cumlen(seg_len, run_of_seg, n_runs):
    """Per element: arc length from its run's start to its start; and run lengths ``(R,)``."""
    cum = np.cumsum(seg_len) - seg_len
    first = np.flatnonzero(np.concatenate([[True], run_of_seg[1:] != run_of_seg[:-1]]))
    s = cum - np.repeat(cum[first], np.diff(np.append(first, run_of_seg.size)))   # exact 0 at starts
    last = np.append(first[1:], run_of_seg.size) - 1
    tot = np.zeros(n_runs)
    tot[run_of_seg[last]] = s[last] + seg_len[last]
    return s, tot


def _taper_factor(s, L, ts, te, taper):
    """Width factor at arc length ``s`` of a stroke of length ``L``: a linear ramp from 0 at a
    tapered end to 1 at ``taper`` mm from it (both ends tapered and ``L < 2 taper``: the ramps
    meet in the middle)."""
    f = np.ones_like(s)
    if taper > 0:
        f = np.where(ts, np.minimum(f, s / taper), f)
        f = np.where(te, np.minimum(f, (L - s) / taper), f)
    return np.clip(f, 0.0, 1.0)


def _emit_runs(cov, M, g_run, g_cs, g_lo, g_hi, ts, te, tol, *, cubic=False, taper=0.0,
               width_step=0.8, width_fn=None, curve_noise=None, line_width=0.25):
    """Drawn geometry of the visible runs, fitted to the exact iso-curves.

    Every interval ``(g_cs, [g_lo, g_hi])`` is the exact homogeneous Bézier segment
    ``bezier.segment(cs_cp, lo, hi)``; :func:`compose.cubic_approximation` fits Hermite cubics to
    it in page space with a guaranteed error bound.  ``cubic``: the cubics are the output (bound
    ``≤ tol``); else each cubic (fitted within ``tol/2``) is cut into ``n = ceil(sqrt(1.5
    max‖Δ²P‖ / tol))`` equal parameter steps (chord error ``≤ tol/2``): polyline bound ``≤ tol``.
    Widths (``width_fn(X, N, si)`` at the exact surface point of every vertex / cubic node, or
    ``line_width``) get the taper ramp of :func:`_taper_factor` at runs with ``ts``/``te``;
    vertices/nodes are at most ``width_step`` apart in width mode.  Splitting a cubic (exact de
    Casteljau) or adding a vertex on a chord does not change the drawn path, so the bound holds.

    Stages: :func:`_fit_runs` (cubics), :func:`_subdivide` (vertices / nodes per cubic),
    :func:`_node_geometry` (nodes, arc lengths), :func:`_node_widths`, :func:`_taper_vertices`
    (polyline ramp ends), :func:`_stroke_points` (with their exact 3D points) and
    :func:`_stroke_widths`.

    Returns ``(points (N, 2), counts (R,), widths, run_cs (R,), bound, points3d (N, 3))`` or
    None; ``widths`` is None, a flat per-vertex array or a per-stroke list (None = constant
    ``line_width``); ``points3d``: the exact surface point of every vertex / cubic node (cubic
    inner control points: the 3D Hermite cubic's at the same parameters)."""
    f = _fit_runs(cov, M, g_run, g_cs, g_lo, g_hi, ts, te, tol if cubic else 0.5 * tol)
    if f is None:
        return None
    f.cubic, f.taper, f.tol = cubic, taper, tol
    _subdivide(f, width_step if width_fn is not None else None)
    _node_geometry(f)
    base = _node_widths(f, cov, width_fn, curve_noise)
    base = _taper_vertices(f, base)
    pts, p3 = _stroke_points(f, cov)
    widths = _stroke_widths(f, base, line_width)
    fcub = np.flatnonzero(np.concatenate([[True], f.crun[1:] != f.crun[:-1]]))
    run_cs = f.g_cs[f.pi[fcub]]
    return pts, f.counts, widths, run_cs, f.bound, p3


def _fit_runs(cov, M, g_run, g_cs, g_lo, g_hi, ts, te, tol):
    """Hermite cubics ``cub (K, 4, 2)`` fitted within ``tol`` to the visible intervals, point-like
    runs (poles) dropped.  Returns a namespace: ``cub``, ``pi`` (interval of each cubic),
    ``sr (K, 2)`` (its share of the interval), ``eb (K,)`` error bounds, ``crun (K,)`` run,
    ``len_c (K,)`` lengths, ``ts, te (R,)`` taper flags and the intervals; or None."""
    H = bz.segment(cov.cs_cp[g_cs], g_lo, g_hi)                     # (G, r+1, 4) exact
    fit = cubic_approximation(H, tol, projection=M)
    cub, pi, sr = fit.cubics, fit.piece_index, fit.s_range
    eb = fit.error_bound
    crun = g_run[pi]
    R = ts.size
    len_c = _poly_len(cub)
    Lr = np.bincount(crun, weights=len_c, minlength=R)
    keep_run = Lr > 1e-9                                             # drop point-like runs (poles)
    if not keep_run.all():
        k = keep_run[crun]
        cub, pi, sr, eb, crun, len_c = cub[k], pi[k], sr[k], eb[k], crun[k], len_c[k]
        newid = np.cumsum(keep_run) - 1
        crun = newid[crun]
        ts, te = ts[keep_run], te[keep_run]
        R = ts.size
    if cub.shape[0] == 0:
        return None
    return SimpleNamespace(cub=cub, pi=pi, sr=sr, eb=eb, crun=crun, len_c=len_c, ts=ts, te=te,
                           R=R, g_cs=g_cs, g_lo=g_lo, g_hi=g_hi)


def _subdivide(f, width_step):
    """Sub-pieces of the cubics: ``f.cid`` (cubic of each) and ``f.u0`` (its start parameter),
    and the guaranteed ``f.bound``.  Polylines: ``ceil(sqrt(1.5 max‖Δ²P‖ / tol))`` equal steps
    (at most ``width_step`` mm apart in width mode); cubics stay whole, plus nodes every taper/4
    of arc in the taper ramps (splitting a cubic is exact)."""
    cub, eb, K = f.cub, f.eb, f.cub.shape[0]
    if f.cubic:
        m = np.ones(K, dtype=np.intp)
        f.bound = float(eb.max())
    else:
        d2 = vnorm(np.diff(cub, 2, axis=1), axis=2).max(axis=1)
        m = np.maximum(1, np.ceil(np.sqrt(1.5 * d2 / f.tol))).astype(np.intp)
        f.bound = float((eb + 0.75 * d2 / m ** 2).max())
    if width_step is not None:
        m = np.maximum(m, np.ceil(f.len_c / width_step).astype(np.intp))
    f.tapered = f.taper > 0 and bool(f.ts.any() or f.te.any())
    m = np.minimum(m, 10000)
    cid = np.repeat(np.arange(K), m)
    first = np.cumsum(m) - m
    step = np.arange(cid.size) - first[cid]
    u0 = step / m[cid]
    f.m, f.step = m, step                        # equal steps: node j of cubic c at j / m[c]
    if f.cubic and f.tapered:
        cid, u0 = _ramp_nodes(f, cid, u0)
        f.step = None
    f.cid, f.u0 = cid, u0


def _ramp_nodes(f, cid, u0):
    """Extra cubic nodes in the taper ramps (every taper/4 of arc, the last where the ramp
    ends; arc fraction ~ parameter in a cubic): ``(cid, u0)`` with them, sorted, no duplicates."""
    taper, ts, te, crun, len_c = f.taper, f.ts, f.te, f.crun, f.len_c
    c_s, L = _run_cumlen(len_c, crun, f.R)
    Lc = L[crun]
    ramp = np.minimum(taper, np.where(ts & te, 0.5 * L, L))[crun]
    ec, eu = [], []
    for k in (1, 2, 3, 4):
        for on, arc in ((ts[crun], 0.25 * k * ramp - c_s), (te[crun], Lc - 0.25 * k * ramp - c_s)):
            sel = on & (arc > 1e-9) & (arc < len_c - 1e-9)
            ec.append(np.flatnonzero(sel))
            eu.append(arc[sel] / len_c[sel])
    bc = np.concatenate([cid] + ec)
    bu = np.concatenate([u0] + eu)
    o_ = np.lexsort((bu, bc))
    bc, bu = bc[o_], bu[o_]
    dup = np.zeros(bc.size, dtype=bool)
    dup[1:] = (bc[1:] == bc[:-1]) & (bu[1:] - bu[:-1] < 1e-9)
    return bc[~dup], bu[~dup]


def _node_geometry(f):
    """Nodes (``f.nodes (V, 2)`` page points, ``f.node_c`` cubic, ``f.node_u`` its parameter,
    ``f.node_run``, ``f.node_s`` arc length along the run), sub-pieces (``f.sub`` cubics, cubic
    output), ``f.L (R,)`` run lengths, ``f.nsub (R,)`` and ``f.counts (R,)`` points per stroke."""
    cid, u0, cub, crun, R = f.cid, f.u0, f.cub, f.crun, f.R
    nxt_same = np.zeros(cid.size, dtype=bool)
    nxt_same[:-1] = cid[1:] == cid[:-1]
    u1 = np.where(nxt_same, np.roll(u0, -1), 1.0)
    sub_run = crun[cid]
    lastsub = np.ones(cid.size, dtype=bool)
    lastsub[:-1] = sub_run[1:] != sub_run[:-1]
    pos_end = np.flatnonzero(lastsub) + 1
    f.node_c = np.insert(cid, pos_end, cid[lastsub])
    f.node_u = np.insert(u0, pos_end, 1.0)
    f.u1 = u1
    f.node_run = np.insert(sub_run, pos_end, sub_run[lastsub])
    if f.step is not None:                      # equal steps: one product per step count
        table, row0, stride = _uniform_table(cub, f.m)
        node_step = np.insert(f.step, pos_end, f.m[cid[lastsub]])
        f.nodes = table.take(row0.take(f.node_c) + node_step * stride.take(f.node_c), axis=0)
    else:
        f.nodes = bz.de_casteljau(cub[f.node_c], f.node_u)             # (V, 2)
    f.nsub = np.bincount(sub_run, minlength=R)
    f.sub_run = sub_run
    if f.cubic:
        f.sub = bz.segment(cub[cid], u0, u1) if cid.size != cub.shape[0] else cub
        seg_len = _poly_len(f.sub)
    else:
        nxt = np.arange(cid.size) + np.repeat(np.arange(R), f.nsub) + 1   # node after each sub
        seg_len = _chord_lengths(f.nodes, nxt)
    s_start, f.L = _run_cumlen(seg_len, sub_run, R)
    f.node_s = np.insert(s_start, pos_end, f.L[sub_run[lastsub]])
    f.counts = f.nsub * (3 if f.cubic else 1) + 1
    f.node_cs, f.node_t = _curve_param(f, f.node_c, f.node_u)     # exact curve parameters


def _node_widths(f, cov, width_fn, curve_noise):
    """Width-mode base widths ``(V,)`` at the exact surface points of the nodes, or None."""
    if width_fn is None:
        return None
    X, N = cov.points_normals(f.node_cs, f.node_t)
    curve = cov.cs_curve[f.node_cs]
    return width_fn(X, N, cov.curve_surf[curve]) * curve_noise[curve]


def _taper_vertices(f, base):
    """Polylines with tapers: a vertex where each ramp ends (on the chord: the polyline is
    unchanged; its curve parameter interpolated between the chord's).  Updates the node arrays
    and counts; returns ``base`` with the new vertices' widths interpolated."""
    if f.cubic or not f.tapered:
        return base
    ts, te, L, taper, R = f.ts, f.te, f.L, f.taper, f.R
    half = np.where(ts & te, 0.5 * L, L)
    ramp = np.minimum(taper, half)
    tg_run = np.concatenate([np.flatnonzero(ts), np.flatnonzero(te & ~(ts & (2 * taper >= L)))])
    tg_s = np.concatenate([ramp[ts], (L - ramp)[te & ~(ts & (2 * taper >= L))]])
    ok = (tg_s > 1e-9) & (tg_s < L[tg_run] - 1e-9)
    tg_run, tg_s = tg_run[ok], tg_s[ok]
    off = np.concatenate([[0.0], np.cumsum(L + 1.0)[:-1]])
    Sg = f.node_s + off[f.node_run]
    tg = tg_s + off[tg_run]
    o_ = np.argsort(tg, kind="stable")
    tg, tg_run, tg_s = tg[o_], tg_run[o_], tg_s[o_]
    jj = np.searchsorted(Sg, tg, side="left")
    ok = np.abs(Sg[jj] - tg) > 1e-9
    jj, tg, tg_run, tg_s = jj[ok], tg[ok], tg_run[ok], tg_s[ok]
    if jj.size:
        fr = ((tg - Sg[jj - 1]) / (Sg[jj] - Sg[jj - 1]))[:, None]
        nodes = f.nodes
        f.nodes = np.insert(nodes, jj, nodes[jj - 1] + fr * (nodes[jj] - nodes[jj - 1]), axis=0)
        if base is not None:
            base = np.insert(base, jj, base[jj - 1] + fr[:, 0] * (base[jj] - base[jj - 1]))
        # the chord's two ends lie on one run, so on one curve: interpolate within a segment
        # when both ends are on the same one, else take the nearer end's segment
        cs0, cs1 = f.node_cs[jj - 1], f.node_cs[jj]
        t0, t1 = f.node_t[jj - 1], f.node_t[jj]
        same = cs0 == cs1
        t_new = np.where(same, t0 + fr[:, 0] * (t1 - t0),
                         np.where(fr[:, 0] < 0.5, t0, t1))
        cs_new = np.where(same | (fr[:, 0] < 0.5), cs0, cs1)
        f.node_t = np.insert(f.node_t, jj, t_new)
        f.node_cs = np.insert(f.node_cs, jj, cs_new)
        f.node_s = np.insert(f.node_s, jj, tg_s)
        f.node_run = np.insert(f.node_run, jj, tg_run)
        f.counts = f.counts + np.bincount(tg_run, minlength=R)
    return base


def _stroke_points(f, cov):
    """Stroke points ``(N, 2)`` (polyline vertices, or cubic chains ``3k+1`` per stroke) and
    their 3D points ``(N, 3)``: the exact surface point at every vertex / node; a cubic's inner
    control points are those of the 3D Hermite cubic over the same parameter span."""
    if not f.cubic:
        return f.nodes, _dehomogenise(cov.eval_cs(f.node_cs, f.node_t), (0, 1, 2), 3)
    sub, sub_run = f.sub, f.sub_run
    flat = sub[:, 1:].reshape(-1, 2)
    fsub = np.flatnonzero(np.concatenate([[True], sub_run[1:] != sub_run[:-1]]))
    pts = np.insert(flat, 3 * fsub, sub[fsub, 0], axis=0)
    cs, ta = _curve_param(f, f.cid, f.u0)
    _, tb = _curve_param(f, f.cid, f.u1)
    Xa, Ta = _world_tangent(cov, cs, ta)
    Xb, Tb = _world_tangent(cov, cs, tb)
    h = ((tb - ta) / 3.0)[:, None]
    inner = np.stack([Xa + Ta * h, Xb - Tb * h, Xb], axis=1).reshape(-1, 3)
    p3 = np.insert(inner, 3 * fsub, Xa[fsub], axis=0)
    return pts, p3


def _curve_param(f, c, u):
    """Segment ``cs`` and its parameter ``t`` of the exact curve at parameter ``u`` of cubic ``c``."""
    p = f.pi[c]
    sp = f.sr[c, 0] + (f.sr[c, 1] - f.sr[c, 0]) * u
    return f.g_cs[p], f.g_lo[p] + (f.g_hi[p] - f.g_lo[p]) * sp


def _world_tangent(cov, cs, t):
    """World points ``(K, 3)`` and derivatives ``dX/dt (K, 3)`` of curve segments at ``t``."""
    H = cov.eval_cs(cs, t)
    dH = cov.eval_cs_deriv(cs, t)
    X = H[:, :3] / H[:, 3:4]
    return X, (dH[:, :3] - X * dH[:, 3:4]) / H[:, 3:4]


def _stroke_widths(f, base, line_width):
    """Per-vertex widths with the taper ramps: None (constant ``line_width``), a flat array
    (polyline width mode) or a per-stroke list (cubic nodes; tapered strokes only)."""
    R, cubic = f.R, f.cubic
    nstart = np.concatenate([[0], np.cumsum(f.nsub + 1 if cubic else f.counts)])
    if f.tapered:
        fac = _taper_factor(f.node_s, f.L[f.node_run], f.ts[f.node_run], f.te[f.node_run], f.taper)
    if base is not None:
        w = base * fac if f.tapered else base
        return w if not cubic else np.split(w, nstart[1:-1])
    if f.tapered:
        w = line_width * fac
        tap = f.ts | f.te
        return [w[nstart[i]:nstart[i + 1]] if tap[i] else None for i in range(R)]
    return None


# ----------------------------------------------------------------------------- entry point
def render_hatch(scene, *, depth_map=None, progress=None, **options):
    """Keyword form of :func:`hatch_style` (``options``: fields of :class:`HatchOptions`, e.g.
    ``density=0.004, direction='uv'``) -> ``(Drawing, stats)``."""
    return hatch_style(scene, HatchOptions.from_kwargs(**options), depth_map=depth_map,
                       progress=progress)


def hatch_style(scene, options: HatchOptions, *, depth_map=None, progress=None) -> StyleResult:
    """Hatch ``scene`` (paper 001) -> StyleResult; ``options``: :class:`HatchOptions`.

    stats: ``strokes``, ``curves`` (distinct isocurves of the coverage, hidden ones too),
    ``drawn_curves`` (distinct isocurves with at least one visible stroke), ``pieces`` (partial-curve pieces
    before visibility), ``levels``, ``pairs``, ``seconds`` per stage."""
    if any(getattr(s, "kind", "nurbs") == "mesh" for s in scene.surfaces):
        from .mesh_hatch import render_mesh_hatch, hatch_mixed   # UV islands of triangle meshes
        if not all(getattr(s, "kind", "nurbs") == "mesh" for s in scene.surfaces):
            return hatch_mixed(scene, options, hatch_style, depth_map=depth_map, progress=progress)
        return render_mesh_hatch(scene, options, depth_map=depth_map, progress=progress)
    t_all = time.perf_counter()
    sec = {}
    t0 = time.perf_counter()
    o = options
    covs, info = hatch_coverage(scene, o, progress=progress)
    sec["coverage"] = time.perf_counter() - t0
    rng = np.random.default_rng([int(o.seed), 7])
    cam = scene.camera
    M = cam.page_matrix
    xi, Lp = info.xi, info.L
    tol = float(o.tolerance)
    if progress is not None:
        progress(0.6, "depth map")
    vis_on = bool(o["visibility"])
    if vis_on and depth_map is None:
        t0 = time.perf_counter()
        from ...scene.visibility import zbuffer
        depth_map = zbuffer(scene.surfaces, cam, resolution=int(o["zbuffer_resolution"]))
        sec["zbuffer"] = time.perf_counter() - t0
    drawing = Drawing(page_size=cam.page_size)
    width_mode = o["mode"] == "width"
    max_w = float(o["max_width"]) if o["max_width"] is not None else 1.1 * xi * Lp * 0.5
    n_strokes = 0
    n_curves = 0
    n_drawn = 0
    n_pieces = 0
    levels = 0
    pairs = 0
    tsamp = tvis = tout = 0.0
    bound_max = 0.0
    n_tapered = 0
    ncov = max(len(covs), 1)
    for kc, cov in enumerate(covs):
        n_curves += cov.n_curves
        n_pieces += int(cov.piece_cs.size)
        levels = max(levels, cov.stats["levels"])
        pairs += cov.stats["items"]
        if progress is not None:
            progress(0.7 + 0.3 * kc / ncov, "sampling")
        t0 = time.perf_counter()
        smp = _sample_pieces(cov, M, tol, float(o["vis_step"]))
        tsamp += time.perf_counter() - t0
        if progress is not None:
            progress(0.7 + 0.3 * (kc + 0.3) / ncov, "visibility")
        if smp is None:
            continue
        t0 = time.perf_counter()
        g_run, g_cs, g_lo, g_hi, run_chain, ts, te = _visible_runs(
            cov, M, smp, depth_map if vis_on else None, o)
        tvis += time.perf_counter() - t0
        if progress is not None:
            progress(0.7 + 0.3 * (kc + 0.6) / ncov, "output curves")
        t0 = time.perf_counter()
        if g_run.size == 0:
            tout += time.perf_counter() - t0
            continue
        curve_noise = None
        if width_mode:
            curve_noise = 1.0 + float(o["width_noise"]) * rng.uniform(-1, 1, cov.curve_u.size)
        out = _emit_runs(cov, M, g_run, g_cs, g_lo, g_hi, ts, te, tol, cubic=o["output"] == "cubic",
                         taper=float(o["taper_mm"]), width_step=float(o["vis_step"]),
                         width_fn=(lambda X, N, si: max_w * np.clip(info.tone_fn(X, N, si), 0, 1))
                         if width_mode else None, curve_noise=curve_noise,
                         line_width=float(o["line_width"]))
        if out is None:
            tout += time.perf_counter() - t0
            continue
        pts, counts, widths, run_cs, bound, p3 = out
        bound_max = max(bound_max, bound)
        if o["wobble"] > 0:
            starts = np.concatenate([[0], np.cumsum(counts)])
            pts = pts.copy()
            for i in range(counts.size):
                sl = slice(starts[i], starts[i + 1])
                pts[sl] = _wobble(pts[sl], float(o["wobble"]), float(o["wobble_length"]), rng)
        names = scene.names
        surf_idx = [cov.surfaces[k].index for k in cov.curve_surf[cov.cs_curve[run_cs]]]
        drawing.add_many(pts, counts, kind=o["output"], width=float(o["line_width"]),
                         widths=widths, color=o.line_color, layer=o.layer,
                         source=[names[i] for i in surf_idx], style="hatch", points3d=p3)
        n_strokes += int(counts.size)
        n_drawn += int(np.unique(cov.cs_curve[run_cs]).size)
        n_tapered += int(ts.sum() + te.sum()) if float(o["taper_mm"]) > 0 else 0
        tout += time.perf_counter() - t0
    sec["sampling"] = tsamp
    sec["visibility"] = tvis
    sec["output"] = tout
    sec["total"] = time.perf_counter() - t_all
    if progress is not None:
        progress(1.0, "done")
    stats = {"strokes": n_strokes, "curves": n_curves, "drawn_curves": n_drawn, "pieces": n_pieces, "levels": levels,
             "pairs": pairs, "density": xi, "error_bound": bound_max, "tapered_ends": n_tapered,
             "seconds": sec}
    drawing.meta["hatch"] = stats
    return StyleResult(drawing, stats)
