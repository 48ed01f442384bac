"""Test helper (run as a script with the bpy module): two NURBS spheres, a camera and a sun;
``nan`` puts a NaN into the second sphere. Usage: _make_two_spheres.py OUT.blend ok|nan"""
import bpy, sys, math
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.surface.primitive_nurbs_surface_sphere_add(radius=1, location=(0,0,0))
s2 = bpy.context.active_object
bpy.ops.surface.primitive_nurbs_surface_sphere_add(radius=1, location=(2.5,0,0))
s = bpy.context.active_object
if sys.argv[-1] == "nan":
    s.data.splines[0].points[3].co = (float('nan'), 0, 0, 1)
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam")); bpy.context.scene.collection.objects.link(cam)
cam.location = (1.2, -9, 1); cam.rotation_euler = (math.radians(85), 0, 0); bpy.context.scene.camera = cam
l = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN")); bpy.context.scene.collection.objects.link(l)
bpy.ops.wm.save_as_mainfile(filepath=sys.argv[-2])
