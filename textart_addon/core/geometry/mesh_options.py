"""Options of the mesh surface kind (a small frozen dataclass until the typed options model
lands; then these fields move there)."""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError

PROJECTIONS = ("smart", "cube", "sphere", "cylinder")


@dataclass(frozen=True)
class MeshOptions:
    """``uv_map``: UV map to use (None: the active one); ``projection``: Blender's automatic
    unwrap for meshes without a UV map ('smart', 'cube', 'sphere', 'cylinder'; None: such meshes
    are reported and skipped); ``max_triangles``: larger meshes are refused."""
    uv_map: str | None = None
    projection: str | None = None
    max_triangles: int = 4_000_000

    def __post_init__(self):
        if self.projection not in (None,) + PROJECTIONS:
            raise InputError(f"--uv-projection must be one of {', '.join(PROJECTIONS)}, "
                             f"got {self.projection!r}.")
        if not (isinstance(self.max_triangles, int) and self.max_triangles > 0):
            raise InputError(f"max_triangles must be a positive integer, got {self.max_triangles!r}.")
