"""Run the add-on's pytest suite inside Blender.

    blender -b --factory-startup --python-exit-code 1 \
        --python tests/blender/run_blender_tests.py -- ADDON [pytest args...]

ADDON is the add-on zip (build/handshape_addon.zip) or the package folder
(blender_addon/handshape; the library then comes from $HANDSHAPE_LIBRARY).
The add-on is installed into Blender's user script folder (set
BLENDER_USER_SCRIPTS to a temporary folder to keep your own clean; run.sh
does), enabled with addon_utils.enable(default_set=True), then pytest runs
tests/blender/test_*.py. Exits non-zero if installing or any test fails.
"""

import os
import shutil
import sys
import traceback

import addon_utils
import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
MODULE = "handshape"


def install(addon):
    addon = os.path.abspath(addon)
    target_dir = bpy.utils.user_resource('SCRIPTS', path="addons", create=True)
    dest = os.path.join(target_dir, MODULE)
    if os.path.islink(dest) or os.path.isfile(dest):
        os.remove(dest)
    elif os.path.isdir(dest):
        shutil.rmtree(dest)
    if os.path.isdir(addon):
        os.symlink(addon, dest)
    else:
        res = bpy.ops.preferences.addon_install(filepath=addon, overwrite=True)
        if res != {'FINISHED'}:
            raise RuntimeError("addon_install failed: %s" % res)
    addon_utils.modules_refresh()
    mod = addon_utils.enable(MODULE, default_set=True, handle_error=None)
    if mod is None:
        raise RuntimeError("addon_utils.enable(%r) failed" % MODULE)
    from handshape import operators
    if operators.library_error:
        raise RuntimeError("the add-on could not load its library: " + operators.library_error)
    print("handshape add-on installed from %s into %s" % (addon, dest))


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if not argv:
        print("usage: blender -b --factory-startup --python-exit-code 1 --python %s -- ADDON"
              % __file__, file=sys.stderr)
        return 2
    addon, extra = argv[0], argv[1:]
    os.environ["HANDSHAPE_ADDON_SOURCE"] = os.path.abspath(addon)
    try:
        install(addon)
    except Exception:
        traceback.print_exc()
        return 3
    import pytest
    args = [HERE, "-v", "-p", "no:cacheprovider", "-rfE"] + extra
    return int(pytest.main(args))


if __name__ == "__main__":
    code = main()
    print("run_blender_tests: exit code %d" % code)
    sys.stdout.flush()
    if code:
        sys.exit(code)
