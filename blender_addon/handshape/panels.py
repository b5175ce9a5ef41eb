"""Sidebar (N) panels, tab "Handshape": Scans / Model / Learn / Fit / Export.

While a learn job runs (Scene.handshape.learn_running) the tab draws a minimal
layout: the main panel one line, the Learn panel only the progress bar, the status
and Cancel; the other panels (Scans, Model, Fit, Export) are hidden (their poll
fails). The learn operator redraws the sidebar for each progress report, and under
software OpenGL (Xvfb / llvmpipe) a redraw's cost grows with what it draws, text
most of all (docs/blender.md, "UI latency")."""

import bpy

from . import operators, scene_build


class _Panel:
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Handshape"


def _learning(context):
    scene = context.scene
    return scene is not None and scene.handshape.learn_running


class _HiddenWhileLearning(_Panel):
    """Scans / Model / Fit / Export: hidden while a learn job runs."""

    @classmethod
    def poll(cls, context):
        return not _learning(context)


class HANDSHAPE_PT_main(_Panel, bpy.types.Panel):
    bl_label = "Handshape"

    def draw(self, context):
        layout = self.layout
        if operators.library_error:
            box = layout.box()
            box.alert = True
            box.label(text="Library not loaded", icon='ERROR')
            for line in _wrap(operators.library_error, 40):
                box.label(text=line)
            box.label(text="Set the path in the add-on preferences")
        elif _learning(context):
            layout.label(text="Learning: the other tools return after it")
        else:
            from . import binding
            layout.label(text="libhandshape %s" % binding.version_string(), icon='HAND')


class HANDSHAPE_PT_scans(_HiddenWhileLearning, bpy.types.Panel):
    bl_label = "Scans"
    bl_parent_id = "HANDSHAPE_PT_main"

    def draw(self, context):
        layout = self.layout
        col = layout.column(align=True)
        col.operator(operators.HANDSHAPE_OT_import_scans.bl_idname, text="Import Scans",
                     icon='IMPORT')
        col.operator(operators.HANDSHAPE_OT_import_dataset.bl_idname, text="Import Dataset Folder",
                     icon='FILE_FOLDER')
        n = sum(1 for o in context.scene.objects if scene_build.is_scan(o))
        layout.label(text="%d scan objects in the scene" % n)


class HANDSHAPE_PT_model(_HiddenWhileLearning, bpy.types.Panel):
    bl_label = "Model"
    bl_parent_id = "HANDSHAPE_PT_main"

    def draw(self, context):
        layout = self.layout
        props = context.scene.handshape
        layout.prop(props, "model_path", text="")
        row = layout.row(align=True)
        row.operator(operators.HANDSHAPE_OT_load_model.bl_idname, text="Load .hsm", icon='FILEBROWSER')
        row.operator(operators.HANDSHAPE_OT_load_template.bl_idname, text="Template")
        row = layout.row(align=True)
        row.prop(props, "subdivision_preview")
        sub = row.row(align=True)
        sub.active = props.subdivision_preview
        sub.prop(props, "subdivision_levels")
        hand = bpy.data.objects.get(props.hand_object)
        if hand is not None:
            keys = scene_build.mode_keys(hand)
            layout.label(text="%s: %d modes" % (hand.name, len(keys)), icon='MESH_DATA')
            col = layout.column(align=True)
            for kb in keys:
                col.prop(kb, "value", text=kb.name + " (±3σ)", slider=True)
            row = layout.row(align=True)
            row.operator(operators.HANDSHAPE_OT_reset_shape.bl_idname, text="Reset")
            row.operator(operators.HANDSHAPE_OT_random_shape.bl_idname, text="Random")
            row = layout.row(align=True)
            row.operator(operators.HANDSHAPE_OT_animate_modes.bl_idname, icon='ANIM')
            row.operator(operators.HANDSHAPE_OT_build_inspector.bl_idname, icon='MESH_GRID')


class HANDSHAPE_PT_learn(_Panel, bpy.types.Panel):
    bl_label = "Learn"
    bl_parent_id = "HANDSHAPE_PT_main"

    def draw(self, context):
        layout = self.layout
        props = context.scene.handshape
        if props.learn_running:
            # the minimal layout: this is what each progress report redraws
            layout.prop(props, "learn_progress", text="Progress", slider=True)
            layout.label(text=props.learn_status)
            layout.operator(operators.HANDSHAPE_OT_learn_cancel.bl_idname, icon='CANCEL')
            return
        colls = [c for c in bpy.data.collections if c.get(scene_build.PROP_SUBJECT_DIR)]
        if not colls:
            layout.label(text="Import scans of 2+ subjects")
        col = layout.column(align=True)
        for c in colls:
            col.prop(c, "handshape_learn", text=c.name)
        layout.prop(props, "learn_output", text="Save to")
        layout.operator_context = 'INVOKE_DEFAULT'
        layout.operator(operators.HANDSHAPE_OT_learn.bl_idname, icon='PLAY')
        if props.learn_status:
            layout.label(text=props.learn_status)


class HANDSHAPE_PT_fit(_HiddenWhileLearning, bpy.types.Panel):
    bl_label = "Fit"
    bl_parent_id = "HANDSHAPE_PT_main"

    def draw(self, context):
        layout = self.layout
        props = context.scene.handshape
        layout.label(text="Model: %s" % (bpy.path.basename(props.model_path) or "template"))
        layout.prop(props, "heat_max_mm")
        layout.operator(operators.HANDSHAPE_OT_fit.bl_idname, icon='CON_SHRINKWRAP')
        if props.last_fit_summary:
            for line in _wrap(props.last_fit_summary, 40):
                layout.label(text=line)


class HANDSHAPE_PT_export(_HiddenWhileLearning, bpy.types.Panel):
    bl_label = "Export"
    bl_parent_id = "HANDSHAPE_PT_main"

    def draw(self, context):
        self.layout.operator(operators.HANDSHAPE_OT_export_hand.bl_idname,
                             text="Export Hand (.glb)", icon='EXPORT')


def _wrap(text, width):
    words, lines, cur = text.split(), [], ""
    for w in words:
        if len(cur) + len(w) + 1 > width and cur:
            lines.append(cur)
            cur = w
        else:
            cur = (cur + " " + w).strip()
    if cur:
        lines.append(cur)
    return lines


classes = (HANDSHAPE_PT_main, HANDSHAPE_PT_scans, HANDSHAPE_PT_model, HANDSHAPE_PT_learn,
           HANDSHAPE_PT_fit, HANDSHAPE_PT_export)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
