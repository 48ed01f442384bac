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

Options (keyword arguments of :func:`render_hatch`; CLI names in :data:`CLI_OPTIONS`):

direction     'u' | 'v' | 'uv' (cross-hatching, Fig. 12); default 'u'
reverse       names (fnmatch patterns) or indices of surfaces whose direction is swapped (Fig. 11)
object_density {pattern: factor} multiplying ξ per object (Fig. 11: the table sparser)
constant      True: δ ≡ 1 (Definition 1 / Fig. 1, a plain tolerance coverage)
tone_map      'inverse' | 'linear';  floor (default 0.12)
noise         white-noise amplitude on δ̂'s coefficients (Fig. 6); default 0.3, 0 gives Fig. 5
min_level     forced subdivision levels (default 1); max_level (18); max_gap (fraction of the
              larger page side; default max(0.1, ξ/floor)): pairs farther apart are always split
mode          'density' (default) or 'width' (Fig. 14: uniform spacing, per-vertex width ∝ tone)
line_width    mm (density mode; default 0.25); max_width mm (width mode; default 2.2·ξ·L·0.5)
width_noise   relative noise on the widths (width mode, default 0.25)
wobble        hand-drawn perturbation amplitude in mm (Section V; default 0)
output        'polyline' | 'cubic';  tolerance (page mm, default 0.05)
visibility    True/False; zbuffer_resolution (default 1200)
grazing_bias  slope-scaled depth bias (pixels × tan θ, from the exact normal at each sample) that
              closes hidden gaps of a curve between visible samples, seen at grazing angles near
              silhouettes (default 0.5; 0 = the plain depth test); grazing_max_tan (default 20)
grazing_cos   visible stretches whose samples all see background and have |n·v| below this are
              dropped (back curves popping out behind a silhouette; default 0.1; 0 = keep)
shininess, specular, diffuse, ambient, gamma, bias: shader coefficients (ShadingParams)
field         callable(points (N,3)) -> intensity (N,): a trivariate shader δ(x, y, z)
point_light   (x, y, z) world position of an extra point light ('point' shader, Fig. 13:
              intensity (d_ref / d)^point_gamma, point_gamma = 4)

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

import numpy as np

from . import shading
from .coverage import (Coverage, bern_restrict, bernstein, bernstein_deriv, cover,
                       orient_surface, patch_points_normals)
from .drawing import Drawing
from .errors import InputError, RenderError

__all__ = ["render_hatch", "hatch_coverage", "delta_function", "CLI_OPTIONS", "add_cli_arguments",
           "options_from_args"]

_DEFAULTS = dict(direction="u", reverse=(), object_density=None, constant=False,
                 tone_map="inverse", floor=0.12, noise=0.3, min_level=1, max_level=18,
                 max_gap=None, mode="density", line_width=0.25, max_width=None, width_noise=0.25,
                 wobble=0.0, wobble_length=6.0, output="polyline", tolerance=0.05,
                 visibility=True, zbuffer_resolution=1200, seg_len=0.1, vis_step=0.8,
                 field=None, color=(0.0, 0.0, 0.0), layer="hatch", point_gamma=4.0,
                 point_light=None, grazing_bias=0.5, grazing_max_tan=20.0,
                 grazing_cos=0.1)
