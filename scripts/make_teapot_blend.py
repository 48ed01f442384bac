#!/usr/bin/env python
"""Save the Utah teapot as a .blend: 32 NURBS surface objects (Newell's bicubic patches, from
``core.models.load('teapot')``), a camera and a sun.

    python scripts/make_teapot_blend.py [--output teapot.blend] [--resolution 4] [--animate 24]
    blender -b --python scripts/make_teapot_blend.py -- --output teapot.blend

``--animate N``: the patches are parented to an empty "Turntable" whose keyframes turn the teapot
once about z over frames 1..N+1 (linear) and lift it a little (a scene for ``--frames``).
"""
from __future__ import annotations

import argparse
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
import _venv  # noqa: E402

_venv.ensure(("numpy", "bpy"))


def build_teapot_scene(resolution=4, render_size=(1200, 900)):
    """Fill the current (emptied) Blender file with the teapot, camera and sun; returns the objects."""
    import bpy
    import numpy as np
    from mathutils import Vector
    from textart_addon.core import models
    from textart_addon.blender.convert import object_from_surface
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    coll = bpy.data.collections.new("Teapot")
    scene.collection.children.link(coll)
    objs = []
    for i, S in enumerate(models.load("teapot")):
        obj = object_from_surface(S, S.name or f"teapot.{i:02d}", collection=coll)
        sp = obj.data.splines[0]
        sp.resolution_u = sp.resolution_v = resolution
        obj.data.resolution_u = obj.data.resolution_v = resolution
        obj.data.render_resolution_u = obj.data.render_resolution_v = 0
        objs.append(obj)
    P = np.concatenate([np.array([p.co[:3] for p in o.data.splines[0].points]) for o in objs])
    lo, hi = P.min(0), P.max(0)
    centre = Vector(((lo + hi) / 2).tolist())
    radius = float(np.linalg.norm(hi - lo)) / 2
    view = Vector((0.55, -1.0, 0.45)).normalized()
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.lens = 50.0
    cam = bpy.data.objects.new("Camera", cam_data)
    scene.collection.objects.link(cam)
    fov = 2 * math.atan(cam_data.sensor_width / (2 * cam_data.lens))
    cam.location = centre + view * (radius * 1.1 / math.sin(fov / 2))
    cam.rotation_euler = (-view).to_track_quat('-Z', 'Y').to_euler()
    scene.camera = cam
    sun_data = bpy.data.lights.new("Sun", 'SUN')
    sun_data.energy = 3.0
    sun = bpy.data.objects.new("Sun", sun_data)
    sun.rotation_euler = Vector((0.6, -0.4, 0.7)).normalized().to_track_quat('Z', 'Y').to_euler()
    scene.collection.objects.link(sun)
    scene.render.resolution_x, scene.render.resolution_y = render_size
    scene.render.resolution_percentage = 100
    return objs, cam, sun


def animate_teapot(objs, frames=24, lift=0.5):
    """Parent ``objs`` to an empty "Turntable" at the origin keyed to turn 360 degrees about z
    over frames 1..frames+1 (linear, so every frame differs) and rise by ``lift`` world units;
    sets the scene's frame range to 1..frames. Returns the empty."""
    import math
    import bpy
    scene = bpy.context.scene
    pivot = bpy.data.objects.new("Turntable", None)
    scene.collection.objects.link(pivot)
    for o in objs:
        o.parent = pivot
    for f, turn, z in ((1, 0.0, 0.0), (frames + 1, 2 * math.pi, lift)):
        pivot.rotation_euler = (0.0, 0.0, turn)
        pivot.location = (0.0, 0.0, z)
        pivot.keyframe_insert("rotation_euler", frame=f)
        pivot.keyframe_insert("location", frame=f)
    act = pivot.animation_data.action
    curves = getattr(act, "fcurves", None)
    if curves is None:                      # Blender 5.0: layered actions (channelbags)
        curves = [fc for layer in act.layers for strip in layer.strips
                  for bag in strip.channelbags for fc in bag.fcurves]
    for fc in curves:
        for k in fc.keyframe_points:
            k.interpolation = 'LINEAR'
    scene.frame_start, scene.frame_end = 1, int(frames)
    scene.frame_set(1)
    return pivot


def main(argv=None):
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--output", default=os.path.join(ROOT, "out", "teapot.blend"))
    ap.add_argument("--resolution", type=int, default=4, help="surface resolution u/v per patch")
    ap.add_argument("--animate", type=int, default=0, metavar="N",
                    help="turn the teapot once about z over frames 1..N (default: no animation)")
    a = ap.parse_args(argv)
    import bpy
    objs, cam, sun = build_teapot_scene(a.resolution)
    if a.animate > 0:
        animate_teapot(objs, a.animate)
    os.makedirs(os.path.dirname(os.path.abspath(a.output)), exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(a.output), compress=True)
    print(f"make_teapot_blend: wrote {a.output} ({len(objs)} surfaces, camera, sun)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
