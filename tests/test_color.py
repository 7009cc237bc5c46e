"""engine.color against colour-science 0.4.6, the seed's HSV table, and round trips."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

colour = pytest.importorskip("colour")

from engine import color  # noqa: E402

RNG_SEED = 20240610
SRGB_CS = colour.RGB_COLOURSPACES["sRGB"]


def random_rgb(n=2000, lo=0.0, hi=1.0, seed=RNG_SEED):
    """(n, 3) uniform RGB plus greys, ties and the cube's corners (the special cases)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(lo, hi, (n, 3))
    a[:50] = a[:50, :1]                              # greys
    a[50:100, 1] = a[50:100, 0]                      # R == G ties
    a[100:150, 2] = a[100:150, 1]                    # G == B ties
    corners = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], float)
    return np.vstack([a, corners])


def hue_distance(h1, h2):
    """Distance between hues in degrees on the circle."""
    d = np.abs(np.asarray(h1) - np.asarray(h2)) % 360.0
    return np.minimum(d, 360.0 - d)


finite_unit = st.floats(0.0, 1.0, allow_nan=False, width=64)
rgb_arrays = arrays(np.float64, st.tuples(st.integers(1, 8), st.just(3)), elements=finite_unit)


# ---------------------------------------------------------------- HSV

def test_rgb_to_hsv_matches_colour_science():
    rgb = random_rgb()
    ours = color.rgb_to_hsv(rgb)
    ref = colour.RGB_to_HSV(rgb)                     # H in [0, 1]
    assert np.all(hue_distance(ours[:, 0], ref[:, 0] * 360.0) < 1e-9)
    np.testing.assert_allclose(ours[:, 1:], ref[:, 1:], atol=1e-12)


def test_hsv_to_rgb_matches_colour_science():
    rng = np.random.default_rng(RNG_SEED)
    hsv = np.column_stack([rng.uniform(0, 360, 2000), rng.uniform(0, 1, 2000), rng.uniform(0, 1, 2000)])
    ref = colour.HSV_to_RGB(hsv * [1 / 360.0, 1, 1])
    np.testing.assert_allclose(color.hsv_to_rgb(hsv), ref, atol=1e-12)


@pytest.mark.parametrize("rgb, hsv", [
    ((1, 0, 0), (0, 1, 1)),        # red
    ((1, 1, 0), (60, 1, 1)),       # yellow
    ((0, 1, 0), (120, 1, 1)),      # green
    ((0, 1, 1), (180, 1, 1)),      # cyan
    ((0, 0, 1), (240, 1, 1)),      # blue
    ((1, 0, 1), (300, 1, 1)),      # magenta
    ((1, 1, 1), (0, 0, 1)),        # white
    ((0, 0, 0), (0, 0, 0)),        # black
])
def test_seed_hsv_table(rgb, hsv):
    np.testing.assert_allclose(color.rgb_to_hsv(np.array(rgb, float)), hsv, atol=1e-12)
    np.testing.assert_allclose(color.hsv_to_rgb(np.array(hsv, float)), rgb, atol=1e-12)


def test_hue_range_and_greys():
    """0 <= H < 360 everywhere; greys (max == min) get H = 0 and S = 0."""
    hsv = color.rgb_to_hsv(random_rgb(lo=-0.5, hi=2.0))
    assert np.all((hsv[:, 0] >= 0.0) & (hsv[:, 0] < 360.0))
    greys = np.linspace(0, 1, 11)[:, None].repeat(3, axis=1)
    g = color.rgb_to_hsv(greys)
    assert np.all(g[:, :2] == 0.0)
    np.testing.assert_array_equal(g[:, 2], greys[:, 0])
    # A hue a hair below 360 must not round up to 360.
    assert color.rgb_to_hsv(np.array([1.0, 0.0, 1e-17]))[0] < 360.0


