"""Scene settings of TextArt: ``bpy.types.Scene.textart`` (a :class:`TextArtSettings`).

The properties that are options of the engine are generated from the typed options model
(:mod:`textart_addon.core.options`) by :func:`field_prop` / :func:`enum_prop`: description (the
field's help and unit), default, hard limits (``min``/``max``) and soft limits come from the
field; :data:`MODEL_FIELDS` maps each to its field and :data:`DIFFERS` lists the few whose
default or limits differ on purpose (and why).  ``tests/blender`` checks both against the model.
"""
from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty, StringProperty)

from ..core.options import (HatchOptions, MeshOptions, OutlineOptions, PageOptions, ShadingOptions,
                            ShadowOptions, TextOptions)
from ..core.plotter.options import PlotterOptions
from ..core.styles import STYLES

#: panel property -> (options class, field name) of the engine option it sets
MODEL_FIELDS = {}
#: panel properties whose default / limits differ from their field on purpose
DIFFERS = {
    "lines": "0 means 'use Line Height' (the model's lines is at least 1)",
    "line_height": "0 means automatic (the model's None)",
    "min_width": "used when Auto Widths is off (the model's None is the automatic width)",
    "max_width": "used when Auto Widths is off (the model's None is the automatic width)",
    "resolution": "Blender's depth pass default 1000 (the model's None: 1000 for Blender "
                  "scenes, each style's z-buffer default otherwise)",
    "visibility": "Blender scenes default to the Cycles depth pass (the model's None)",
    "shadows": "on: shadows wherever the light casts them (the model's None: automatic, the "
               "light's own Shadow setting)",
    "uv_map": "empty means each mesh's active UV map (the model's None)",
    "uv_projection": "NONE means meshes without a UV map are reported and skipped (the model's "
                     "None)",
    "plotter_pen": "0.3 mm, the model's None (one pen of 0.3 mm unless Pens is given)",
    "plotter_pens": "empty means one pen (the model's None)",
}

_INT32 = 2 ** 31 - 1


def _description(spec):
    h = spec.help[:1].upper() + spec.help[1:]
    return h + (f" ({spec.unit})" if spec.unit and spec.unit not in ("1",) else "")


def _limits(spec, integer=False):
    cast = (lambda x: int(max(-_INT32, min(_INT32, x)))) if integer else float
    kw = {}
    for key, v in (("min", spec.lo), ("max", spec.hi), ("soft_min", spec.soft_lo),
                   ("soft_max", spec.soft_hi)):
        if v is not None:
            kw[key] = cast(v)
    return kw


def field_prop(prop, cls, field, name, default=None, **extra):
    """A Blender property for option ``cls.field``: float / int / bool / colour from its kind;
    ``default`` only where the model's default is None (see :data:`DIFFERS`)."""
    spec = cls.spec(field)
    MODEL_FIELDS[prop] = (cls, field)
    d = spec.default if default is None else default
    kw = dict(name=name, description=_description(spec), default=d)
    if spec.kind != "bool":
        kw.update(_limits(spec, spec.kind == "int"))
    kw.update(extra)
    if spec.kind == "bool":
        return BoolProperty(**kw)
    if spec.kind == "int":
        return IntProperty(**kw)
    if spec.kind == "rgb":
        return FloatVectorProperty(subtype='COLOR', size=3, **kw)
    if spec.kind == "float":
        return FloatProperty(**kw)
    if spec.kind == "str":
        return StringProperty(**kw)
    raise TypeError(f"no Blender property for option kind {spec.kind!r} ({cls.__name__}.{field})")


def enum_prop(prop, cls, field, name, items, default=None, **extra):
    """An enum property for a choice option: every item's identifier, lower-cased, is one of the
    field's choices (the default from the model)."""
    spec = cls.spec(field)
    MODEL_FIELDS[prop] = (cls, field)
    ids = {i[0].lower(): i[0] for i in items}
    bad = [i for i in ids if i not in spec.choices and i != "uv"
           and not (i == "none" and spec.default is None)]       # NONE: the model's None
    if bad:
        raise TypeError(f"{prop}: items {bad} are not choices of {cls.__name__}.{field}")
    d = default if default is not None else ids[spec.default]
    kw = dict(name=name, items=items, default=d, description=_description(spec))
    kw.update(extra)
    return EnumProperty(**kw)


