"""Batch CLI on Blender scenes: ``python scripts/textart_batch.py --blend FILE`` and (emulated)
``blender -b FILE --python scripts/textart_batch.py -- ARGS``; --frames, --save, bad input,
light energy normalisation, orthographic camera depth.

The .blend files are built once in this (pytest) process; each CLI run is a subprocess (bpy
can be imported once per process). Error cases share one subprocess that calls ``main(argv)``
repeatedly; one error case runs the real script to check the exit status end to end.
"""
import hashlib
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "textart_batch.py")


# ----------------------------------------------------------------------------- scenes
def _base(bpy, camera=True, light='SUN', surfaces=True, animate=False, ortho=False):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    if surfaces:
        bpy.ops.surface.primitive_nurbs_surface_sphere_add(location=(0, 0, 0))
        bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(2.2, 0.5, 0.0))
    else:
        bpy.ops.mesh.primitive_cube_add(location=(0, 0, 0))
        cube = bpy.context.active_object
        while cube.data.uv_layers:                 # a mesh without a UV map cannot be drawn
            cube.data.uv_layers.remove(cube.data.uv_layers[0])
        bpy.ops.curve.primitive_bezier_curve_add(location=(1, 0, 0))
    if camera:
        bpy.ops.object.camera_add(location=(0.8, -8, 1.0), rotation=(np.radians(85), 0, np.radians(5)))
        cam = bpy.context.active_object
        sc.camera = cam
        if ortho:
            cam.data.type = 'ORTHO'
            cam.data.ortho_scale = 6.0
        if animate:
            sc.frame_start, sc.frame_end = 1, 3
            cam.keyframe_insert("location", frame=1)
            cam.keyframe_insert("rotation_euler", frame=1)
            cam.location = (3.0, -7.5, 2.5)
            cam.rotation_euler = (np.radians(78), 0, np.radians(18))
            cam.keyframe_insert("location", frame=3)
            cam.keyframe_insert("rotation_euler", frame=3)
            sc.frame_set(1)
    if light == 'SUN':
        bpy.ops.object.light_add(type='SUN', rotation=(np.radians(60), 0, np.radians(-30)))
    elif light == 'POINT':
        bpy.ops.object.light_add(type='POINT', location=(-3, -4, 4))
        bpy.context.active_object.data.energy = 1000.0
    sc.render.resolution_x, sc.render.resolution_y = 800, 600
    return sc


def _save(bpy, path):
    bpy.ops.wm.save_as_mainfile(filepath=str(path))


def _control_points(bpy):
    out = {}
    for o in bpy.data.objects:
        if o.type == 'SURFACE':
            sp = o.data.splines[0]
            a = np.empty(len(sp.points) * 4, np.float32)
            sp.points.foreach_get("co", a)
            out[o.name] = (a, np.array(o.matrix_world, dtype=np.float32))
    return out


def _sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


@pytest.fixture(scope="module")
def blends(tmp_path_factory):
    import bpy
    d = tmp_path_factory.mktemp("blends")
    files = {}
    _base(bpy, animate=True)
    files["scene"] = d / "scene.blend"
    _save(bpy, files["scene"])
    files["points"] = _control_points(bpy)
    _base(bpy, camera=False)
    files["nocam"] = d / "nocam.blend"
    _save(bpy, files["nocam"])
    _base(bpy, surfaces=False)
    files["nosurf"] = d / "nosurf.blend"
    _save(bpy, files["nosurf"])
    _base(bpy, light=None)
    files["nolight"] = d / "nolight.blend"
    _save(bpy, files["nolight"])
    _base(bpy)                                     # the surfaces render from frame 3 on only
    for o in bpy.data.objects:
        if o.type == 'SURFACE':
            o.hide_render = True
            o.keyframe_insert("hide_render", frame=1)
            o.hide_render = False
            o.keyframe_insert("hide_render", frame=3)
    bpy.context.scene.frame_set(1)
    files["late"] = d / "late.blend"
    _save(bpy, files["late"])
    files["sha"] = _sha(files["scene"])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return files


