"""Errors name what a Blender user knows (issue 23): the object and its own vertex / face
index, the material, the light — not only a flat array row of the exported tables."""
import numpy as np
import pytest

from engine import Camera, Lights, Materials, Scene

V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]], np.float32)
T = np.array([[0, 1, 2], [3, 4, 5], [4, 6, 5]], np.int32)
OBJ = dict(object_index=np.array([0, 1, 1]), object_names=["Floor", "Crate"])


def _scene(**kw):
    base = dict(vertices=V, triangles=T, materials=Materials.make(1), lights=Lights.empty(),
                camera=Camera(width=4, height=4), **OBJ)
    base.update(kw)
    return Scene(**base)


def test_a_nan_vertex_names_the_object_and_its_vertex():
    v = V.copy()
    v[6, 2] = np.nan                       # the Crate's vertex 3 (its rows start at 3)
    with pytest.raises(ValueError, match=r"^object 'Crate', vertex 3: vertices\[6, 2\] is not finite"):
        _scene(vertices=v)


def test_a_bad_face_row_names_the_object_and_its_face():
    with pytest.raises(ValueError, match=r"^object 'Crate', face 1: material\[2\] = 5 is out of range"):
        _scene(material=np.array([0, 0, 5]))


def test_material_and_light_rows_are_named():
    with pytest.raises(ValueError, match=r"^material 'Red': materials\.kd\[1, 0\] is negative"):
        Materials.make(2, kd=[(0.5, 0.5, 0.5), (-1.0, 0.0, 0.0)], names=["Grey", "Red"])
    with pytest.raises(ValueError, match=r"^light 'Fill': lights\.power\[1\] is negative"):
        Lights.make(["POINT", "POINT"], position=[(0, 0, 1), (0, 0, 2)], power=[1.0, -5.0], names=["Key", "Fill"])


def test_without_names_the_message_is_unchanged():
    v = V.copy()
    v[0, 0] = np.inf
    with pytest.raises(ValueError, match=r"^vertices\[0, 0\] is not finite"):
        Scene(vertices=v, triangles=T, materials=Materials.make(1), lights=Lights.empty(),
              camera=Camera(width=4, height=4))
