"""What a picture is made of besides the surfaces: the camera (page map), lights and the
:class:`Scene` bundle, per-point shading, and visibility (depth maps, ray casts)."""
from .lights import Light, Scene

__all__ = ["Light", "Scene"]
