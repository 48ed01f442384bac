"""View3D > Sidebar > TextArt panels."""
from __future__ import annotations

import bpy


class _Base:
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "TextArt"

    @classmethod
    def poll(cls, context):
        return context.scene is not None and hasattr(context.scene, "textart")


class VIEW3D_PT_textart(_Base, bpy.types.Panel):
    bl_idname = "VIEW3D_PT_textart"
    bl_label = "TextArt"

    def draw_header_preset(self, context):
        self.layout.menu("TEXTART_MT_presets", text="", icon='PRESET')

    def draw(self, context):
        s = context.scene.textart
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "style", expand=True)
        layout.prop(s, "source")
        row = layout.row(align=True)
        row.scale_y = 1.4
        row.operator("textart.generate", icon='OUTLINER_OB_CURVE')
        row = layout.row(align=True)
        row.operator("textart.export_svg", text="SVG", icon='EXPORT')
        row.operator("textart.export_ps", text="PostScript", icon='EXPORT')
        row.operator("textart.clear", text="", icon='TRASH')
        if s.last_stats:
            from . import preferences
            prefs = preferences.get(context)
            if prefs is None or prefs.show_timings:
                layout.label(text=s.last_stats, icon='INFO')


class VIEW3D_PT_textart_text(_Base, bpy.types.Panel):
    bl_idname = "VIEW3D_PT_textart_text"
    bl_parent_id = "VIEW3D_PT_textart"
    bl_label = "Text"

    @classmethod
    def poll(cls, context):
        return _Base.poll(context) and context.scene.textart.style == 'TEXT'

    def draw(self, context):
        s = context.scene.textart
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "font_path")
        layout.prop(s, "text_source")
        if s.text_source == 'STRING':
            layout.prop(s, "text")
        elif s.text_source == 'DATABLOCK':
            layout.prop(s, "text_block")
        layout.prop(s, "lines")
        if s.lines == 0:
            layout.prop(s, "line_height")
        layout.prop(s, "spacing")
        layout.prop(s, "text_direction")
        layout.prop(s, "text_fill")
        row = layout.row(align=True)
        row.prop(s, "frame_layout")
        row.operator("textart.relayout", text="", icon='FILE_REFRESH')
        from ..blender.run import pinned_info
        info = pinned_info(context.scene) if s.frame_layout == 'FIRST' else None
        if info:
            layout.label(text=info, icon='PINNED')


class VIEW3D_PT_textart_hatch(_Base, bpy.types.Panel):
    bl_idname = "VIEW3D_PT_textart_hatch"
    bl_parent_id = "VIEW3D_PT_textart"
    bl_label = "Hatching"

    @classmethod
    def poll(cls, context):
        return _Base.poll(context) and context.scene.textart.style == 'HATCH'

    def draw(self, context):
        s = context.scene.textart
        layout = self.layout
        layout.use_property_split = True
        for p in ("density", "hatch_direction", "cross_hatch", "noise", "seed", "min_subdivision",
                  "width_mode", "line_width"):
            layout.prop(s, p)


class VIEW3D_PT_textart_shading(_Base, bpy.types.Panel):
    bl_idname = "VIEW3D_PT_textart_shading"
    bl_parent_id = "VIEW3D_PT_textart"
    bl_label = "Shading"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        s = context.scene.textart
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "shader")
        layout.prop(s, "light_object")
        col = layout.column(align=True)
        col.prop(s, "ambient")
        col.prop(s, "diffuse")
        col.prop(s, "specular")
        col = layout.column(align=True)
        col.prop(s, "shininess")
        col.prop(s, "bias")
        col.prop(s, "gamma")
        layout.prop(s, "negative")
        layout.prop(s, "color")
        if s.style == 'TEXT':
            layout.prop(s, "colour_shading")
        layout.prop(s, "shadows")
        row = layout.row()
        row.active = s.shadows
        row.prop(s, "shadow_softness")


class VIEW3D_PT_textart_visibility(_Base, bpy.types.Panel):
    bl_idname = "VIEW3D_PT_textart_visibility"
    bl_parent_id = "VIEW3D_PT_textart"
    bl_label = "Visibility"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        s = context.scene.textart
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "visibility")
        layout.prop(s, "resolution")


class VIEW3D_PT_textart_meshes(_Base, bpy.types.Panel):
    bl_idname = "VIEW3D_PT_textart_meshes"
    bl_parent_id = "VIEW3D_PT_textart"
    bl_label = "Meshes"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        s = context.scene.textart
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "uv_map", icon='GROUP_UVS')
        layout.prop(s, "uv_projection")


class VIEW3D_PT_textart_output(_Base, bpy.types.Panel):
    bl_idname = "VIEW3D_PT_textart_output"
    bl_parent_id = "VIEW3D_PT_textart"
    bl_label = "Output"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        s = context.scene.textart
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "output")
        layout.prop(s, "auto_width")
        col = layout.column(align=True)
        col.active = not (s.style == 'TEXT' and s.auto_width)
        col.prop(s, "min_width")
        col.prop(s, "max_width")
        layout.prop(s, "page_long")
        layout.prop(s, "world_width_scale")
        layout.prop(s, "on_surface")
        layout.prop(s, "outline")
        row = layout.row()
        row.active = s.outline
        row.prop(s, "outline_width")


class VIEW3D_PT_textart_plotter(_Base, bpy.types.Panel):
    """Pen-plotter export: the plotter settings (generated from PlotterOptions) and the export."""
    bl_idname = "VIEW3D_PT_textart_plotter"
    bl_parent_id = "VIEW3D_PT_textart"
    bl_label = "Plotter"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        from .plotter import draw_plotter_settings
        s = context.scene.textart
        draw_plotter_settings(self.layout, s)
        self.layout.prop(s, "plotter_format")
        self.layout.operator("textart.export_plotter", icon='EXPORT')


classes = (VIEW3D_PT_textart, VIEW3D_PT_textart_text, VIEW3D_PT_textart_hatch,
           VIEW3D_PT_textart_shading, VIEW3D_PT_textart_visibility, VIEW3D_PT_textart_meshes,
           VIEW3D_PT_textart_output, VIEW3D_PT_textart_plotter)
