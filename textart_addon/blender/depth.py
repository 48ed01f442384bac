"""Depth maps from Blender for TextArt's visibility test.

Three ways, best first:

* :func:`cycles_depth` — a one-sample Cycles render of the Z pass (background mode safe). The
  compositor routes Render Layers ``Depth`` to the group output; the frame is written as a
  single-layer 32-bit OpenEXR in a temporary directory and read back with
  ``bpy.data.images.load``. Every render / scene setting touched is restored afterwards.
* :func:`bvh_depth` — ray casts against a ``mathutils.bvhtree.BVHTree`` of the evaluated meshes.
* ``None`` — let the core build its numpy z-buffer.

Both return a :class:`DepthImage` (planar camera depth, row 0 = bottom row, background = inf);
:func:`to_depth_map` turns it into the core ``DepthMap`` of a core camera.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass

import numpy as np

from ..core.errors import RenderError

__all__ = ["DepthImage", "depth_resolution", "cycles_depth", "bvh_depth", "to_depth_map",
           "depth_map_for", "pixel_rays"]

BACKGROUND = 1e10          # Cycles' Z value where nothing is hit


@dataclass
class DepthImage:
    """``depth (H, W)``: distance along the camera's viewing axis of the first hit through each
    pixel centre, ``inf`` where nothing is hit. Row 0 is the bottom row of the picture.
    ``clip`` is Blender's world -> clip matrix of the render, ``cam_to_world`` the camera's
    ``matrix_world`` (4x4, normalised), ``ortho`` whether the camera is orthographic."""
    depth: np.ndarray
    clip: np.ndarray
    cam_to_world: np.ndarray
    ortho: bool

    @property
    def shape(self):
        return self.depth.shape

    def world_points(self, rows=None, cols=None):
        """World positions of the hits at pixel ``(rows, cols)`` (all pixels when None);
        NaN where nothing is hit. Returns ``(..., 3)``."""
        H, W = self.depth.shape
        if rows is None:
            rows, cols = np.mgrid[0:H, 0:W]
        rows = np.asarray(rows)
        cols = np.asarray(cols)
        z = self.depth[rows, cols]
        o, d = pixel_rays(self, rows, cols)
        with np.errstate(invalid="ignore"):
            # d is scaled so that one unit along d advances one unit along the view axis
            p = o + d * z[..., None]
        p[~np.isfinite(z)] = np.nan
        return p


def pixel_rays(img, rows, cols):
    """World-space ray origins and directions through pixel centres ``(rows, cols)``; the
    direction is scaled to unit length along the camera's viewing axis."""
    H, W = img.depth.shape
    x = (np.asarray(cols, dtype=float) + 0.5) / W * 2.0 - 1.0
    y = (np.asarray(rows, dtype=float) + 0.5) / H * 2.0 - 1.0
    C = img.cam_to_world
    view_to_clip = img.clip @ C                 # projection only
    inv = np.linalg.inv(view_to_clip)

    def unproject(zn):
        q = np.stack([x, y, np.full_like(x, zn), np.ones_like(x)], axis=-1) @ inv.T
        return q[..., :3] / q[..., 3:4]
    a, b = unproject(-0.5), unproject(0.5)      # two view-space points on the pixel's ray
    if img.ortho:
        origin_v = a.copy()
        origin_v[..., 2] = 0.0                  # on the camera plane
        dir_v = np.broadcast_to(np.array([0.0, 0.0, -1.0]), a.shape)
    else:
        origin_v = np.zeros_like(a)
        dir_v = a / -a[..., 2:3]                # unit step along -Z (the view axis)
    R, t = C[:3, :3], C[:3, 3]
    return origin_v @ R.T + t, dir_v @ R.T


def depth_resolution(scene, longest):
    """Render size ``(W, H)`` with the scene's aspect and ``longest`` pixels on the longer side."""
    from .convert import render_size
    W, H, _, _ = render_size(scene)
    s = float(longest) / max(W, H)
    return max(1, int(round(W * s))), max(1, int(round(H * s)))


def _camera_info(scene, depsgraph, W, H):
    cam = scene.camera
    if cam is None:
        raise RenderError("the scene has no camera; add one or set scene.camera")
    ev = cam.evaluated_get(depsgraph)
    r = scene.render
    P = np.array(ev.calc_matrix_camera(depsgraph, x=W, y=H, scale_x=r.pixel_aspect_x,
                                       scale_y=r.pixel_aspect_y), dtype=float)
    M = np.array(ev.matrix_world.normalized(), dtype=float)
    return P @ np.linalg.inv(M), M, cam.data.type == 'ORTHO'


class _Saver:
    """Remembers attributes it sets and puts them back in reverse order."""

    def __init__(self):
        self._undo = []

    def set(self, obj, attr, value):
        old = getattr(obj, attr)
        if old != value:
            self._undo.append((obj, attr, old))
            setattr(obj, attr, value)

    def restore(self):
        for obj, attr, old in reversed(self._undo):
            try:
                setattr(obj, attr, old)
            except (AttributeError, TypeError, ReferenceError):
                pass
        self._undo.clear()


