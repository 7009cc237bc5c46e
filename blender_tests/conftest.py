"""Shared fixtures of the bpy test suite.

Tests that need Blender's ``bpy`` module skip with a reason where it is absent
(``pytest.importorskip`` in each module, or the ``bpy`` fixture here); the
Blender 3.4 binary test needs only ``/usr/bin/blender``.
"""
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

BPY_REASON = ("bpy (Blender as a Python module) is not installed; "
              "pip install bpy==5.0.1 (Python 3.11) to run the add-on tests")


@pytest.fixture
def bpy():
    return pytest.importorskip("bpy", reason=BPY_REASON)


@pytest.fixture
def addon(bpy):
    """The add-on package, registered."""
    import addon as pkg
    pkg.register()
    return pkg


@pytest.fixture
def empty_scene(bpy, addon):
    """An empty factory file (no world, no objects) with the ILLUM engine, 32×24 px."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon.register()
    sc = bpy.context.scene
    sc.render.engine = "ILLUM"
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 32, 24, 100
    return sc