_SHADING_KEYS = ("ambient", "diffuse", "specular", "shininess", "bias", "gamma", "distance_ref")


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
def delta_function(scene, shader="cosine", negative=False, opts=None):
    """``fn(points (K,3), normals (K,3), surface_index (K,)) -> δ (K,)`` for :func:`cover`, and
    ``tone_fn`` with the same signature giving the ink tone in [0, 1]."""
    o = dict(_DEFAULTS)
    o.update(opts or {})
    cam = scene.camera
    lights = list(scene.lights)
    if o.get("point_light") is not None:
        from .scene import Light
        lights.append(Light.point(o["point_light"]))
    pkw = {k: o[k] for k in _SHADING_KEYS if k in o and o[k] is not None}
    if shader == "silhouette" and "gamma" not in pkw and "shininess" in o and "c" in o:
        pkw["gamma"] = o["c"]
    params = shading.ShadingParams(**pkw)
    if scene.ambient_total:
        params = params.with_(ambient=params.ambient + scene.ambient_total)
    real_lights = [l for l in lights if getattr(l, "kind", "directional") != "ambient"]
    field = o.get("field")
    if shader == "point" or (shader == "distance" and params.distance_ref is None):
        pts = [l for l in real_lights if l.kind == "point"]
        if not pts and field is None:
            raise RenderError(f"the {shader} shader needs a point light in the scene.")
        if pts:
            # a fixed reference distance for every batch: the nearest scene sample
            from .camera import sample_surfaces
            P = sample_surfaces(scene.surfaces, 16)
            dref = float(np.linalg.norm(P - np.asarray(pts[0].position)[None], axis=1).min())
            params = params.with_(distance_ref=max(dref, 1e-12))
    if shader == "point" and field is None:
        pos = np.asarray([l for l in real_lights if l.kind == "point"][0].position, dtype=float)
        dref, g = params.distance_ref, float(o["point_gamma"])

        def field(P):
            d = np.linalg.norm(P - pos[None], axis=1)
            return (dref / np.maximum(d, 1e-300)) ** g
    floor = float(o["floor"])
    if not (0.0 < floor <= 1.0):
        raise InputError(f"floor must be in (0, 1], got {floor}.")
    tone_map = o["tone_map"]
    if tone_map not in ("inverse", "linear"):
        raise InputError(f"tone_map must be 'inverse' or 'linear', got {tone_map!r}.")
    if not (callable(shader) or shader in shading.SHADERS or shader == "point"):
        raise InputError(f"unknown shader {shader!r}; choose one of "
                         f"{', '.join(shading.SHADERS + ('point',))} or pass a callable.")
    constant = bool(o["constant"])

    def tone_fn(X, N, si):
        if field is not None:                      # trivariate δ(x, y, z)
            s = np.clip(np.asarray(field(X), dtype=float).reshape(-1), 0.0, 1.0)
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
def hatch_coverage(scene, density=0.004, shader="cosine", negative=False, seed=0, progress=None,
                   **options):
    """Algorithm 1 over every surface of ``scene`` -> ``(list[Coverage], info)``.

    One :class:`Coverage` per group of (oriented) surfaces with equal degrees."""
    o = dict(_DEFAULTS)
    unknown = set(options) - set(_DEFAULTS) - set(_SHADING_KEYS) - {"c"}
    if unknown:
        raise InputError(f"unknown hatching option(s): {', '.join(sorted(unknown))}.")
    o.update(options)
    xi = float(density)
    if not (np.isfinite(xi) and 0 < xi < 1):
        raise InputError(f"density ξ must be in (0, 1) (a fraction of the picture), got {density}.")
    cam = scene.camera
    Lpage = float(max(cam.page_size))
    direction = o["direction"]
    if direction not in ("u", "v", "uv"):
        raise InputError(f"hatching direction must be 'u', 'v' or 'uv', got {direction!r}.")
    if o["mode"] not in ("density", "width"):
        raise InputError(f"hatching mode must be 'density' or 'width', got {o['mode']!r}.")
    if o["mode"] == "width":
        o["constant"] = True
    delta_fn, tone_fn = delta_function(scene, shader, negative, o)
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
    groups = {}
    for OS in oriented:
        groups.setdefault(OS.degrees, []).append(OS)
    rng = np.random.default_rng(seed)
    max_gap = o["max_gap"]
    if max_gap is None:         # "σ too large": beyond what δ̂ sampled on two curves can vouch for
        max_gap = max(0.1, xi / float(o["floor"]))
    max_gap_mm = float(max_gap) * Lpage
    covs = []
    for key in sorted(groups):
        def prog(level, n, _k=key):
            if progress is not None:
                progress(min(0.9, 0.05 + 0.05 * level), f"hatching level {level}: {n} pairs")
        covs.append(cover(groups[key], cam.page_matrix, delta_fn, 2.0 * xi * Lpage,
                          min_level=int(o["min_level"]), max_level=int(o["max_level"]),
                          max_gap=max_gap_mm, noise=float(o["noise"]), rng=rng, progress=prog))
    return covs, {"delta_fn": delta_fn, "tone_fn": tone_fn, "options": o, "xi": xi, "L": Lpage,
                  "rng": rng}


