"""TextArt: line art of NURBS surfaces (half-toned text and isoparametric hatching).

Blender entry point. Nothing here imports ``bpy`` at module import time, so the package (and its
``core`` engine) is importable without Blender; the Blender layer (``ui``) is loaded by
:func:`register` only.
"""


def register():
    from . import ui
    ui.register()


def unregister():
    from . import ui
    ui.unregister()
