#!/usr/bin/env python
"""Build the TextArt Blender extension zip with Blender's own extension builder.

    python scripts/build_extension.py --output-dir DIR            # one zip per platform
    python scripts/build_extension.py --platform current          # this machine's platform only

Stages ``blender_manifest.toml`` next to the add-on's ``__init__.py`` (the contents of
``textart_addon/``) plus the bundled wheels of ``./wheels/`` in a temporary directory, runs
``blender_ext.py validate`` and ``blender_ext.py build --split-platforms`` (shipped with the
``bpy`` module / Blender), and prints the paths of the zips (``textart-<version>-<platform>.zip``,
each with only the wheels of its platform: the plotter's vpype, scipy and shapely are binary).
Missing wheels listed in the manifest are fetched once with ``pip download`` into ``./wheels/``
(a gitignored cache). Caches (``__pycache__``, ``*.pyc``) are never staged.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = ROOT / "blender_manifest.toml"
ADDON = ROOT / "textart_addon"
WHEELS = ROOT / "wheels"
_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo", ".pytest_cache", ".*", "*.blend1")

# wheel file name -> pip download arguments (used only when the wheel is missing)
_WHEEL_RE = re.compile(r"^(?P<name>[A-Za-z0-9_.]+)-(?P<ver>[^-]+)-(?P<py>[^-]+)-(?P<abi>[^-]+)-(?P<plat>.+)\.whl$")


def manifest_text() -> str:
    return MANIFEST.read_text(encoding="utf-8")


def manifest_version() -> str:
    m = re.search(r'^version\s*=\s*"([^"]+)"', manifest_text(), re.M)
    if not m:
        raise SystemExit("build_extension: blender_manifest.toml has no version")
    return m.group(1)


def manifest_wheels() -> list[str]:
    m = re.search(r"^wheels\s*=\s*\[(.*?)\]", manifest_text(), re.M | re.S)
    if not m:
        return []
    return re.findall(r'"([^"]+)"', m.group(1))


def find_blender_ext() -> Path:
    """Path of Blender's ``blender_ext.py`` (from the ``bpy`` module or ``$BLENDER_EXT``)."""
    env = os.environ.get("BLENDER_EXT")
    if env and Path(env).is_file():
        return Path(env)
    import importlib.util
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.origin:
        raise SystemExit("build_extension: the bpy module is not installed (or set $BLENDER_EXT)")
    base = Path(spec.origin).parent
    hits = sorted(base.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not hits:
        raise SystemExit(f"build_extension: blender_ext.py not found under {base}")
    return hits[-1]


class WheelFetchError(SystemExit):
    """A wheel the manifest lists could not be downloaded (PyPI unreachable?)."""


def ensure_wheels(wheels: list[str]) -> None:
    """Download every wheel the manifest lists but ``./wheels/`` lacks (``pip download``, one
    call per set of platform tags: the pure wheels together)."""
    groups: dict[tuple, list] = {}
    for rel in wheels:
        path = ROOT / rel
        if path.is_file():
            continue
        m = _WHEEL_RE.match(path.name)
        if not m:
            raise SystemExit(f"build_extension: cannot parse wheel name {path.name}")
        key = ("any",) if m["plat"] == "any" else (m["abi"], m["plat"])
        groups.setdefault(key, []).append((path, f"{m['name']}=={m['ver']}"))
    for key, items in groups.items():
        dest = items[0][0].parent
        dest.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "pip", "download", "-q", "--disable-pip-version-check",
               "--no-deps", "--only-binary=:all:", "-d", str(dest), "--python-version", "3.11"]
        if key == ("any",):
            cmd += ["--platform", "any"]
        else:
            cmd += ["--implementation", "cp", "--abi", key[0]]
            for plat in key[1].split("."):
                cmd += ["--platform", plat]
        print("build_extension: fetching", ", ".join(p.name for p, _ in items), flush=True)
        proc = subprocess.run(cmd + [req for _, req in items], capture_output=True, text=True)
        missing = [p.name for p, _ in items if not p.is_file()]
        if proc.returncode != 0 or missing:
            raise WheelFetchError(f"build_extension: pip could not download {', '.join(missing) or 'the wheels'}: "
                                  + (proc.stderr.strip().splitlines() or ["no file"])[-1])


