#!/usr/bin/env python3
"""TextArt batch CLI (the flags: ``--help``; the code: textart_addon/cli, docs/ARCHITECTURE.md).

    python scripts/textart_batch.py --model teapot --style text --svg out.svg
    python scripts/textart_batch.py --model table --style hatch --outline --png out.png (+ silhouettes/boundaries)
    python scripts/textart_batch.py --blend scene.blend --style hatch --svg out.svg      (bpy module)
    python scripts/textart_batch.py --blend anim.blend --frames 1-24 --svg f_####.svg --save out.blend
    blender -b scene.blend --python scripts/textart_batch.py -- --style hatch --svg out.svg

With a Blender scene (``--blend FILE``, or inside Blender: the open file): every visible SURFACE
object, seen by the scene camera, lit by the first light (``--view`` / ``--light`` override them;
no light: a light from the viewer's upper left and a warning). ``--frames 5 | 1-24 | 1-10:2``
evaluates the scene at each frame; ``####`` in an output path is the zero-padded frame number
(required when there are several frames; a ``--stats`` path without ``#`` gets one JSON for all
frames). ``--save OUT.blend`` saves a copy with the result curves in the "TextArt" collection
(the input file and the source objects are not modified).

Bad input: exit status 2, one line ``textart: error: ...`` on stderr, no output file.
"""
import gc
import importlib.util
import os
import sys

# no cyclic garbage collection while the modules load (numpy and ours: ~60 collections that find
# nothing, 10-20 ms of a 1.6k hatch run), then those objects are frozen out of every later
# collection; the run itself is collected as usual.  Not inside Blender: its objects aren't ours.
_loading = "bpy" not in sys.modules and gc.isenabled()
if _loading:
    gc.disable()

# one BLAS thread: the numpy work here is many small products, where OpenBLAS's threads only
# spin and wait (64 4x4 inversions: 0.3 ms on one thread, up to 0.6 s with two on a busy
# machine); set before numpy is first imported
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# scripts/_venv.py by its path: inside the blender program the script's folder is not importable
_spec = importlib.util.spec_from_file_location(
    "_venv", os.path.join(os.path.dirname(os.path.abspath(__file__)), "_venv.py"))
_venv = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_venv)
_venv.ensure()

from textart_addon.cli import main  # noqa: E402
from textart_addon.cli.command import exit_process  # noqa: E402

if _loading:
    gc.freeze()
    gc.enable()

if __name__ == "__main__":
    status = main()
    if "bpy" in sys.modules and "--" in sys.argv:
        # inside Blender: sys.exit is honoured by `blender -b --python`
        sys.stdout.flush()
    exit_process(status)
