"""Run the scripts with the project's own interpreter.

``python scripts/X.py`` with a Python that lacks the project's packages (fontTools, numpy) is
re-executed with ``.venv/bin/python`` (made by ``scripts/setup.sh``), so the README's commands work
whichever ``python`` is first on PATH. Never inside Blender (``bpy`` already imported), and only
when ``.venv`` exists; otherwise a clear message says to run ``./scripts/setup.sh``.
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def ensure(required=("numpy", "fontTools")):
    if "bpy" in sys.modules or os.environ.get("TEXTART_NO_REEXEC"):
        return
    try:
        for name in required:
            __import__(name)
        return
    except ImportError as exc:
        missing = exc.name
    venv = os.path.join(ROOT, ".venv")
    py = os.path.join(venv, "bin", "python")
    if os.path.exists(py) and os.path.realpath(sys.prefix) != os.path.realpath(venv):
        os.environ["TEXTART_NO_REEXEC"] = "1"          # at most once
        os.execv(py, [py] + sys.argv)
    sys.stderr.write(f"textart: error: Python package {missing!r} is missing; run ./scripts/setup.sh "
                     f"(it makes .venv) and use .venv/bin/python.\n")
    sys.exit(2)
