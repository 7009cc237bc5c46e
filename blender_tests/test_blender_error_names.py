"""A bad mesh in Blender is reported with Blender's names (issue 23): the ERROR report says
"object 'Crate', vertex 3", the index Blender's own vertex list shows."""
import math

import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed")
import addon_helpers as H  # noqa: E402


def test_a_nan_vertex_is_reported_as_the_objects_vertex(empty_scene):
    sc = empty_scene
    H.camera(location=(0, -5, 0), rotation=(math.pi / 2, 0, 0))
    H.plane(name="Floor")
    crate = H.cube(name="Crate")
    crate.data.vertices[3].co = (float("nan"), 0.0, 0.0)
    sc.illum.mode = "PREVIEW"
    with pytest.raises(RuntimeError) as e:          # Blender turns the ERROR report into this
        bpy.ops.render.render()
    assert "object 'Crate', vertex 3:" in str(e.value) and "not finite" in str(e.value)
