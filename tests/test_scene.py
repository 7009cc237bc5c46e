"""engine.Scene validation: every kind of bad input gives a ValueError naming
the field and the index; degenerate triangles are dropped and counted."""
import numpy as np
import pytest

from engine import Camera, Lights, Materials, Scene


def tri_scene(**kw):
    args = dict(vertices=np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32),
                triangles=np.array([[0, 1, 2]], np.int32),
                materials=Materials.make(1), lights=Lights.make(["POINT"], position=[[0, 0, 1]]),
                camera=Camera(width=8, height=6))
    args.update(kw)
    return Scene(**args)


def test_valid_scene_builds():
    s = tri_scene()
    assert s.triangle_count == 1 and s.dropped_degenerate == 0
    np.testing.assert_allclose(s.face_normals(), [[0, 0, 1]])


@pytest.mark.parametrize("kw, message", [
    (dict(vertices=np.array([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]])), r"vertices\[1, 1\] is not finite"),
    (dict(vertices=np.array([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]])), r"vertices\[2, 1\] is not finite"),
    (dict(triangles=np.array([[0, 1, 3]])), r"triangles\[0, 2\] = 3 is out of range"),
    (dict(triangles=np.array([[0, -1, 2]])), r"triangles\[0, 1\] = -1 is out of range"),
    (dict(material=np.array([2])), r"material\[0\] = 2 is out of range"),
    (dict(normals=np.zeros((1, 3, 3))), r"normals\[0, 0\] has zero length"),
    (dict(normals=np.full((1, 3, 3), np.nan)), r"normals\[0, 0, 0\] is not finite"),
    (dict(smooth=np.array([True, False])), r"smooth: has 2 entries for 1 triangles"),
    (dict(world=[0, -1, 0]), r"world\[1\] is negative"),
    (dict(vertices=np.zeros((3, 2))), r"vertices: expected shape"),
])
def test_bad_geometry_is_named(kw, message):
    with pytest.raises(ValueError, match=message):
        tri_scene(**kw)


@pytest.mark.parametrize("make, message", [
    (lambda: Lights.make(["POINT", "POINT"], power=[10, -1]), r"lights.power\[1\] is negative"),
    (lambda: Lights.make(["POINT"], power=[np.nan]), r"lights.power\[0\] is not finite"),
    (lambda: Lights.make(["SPOT"], spot_size=[4.0]), r"lights.spot_size\[0\] = 4.0 is outside"),
    (lambda: Lights.make(["POINT"], color=[[1, 1, -0.5]]), r"lights.color\[0, 2\] is negative"),
    (lambda: Lights.make(["LASER"]), r"LASER"),
    (lambda: Lights.make(["SUN"], matrix=[np.zeros((4, 4))]), r"lights.matrix\[0\].*singular"),
    (lambda: Materials.make(2, kd=[[0.5, 0.5, 0.5], [0.5, -0.1, 0.5]]), r"materials.kd\[1, 1\] is negative"),
    (lambda: Materials.make(1, roughness=[1.5]), r"materials.roughness\[0\] = 1.5 is outside"),
    (lambda: Materials.make(1, ior=[0.0]), r"materials.ior\[0\] = 0.0 must be > 0"),
    (lambda: Materials.make(1, emission=[[np.inf, 0, 0]]), r"materials.emission\[0, 0\] is not finite"),
])
def test_bad_tables_are_named(make, message):
    with pytest.raises((ValueError, KeyError), match=message):
        make()


@pytest.mark.parametrize("cam, message", [
    (dict(width=0), r"camera.width = 0"),
    (dict(height=-3), r"camera.height = -3"),
    (dict(width=2.5), r"camera.width = 2.5"),
    (dict(lens_mm=0.0), r"camera.lens_mm = 0.0"),
    (dict(sensor_fit="DIAGONAL"), r"camera.sensor_fit"),
    (dict(clip_start=5.0, clip_end=1.0), r"clip range"),
    (dict(aperture_radius=0.1, focus_distance=0.0), r"focus_distance"),
    (dict(shutter=(1.0, 0.0)), r"camera.shutter"),
    (dict(matrix=np.zeros((4, 4))), r"camera.matrix is singular"),
    (dict(border=(0.5, 0.0, 0.4, 1.0)), r"camera.border"),
])
def test_bad_camera_is_named(cam, message):
    with pytest.raises(ValueError, match=message):
        tri_scene(camera=Camera(**cam))


def test_degenerate_triangles_dropped_and_counted():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [1e-3, 0, 0]], np.float32)
    t = np.array([[0, 1, 2], [0, 1, 3], [0, 0, 2], [0, 4, 1]], np.int32)   # 3 collinear / repeated
    s = tri_scene(vertices=v, triangles=t, material=np.zeros(4, np.int32))
    assert s.triangle_count == 1
    assert s.dropped_degenerate == 3
    assert any("degenerate" in w for w in s.warnings)


def test_tiny_but_well_shaped_triangle_survives():
    v = np.array([[0, 0, 0], [1e-6, 0, 0], [0, 1e-6, 0]], np.float32)
    s = tri_scene(vertices=v)
    assert s.triangle_count == 1


def test_empty_scene_is_valid():
    s = tri_scene(vertices=np.zeros((0, 3)), triangles=np.zeros((0, 3)))
    assert s.triangle_count == 0


def test_motion_needs_times():
    with pytest.raises(ValueError, match="motion_times: required"):
        tri_scene(object_motion=np.broadcast_to(np.eye(4), (1, 2, 4, 4)))
    with pytest.raises(ValueError, match="strictly increasing"):
        tri_scene(object_motion=np.broadcast_to(np.eye(4), (1, 2, 4, 4)), motion_times=[0.0, 0.0])
