"""Public contract location (``textart_addon.ui.convert.surfaces_from_object``); the code lives
in :mod:`textart_addon.blender.convert`."""
from ..blender.convert import *  # noqa: F401,F403
from ..blender.convert import surfaces_from_object  # noqa: F401
