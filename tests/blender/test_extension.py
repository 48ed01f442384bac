"""Build the extension zip with Blender's builder, validate it, install and enable it headless in an
isolated BLENDER_USER_RESOURCES (a subprocess, so the variable applies before bpy is imported),
and run its operators from the installed copy."""
import json
import os
import subprocess
import sys
import zipfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

CHILD = r'''
import json, sys
import numpy as np
import bpy
zip_path = sys.argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
res = bpy.ops.extensions.package_install_files(filepath=zip_path, repo='user_default',
                                                enable_on_install=True)
out = {"install": sorted(res)}
import addon_utils
out["enabled"] = sorted(m for m in bpy.context.preferences.addons.keys() if "textart" in m)
out["has_settings"] = hasattr(bpy.types.Scene, "textart")
bpy.ops.surface.primitive_nurbs_surface_sphere_add()
bpy.ops.object.camera_add(location=(0, -6, 0), rotation=(np.pi / 2, 0, 0))
bpy.context.scene.camera = bpy.context.active_object
bpy.ops.object.light_add(type='SUN', rotation=(1.0, 0, 0))
s = bpy.context.scene.textart
s.style = 'HATCH'
s.output = 'CURVES'
s.visibility = 'CYCLES'
s.resolution = 300
out["generate"] = sorted(bpy.ops.textart.generate())
objs = bpy.data.collections["TextArt"].objects
out["objects"] = [(o.type, o["textart_source"], len(o.data.splines)) for o in objs]
mod = sys.modules[type(s).__module__]
out["module"] = mod.__name__
out["module_file"] = mod.__file__
print("RESULT" + json.dumps(out))
'''


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    import importlib.util
    spec = importlib.util.spec_from_file_location("build_extension",
                                                  os.path.join(ROOT, "scripts", "build_extension.py"))
    build_extension = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build_extension)
    out = tmp_path_factory.mktemp("dist")
    try:
        return build_extension.build(out), build_extension
    except build_extension.WheelFetchError as e:     # only when PyPI cannot be reached
        pytest.skip(f"wheels not cached and PyPI unreachable: {e}")


@pytest.mark.latest_only
def test_zip_layout(built):
    zip_path, be = built
    # one zip per platform (build_extension builds this machine's here; the plotter's wheels)
    assert zip_path.name == f"textart-{be.manifest_version()}-{be.current_platform().replace('-', '_')}.zip"
    names = zipfile.ZipFile(zip_path).namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names   # manifest beside __init__
    assert "core/geometry/surface.py" in names and "ui/convert.py" in names and "blender/convert.py" in names
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc") or n.startswith("tests/")]
    assert any(n.startswith("wheels/fonttools-") for n in names)
    # the builder's own validator accepts the zip
    proc = subprocess.run([sys.executable, str(be.find_blender_ext()), "validate", str(zip_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_manifest_fields():
    import tomllib
    with open(os.path.join(ROOT, "blender_manifest.toml"), "rb") as fh:
        m = tomllib.load(fh)
    assert m["schema_version"] == "1.0.0" and m["id"] == "textart" and m["type"] == "add-on"
    assert m["version"] == "0.1.0" and m["blender_version_min"] == "4.2.0"
    assert len(m["tagline"]) <= 64 and m["tagline"][-1] not in ".!?"
    assert m["license"] == ["SPDX:GPL-3.0-or-later"] and "files" in m["permissions"]


def test_install_enable_and_run(built, tmp_path):
    zip_path, _ = built
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    env.pop("PYTHONPATH", None)
    proc = subprocess.run([sys.executable, "-c", CHILD, str(zip_path)], capture_output=True,
                          text=True, env=env, cwd=str(tmp_path), timeout=300)
    line = [l for l in proc.stdout.splitlines() if l.startswith("RESULT")]
    assert line, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = json.loads(line[0][6:])
    assert out["install"] == ["FINISHED"]
    assert out["enabled"] == ["bl_ext.user_default.textart"] and out["has_settings"]
    assert out["generate"] == ["FINISHED"]
    assert out["module"].startswith("bl_ext.user_default.textart")
    assert out["module_file"].startswith(str(tmp_path / "user"))     # the installed copy ran
    assert len(out["objects"]) == 1 and out["objects"][0][0] == 'CURVE' and out["objects"][0][2] > 5


def test_package_imports_without_bpy():
    code = ("import sys, textart_addon, textart_addon.core; "
            "assert 'bpy' not in sys.modules and 'mathutils' not in sys.modules; "
            "assert callable(textart_addon.register) and callable(textart_addon.unregister); print('ok')")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.stdout.strip() == "ok", proc.stderr


@pytest.mark.latest_only
def test_teapot_blend_roundtrip(tmp_path):
    """make_teapot_blend.py saves 32 surface objects + camera + sun; reading it back through
    ui.convert.scene_from_blend gives 32 surfaces that match core.models.load('teapot')."""
    import numpy as np
    out = tmp_path / "teapot.blend"
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "make_teapot_blend.py"),
                           "--output", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and out.is_file(), proc.stderr[-2000:]
    code = (
        "import sys, json, numpy as np\n"
        "from textart_addon.blender.convert import scene_from_blend\n"
        "from textart_addon.core import models\n"
        f"sc = scene_from_blend({str(out)!r})\n"
        "ref = {s.name: s for s in models.load('teapot')}\n"
        "u = np.linspace(0, 1, 7)\n"
        "err = max(float(np.abs(s.evaluate(u[:, None], u[None, :]) - ref[s.name].evaluate(u[:, None], u[None, :])).max()) for s in sc.surfaces)\n"
        "print('RESULT' + json.dumps(dict(n=len(sc.surfaces), lights=[l.kind for l in sc.lights], err=err)))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    line = [l for l in proc.stdout.splitlines() if l.startswith("RESULT")]
    assert line, proc.stderr[-2000:]
    res = json.loads(line[0][6:])
    assert res["n"] == 32 and res["lights"] == ["directional"] and res["err"] < 1e-5
