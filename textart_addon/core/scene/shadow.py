"""Cast shadows: shadow maps (the core numpy z-buffer rendered from each light) and exact ray casts.

A surface sample is in shadow from a light when the surfaces hide the light from it.  The shaders
(:mod:`.shading`) multiply each light's diffuse and specular terms by the *lit fraction* of the
sample, so in full shadow only the ambient term of the paper's δ is left (paper 001, Eqs. 1-2
with the light's part removed) and hatching gets denser / text bolder there.

Shadow maps (:class:`ShadowMap`):

* directional light: one orthographic z-buffer looking along ``-L``, fitted to the projected
  control points of every surface (their convex hull holds the surfaces);
* point light: one perspective z-buffer from the light when every control point lies within 60°
  of one direction (and the light is outside the model's box), otherwise a cube of six 90° maps.

Bias (no self-shadow acne on curved surfaces): every texel a sample compares with is compared
with the depth of the sample's own **tangent plane** along that texel's ray (a receiver-plane,
slope-scaled bias computed exactly from the normal: a plane never shadows itself, however
grazing), plus a constant ``bias`` × texel world size that absorbs the chord error of the
tessellation and the curvature of concave receivers.  Samples whose tangent plane contains the
ray (grazing, ``|cos| < 0.02``) compare with their own depth.

Softness (penumbra): the comparison is percentage-closer filtered (PCF) — each tap compares with
its four texels and weighs the results bilinearly, so even a hard shadow (``softness`` 0) has a
one-texel smooth edge instead of a ragged one; ``softness`` > 0 spreads ``samples`` taps over a
disc (Vogel spiral) whose radius is ``softness`` × model size, the penumbra of an area light of
that apparent size at a unit distance (a *filtered map*: constant width, no contact hardening).

:func:`raycast_lit` is the exact reference: Möller–Trumbore ray casts from the samples toward the
light over a fine tessellation (:func:`~.visibility.raycast_visible` through a light camera).
"""
from __future__ import annotations

import math
import time
import numpy as np

from ..errors import InputError, RenderError
from ..options.models import ShadowOptions      # the options model (fields, bounds, help)
from ..geometry.tessellate import tessellate
from .camera import Camera
from .visibility import map_shape, rasterize, raycast_visible

__all__ = ["ShadowOptions", "ShadowMap", "ShadowCaster", "cast_shadows", "raycast_lit",
           "light_cameras", "light_key"]

_GRAZING = 0.02          # |cos(normal, ray)| below which the tangent plane is not used
_CUBE_HALF_ANGLE = 60.0  # a single perspective map when everything is within this of one axis


def light_key(light):
    """Hashable identity of a light's geometry (kind + direction or position)."""
    kind = getattr(light, "kind", "directional")
    if kind == "directional":
        d = np.asarray(light.direction, dtype=float)
        return ("directional",) + tuple(np.round(d / np.linalg.norm(d), 12))
    if kind == "point":
        return ("point",) + tuple(np.round(np.asarray(light.position, dtype=float), 12))
    return (kind,)


# ---------------------------------------------------------------------------- light cameras
def _control_points(surfaces):
    """``(N, 3)`` points whose convex hull holds every surface (NURBS control points, mesh
    vertices)."""
    pts = []
    for s in surfaces:
        own = getattr(s, "tessellation", None)          # a mesh surface: its own vertices
        P = np.asarray(own()[0] if own is not None else s.points, dtype=float).reshape(-1, 3)
        pts.append(P[np.all(np.isfinite(P), axis=1)])
    P = np.concatenate(pts) if pts else np.zeros((0, 3))
    if len(P) == 0:
        raise RenderError("no surfaces to cast shadows.")
    return P


def _perp(d):
    a = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = a - np.dot(a, d) * d
    return u / np.linalg.norm(u)


def _ortho_camera(P, L):
    """Orthographic camera looking along ``-L`` whose page holds the projection of ``P (N, 3)``."""
    f = -L
    up = _perp(f)
    right = np.cross(f, up)
    a, b = P @ right, P @ up
    (a0, a1), (b0, b1) = (a.min(), a.max()), (b.min(), b.max())
    ext = max(a1 - a0, b1 - b0, 1e-9)
    a0, a1, b0, b1 = a0 - 0.01 * ext, a1 + 0.01 * ext, b0 - 0.01 * ext, b1 + 0.01 * ext
    wa, wb = max(a1 - a0, 1e-3 * ext), max(b1 - b0, 1e-3 * ext)
    c = P.mean(axis=0)
    depth_c = P @ f
    target = right * (0.5 * (a0 + a1)) + up * (0.5 * (b0 + b1)) + f * float(np.dot(c, f))
    back = float(np.dot(c, f) - depth_c.min()) + 0.05 * ext + 1e-9
    eye = target - f * (back + ext)
    k = 100.0 / max(wa, wb)
    return Camera.look_at(eye, target, up=up, ortho_scale=max(wa, wb), page=(wa * k, wb * k))


