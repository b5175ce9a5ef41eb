# Sourced by the scripts that run the add-on in the real Blender (tests/blender/run.sh,
# tests/blender/run_xvfb.sh, tools/panel_screenshot.sh) after they set ROOT: builds the
# add-on zip (ZIP) and points Blender at a temporary user folder (TMP, removed on exit)
# so your own preferences and add-ons stay untouched. BLENDER: the binary to run.
BLENDER=${BLENDER:-blender}
ZIP=$("$ROOT/tools/build_addon.sh" ${HS_BUILD:-} | tail -n 1)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
export BLENDER_USER_SCRIPTS="$TMP/scripts" BLENDER_USER_CONFIG="$TMP/config"
mkdir -p "$BLENDER_USER_SCRIPTS/addons" "$BLENDER_USER_CONFIG"
