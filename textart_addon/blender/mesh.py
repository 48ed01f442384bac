"""Blender meshes -> core triangle meshes with a UV map (bpy side of issue 10).

* :func:`trimesh_from_object`: the *evaluated* mesh of any object (depsgraph: modifiers
  applied), in world space, triangulated by ``calc_loop_triangles``, with the active UV map (or
  the map named ``uv_map``) and Blender's per-corner normals (smooth / custom split normals).
  The user's mesh is never modified: ``to_mesh()`` is a temporary copy, cleared when done.
* An object without a UV map raises :class:`InputError`, unless ``projection`` is given: then
  Blender's own unwrap (``smart`` / ``cube`` / ``sphere`` / ``cylinder``) runs on a temporary
  copy of the evaluated mesh (a throw-away object, deleted afterwards).
* :func:`load_mesh_file`: OBJ, PLY, STL, glTF / GLB, FBX and USD through Blender's importers,
  into an empty scene; every imported MESH object.
"""
from __future__ import annotations

import os

import numpy as np

from ..core.errors import InputError, TextArtError

__all__ = ["trimesh_from_object", "surfaces_from_mesh_object", "load_mesh_file", "PROJECTIONS",
           "needs_mesh_path"]

PROJECTIONS = ("smart", "cube", "sphere", "cylinder")
_IMPORTERS = {
    ".obj": ("wm", "obj_import"), ".ply": ("wm", "ply_import"), ".stl": ("wm", "stl_import"),
    ".gltf": ("import_scene", "gltf"), ".glb": ("import_scene", "gltf"),
    ".fbx": ("import_scene", "fbx"), ".usd": ("wm", "usd_import"), ".usda": ("wm", "usd_import"),
    ".usdc": ("wm", "usd_import"), ".usdz": ("wm", "usd_import"),
}


def needs_mesh_path(obj):
    """True for objects drawn through their evaluated mesh: MESH objects, and SURFACE objects
    whose modifiers change their shape (NURBS surfaces without modifiers keep the exact path)."""
    if obj.type == 'MESH':
        return True
    if obj.type == 'SURFACE':
        return any(m.show_render or m.show_viewport for m in obj.modifiers)
    return False


def _arrays(me, matrix, uv_map):
    me.calc_loop_triangles()
    nv, nt, nl = len(me.vertices), len(me.loop_triangles), len(me.loops)
    co = np.empty(nv * 3, np.float32)
    me.vertices.foreach_get("co", co)
    loops = np.empty(nt * 3, np.int64)
    me.loop_triangles.foreach_get("loops", loops)
    lv = np.empty(nl, np.int64)
    me.loops.foreach_get("vertex_index", lv)
    layer = me.uv_layers.get(uv_map) if uv_map else me.uv_layers.active
    if uv_map and layer is None:
        raise InputError(f"mesh {me.name!r} has no UV map named {uv_map!r} (maps: "
                         f"{', '.join(l.name for l in me.uv_layers) or 'none'})")
    uv = None
    if layer is not None:
        uv = np.empty(nl * 2, np.float32)
        layer.data.foreach_get("uv", uv)
        uv = uv.reshape(-1, 2)
    cn = np.empty(nl * 3, np.float32)
    me.corner_normals.foreach_get("vector", cn)
    M = np.array(matrix, dtype=np.float64)
    P = co.reshape(-1, 3).astype(np.float64) @ M[:3, :3].T + M[:3, 3]
    N = cn.reshape(-1, 3).astype(np.float64) @ np.linalg.inv(M[:3, :3])
    loops = loops.reshape(-1, 3)
    return P, lv[loops], (uv[loops] if uv is not None else None), N[loops]


def _unwrapped_copy(obj, depsgraph, projection):
    """A temporary object holding a copy of ``obj``'s evaluated mesh, unwrapped by Blender."""
    import bpy
    if projection not in PROJECTIONS:
        raise InputError(f"UV projection must be one of {', '.join(PROJECTIONS)}, got {projection!r}")
    me = bpy.data.meshes.new_from_object(obj.evaluated_get(depsgraph))
    tmp = bpy.data.objects.new("textart-unwrap", me)
    tmp.matrix_world = obj.matrix_world.copy()
    bpy.context.scene.collection.objects.link(tmp)
    prev = bpy.context.view_layer.objects.active
    try:
        for o in bpy.context.view_layer.objects:
            o.select_set(False)
        tmp.select_set(True)
        bpy.context.view_layer.objects.active = tmp
        bpy.ops.object.mode_set(mode='EDIT')
        bpy.ops.mesh.select_all(action='SELECT')
        op = {"smart": bpy.ops.uv.smart_project, "cube": bpy.ops.uv.cube_project,
              "sphere": bpy.ops.uv.sphere_project, "cylinder": bpy.ops.uv.cylinder_project}[projection]
        op()
        bpy.ops.object.mode_set(mode='OBJECT')
    except Exception:
        if tmp.mode != 'OBJECT':
            bpy.ops.object.mode_set(mode='OBJECT')
        _delete(tmp)
        raise
    finally:
        if prev is not None and prev.name in bpy.context.view_layer.objects:
            bpy.context.view_layer.objects.active = prev
    return tmp


