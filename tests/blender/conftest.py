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
def addon(bpy_mod):
    """The bpy module with TextArt registered (once per process; registration stays)."""
    import textart_addon
    if not hasattr(bpy_mod.types.Scene, "textart"):
        textart_addon.register()
    yield bpy_mod


@pytest.fixture
def blank(bpy_mod):
    """An empty factory-settings scene (no objects)."""
    bpy_mod.ops.wm.read_factory_settings(use_empty=True)
    return bpy_mod.context.scene


def pytest_configure(config):
    config.addinivalue_line("markers", "latest_only: runs on the newest bpy only (scripts/test.sh "
                                       "deselects it on the older versions of the matrix)")


def pytest_sessionfinish(session, exitstatus):
    session.config._textart_exit = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """Leave without Python's interpreter teardown once bpy was imported: bpy 4.5's exit hangs
    (its leak detector loops on freed static memory). Everything is reported by now."""
    if "bpy" in sys.modules and hasattr(config, "_textart_exit"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(config._textart_exit)