def test_additive_complement_is_180_degrees_away():
    """rgb' = max + min - rgb (same S and V) has the opposite hue: red/cyan, green/magenta..."""
    np.testing.assert_allclose(color.rgb_to_hsv(np.array([0.0, 1, 1]))[0]
                               - color.rgb_to_hsv(np.array([1.0, 0, 0]))[0], 180.0)
    rgb = random_rgb()[200:]                         # no greys, whose hue is undefined
    rgb = rgb[np.ptp(rgb, axis=1) > 1e-6]
    comp = rgb.max(1, keepdims=True) + rgb.min(1, keepdims=True) - rgb
    h, hc = color.rgb_to_hsv(rgb), color.rgb_to_hsv(comp)
    assert np.all(np.abs(hue_distance(h[:, 0], hc[:, 0]) - 180.0) < 1e-6)
    np.testing.assert_allclose(hc[:, 1:], h[:, 1:], atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(rgb_arrays)
def test_rgb_hsv_round_trip(rgb):
    np.testing.assert_allclose(color.hsv_to_rgb(color.rgb_to_hsv(rgb)), rgb, atol=1e-12)


def test_hsv_to_rgb_wraps_hue():
    hsv = np.array([[30.0, 0.7, 0.9]])
    for k in (-2, -1, 1, 3):
        np.testing.assert_allclose(color.hsv_to_rgb(hsv + [360.0 * k, 0, 0]), color.hsv_to_rgb(hsv),
                                   atol=1e-12)


# ---------------------------------------------------------------- CMY / CMYK

def test_cmy_matches_colour_science_and_inverts():
    rgb = random_rgb()
    cmy = color.rgb_to_cmy(rgb)
    np.testing.assert_allclose(cmy, colour.RGB_to_CMY(rgb), atol=1e-15)
    np.testing.assert_allclose(color.cmy_to_rgb(cmy), rgb, atol=1e-15)


def test_cmyk_matches_colour_science():
    rgb = random_rgb()
    rgb = rgb[rgb.max(1) > 0]                        # colour divides by zero on black
    ref = colour.CMY_to_CMYK(colour.RGB_to_CMY(rgb))
    ours = color.rgb_to_cmyk(rgb)
    assert ours.shape == rgb.shape[:-1] + (4,)
    np.testing.assert_allclose(ours, ref, atol=1e-12)
    np.testing.assert_allclose(ours[:, 3], 1.0 - rgb.max(1), atol=1e-15)


def test_cmyk_black_and_round_trip():
    np.testing.assert_array_equal(color.rgb_to_cmyk(np.zeros(3)), [0, 0, 0, 1])
    rgb = random_rgb()
    cmyk = color.rgb_to_cmyk(rgb)
    assert np.all(np.isfinite(cmyk)) and np.all((cmyk >= 0) & (cmyk <= 1 + 1e-15))
    np.testing.assert_allclose(color.cmyk_to_rgb(cmyk), rgb, atol=1e-12)


# ---------------------------------------------------------------- RGB <-> XYZ

def test_matrix_is_the_derived_srgb_npm():
    """Derived from primaries + D65 (SMPTE RP 177): colour's npm exactly, IEC 61966-2-1's
    4-decimal matrix to its rounding, and white (1,1,1) -> D65 at Y = 1."""
    npm = colour.normalised_primary_matrix(SRGB_CS.primaries, SRGB_CS.whitepoint)
    np.testing.assert_allclose(color.RGB_TO_XYZ, npm, atol=1e-14)
    np.testing.assert_allclose(color.RGB_TO_XYZ, SRGB_CS.matrix_RGB_to_XYZ, atol=1e-4)
    np.testing.assert_allclose(color.XYZ_TO_RGB @ color.RGB_TO_XYZ, np.eye(3), atol=1e-14)
    white = color.linear_rgb_to_xyz(np.ones(3))
    assert white[1] == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(color.xyz_to_xyY(white)[:2], color.D65_WHITE_XY, atol=1e-15)


def test_linear_rgb_to_xyz_matches_colour_science():
    rgb = random_rgb(lo=-0.2, hi=3.0)
    npm = colour.normalised_primary_matrix(SRGB_CS.primaries, SRGB_CS.whitepoint)
    xyz = color.linear_rgb_to_xyz(rgb)
    np.testing.assert_allclose(xyz, rgb @ npm.T, atol=1e-13)
    # colour's sRGB space uses the rounded IEC matrix: agreement to its 4 decimals.
    ref = colour.RGB_to_XYZ(rgb, colourspace=SRGB_CS, apply_cctf_decoding=False)
    np.testing.assert_allclose(xyz, ref, atol=3e-4)
    np.testing.assert_allclose(color.xyz_to_linear_rgb(xyz), rgb, atol=1e-12)


def test_rgb_to_xyz_matrix_user_primaries():
    for name in ("ITU-R BT.2020", "Display P3", "ACEScg"):
        cs = colour.RGB_COLOURSPACES[name]
        ref = colour.normalised_primary_matrix(cs.primaries, cs.whitepoint)
        np.testing.assert_allclose(color.rgb_to_xyz_matrix(cs.primaries, cs.whitepoint), ref,
                                   atol=1e-12)


def test_rgb_to_xyz_matrix_rejects_bad_input():
    with pytest.raises(ValueError, match="primaries_xy"):
        color.rgb_to_xyz_matrix(np.zeros((3, 3)), color.D65_WHITE_XY)
    with pytest.raises(ValueError, match="white_xy"):
        color.rgb_to_xyz_matrix(color.REC709_PRIMARIES_XY, [0.3, 0.3, 0.4])
    with pytest.raises(ValueError, match="collinear"):
        color.rgb_to_xyz_matrix([[0.1, 0.1], [0.2, 0.2], [0.3, 0.3]], color.D65_WHITE_XY)


def test_luminance_is_the_y_row():
    rgb = random_rgb()
    np.testing.assert_allclose(color.luminance(rgb), color.linear_rgb_to_xyz(rgb)[:, 1], atol=1e-15)
    assert color.LUMINANCE_WEIGHTS.sum() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(color.LUMINANCE_WEIGHTS, [0.2126, 0.7152, 0.0722], atol=1e-4)


# ---------------------------------------------------------------- xyY

def test_xyY_matches_colour_science():
    xyz = color.linear_rgb_to_xyz(random_rgb()[1:])     # first row is black
    xyz = xyz[xyz.sum(1) > 0]
    np.testing.assert_allclose(color.xyz_to_xyY(xyz), colour.XYZ_to_xyY(xyz), atol=1e-14)
    xyY = color.xyz_to_xyY(xyz)
    np.testing.assert_allclose(color.xyY_to_xyz(xyY), colour.xyY_to_XYZ(xyY), atol=1e-13)
    np.testing.assert_allclose(color.xyY_to_xyz(xyY), xyz, atol=1e-13)


def test_black_has_the_white_point_chromaticity():
    xyY = color.xyz_to_xyY(np.zeros((2, 3)))
    np.testing.assert_array_equal(xyY, [[0.3127, 0.3290, 0.0]] * 2)
    np.testing.assert_array_equal(color.xyY_to_xyz(xyY), np.zeros((2, 3)))
    np.testing.assert_array_equal(color.xyY_to_xyz([0.3, 0.0, 0.5]), [0, 0, 0])  # y = 0


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, (5, 3), elements=st.floats(1e-9, 1e6, allow_nan=False)))
def test_xyz_xyY_round_trip(xyz):
    """Exact inverse wherever Y > 0 (at Y = 0 xyY cannot hold X and Z: it is black)."""
    back = color.xyY_to_xyz(color.xyz_to_xyY(xyz))
    # Z = (1 - x - y) Y / y cancels when x + y ~ 1: the error scales with X + Y + Z.
    assert np.all(np.abs(back - xyz) <= 1e-13 * xyz.sum(axis=1, keepdims=True))


