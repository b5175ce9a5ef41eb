"""handshape: learn, fit and export morphable hand models (libhandshape) in Blender."""

bl_info = {
    "name": "Handshape",
    "author": "handshape developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import/Export, 3D Viewport > Sidebar > Handshape",
    "description": "Import depth scans, learn and fit a morphable hand model, export rigged glTF hands",
    "category": "Import-Export",
    "doc_url": "",
}

import os
import sys

if "bpy" in locals():
    import importlib
    for _m in ("binding", "scene_build", "properties", "operators", "panels", "preferences"):
        if _m in locals():
            importlib.reload(locals()[_m])

import bpy

from . import binding, scene_build, properties, operators, panels, preferences


def load_library_from_preferences():
    """Load the library (preference override, else the one in the package) and
    record a clear error for the UI if that fails (wrong version, missing file)."""
    path = ""
    addon = bpy.context.preferences.addons.get(__package__)
    if addon is not None and addon.preferences is not None:
        path = bpy.path.abspath(addon.preferences.library_path or "")
    if not path:
        path = os.environ.get("HANDSHAPE_LIBRARY", "")
    try:
        binding.load_library(path or None)
        operators.library_error = ""
    except binding.HandshapeError as e:
        operators.library_error = str(e)
        print("handshape: %s" % e, file=sys.stderr)
    return not operators.library_error


_modules = (properties, preferences, operators, panels)


def register():
    for m in _modules:
        m.register()
    load_library_from_preferences()


def unregister():
    for m in reversed(_modules):
        m.unregister()