def manifest_platforms() -> list[str]:
    m = re.search(r"^platforms\s*=\s*\[(.*?)\]", manifest_text(), re.M | re.S)
    return re.findall(r'"([^"]+)"', m.group(1)) if m else []


def _blender_ext_module():
    import importlib.util
    spec = importlib.util.spec_from_file_location("_textart_blender_ext", find_blender_ext())
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def current_platform() -> str:
    """This machine's Blender platform name (``linux-x64``, ``windows-x64``, ``macos-arm64`` ...)."""
    return _blender_ext_module().platform_from_this_system()


def wheels_for(platforms: list[str]) -> list[str]:
    """The manifest's wheels that any of ``platforms`` installs (Blender's own rule)."""
    be = _blender_ext_module()
    return [w for w in manifest_wheels()
            if any(be.blender_platform_compatible_with_wheel_platform_from_filepath(p, w) for p in platforms)]


def _manifest_for(platforms: list[str], wheels: list[str]) -> str:
    """The manifest text with ``platforms`` and ``wheels`` replaced."""
    text = manifest_text()
    body = "".join(f'  "{w}",\n' for w in wheels)
    text = re.sub(r"^wheels\s*=\s*\[.*?\]", "wheels = [\n" + body + "]", text, count=1, flags=re.M | re.S)
    plats = "platforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]"
    return re.sub(r"^platforms\s*=\s*\[.*?\]", plats, text, count=1, flags=re.M | re.S)


def stage(dest: Path, platforms: list[str] | None = None) -> Path:
    """Copy the extension's files into ``dest`` (manifest next to ``__init__.py``) with the
    wheels of ``platforms`` (default: every platform the manifest declares)."""
    platforms = platforms or manifest_platforms()
    wheels = wheels_for(platforms) if platforms else manifest_wheels()
    ensure_wheels(wheels)
    shutil.copytree(ADDON, dest, ignore=_IGNORE)
    (dest / "blender_manifest.toml").write_text(_manifest_for(platforms, wheels), encoding="utf-8")
    for rel in wheels:
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, target)
    return dest


def run_ext(args: list[str]) -> None:
    cmd = [sys.executable, str(find_blender_ext())] + args
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit("build_extension: {} failed:\n{}{}".format(
            args[0], proc.stdout, proc.stderr))


def build_all(output_dir: str | os.PathLike, platforms: list[str] | None = None) -> list[Path]:
    """Stage, validate and build one zip per platform (Blender's ``--split-platforms``: each
    zip holds only its platform's wheels); returns their paths."""
    out = Path(output_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    platforms = platforms or manifest_platforms()
    unknown = sorted(set(platforms) - set(manifest_platforms()))
    if unknown:
        raise SystemExit(f"build_extension: the manifest declares no platform {', '.join(unknown)} "
                         f"({', '.join(manifest_platforms())})")
    with tempfile.TemporaryDirectory(prefix="textart_ext_") as tmp:
        src = stage(Path(tmp) / "textart", platforms)
        run_ext(["validate", str(src)])
        run_ext(["build", "--source-dir", str(src), "--output-dir", str(out), "--split-platforms"])
    stem = f"textart-{manifest_version()}"
    zips = [out / f"{stem}-{p.replace('-', '_')}.zip" for p in platforms]
    missing = [z.name for z in zips if not z.is_file()]
    if missing:
        raise SystemExit(f"build_extension: the builder wrote no {', '.join(missing)}")
    return zips


def build(output_dir: str | os.PathLike, platform: str = "current") -> Path:
    """The zip for one ``platform`` (``"current"``: this machine's); returns its path."""
    return build_all(output_dir, [current_platform() if platform == "current" else platform])[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output-dir", default=str(ROOT / "dist"), help="where the zips go (default ./dist)")
    ap.add_argument("--platform", action="append", metavar="P",
                    help="build only for P (linux-x64, windows-x64, macos-arm64, macos-x64 or 'current'; "
                         "repeatable; default: every platform of the manifest)")
    a = ap.parse_args(argv)
    plats = [current_platform() if p == "current" else p for p in (a.platform or [])] or None
    for z in build_all(a.output_dir, plats):
        print(z)
    return 0


if __name__ == "__main__":
    import _venv  # noqa: E402  (run as a script: the project's interpreter)
    _venv.ensure(("numpy", "bpy"))
    sys.exit(main())
