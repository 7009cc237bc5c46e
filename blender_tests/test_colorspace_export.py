"""Colour spaces measured from Blender's OCIO config (addon/export/colorspace.py).

colour-science is the independent oracle of the matrices: primaries-derived
RGB-to-RGB with Bradford adaptation to Linear Rec.709 (measured agreement
< 6e-6 for every linear space below).  Spaces that are not a matrix must be
recognised as such (read as Linear by the engine, with a warning).
"""
import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed")
colour = pytest.importorskip("colour", reason="colour-science is the oracle of these tests")

from addon.export import colorspace as CS  # noqa: E402
from addon.export import image as IM  # noqa: E402


def _cs(name):
    c = colour.RGB_COLOURSPACES[name].copy()
    c.use_derived_transformation_matrices(True)
    return c


def _oracle(name):
    if name == "XYZ D65":
        return _cs("sRGB").matrix_XYZ_to_RGB
    return colour.matrix_RGB_to_RGB(_cs(name), _cs("sRGB"), chromatic_adaptation_transform="Bradford")


@pytest.fixture
def fresh(bpy):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


@pytest.mark.parametrize("blender, oracle, transfer", [
    ("ACEScg", "ACEScg", "linear"), ("ACES2065-1", "ACES2065-1", "linear"),
    ("Linear Rec.2020", "ITU-R BT.2020", "linear"), ("Linear DCI-P3 D65", "P3-D65", "linear"),
    ("Linear FilmLight E-Gamut", "FilmLight E-Gamut", "linear"),
    ("Linear CIE-XYZ D65", "XYZ D65", "linear"),
    ("Display P3", "P3-D65", "srgb"), ("Rec.2020", "ITU-R BT.2020", "gamma2.4"),
    ("Rec.1886", "sRGB", "gamma2.4")])
def test_measured_matrix_equals_colour_science(fresh, blender, oracle, transfer):
    got = CS.colorspace_transform(blender)
    assert got is not None, f"{blender}: not recognised as a matrix space"
    m, t = got
    assert t == transfer
    # linear spaces: exact to the probe's float32; transfer spaces carry OCIO's fast power (~5e-5)
    tol = 1e-5 if transfer == "linear" else 1.5e-4
    np.testing.assert_allclose(m, _oracle(oracle), atol=tol)


@pytest.mark.parametrize("name", ["AgX Log", "Filmic Log", "ACEScct", "Rec.2100-PQ", "Filmic sRGB"])
def test_lut_spaces_are_not_matrices(fresh, name):
    assert CS.colorspace_transform(name) is None


def test_builtin_spaces_need_no_transform(fresh):
    for name in ("sRGB", "Non-Color", "Linear Rec.709"):
        assert CS.colorspace_transform(name) is None


def test_exported_images_carry_their_transform(fresh, tmp_path):
    from PIL import Image
    import engine  # noqa: F401
    from engine.shader.texture import build_atlas
    path = str(tmp_path / "t.png")
    Image.fromarray(np.full((2, 3, 3), 128, np.uint8)).save(path)
    rows = {}
    table = IM.ImageTable([])
    for cs in ("ACEScg", "AgX Log", "sRGB"):
        img = bpy.data.images.load(path, check_existing=False)
        img.name = cs
        img.colorspace_settings.name = cs
        rows[cs] = table.index(img)
    specs = table.specs()
    np.testing.assert_allclose(specs[rows["ACEScg"]].colorspace_matrix, _oracle("ACEScg"), atol=1e-5)
    assert specs[rows["AgX Log"]].colorspace_matrix is None
    assert specs[rows["sRGB"]].colorspace_matrix is None
    atlas = build_atlas(specs)
    assert any("'AgX Log'" in w and "read as Linear" in w for w in atlas.warnings)
    assert atlas.left_out == ["image colour space 'AgX Log' (not a matrix: read as Linear)"]
