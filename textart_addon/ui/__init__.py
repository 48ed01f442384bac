"""Blender layer of TextArt (everything that imports bpy): settings, operators, panels, output.

``register()`` / ``unregister()`` are called by the add-on's top-level ``register()``.
"""
import bpy

from . import properties
from . import operators
from . import panels
from . import presets
from . import preferences
from . import frames
from . import plotter

_classes = (properties.classes + presets.classes + operators.classes + panels.classes
            + preferences.classes + frames.classes + plotter.classes)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(_classes)


def register():
    _register_classes()
    properties.register()
    plotter.register_menu()


def unregister():
    plotter.unregister_menu()
    properties.unregister()
    _unregister_classes()
