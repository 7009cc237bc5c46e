"""Images in colour spaces that are a matrix (+ a transfer) from scene linear.

colour-science (``import colour``) is the independent oracle: its RGB-to-RGB
matrices (primaries-derived, Bradford adaptation: what Blender's OCIO config
gives, blender_tests/test_colorspace_export.py) and its sRGB decoding.  The
engine converts at load as Cycles does (texture.py, module doc): 8-bit images
end up as half floats written by truncation, so those are compared within one
half ULP; float32 images within float32 rounding.
"""
import numpy as np
import pytest

from engine.shader.texture import (INTERP_CLOSEST, EXT_REPEAT, ImageSpec, build_atlas,
                                   float_to_half_image, tex_image_node, to_scene_linear)

colour = pytest.importorskip("colour", reason="colour-science is the oracle of these tests")


def _cs(name):
    c = colour.RGB_COLOURSPACES[name].copy()
    c.use_derived_transformation_matrices(True)
    return c


def _matrix(name):
    return colour.matrix_RGB_to_RGB(_cs(name), _cs("sRGB"), chromatic_adaptation_transform="Bradford")


def _lookup(spec):
    """Every texel of the image through tex_image_node (Closest, at texel centres)."""
    atlas = build_atlas([spec])
    h, w = spec.pixels.shape[:2]
    out = np.empty((h, w, 4))
    for y in range(h):
        for x in range(w):
            out[y, x] = tex_image_node(*atlas.args, 0, (x + 0.5) / w, (y + 0.5) / h,
                                       INTERP_CLOSEST, EXT_REPEAT, False)
    return out, atlas


def _half_ulp(x):
    e = np.floor(np.log2(np.maximum(np.abs(x), 2.0 ** -14)))
    return 2.0 ** (e - 10)


def _bound(want, inp, m):
    """Cycles' half storage: the input rounded to half (half an ULP each, through |M|),
    then the output truncated (one ULP)."""
    return _half_ulp(want) + (0.5 * _half_ulp(inp)) @ np.abs(m).T + 1e-7


def _rgb8(seed=1, h=5, w=7, alpha=False):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (h, w, 4 if alpha else 3), dtype=np.uint8)


@pytest.mark.parametrize("name", ["ACEScg", "ITU-R BT.2020", "ACES2065-1", "P3-D65"])
def test_8bit_matrix_space_matches_colour_science(name):
    px = _rgb8()
    m = _matrix(name)
    got, atlas = _lookup(ImageSpec("img", px, name, colorspace_matrix=m))
    want = colour.RGB_to_RGB(px / 255.0, _cs(name), _cs("sRGB"), chromatic_adaptation_transform="Bradford")
    assert np.all(np.abs(got[..., :3] - want) <= _bound(want, px / 255.0, m))
    assert np.all(got[..., 3] == 1.0)
    assert not atlas.warnings and not atlas.left_out
    assert atlas.u16.size == px.shape[0] * px.shape[1] * 4 and atlas.u8.size == 0   # RGBA halves


def test_float32_image_is_converted_in_float32():
    rng = np.random.default_rng(2)
    px = rng.uniform(-0.2, 3.0, (4, 6, 3)).astype(np.float32)
    got, atlas = _lookup(ImageSpec("hdr", px, "ACEScg", colorspace_matrix=_matrix("ACEScg")))
    want = colour.RGB_to_RGB(px.astype(np.float64), _cs("ACEScg"), _cs("sRGB"),
                             chromatic_adaptation_transform="Bradford")
    np.testing.assert_allclose(got[..., :3], want, rtol=1e-6, atol=1e-6)
    assert atlas.f32.size == px.shape[0] * px.shape[1] * 4


def test_srgb_transfer_space_matches_colour_science():
    """Display P3: sRGB-encoded P3-D65 (OCIO's sRGB curve differs from the IEC one by < 2e-6)."""
    px = _rgb8(3)
    got, _ = _lookup(ImageSpec("p3", px, "Display P3", colorspace_matrix=_matrix("P3-D65"),
                               colorspace_transfer="srgb"))
    lin = colour.models.eotf_sRGB(px / 255.0)
    m = _matrix("P3-D65")
    want = lin @ m.T
    # the input's half rounding goes through the curve's slope (at most 2.4 near 1)
    assert np.all(np.abs(got[..., :3] - want) <= _bound(want, 2.4 * px / 255.0, m) + 2e-6)


def test_gamma_transfer_and_straight_alpha():
    """Rec.1886 (gamma 2.4, Rec.709 primaries): straight alpha is associated first;
    the colour output is the converted colour times alpha (texture.py)."""
    px = _rgb8(4, alpha=True)
    px[0, 0, 3] = 0
    got, _ = _lookup(ImageSpec("g", px, "Rec.1886", colorspace_matrix=np.eye(3),
                               colorspace_transfer="gamma2.4", alpha_mode="STRAIGHT"))
    f = px / 255.0
    want = colour.models.eotf_BT1886(f[..., :3], L_B=0, L_W=1) * f[..., 3:]
    # input and alpha rounded to half, the association and the result truncated
    assert np.all(np.abs(got[..., :3] - want) <= 2 * _half_ulp(want) + 2.4 * _half_ulp(f[..., :3]) + 1e-6)
    np.testing.assert_allclose(got[..., 3], f[..., 3], atol=1e-3)
    assert np.all(got[0, 0, :3] == 0.0)


def test_grey_image_takes_the_mean_of_the_converted_channels():
    px = _rgb8(5)[..., :1]
    m = _matrix("ACEScg")
    got, _ = _lookup(ImageSpec("grey", px, "ACEScg", colorspace_matrix=m))
    k = m.sum(axis=1).mean()
    want = (px / 255.0) * k
    assert np.all(np.abs(got[..., :1] - want) <= _half_ulp(want) + 0.5 * k * _half_ulp(px / 255.0) + 1e-7)


def test_half_store_truncates_like_cycles_5_0():
    f = np.array([1.0 + 2 ** -11, 1.0 + 3 * 2 ** -11, -1.0 - 2 ** -11, 1e-5, 7e4, np.inf], np.float32)
    np.testing.assert_array_equal(float_to_half_image(f).astype(np.float64),
                                  [1.0, 1.0 + 2 ** -10, -1.0, 0.0, 65504.0, 65504.0])


def test_a_lut_space_is_read_as_linear_with_a_warning_and_left_out():
    px = _rgb8(6)
    spec = ImageSpec("log", px, "AgX Log")
    got, atlas = _lookup(spec)
    assert any("'log'" in w and "AgX Log" in w and "read as Linear" in w for w in atlas.warnings)
    assert atlas.left_out == ["image colour space 'AgX Log' (not a matrix: read as Linear)"]
    np.testing.assert_allclose(got[..., :3], px / 255.0, atol=1e-7)


def test_bad_matrices_are_refused():
    px = _rgb8()
    with pytest.raises(ValueError, match="3x3"):
        ImageSpec("a", px, "ACEScg", colorspace_matrix=np.eye(2))
    with pytest.raises(ValueError, match="3x3"):
        ImageSpec("a", px, "ACEScg", colorspace_matrix=np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="colorspace_transfer"):
        ImageSpec("a", px, "ACEScg", colorspace_matrix=np.eye(3), colorspace_transfer="log")
    with pytest.raises(ValueError, match="built in"):
        ImageSpec("a", px, "sRGB", colorspace_matrix=np.eye(3))
    assert np.isfinite(to_scene_linear(px, "STRAIGHT", np.eye(3), "srgb").astype(np.float32)).all()