def cycles_depth(context, resolution=1000, surface_objects=(), hide_collection="TextArt"):
    """Render the scene camera's Z pass with Cycles (CPU, 1 sample) -> :class:`DepthImage`.

    ``resolution``: pixels on the longer side (the scene's aspect is kept). ``surface_objects``
    get ``render_resolution_u/v = 0`` for the render so Cycles tessellates them like the
    viewport. The collection ``hide_collection`` (TextArt's own output) is hidden from the render.
    All settings are restored, the temporary files and data-blocks removed.
    """
    import bpy
    scene = context.scene
    if not hasattr(scene, "compositing_node_group"):
        raise RenderError("the Cycles depth pass needs Blender 5.0 or newer (its compositor API); "
                          "choose Visibility: Ray Cast or Z-Buffer")
    view_layer = context.view_layer
    W, H = depth_resolution(scene, resolution)
    depsgraph = context.evaluated_depsgraph_get()
    clip, cam_to_world, ortho = _camera_info(scene, depsgraph, W, H)

    s = _Saver()
    tmp = tempfile.mkdtemp(prefix="textart_depth_")
    group = None
    img = None
    old_group = scene.compositing_node_group if hasattr(scene, "compositing_node_group") else None
    had_result = any(i.type == 'RENDER_RESULT' for i in bpy.data.images)
    try:
        r = scene.render
        s.set(r, "engine", 'CYCLES')
        cy = scene.cycles
        s.set(cy, "device", 'CPU')
        s.set(cy, "samples", 1)
        for attr, val in (("use_denoising", False), ("use_adaptive_sampling", False),
                          ("max_bounces", 0), ("pixel_filter_type", 'BOX'),
                          ("use_animated_seed", False)):
            if hasattr(cy, attr):
                s.set(cy, attr, val)
        s.set(cy, "filter_width", 0.01)
        s.set(r, "resolution_x", W)
        s.set(r, "resolution_y", H)
        s.set(r, "resolution_percentage", 100)
        s.set(r, "use_border", False)
        s.set(r, "use_compositing", True)
        s.set(r, "use_sequencer", False)
        s.set(r, "use_multiview", False)
        s.set(r, "film_transparent", False)
        path = os.path.join(tmp, "depth.exr")
        s.set(r, "filepath", path)
        s.set(r, "use_file_extension", False)
        ims = r.image_settings
        if hasattr(ims, "media_type"):
            s.set(ims, "media_type", 'IMAGE')
        s.set(ims, "file_format", 'OPEN_EXR')
        s.set(ims, "color_depth", '32')
        s.set(ims, "color_mode", 'RGB')
        s.set(ims, "exr_codec", 'ZIP')
        s.set(view_layer, "use_pass_z", True)
        for vl in scene.view_layers:          # render only the active view layer
            s.set(vl, "use", vl == view_layer)
        for obj in surface_objects:
            if obj.type != 'SURFACE':         # meshes (issue 10) render as they are
                continue
            cu = obj.data
            s.set(cu, "render_resolution_u", 0)
            s.set(cu, "render_resolution_v", 0)
        coll = bpy.data.collections.get(hide_collection) if hide_collection else None
        if coll is not None:
            s.set(coll, "hide_render", True)

        group = bpy.data.node_groups.new(".TextArt Depth", 'CompositorNodeTree')
        group.interface.new_socket("Image", in_out='OUTPUT', socket_type='NodeSocketColor')
        rl = group.nodes.new('CompositorNodeRLayers')
        rl.scene = scene
        rl.layer = view_layer.name
        out = group.nodes.new('NodeGroupOutput')
        group.links.new(rl.outputs['Depth'], out.inputs[0])
        scene.compositing_node_group = group

        bpy.ops.render.render(write_still=True, scene=scene.name, layer=view_layer.name)
        if not os.path.isfile(path):
            raise RenderError("the Cycles depth render wrote no file")
        img = bpy.data.images.load(path, check_existing=False)
        w, h = img.size[:]
        ch = img.channels
        if (w, h) != (W, H):
            raise RenderError(f"the Cycles depth render has size {w}x{h}, expected {W}x{H}")
        px = np.empty(w * h * ch, dtype=np.float32)
        img.pixels.foreach_get(px)
        depth = px.reshape(h, w, ch)[..., 0].astype(float)
    finally:
        if hasattr(scene, "compositing_node_group"):
            try:
                scene.compositing_node_group = old_group
            except (TypeError, ReferenceError):
                pass
        if group is not None:
            bpy.data.node_groups.remove(group)
        if img is not None:
            bpy.data.images.remove(img)
        if not had_result:
            for im in [i for i in bpy.data.images if i.type == 'RENDER_RESULT']:
                bpy.data.images.remove(im)
        s.restore()
        shutil.rmtree(tmp, ignore_errors=True)
    depth[depth >= BACKGROUND * 0.5] = np.inf
    return DepthImage(depth, clip, cam_to_world, ortho)


