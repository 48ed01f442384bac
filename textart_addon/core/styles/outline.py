"""Outline curves: silhouettes (contours n·v = 0) and domain boundaries of every surface, with
hidden parts removed -> a :class:`~textart_addon.core.drawing.Drawing` layer ``'outline'``.

Paper 001's introduction: isoparametric hatching "can be completely combined with" drawing the
boundary and silhouette curves; this module draws those, for any style.

* **Silhouettes.**  Per surface, ``g(u, v) = n(u, v) · v(S(u, v))`` (``v`` = unit direction toward
  the viewer, per point for perspective) is sampled on a parameter grid fine enough that grid
  cells are at most ``grid_mm`` on the page (plus every knot line, at least ``min_per_span``
  cells per knot span).  Zero contours are found by marching squares (saddles resolved by the
  cell-centre value); each contour point is refined onto ``g = 0`` along its grid edge by the
  Illinois (regula falsi) method on the exact surface; points with degenerate ``Su × Sv``
  (poles) are left out.  Crossings are chained into polylines.
* **Boundaries.**  The four domain iso curves ``u0, u1, v0, v1`` evaluated exactly, except
  collapsed ones (poles, zero length) and seams where the surface closes onto itself (the curve
  coincides with the opposite one within ``tolerance`` page mm, e.g. a surface of revolution's
  ``u0`` and ``u1``).
* **Visibility.**  Every curve is resampled at ``step_mm`` page spacing (linear in parameter
  space between the exact nodes), tested with ``DepthMap.visible(push=push_distances(points,
  surface size))``, split into visible runs; runs shorter than ``min_run_mm`` are dropped.
  Silhouette points lie on the grazing contour, at a depth discontinuity of the map, so they are
  tested *on the near sheet just inside the contour*: moved in parameter space along the tangent
  direction that points at the viewer until the page point is ``nudge_px`` depth-map pixels
  inside, pushed by ``silhouette_push_px`` more pixels and with the map's normal-slope bias.
"""
from __future__ import annotations

import time

import numpy as np

from ..drawing import Drawing
from ..errors import InputError
from ..scene.visibility import zbuffer
from ..options import OutlineOptions



# ---------------------------------------------------------------------------- helpers
def _g(surface, camera, u, v, eps):
    """``(g, S, ok)``: ``n̂ · view_dir`` at ``(u, v)`` (flat arrays), points, regular-normal mask."""
    d = surface.derivatives(u, v)
    n = np.cross(d["Su"], d["Sv"])
    ln = np.linalg.norm(n, axis=-1)
    ok = ln > eps
    vd = camera.view_dirs(d["S"])
    g = np.sum(n * vd, axis=-1) / np.where(ok, ln, 1.0)
    return np.where(ok, g, np.nan), d["S"], ok


def _degenerate_eps(surface):
    (u0, u1), (v0, v1) = surface.domain
    return 1e-10 * surface.size ** 2 / max((u1 - u0) * (v1 - v0), 1e-300)


def _param_lines(knots, degree, lo, hi, n_min, per_span):
    """Sorted parameters: every distinct knot in [lo, hi] and >= ``per_span`` steps per span, about
    ``n_min`` steps overall."""
    k = np.unique(np.clip(np.asarray(knots, float), lo, hi))
    k = k[(k >= lo) & (k <= hi)]
    if k[0] > lo:
        k = np.concatenate([[lo], k])
    if k[-1] < hi:
        k = np.concatenate([k, [hi]])
    out = [k[:1]]
    for a, b in zip(k[:-1], k[1:]):
        if b <= a:
            continue
        m = max(int(per_span), int(np.ceil(n_min * (b - a) / (hi - lo))))
        out.append(np.linspace(a, b, m + 1)[1:])
    return np.concatenate(out)


def _page_lengths(surface, camera, samples=17):
    """Largest page length of the u- and v-iso curves on a coarse grid (mm)."""
    (u0, u1), (v0, v1) = surface.domain
    u = np.linspace(u0, u1, samples)
    v = np.linspace(v0, v1, samples)
    q = camera.project(surface.evaluate(u[:, None], v[None, :]))          # (nu, nv, 2)
    lu = np.nansum(np.linalg.norm(np.diff(q, axis=0), axis=-1), axis=0).max()
    lv = np.nansum(np.linalg.norm(np.diff(q, axis=1), axis=-1), axis=1).max()
    return float(lu), float(lv)


