"""Shared fixtures for the Blender tests (run inside Blender by run_blender_tests.py)."""

import os

import bpy
import pytest

from handshape import binding

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def reset_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    assert hasattr(bpy.types.Scene, "handshape"), "read_homefile dropped the add-on"


@pytest.fixture
def clean_scene():
    reset_scene()
    yield bpy.context.scene


@pytest.fixture(scope="session")
def dataset(tmp_path_factory):
    """3 subjects x 2 clean 640x480 depth frames."""
    folder = str(tmp_path_factory.mktemp("synth") / "ds")
    binding.synth_dataset(folder, subjects=3, frames_per_subject=2, seed=7, clean=True)
    return folder


@pytest.fixture(scope="session")
def model_k3(dataset, tmp_path_factory):
    """A quickly learned K = 3 model, saved as .hsm."""
    path = str(tmp_path_factory.mktemp("model") / "k3.hsm")
    with binding.Dataset.open(dataset) as ds:
        with binding.learn(ds, components=3, iterations=3, rounds=1, max_points=150) as m:
            m.save(path)
    return path


def call_op(op, **kw):
    """Call an operator; returns (result set, error message or None). An ERROR
    report makes bpy.ops raise RuntimeError: that is caught and returned."""
    try:
        return op(**kw), None
    except RuntimeError as e:
        return {'CANCELLED'}, str(e)
