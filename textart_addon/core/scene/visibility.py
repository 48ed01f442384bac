"""Visibility: depth maps (numpy z-buffer or Blender's depth pass) and exact ray casting.

Depth-map conventions (the same as Blender's depth pass, so it plugs in unchanged):

* ``depth[i, j]``: row ``i = 0`` is the **bottom** row of the page, column ``j = 0`` the left one.
* The pixel ``(i, j)`` covers page x ∈ [j, j+1)·px, y ∈ [i, i+1)·px with ``px = page_w / W`` mm
  (square pixels: ``W / H = page_w / page_h``); its centre is at ``((j + ½)·px, (i + ½)·px)``.
* Values are distances along the camera axis (``Camera.depth``); background is ``inf`` (values
  ≥ 1e9, e.g. Blender's 1e10, also count as background).

``DepthMap.visible(points)`` first moves each point toward the viewer by ``offset × scale``
(``scale`` = model size; the papers' small push that stops a surface hiding itself), then
compares its depth with the map, optionally plus ``slope`` times the map's local depth range (a slope-scaled
bias, so surfaces seen at grazing angles and near their silhouettes do not hide themselves).
``slope`` is 0 by default: on the teapot it trades false-hidden for more false-visible points
(ray-cast agreement 99.3 % at 0, 98.0 % at 1), since the range also spans depth discontinuities.
"""
from __future__ import annotations

import numpy as np

from ..errors import RenderError
from ..geometry.columns import col_max, col_min
from ..geometry.tessellate import tessellate

BACKGROUND = 1e9      # depths at or above this count as "nothing there"

DEFAULT_OFFSET = 0.01


MAX_RESOLUTION = 16384     # pixels of a depth-map side (16384² float64 = 2 GiB)


def map_shape(page_size, resolution):
    """``(H, W)`` for a page and a resolution (int: pixels of the larger side, or ``(W, H)``)."""
    w, h = page_size
    if np.ndim(resolution) == 0:
        try:
            r = int(resolution)
        except (TypeError, ValueError, OverflowError):
            raise RenderError(f"depth-map resolution must be a whole number of pixels, got {resolution!r}.") from None
        if r < 2:
            raise RenderError(f"depth-map resolution must be at least 2 pixels, got {resolution}.")
        if r > MAX_RESOLUTION:
            raise RenderError(f"depth-map resolution {r} is above the limit of {MAX_RESOLUTION} pixels.")
        if w >= h:
            return max(1, int(round(r * h / w))), r
        return r, max(1, int(round(r * w / h)))
    W, H = (int(x) for x in resolution)
    if W < 2 or H < 2:
        raise RenderError(f"depth-map resolution must be at least 2x2 pixels, got {resolution}.")
    if max(W, H) > MAX_RESOLUTION:
        raise RenderError(f"depth-map resolution {W}x{H} is above the limit of {MAX_RESOLUTION} pixels a side.")
    return H, W