def _grid(surface, camera, grid_mm, min_per_span, max_grid):
    (u0, u1), (v0, v1) = surface.domain
    lu, lv = _page_lengths(surface, camera)
    nu = int(np.clip(np.ceil(lu / grid_mm), 8, max_grid))
    nv = int(np.clip(np.ceil(lv / grid_mm), 8, max_grid))
    U = _param_lines(surface.knots_u, surface.degree_u, u0, u1, nu, min_per_span)
    V = _param_lines(surface.knots_v, surface.degree_v, v0, v1, nv, min_per_span)
    return U, V


# ---------------------------------------------------------------------------- silhouettes
def silhouette_curves(surface, camera, grid_mm=1.0, min_per_span=4, max_grid=1200, iters=30):
    """Contours ``g = n̂·v = 0`` of one surface: a list of ``(n, 2)`` arrays of refined ``(u, v)``
    parameters (polylines in parameter space, in chain order)."""
    U, V = _grid(surface, camera, grid_mm, min_per_span, max_grid)
    eps = _degenerate_eps(surface)
    nu, nv = len(U), len(V)
    UU, VV = np.meshgrid(U, V, indexing="ij")
    G = _g(surface, camera, UU.ravel(), VV.ravel(), eps)[0].reshape(nu, nv)
    pos = G > 0
    fin = np.isfinite(G)
    # edges: "u-edges" (i,j)-(i+1,j): id i*nv + j ; "v-edges" (i,j)-(i,j+1): id Eu + i*(nv-1) + j
    Eu = (nu - 1) * nv
    cu = fin[:-1, :] & fin[1:, :] & (pos[:-1, :] != pos[1:, :])          # (nu-1, nv)
    cv = fin[:, :-1] & fin[:, 1:] & (pos[:, :-1] != pos[:, 1:])          # (nu, nv-1)
    iu, ju = np.nonzero(cu)
    iv, jv = np.nonzero(cv)
    if len(iu) + len(iv) == 0:
        return []
    # refine crossings along their edges (Illinois method, exact g)
    a = np.concatenate([np.stack([U[iu], V[ju]], 1), np.stack([U[iv], V[jv]], 1)])
    b = np.concatenate([np.stack([U[iu + 1], V[ju]], 1), np.stack([U[iv], V[jv + 1]], 1)])
    ga = np.concatenate([G[iu, ju], G[iv, jv]])
    gb = np.concatenate([G[iu + 1, ju], G[iv, jv + 1]])
    ta, tb = np.zeros(len(a)), np.ones(len(a))
    fa, fb = ga.copy(), gb.copy()
    best_t = fa / (fa - fb)
    best_g = np.full(len(a), np.inf)
    side = np.zeros(len(a), np.int8)
    for _ in range(iters):
        t = (ta * fb - tb * fa) / (fb - fa)
        t = np.where(np.isfinite(t), np.clip(t, ta, tb), 0.5 * (ta + tb))
        p = a + t[:, None] * (b - a)
        f = _g(surface, camera, p[:, 0], p[:, 1], eps)[0]
        f = np.where(np.isfinite(f), f, 0.0)
        better = np.abs(f) < best_g
        best_t = np.where(better, t, best_t)
        best_g = np.where(better, np.abs(f), best_g)
        left = np.sign(f) == np.sign(fa)
        # Illinois: halve the stale end's value when the same side is kept twice
        fb = np.where(left & (side == 1), 0.5 * fb, fb)
        fa = np.where(~left & (side == -1), 0.5 * fa, fa)
        ta, fa = np.where(left, t, ta), np.where(left, f, fa)
        tb, fb = np.where(left, tb, t), np.where(left, fb, f)
        side = np.where(left, 1, -1).astype(np.int8)
        if np.all(best_g < 1e-13):
            break
    P = a + best_t[:, None] * (b - a)
    node = np.full(Eu + nu * (nv - 1), -1, np.int64)
    node[iu * nv + ju] = np.arange(len(iu))
    node[Eu + iv * (nv - 1) + jv] = len(iu) + np.arange(len(iv))
    # marching squares over cells (i, j): edges bottom (u-edge i,j), top (u-edge i,j+1),
    # left (v-edge i,j), right (v-edge i+1,j)
    ci, cj = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    ci, cj = ci.ravel(), cj.ravel()
    e = np.stack([node[ci * nv + cj], node[ci * nv + cj + 1],
                  node[Eu + ci * (nv - 1) + cj], node[Eu + (ci + 1) * (nv - 1) + cj]], 1)
    cnt = (e >= 0).sum(1)
    links = []
    two = np.flatnonzero(cnt == 2)
    if len(two):
        ee = np.sort(e[two], axis=1)[:, 2:]                       # the two non-negative ids
        links.append(ee)
    four = np.flatnonzero(cnt == 4)
    if len(four):
        uc = 0.5 * (U[ci[four]] + U[ci[four] + 1])
        vc = 0.5 * (V[cj[four]] + V[cj[four] + 1])
        gc = _g(surface, camera, uc, vc, eps)[0]
        c00 = pos[ci[four], cj[four]]
        same = (gc > 0) == c00        # centre like corner (i,j): corner (i,j) region connects to (i+1,j+1)
        B, T, L, R = e[four, 0], e[four, 1], e[four, 2], e[four, 3]
        # centre like c00 -> c00 and c11 joined: separate the other two corners: pairs (B,R), (L,T)
        # else: c00 cut off: pairs (B,L), (T,R)
        links.append(np.stack([B, np.where(same, R, L)], 1))
        links.append(np.stack([np.where(same, L, T), np.where(same, T, R)], 1))
    if not links:
        return []
    Lk = np.concatenate(links)
    Lk = Lk[(Lk[:, 0] >= 0) & (Lk[:, 1] >= 0) & (Lk[:, 0] != Lk[:, 1])]
    return [P[c] for c in _chain(len(P), Lk) if len(c) >= 2]