def _cli(args, cwd, timeout=240):
    return subprocess.run([sys.executable, SCRIPT] + [str(a) for a in args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def _strokes(svg_path):
    s = open(svg_path, encoding="utf-8").read()
    return s.count("<path") + s.count("<polyline") + s.count("<line ")


def _rsvg_ink(svg_path, out_png):
    """Fraction of inked (not white) pixels of the SVG rendered by rsvg-convert."""
    if shutil.which("rsvg-convert") is None:
        pytest.skip("rsvg-convert is not installed")
    r = subprocess.run(["rsvg-convert", "-w", "400", "-b", "white", "-o", str(out_png), str(svg_path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    import bpy
    img = bpy.data.images.load(str(out_png), check_existing=False)
    ch = img.channels
    px = np.empty(img.size[0] * img.size[1] * ch, np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    px = px.reshape(-1, ch)
    return float((px[:, :3].mean(axis=1) < 0.9).mean())


# ----------------------------------------------------------------------------- end to end
@pytest.mark.latest_only
def test_blend_text_svg(blends, tmp_path):
    r = _cli(["--blend", blends["scene"], "--style", "text", "--svg", "t.svg", "--stats", "t.json"], tmp_path)
    assert r.returncode == 0, r.stderr
    st = json.loads((tmp_path / "t.json").read_text())
    assert st["style"] == "text" and st["camera"] == "Camera" and st["light"] == "Sun"
    assert st["visibility"] == "cycles" and st["seconds"]["depth"] > 0     # the default with bpy
    assert st["strokes"] > 200 and st["glyphs"] > 100, st
    assert _strokes(tmp_path / "t.svg") > 200
    assert _rsvg_ink(tmp_path / "t.svg", tmp_path / "t.png") > 0.01
    assert "warning" not in r.stderr
    assert _sha(blends["scene"]) == blends["sha"]


def test_frames_are_checked_at_their_frame_not_the_files(blends, tmp_path):
    """A file saved at a frame where nothing renders yet: ``--frames 3`` draws frame 3 (the
    drawability check runs at the requested frame, not at the file's current one); the current
    frame alone is refused in one line."""
    r = _cli(["--blend", blends["late"], "--frames", "3", "--style", "hatch", "--visibility", "zbuffer",
              "--svg", "l.svg", "--stats", "l.json"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "l.json").read_text())["strokes"] > 50
    assert _strokes(tmp_path / "l.svg") > 50
    r = _cli(["--blend", blends["late"], "--style", "hatch", "--visibility", "zbuffer", "--svg", "n.svg"],
             tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("textart: error:") and len(r.stderr.splitlines()) == 1, r.stderr
    assert not (tmp_path / "n.svg").exists()


@pytest.mark.latest_only
def test_blend_hatch_frames_and_save(blends, tmp_path):
    """Hatching of frames 1-3 of a scene whose camera is animated, saved into a copy."""
    import bpy
    r = _cli(["--blend", blends["scene"], "--style", "hatch", "--frames", "1-3", "--svg", "h_####.svg",
              "--stats", "h.json", "--save", "out.blend"], tmp_path)
    assert r.returncode == 0, r.stderr
    names = sorted(os.listdir(tmp_path))
    assert names == ["h.json", "h_0001.svg", "h_0002.svg", "h_0003.svg", "out.blend"], names
    st = json.loads((tmp_path / "h.json").read_text())
    assert st["frames"] == [1, 2, 3] and len(st["per_frame"]) == 3
    assert all(f["strokes"] > 5 and f["curves"] > 5 for f in st["per_frame"]), st["per_frame"]
    svgs = [(tmp_path / f"h_000{i}.svg").read_text() for i in (1, 2, 3)]
    assert all(_strokes(tmp_path / f"h_000{i}.svg") > 5 for i in (1, 2, 3))
    assert svgs[0] != svgs[1] != svgs[2]               # the camera moves
    assert _rsvg_ink(tmp_path / "h_0001.svg", tmp_path / "h1.png") > 0.0005
    # the input file is untouched; the saved copy has the results and the same source objects
    assert _sha(blends["scene"]) == blends["sha"]
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "out.blend"))
    coll = bpy.data.collections.get("TextArt")
    assert coll is not None and coll.name in bpy.context.scene.collection.children
    objs = list(coll.objects)
    assert all(o.type == 'CURVE' and o["textart_style"] == "hatch" for o in objs)
    frames = sorted({o["textart_frame"] for o in objs})
    assert frames == [1, 2, 3] and len(objs) >= 4
    assert sum(len(o.data.splines) for o in objs) > 15
    assert bpy.context.scene.frame_current == 1
    after = _control_points(bpy)
    assert set(after) == set(blends["points"])
    for k, (co, M) in blends["points"].items():
        assert np.array_equal(after[k][0], co) and np.array_equal(after[k][1], M), k
    # each frame's objects are shown only on their frame
    bpy.context.scene.frame_set(2)
    shown = {o["textart_frame"] for o in coll.objects if not o.hide_render}
    assert shown == {2}
    # the curves lie on the surfaces (points of the sphere's lines are on the unit sphere)
    sph = [o for o in objs if o["textart_source"] == "SurfSphere"]
    assert sph
    P = np.concatenate([np.array([p.co[:3] for p in s.points]) for o in sph for s in o.data.splines])
    assert np.percentile(np.abs(np.linalg.norm(P, axis=1) - 1.0), 90) < 0.03
    bpy.ops.wm.read_factory_settings(use_empty=True)


@pytest.mark.latest_only
def test_blend_visibility_cycles_and_bvh_agree(blends, tmp_path):
    """--visibility cycles (Cycles depth pass) and bvh (ray casts) both draw the scene, and the
    number of visible glyphs agrees within 3 %; --view with a Blender depth method is refused."""
    got = {}
    for vis in ("cycles", "bvh"):
        r = _cli(["--blend", blends["scene"], "--style", "text", "--visibility", vis, "--resolution", "500",
                  "--svg", f"{vis}.svg", "--stats", f"{vis}.json"], tmp_path)
        assert r.returncode == 0, r.stderr
        got[vis] = json.loads((tmp_path / f"{vis}.json").read_text())
        assert got[vis]["visibility"] == vis and got[vis]["seconds"]["depth"] > 0
        assert _strokes(tmp_path / f"{vis}.svg") > 200
    gc, gb = got["cycles"]["glyphs"], got["bvh"]["glyphs"]
    assert gc > 500 and abs(gc - gb) <= 0.03 * gc, (gc, gb)
    r = _cli(["--blend", blends["scene"], "--visibility", "cycles", "--view", "0", "-1", "0",
              "--svg", "v.svg"], tmp_path)
    assert r.returncode == 2 and "--view" in r.stderr and not (tmp_path / "v.svg").exists()


EMULATE = r"""
import runpy, sys
import bpy
blend, script, args = sys.argv[1], sys.argv[2], sys.argv[3:]
bpy.ops.wm.open_mainfile(filepath=blend)
bpy.context.scene.frame_set(3)          # an unsaved change: the open scene is used, not the file
sys.argv = ["blender", "-b", blend, "--python", script, "--"] + args
runpy.run_path(script, run_name="__main__")
"""


@pytest.mark.latest_only
def test_inside_blender_uses_the_open_file(blends, tmp_path):
    r = subprocess.run([sys.executable, "-c", EMULATE, str(blends["scene"]), SCRIPT, "--style", "hatch",
                        "--svg", "in_####.svg", "--stats", "in.json"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    st = json.loads((tmp_path / "in.json").read_text())
    assert st["frame"] == 3 and st["model"] == str(blends["scene"]) and st["strokes"] > 5
    assert sorted(os.listdir(tmp_path)) == ["in.json", "in_0003.svg"]
    assert _strokes(tmp_path / "in_0003.svg") > 5


ERRORS = r"""
import io, json, os, sys
import bpy  # noqa: F401  (inside Blender)
from textart_addon.cli import command as cli_main
cases = json.loads(sys.argv[2])
out = []
for args in cases:
    err = io.StringIO()
    old, sys.stderr = sys.stderr, err
    try:
        rc = cli_main.main(args)
    finally:
        sys.stderr = old
    out.append([rc, err.getvalue()])
print("RESULT" + json.dumps(out))
"""


@pytest.mark.latest_only
def test_bad_input(blends, tmp_path):
    B = {k: str(v) for k, v in blends.items() if k in ("scene", "nocam", "nosurf", "nolight")}
    w = str(tmp_path / "w")
    os.mkdir(w)
    cases = [
        (["--blend", os.path.join(w, "missing.blend"), "--svg", f"{w}/a.svg"], "missing.blend"),       # names the missing file (wording is the CLI's)
        (["--blend", B["nocam"], "--svg", f"{w}/a.svg"], "the scene has no camera; pass --view X Y Z"),
        (["--blend", B["nosurf"], "--svg", f"{w}/a.svg", "--stats", f"{w}/a.json"],
         "Cube: skipped: object 'Cube' has no UV map"),
        (["--blend", B["scene"], "--frames", "1-3", "--svg", f"{w}/a.svg"], "put #### in the --svg path"),
        (["--blend", B["scene"], "--frames", "x-3", "--svg", f"{w}/a_#.svg"], "is not a frame number"),
        (["--blend", B["scene"], "--save", B["scene"], "--svg", f"{w}/a.svg"], "is the input file of --blend"),
        (["--blend", B["scene"], "--style", "hatch", "--svg", f"{w}/no/a.svg", "--save", f"{w}/s.blend"],
         "does not exist"),
        # no camera but --view given: works; no light: works with a warning
        (["--blend", B["nocam"], "--view", "0", "-1", "0.3", "--style", "hatch", "--svg", f"{w}/v.svg"], None),
        (["--blend", B["nolight"], "--style", "hatch", "--svg", f"{w}/l.svg", "--stats", f"{w}/l.json"], None),
    ]
    r = subprocess.run([sys.executable, "-c", ERRORS, ROOT, json.dumps([c[0] for c in cases])],
                       cwd=tmp_path, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout.split("RESULT", 1)[1])
    for (args, want), (rc, err) in zip(cases, res):
        lines = err.strip().splitlines()
        if want is None:
            assert rc == 0, (args, err)
            continue
        assert rc == 2 and len(lines) == 1 and lines[0].startswith("textart: error: "), (args, err)
        assert want in lines[0], (want, lines[0])
    assert sorted(os.listdir(w)) == ["l.json", "l.svg", "v.svg"]     # nothing from the failures
    assert _strokes(os.path.join(w, "v.svg")) > 5 and _strokes(os.path.join(w, "l.svg")) > 5
    warn = res[-1][1].strip().splitlines()
    assert warn == ["textart: warning: the scene has no light; using a light from the viewer's upper left."]
    assert json.loads(open(os.path.join(w, "l.json")).read())["warnings"]
    # the real script: exit status 2, one line, no file
    r = _cli(["--blend", B["nosurf"], "--style", "text", "--svg", "x.svg"], w)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0, r.stderr
    assert "nothing to draw" in r.stderr and not os.path.exists(os.path.join(w, "x.svg"))


# ----------------------------------------------------------------------------- in process
@pytest.mark.latest_only
def test_light_energy_is_normalised(bpy_mod):
    from textart_addon.blender import convert
    from textart_addon.core.scene.shading import shade
    bpy = bpy_mod
    sc = _base(bpy, light='POINT')
    bpy.ops.object.light_add(type='SUN')
    sun = bpy.context.active_object
    sun.data.energy = 3.0
    sun.data.color = (1.0, 0.5, 0.25)
    point = next(o for o in sc.objects if o.type == 'LIGHT' and o.data.type == 'POINT')
    scene, _ = convert.scene_from_context(bpy.context)
    (light,) = scene.lights
    assert light.kind == "point" and light.energy == pytest.approx(1.0)
    assert np.allclose(light.position, (-3, -4, 4))
    both = convert.lights_from_objects([point, sun])
    assert [l.energy for l in both] == pytest.approx([1.0, 0.003])
    assert both[1].color == (1.0, 0.5, 0.25) and both[1].kind == "directional"
    assert convert.lights_from_objects([sun, point])[1].energy == pytest.approx(1000 / 3)
    # a 1000 W point light does not saturate the shading: the sphere has a full range of tones
    S = scene.surfaces[0]
    (u0, u1), (v0, v1) = S.domain
    u, v = np.meshgrid(np.linspace(u0, u1, 40), np.linspace(v0, v1, 40))
    P, N = S.evaluate(u.ravel(), v.ravel()), S.normal(u.ravel(), v.ravel())
    I = shade("cosine", P, N, scene.camera.view_dirs(P), scene.lights)
    assert (I >= 0.999).mean() < 0.05 and I.max() > 0.8 and I.min() < 0.2


@pytest.mark.latest_only
def test_ortho_camera_depth_agrees_with_bvh(bpy_mod):
    """An orthographic scene camera: the core z-buffer and the Cycles depth pass (both through
    the core camera of ``camera_from_object``) agree with BVH ray casts toward the viewer."""
    from mathutils import Vector
    from textart_addon.blender import convert
    from textart_addon.blender import depth
    from textart_addon.core.scene.visibility import zbuffer
    bpy = bpy_mod
    sc = _base(bpy, ortho=True)
    objs = [o for o in sc.objects if o.type == 'SURFACE']
    scene, _ = convert.scene_from_context(bpy.context)
    cam = scene.camera
    assert cam.is_ortho
    # depth is measured from the camera position (view_matrix passed), as Blender's Z pass
    M = np.array(sc.camera.matrix_world)
    p = np.array([[0.0, 0.0, 0.0]])
    assert cam.depth(p)[0] == pytest.approx(-(np.linalg.inv(M) @ [0, 0, 0, 1.0])[2], rel=1e-6)
    P, N = [], []
    for S in scene.surfaces:
        (u0, u1), (v0, v1) = S.domain
        u, v = np.meshgrid(np.linspace(u0, u1, 40), np.linspace(v0, v1, 40))
        P.append(S.evaluate(u.ravel(), v.ravel()))
        N.append(S.normal(u.ravel(), v.ravel()))
    P, N = np.concatenate(P), np.concatenate(N)
    fwd = np.asarray(cam.forward)
    clear = np.abs(N @ fwd) > 0.2                    # away from silhouettes
    # reference: a ray from the camera side along the view axis; visible when its first hit on
    # Blender's tessellation is the point itself (within the tessellation's chord error)
    tree = depth.scene_bvh(bpy.context, objs)
    far = 20.0
    hits = [tree.ray_cast(Vector(q - far * fwd), Vector(fwd)) for q in P]
    ref = np.array([h[0] is None or h[3] >= far - 0.03 for h in hits])
    assert 0.3 < ref[clear].mean() < 0.8
    for dm in (zbuffer(scene.surfaces, cam, resolution=600),
               depth.depth_map_for(bpy.context, 'CYCLES', cam, objs, 500)):
        agree = dm.visible(P) == ref
        assert agree[clear].mean() > 0.98 and agree.mean() > 0.88, (agree[clear].mean(), agree.mean())


def test_text_frames_keep_one_line_height(tmp_path):
    """Issue 11 item 5: an animated (growing) sphere over frames 1-5 -- the line height is the
    first frame's on every frame (no jump when another surface becomes the tallest)."""
    import bpy
    sc = _base(bpy)
    sph = bpy.data.objects["SurfSphere"]
    sc.frame_start, sc.frame_end = 1, 5
    sph.scale = (0.6, 0.6, 0.6)
    sph.keyframe_insert("scale", frame=1)
    sph.scale = (1.6, 1.6, 1.6)
    sph.keyframe_insert("scale", frame=5)
    sc.frame_set(1)
    _save(bpy, tmp_path / "grow.blend")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    r = _cli(["--blend", "grow.blend", "--style", "text", "--frames", "1-5", "--visibility", "zbuffer",
              "--frame-layout", "per-frame", "--svg", "t_####.svg", "--stats", "t.json"], tmp_path)
    assert r.returncode == 0, r.stderr
    st = json.loads((tmp_path / "t.json").read_text())
    lh = [f["line_height"] for f in st["per_frame"]]
    assert len(lh) == 5 and max(lh) - min(lh) < 1e-12, lh
    glyphs = [f["glyphs"] for f in st["per_frame"]]
    assert glyphs[-1] > glyphs[0]          # the bigger sphere holds more lines of the same height


def test_text_frames_pin_the_first_frames_layout(tmp_path):
    """Issue 11 (stable animation): a sphere that moves and stretches over frames 1-3 keeps the
    first frame's glyphs -- same count, same (u, v) of every glyph (the layout digest) -- and
    every frame's curves lie on that frame's evaluated sphere; ``--frame-layout per-frame`` lays
    every frame out anew (the digest changes)."""
    import bpy
    sc = _base(bpy)
    sph = bpy.data.objects["SurfSphere"]
    sc.frame_start, sc.frame_end = 1, 3
    sph.keyframe_insert("location", frame=1)
    sph.keyframe_insert("scale", frame=1)
    sph.location, sph.scale = (0.4, 0.0, 0.3), (1.3, 1.0, 0.8)
    sph.keyframe_insert("location", frame=3)
    sph.keyframe_insert("scale", frame=3)
    sc.frame_set(1)
    _save(bpy, tmp_path / "move.blend")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    base = ["--blend", "move.blend", "--style", "text", "--frames", "1-3", "--visibility",
            "zbuffer", "--lines", "14", "--svg", "t_####.svg"]
    r = _cli(base + ["--stats", "t.json", "--save", "out.blend"], tmp_path)
    assert r.returncode == 0, r.stderr
    per = json.loads((tmp_path / "t.json").read_text())["per_frame"]
    assert [f["layout"] for f in per] == ["computed", "pinned", "pinned"]
    assert len({f["layout_digest"] for f in per}) == 1
    assert len({f["glyphs_laid_out"] for f in per}) == 1 and per[0]["glyphs_laid_out"] > 300
    r = _cli(base[:-1] + ["p_####.svg", "--frame-layout", "per-frame", "--stats", "p.json"], tmp_path)
    assert r.returncode == 0, r.stderr
    pf = json.loads((tmp_path / "p.json").read_text())["per_frame"]
    assert [f["layout"] for f in pf] == ["computed"] * 3
    assert pf[0]["layout_digest"] == per[0]["layout_digest"] != pf[2]["layout_digest"]
    # every frame's sphere curves on that frame's sphere: |M_f^-1 p| = 1 at every node
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "out.blend"))
    objs = [o for o in bpy.data.collections["TextArt"].objects
            if o["textart_source"] == "SurfSphere"]
    assert sorted({o["textart_frame"] for o in objs}) == [1, 2, 3]
    for f in (1, 2, 3):
        bpy.context.scene.frame_set(f)
        Minv = np.linalg.inv(np.array(bpy.data.objects["SurfSphere"].matrix_world))
        P = np.concatenate([np.array([b.co[:] for b in s.bezier_points]) for o in objs
                            if o["textart_frame"] == f for s in o.data.splines])
        P = P @ Minv[:3, :3].T + Minv[:3, 3]
        assert len(P) > 1000 and np.abs(np.linalg.norm(P, axis=1) - 1.0).max() < 1e-3, f
    bpy.ops.wm.read_factory_settings(use_empty=True)


def test_hatch_frames_keep_their_seed(tmp_path):
    """Issue 11 (stable animation): hatching keeps its seed on every frame -- with noise, a scene
    that does not move gives the very same lines on frames 1 and 2 (no flicker); another seed
    gives other lines."""
    import bpy
    sc = _base(bpy)
    sc.frame_start, sc.frame_end = 1, 2
    _save(bpy, tmp_path / "still.blend")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    base = ["--blend", "still.blend", "--style", "hatch", "--visibility", "zbuffer",
            "--hatch-noise", "0.4"]
    r = _cli(base + ["--frames", "1-2", "--seed", "7", "--svg", "a_####.svg"], tmp_path)
    assert r.returncode == 0, r.stderr
    r = _cli(base + ["--frames", "1", "--seed", "8", "--svg", "b.svg"], tmp_path)
    assert r.returncode == 0, r.stderr
    a1, a2 = (tmp_path / "a_0001.svg").read_bytes(), (tmp_path / "a_0002.svg").read_bytes()
    assert a1 == a2 and _strokes(tmp_path / "a_0001.svg") > 50
    assert (tmp_path / "b.svg").read_bytes() != a1
