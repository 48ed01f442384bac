"""Cast shadows through Blender's own scene: BVH ray casts toward the light.

:class:`BlenderShadowCaster` has the interface the core shaders call (``ShadingParams.shadows``,
see :mod:`textart_addon.core.scene.shadow`): ``lit(light, points, normals) -> (N,)`` lit
fractions.  Its occluders are the *evaluated* meshes (modifiers applied) of every object that is
visible in the render and casts shadows (``Object.visible_shadow``; TextArt's own result objects
are left out), in world space, in one ``mathutils.bvhtree.BVHTree``.

A sample is lit from a light when the ray from it toward the light (a directional light's
direction, or up to a point light's position) meets no triangle.  The ray starts a little off
the surface — ``bias`` × ¼ of the median triangle edge along the normal (on the light's side)
and along the ray — because the exact NURBS point and Blender's tessellation of it differ by the
chord error (which is far below a quarter edge for any tessellation that looks smooth).
``softness`` > 0: the core's filtered penumbra, done with rays: ``samples`` parallel rays from a
Vogel disc of radius ``softness`` × model size across the light direction, moved onto the
sample's tangent plane, and the lit fraction is the share of rays that escape.
"""
from __future__ import annotations

import time

import numpy as np

from ..core.options import ShadowOptions
from ..core.scene.shadow import _taps

__all__ = ["BlenderShadowCaster", "shadow_objects", "light_casts_shadows", "caster_for",
           "caster_for_settings"]

GEOMETRY_TYPES = ('MESH', 'SURFACE', 'CURVE', 'META', 'FONT')
RESULT_TAG = "textart_source"           # blender/output.py tags every result object with it


def _visible(obj, view_layer=None):
    try:
        vis = obj.visible_get(view_layer=view_layer) if view_layer is not None else obj.visible_get()
    except (RuntimeError, TypeError):
        vis = not obj.hide_get()
    return vis and not obj.hide_render


def shadow_objects(context, view_layer=None):
    """Objects whose geometry casts shadows: visible, rendered, ``visible_shadow`` on, not a
    TextArt result."""
    bscene = context.scene
    vl = view_layer or getattr(context, "view_layer", None)
    return [o for o in bscene.objects if o.type in GEOMETRY_TYPES and _visible(o, vl)
            and getattr(o, "visible_shadow", True) and RESULT_TAG not in o.keys()]


def light_casts_shadows(bscene, light_name=None, view_layer=None):
    """Whether the scene's light (``light_name``, default its first visible light) casts
    shadows (``Light.use_shadow``); False when there is no light."""
    obj = bscene.objects.get(light_name) if light_name else None
    if obj is None:
        obj = next((o for o in bscene.objects if o.type == 'LIGHT' and _visible(o, view_layer)), None)
    if obj is None or obj.type != 'LIGHT':
        return False
    return bool(getattr(obj.data, "use_shadow", True))


def _world_triangles(context, objects):
    """``(vertices (V, 3), triangles (T, 3))`` world space of the evaluated meshes."""
    depsgraph = context.evaluated_depsgraph_get()
    Vs, Ts, base = [], [], 0
    for obj in objects:
        ev = obj.evaluated_get(depsgraph)
        try:
            me = ev.to_mesh()
        except RuntimeError:
            continue
        if me is None:
            continue
        try:
            me.calc_loop_triangles()
            n, t = len(me.vertices), len(me.loop_triangles)
            if n and t:
                co = np.empty(n * 3)
                me.vertices.foreach_get("co", co)
                tri = np.empty(t * 3, dtype=np.int64)
                me.loop_triangles.foreach_get("vertices", tri)
                M = np.array(ev.matrix_world, dtype=float)
                Vs.append(co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3])
                Ts.append(tri.reshape(-1, 3) + base)
                base += n
        finally:
            ev.to_mesh_clear()
    if not Ts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(Vs), np.concatenate(Ts)


