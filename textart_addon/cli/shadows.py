"""Batch-CLI side of cast shadows.  The flags ``--shadows``, ``--shadow-resolution``,
``--shadow-softness``, ``--shadow-bias``, ``--shadow-samples`` are generated from
:class:`~textart_addon.core.options.ShadowOptions` (``cli/flags.py``); this module adds
``--no-shadows`` and decides the default: off for built-in models, on for Blender scenes whose
light casts shadows."""
from __future__ import annotations

from ..core.errors import InputError
from ..core.options import ShadowOptions
from .flags import flag_values


def add_arguments(parser):
    g = next((g for g in parser._action_groups if g.title == "shadows"), None) \
        or parser.add_argument_group("shadows")          # the group of the generated flags
    g.add_argument("--no-shadows", action="store_true", default=None,
                   help="no cast shadows (also for Blender scenes whose light casts shadows)")


def shadow_options(args, default=False):
    """:class:`ShadowOptions` from the flags, ``enabled`` resolved (``default`` when neither
    ``--shadows`` nor ``--no-shadows`` is given).  Bad values raise InputError (exit 2)."""
    kw = flag_values(args, ShadowOptions)
    if getattr(args, "no_shadows", None):
        if kw.get("enabled"):
            raise InputError("give either --shadows or --no-shadows, not both.")
        kw["enabled"] = False
    if kw.get("enabled") is None:
        kw["enabled"] = bool(default)
    return ShadowOptions.from_kwargs(**kw)


def blend_options(args, session, scene, style, options):
    """``options`` plus ``shadows`` (a Blender ray-cast caster) for one frame of a Blender
    scene: on by default when the scene's light casts shadows (``--no-shadows`` turns it off,
    ``--shadows`` on).  Returns ``(options, caster or None)``."""
    if style == "boundary":
        return options, None
    from ..blender.shadow import caster_for, light_casts_shadows
    default = light_casts_shadows(session.scene, scene.meta.get("light_object"),
                                  getattr(session.context, "view_layer", None))
    opts = shadow_options(args, default=default)
    caster = caster_for(session.context, opts)
    if caster is None:
        return options, None
    return options.replace(shadows=caster), caster
