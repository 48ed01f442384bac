"""Batch-CLI flags of cast shadows (``--shadows``, ``--shadow-softness``, ``--shadow-bias``,
``--shadow-resolution``) -> :class:`~textart_addon.core.scene.shadow.ShadowOptions`.

Default: off for built-in models, on for Blender scenes whose light casts shadows
(``--no-shadows`` turns them off there)."""
from __future__ import annotations

import argparse

from ..core.scene.shadow import ShadowOptions

_D = ShadowOptions()


def add_arguments(parser):
    g = parser.add_argument_group("shadows")
    g.add_argument("--shadows", action=argparse.BooleanOptionalAction, default=None,
                   help="cast shadows (default: on for --blend scenes whose light casts shadows, "
                        "off for built-in models)")
    g.add_argument("--shadow-softness", type=float, default=None, metavar="F",
                   help=f"penumbra radius as a fraction of the model size, 0..0.2 (default {_D.softness:g}: hard)")
    g.add_argument("--shadow-bias", type=float, default=None, metavar="PX",
                   help=f"shadow depth bias in shadow-map pixels, 0..20 (default {_D.bias:g})")
    g.add_argument("--shadow-resolution", type=int, default=None, metavar="PX",
                   help=f"shadow-map pixels of the larger side, 16..8192 (default {_D.resolution})")


def shadow_options(args, default=False):
    """:class:`ShadowOptions` from the flags (``default``: whether shadows are on when neither
    ``--shadows`` nor ``--no-shadows`` is given).  Bad values raise InputError."""
    on = getattr(args, "shadows", None)
    kw = {"enabled": bool(default) if on is None else bool(on)}
    for flag, key in (("shadow_softness", "softness"), ("shadow_bias", "bias"),
                      ("shadow_resolution", "resolution")):
        v = getattr(args, flag, None)
        if v is not None:
            kw[key] = v
    return ShadowOptions(**kw)
