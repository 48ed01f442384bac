"""Fixtures for the Blender tests: one bpy module per pytest process (bpy can be imported once).

Tests here are skipped when the ``bpy`` module is not installed. ``blank`` resets Blender to an
empty factory scene before a test.
"""
import importlib.util
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

HAVE_BPY = importlib.util.find_spec("bpy") is not None


def pytest_collection_modifyitems(config, items):
    if HAVE_BPY:
        return
    skip = pytest.mark.skip(reason="the bpy module is not installed")
    here = os.path.dirname(os.path.abspath(__file__))
    for item in items:
        if str(item.fspath).startswith(here):
            item.add_marker(skip)


@pytest.fixture
def bpy_mod():
    import bpy
    return bpy


@pytest.fixture
def blank(bpy_mod):
    """An empty factory-settings scene (no objects)."""
    bpy_mod.ops.wm.read_factory_settings(use_empty=True)
    return bpy_mod.context.scene