def _face_camera(pos, d, fov_deg):
    return Camera.look_at(pos, pos + d, up=_perp(d), fov_deg=fov_deg, page=(100.0, 100.0))


def light_cameras(surfaces, light, resolution=1024):
    """The shadow-map cameras of ``light``: ``[(camera, axis or None)]`` — one orthographic camera
    (directional), one perspective camera or six cube faces (``axis`` = unit face direction)."""
    P = _control_points(surfaces)
    kind = getattr(light, "kind", "directional")
    if kind == "directional":
        L = np.asarray(light.direction, dtype=float)
        return [(_ortho_camera(P, L / np.linalg.norm(L)), None)]
    if kind != "point":
        return []
    pos = np.asarray(light.position, dtype=float)
    D = P - pos
    n = np.linalg.norm(D, axis=1)
    D = D[n > 0] / n[n > 0, None]
    lo, hi = P.min(0), P.max(0)
    inside = np.all(pos >= lo) and np.all(pos <= hi)
    if len(D) and not inside:
        m = D.mean(axis=0)
        if np.linalg.norm(m) > 1e-9:
            m /= np.linalg.norm(m)
            half = math.degrees(math.acos(float(np.clip((D @ m).min(), -1, 1))))
            if half < _CUBE_HALF_ANGLE:
                # sides of the square page: tan(half) needs a fov of 2 half (plus a margin)
                return [(_face_camera(pos, m, min(2.0 * half * 1.04 + 1.0, 150.0)), None)]
    margin = 2.0 * math.degrees(math.atan(1.0 + 4.0 / resolution))    # 4 texels of overlap
    axes = [np.eye(3)[i] * s for i in range(3) for s in (1.0, -1.0)]
    return [(_face_camera(pos, a, margin), a) for a in axes]


# ---------------------------------------------------------------------------- one map
class _View:
    """One shadow-map camera and its depth image ``(H, W)`` (``inf`` = nothing)."""

    def __init__(self, camera, depth, axis=None):
        self.camera, self.depth, self.axis = camera, depth, axis
        H, W = depth.shape
        w, h = camera.page_size
        self.sx, self.sy = w / W, h / H
        pm, dr = camera.page_matrix, camera.depth_row
        if camera.is_ortho:
            M = np.stack([pm[0, :3], pm[1, :3], dr[:3]])
            off = np.array([pm[0, 3], pm[1, 3], dr[3]])
        else:
            M, off = pm[:, :3], pm[:, 3]
        self.G = np.linalg.inv(M)              # world = G @ (...) + g0 (see _plane_depth)
        self.g0 = -self.G @ off

    def _plane_depth(self, nP, a, b, c, X, Y, d_p, ok):
        """Depth ``(N, K)`` of each sample's tangent plane along the rays of page points X, Y."""
        if self.camera.is_ortho:        # world = G [X, Y, t] + g0
            t = (nP[:, None] - a[:, None] * X - b[:, None] * Y) / np.where(ok, c, 1.0)[:, None]
        else:                           # world = t G [X, Y, 1] + g0
            den = a[:, None] * X + b[:, None] * Y + c[:, None]
            ok2 = ok[:, None] & (np.abs(den) > 1e-300)
            t = np.where(ok2, nP[:, None] / np.where(ok2, den, 1.0), d_p[:, None])
        return np.where(ok[:, None], t, d_p[:, None])

    def lit(self, P, N, bias_px, taps_px):
        """Lit fraction ``(n,)`` in [0, 1] of samples ``P, N (n, 3)``; ``taps_px (K, 2)`` PCF
        offsets in texels; ``bias_px`` constant bias in texels."""
        cam, Z = self.camera, self.depth
        H, W = Z.shape
        q = cam.project(P)
        d_p = cam.depth(P)
        px_world = max(self.sx, self.sy) / np.maximum(cam.mm_per_world(P), 1e-300)
        bias = bias_px * px_world
        # tangent plane n.(x - P) = 0 in the camera's (X, Y, t) parameters
        Gn = N @ self.G                                      # (n, 3): n . G[:, k]
        a, b, c = Gn[:, 0], Gn[:, 1], Gn[:, 2]
        nP = np.sum(N * (P - self.g0[None]), axis=1)
        ray = self.camera.view_dirs(P)
        ok = np.abs(np.sum(N * ray, axis=1)) > _GRAZING
        if not cam.is_ortho:
            ok &= d_p > 0
        cx = q[:, 0] / self.sx - 0.5
        cy = q[:, 1] / self.sy - 0.5
        out = np.zeros(len(P))
        for ox, oy in taps_px:
            x, y = cx + ox, cy + oy
            j0, i0 = np.floor(x), np.floor(y)
            fx, fy = x - j0, y - i0
            for di, dj, w in ((0, 0, (1 - fx) * (1 - fy)), (0, 1, fx * (1 - fy)),
                              (1, 0, (1 - fx) * fy), (1, 1, fx * fy)):
                jj, ii = j0 + dj, i0 + di
                inside = (jj >= 0) & (jj < W) & (ii >= 0) & (ii < H) & np.isfinite(jj) & np.isfinite(ii)
                ji = np.where(inside, jj, 0).astype(np.int64)
                ij = np.where(inside, ii, 0).astype(np.int64)
                z = np.where(inside, Z[ij, ji], np.inf)
                X = ((ji + 0.5) * self.sx)[:, None]
                Y = ((ij + 0.5) * self.sy)[:, None]
                t = self._plane_depth(nP, a, b, c, X, Y, d_p, ok)[:, 0]
                out += w * (z + bias >= t)
        out /= len(taps_px)
        out = np.where(np.all(np.isfinite(P), axis=1), out, 1.0)
        if not cam.is_ortho:
            out = np.where(d_p > 0, out, 1.0)
        return np.clip(out, 0.0, 1.0)