class DepthMap:
    """A depth image seen by ``camera``.

    ``depth (H, W)``: see module docstring for conventions.  ``offset``: fraction of ``scale`` by
    which points are pushed toward the viewer before the test.  ``scale``: model size in world
    units (default: the depth range of the map's covered pixels).  ``interpolation``:
    ``'bilinear'`` (default; background neighbours are left out, and a point whose covered
    neighbours weigh < ½ sees background) or ``'nearest'``.  ``outside``: result for points
    outside the page (default False = hidden)."""

    def __init__(self, depth, camera, offset=DEFAULT_OFFSET, scale=None, interpolation="bilinear",
                 outside=False, slope=0.0, copy=True):
        # copy=False: ``depth`` (a float array the caller gives away, e.g. the z-buffer's own
        # buffer) is used in place -- one 8 MB copy and its page faults less at 1000²
        d = np.array(depth, dtype=float, copy=bool(copy))
        if d.ndim != 2 or d.shape[0] < 1 or d.shape[1] < 1:
            raise RenderError(f"depth map must be a 2-D array, got shape {d.shape}.")
        ok = np.isfinite(d)
        ok &= d < BACKGROUND                  # NaN / inf / background -> inf
        if not ok.all():
            np.copyto(d, np.inf, where=~ok)
        self.depth = d
        self.camera = camera
        self.offset = float(offset)
        if interpolation not in ("bilinear", "nearest"):
            raise RenderError(f"interpolation must be 'bilinear' or 'nearest', got {interpolation!r}.")
        self.interpolation = interpolation
        self.outside = bool(outside)
        self.slope = float(slope)
        if scale is None:
            fin = d[ok]
            scale = float(fin.max() - fin.min()) if fin.size else 1.0
            if scale <= 0:
                scale = float(abs(fin.max())) * 0.1 if fin.size else 1.0
        self.scale = float(scale) if scale > 0 else 1.0

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self):
        return self.depth.shape

    @property
    def mm_per_px(self):
        """(x, y) page millimetres per pixel."""
        H, W = self.depth.shape
        w, h = self.camera.page_size
        return (w / W, h / H)

    def page_to_pixel(self, page_xy):
        """Continuous pixel coordinates ``(..., 2)`` = (column, row) with pixel centres at integers."""
        q = np.asarray(page_xy, dtype=float)
        sx, sy = self.mm_per_px
        return np.stack([q[..., 0] / sx - 0.5, q[..., 1] / sy - 0.5], axis=-1)

    def lookup(self, page_xy, with_range=False):
        """Map depth at page points ``(..., 2)`` mm (``inf`` = background, ``nan`` = outside).

        With ``with_range=True`` also returns the depth range ``(...,)`` of the covered pixels
        around each point (bilinear neighbourhood), the map's own local slope."""
        q = np.asarray(page_xy, dtype=float)
        shp = q.shape[:-1]
        q = q.reshape(-1, 2)
        if not with_range and self.interpolation == "bilinear":
            return self._bilinear(q).reshape(shp)
        H, W = self.depth.shape
        cr = self.page_to_pixel(q)
        c, r = cr[:, 0], cr[:, 1]
        out = np.full(len(q), np.nan)
        rng = np.zeros(len(q))
        inside = (c >= -0.5) & (c < W - 0.5) & (r >= -0.5) & (r < H - 0.5) & np.isfinite(c) & np.isfinite(r)
        ci, ri = c[inside], r[inside]
        if self.interpolation == "nearest":
            j = np.clip(np.floor(ci + 0.5).astype(np.int64), 0, W - 1)
            i = np.clip(np.floor(ri + 0.5).astype(np.int64), 0, H - 1)
            out[inside] = self.depth[i, j]
            if with_range:
                return out.reshape(shp), rng.reshape(shp)
            return out.reshape(shp)
        else:
            j0 = np.clip(np.floor(ci).astype(np.int64), 0, W - 1)
            i0 = np.clip(np.floor(ri).astype(np.int64), 0, H - 1)
            j1 = np.minimum(j0 + 1, W - 1)
            i1 = np.minimum(i0 + 1, H - 1)
            fx = np.clip(ci - j0, 0.0, 1.0)
            fy = np.clip(ri - i0, 0.0, 1.0)
            num = np.zeros(len(ci))
            den = np.zeros(len(ci))
            zmin = np.full(len(ci), np.inf)
            zmax = np.full(len(ci), -np.inf)
            for ii, jj, wgt in ((i0, j0, (1 - fx) * (1 - fy)), (i0, j1, fx * (1 - fy)),
                                (i1, j0, (1 - fx) * fy), (i1, j1, fx * fy)):
                z = self.depth[ii, jj]
                ok = np.isfinite(z)
                num += np.where(ok, z, 0.0) * wgt          # background (inf) x weight 0 is no NaN
                den += np.where(ok, wgt, 0.0)
                if with_range:
                    zmin = np.where(ok, np.minimum(zmin, z), zmin)
                    zmax = np.where(ok, np.maximum(zmax, z), zmax)
            out[inside] = np.where(den >= 0.5 - 1e-12, num / np.maximum(den, 1e-300), np.inf)
            if with_range:
                rng[inside] = np.where(np.isfinite(zmax - zmin), zmax - zmin, 0.0)
        if with_range:
            return out.reshape(shp), rng.reshape(shp)
        return out.reshape(shp)

    #: the bilinear lookups gather from the plain map until this many points times the map's
    #: pixels have been looked up, then from the padded (depth or 0, covered) pair table: the
    #: table costs ~8 ms at 1000² (16 MB written), a pair gather saves ~40 ns per point, so it
    #: pays after ~0.2 points per pixel (a 1.6k hatch run looks up 0.09, a 15k one 0.85)
    PAIRS_AFTER = 0.2

    def _bilinear(self, q, chunk=1 << 15):
        """:meth:`lookup` of ``q (N, 2)`` page points, bilinear, without the range, in chunks of
        ``chunk`` points (the temporaries stay in cache).  The same numbers by either gather
        (see :attr:`PAIRS_AFTER`): four corner gathers from the map with the edge clamped, or,
        once enough points were looked up, one 16-byte gather per corner from :meth:`_pairs`."""
        if len(q) > chunk:
            return np.concatenate([self._bilinear(q[a:a + chunk], chunk)
                                   for a in range(0, len(q), chunk)])
        H, W = self.depth.shape
        zo = getattr(self, "_zo", None)
        if zo is None:
            seen = getattr(self, "_looked_up", 0) + len(q)
            self._looked_up = seen
            if seen > self.PAIRS_AFTER * H * W:
                zo = self._zo = self._pairs()
        sx, sy = self.mm_per_px
        c = q[:, 0] / sx - 0.5
        r = q[:, 1] / sy - 0.5
        out = np.full(len(q), np.nan)
        inside = (c >= -0.5) & (c < W - 0.5) & (r >= -0.5) & (r < H - 0.5)   # False for NaN
        if not inside.all():
            c, r = c[inside], r[inside]
        j0 = np.clip(np.floor(c).astype(np.int64), 0, W - 1)
        i0 = np.clip(np.floor(r).astype(np.int64), 0, H - 1)
        fx = np.clip(c - j0, 0.0, 1.0)
        fy = np.clip(r - i0, 0.0, 1.0)
        gx, gy = 1 - fx, 1 - fy
        wgts = (gx * gy, fx * gy, gx * fy, fx * fy)
        num = np.zeros(len(c))
        den = np.zeros(len(c))
        if zo is not None:
            f = i0 * (W + 1) + j0
            flat = zo.reshape(-1, 2).view(np.complex128).reshape(-1)   # a (depth, covered) pair per item
            for off, wgt in zip((0, 1, W + 1, W + 2), wgts):
                g = flat.take(f + off)                      # one 16-byte gather per corner
                num += g.real * wgt
                den += g.imag * wgt
        else:
            d = self.depth.reshape(-1)
            j1 = np.minimum(j0 + 1, W - 1)                  # the pair table's edge padding
            r0 = i0 * W
            r1 = np.minimum(i0 + 1, H - 1) * W
            for idx, wgt in zip((r0 + j0, r0 + j1, r1 + j0, r1 + j1), wgts):
                z = d.take(idx)
                ok = np.isfinite(z)                         # the pair's (z or 0, covered)
                num += np.where(ok, z, 0.0) * wgt
                den += np.where(ok, wgt, 0.0)
        res = np.where(den >= 0.5 - 1e-12, num / np.maximum(den, 1e-300), np.inf)
        if inside.all():
            return res
        out[inside] = res
        return out

    def _pairs(self):
        """``(H+1, W+1, 2)``: the map padded by its last row and column (edge mode), as
        ``(depth or 0, covered)`` pairs; written in place (no padded / masked temporaries)."""
        d = self.depth
        H, W = d.shape
        zo = np.empty((H + 1, W + 1, 2))
        z, c = zo[..., 0], zo[..., 1]
        z[:H, :W] = d
        z[H, :W] = d[H - 1]
        z[:, W] = z[:, W - 1]
        ok = np.isfinite(z)
        c[...] = ok
        np.copyto(z, 0.0, where=~ok)
        return zo

    def visible_depth(self, points, push=None, chunk=1 << 15):
        """:meth:`visible` of ``points (N, 3)`` (``push (N,)`` or the default offset) and what it
        looked at: ``(vis (N,), z (N,), view_dirs (N, 3))`` with ``z`` the map's depth at the
        pushed points' page positions (``inf`` background, ``nan`` outside the page).  In
        chunks of ``chunk`` points (row by row the same arithmetic; the temporaries stay in
        cache)."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if push is not None:
            push = np.broadcast_to(np.asarray(push, dtype=float).reshape(-1), (p.shape[0],))
        if p.shape[0] > chunk:
            parts = [self.visible_depth(p[a:a + chunk], None if push is None else push[a:a + chunk],
                                        chunk) for a in range(0, p.shape[0], chunk)]
            return tuple(np.concatenate(x) for x in zip(*parts))
        vd = self.camera.view_dirs(p)
        if push is None:
            pp = p + (self.offset * self.scale) * vd
        else:
            pp = p + np.broadcast_to(np.asarray(push, dtype=float).reshape(-1), (p.shape[0],))[:, None] * vd
        z = self.lookup(self.camera.project(pp))
        d = self.camera.depth(pp)
        zt = z
        if self.slope > 0:
            zz, zr = self.lookup(self.camera.project(pp), with_range=True)
            zt = zz + self.slope * zr
        res = d <= zt
        res = np.where(np.isnan(zt), self.outside, res)
        res &= d > 0
        fin = np.isfinite(p)
        res &= fin[:, 0] & fin[:, 1] & fin[:, 2]      # np.all(axis=1) over 3 columns, faster
        return res, z, vd

    def visible_on_page(self, points, page, sizes=None, min_px=1.0, chunk=1 << 16):
        """:meth:`visible_depth` of ``points (N, 3)`` pushed by :meth:`push_distances` ``(points,
        sizes, min_px)``, for points whose page positions ``page (N, 2)`` the caller already has
        (e.g. from the projected curve): a point pushed toward the viewer moves along its own
        view ray, so its page position stays and only its depth changes (``depth(p + s·v) =
        depth(p) + s·(depth(eye) − depth(p)) / ‖eye − p‖``, orthographic ``depth(p) − s·(d·f)``).
        No view directions, no re-projection.  Returns ``(vis (N,), z (N,), push (N,))``; ``z``
        as in :meth:`visible_depth`.  Cameras whose eye is not the null vector of the page
        matrix (not a central projection) take :meth:`visible_depth`."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if not self._ray_invariant():
            push = self.push_distances(p, sizes, min_px)
            vis, z, _ = self.visible_depth(p, push=push)
            return vis, z, push
        q = np.asarray(page, dtype=float).reshape(-1, 2)
        sz = None if sizes is None else np.broadcast_to(np.asarray(sizes, dtype=float), (p.shape[0],))
        out = [np.empty(p.shape[0], dtype=bool), np.empty(p.shape[0]), np.empty(p.shape[0])]
        for a in range(0, p.shape[0], chunk):            # the temporaries stay in cache
            sl = slice(a, a + chunk)
            out[0][sl], out[1][sl], out[2][sl] = self._visible_on_page(
                p[sl], q[sl], None if sz is None else sz[sl], min_px)
        return tuple(out)

    def _visible_on_page(self, p, q, sz, min_px):
        cam, dr = self.camera, self.camera.depth_row
        push = self.push_distances(p, sz, min_px)
        d = p @ dr[:3] + dr[3]                                   # Camera.depth
        if cam.is_ortho:                                         # view direction -forward
            dp = d - push * float(dr[:3] @ np.asarray(cam.forward, dtype=float))
        else:                                                    # toward the eye
            n = np.zeros(p.shape[0])                             # ‖eye − p‖ by columns
            for c in range(3):
                e = cam.eye[c] - p[:, c]
                e *= e
                n += e
            np.sqrt(n, out=n)
            dp = d + push * ((float(dr[:3] @ cam.eye) + dr[3] - d) / np.where(n > 0, n, 1.0))
        z = self.lookup(q)
        zt = z
        if self.slope > 0:
            zz, zr = self.lookup(q, with_range=True)
            zt = zz + self.slope * zr
        res = dp <= zt
        res = np.where(np.isnan(zt), self.outside, res)
        res &= dp > 0
        fin = np.isfinite(p)
        res &= fin[:, 0] & fin[:, 1] & fin[:, 2]
        return res, z, push

    def _ray_invariant(self):
        """The camera's page matrix maps its eye to 0 (perspective) or its view direction to 0
        (orthographic) to rounding: pushing along a view ray keeps the page position."""
        cam = self.camera
        M = np.asarray(cam.page_matrix, dtype=float)
        v = M[:, :3] @ np.asarray(cam.forward, dtype=float) if cam.is_ortho else M @ np.append(cam.eye, 1.0)
        scale = np.abs(M).max() * (1.0 if cam.is_ortho else max(1.0, float(np.abs(cam.eye).max())))
        return bool(np.all(np.abs(v[:2]) <= 1e-9 * scale) and (cam.is_ortho or abs(v[2]) <= 1e-9 * scale))

    def push_distances(self, points, sizes=None, min_px=1.0):
        """World distances ``(N,)`` by which :meth:`visible` pushes each point toward the viewer.

        ``offset × scale`` by default; with ``sizes (N,)`` (the size of the object each point lies
        on) ``offset × min(scale, size)`` — so thin parts of small objects in a big scene (a plate
        on a table, the wall of a glass) do not see through themselves — but never less than
        ``min_px`` depth-map pixels (world size at the point), below which the tessellation's own
        depth error would make surfaces hide themselves."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if sizes is None:
            return np.full(p.shape[0], self.offset * self.scale)
        sz = np.broadcast_to(np.asarray(sizes, dtype=float), (p.shape[0],))
        base = self.offset * np.minimum(self.scale, np.where(sz > 0, sz, self.scale))
        if min_px > 0:
            px = max(self.mm_per_px) / np.maximum(self.camera.mm_per_world(p), 1e-300)
            base = np.maximum(base, min_px * px)
        return np.minimum(base, self.offset * self.scale)

    def visible(self, points, offset=None, normals=None, normal_bias=1.0, max_tan=20.0, push=None):
        """``bool (N,)``: True where the points (pushed toward the viewer by ``offset × scale``)
        are not behind the map's surface.  Points outside the page give ``self.outside``;
        points behind the camera are hidden.

        ``normals (N, 3)`` (optional, the true surface normals at the points): a slope-scaled
        bias from the point's own surface — the depth may exceed the map by ``normal_bias ×
        pixel world size × tan θ`` (θ between normal and view direction, ``tan θ`` clamped at
        ``max_tan``), the most a plane through the point changes its depth across a pixel, so
        front surfaces seen at grazing angles do not hide themselves.  Default: no such bias.

        ``push (N,)`` (optional): per-point world push distances (see :meth:`push_distances`),
        replacing ``offset × scale``."""
        p = np.asarray(points, dtype=float)
        shp = p.shape[:-1]
        p = p.reshape(-1, 3)
        off = self.offset if offset is None else float(offset)
        vd = self.camera.view_dirs(p)
        if push is None:
            pp = p + (off * self.scale) * vd
        else:
            pp = p + np.broadcast_to(np.asarray(push, dtype=float).reshape(-1), (p.shape[0],))[:, None] * vd
        q = self.camera.project(pp)
        d = self.camera.depth(pp)
        if normals is not None and normal_bias > 0:
            n = np.asarray(normals, dtype=float).reshape(-1, 3)
            if n.shape[0] != p.shape[0]:
                raise RenderError(f"normals must match the points, got {n.shape[0]} normals for "
                                  f"{p.shape[0]} points.")
            c = np.abs(np.sum(n * vd, axis=1))
            c = np.where(np.isfinite(c), c, 1.0)
            c = np.clip(c, 0.0, 1.0)
            sn = np.sqrt(np.maximum(1.0 - c * c, 0.0))
            tan = np.minimum(sn / np.maximum(c, 1e-300), float(max_tan))
            px_world = max(self.mm_per_px) / self.camera.mm_per_world(p)
            d = d - float(normal_bias) * px_world * tan
        if self.slope > 0:
            # slope-scaled bias: where the map's depth changes fast across a pixel (grazing views,
            # silhouettes) a point on the surface may sit up to one pixel's depth change behind
            # the interpolated map; allow ``slope`` times the local depth range.
            z, zr = self.lookup(q, with_range=True)
            z = z + self.slope * zr
        else:
            z = self.lookup(q)
        res = d <= z                                  # inf background -> True
        res = np.where(np.isnan(z), self.outside, res)
        res &= d > 0
        res &= np.all(np.isfinite(p), axis=1)
        return res.reshape(shp)

    def __repr__(self):
        H, W = self.depth.shape
        return f"DepthMap({W}x{H}, offset={self.offset}, scale={self.scale:.4g})"


# ---------------------------------------------------------------------------- z-buffer
def rasterize(vertices, triangles, camera, shape, boundary=None, dilate=0.35, chunk=1 << 21,
              batch=2048):
    """Z-buffer ``(H, W)`` of triangles (``vertices (V, 3)`` world, ``triangles (T, 3)``).

    A vectorised scan-line rasteriser: every triangle's rows of pixel centres get the span of
    pixels its three edge functions accept (signed distances to the edges in pixels ``≥ 0``;
    the edges flagged in ``boundary (T, 3)`` (patch seams, see
    :class:`~textart_addon.core.geometry.tessellate.Mesh`) are pushed out by ``dilate`` pixels
    so independently tessellated neighbours leave no pin-holes).  Perspective-correct:
    ``1/depth`` is interpolated in screen space (``depth`` itself for ortho).  The fragments
    (at most ``chunk`` at a time) are reduced per pixel with ``np.minimum.at``.

    The triangles go through in batches of ``batch``: the per-triangle, per-row and
    per-fragment temporaries of a batch (a few MB) are freed and reused by the next one, where
    doing all at once touches ~40 MB of fresh memory at 1000² -- a page fault per 4 KiB, which
    cost more than the arithmetic.  The result does not depend on the batching."""
    H, W = shape
    buf = np.full(H * W, np.inf)
    T = np.asarray(triangles, dtype=np.int64)
    if len(T) == 0:
        return buf.reshape(H, W)
    vx = _raster_vertices(vertices, camera, shape)
    bnd = None if boundary is None else np.asarray(boundary, bool)
    for t0 in range(0, len(T), int(batch)):
        setup = _raster_setup(vx, T[t0:t0 + batch], None if bnd is None else bnd[t0:t0 + batch],
                              shape, dilate)
        if setup is None:
            continue
        rows = _raster_rows(setup)
        for sl in _chunks(rows["count"], chunk):
            pix, z = _raster_fragments(rows, sl, W)
            if not camera.is_ortho:
                np.maximum(z, 1e-300, out=z)
                np.divide(1.0, z, out=z)
            np.minimum.at(buf, pix, z)
    return buf.reshape(H, W)


def _raster_vertices(vertices, camera, shape):
    """Per vertex: pixel-centre coordinates ``x, y``, the interpolated value ``val`` (``1/depth``,
    ortho ``depth``) and ``fin`` (all finite and in front of the camera)."""
    H, W = shape
    V = np.asarray(vertices, dtype=float)
    w, h = camera.page_size
    XYW = camera.project_h(V)
    x = XYW[:, 0] / XYW[:, 2] * (W / w) - 0.5
    y = XYW[:, 1] / XYW[:, 2] * (H / h) - 0.5
    dep = camera.depth(V)
    val = dep if camera.is_ortho else 1.0 / np.where(dep > 0, dep, np.nan)
    fin = np.isfinite(x) & np.isfinite(y) & np.isfinite(val) & (dep > 0)
    return x, y, val, fin


def _raster_setup(vx, T, boundary, shape, dilate):
    """Per drawable triangle of ``T (n, 3)`` (``T'`` of them; ``vx``: :func:`_raster_vertices`):
    pixel bbox and the edge / depth planes.

    Returns None when nothing is drawn, else a dict: ``x0, x1, y0, y1 (T',)`` float bbox of
    pixel centres (whole numbers); ``ea, eb, ec`` three ``(T',)`` arrays each (one per edge,
    opposite corner k): the edge functions as signed pixel distances; ``grow`` (three ``(T',)``)
    the dilation of each edge; ``A, B, C (T',)`` the plane of the interpolated depth value
    (``1/depth``, ortho ``depth``) over pixel coordinates.  Per corner / edge the arrays are
    kept apart (contiguous: gathers and arithmetic on them are several times faster than on
    ``(T', 3)`` columns)."""
    H, W = shape
    x, y, val, fin = vx
    corners = [np.ascontiguousarray(T[:, k]) for k in range(3)]
    X = [x.take(t) for t in corners]
    Y = [y.take(t) for t in corners]
    ok = fin.take(corners[0]) & fin.take(corners[1]) & fin.take(corners[2])
    x0 = np.ceil(_min3(X) - dilate).clip(0, W)          # first pixel centre inside the bbox
    x1 = np.floor(_max3(X) + dilate).clip(-1, W - 1)
    y0 = np.ceil(_min3(Y) - dilate).clip(0, H)
    y1 = np.floor(_max3(Y) + dilate).clip(-1, H - 1)
    ok &= (x1 >= x0) & (y1 >= y0)
    (xa, xb, xc), (ya, yb, yc) = X, Y
    area = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)
    ok &= np.abs(area) > 1e-12
    if boundary is None:
        grow = [np.zeros(len(T))] * 3
    else:
        grow = [boundary[:, k] * float(dilate) for k in range(3)]
    Z = [val.take(t) for t in corners]
    if not ok.all():
        idx = np.flatnonzero(ok)
        if len(idx) == 0:
            return None
        xa, xb, xc, ya, yb, yc, area, x0, x1, y0, y1 = (
            v.take(idx) for v in (xa, xb, xc, ya, yb, yc, area, x0, x1, y0, y1))
        Z = [z.take(idx) for z in Z]
        grow = [g.take(idx) for g in grow]
    sgn = np.sign(area)
    absa = np.abs(area)
    inv = 1.0 / absa
    out = {"x0": x0, "x1": x1, "y0": y0, "y1": y1, "grow": grow, "ea": [], "eb": [], "ec": []}
    A = B = C = 0.0
    # edge function e_k(x, y) = a x + b y + c of the edge opposite corner k: barycentric
    for k, (px, py, qx, qy) in enumerate(((xb, yb, xc, yc), (xc, yc, xa, ya), (xa, ya, xb, yb))):
        dx, dy = qx - px, qy - py
        a = -dy
        c = -(a * px + dx * py)
        si = sgn * inv
        ak, bk, ck = a * si, dx * si, c * si
        A, B, C = A + ak * Z[k], B + bk * Z[k], C + ck * Z[k]
        dscale = absa / np.maximum(np.sqrt(dx * dx + dy * dy), 1e-300)   # to pixel distances
        out["ea"].append(ak * dscale)
        out["eb"].append(bk * dscale)
        out["ec"].append(ck * dscale)
    out.update(A=A, B=B, C=C)
    return out


def _raster_rows(s, eps=1e-7):
    """Pixel spans per (triangle, pixel row): ``y (R,)`` row, ``lo (R,)`` first column, ``count
    (R,)`` pixels, and the depth plane restricted to the row (``a (R,)`` slope in x, ``b (R,)``
    = ``B·y + C``: value ``a·x + b``).  A pixel centre is in when its signed distance to each
    edge is ``≥ −1e-9 − grow``: each edge is solved for x on the row, ``x ≥ p + q·y`` (or
    ``≤``; ``eps`` pixels of slack against rounding); a horizontal edge bounds the rows instead.
    A triangle has at most two edges of each kind (their x-coefficients' signs are exact and
    cannot all agree), so each row evaluates two lower and two upper bounds."""
    y0, y1 = s["y0"], s["y1"]
    lower, upper = [], []
    empty = np.zeros(y0.shape, bool)
    for ea, eb, ec, g in zip(s["ea"], s["eb"], s["ec"], s["grow"]):
        thr = -1e-9 - g - ec                       # ea x + eb y >= thr
        with np.errstate(divide="ignore", invalid="ignore"):
            p, q = thr / ea, -eb / ea
            yb = thr / eb
        flat = ea == 0                             # eb y >= thr: rows above / below a level
        if flat.any():
            y0 = np.maximum(y0, np.where(flat & (eb > 0), np.ceil(yb - eps), y0))
            y1 = np.minimum(y1, np.where(flat & (eb < 0), np.floor(yb + eps), y1))
            empty |= flat & (eb == 0) & (thr > 0)
        lower.append((ea > 0, p, q))
        upper.append((ea < 0, p, q))
    y1 = np.where(empty, y0 - 1, y1)
    lines = _two_lines(lower, -np.inf) + _two_lines(upper, np.inf)    # (p, q) x 4
    nrow = np.maximum(y1 - y0 + 1, 0).astype(np.int64)
    tri = np.repeat(np.arange(nrow.size), nrow)
    fy = np.arange(tri.size) - np.repeat(np.cumsum(nrow) - nrow - y0, nrow)
    (pa, qa), (pb, qb), (pc, qc), (pd, qd) = lines
    lo = np.maximum(np.maximum(s["x0"].take(tri), pa.take(tri) + qa.take(tri) * fy),
                    pb.take(tri) + qb.take(tri) * fy)
    hi = np.minimum(np.minimum(s["x1"].take(tri), pc.take(tri) + qc.take(tri) * fy),
                    pd.take(tri) + qd.take(tri) * fy)
    lo = np.ceil(lo - eps)
    count = np.floor(hi + eps) - lo + 1.0
    keep = np.flatnonzero(count > 0)
    tri, fy = tri.take(keep), fy.take(keep)
    return {"y": fy.astype(np.int64), "lo": lo.take(keep).astype(np.int64),
            "count": count.take(keep).astype(np.int64),
            "a": s["A"].take(tri), "b": s["B"].take(tri) * fy + s["C"].take(tri)}


def _two_lines(edges, pad):
    """The (at most two) edges of ``edges`` (three ``(use (T,), p (T,), q (T,))``) in use, as two
    lines ``(p, q)``; a missing one is ``(pad, 0)``: the first is edge 0 or else 1, the second
    edge 2 or else 1 when 0 and 1 are both in use."""
    (u0, p0, q0), (u1, p1, q1), (u2, p2, q2) = edges
    first = (np.where(u0, p0, np.where(u1, p1, pad)), np.where(u0, q0, np.where(u1, q1, 0.0)))
    both = u0 & u1
    second = (np.where(u2, p2, np.where(both, p1, pad)), np.where(u2, q2, np.where(both, q1, 0.0)))
    return [first, second]


# Reductions over the 3 corners of a triangle, kept as 3 arrays: numpy's ``axis=1`` reduce over
# 3 elements is several times slower (the same values, the same order).
def _min3(a):
    return np.minimum(np.minimum(a[0], a[1]), a[2])


def _max3(a):
    return np.maximum(np.maximum(a[0], a[1]), a[2])


def _chunks(count, chunk):
    """Slices of consecutive rows whose pixels add up to about ``chunk`` (at least one row)."""
    cum = np.cumsum(count)
    b, n = 0, count.size
    while b < n:
        base = cum[b - 1] if b > 0 else 0
        e = max(int(np.searchsorted(cum, base + chunk, side="right")), b + 1)
        yield slice(b, e)
        b = e


def _raster_fragments(rows, sl, W):
    """Fragments of the rows ``sl``: flat pixel indices and interpolated depth values (``1/depth``,
    ortho ``depth``)."""
    y, lo, cnt = rows["y"][sl], rows["lo"][sl], rows["count"][sl]
    start = np.cumsum(cnt) - cnt
    rid = np.zeros(int(start[-1] + cnt[-1]) if cnt.size else 0, dtype=np.intp)   # row of each fragment:
    rid[start[1:]] = 1                      # counts are > 0, so the starts are distinct
    np.cumsum(rid, out=rid)
    # in place: the fragment-sized temporaries are what this costs, in memory traffic and
    # first-touch page faults
    px = np.arange(rid.size)
    px -= (start - lo).take(rid)                    # the pixel column
    z = rows["a"][sl].take(rid)
    z *= px
    z += rows["b"][sl].take(rid)
    pix = (y * W).take(rid)
    pix += px
    return pix, z


def zbuffer(surfaces, camera, resolution=1000, offset=DEFAULT_OFFSET, tol_px=0.25, mesh=None,
            interpolation="bilinear", outside=False):
    """:class:`DepthMap` of the surfaces by the numpy z-buffer (``resolution``: pixels of the
    larger page side, or ``(W, H)``).  ``mesh``: a ready :class:`Mesh` (reused across calls)."""
    shape = map_shape(camera.page_size, resolution)
    if mesh is None:
        mesh = tessellate(surfaces, camera, resolution=max(shape), tol_px=tol_px)
    depth = rasterize(mesh.vertices, mesh.triangles, camera, shape, boundary=mesh.boundary)
    scale = _model_size(mesh.vertices)
    dm = DepthMap(depth, camera, offset=offset, scale=scale, interpolation=interpolation,
                  outside=outside, copy=False)
    dm.mesh = mesh
    return dm


def _model_size(V):
    if len(V) == 0:
        return 1.0
    s = float(np.linalg.norm(col_max(V) - col_min(V)))
    return s if s > 0 else 1.0


# ---------------------------------------------------------------------------- ray casting
def raycast_visible(surfaces, camera, points, offset=DEFAULT_OFFSET, mesh=None, tol_px=0.1,
                    resolution=2000, scale=None, chunk=1 << 20):
    """Exact visibility ``bool (N,)`` of ``points (N, 3)`` against the tessellation of the
    surfaces: a point (pushed toward the viewer by ``offset × scale``, ``scale`` = model size)
    is hidden when the ray from it to the eye (ortho: along ``-forward``) hits a triangle.

    Every such ray projects to a single page point, so candidate triangles come from a uniform
    page-space grid (triangles binned by projected bbox); the hits are exact Möller–Trumbore
    tests in world space, vectorised over (point, triangle) pairs."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    N = len(p)
    if mesh is None:
        mesh = tessellate(surfaces, camera, resolution=resolution, tol_px=tol_px)
    if scale is None:
        scale = _model_size(mesh.vertices)
    pp = p + (float(offset) * scale) * camera.view_dirs(p)
    hidden = ~np.all(np.isfinite(p), axis=1) | (camera.depth(pp) <= 0)
    if N == 0:
        return np.zeros(0, bool)
    V = mesh.vertices
    Tr = mesh.triangles
    Vc = V[Tr]                                           # (T, 3, 3)
    dep = camera.depth(V)
    tq = camera.project(np.where(dep[:, None] > 0, V, np.nan))[Tr]     # (T, 3, 2)
    okt = np.all(np.isfinite(tq), axis=(1, 2))
    tq, Vc = tq[okt], Vc[okt]
    q = camera.project(pp)
    live = ~hidden & np.all(np.isfinite(q), axis=1)
    if not np.any(live) or len(Vc) == 0:
        return ~hidden
    lo = q[live].min(0)
    hi = q[live].max(0)
    tlo, thi = tq.min(1), tq.max(1)
    # keep triangles overlapping the points' box
    ov = np.all(thi >= lo, axis=1) & np.all(tlo <= hi, axis=1)
    tq, Vc, tlo, thi = tq[ov], Vc[ov], tlo[ov], thi[ov]
    if len(Vc) == 0:
        return ~hidden
    ext = np.maximum(hi - lo, 1e-9)
    med = float(np.median(np.max(thi - tlo, axis=1)))
    cell = max(med, float(ext.max()) / 1024, 1e-9)
    G = np.maximum(1, np.ceil(ext / cell).astype(np.int64) + 1)
    c0 = np.clip(np.floor((tlo - lo) / cell).astype(np.int64), 0, G - 1)
    c1 = np.clip(np.floor((thi - lo) / cell).astype(np.int64), 0, G - 1)
    nx = c1[:, 0] - c0[:, 0] + 1
    ny = c1[:, 1] - c0[:, 1] + 1
    cnt = nx * ny
    tri_rep = np.repeat(np.arange(len(Vc)), cnt)
    start = np.cumsum(cnt) - cnt
    local = np.arange(len(tri_rep)) - np.repeat(start, cnt)
    cx = c0[tri_rep, 0] + local % nx[tri_rep]
    cy = c0[tri_rep, 1] + local // nx[tri_rep]
    cid = cy * G[0] + cx
    order = np.argsort(cid, kind="stable")
    cell_tris = tri_rep[order]
    cell_start = np.searchsorted(cid[order], np.arange(G[0] * G[1] + 1))
    li = np.flatnonzero(live)
    pc = np.clip(np.floor((q[li] - lo) / cell).astype(np.int64), 0, G - 1)
    pcid = pc[:, 1] * G[0] + pc[:, 0]
    n_c = cell_start[pcid + 1] - cell_start[pcid]
    v0 = Vc[:, 0]
    e1 = Vc[:, 1] - v0
    e2 = Vc[:, 2] - v0
    eps_t = 1e-9 * scale
    hit_any = np.zeros(len(li), bool)
    # process points in chunks so the pair arrays stay bounded
    csum = np.cumsum(n_c)
    b = 0
    while b < len(li):
        base = csum[b - 1] if b > 0 else 0
        e = int(np.searchsorted(csum, base + chunk, side="right"))
        e = max(e, b + 1)
        sl = slice(b, e)
        nn = n_c[sl]
        pid = np.repeat(np.arange(b, e), nn)
        st = np.repeat(cell_start[pcid[sl]], nn)
        loc = np.arange(len(pid)) - np.repeat(np.cumsum(nn) - nn, nn)
        tid = cell_tris[st + loc]
        o = pp[li[pid]]
        if camera.is_ortho:
            dvec = np.broadcast_to(-camera.forward, o.shape)
            tmax = np.inf
        else:
            dv = camera.eye - o
            tmax = np.linalg.norm(dv, axis=1)
            dvec = dv / np.maximum(tmax, 1e-300)[:, None]
        E1, E2 = e1[tid], e2[tid]
        pv = np.cross(dvec, E2)
        det = np.einsum("ij,ij->i", E1, pv)
        okd = np.abs(det) > 1e-300
        invd = 1.0 / np.where(okd, det, 1.0)
        tv = o - v0[tid]
        uu = np.einsum("ij,ij->i", tv, pv) * invd
        qv = np.cross(tv, E1)
        vv = np.einsum("ij,ij->i", dvec, qv) * invd
        tt = np.einsum("ij,ij->i", E2, qv) * invd
        hit = okd & (uu >= 0) & (vv >= 0) & (uu + vv <= 1) & (tt > eps_t) & (tt < tmax)
        if np.any(hit):
            hit_any[np.unique(pid[hit])] = True
        b = e
    hidden[li[hit_any]] = True
    return ~hidden


def view_cosines(camera, points, normals):
    """``normal · (direction to viewer)`` ``(N,)``: > 0 front-facing, < 0 back-facing, ~0 silhouette."""
    return camera.facing(points, normals)


__all__ = ["DepthMap", "zbuffer", "rasterize", "raycast_visible", "view_cosines", "map_shape",
           "BACKGROUND", "DEFAULT_OFFSET"]