# ----------------------------------------------------------------------------- sampling
def _sample_pieces(cov, M, tol, vis_step):
    """Samples of every drawn piece, chained: returns dict of flat arrays.

    chain (P,), cs (P,), t (P,), t_prev (P,), page (P,2), world (P,3)."""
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
    # restricted projected control polygons -> sample counts
    C = bern_restrict(cov.cs_cp[cs], a, b) @ M.T                  # (K, r+1, 3)
    xy = C[..., :2] / C[..., 2:3]
    d = xy.shape[1] - 1
    length = np.linalg.norm(np.diff(xy, axis=1), axis=2).sum(axis=1)
    if d >= 2:
        m2 = np.linalg.norm(xy[:, 2:] - 2 * xy[:, 1:-1] + xy[:, :-2], axis=2).max(axis=1)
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
    local = np.arange(tot) - start[pidx] + cont[pidx]              # 0..n within the piece
    frac = local / n[pidx]
    t = a[pidx] + (b[pidx] - a[pidx]) * frac
    fprev = np.maximum(local - 1, 0) / n[pidx]
    t_prev = a[pidx] + (b[pidx] - a[pidx]) * fprev
    H = cov.eval_cs(cs[pidx], t)
    page_h = H @ M.T
    return {"chain": chain[pidx], "cs": cs[pidx], "t": t, "t_prev": t_prev,
            "page": page_h[:, :2] / page_h[:, 2:3], "world": H[:, :3] / H[:, 3:4],
            "n_chains": int(chain[-1]) + 1, "curve": curve[order][0:0]}


def _runs(flag, ch):
    """Maximal runs of ``flag`` within chains: ``(idx, rid, first, last)`` (sample indices, their
    run ids, first/last sample of each run)."""
    P = flag.size
    brk = np.ones(P, dtype=bool)
    brk[1:] = (ch[1:] != ch[:-1]) | ~flag[:-1]
    rid = np.cumsum(flag & brk) - 1
    idx = np.nonzero(flag)[0]
    r = rid[idx]
    nr = int(r.max()) + 1 if r.size else 0
    first = np.full(nr, P, dtype=np.intp)
    last = np.full(nr, -1, dtype=np.intp)
    np.minimum.at(first, r, idx)
    np.maximum.at(last, r, idx)
    return idx, r, first, last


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
    vis = depth_map.visible(W)
    if (normal_bias <= 0 and grazing_cos <= 0) or not vis.any():
        return vis, vis
    ch = smp["chain"]
    P = vis.size
    cam = depth_map.camera

    def normals(sel):                     # exact unit normals at the samples ``sel``
        return cov.points_normals(smp["cs"][sel], smp["t"][sel])[1]
    if grazing_cos > 0:
        vd = cam.view_dirs(W)
        z = depth_map.lookup(cam.project(W + (depth_map.offset * depth_map.scale) * vd))
        idx, r, first, last = _runs(vis, ch)
        all_bg = np.ones(first.size, dtype=bool)
        np.logical_and.at(all_bg, r, np.isinf(z[idx]))
        cand = idx[all_bg[r]]
        if cand.size:
            cosv = np.abs(np.sum(normals(cand) * vd[cand], axis=1))
            lone = np.ones(P, dtype=bool)
            lone[cand] = cosv < grazing_cos
            all_lone = all_bg.copy()
            np.logical_and.at(all_lone, r, lone[idx])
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
                                 max_tan=max_tan)
    all_b = gap.copy()
    np.logical_and.at(all_b, r, vb[idx])
    out = vis.copy()
    out[idx[all_b[r]]] = True
    return out, vb


