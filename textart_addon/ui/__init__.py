"""Blender layer of TextArt (everything that imports bpy)."""
def register():
    pass
def unregister():
    pass