def scene_bvh(context, objects):
    """One world-space ``BVHTree`` over the evaluated meshes of ``objects``."""
    from mathutils.bvhtree import BVHTree
    depsgraph = context.evaluated_depsgraph_get()
    verts, polys, base = [], [], 0
    for obj in objects:
        ev = obj.evaluated_get(depsgraph)
        try:
            me = ev.to_mesh()
        except RuntimeError:
            continue
        if me is None:
            continue
        n = len(me.vertices)
        if n:
            co = np.empty(n * 3)
            me.vertices.foreach_get("co", co)
            co = co.reshape(-1, 3)
            M = np.array(ev.matrix_world, dtype=float)
            co = co @ M[:3, :3].T + M[:3, 3]
            verts.extend(map(tuple, co))
            for p in me.polygons:
                polys.append([base + i for i in p.vertices])
            base += n
        ev.to_mesh_clear()
    if not polys:
        raise RenderError("there is no geometry to build a ray-casting tree from")
    return BVHTree.FromPolygons(verts, polys, all_triangles=False)


def bvh_depth(context, objects, resolution=400, tree=None):
    """Depth image by ray casting a BVH of ``objects`` through every pixel centre."""
    from mathutils import Vector
    scene = context.scene
    W, H = depth_resolution(scene, resolution)
    depsgraph = context.evaluated_depsgraph_get()
    clip, cam_to_world, ortho = _camera_info(scene, depsgraph, W, H)
    img = DepthImage(np.full((H, W), np.inf), clip, cam_to_world, ortho)
    tree = tree or scene_bvh(context, objects)
    rows, cols = np.mgrid[0:H, 0:W]
    o, d = pixel_rays(img, rows.ravel(), cols.ravel())
    dn = np.linalg.norm(d, axis=1)
    u = d / dn[:, None]
    out = img.depth.reshape(-1)
    cast = tree.ray_cast
    for k in range(len(o)):
        hit = cast(Vector(o[k]), Vector(u[k]))
        if hit[0] is not None:
            out[k] = hit[3] / dn[k]
    return img


def bvh_ray_depth(tree, img, rows, cols):
    """Depth (along the view axis) of the first BVH hit through pixel centres ``(rows, cols)``."""
    from mathutils import Vector
    o, d = pixel_rays(img, np.asarray(rows), np.asarray(cols))
    o, d = o.reshape(-1, 3), d.reshape(-1, 3)
    res = np.full(len(o), np.inf)
    for k in range(len(o)):
        n = np.linalg.norm(d[k])
        hit = tree.ray_cast(Vector(o[k]), Vector(d[k] / n))
        if hit[0] is not None:
            res[k] = hit[3] / n
    return res.reshape(np.shape(rows))


def to_depth_map(img, camera):
    """Core ``DepthMap`` of the core ``camera`` built from a :class:`DepthImage`.

    The depth values are re-expressed in the core camera's own depth measure
    (``camera.depth`` of the reconstructed world hit points), so any convention of the core
    camera (eye placement for orthographic views) is respected.
    """
    from ..core.scene.visibility import DepthMap
    H, W = img.depth.shape
    hit = np.isfinite(img.depth)
    depth = np.full((H, W), np.inf)
    if hit.any():
        rows, cols = np.nonzero(hit)
        pts = img.world_points(rows, cols)
        depth[rows, cols] = np.asarray(camera.depth(pts), dtype=float)
    return DepthMap(_core_orientation(depth), camera)


def _core_orientation(depth):
    """Blender images have row 0 at the bottom; the core ``DepthMap`` wants row 0 at the top
    when ``visibility.DEPTH_ROW0`` says 'top' (default: bottom, the page's y-up convention)."""
    try:
        from ..core import visibility
        row0 = getattr(visibility, "DEPTH_ROW0", "bottom")
    except ImportError:
        row0 = "bottom"
    return depth[::-1].copy() if row0 == "top" else depth


def depth_map_for(context, method, camera, objects, resolution=1000, report=None):
    """Core DepthMap (or None for the core z-buffer) by ``method`` 'CYCLES' | 'BVH' | 'ZBUFFER'.

    Before Blender 5.0 (no ``scene.compositing_node_group``) 'CYCLES' falls back to BVH ray
    casts, and ``report`` (a list, if given) receives a ``(topic, message)`` pair saying so."""
    if method == 'ZBUFFER':
        return None
    if method == 'CYCLES' and not hasattr(context.scene, "compositing_node_group"):
        if report is not None:
            report.append(("Visibility", "the Cycles depth pass needs Blender 5.0; used BVH ray "
                                         "casts instead"))
        method = 'BVH'
    if method == 'CYCLES':
        img = cycles_depth(context, resolution, surface_objects=objects)
    elif method == 'BVH':
        img = bvh_depth(context, objects, resolution)
    else:
        raise RenderError(f"unknown visibility method {method!r}")
    return to_depth_map(img, camera)
