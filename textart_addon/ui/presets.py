"""Built-in presets of the TextArt settings ("Engraving", "Sonnet", "Cross-hatch")."""
from __future__ import annotations

import bpy
from bpy.props import EnumProperty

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


class TEXTART_MT_presets(bpy.types.Menu):
    bl_idname = "TEXTART_MT_presets"
    bl_label = "Presets"

    def draw(self, context):
        for key, (label, _desc, _v) in PRESETS.items():
            self.layout.operator(TEXTART_OT_apply_preset.bl_idname, text=label).preset = key


classes = (TEXTART_OT_apply_preset, TEXTART_MT_presets)
