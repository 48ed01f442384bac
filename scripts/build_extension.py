#!/usr/bin/env python
"""Build the TextArt Blender extension zip with Blender's own extension builder.

    python scripts/build_extension.py --output-dir DIR        # writes DIR/textart-<version>.zip

Stages ``blender_manifest.toml`` next to the add-on's ``__init__.py`` (the contents of
``textart_addon/``) plus the bundled wheels of ``./wheels/`` in a temporary directory, runs
``blender_ext.py validate`` and ``blender_ext.py build`` (shipped with the ``bpy`` module /
Blender), and prints the path of the zip. Missing wheels listed in the manifest are fetched once
with ``pip download`` into ``./wheels/``. Caches (``__pycache__``, ``*.pyc``) are never staged.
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


def ensure_wheels(wheels: list[str]) -> None:
    """Download every wheel the manifest lists but ``./wheels/`` lacks (``pip download``)."""
    for rel in wheels:
        path = ROOT / rel
        if path.is_file():
            continue
        m = _WHEEL_RE.match(path.name)
        if not m:
            raise SystemExit(f"build_extension: cannot parse wheel name {path.name}")
        path.parent.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "pip", "download", "-q", "--disable-pip-version-check",
               "--no-deps", "--only-binary=:all:", "-d", str(path.parent),
               f"{m['name']}=={m['ver']}"]
        if m["plat"] == "any":
            cmd += ["--python-version", "3.11", "--platform", "any"]
        else:
            cmd += ["--python-version", "3.11", "--implementation", "cp", "--abi", m["abi"]]
            for plat in m["plat"].split("."):
                cmd += ["--platform", plat]
        print("build_extension: fetching", path.name, flush=True)
        subprocess.run(cmd, check=True)
        if not path.is_file():
            raise SystemExit(f"build_extension: pip did not produce {path.name}")


def stage(dest: Path) -> Path:
    """Copy the extension's files into ``dest`` (manifest next to ``__init__.py``)."""
    wheels = manifest_wheels()
    ensure_wheels(wheels)
    shutil.copytree(ADDON, dest, ignore=_IGNORE)
    shutil.copy2(MANIFEST, dest / "blender_manifest.toml")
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


def build(output_dir: str | os.PathLike, *, split_platforms: bool = False) -> Path:
    """Stage, validate and build; returns the path of the zip written into ``output_dir``."""
    out = Path(output_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="textart_ext_") as tmp:
        src = stage(Path(tmp) / "textart")
        run_ext(["validate", str(src)])
        before = set(out.glob("*.zip"))
        extra = ["--split-platforms"] if split_platforms else []
        run_ext(["build", "--source-dir", str(src), "--output-dir", str(out)] + extra)
    name = f"textart-{manifest_version()}.zip"
    zip_path = out / name
    if not zip_path.is_file():
        made = sorted(set(out.glob("*.zip")) - before) or sorted(out.glob("textart-*.zip"))
        if not made:
            raise SystemExit("build_extension: the builder wrote no zip")
        zip_path = made[-1]
    return zip_path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output-dir", default=str(ROOT / "dist"), help="where the zip goes (default ./dist)")
    ap.add_argument("--split-platforms", action="store_true", help="one zip per platform")
    a = ap.parse_args(argv)
    print(build(a.output_dir, split_platforms=a.split_platforms))
    return 0


if __name__ == "__main__":
    import _venv  # noqa: E402  (run as a script: the project's interpreter)
    _venv.ensure(("numpy", "bpy"))
    sys.exit(main())
