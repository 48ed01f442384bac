"""Generate the built-in ``suzanne`` mesh (core/models/suzanne.npz) ONCE with the bpy module.

Blender's monkey (``bpy.ops.mesh.primitive_monkey_add``, which carries the ``UVMap``), a
Subdivision Surface modifier at level 2, the *evaluated* mesh (depsgraph) triangulated by
``calc_loop_triangles``: positions (V, 3) float32, triangles (T, 3) int32, per-corner UVs
(T, 3, 2) float32 and per-corner normals (T, 3, 3) float16-free float32, stored compressed.

    .venv/bin/python scripts/make_suzanne.py [OUT.npz]
"""
import os
import sys

import numpy as np


def main(out):
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_monkey_add(size=2.0)
    obj = bpy.context.active_object
    mod = obj.modifiers.new("subsurf", "SUBSURF")
    mod.levels = 2
    mod.render_levels = 2
    bpy.ops.object.shade_smooth()
    dg = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    me.calc_loop_triangles()
    nv, nt, nl = len(me.vertices), len(me.loop_triangles), len(me.loops)
    co = np.empty(nv * 3, np.float32)
    me.vertices.foreach_get("co", co)
    loops = np.empty(nt * 3, np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    lv = np.empty(nl, np.int32)
    me.loops.foreach_get("vertex_index", lv)
    uv = np.empty(nl * 2, np.float32)
    me.uv_layers.active.data.foreach_get("uv", uv)
    cn = np.empty(nl * 3, np.float32)
    me.corner_normals.foreach_get("vector", cn)
    M = np.array(obj.matrix_world, dtype=np.float64)
    ev.to_mesh_clear()
    P = co.reshape(-1, 3).astype(np.float64) @ M[:3, :3].T + M[:3, 3]
    loops = loops.reshape(-1, 3)
    np.savez_compressed(out, positions=P.astype(np.float32), triangles=lv[loops],
                        uvs=uv.reshape(-1, 2)[loops], normals=cn.reshape(-1, 3)[loops],
                        source=np.array("bpy %s: primitive_monkey_add + SUBSURF level 2, evaluated"
                                        % bpy.app.version_string))
    print(f"{out}: {nv} vertices, {nt} triangles")


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    main(sys.argv[1] if len(sys.argv) > 1 else
         os.path.join(here, "..", "textart_addon", "core", "models", "suzanne.npz"))