STYLE_LABELS = {"text": "Text", "hatch": "Hatching"}
STYLE_ITEMS = [(st.blender_id, STYLE_LABELS.get(st.name, st.name.title()),
                st.help[:1].upper() + st.help[1:]) for st in STYLES.values() if st.blender_id]
SHADER_ITEMS = [
    ('cosine', "Cosine", "Lambert cosine of the light direction"),
    ('diffuse', "Diffuse", "Ambient + diffuse"),
    ('specular', "Specular", "Ambient + diffuse + specular highlight"),
    ('silhouette', "Silhouette", "Darker toward the silhouette (view angle)"),
    ('distance', "Distance", "Darker with distance from the light"),
]


def _uv_map_search(self, context, edit_text):
    """UV map names of the scene's mesh objects (selected ones first), for the UV Map field."""
    objs = list(getattr(context, "selected_objects", None) or []) + list(context.scene.objects)
    names = []
    for o in objs:
        if o.type == 'MESH':
            names += [l.name for l in o.data.uv_layers if l.name not in names]
    return [n for n in names if edit_text.lower() in n.lower()]


UV_PROJECTION_ITEMS = [
    ('NONE', "None", "Meshes without a UV map are reported and skipped"),
    ('SMART', "Smart UV Project", "Blender's Smart UV Project on a temporary copy"),
    ('CUBE', "Cube Projection", "Blender's Cube Projection on a temporary copy"),
    ('SPHERE', "Sphere Projection", "Blender's Sphere Projection on a temporary copy"),
    ('CYLINDER', "Cylinder Projection", "Blender's Cylinder Projection on a temporary copy"),
]


def _light_poll(self, obj):
    return obj.type == 'LIGHT'


def _text_poll(self, text):
    return True


class PlotterSettings:
    """The plotter export's options (``PlotterOptions``, core/plotter), part of scene.textart:
    the panel's Plotter section and the Export for Plotter dialog show them."""
    plotter_pen: field_prop("plotter_pen", PlotterOptions, "pen", "Pen", default=0.3, precision=3)
    plotter_pens: field_prop("plotter_pens", PlotterOptions, "pens", "Pens", default="")
    plotter_fill: enum_prop("plotter_fill", PlotterOptions, "fill", "Fill", items=[
        ('CONCENTRIC', "Concentric", "Filled shapes as concentric passes"),
        ('HATCH', "Hatch", "Filled shapes as hatch lines at the pen pitch")])
    plotter_hatch_angle: field_prop("plotter_hatch_angle", PlotterOptions, "hatch_angle", "Fill Angle")
    plotter_margin: field_prop("plotter_margin", PlotterOptions, "margin", "Margin")
    plotter_tolerance: field_prop("plotter_tolerance", PlotterOptions, "tolerance", "Tolerance", precision=3)
    plotter_optimize: field_prop("plotter_optimize", PlotterOptions, "optimize", "Optimise Travel")
    plotter_speed_down: field_prop("plotter_speed_down", PlotterOptions, "speed_down", "Pen-Down Speed")
    plotter_speed_up: field_prop("plotter_speed_up", PlotterOptions, "speed_up", "Pen-Up Speed")
    plotter_lift_time: field_prop("plotter_lift_time", PlotterOptions, "lift_time", "Lift Time")
    plotter_split: field_prop("plotter_split", PlotterOptions, "split", "One File per Pen")
    plotter_hpgl_device: field_prop("plotter_hpgl_device", PlotterOptions, "hpgl_device", "HPGL Device")
    plotter_hpgl_page: field_prop("plotter_hpgl_page", PlotterOptions, "hpgl_page", "HPGL Paper")
    plotter_gcode_profile: field_prop("plotter_gcode_profile", PlotterOptions, "gcode_profile", "G-code Profile")
    plotter_format: EnumProperty(name="Format", default='SVG', items=[
        ('SVG', "SVG", "SVG with vpype / AxiDraw layers (one per pen)"),
        ('HPGL', "HPGL", "HPGL for vpype's devices (.hpgl)"),
        ('GCODE', "G-code", "G-code by vpype-gcode (.gcode)"),
    ], description="File format the Export for Plotter dialog starts with (the file's extension decides)")