def _delete(tmp):
    import bpy
    me = tmp.data
    bpy.data.objects.remove(tmp, do_unlink=True)
    if me is not None and me.users == 0:
        bpy.data.meshes.remove(me)


def trimesh_from_object(obj, depsgraph=None, uv_map=None, projection=None,
                        max_triangles=None):
    """World-space :class:`~textart_addon.core.geometry.mesh.TriMesh` of ``obj``'s evaluated
    mesh with its active UV map (or ``uv_map``); see the module docstring."""
    import bpy
    from ..core.geometry.mesh import TriMesh
    depsgraph = depsgraph or bpy.context.evaluated_depsgraph_get()
    lim = {} if max_triangles is None else {"max_triangles": int(max_triangles)}
    ev = obj.evaluated_get(depsgraph)
    try:
        me = ev.to_mesh()
    except RuntimeError as e:
        raise InputError(f"object {obj.name!r} has no mesh to draw ({e})") from None
    try:
        if me is None or len(me.polygons) == 0:
            raise InputError(f"object {obj.name!r} has no faces: nothing to draw on")
        has_uv = me.uv_layers.active is not None if not uv_map else me.uv_layers.get(uv_map) is not None
        if has_uv or projection is None:
            if not has_uv and not uv_map:
                raise InputError(f"object {obj.name!r} has no UV map; unwrap it or pick an automatic "
                                 f"projection ({', '.join(PROJECTIONS)})")
            P, T, UV, N = _arrays(me, ev.matrix_world, uv_map)
            return TriMesh(P, T, UV, N, name=obj.name, **lim)
    finally:
        ev.to_mesh_clear()
    tmp = _unwrapped_copy(obj, depsgraph, projection)
    try:
        P, T, UV, N = _arrays(tmp.data, tmp.matrix_world, None)
        return TriMesh(P, T, UV, N, name=obj.name, **lim)
    finally:
        _delete(tmp)


def surfaces_from_mesh_object(obj, depsgraph=None, uv_map=None, projection=None,
                              max_triangles=None):
    """One :class:`~textart_addon.core.geometry.mesh.MeshSurface` per UV island of ``obj``."""
    return trimesh_from_object(obj, depsgraph, uv_map, projection, max_triangles).surfaces()


def load_mesh_file(path, projection=None, uv_map=None, max_triangles=None):
    """Import a mesh file with Blender's importer into an empty scene and return the surfaces
    (UV islands) of every imported MESH object, and their object names."""
    import bpy
    if not os.path.isfile(path):
        raise InputError(f"mesh file {path} does not exist")
    ext = os.path.splitext(path)[1].lower()
    if ext not in _IMPORTERS:
        raise InputError(f"--mesh {path}: unknown mesh format {ext or '(no extension)'}; "
                         f"supported: {', '.join(sorted(_IMPORTERS))}")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    mod, name = _IMPORTERS[ext]
    op = getattr(getattr(bpy.ops, mod), name)
    try:
        res = op(filepath=os.path.abspath(path))
    except (RuntimeError, AttributeError) as e:
        msg = " ".join(str(e).split())[:200] or "unknown error"
        raise InputError(f"cannot import {path}: {msg}") from None
    if "FINISHED" not in res:
        raise InputError(f"cannot import {path}: Blender's importer gave {sorted(res)}")
    objs = [o for o in bpy.context.scene.objects if o.type == 'MESH']
    if not objs:
        raise InputError(f"{path} holds no mesh object")
    dg = bpy.context.evaluated_depsgraph_get()
    surfaces = []
    for o in objs:
        try:
            surfaces += surfaces_from_mesh_object(o, dg, uv_map, projection, max_triangles)
        except TextArtError as e:
            if len(objs) == 1:
                raise InputError(f"--mesh {path}: {e}") from None
            import warnings
            warnings.warn(f"{o.name}: skipped: {e}")
    if not surfaces:
        raise InputError(f"--mesh {path}: no drawable mesh object")
    return surfaces
