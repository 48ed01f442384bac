#!/usr/bin/env python3
"""TextArt batch CLI (see DESIGN.md "Batch CLI").

    python scripts/textart_batch.py --model teapot --style text --svg out.svg
    blender -b scene.blend --python scripts/textart_batch.py -- --style hatch --svg out.svg

Bad input: exit status 2, one line ``textart: error: ...`` on stderr, no output file.
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from textart_addon.core.pipeline import main  # noqa: E402

if __name__ == "__main__":
    status = main()
    if "bpy" in sys.modules and "--" in sys.argv:
        # inside Blender: sys.exit is honoured by `blender -b --python`
        sys.stdout.flush()
    sys.exit(status)