def plotter_options(settings):
    """:class:`PlotterOptions` of the settings' ``plotter_*`` properties (validated: InputError)."""
    kw = {field: _value(settings, prop) for prop, (cls, field) in MODEL_FIELDS.items()
          if cls is PlotterOptions}
    kw = {k: float(f"{v:.7g}") if isinstance(v, float) else v for k, v in kw.items()}  # 32-bit floats
    kw["pens"] = kw["pens"].strip() or None
    if kw["pens"] is not None:
        kw["pen"] = None
    return PlotterOptions.from_kwargs(**kw)


class TextArtSettings(PlotterSettings, bpy.types.PropertyGroup):
    """All options of the TextArt generator (scene.textart)."""
    # --- what
    style: EnumProperty(name="Style", items=STYLE_ITEMS, default='TEXT',
                        description="How the surfaces are drawn")
    source: EnumProperty(name="Objects", default='VISIBLE', items=[
        ('SELECTED', "Selected", "Only the selected NURBS surface objects"),
        ('VISIBLE', "Visible", "Every visible NURBS surface object of the scene"),
    ], description="Which surface objects are drawn")

    # --- text
    font_path: StringProperty(name="Font", subtype='FILE_PATH', default="",
                              description="TrueType/OpenType/WOFF/Type 1 font (empty: bundled serif)")
    text_source: EnumProperty(name="Text From", default='BUILTIN', items=[
        ('BUILTIN', "Sonnet", "The bundled text (Shakespeare's sonnet 130)"),
        ('STRING', "String", "The text typed below"),
        ('DATABLOCK', "Text Block", "A text data-block of this file"),
    ], description="Where the text written on the surfaces comes from")
    text: StringProperty(name="Text", default="", description="Text written on the surfaces")
    text_block: PointerProperty(name="Text Block", type=bpy.types.Text, poll=_text_poll,
                                description="Text data-block written on the surfaces")
    lines: field_prop("lines", TextOptions, "lines", "Lines", min=0,
                      description="Lines of text on the tallest surface (0: use the line height)")
    line_height: field_prop("line_height", TextOptions, "line_height", "Line Height", default=0.0,
                            min=0.0, soft_max=0.5, precision=4,
                            description="World height of one line of text (used when Lines is 0)")
    frame_layout: enum_prop("frame_layout", TextOptions, "frame_layout", "Layout", items=[
        ('FIRST', "Pinned", "Keep the text placement of the Generate that pinned it (the first "
                            "frame): the glyphs stick to the surfaces as they move and deform "
                            "over the frames; it is laid out anew when the text options or the "
                            "objects change, or with Re-layout"),
        ('PER-FRAME', "Per Frame", "Lay the text out anew on every Generate"),
    ])
    spacing: field_prop("spacing", TextOptions, "letter_spacing", "Letter Spacing")
    text_fill: field_prop("text_fill", TextOptions, "fill", "Filled Glyphs")
    text_direction: enum_prop("text_direction", TextOptions, "direction", "Direction", items=[
        ('AUTO', "Auto", "Per surface, the direction that runs more horizontally on the page"),
        ('U', "Along U", "Lines of text run along the surface's u direction"),
        ('V', "Along V", "Lines of text run along the surface's v direction"),
    ])

    # --- hatching
    density: field_prop("density", HatchOptions, "density", "Density ξ", precision=4)
    hatch_direction: enum_prop("hatch_direction", HatchOptions, "direction", "Direction", items=[
        ('U', "U lines", "Iso-curves of constant u"),
        ('V', "V lines", "Iso-curves of constant v"),
    ])
    cross_hatch: BoolProperty(name="Cross-Hatching", default=False,
                              description="Hatch with both families of iso-curves (u and v), each by "
                                          "Algorithm 1 (Fig. 12; the hatching direction 'uv')")
    noise: field_prop("noise", HatchOptions, "noise", "Noise")
    seed: field_prop("seed", HatchOptions, "seed", "Seed")
    min_subdivision: field_prop("min_subdivision", HatchOptions, "min_level", "Min Subdivision")
    width_mode: enum_prop("width_mode", HatchOptions, "mode", "Tone By", items=[
        ('DENSITY', "Density", "Tone by line spacing, constant line width (paper Figs. 1-13)"),
        ('WIDTH', "Width", "Uniform spacing, line width follows the tone (paper Fig. 14)"),
    ])
    line_width: field_prop("line_width", HatchOptions, "line_width", "Line Width")

    # --- shading
    shader: enum_prop("shader", ShadingOptions, "shader", "Shader", items=SHADER_ITEMS)
    light_object: PointerProperty(name="Light", type=bpy.types.Object, poll=_light_poll,
                                  description="Light used for shading (empty: the first light)")
    ambient: field_prop("ambient", ShadingOptions, "ambient", "Ambient")
    diffuse: field_prop("diffuse", ShadingOptions, "diffuse", "Diffuse")
    specular: field_prop("specular", ShadingOptions, "specular", "Specular")
    shininess: field_prop("shininess", ShadingOptions, "shininess", "Shininess")
    bias: field_prop("bias", ShadingOptions, "bias", "Bias ω")
    gamma: field_prop("gamma", ShadingOptions, "gamma", "Gamma")
    negative: field_prop("negative", ShadingOptions, "negative", "Negative")
    colour_shading: field_prop("colour_shading", TextOptions, "color_shading", "Colour Shading")
    color: field_prop("color", HatchOptions, "line_color", "Colour")
    shadows: field_prop("shadows", ShadowOptions, "enabled", "Cast Shadows", default=True)
    shadow_softness: field_prop("shadow_softness", ShadowOptions, "softness", "Shadow Softness",
                                precision=3)

    # --- meshes (UV islands)
    uv_map: field_prop("uv_map", MeshOptions, "uv_map", "UV Map", default="", search=_uv_map_search,
                       description="UV map drawn on, by name, on every mesh (empty: each mesh's "
                                   "active UV map)")
    uv_projection: enum_prop("uv_projection", MeshOptions, "uv_projection", "UV Projection",
                             items=UV_PROJECTION_ITEMS, default='NONE')

    # --- visibility
    visibility: enum_prop("visibility", PageOptions, "visibility", "Visibility", default='CYCLES',
                          items=[
        ('CYCLES', "Cycles Depth", "Depth pass rendered by Cycles (exact tessellation of Blender)"),
        ('BVH', "Ray Cast", "Ray casts against Blender's evaluated meshes (slow at high resolution)"),
        ('ZBUFFER', "Z-Buffer", "TextArt's own numpy z-buffer"),
    ])
    resolution: field_prop("resolution", PageOptions, "resolution", "Resolution", default=1000)

    # --- output
    output: EnumProperty(name="Output", default='AUTO', items=[
        ('AUTO', "Automatic", "Bevelled curves for small results, a Curves (hair) object for "
                              "dense ones (where Blender's bevel evaluation would dominate)"),
        ('CURVES', "Bevelled Curves", "Curve objects with bevel (width from the shade)"),
        ('HAIR', "Curves", "A native Curves (hair curves) object with per-point radius: fast "
                           "for dense results; renders in Cycles and EEVEE"),
        ('GREASE_PENCIL', "Grease Pencil", "Grease Pencil strokes (Blender 4.3+)"),
    ], description="Kind of the result objects in the TextArt collection")
    auto_width: BoolProperty(name="Auto Widths", default=True,
                             description="Text: outline widths from the line height on the page")
    min_width: field_prop("min_width", TextOptions, "min_width", "Min Width", default=0.05,
                          soft_max=5.0, description="Thinnest line on the page, mm")
    max_width: field_prop("max_width", TextOptions, "max_width", "Max Width", default=0.6,
                          soft_max=10.0, description="Thickest line on the page, mm")
    page_long: FloatProperty(name="Page Size", default=297.0, min=10.0, max=5000.0,
                             description="Longer page side in mm (the render's aspect is kept)")
    world_width_scale: FloatProperty(name="Width in Scene", default=1.0, min=0.0, soft_max=10.0,
                                     description="Multiplier of line widths in the 3D objects")
    on_surface: BoolProperty(name="On Surface", default=True,
                             description="Place lines on the surfaces in 3D (else on a page plane)")
    outline: field_prop("outline", OutlineOptions, "enabled", "Outlines",
                        description="Also draw the visible silhouettes and open or creased "
                                    "boundaries of the surfaces")
    outline_width: field_prop("outline_width", OutlineOptions, "width", "Outline Width")
    last_stats: StringProperty(name="Last Run", default="", options={'SKIP_SAVE'},
                               description="Counts and seconds of the last Generate")