def _refine_transitions(cov, M, smp, vis, depth_map, iters=7):
    """Bisection between consecutive samples of a chain whose visibility differs.

    Returns (insert_after (T,), page (T,2), world (T,3)) of the boundary points (visible side)."""
    ch = smp["chain"]
    diff = (vis[1:] != vis[:-1]) & (ch[1:] == ch[:-1])
    k = np.nonzero(diff)[0]
    if k.size == 0:
        return k, np.zeros((0, 2)), np.zeros((0, 3))
    cs = smp["cs"][k + 1]
    lo = smp["t_prev"][k + 1].copy()        # parameter of sample k on the segment of sample k+1
    hi = smp["t"][k + 1].copy()
    vis_lo = vis[k].copy()                  # visibility at lo
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        H = cov.eval_cs(cs, mid)
        vm = depth_map.visible(H[:, :3] / H[:, 3:4])
        same = vm == vis_lo
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    tb = np.where(vis_lo, lo, hi)           # the visible side of the transition
    H = cov.eval_cs(cs, tb)
    ph = H @ M.T
    return k, ph[:, :2] / ph[:, 2:3], H[:, :3] / H[:, 3:4]


def _wobble(pts, amp, length, rng):
    """Low-amplitude smooth displacement normal to the polyline (hand-drawn look)."""
    if len(pts) < 2 or amp <= 0:
        return pts
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    tan = np.gradient(pts, axis=0)
    tn = np.linalg.norm(tan, axis=1, keepdims=True)
    tan = tan / np.where(tn > 0, tn, 1.0)
    nrm = np.stack([-tan[:, 1], tan[:, 0]], axis=1)
    ph = rng.uniform(0, 2 * np.pi, 3)
    lam = length * np.array([1.0, 0.43, 0.19])
    w = np.array([1.0, 0.4, 0.15])
    off = amp * (w[None] * np.sin(2 * np.pi * s[:, None] / lam[None] + ph[None])).sum(axis=1) / w.sum()
    return pts + off[:, None] * nrm


def _catmull_rom(P):
    """Cubic Bézier chain ``(3(n-1)+1, 2)`` interpolating the polyline vertices ``P (n, 2)``."""
    n = len(P)
    if n < 2:
        return P
    T = np.empty_like(P)
    T[1:-1] = (P[2:] - P[:-2]) / 2.0
    T[0] = P[1] - P[0]
    T[-1] = P[-1] - P[-2]
    out = np.empty((3 * (n - 1) + 1, 2))
    out[0::3] = P
    out[1::3] = P[:-1] + T[:-1] / 3.0
    out[2::3] = P[1:] - T[1:] / 3.0
    return out