# ---------------------------------------------------------------- sRGB curve

def test_srgb_curve_matches_colour_science():
    x = np.concatenate([np.linspace(0, 1, 2001), np.geomspace(1e-6, 20, 500), [0.0031308]])
    np.testing.assert_allclose(color.srgb_encode(x), colour.cctf_encoding(x, "sRGB"), atol=1e-13)
    x = x[np.abs(x - 0.04045) > 1e-7]   # colour switches branch at 12.92 * 0.0031308, IEC at 0.04045
    np.testing.assert_allclose(color.srgb_decode(x), colour.cctf_decoding(x, "sRGB"), atol=1e-13)
    # The two pieces meet to within 3e-9 at the thresholds (the standard's rounding).
    assert abs(0.04045 / 12.92 - ((0.04045 + 0.055) / 1.055) ** 2.4) < 3e-9
    assert abs(12.92 * 0.0031308 - (1.055 * 0.0031308 ** (1 / 2.4) - 0.055)) < 3e-8
    assert color.srgb_encode(1.0) == pytest.approx(1.0, abs=1e-15)
    assert color.srgb_encode(0.18) == pytest.approx(0.461356, abs=1e-6)


def test_srgb_negative_values_are_odd_symmetric():
    x = np.linspace(0, 3, 301)
    np.testing.assert_array_equal(color.srgb_encode(-x), -color.srgb_encode(x))
    np.testing.assert_array_equal(color.srgb_decode(-x), -color.srgb_decode(x))


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, (6,), elements=st.floats(-1e3, 1e3, allow_nan=False)))
def test_srgb_round_trip(x):
    """Inverse to 1e-12 relative, except within the standard's own seam: its rounded
    constants (0.0031308, 0.04045) make the two pieces miss each other by ~3e-8."""
    near_seam = (np.abs(np.abs(x) - 0.0031308) < 1e-7) | (np.abs(np.abs(x) - 0.04045) < 1e-7)
    tol = np.where(near_seam, 5e-8, 1e-12 * np.abs(x) + 1e-15)
    assert np.all(np.abs(color.srgb_decode(color.srgb_encode(x)) - x) <= tol)
    assert np.all(np.abs(color.srgb_encode(color.srgb_decode(x)) - x) <= tol)