def text_of(settings):
    """The text to write (None: the renderer's bundled default)."""
    if settings.text_source == 'STRING':
        return settings.text or None
    if settings.text_source == 'DATABLOCK' and settings.text_block is not None:
        return settings.text_block.as_string() or None
    return None


def _value(settings, prop):
    v = getattr(settings, prop)
    if isinstance(v, str) and isinstance(settings.bl_rna.properties[prop], bpy.types.EnumProperty):
        return v.lower()
    if hasattr(v, "__len__") and not isinstance(v, str):
        return tuple(v)
    return v


#: properties turned into options by hand in :func:`render_options` (sentinels, toggles)
_BY_HAND = ("lines", "line_height", "min_width", "max_width", "hatch_direction")


def render_options(settings):
    """The options object of the selected style (``core.styles.style_for_blender``) for the
    settings: every property of :data:`MODEL_FIELDS` whose field the style has (declared the
    same way), plus the sentinels and toggles; validated by the options class (InputError)."""
    from ..core.styles import style_for_blender
    style = style_for_blender(settings.style)
    specs = style.options.specs()
    opt = {}
    for prop, (cls, field) in MODEL_FIELDS.items():
        if cls is PlotterOptions:                # the plotter export's (plotter_options)
            continue
        if prop not in _BY_HAND and field in specs and specs[field] == cls.spec(field):
            opt[field] = _value(settings, prop)
    if settings.style == 'TEXT':
        font = bpy.path.abspath(settings.font_path) if settings.font_path else None
        if font is None:
            from . import preferences
            prefs = preferences.get()
            if prefs is not None and prefs.default_font:
                font = bpy.path.abspath(prefs.default_font)
        opt.update(text=text_of(settings), font=font,
                   points3d=bool(settings.on_surface))   # strokes carry exact 3D points on the surface
        if settings.lines > 0:
            opt["lines"] = settings.lines
        elif settings.line_height > 0:
            opt["line_height"] = settings.line_height
        if not settings.auto_width:
            opt.update(min_width=settings.min_width, max_width=settings.max_width)
    else:
        opt.update(direction='uv' if settings.cross_hatch else settings.hatch_direction.lower(),
                   max_width=settings.max_width)
    return style.make_options(**opt)


def mesh_options(settings):
    """:class:`~textart_addon.core.options.MeshOptions` of the panel's UV map and projection
    (validated by the model)."""
    proj = str(getattr(settings, "uv_projection", "NONE")).lower()
    return MeshOptions.from_kwargs(uv_map=str(getattr(settings, "uv_map", "")).strip() or None,
                                   uv_projection=None if proj == "none" else proj)


classes = (TextArtSettings,)


def register():
    bpy.types.Scene.textart = PointerProperty(type=TextArtSettings)


def unregister():
    del bpy.types.Scene.textart
