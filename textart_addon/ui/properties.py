"""Scene settings of TextArt: ``bpy.types.Scene.textart`` (a :class:`TextArtSettings`)."""
from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty, StringProperty)

STYLE_ITEMS = [
    ('TEXT', "Text", "Half-toned text laid out on the surfaces (line width follows the shade)"),
    ('HATCH', "Hatching", "Adaptive isoparametric hatching (line density follows the shade)"),
]
SHADER_ITEMS = [
    ('cosine', "Cosine", "Lambert cosine of the light direction"),
    ('diffuse', "Diffuse", "Ambient + diffuse"),
    ('specular', "Specular", "Ambient + diffuse + specular highlight"),
    ('silhouette', "Silhouette", "Darker toward the silhouette (view angle)"),
    ('distance', "Distance", "Darker with distance from the light"),
]


def _light_poll(self, obj):
    return obj.type == 'LIGHT'


def _text_poll(self, text):
    return True


class TextArtSettings(bpy.types.PropertyGroup):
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
    ])
    text: StringProperty(name="Text", default="", description="Text written on the surfaces")
    text_block: PointerProperty(name="Text Block", type=bpy.types.Text, poll=_text_poll)
    lines: IntProperty(name="Lines", default=12, min=0, soft_max=200,
                       description="Lines of text on the tallest surface (0: use the line height)")
    line_height: FloatProperty(name="Line Height", default=0.0, min=0.0, soft_max=0.5, precision=4,
                               description="Line height in surface parameter units (used when Lines is 0)")
    spacing: FloatProperty(name="Letter Spacing", default=0.0, soft_min=-0.5, soft_max=2.0,
                           description="Extra space between letters, as a fraction of the font size")
    text_fill: BoolProperty(name="Filled Glyphs", default=False,
                            description="Solid glyphs whose ink area follows the tone (else outlines "
                                        "whose width follows the tone)")
    text_direction: EnumProperty(name="Direction", default='AUTO', items=[
        ('AUTO', "Auto", "Per surface, the direction that runs more horizontally on the page"),
        ('U', "Along U", "Lines of text run along the surface's u direction"),
        ('V', "Along V", "Lines of text run along the surface's v direction"),
    ])

    # --- hatching
    density: FloatProperty(name="Density ξ", default=0.004, min=0.0005, max=0.5, precision=4,
                           description="The paper's ξ: darkest line spacing as a fraction of the "
                                       "picture's larger side (smaller: denser)")
    hatch_direction: EnumProperty(name="Direction", default='U', items=[
        ('U', "U lines", "Iso-curves of constant u"),
        ('V', "V lines", "Iso-curves of constant v"),
    ])
    cross_hatch: BoolProperty(name="Cross-Hatching", default=False,
                              description="Hatch with both families of iso-curves (u and v), each by Algorithm 1 (Fig. 12)")
    noise: FloatProperty(name="Noise", default=0.3, min=0.0, max=1.0,
                         description="Random variation of the hatching density")
    seed: IntProperty(name="Seed", default=0, min=0, description="Random seed (noise, layout)")
    min_subdivision: IntProperty(name="Min Subdivision", default=1, min=0, max=12,
                                 description="Minimum recursion level of the iso-curve coverage")
    width_mode: EnumProperty(name="Tone By", default='DENSITY', items=[
        ('DENSITY', "Density", "Tone by line spacing, constant line width (paper Figs. 1-13)"),
        ('WIDTH', "Width", "Uniform spacing, line width follows the tone (paper Fig. 14)"),
    ])
    line_width: FloatProperty(name="Line Width", default=0.25, min=0.001, soft_max=5.0,
                              description="Hatch line width on the page in mm (density mode)")

    # --- shading
    shader: EnumProperty(name="Shader", items=SHADER_ITEMS, default='cosine')
    light_object: PointerProperty(name="Light", type=bpy.types.Object, poll=_light_poll,
                                  description="Light used for shading (empty: the first light)")
    ambient: FloatProperty(name="Ambient", default=0.05, min=0.0, max=1.0)
    diffuse: FloatProperty(name="Diffuse", default=0.95, min=0.0, max=2.0)
    specular: FloatProperty(name="Specular", default=0.0, min=0.0, max=2.0)
    shininess: FloatProperty(name="Shininess", default=20.0, min=0.1, max=500.0,
                             description="Specular exponent α")
    bias: FloatProperty(name="Bias ω", default=1.0, min=0.01, max=20.0,
                        description="Exponent applied to the shade")
    gamma: FloatProperty(name="Gamma", default=2.0, min=0.01, max=20.0,
                         description="Exponent of the silhouette / distance shaders")
    negative: BoolProperty(name="Negative", default=False,
                           description="Invert the shade (light lines on a dark ground)")
    colour_shading: BoolProperty(name="Colour Shading", default=False,
                                 description="Text: colour from the shading terms (Fig. 10)")
    color: FloatVectorProperty(name="Colour", subtype='COLOR', size=3, min=0.0, max=1.0,
                               default=(0.0, 0.0, 0.0), description="Line colour")

    # --- visibility
    visibility: EnumProperty(name="Visibility", default='CYCLES', items=[
        ('CYCLES', "Cycles Depth", "Depth pass rendered by Cycles (exact tessellation of Blender)"),
        ('BVH', "Ray Cast", "Ray casts against Blender's evaluated meshes (slow at high resolution)"),
        ('ZBUFFER', "Z-Buffer", "TextArt's own numpy z-buffer"),
    ])
    resolution: IntProperty(name="Resolution", default=1000, min=16, max=8000,
                            description="Depth map pixels on the larger side")

    # --- output
    output: EnumProperty(name="Output", default='CURVES', items=[
        ('CURVES', "Curves", "Curve objects with bevel (width from the shade)"),
        ('GREASE_PENCIL', "Grease Pencil", "Grease Pencil strokes (Blender 4.3+)"),
    ])
    auto_width: BoolProperty(name="Auto Widths", default=True,
                             description="Text: outline widths from the line height on the page")
    min_width: FloatProperty(name="Min Width", default=0.05, min=0.0, soft_max=5.0, unit='NONE',
                             description="Thinnest line on the page, mm")
    max_width: FloatProperty(name="Max Width", default=0.6, min=0.001, soft_max=10.0,
                             description="Thickest line on the page, mm")
    page_long: FloatProperty(name="Page Size", default=297.0, min=10.0, max=5000.0,
                             description="Longer page side in mm (the render's aspect is kept)")
    world_width_scale: FloatProperty(name="Width in Scene", default=1.0, min=0.0, soft_max=10.0,
                                     description="Multiplier of line widths in the 3D objects")
    on_surface: BoolProperty(name="On Surface", default=True,
                             description="Place lines on the surfaces in 3D (else on a page plane)")
    outline: BoolProperty(name="Outlines", default=False,
                          description="Also draw the visible silhouettes and open or creased "
                                      "boundaries of the surfaces")
    outline_width: FloatProperty(name="Outline Width", default=0.35, min=0.01, soft_max=3.0,
                                 description="Width of the outline strokes, in mm on the page")
    last_stats: StringProperty(name="Last Run", default="", options={'SKIP_SAVE'})


