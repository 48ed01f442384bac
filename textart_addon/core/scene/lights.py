"""Lights and the Scene bundle (surfaces + camera + lights) that every style renders."""
from __future__ import annotations

from dataclasses import field

import numpy as np

from ..errors import RenderError, InputError
from ..records import record
from ..geometry.vnorm import vnorm


def _vec3(v, what, unit=False):
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise RenderError(f"{what} must be three finite numbers, got {v!r}.")
    if unit:
        n = np.linalg.norm(a)
        if n < 1e-12:
            raise RenderError(f"{what} must not be the zero vector.")
        a = a / n
    return a


@record
class Light:
    """A light.  ``kind``: ``'directional'`` (``direction`` = unit vector TOWARD the light),
    ``'point'`` (``position``), or ``'ambient'`` (neither; adds ``energy`` everywhere).
    ``color`` is linear RGB 0..1; ``energy`` a multiplier (no distance fall-off unless
    ``falloff=True`` for point lights: energy / d²)."""
    kind: str = "directional"
    direction: object = None
    position: object = None
    color: tuple = (1.0, 1.0, 1.0)
    energy: float = 1.0
    falloff: bool = False

    def __post_init__(self):
        if self.kind not in ("directional", "point", "ambient"):
            raise RenderError(f"light kind must be 'directional', 'point' or 'ambient', got {self.kind!r}.")
        if self.kind == "directional":
            self.direction = _vec3((0, 0, 1) if self.direction is None else self.direction,
                                   "light direction", unit=True)
        elif self.kind == "point":
            if self.position is None:
                raise RenderError("a point light needs a position.")
            self.position = _vec3(self.position, "light position")
        self.color = tuple(float(c) for c in _vec3(self.color, "light colour"))
        self.energy = float(self.energy)

    @classmethod
    def directional(cls, direction, color=(1, 1, 1), energy=1.0):
        return cls("directional", direction=direction, color=color, energy=energy)

    @classmethod
    def point(cls, position, color=(1, 1, 1), energy=1.0, falloff=False):
        return cls("point", position=position, color=color, energy=energy, falloff=falloff)

    @classmethod
    def ambient(cls, energy=0.1, color=(1, 1, 1)):
        return cls("ambient", color=color, energy=energy)

    def directions(self, points):
        """Unit vectors ``(N, 3)`` from ``points (N, 3)`` toward the light (zeros for ambient)."""
        p = np.asarray(points, dtype=float)
        if self.kind == "directional":
            return np.broadcast_to(self.direction, p.shape).copy()
        if self.kind == "ambient":
            return np.zeros_like(p)
        d = self.position - p
        n = vnorm(d, axis=-1, keepdims=True)
        return d / np.where(n > 0, n, 1.0)

    def intensity(self, points):
        """Scalar energy ``(N,)`` arriving at the points (``energy``, or ``energy / d²`` with falloff)."""
        p = np.asarray(points, dtype=float)
        e = np.full(p.shape[:-1], self.energy)
        if self.kind == "point" and self.falloff:
            d2 = np.sum((self.position - p) ** 2, axis=-1)
            e = e / np.maximum(d2, 1e-12)
        return e


@record
class Scene:
    """What a style renders: ``surfaces`` (list of NurbsSurface), ``camera``, ``lights`` (list of
    :class:`Light`; ambient lights allowed), ``names`` (one per surface, default from ``.name``),
    ``ambient`` (extra ambient term, 0..1), ``meta`` (free dict, e.g. model name)."""
    surfaces: list
    camera: object
    lights: list = field(default_factory=list)
    names: list | None = None
    ambient: float = 0.0
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.surfaces = list(self.surfaces)
        if not self.surfaces:
            raise InputError("the scene has no surfaces to draw.")
        self.lights = list(self.lights)
        if self.names is None:
            self.names = [getattr(s, "name", None) or f"surface{i}" for i, s in enumerate(self.surfaces)]
        else:
            self.names = [str(n) for n in self.names]
            if len(self.names) != len(self.surfaces):
                raise InputError(f"{len(self.names)} names given for {len(self.surfaces)} surfaces.")

    @property
    def directional_lights(self):
        return [l for l in self.lights if l.kind != "ambient"]

    @property
    def ambient_total(self):
        """``ambient`` plus the energy of every ambient light."""
        return float(self.ambient + sum(l.energy for l in self.lights if l.kind == "ambient"))

    @property
    def page_size(self):
        return self.camera.page_size

    def bbox(self):
        """``(2, 3)`` world bbox of every surface."""
        boxes = np.array([s.bbox() for s in self.surfaces])
        return np.stack([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])


__all__ = ["Light", "Scene"]