def _chain(n, links):
    """Chains of node ids from undirected ``links (L, 2)`` (every node has degree <= 2)."""
    nb = np.full((n, 2), -1, np.int64)
    deg = np.zeros(n, np.int64)
    for a, b in links.tolist():
        if deg[a] < 2 and deg[b] < 2:
            nb[a, deg[a]] = b
            deg[a] += 1
            nb[b, deg[b]] = a
            deg[b] += 1
    nbl = nb.tolist()
    seen = np.zeros(n, bool)
    out = []

    def walk(start):
        path = [start]
        seen[start] = True
        prev, cur = -1, start
        while True:
            nxt = [x for x in nbl[cur] if x >= 0 and x != prev and not seen[x]]
            if not nxt:
                # closed loop: back to the start
                if len(path) > 2 and start in nbl[cur]:
                    path.append(start)
                return path
            prev, cur = cur, nxt[0]
            seen[cur] = True
            path.append(cur)

    for s in np.flatnonzero(deg == 1).tolist():
        if not seen[s]:
            out.append(walk(s))
    for s in np.flatnonzero(deg == 2).tolist():
        if not seen[s]:
            out.append(walk(s))
    return out


# ---------------------------------------------------------------------------- boundaries
def boundary_curves(surface, camera, tolerance=0.05, samples=65):
    """Domain boundary iso curves that are drawn: list of ``(name, (n, 2) uv)`` — collapsed curves
    (poles) and seams (a curve coinciding with the opposite one within ``tolerance`` page mm)
    left out."""
    (u0, u1), (v0, v1) = surface.domain
    t = np.linspace(0.0, 1.0, samples)
    uv = {"u0": np.stack([np.full(samples, u0), v0 + t * (v1 - v0)], 1),
          "u1": np.stack([np.full(samples, u1), v0 + t * (v1 - v0)], 1),
          "v0": np.stack([u0 + t * (u1 - u0), np.full(samples, v0)], 1),
          "v1": np.stack([u0 + t * (u1 - u0), np.full(samples, v1)], 1)}
    X = {k: surface.evaluate(p[:, 0], p[:, 1]) for k, p in uv.items()}
    Q = {k: camera.project(x) for k, x in X.items()}
    size = surface.size
    out = []
    for k, opp in (("u0", "u1"), ("u1", "u0"), ("v0", "v1"), ("v1", "v0")):
        L3 = np.linalg.norm(np.diff(X[k], axis=0), axis=1).sum()
        Lp = np.linalg.norm(np.diff(Q[k], axis=0), axis=1).sum()
        if not (np.isfinite(L3) and L3 > 1e-9 * size) or Lp < tolerance:
            continue                                               # collapsed (pole)
        dq = min(np.abs(Q[k] - Q[opp]).max(), np.abs(Q[k] - Q[opp][::-1]).max())
        d3 = min(np.abs(X[k] - X[opp]).max(), np.abs(X[k] - X[opp][::-1]).max())
        if dq < tolerance and d3 < 1e-4 * size:
            continue                                               # seam: closes onto itself
        out.append((k, uv[k]))
    return out


