"""Add-on preferences of TextArt."""
from __future__ import annotations

import bpy
from bpy.props import BoolProperty, StringProperty

ADDON_ID = __package__.rpartition(".")[0]       # the add-on package (bl_ext.<repo>.textart)


class TextArtPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID

    default_font: StringProperty(name="Default Font", subtype='FILE_PATH', default="",
                                 description="Font used when a scene sets none (empty: bundled serif)")
    show_timings: BoolProperty(name="Show Timings", default=True,
                               description="Show the last run's statistics in the panel")

    def draw(self, context):
        col = self.layout.column()
        col.prop(self, "default_font")
        col.prop(self, "show_timings")


def get(context=None):
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_ID)
    return addon.preferences if addon is not None else None


classes = (TextArtPreferences,)
