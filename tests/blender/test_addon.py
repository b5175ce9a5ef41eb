import addon_utils
import bpy
import pytest

from handshape import binding


def test_library_version_matches_header():
    assert binding.lib().hs_version() == binding.HS_VERSION == 100
    assert binding.version_string() == "0.1.0"


def test_enable_disable_cycle():
    assert hasattr(bpy.ops.handshape, "import_scans")
    for _ in range(2):
        addon_utils.disable("handshape", default_set=True)
        assert not hasattr(bpy.types.Scene, "handshape")
        assert "handshape" not in bpy.context.preferences.addons
        addon_utils.enable("handshape", default_set=True)
        assert "handshape" in bpy.context.preferences.addons
        assert hasattr(bpy.types.Scene, "handshape")
        from handshape import operators
        assert operators.library_error == ""
        assert bpy.ops.handshape.load_template.poll()


def test_missing_library_gives_clear_error(tmp_path):
    with pytest.raises(binding.HandshapeError) as ei:
        binding.load_library(str(tmp_path / "nope" / "libhandshape.so"))
    assert "not found" in str(ei.value)
    # the loaded library is unchanged
    assert binding.lib().hs_version() == 100


def test_errors_carry_status_and_message(tmp_path):
    bad = tmp_path / "bad.hsm"
    bad.write_bytes(b"not a model at all")
    with pytest.raises(binding.HandshapeError) as ei:
        binding.Model.load(str(bad))
    assert ei.value.status == 6  # HS_ERR_FORMAT
    assert "not a handshape model" in ei.value.message


def test_arrays_checked_before_c():
    import numpy as np
    with binding.Model.template() as m:
        theta = np.zeros(m.num_pose_dofs)
        with pytest.raises(TypeError):
            m.pose(np.ones(1, dtype=np.float32), theta)
        with pytest.raises(ValueError):
            m.pose(np.ones(2), theta)
        with pytest.raises(ValueError):
            m.pose(np.ones(1), np.zeros((m.num_pose_dofs, 2))[:, 0])  # not contiguous
        v, j = m.pose(np.ones(1), theta)
        assert v.shape == (m.num_vertices, 3) and j.shape == (25, 3)


def test_closed_handle_and_destroy_none():
    m = binding.Model.template()
    m.close()
    m.close()  # idempotent
    with pytest.raises(ValueError):
        m.num_vertices


def test_progress_cancel(tmp_path):
    calls = []

    def cb(info):
        calls.append(info)
        return len(calls) >= 2

    with pytest.raises(binding.HandshapeError) as ei:
        binding.synth_dataset(str(tmp_path / "c"), subjects=2, frames_per_subject=3, progress=cb)
    assert ei.value.cancelled
    assert len(calls) == 2 and calls[0]["stage"]


def test_synth_options_layout(tmp_path):
    """The binding's hs_synth_options ends as the C struct does: its last
    fields reach the library (the recipe records them) and a bad one is
    refused by name, not read from the wrong offset."""
    import json
    d = tmp_path / "fs"
    binding.synth_dataset(str(d), subjects=1, frames_per_subject=1, clean=True,
                          view_spread_deg=90.0, factored_shapes=1, shape_detail=0.25)
    recipe = json.loads((d / "synth.json").read_text())
    assert recipe["view_spread_deg"] == 90.0
    assert recipe["factored_shapes"] is True and recipe["shape_detail"] == 0.25
    with pytest.raises(binding.HandshapeError) as ei:
        binding.synth_dataset(str(tmp_path / "bad"), subjects=1, frames_per_subject=1,
                              shape_detail=0.5)
    assert "but factored_shapes is 0" in str(ei.value)
