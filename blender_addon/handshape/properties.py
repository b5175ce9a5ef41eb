"""Scene and collection properties of the add-on."""

import bpy
from bpy.props import (BoolProperty, FloatProperty, IntProperty, PointerProperty,
                       StringProperty)


def _update_preview_levels(props, _context):
    """Apply a new level to the loaded hand's preview modifier, if it has one."""
    obj = bpy.data.objects.get(props.hand_object)
    if obj is None:
        return
    for mod in obj.modifiers:
        if mod.type == 'SUBSURF':
            mod.levels = props.subdivision_levels
            mod.render_levels = max(2, props.subdivision_levels)


class HandshapeSceneProperties(bpy.types.PropertyGroup):
    model_path: StringProperty(
        name="Model", subtype='FILE_PATH', default="",
        description="The active .hsm model (empty: the built-in template)")
    hand_object: StringProperty(name="Hand object", default="",
                                description="Name of the mesh object of the loaded model")
    import_max_points: IntProperty(
        name="Max points", default=0, min=0, max=1000000,
        description="Points per frame after preprocessing (0: the library default, 1000)")
    import_raw: BoolProperty(
        name="Raw points", default=False,
        description="Keep every back-projected pixel (no segmentation, no subsampling)")
    subdivision_preview: BoolProperty(
        name="Subdivision preview", default=True,
        description="Add a Subdivision Surface modifier to the loaded hand")
    subdivision_levels: IntProperty(
        name="Levels", default=1, min=1, max=4,
        description="Subdivision levels of the preview (viewport; renders use at least 2); "
                    "changing it updates the loaded hand",
        update=lambda self, context: _update_preview_levels(self, context))

    # learning status (written by the learn operator, read by the panel)
    learn_running: BoolProperty(name="Learning", default=False)
    learn_progress: FloatProperty(name="Progress", default=0.0, min=0.0, max=1.0,
                                  subtype='FACTOR')
    learn_status: StringProperty(name="Status", default="")
    learn_cancel: BoolProperty(name="Cancel requested", default=False)
    learn_output: StringProperty(
        name="Save learned model to", subtype='FILE_PATH', default="//handshape_learned.hsm",
        description="Where the learn operator writes the model (// = next to the .blend; "
                    "an unsaved file uses the temporary folder)")

    # last fit
    last_fit_beta: StringProperty(name="Last fit beta", default="",
                                  description="JSON list of the last fit's beta")
    last_fit_summary: StringProperty(name="Last fit", default="")
    heat_max_mm: FloatProperty(name="Heatmap max (mm)", default=5.0, min=0.1, max=100.0,
                               description="Residual shown as red")


classes = (HandshapeSceneProperties,)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.handshape = PointerProperty(type=HandshapeSceneProperties)
    bpy.types.Collection.handshape_learn = BoolProperty(
        name="Learn", default=True,
        description="Use this subject's scans when learning a model")


def unregister():
    del bpy.types.Collection.handshape_learn
    del bpy.types.Scene.handshape
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