def _taps(samples, radius_px):
    """``(K, 2)`` PCF offsets: the centre only, or a Vogel (golden-angle) disc of ``radius_px``."""
    if radius_px <= 0.5 or samples <= 1:
        return np.zeros((1, 2))
    k = np.arange(samples)
    r = radius_px * np.sqrt((k + 0.5) / samples)
    a = k * math.pi * (3.0 - math.sqrt(5.0))
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


class ShadowMap:
    """Shadow map(s) of one light over ``surfaces``; :meth:`lit` gives lit fractions."""

    def __init__(self, surfaces, light, options=None, size=None):
        o = options or ShadowOptions(enabled=True)
        self.light, self.options = light, o
        t0 = time.perf_counter()
        P = _control_points(surfaces)
        self.size = float(size) if size else float(np.linalg.norm(P.max(0) - P.min(0))) or 1.0
        self.views = []
        cams = light_cameras(surfaces, light, o.resolution)
        shared = None
        for cam, axis in cams:
            shape = map_shape(cam.page_size, o.resolution)
            if axis is None:
                # chord error <= 1 texel (below the bias), edges <= 24 texels: the map
                # costs about as much as the tessellation's fixed per-surface work
                mesh = tessellate(surfaces, cam, resolution=max(shape), tol_px=1.0,
                                  max_edge_px=24.0)
            else:         # cube faces: one world-space tessellation for all six
                if shared is None:
                    d = np.linalg.norm(P - np.asarray(light.position)[None], axis=1)
                    px = 2.0 * float(np.median(d)) / o.resolution
                    shared = tessellate(surfaces, None, tol=1.0 * max(px, 1e-9 * self.size))
                mesh = shared
            with np.errstate(divide="ignore", invalid="ignore"):   # vertices on a face's eye plane
                depth = rasterize(mesh.vertices, mesh.triangles, cam, shape, boundary=mesh.boundary)
            self.views.append(_View(cam, depth, axis))
        self.seconds = time.perf_counter() - t0

    def lit(self, points, normals):
        """Lit fraction ``(N,)`` in [0, 1] of samples ``points, normals (N, 3)`` (1 = lit)."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        N = np.asarray(normals, dtype=float).reshape(-1, 3)
        out = np.ones(len(P))
        if not self.views or len(P) == 0:
            return out
        o = self.options
        for k, v in enumerate(self.views):
            if v.axis is None:
                sel = np.arange(len(P))
            else:
                D = P - np.asarray(self.light.position)[None]
                face = np.argmax(np.abs(D), axis=1) * 2 + (np.take_along_axis(
                    D, np.argmax(np.abs(D), axis=1)[:, None], 1)[:, 0] < 0)
                sel = np.flatnonzero(face == k)
            if sel.size == 0:
                continue
            px_world = max(v.sx, v.sy) / np.maximum(v.camera.mm_per_world(P[sel]), 1e-300)
            r_px = o.softness * self.size / float(np.median(px_world))
            out[sel] = v.lit(P[sel], N[sel], o.bias, _taps(o.samples, r_px))
        return out


class ShadowCaster:
    """The occluders of a scene (``surfaces``) and one lazily built :class:`ShadowMap` per light.

    ``lit(light, points, normals) -> (N,)`` is what :mod:`.shading` calls (``ShadingParams.shadows``);
    lights added later (the distance shader's point light, hatching's ``point_light``) get their
    own maps on first use.  ``seconds`` = time spent building maps."""

    def __init__(self, surfaces, options=None):
        self.surfaces = list(surfaces)
        if not self.surfaces:
            raise RenderError("no surfaces to cast shadows.")
        self.options = options or ShadowOptions(enabled=True)
        self.maps = {}

    def map_for(self, light):
        key = light_key(light)
        if key not in self.maps:
            self.maps[key] = ShadowMap(self.surfaces, light, self.options)
        return self.maps[key]

    def lit(self, light, points, normals):
        if getattr(light, "kind", "directional") not in ("directional", "point"):
            return np.ones(np.asarray(points).reshape(-1, 3).shape[0])
        return self.map_for(light).lit(points, normals)

    @property
    def seconds(self):
        return float(sum(m.seconds for m in self.maps.values()))

    def stats(self):
        """``{'maps', 'views', 'resolution', 'softness', 'bias', 'seconds'}`` for --stats."""
        o = self.options
        return {"maps": len(self.maps), "views": int(sum(len(m.views) for m in self.maps.values())),
                "resolution": o.resolution, "softness": o.softness, "bias": o.bias,
                "seconds": self.seconds}

    def __repr__(self):
        o = self.options
        return (f"ShadowCaster({len(self.surfaces)} surfaces, resolution={o.resolution}, "
                f"softness={o.softness}, bias={o.bias})")


def cast_shadows(surfaces, options=None):
    """A :class:`ShadowCaster` for ``surfaces`` (a list, or a Scene) when ``options`` (a
    :class:`ShadowOptions`, True, or None/False) enables shadows, else None."""
    if options is None or options is False:
        return None
    if options is True:
        options = ShadowOptions(enabled=True)
    if not isinstance(options, ShadowOptions):
        raise InputError(f"shadows must be True/False or ShadowOptions, got {type(options).__name__}.")
    if not options.enabled:
        return None
    surfaces = getattr(surfaces, "surfaces", surfaces)
    return ShadowCaster(surfaces, options)


# ---------------------------------------------------------------------------- exact reference
def raycast_lit(surfaces, light, points, offset=1e-3, resolution=2000, tol_px=0.1):
    """Exact test ``bool (N,)``: True where the ray from the point toward ``light`` meets no
    triangle of a fine tessellation of ``surfaces`` (points pushed ``offset`` × model size toward
    the light first)."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    out = np.ones(len(P), bool)
    cams = light_cameras(surfaces, light, resolution)
    mesh = None
    if cams and cams[0][1] is not None:          # cube faces: one world-space tessellation
        C = _control_points(surfaces)
        d = np.linalg.norm(C - np.asarray(light.position)[None], axis=1)
        mesh = tessellate(surfaces, None, tol=tol_px * 2.0 * float(np.median(d)) / resolution)
    for k, (cam, axis) in enumerate(cams):
        if axis is None:
            sel = np.arange(len(P))
        else:
            D = P - np.asarray(light.position)[None]
            m = np.argmax(np.abs(D), axis=1)
            face = m * 2 + (np.take_along_axis(D, m[:, None], 1)[:, 0] < 0)
            sel = np.flatnonzero(face == k)
        if sel.size:
            with np.errstate(divide="ignore", invalid="ignore"):   # vertices on a face's eye plane
                out[sel] = raycast_visible(surfaces, cam, P[sel], offset=offset, mesh=mesh,
                                           resolution=resolution, tol_px=tol_px)
    return out
