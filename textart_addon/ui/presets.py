"""Presets of the TextArt settings: three built-in ones ("Engraving", "Sonnet", "Cross-hatch")
and the user's own through Blender's preset system (Add / Remove in the panel's preset menu;
stored as Python files in the user's ``scripts/presets/textart`` folder, applied by
``script.execute_preset``)."""
from __future__ import annotations

import bpy
from bl_operators.presets import AddPresetBase
from bpy.props import EnumProperty

PRESET_SUBDIR = "textart"
_NOT_IN_PRESETS = {"rna_type", "name", "last_stats"}

PRESETS = {
    'ENGRAVING': ("Engraving", "Dense single-direction hatching, engraved look", dict(
        style='HATCH', density=0.0015, hatch_direction='V', cross_hatch=False, noise=0.0,
        min_subdivision=3, width_mode='DENSITY', shader='specular', ambient=0.05, diffuse=0.85,
        specular=0.4, shininess=30.0, bias=1.0, negative=False, color=(0.05, 0.05, 0.1),
        min_width=0.05, max_width=0.35)),
    'SONNET': ("Sonnet", "Sonnet 130 in half-toned text", dict(
        style='TEXT', text_source='BUILTIN', lines=24, line_height=0.0, spacing=0.0,
        text_direction='AUTO', shader='cosine', ambient=0.05, diffuse=0.95, specular=0.0, bias=1.0,
        negative=False, color=(0.0, 0.0, 0.0), min_width=0.05, max_width=0.6)),
    'CROSS_HATCH': ("Cross-hatch", "Hatching with cross lines in the shadows", dict(
        style='HATCH', density=0.003, hatch_direction='V', cross_hatch=True, noise=0.15,
        min_subdivision=2, width_mode='DENSITY', shader='cosine', ambient=0.05, diffuse=0.95,
        specular=0.0, bias=1.0, negative=False, color=(0.0, 0.0, 0.0), min_width=0.05,
        max_width=0.5)),
}


def apply_preset(settings, key):
    for name, value in PRESETS[key][2].items():
        setattr(settings, name, value)


class TEXTART_OT_apply_preset(bpy.types.Operator):
    """Load a built-in TextArt preset into the scene settings"""
    bl_idname = "textart.apply_preset"
    bl_label = "Apply TextArt Preset"
    bl_options = {'REGISTER', 'UNDO'}

    preset: EnumProperty(name="Preset", items=[(k, v[0], v[1]) for k, v in PRESETS.items()])

    @classmethod
    def poll(cls, context):
        if context.scene is None or not hasattr(context.scene, "textart"):
            cls.poll_message_set("No scene with TextArt settings")
            return False
        return True

    def execute(self, context):
        apply_preset(context.scene.textart, self.preset)
        self.report({'INFO'}, f"TextArt preset: {PRESETS[self.preset][0]}")
        return {'FINISHED'}


def preset_fields(settings):
    """Names of the settings a user preset stores: every value property (not pointers to
    objects / texts, which belong to one file, and not the last run's statistics)."""
    out = []
    for p in settings.bl_rna.properties:
        if p.identifier in _NOT_IN_PRESETS or p.type in ('POINTER', 'COLLECTION') or p.is_readonly:
            continue
        out.append(p.identifier)
    return out


class TEXTART_OT_preset_add(AddPresetBase, bpy.types.Operator):
    """Add the current TextArt settings as a preset, or remove the active preset"""
    bl_idname = "textart.preset_add"
    bl_label = "Add TextArt Preset"
    preset_menu = "TEXTART_MT_presets"
    preset_subdir = PRESET_SUBDIR
    preset_defines = ["s = bpy.context.scene.textart"]

    @property
    def preset_values(self):
        return [f"s.{name}" for name in preset_fields(bpy.context.scene.textart)]


class TEXTART_MT_presets(bpy.types.Menu):
    """Built-in presets, then the user's (Blender's preset system), then Add / Remove."""
    bl_idname = "TEXTART_MT_presets"
    bl_label = "Presets"
    preset_subdir = PRESET_SUBDIR
    preset_operator = "script.execute_preset"
    draw_preset = bpy.types.Menu.draw_preset

    def draw(self, context):
        layout = self.layout
        for key, (label, _desc, _v) in PRESETS.items():
            layout.operator(TEXTART_OT_apply_preset.bl_idname, text=label).preset = key
        layout.separator()
        self.draw_preset(context)
        layout.separator()
        layout.operator(TEXTART_OT_preset_add.bl_idname, text="Add Preset…", icon='ADD')
        op = layout.operator(TEXTART_OT_preset_add.bl_idname, text="Remove Active Preset",
                             icon='REMOVE')
        op.remove_active = True


classes = (TEXTART_OT_apply_preset, TEXTART_OT_preset_add, TEXTART_MT_presets)