# ---------------------------------------------------------------------------- visibility
def _resample(surface, camera, uv, step_mm):
    """Curve through parameter nodes ``uv (n, 2)`` resampled at about ``step_mm`` page spacing
    (linear in parameter space between nodes, exact evaluation) -> ``(uv, X, page)``."""
    X = surface.evaluate(uv[:, 0], uv[:, 1])
    q = camera.project(X)
    seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
    seg = np.where(np.isfinite(seg), seg, 0.0)
    k = np.maximum(1, np.ceil(seg / step_mm).astype(np.int64))
    if np.all(k == 1):
        return uv, X, q
    idx = np.repeat(np.arange(len(seg)), k)
    frac = np.concatenate([np.arange(m) / m for m in k.tolist()])
    P = uv[idx] + frac[:, None] * (uv[idx + 1] - uv[idx])
    P = np.concatenate([P, uv[-1:]])
    X = surface.evaluate(P[:, 0], P[:, 1])
    return P, X, camera.project(X)


def _nudge_inside(surface, camera, uv, X, px_mm, nudge_px):
    """Points on the near sheet just inside a silhouette: from each ``uv`` move along the tangent
    direction whose world image points at the viewer until the page point moved ``nudge_px``
    pixels (second order at a fold, hence the square-root updates).  Returns (X', uv')."""
    (u0, u1), (v0, v1) = surface.domain
    d = surface.derivatives(uv[:, 0], uv[:, 1])
    Su, Sv = d["Su"], d["Sv"]
    vd = camera.view_dirs(X)
    a11 = np.sum(Su * Su, 1)
    a12 = np.sum(Su * Sv, 1)
    a22 = np.sum(Sv * Sv, 1)
    b1 = np.sum(Su * vd, 1)
    b2 = np.sum(Sv * vd, 1)
    det = a11 * a22 - a12 * a12
    ok = det > 1e-12 * np.maximum(a11 * a22, 1e-300)
    det = np.where(ok, det, 1.0)
    k = np.stack([(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det], 1)   # world step ~ vd
    k = np.where(ok[:, None], k, 0.0)
    target = nudge_px * px_mm
    mpw = camera.mm_per_world(X)
    t = np.sqrt(2.0 * target / np.maximum(mpw, 1e-300) * surface.size * 0.25)    # world distance guess
    q0 = camera.project(X)
    lo = np.array([u0, v0])
    hi = np.array([u1, v1])
    closed = _closed(surface)

    def step(t):                    # wrap across a seam where the surface closes, else clip
        P = uv + t[:, None] * k
        for ax in (0, 1):
            if closed[ax]:
                P[:, ax] = lo[ax] + np.mod(P[:, ax] - lo[ax], hi[ax] - lo[ax])
        return np.clip(P, lo, hi)

    for _ in range(3):
        P = step(t)
        dq = np.linalg.norm(camera.project(surface.evaluate(P[:, 0], P[:, 1])) - q0, axis=1)
        dq = np.where(np.isfinite(dq) & (dq > 1e-9), dq, target)
        t = t * np.clip(np.sqrt(target / dq), 0.25, 4.0)
    P = step(t)
    P = np.where(ok[:, None], P, uv)
    return surface.evaluate(P[:, 0], P[:, 1]), P


def _closed(surface, samples=17):
    """``(closed_u, closed_v)``: the surface meets itself across ``u0 = u1`` / ``v0 = v1``."""
    (u0, u1), (v0, v1) = surface.domain
    t = np.linspace(0.0, 1.0, samples)
    tol = 1e-6 * surface.size
    cu = np.abs(surface.evaluate(u0, v0 + t * (v1 - v0)) - surface.evaluate(u1, v0 + t * (v1 - v0))).max() < tol
    cv = np.abs(surface.evaluate(u0 + t * (u1 - u0), v0) - surface.evaluate(u0 + t * (u1 - u0), v1)).max() < tol
    return bool(cu), bool(cv)


def _visible_runs(q, vis, min_run_mm, X=None):
    """Visible runs of page points ``q (n, 2)`` at least ``min_run_mm`` long: a list of page
    polylines, or with ``X (n, 3)`` (their surface points) a list of ``(page, X)`` pairs."""
    m = np.concatenate([[False], vis, [False]])
    e = np.flatnonzero(np.diff(m.astype(np.int8)))
    out = []
    for a, b in zip(e[::2].tolist(), e[1::2].tolist()):
        if b - a < 2:
            continue
        r = q[a:b]
        if np.linalg.norm(np.diff(r, axis=0), axis=1).sum() >= min_run_mm:
            out.append(r if X is None else (r, X[a:b]))
    return out


def _join_runs(polys, srcs, tol, p3=None):
    """Join polylines whose ends meet within ``tol`` page mm (a contour cut by a seam or patch
    boundary becomes one stroke).  Greedy; keeps the source of the first piece.  ``p3``: the
    surface points of every polyline, joined alike (then ``(polys, srcs, p3)`` is returned)."""
    polys = [p for p in polys]
    P3 = None if p3 is None else [x for x in p3]
    if len(polys) < 2 or tol <= 0:
        return (polys, srcs) if P3 is None else (polys, srcs, P3)
    srcs = list(srcs)
    alive = [True] * len(polys)
    changed = True
    while changed:
        changed = False
        idx = [i for i in range(len(polys)) if alive[i]]
        if len(idx) < 2:
            break
        E = np.array([[polys[i][0], polys[i][-1]] for i in idx])          # (m, 2 ends, 2)
        closed = np.linalg.norm(E[:, 0] - E[:, 1], axis=1) < tol
        flat = E.reshape(-1, 2)
        for a in range(len(idx)):
            i = idx[a]
            if not alive[i] or closed[a]:
                continue
            for end in (1, 0):
                p = polys[i][-1] if end == 1 else polys[i][0]
                dd = np.linalg.norm(flat - p, axis=1)
                dd[2 * a:2 * a + 2] = np.inf
                for b2 in np.flatnonzero(dd < tol).tolist():
                    j = idx[b2 // 2]
                    if not alive[j] or j == i:
                        continue
                    q = polys[j] if b2 % 2 == 0 else polys[j][::-1]       # q starts at the meeting end
                    if end == 1:
                        polys[i] = np.concatenate([polys[i], q[1:]])
                    else:
                        polys[i] = np.concatenate([q[::-1], polys[i][1:]])
                    if P3 is not None:
                        r = P3[j] if b2 % 2 == 0 else P3[j][::-1]
                        P3[i] = (np.concatenate([P3[i], r[1:]]) if end == 1 else
                                 np.concatenate([r[::-1], P3[i][1:]]))
                    alive[j] = False
                    changed = True
                    break
                if changed:
                    break
            if changed:
                break
    out = [p for p, a in zip(polys, alive) if a], [s for s, a in zip(srcs, alive) if a]
    return out if P3 is None else out + ([x for x, a in zip(P3, alive) if a],)


# ---------------------------------------------------------------------------- entry point
def outline_drawing(scene, depth_map=None, *, progress=None, **options):
    """Keyword form of :func:`outline_style` (fields of :class:`OutlineOptions`; ``color`` is
    the old name of ``line_color``) -> ``(Drawing, stats)``."""
    return outline_style(scene, OutlineOptions.from_kwargs(**options), depth_map=depth_map,
                         progress=progress)


def outline_style(scene, options: OutlineOptions, *, depth_map=None, progress=None):
    """Visible silhouettes and boundaries of every surface of ``scene`` -> StyleResult.

    ``depth_map``: a DepthMap (None: the core z-buffer at ``zbuffer_resolution``).
    ``tolerance``: page mm for collapsed / seam boundary curves.  ``creases`` is accepted for
    the API but not implemented (interior C0 knot lines are not drawn)."""
    from . import StyleResult
    o = options
    silhouettes, boundaries = o.silhouettes, o.boundaries
    width, color, tolerance, layer = o.width, o.line_color, o.tolerance, o.layer
    sec = {}
    t0 = time.perf_counter()
    cam = scene.camera
    if depth_map is None:
        depth_map = zbuffer(scene.surfaces, cam, resolution=int(o["zbuffer_resolution"]))
        sec["zbuffer"] = time.perf_counter() - t0
    px_mm = max(depth_map.mm_per_px)
    d = Drawing(cam.page_size)
    st = {"silhouettes": 0, "boundaries": 0, "shared_boundaries": 0, "samples": 0,
          "visible_samples": 0}
    scene_size = float(np.linalg.norm(np.ptp(scene.bbox(), axis=0)))
    t_sil = t_bnd = t_vis = 0.0
    polys, srcs, p3 = [], [], []
    n_s = len(scene.surfaces)
    # boundaries first, for every surface: an edge two surfaces share is drawn once, and only
    # where they meet at a crease (normals more than ``crease_deg`` apart somewhere along it);
    # a smooth seam between patches (the teapot's) is no edge of the drawn object
    bnd = [[] for _ in range(n_s)]
    st["smooth_seams"] = 0
    if boundaries:
        t = time.perf_counter()
        cos_crease = float(np.cos(np.radians(float(o["crease_deg"]))))
        drawn = []                               # (X (n,3), N (n,3), surface, uv) of kept edges
        for si, s in enumerate(scene.surfaces):
            for _, c in boundary_curves(s, cam, tolerance):
                Xb = s.evaluate(c[:, 0], c[:, 1])
                Nb = s.normal(c[:, 0], c[:, 1])
                hit = None
                for j, (Y, NY, sj, _cj) in enumerate(drawn):
                    if len(Y) != len(Xb):
                        continue
                    if np.abs(Y - Xb).max() < 1e-4 * scene_size:
                        hit = (j, NY)
                    elif np.abs(Y[::-1] - Xb).max() < 1e-4 * scene_size:
                        hit = (j, NY[::-1])
                    if hit is not None:
                        break
                if hit is None:
                    drawn.append((Xb, Nb, si, c))
                    continue
                st["shared_boundaries"] += 1
                j, NY = hit
                if float(o["crease_deg"]) > 0 and np.abs(np.sum(NY * Nb, axis=1)).min() >= cos_crease:
                    st["smooth_seams"] += 1
                    drawn[j] = (drawn[j][0], drawn[j][1], -1, drawn[j][3])   # drop both sides
        for Xb, Nb, si, c in drawn:
            if si >= 0:
                bnd[si].append(c)
        t_bnd += time.perf_counter() - t
    for si, (s, name) in enumerate(zip(scene.surfaces, scene.names)):
        size = s.size
        curves = []
        if silhouettes:
            t = time.perf_counter()
            for c in silhouette_curves(s, cam, o["grid_mm"], o["min_per_span"], o["max_grid"]):
                curves.append(("silhouette", c))
            t_sil += time.perf_counter() - t
        curves.extend(("boundary", c) for c in bnd[si])
        t = time.perf_counter()
        for kind, c in curves:
            uv, X, q = _resample(s, cam, c, o["step_mm"])
            if kind == "silhouette":
                Xn, Pn = _nudge_inside(s, cam, uv, X, px_mm, o["nudge_px"])
                push = depth_map.push_distances(Xn, np.full(len(Xn), size))
                push = push + o["silhouette_push_px"] * px_mm / np.maximum(cam.mm_per_world(Xn), 1e-300)
                vis = depth_map.visible(Xn, push=push, normals=s.normal(Pn[:, 0], Pn[:, 1]),
                                        normal_bias=1.0)
                st["silhouettes"] += 1
            else:
                push = depth_map.push_distances(X, np.full(len(X), size))
                vis = depth_map.visible(X, push=push)
                st["boundaries"] += 1
            st["samples"] += len(vis)
            st["visible_samples"] += int(vis.sum())
            for r, x in _visible_runs(q, vis, o["min_run_mm"], X):
                polys.append(r)
                p3.append(x)                    # the exact surface points of the run
                srcs.append(name)
        t_vis += time.perf_counter() - t
        if progress is not None:
            progress((si + 1) / n_s, f"outline {name}")
    n_runs = len(polys)
    polys, srcs, p3 = _join_runs(polys, srcs, o["join_mm"], p3)
    st["joined"] = n_runs - len(polys)
    if polys:
        d.add_many(polys, width=float(width), color=color, layer=layer, source=srcs,
                   style="outline", points3d=np.concatenate(p3))
    sec.update(silhouettes=t_sil, boundaries=t_bnd, visibility=t_vis)
    st["strokes"] = len(d)
    st["curves"] = st["silhouettes"] + st["boundaries"]
    st["seconds"] = sec
    return StyleResult(d, st)


def merge_outline(drawing, outline):
    """Append the strokes of ``outline`` (a Drawing) to ``drawing`` (their layer is kept)."""
    drawing.extend(outline.strokes)
    return drawing


__all__ = ["outline_style", "outline_drawing", "silhouette_curves", "boundary_curves",
           "merge_outline"]