def text_of(settings):
    """The text to write (None: the renderer's bundled default)."""
    if settings.text_source == 'STRING':
        return settings.text or None
    if settings.text_source == 'DATABLOCK' and settings.text_block is not None:
        return settings.text_block.as_string() or None
    return None


SHADING_FIELDS = ("ambient", "diffuse", "specular", "shininess", "bias", "gamma")


def render_options(settings):
    """The options object of the selected style (``core.styles.style_for_blender``) for the
    settings; validated by the options class (InputError on a bad value)."""
    from ..core.styles import style_for_blender
    style = style_for_blender(settings.style)
    opt = dict(shader=settings.shader, negative=settings.negative, seed=settings.seed)
    for k in SHADING_FIELDS:
        opt[k] = float(getattr(settings, k))
    if settings.style == 'TEXT':
        font = bpy.path.abspath(settings.font_path) if settings.font_path else None
        if font is None:
            from . import preferences
            prefs = preferences.get()
            if prefs is not None and prefs.default_font:
                font = bpy.path.abspath(prefs.default_font)
        opt.update(text=text_of(settings), font=font,
                   direction=settings.text_direction.lower(), letter_spacing=settings.spacing,
                   color_shading=bool(settings.colour_shading), fill=bool(settings.text_fill),
                   points3d=bool(settings.on_surface))   # strokes carry exact 3D points on the surface
        if settings.lines > 0:
            opt["lines"] = settings.lines
        elif settings.line_height > 0:
            opt["line_height"] = settings.line_height
        if not settings.auto_width:
            opt.update(min_width=settings.min_width, max_width=settings.max_width)
    else:
        opt.update(density=settings.density,
                   direction='uv' if settings.cross_hatch else settings.hatch_direction.lower(),
                   noise=settings.noise, min_level=settings.min_subdivision,
                   mode=settings.width_mode.lower(), line_width=settings.line_width,
                   max_width=settings.max_width, line_color=tuple(settings.color))
    return style.make_options(**opt)


classes = (TextArtSettings,)


def register():
    bpy.types.Scene.textart = PointerProperty(type=TextArtSettings)


def unregister():
    del bpy.types.Scene.textart