# ----------------------------------------------------------------------------- entry point
def render_hatch(scene, *, density=0.004, shader="cosine", negative=False, seed=0, depth_map=None,
                 progress=None, **options):
    """Hatch ``scene`` (paper 001) -> ``(Drawing, stats)``; options: see the module docstring.

    stats: ``strokes``, ``curves`` (distinct drawn isocurves), ``pieces`` (partial-curve pieces
    before visibility), ``levels``, ``pairs``, ``seconds`` per stage."""
    t_all = time.perf_counter()
    sec = {}
    t0 = time.perf_counter()
    covs, info = hatch_coverage(scene, density=density, shader=shader, negative=negative,
                                seed=seed, progress=progress, **options)
    sec["coverage"] = time.perf_counter() - t0
    o = info["options"]
    rng = np.random.default_rng([int(seed), 7])
    cam = scene.camera
    M = cam.page_matrix
    xi, Lp = info["xi"], info["L"]
    if o["output"] not in ("polyline", "cubic"):
        raise InputError(f"hatching output must be 'polyline' or 'cubic', got {o['output']!r}.")
    tol = float(o["tolerance"])
    if not (tol > 0):
        raise InputError(f"tolerance must be positive, got {tol}.")
    if progress is not None:
        progress(0.9, "visibility")
    vis_on = bool(o["visibility"])
    if vis_on and depth_map is None:
        t0 = time.perf_counter()
        from .visibility import zbuffer
        depth_map = zbuffer(scene.surfaces, cam, resolution=int(o["zbuffer_resolution"]))
        sec["zbuffer"] = time.perf_counter() - t0
    drawing = Drawing(page_size=cam.page_size)
    width_mode = o["mode"] == "width"
    max_w = float(o["max_width"]) if o["max_width"] is not None else 1.1 * xi * Lp * 0.5
    n_strokes = 0
    n_curves = 0
    n_pieces = 0
    levels = 0
    pairs = 0
    tsamp = tvis = tout = 0.0
    for cov in covs:
        n_curves += cov.n_curves
        n_pieces += int(cov.piece_cs.size)
        levels = max(levels, cov.stats["levels"])
        pairs += cov.stats["items"]
        t0 = time.perf_counter()
        smp = _sample_pieces(cov, M, tol, float(o["vis_step"]))
        tsamp += time.perf_counter() - t0
        if smp is None:
            continue
        t0 = time.perf_counter()
        P = smp["page"].shape[0]
        if vis_on:
            vis, _ = _sample_visibility(cov, smp, depth_map, float(o["grazing_bias"]),
                                        float(o["grazing_max_tan"]), float(o["grazing_cos"]))
            k_ins, pg_ins, w_ins = _refine_transitions(cov, M, smp, vis, depth_map)
        else:
            vis = np.ones(P, dtype=bool)
            k_ins = np.zeros(0, dtype=np.intp)
            pg_ins = np.zeros((0, 2))
            w_ins = np.zeros((0, 3))
        # merge boundary points into the sample stream (key k + 0.5), visible
        key = np.concatenate([np.arange(P, dtype=float), k_ins + 0.5])
        order = np.argsort(key, kind="stable")
        page = np.concatenate([smp["page"], pg_ins])[order]
        world = np.concatenate([smp["world"], w_ins])[order]
        chain = np.concatenate([smp["chain"], smp["chain"][k_ins]])[order]
        vv = np.concatenate([vis, np.ones(k_ins.size, dtype=bool)])[order]
        cs_all = np.concatenate([smp["cs"], smp["cs"][k_ins + 1]])[order]
        t_all_ = np.concatenate([smp["t"], np.zeros(k_ins.size)])[order]
        tvis += time.perf_counter() - t0
        t0 = time.perf_counter()
        widths = None
        if width_mode:
            # per-vertex width from the tone at the sample (exact surface normal there)
            t_par = t_all_.copy()
            if k_ins.size:
                # parameters of inserted points: recompute by nearest neighbour (good enough)
                ins = np.nonzero(np.concatenate([np.zeros(P, bool), np.ones(k_ins.size, bool)])[order])[0]
                t_par[ins] = t_all_[np.clip(ins - 1, 0, len(t_par) - 1)]
            X, N = cov.points_normals(cs_all, t_par)
            tone = info["tone_fn"](X, N, cov.curve_surf[cov.cs_curve[cs_all]])
            curve_noise = 1.0 + float(o["width_noise"]) * rng.uniform(-1, 1, cov.curve_u.size)
            widths = max_w * np.clip(tone, 0.0, 1.0) * curve_noise[cov.cs_curve[cs_all]]
        # runs: maximal visible stretches of one chain
        good = vv
        brk = np.ones(len(good), dtype=bool)
        brk[1:] = (chain[1:] != chain[:-1]) | ~good[:-1]
        start = good & brk
        run_id = np.cumsum(start) - 1
        run_id = np.where(good, run_id, -1)
        sel = np.nonzero(good)[0]
        if sel.size == 0:
            tout += time.perf_counter() - t0
            continue
        rid = run_id[sel]
        bounds = np.nonzero(np.diff(rid))[0] + 1
        groups = np.split(sel, bounds)
        names = scene.names
        surf_of_cs = cov.curve_surf[cov.cs_curve[cs_all]]
        cubic = o["output"] == "cubic"
        b_pts, b_w, b_src = [], [], []
        for g in groups:
            if g.size < 2:
                continue
            pts = page[g]
            if np.linalg.norm(pts[-1] - pts[0]) < 1e-9 and g.size < 3:
                continue
            if o["wobble"] > 0:
                pts = _wobble(pts, float(o["wobble"]), float(o["wobble_length"]), rng)
            b_pts.append(_catmull_rom(pts) if cubic else pts)
            b_src.append(names[cov.surfaces[surf_of_cs[g[0]]].index])
            if width_mode:
                b_w.append(widths[g])
        if b_pts:
            drawing.add_many(b_pts, kind="cubic" if cubic else "polyline",
                             width=float(o["line_width"]), widths=b_w if width_mode else None,
                             color=o["color"], layer=o["layer"], source=b_src, style="hatch")
            n_strokes += len(b_pts)
        tout += time.perf_counter() - t0
    sec["sampling"] = tsamp
    sec["visibility"] = tvis
    sec["output"] = tout
    sec["total"] = time.perf_counter() - t_all
    if progress is not None:
        progress(1.0, "done")
    stats = {"strokes": n_strokes, "curves": n_curves, "pieces": n_pieces, "levels": levels,
             "pairs": pairs, "density": xi, "seconds": sec}
    drawing.meta["hatch"] = stats
    return drawing, stats


