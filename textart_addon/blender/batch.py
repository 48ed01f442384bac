"""Blender side of the batch CLI (``scripts/textart_batch.py --blend FILE`` or
``blender -b FILE.blend --python scripts/textart_batch.py -- ARGS``).

:class:`BlendSession` opens the file (or takes the one already open), evaluates the scene at
each requested frame (``scene.frame_set``, so animated objects, cameras and lights move), builds
the core :class:`~textart_addon.core.scene.lights.Scene` of every visible SURFACE object, and for
``--save`` writes the drawings as curve objects into the "TextArt" collection (via
:mod:`.output`) and saves a *copy* of the file: the input file and the user's objects are never
modified. Errors are :class:`~textart_addon.core.errors.TextArtError` with one sentence.
"""
from __future__ import annotations

import os
import tempfile

from ..core.errors import InputError, OutputError

__all__ = ["BlendSession", "PREFETCHED"]

# depth maps rendered ahead of their frame by the frame farm (textart_addon/farm: a worker renders
# a frame's depth pass while the layout frame renders elsewhere); key: BlendSession.depth_key
PREFETCHED = {}
ON_DEPTH = []          # callables (key, depth_map) run after each depth pass (the farm's prefetch)


class BlendSession:
    """One Blender scene for the CLI. ``path``: a .blend to open, or None for the open file."""

    def __init__(self, path=None):
        import bpy
        from . import convert
        self.bpy = bpy
        self.path = os.path.abspath(path) if path else None
        if path:
            convert.open_blend(path)
        self.source_file = bpy.data.filepath or None
        self.scene = bpy.context.scene
        self.frame_start = self.scene.frame_current
        self.saved_frames = []

    @property
    def context(self):
        return self.bpy.context

    def check(self, view=None):
        from . import convert
        convert.check_drawable(self.scene, view, getattr(self.context, "view_layer", None))

    def scene_at(self, frame=None, view=None, light=None, ortho=False, page=None, mesh=None):
        """``(core Scene, source_of)`` at ``frame`` (None: the current frame). ``source_of`` maps
        each core surface name to its Blender object name; ``mesh``: MeshOptions (UV map,
        projection) of the MESH objects."""
        from . import convert
        if frame is not None:
            self.scene.frame_set(int(frame))
        self.check(view)
        scene, sources = convert.scene_from_context(self.context, view=view, light=light,
                                                    ortho=ortho, page=page, mesh=mesh)
        return scene, dict(zip(scene.names, sources))

    def depth_map(self, scene, source_of, method="cycles", resolution=1000):
        """Core ``DepthMap`` of ``scene`` (built by :meth:`scene_at` with the scene camera) from
        Blender itself: ``'cycles'`` (the Cycles depth pass) or ``'bvh'`` (ray casts against the
        evaluated meshes); ``'zbuffer'`` returns None (the core z-buffer)."""
        from . import depth
        m = str(method).upper()
        if m == 'ZBUFFER':
            return None
        objs = [self.scene.objects[n] for n in dict.fromkeys(source_of.values())
                if n in self.scene.objects]
        key = self.depth_key(scene.camera, objs, m, resolution)
        dm = PREFETCHED.pop(key, None)
        if dm is None:
            dm = depth.depth_map_for(self.context, m, scene.camera, objs, int(resolution))
        for hook in list(ON_DEPTH):
            hook(key, dm)
        return dm

    def depth_key(self, camera, objects, method, resolution):
        """What a depth map depends on: file, frame, method, resolution, objects, core camera."""
        c = camera
        return (self.source_file, int(self.scene.frame_current), method, int(resolution),
                tuple(o.name for o in objects), c.page_matrix.tobytes(), c.depth_row.tobytes(),
                tuple(c.page_size), c.is_ortho)

    def add_results(self, drawing, camera, style, source_of, depth_map=None, frame=None):
        """Curve objects of ``drawing`` in the "TextArt" collection (on the surfaces: strokes
        without 3D points are lifted with ``depth_map``). ``frame`` not None: the objects are
        tagged with the frame and shown only on it (several frames in one file)."""
        from . import output
        if depth_map is not None and any(st.points3d is None for st in drawing.strokes):
            output.lift_strokes(drawing.strokes, camera, depth_map)
        objs = output.write_results(self.context, drawing, camera, style, source_of,
                                    output='CURVES', on_surface=True, frame=frame)
        if frame is not None:
            self.saved_frames.append(int(frame))
        return objs

    def save(self, out_path):
        """Save a copy of the current Blender data (with the TextArt collection) to ``out_path``
        atomically; the open file's own path and the input file are untouched."""
        bpy = self.bpy
        out = os.path.abspath(out_path)
        self.scene.frame_set(int(self.frame_start))
        d = os.path.dirname(out) or "."
        fd, tmp = tempfile.mkstemp(prefix=".textart-", suffix=".blend", dir=d)
        os.close(fd)
        os.unlink(tmp)                # Blender would keep a '.blend1' backup of an existing file
        try:
            res = bpy.ops.wm.save_as_mainfile(filepath=tmp, copy=True, check_existing=False)
            if 'FINISHED' not in res or not os.path.getsize(tmp):
                raise OutputError(f"Blender could not save {out_path}.")
            os.replace(tmp, out)
        except RuntimeError as e:
            raise OutputError(f"Blender could not save {out_path}: {' '.join(str(e).split())}.") from None
        finally:
            for p in (tmp, tmp + "1"):
                if os.path.exists(p):
                    os.unlink(p)
        return out

    def check_save_path(self, out_path):
        """Refuse to overwrite the input / open .blend file."""
        out = os.path.abspath(out_path)
        for src in (self.path, self.source_file):
            if src and os.path.exists(out) and os.path.samefile(out, src):
                raise InputError(f"--save {out_path} would overwrite the input file; choose another name.")
        if not out.lower().endswith(".blend"):
            raise InputError(f"--save needs a .blend file name, got {out_path}.")
