"""The typed options of TextArt: one frozen dataclass per concern, each field with its default,
bounds, unit and help (:mod:`.models`), validated once when built (:mod:`.base`).  The batch CLI
flags and the Blender panel properties are generated from these declarations."""
from .base import Options, OptionSpec, opt, coerce, parse_text
from .models import (ShadingOptions, TextOptions, HatchOptions, BoundaryOptions, OutlineOptions,
                     ShadowOptions, PageOptions, OutputOptions, MeshOptions, HATCH_SHADERS, MAX_ISO_CURVES)

#: every options class (the CLI flags are generated from all of them)
ALL_OPTIONS = (PageOptions, OutputOptions, ShadingOptions, TextOptions, HatchOptions,
               BoundaryOptions, OutlineOptions, MeshOptions, ShadowOptions)

__all__ = ["Options", "OptionSpec", "opt", "coerce", "parse_text", "ShadingOptions",
           "TextOptions", "HatchOptions", "BoundaryOptions", "OutlineOptions", "ShadowOptions", "PageOptions",
           "OutputOptions", "MeshOptions", "ALL_OPTIONS", "HATCH_SHADERS", "MAX_ISO_CURVES"]