# ----------------------------------------------------------------------------- CLI options
CLI_OPTIONS = [
    # (flag, dest, kwargs for argparse)
    ("--hatch-dir", "direction", dict(choices=["u", "v", "uv"], default=None,
                                      help="hatch along iso-u, iso-v or both (cross-hatching)")),
    ("--hatch-reverse", "reverse", dict(action="append", default=None, metavar="NAME",
                                        help="swap the hatching direction of these objects (patterns)")),
    ("--hatch-object-density", "object_density", dict(action="append", default=None,
                                                       metavar="NAME=FACTOR",
                                                       help="multiply ξ for objects matching NAME")),
    ("--hatch-constant", "constant", dict(action="store_true", default=None,
                                          help="constant tolerance δ ≡ 1 (Definition 1)")),
    ("--hatch-noise", "noise", dict(type=float, default=None, help="white noise on δ̂ (default 0.3)")),
    ("--hatch-min-level", "min_level", dict(type=int, default=None)),
    ("--hatch-floor", "floor", dict(type=float, default=None, help="lightest tone kept (default 0.12)")),
    ("--hatch-tone-map", "tone_map", dict(choices=["inverse", "linear"], default=None)),
    ("--hatch-mode", "mode", dict(choices=["density", "width"], default=None,
                                  help="density (paper Figs. 1-13) or width (Fig. 14)")),
    ("--hatch-width", "line_width", dict(type=float, default=None, help="line width in mm")),
    ("--hatch-max-width", "max_width", dict(type=float, default=None, help="width mode: darkest width mm")),
    ("--hatch-wobble", "wobble", dict(type=float, default=None, help="hand-drawn wobble amplitude mm")),
    ("--hatch-output", "output", dict(choices=["polyline", "cubic"], default=None)),
    ("--hatch-no-visibility", "visibility", dict(action="store_false", default=None)),
    ("--hatch-grazing-bias", "grazing_bias", dict(type=float, default=None,
                                                  help="slope bias (pixels x tan θ) closing gaps "
                                                       "of curves at grazing angles (default 0.5; 0 off)")),
    ("--hatch-point-light", "point_light", dict(type=float, nargs=3, default=None,
                                                metavar=("X", "Y", "Z"),
                                                help="point light position (world) for --shader point")),
    ("--hatch-specular", "specular", dict(type=float, default=None, help="β of Eq. 2")),
    ("--hatch-diffuse", "diffuse", dict(type=float, default=None, help="α of Eqs. 1-2")),
    ("--shininess", "shininess", dict(type=float, default=None, help="specular power c (Eq. 2)")),
    ("--silhouette-power", "gamma", dict(type=float, default=None, help="c of Eq. 4")),
]


def add_cli_arguments(parser):
    """Add the hatching flags of :data:`CLI_OPTIONS` to an argparse parser (skips existing ones)."""
    existing = set(getattr(parser, "_option_string_actions", {}))
    grp = parser.add_argument_group("hatching (paper 001)")
    for flag, dest, kw in CLI_OPTIONS:
        if flag in existing:
            continue
        grp.add_argument(flag, dest="hatch_" + dest, **kw)
    return parser


def options_from_args(args):
    """``**options`` for :func:`render_hatch` from parsed CLI args (only flags that were given)."""
    out = {}
    for flag, dest, kw in CLI_OPTIONS:
        v = getattr(args, "hatch_" + dest, None)
        if v is None:
            continue
        if dest == "object_density":
            d = {}
            for item in v:
                if "=" not in item:
                    raise InputError(f"--hatch-object-density needs NAME=FACTOR, got {item!r}.")
                k, f = item.rsplit("=", 1)
                try:
                    d[k] = float(f)
                except ValueError:
                    raise InputError(f"--hatch-object-density factor must be a number, got {f!r}.") from None
            v = d
        out[dest] = v
    return out
