"""Add-on preferences: an override of the library path."""

import bpy
from bpy.props import StringProperty

from . import binding


def _reload(self, context):
    from . import load_library_from_preferences
    load_library_from_preferences()


class HandshapePreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    library_path: StringProperty(
        name="Library path", subtype='FILE_PATH', default="", update=_reload,
        description="libhandshape.so to use instead of the one inside the add-on "
                    "(restart Blender after changing it once a library is loaded)")

    def draw(self, context):
        from . import operators
        layout = self.layout
        layout.prop(self, "library_path")
        if operators.library_error:
            layout.label(text=operators.library_error, icon='ERROR')
        else:
            layout.label(text="Loaded %s (%s)" % (binding.library_path(), binding.version_string()))


classes = (HandshapePreferences,)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
