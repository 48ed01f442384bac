"""TextArt engine: pure numpy (+ fontTools), never imports bpy.

Public contract (docs/ARCHITECTURE.md): :class:`NurbsSurface`, :func:`compose_curve`, ``models.load``.
"""
from .errors import (TextArtError, GeometryError, FontError, LayoutError, RenderError,
                     OutputError, InputError)
from .geometry.surface import NurbsSurface


def compose_curve(surface, control_points_uv):
    """Compose a Bézier curve (control points ``(k+1, 2)`` in the surface's parameter domain)
    exactly with ``surface``; see :func:`textart_addon.core.geometry.compose.compose_curve`."""
    from .geometry.compose import compose_curve as _compose_curve
    return _compose_curve(surface, control_points_uv)


__all__ = ["NurbsSurface", "compose_curve", "TextArtError", "GeometryError", "FontError",
           "LayoutError", "RenderError", "OutputError", "InputError"]