class BlenderShadowCaster:
    """Shadow test by ray casts over Blender's evaluated scene (see module docstring).
    ``objects``: the occluders (default :func:`shadow_objects`)."""

    def __init__(self, context, objects=None, options=None):
        from mathutils.bvhtree import BVHTree
        t0 = time.perf_counter()
        self.options = options or ShadowOptions(enabled=True)
        objs = shadow_objects(context) if objects is None else list(objects)
        self.object_names = [o.name for o in objs]
        V, T = _world_triangles(context, objs)
        self.n_triangles = len(T)
        self.tree = None
        if len(T):
            self.tree = BVHTree.FromPolygons(V.tolist(), T.tolist(), all_triangles=True)
            e = np.linalg.norm(V[T[:, 1]] - V[T[:, 0]], axis=1)
            self.edge = float(np.median(e[e > 0])) if np.any(e > 0) else 0.0
            self.size = float(np.linalg.norm(V.max(0) - V.min(0))) or 1.0
        else:
            self.edge, self.size = 0.0, 1.0
        self.rays = 0
        self.seconds = time.perf_counter() - t0

    def lit(self, light, points, normals):
        """Lit fraction ``(N,)`` of samples ``points, normals (N, 3)`` from ``light``."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        N = np.asarray(normals, dtype=float).reshape(-1, 3)
        out = np.ones(len(P))
        kind = getattr(light, "kind", "directional")
        if self.tree is None or len(P) == 0 or kind not in ("directional", "point"):
            return out
        t0 = time.perf_counter()
        D = light.directions(P)                                  # (N, 3) toward the light
        dist = (np.linalg.norm(np.asarray(light.position)[None] - P, axis=1) if kind == "point"
                else np.full(len(P), np.inf))
        nl = np.sum(N * D, axis=1)
        Nl = N * np.where(nl < 0, -1.0, 1.0)[:, None]            # the side facing the light
        push = self.options.bias * 0.25 * self.edge + 1e-6 * self.size
        O = P + push * (Nl + D)
        r = self.options.softness * self.size                    # world units
        taps = _taps(self.options.samples, 1.0) * r if r > 0 else np.zeros((1, 2))
        frac = np.zeros(len(P))
        for ox, oy in taps:
            Q = O if (ox == 0 and oy == 0) else O + self._on_tangent_plane(D, Nl, ox, oy)
            frac += self._escape(Q, D, dist - push)
        out = frac / len(taps)
        self.rays += len(P) * len(taps)
        self.seconds += time.perf_counter() - t0
        return out

    @staticmethod
    def _on_tangent_plane(D, N, ox, oy):
        """Offsets ``(N, 3)``: ``(ox, oy)`` across the ray direction, slid along the ray onto the
        sample's tangent plane (clamped at grazing angles)."""
        a = np.where(np.abs(D[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
        e1 = np.cross(D, a)
        e1 /= np.linalg.norm(e1, axis=1)[:, None]
        e2 = np.cross(D, e1)
        o = ox * e1 + oy * e2
        nd = np.maximum(np.sum(N * D, axis=1), 0.05)          # N faces the light: nd >= 0
        s = -np.sum(N * o, axis=1) / nd
        return o + s[:, None] * D

    def _escape(self, O, D, dist):
        """``(N,)`` 1.0 where the ray from ``O`` along ``D`` meets nothing within ``dist``."""
        from mathutils import Vector
        cast = self.tree.ray_cast
        res = np.ones(len(O))
        for k in range(len(O)):
            if not np.all(np.isfinite(O[k])):
                continue
            d = float(dist[k])
            hit = cast(Vector(O[k]), Vector(D[k])) if not np.isfinite(d) else \
                cast(Vector(O[k]), Vector(D[k]), max(d, 0.0))
            if hit[0] is not None:
                res[k] = 0.0
        return res

    def stats(self):
        o = self.options
        return {"method": "bvh", "objects": len(self.object_names), "triangles": self.n_triangles,
                "rays": self.rays, "softness": o.softness, "bias": o.bias, "seconds": self.seconds}

    def __repr__(self):
        return f"BlenderShadowCaster({len(self.object_names)} objects, {self.n_triangles} triangles)"


def caster_for(context, options):
    """A :class:`BlenderShadowCaster` of the current scene when ``options.enabled``, else None
    (a scene where nothing casts shadows gives a caster that lights everything)."""
    if options is None or not options.enabled:
        return None
    return BlenderShadowCaster(context, options=options)


def caster_for_settings(context, settings, scene):
    """The panel's shadows (``settings.shadows``, ``settings.shadow_softness``) for the core
    ``scene`` built from the Blender scene: a caster when they are on and the light used
    (``scene.meta['light_object']``) casts shadows, else None."""
    if not getattr(settings, "shadows", False):
        return None
    if not light_casts_shadows(context.scene, scene.meta.get("light_object"),
                               getattr(context, "view_layer", None)):
        return None
    opts = ShadowOptions(enabled=True, softness=float(getattr(settings, "shadow_softness", 0.0)))
    return caster_for(context, opts)