# ---------------------------------------------------------------- shapes, dtypes, extremes

THREE = [color.rgb_to_hsv, color.hsv_to_rgb, color.rgb_to_cmy, color.cmy_to_rgb, color.rgb_to_cmyk,
         color.linear_rgb_to_xyz, color.xyz_to_linear_rgb, color.xyz_to_xyY, color.xyY_to_xyz,
         color.srgb_encode, color.srgb_decode, color.luminance]


@pytest.mark.parametrize("f", THREE + [color.cmyk_to_rgb], ids=lambda f: f.__name__)
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_dtype_and_shape_preserved(f, dtype):
    n = 4 if f is color.cmyk_to_rgb else 3
    a = np.random.default_rng(1).uniform(0.05, 1, (2, 5, n)).astype(dtype)
    out = f(a)
    assert out.dtype == dtype
    expect = {color.rgb_to_cmyk: (2, 5, 4), color.cmyk_to_rgb: (2, 5, 3), color.luminance: (2, 5)}
    assert out.shape == expect.get(f, (2, 5, 3))


@pytest.mark.parametrize("f", THREE, ids=lambda f: f.__name__)
def test_no_nan_on_extreme_inputs(f):
    a = np.array([[0, 0, 0], [1e30, 1e30, 1e30], [1e30, 0, 0], [0, 0, 1e30],
                  [-1, -2, -3], [-1e30, 1, 0], [1e-300, 0, 0], [-0.5, 0.5, 0.25]], float)
    with np.errstate(all="raise"):                   # no hidden 0/0 or overflow either
        out = f(a)
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("f, name", [
    (color.rgb_to_hsv, "rgb"), (color.hsv_to_rgb, "hsv"), (color.rgb_to_cmy, "rgb"),
    (color.cmy_to_rgb, "cmy"), (color.rgb_to_cmyk, "rgb"), (color.cmyk_to_rgb, "cmyk"),
    (color.linear_rgb_to_xyz, "rgb"), (color.xyz_to_linear_rgb, "xyz"),
    (color.xyz_to_xyY, "xyz"), (color.xyY_to_xyz, "xyY"), (color.luminance, "rgb"),
])
def test_wrong_last_axis_names_the_argument(f, name):
    with pytest.raises(ValueError, match=rf"\b{name} must have shape \(\.\.\., [34]\)"):
        f(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=name):
        f(1.0)
