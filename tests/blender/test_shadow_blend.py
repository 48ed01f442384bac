"""Cast shadows through Blender's scene (blender/shadow.py): BVH ray casts over the evaluated
objects agree with the core's exact ray casts, objects with Shadow visibility off cast none,
and the batch CLI turns shadows on by default for scenes whose light casts shadows."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "textart_batch.py")
L45 = np.array([-1.0, 1.0, np.sqrt(2.0)]) / 2.0          # toward the light, 45 degrees up


def _ball_and_ground(bpy, ground="MESH"):
    """The core model 'sphere_plane' in Blender: a NURBS ball r=1 at z=1.5 over an 8x8 ground."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(radius=1.0, location=(0, 0, 1.5))
    ball = bpy.context.active_object
    ball.data.resolution_u = ball.data.resolution_v = 12
    if ground == "MESH":
        bpy.ops.mesh.primitive_plane_add(size=8.0, location=(0, 0, 0))
    else:                       # the core model's bicubic 8 x 8 plane as a SURFACE object
        from textart_addon.blender.convert import object_from_surface
        from textart_addon.core import models
        return ball, object_from_surface(models.load("sphere_plane")[0], "ground")
    return ball, bpy.context.active_object


def _samples():
    rng = np.random.default_rng(3)
    g = rng.uniform(-3.5, 3.5, (3000, 2))
    P = np.c_[g, np.zeros(len(g))]
    N = np.tile([0.0, 0.0, 1.0], (len(P), 1))
    d = rng.normal(size=(1500, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return np.concatenate([P, d + [0, 0, 1.5]]), np.concatenate([N, d])


def test_bvh_shadows_agree_with_core_ray_casts(bpy_mod):
    from textart_addon.blender.shadow import BlenderShadowCaster
    from textart_addon.core import models
    from textart_addon.core.scene.lights import Light
    from textart_addon.core.scene.shadow import raycast_lit
    _ball_and_ground(bpy_mod)
    light = Light.directional(L45)
    caster = BlenderShadowCaster(bpy_mod.context)
    assert caster.n_triangles > 100 and len(caster.object_names) == 2
    P, N = _samples()
    face = N @ L45 > 0.1
    P, N = P[face], N[face]
    got = caster.lit(light, P, N) > 0.5
    surfaces = models.load("sphere_plane")
    ref = raycast_lit(surfaces, light, P)
    # away from the shadow's edge on the plane (the ball's tessellation moves it a little)
    d = P - np.array([0, 0, 1.5])
    axis_dist = np.linalg.norm(d - (d @ L45)[:, None] * L45, axis=1)
    away = (P[:, 2] > 0.5) | (np.abs(axis_dist - 1.0) > 0.05)
    assert 0.04 < 1 - ref[away].mean() < 0.5 and away.mean() > 0.9
    assert np.mean(got[away] == ref[away]) >= 0.99
    # a point light: rays stop at the light (a plane point beyond the light is not shadowed by it)
    pl = Light.point((0.0, 0.0, 4.0))
    f = caster.lit(pl, np.array([[0.0, 0.0, 0.0], [3.5, 0.0, 0.0]]), np.tile([0, 0, 1.0], (2, 1)))
    assert f[0] == 0.0 and f[1] == 1.0


def test_visible_shadow_off_casts_no_shadow(bpy_mod):
    from textart_addon.blender.shadow import BlenderShadowCaster, shadow_objects
    from textart_addon.core.scene.lights import Light
    ball, ground = _ball_and_ground(bpy_mod)
    ball.visible_shadow = False
    assert [o.name for o in shadow_objects(bpy_mod.context)] == [ground.name]
    caster = BlenderShadowCaster(bpy_mod.context)
    under = np.array([[0.0, 0.0, 1.5]]) - 1.5 / L45[2] * L45       # the shadow's centre
    assert caster.lit(Light.directional(L45), under, np.array([[0, 0, 1.0]]))[0] == 1.0
    ball.visible_shadow = True
    caster = BlenderShadowCaster(bpy_mod.context)
    assert caster.lit(Light.directional(L45), under, np.array([[0, 0, 1.0]]))[0] == 0.0
    # softness: a graded edge
    from textart_addon.core.scene.shadow import ShadowOptions
    soft = BlenderShadowCaster(bpy_mod.context, options=ShadowOptions(enabled=True, softness=0.03, samples=16))
    t = np.linspace(0.3, 2.5, 60)
    e = np.array([L45[0], L45[1], 0]) / np.hypot(L45[0], L45[1])
    line = under + t[:, None] * e[None]
    f = soft.lit(Light.directional(L45), line, np.tile([0, 0, 1.0], (len(t), 1)))
    assert f[0] == 0.0 and f[-1] == 1.0 and np.sum((f > 0) & (f < 1)) >= 3
    assert np.all(np.diff(f) >= -0.2)


def _scene_file(bpy, path, use_shadow=True):
    _ball_and_ground(bpy, ground="SURFACE")
    sc = bpy.context.scene
    bpy.ops.object.camera_add(location=(6, -12, 7))
    cam = bpy.context.active_object
    d = np.array([0, 0, 0.8]) - np.array(cam.location)
    from mathutils import Vector
    cam.rotation_euler = Vector(d).to_track_quat('-Z', 'Y').to_euler()
    sc.camera = cam
    # a sun shining along -L45 (its -Z axis): +Z toward the light
    bpy.ops.object.light_add(type='SUN')
    sun = bpy.context.active_object
    sun.rotation_euler = Vector(L45).to_track_quat('Z', 'Y').to_euler()
    sun.data.use_shadow = use_shadow
    sc.render.resolution_x, sc.render.resolution_y = 800, 600
    bpy.ops.wm.save_as_mainfile(filepath=str(path))


def _cli(args, cwd):
    return subprocess.run([sys.executable, SCRIPT] + [str(a) for a in args], cwd=cwd,
                          capture_output=True, text=True, timeout=400)


def test_cli_blend_shadows_default_on_when_the_light_casts_them(bpy_mod, tmp_path):
    on, off = tmp_path / "on.blend", tmp_path / "off.blend"
    _scene_file(bpy_mod, on, True)
    _scene_file(bpy_mod, off, False)
    bpy_mod.ops.wm.read_factory_settings(use_empty=True)
    base = ["--style", "hatch", "--visibility", "zbuffer", "--svg", tmp_path / "o.svg"]
    stats = {}
    for name, f, extra in (("on", on, []), ("off", off, []), ("forced", off, ["--shadows"]),
                           ("disabled", on, ["--no-shadows"])):
        st = tmp_path / f"{name}.json"
        r = _cli(["--blend", f, *base, "--stats", st, *extra], tmp_path)
        assert r.returncode == 0, r.stderr
        stats[name] = json.loads(st.read_text())
    assert stats["on"]["shadows"]["method"] == "bvh" and stats["on"]["shadows"]["rays"] > 0
    assert stats["forced"]["shadows"]["objects"] == 2
    assert "shadows" not in stats["off"] and "shadows" not in stats["disabled"]
    # the ball's shadow on the ground: more hatching curves
    assert stats["on"]["curves"] > 1.05 * stats["disabled"]["curves"]


def test_panel_shadows_checkbox_and_light_use_shadow(bpy_mod):
    """Generate from the panel: lit from +x, the torus shades the sphere's +x side (wider text
    outlines) when 'Cast Shadows' is on and the sun casts shadows; off, or the sun's Shadow off:
    as without shadows."""
    import textart_addon
    bpy = bpy_mod
    if not hasattr(bpy.types.Scene, "textart"):
        textart_addon.register()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
    sphere = bpy.context.active_object
    bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(2.2, 0.5, 0.0))
    bpy.ops.object.camera_add(location=(0.8, -8, 1.0), rotation=(np.radians(85), 0, np.radians(5)))
    sc.camera = bpy.context.active_object
    bpy.ops.object.light_add(type='SUN', rotation=(0, np.radians(80), 0))
    sun = bpy.context.active_object
    sc.render.resolution_x, sc.render.resolution_y = 800, 600
    s = sc.textart
    s.visibility, s.resolution, s.style = 'ZBUFFER', 500, 'TEXT'

    def side_radius():
        assert bpy.ops.textart.generate() == {'FINISHED'}
        o = next(o for o in bpy.data.collections["TextArt"].objects
                 if o["textart_source"] == sphere.name)
        out = []
        for sp in o.data.splines:
            pts = sp.points if sp.type == 'POLY' else sp.bezier_points
            r = np.empty(len(pts), np.float32)
            pts.foreach_get("radius", r)
            co = np.empty(len(pts) * (4 if sp.type == 'POLY' else 3), np.float32)
            pts.foreach_get("co", co)
            P = co.reshape(len(pts), -1)[:, :3]
            out.append(np.c_[P, r])
        A = np.concatenate(out)
        sel = (A[:, 0] > 0.5) & (np.abs(A[:, 2]) < 0.4)     # the +x side behind the torus
        return float(A[sel, 3].mean()) * o.data.bevel_depth
    assert s.shadows                                   # on by default
    with_shadows = side_radius()
    s.shadows = False
    without = side_radius()
    s.shadows = True
    sun.data.use_shadow = False
    light_off = side_radius()
    assert with_shadows > 1.2 * without
    assert light_off == pytest.approx(without, rel=1e-6)
