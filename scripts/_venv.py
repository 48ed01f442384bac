"""Run the scripts with the project's own interpreter and this checkout's package.

``python scripts/X.py`` with a Python that lacks the project's packages (fontTools, numpy) is
re-executed with ``.venv/bin/python`` (made by ``scripts/setup.sh``), so the README's commands work
whichever ``python`` is first on PATH. Never inside Blender (``bpy`` already imported), and only
when ``.venv`` exists; otherwise a clear message says to run ``./scripts/setup.sh``.

Importing this module also makes ``import textart_addon`` give *this checkout's* package: the
venv has it installed editable (``pip install -e .``), and inside the ``blender`` program (whose
Python knows nothing of the venv) the package is loaded from its folder by an import spec — no
``sys.path`` edits.
"""
import importlib.util
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE_DIR = os.path.join(ROOT, "textart_addon")


def ensure(required=("numpy", "fontTools")):
    if "bpy" in sys.modules or os.environ.get("TEXTART_NO_REEXEC"):
        return
    missing = next((name for name in required if importlib.util.find_spec(name) is None), None)
    if missing is None:         # found, not imported: a run imports only what it needs
        return
    venv = os.path.join(ROOT, ".venv")
    py = os.path.join(venv, "bin", "python")
    if os.path.exists(py) and os.path.realpath(sys.prefix) != os.path.realpath(venv):
        os.environ["TEXTART_NO_REEXEC"] = "1"          # at most once
        os.execv(py, [py] + sys.argv)
    sys.stderr.write(f"textart: error: Python package {missing!r} is missing; run ./scripts/setup.sh "
                     f"(it makes .venv) and use .venv/bin/python.\n")
    sys.exit(2)


def import_project():
    """Make ``textart_addon`` this checkout's package (loaded from :data:`PACKAGE_DIR` when the
    interpreter finds none, or another checkout's)."""
    mod = sys.modules.get("textart_addon")
    if mod is not None:
        return mod
    spec = importlib.util.find_spec("textart_addon")
    here = os.path.realpath(PACKAGE_DIR)
    if spec is None or not spec.submodule_search_locations or \
            os.path.realpath(list(spec.submodule_search_locations)[0]) != here:
        spec = importlib.util.spec_from_file_location(
            "textart_addon", os.path.join(PACKAGE_DIR, "__init__.py"),
            submodule_search_locations=[PACKAGE_DIR])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["textart_addon"] = mod
    spec.loader.exec_module(mod)
    return mod


import_project()
