"""The extension bundles vpype for the plotter export: the zip for this platform carries vpype,
vpype-gcode and their dependencies as wheels (pure, or this platform's binary ones; never numpy,
Blender has it), and the add-on's plotter path runs with ONLY those wheels (plus numpy) on
sys.path: an isolated interpreter (-I -S), nothing of the venv's site-packages."""
import json
import os
import subprocess
import sys
import zipfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _be():
    import importlib.util
    spec = importlib.util.spec_from_file_location("build_extension_p",
                                                  os.path.join(ROOT, "scripts", "build_extension.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def zip_path(tmp_path_factory):
    be = _be()
    try:
        return be.build(tmp_path_factory.mktemp("dist")), be
    except be.WheelFetchError as e:         # only when PyPI cannot be reached
        pytest.skip(f"wheels not cached and PyPI unreachable: {e}")


CHILD = r'''
import json, sys, tempfile, os
sys.path[:0] = sys.argv[1].split(os.pathsep)
import numpy as np
import textart_ext
from textart_ext.core.drawing import Drawing
from textart_ext.core.plotter import PlotterOptions, plot, write_plot
import vpype, vpype_gcode, scipy, shapely
d = Drawing((60.0, 40.0))
t = np.linspace(0, 2 * np.pi, 80)
d.add_many([np.stack([30 + 10 * np.cos(t), 20 + 10 * np.sin(t)], 1),
            np.stack([np.linspace(5, 55, 20), np.full(20, 5.0)], 1)],
           kind="polyline", width=0.9, color=(0, 0, 0), layer="text", style="text")
r = plot(d, PlotterOptions(pen=0.3))
out = tempfile.mkdtemp()
files = write_plot(r, svg=os.path.join(out, "p.svg"), hpgl=os.path.join(out, "p.hpgl"),
                   gcode=os.path.join(out, "p.gcode"))
print("RESULT" + json.dumps({
    "files": {os.path.basename(f): os.path.getsize(f) for f in files},
    "lines": r.stats["after"]["pen_lifts"],
    "mods": {m.__name__: m.__file__ for m in (vpype, vpype_gcode, scipy, shapely, textart_ext)},
    "site": [p for p in sys.path if "site-packages" in p]}))
'''


def test_zip_bundles_vpype_wheels_for_its_platform(zip_path):
    path, be = zip_path
    plat = be.current_platform()
    assert path.name == f"textart-{be.manifest_version()}-{plat.replace('-', '_')}.zip"
    names = zipfile.ZipFile(path).namelist()
    wheels = [n[len("wheels/"):] for n in names if n.startswith("wheels/")]
    for dist in ("vpype-1.15.0", "vpype_gcode-0.13.0", "scipy-", "shapely-", "svgelements-", "click-",
                 "asteval-", "cachetools-", "multiprocess-", "dill-", "pnoise-", "pyphen-", "svgwrite-",
                 "tomli-", "fonttools-"):
        assert any(w.startswith(dist) for w in wheels), dist
    assert not any(w.startswith("numpy-") for w in wheels)        # Blender's own numpy
    ext = _be()._blender_ext_module()
    assert all(ext.blender_platform_compatible_with_wheel_platform_from_filepath(plat, w) for w in wheels)
    assert len(wheels) == len(be.wheels_for([plat]))
    import tomllib
    man = tomllib.loads(zipfile.ZipFile(path).read("blender_manifest.toml").decode())
    assert man["platforms"] == [plat]
    assert set(be.manifest_platforms()) == {"linux-x64", "windows-x64", "macos-arm64", "macos-x64"}
    proc = subprocess.run([sys.executable, str(be.find_blender_ext()), "validate", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_plotter_runs_on_the_bundled_wheels_alone(zip_path, tmp_path):
    path, _ = zip_path
    import numpy
    site, pkg = tmp_path / "site", tmp_path / "pkg" / "textart_ext"
    with zipfile.ZipFile(path) as z:
        z.extractall(pkg)
        wheels = [n for n in z.namelist() if n.startswith("wheels/") and n.endswith(".whl")]
    for w in wheels:                         # a wheel is a zip of its site-packages files
        zipfile.ZipFile(pkg / w).extractall(site)
    npdir = tmp_path / "np"
    npdir.mkdir()
    src = os.path.dirname(os.path.dirname(numpy.__file__))
    for name in ("numpy", "numpy.libs"):
        if os.path.exists(os.path.join(src, name)):
            os.symlink(os.path.join(src, name), npdir / name)
    paths = os.pathsep.join(map(str, (tmp_path / "pkg", site, npdir)))
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    proc = subprocess.run([sys.executable, "-I", "-S", "-c", CHILD, paths], capture_output=True,
                          text=True, env=env, cwd=str(tmp_path), timeout=300)
    line = [l for l in proc.stdout.splitlines() if l.startswith("RESULT")]
    assert line, proc.stdout[-3000:] + proc.stderr[-3000:]
    res = json.loads(line[0][6:])
    assert res["site"] == []                                      # no site-packages at all
    for name, f in res["mods"].items():
        root = pkg.parent if name == "textart_ext" else site
        assert f.startswith(str(root)), (name, f)
    assert res["files"]["p.svg"] > 500 and res["files"]["p.hpgl"] > 100 and res["files"]["p.gcode"] > 100
    assert res["lines"] >= 4                 # 0.9 mm strokes, 0.3 mm pen: 3 passes each


INSTALL = r'''
import json, os, sys
import numpy as np
import bpy
zip_path, user = sys.argv[1], sys.argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
res = bpy.ops.extensions.package_install_files(filepath=zip_path, repo='user_default',
                                                enable_on_install=True)
site = [d for d, _, _ in os.walk(user) if os.path.basename(d) == "site-packages"]   # under .local
found = {m: [s for s in site if os.path.isdir(os.path.join(s, m))] for m in ("vpype", "vpype_gcode", "scipy", "shapely", "svgelements", "numpy")}
bpy.ops.surface.primitive_nurbs_surface_sphere_add()
bpy.ops.object.camera_add(location=(0, -6, 0), rotation=(np.pi / 2, 0, 0))
bpy.context.scene.camera = bpy.context.active_object
bpy.ops.object.light_add(type='SUN', rotation=(1.0, 0, 0))
s = bpy.context.scene.textart
s.style, s.visibility, s.resolution = 'HATCH', 'ZBUFFER', 300
s.plotter_pens = "0.2,0.5"
out = os.path.join(os.getcwd(), "sphere.hpgl")
r = bpy.ops.textart.export_plotter(filepath=out)
print("RESULT" + json.dumps({"install": sorted(res), "found": found, "export": sorted(r),
                             "hpgl": open(out).read()[:8], "module": type(s).__module__}))
'''


def test_blender_installs_the_bundled_wheels_and_exports(zip_path, tmp_path):
    """Blender's own installer unpacks the zip's wheels into the user's extension site-packages
    (vpype, scipy, shapely there; numpy not: Blender's); Export for Plotter runs from the
    installed copy."""
    path, _ = zip_path
    user = tmp_path / "user"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    env.pop("PYTHONPATH", None)
    proc = subprocess.run([sys.executable, "-c", INSTALL, str(path), str(user)], capture_output=True,
                          text=True, env=env, cwd=str(tmp_path), timeout=300)
    line = [l for l in proc.stdout.splitlines() if l.startswith("RESULT")]
    assert line, proc.stdout[-3000:] + proc.stderr[-3000:]
    res = json.loads(line[0][6:])
    assert res["install"] == ["FINISHED"] and res["export"] == ["FINISHED"]
    assert res["module"].startswith("bl_ext.user_default.textart")
    for m in ("vpype", "vpype_gcode", "scipy", "shapely", "svgelements"):
        assert res["found"][m] and res["found"][m][0].startswith(str(user)), (m, res["found"])
    assert res["found"]["numpy"] == []
    assert res["hpgl"].startswith("IN;DF;")
