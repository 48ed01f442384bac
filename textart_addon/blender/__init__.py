"""Blender adapter (imports bpy): reads objects into core surfaces, renders Blender's depth pass,
builds result objects, and runs batch jobs on .blend files.  The user interface (properties,
operators, panels, presets, preferences) lives in :mod:`textart_addon.ui`."""
