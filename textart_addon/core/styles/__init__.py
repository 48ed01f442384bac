"""Drawing styles and THE style registry: each style turns a
:class:`~textart_addon.core.scene.Scene` into a :class:`~textart_addon.core.drawing.Drawing`
(``text`` — paper 000, ``hatch`` — paper 001, ``boundary``; ``outline`` is an overlay).

A style is one :class:`Style` entry of :data:`STYLES`: its name, its options class (a frozen
dataclass of :mod:`textart_addon.core.options`) and its entry point
``fn(scene, options, *, depth_map=None, progress=None) -> StyleResult``.  The batch CLI, the
Blender operators and the tests all find styles here; a new style is added here only (see
docs/ARCHITECTURE.md "Options and styles").
"""
from __future__ import annotations

import importlib
from typing import NamedTuple

from ..errors import InputError
from ..records import record
from ..options import TextOptions, HatchOptions, BoundaryOptions, Options

__all__ = ["Style", "StyleResult", "STYLES", "register_style", "get_style", "style_names",
           "style_for_blender", "render_style"]


class StyleResult(NamedTuple):
    """What a style returns: the drawing and its statistics (counts, ``seconds`` per stage).
    A tuple, so ``drawing, stats = style(...)`` keeps working."""
    drawing: object
    stats: dict


@record(frozen=True)
class Style:
    """One drawing style: ``options`` (an :class:`~textart_addon.core.options.Options`
    subclass) and the entry point ``module.function`` (imported when the style first runs;
    ``module`` relative to this package, e.g. ``'.text.render'``, or absolute)."""
    name: str
    options: type
    module: str
    function: str
    help: str = ""
    blender_id: str | None = None       # item of the panel's ``style`` enum (None: not offered)

    def entry(self):
        try:    # relative names (".text.render") resolve in this package: the add-on may be
            #     installed under another package name (bl_ext.<repo>.textart)
            mod = importlib.import_module(self.module, package=__name__)
        except ImportError as e:
            raise InputError(f"style {self.name!r} is not available in this build ({e}).") from None
        fn = getattr(mod, self.function, None)
        if fn is None:
            raise InputError(f"style {self.name!r} is not available in this build "
                             f"({self.module}.{self.function} is missing).")
        return fn

    def make_options(self, **kwargs):
        """Validated options of this style from keyword arguments (unknown names refused)."""
        return self.options.from_kwargs(**kwargs)

    def render(self, scene, options=None, *, depth_map=None, progress=None):
        """Run the style -> :class:`StyleResult` (``options`` None: the defaults)."""
        if options is None:
            options = self.options()
        if not isinstance(options, self.options):
            raise InputError(f"style {self.name!r} takes {self.options.__name__}, got "
                             f"{type(options).__name__}.")
        return self.entry()(scene, options, depth_map=depth_map, progress=progress)


STYLES: dict[str, Style] = {}


def register_style(style: Style):
    """Add (or replace) a style; returns it."""
    if not (isinstance(style.options, type) and issubclass(style.options, Options)):
        raise TypeError("a style's options must be an Options subclass")
    STYLES[style.name] = style
    return style


register_style(Style("text", TextOptions, ".text.render", "text_style",
                     "half-toned text on the surfaces (paper 000)", "TEXT"))
register_style(Style("hatch", HatchOptions, ".hatch.render", "hatch_style",
                     "adaptive isoparametric hatching (paper 001)", "HATCH"))
register_style(Style("boundary", BoundaryOptions, ".boundary",
                     "boundary_style", "visible boundary (and optional iso) curves of every patch"))


def style_names():
    return tuple(STYLES)


def get_style(name) -> Style:
    """The registered style ``name`` (InputError naming the valid ones otherwise)."""
    st = STYLES.get(name)
    if st is None:
        raise InputError(f"unknown style {name!r}; valid styles are: {', '.join(sorted(STYLES))}.")
    return st


def style_for_blender(blender_id) -> Style:
    """The style behind an item of the panel's ``style`` enum ('TEXT', 'HATCH')."""
    for st in STYLES.values():
        if st.blender_id == blender_id:
            return st
    raise InputError(f"no style for the Blender style {blender_id!r}.")


def render_style(scene, name, options=None, *, depth_map=None, progress=None, **kwargs):
    """Render ``scene`` with style ``name``: ``options`` object, or keyword options ->
    :class:`StyleResult`."""
    st = get_style(name)
    if options is None:
        options = st.make_options(**kwargs)
    elif kwargs:
        options = options.replace(**kwargs)
    return st.render(scene, options, depth_map=depth_map, progress=progress)
