"""engine.gamut: the shipped CIE table, gamut triangles, light mixing, gamut mapping,
the chromaticity plot and the `illum gamut` command."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

colour = pytest.importorskip("colour")

from engine import color, gamut  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
CMFS = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]


def xy_of(rgb):
    return color.xyz_to_xyY(color.linear_rgb_to_xyz(rgb))[..., :2]


# ---------------------------------------------------------------- the CIE table

def test_shipped_cmf_table_is_colour_sciences_5nm_table():
    wl, cmf = gamut.cie1931_cmfs()
    np.testing.assert_array_equal(wl, np.arange(360, 831, 5))
    np.testing.assert_array_equal(cmf, CMFS.values[::5])       # colour's table is 1 nm, 360..830
    np.testing.assert_array_equal(CMFS.wavelengths[::5], wl)


def test_make_cie_table_script_reproduces_the_file(tmp_path):
    out = tmp_path / "t.csv"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "make_cie_table.py"), str(out)],
                   check=True, capture_output=True)
    rows = lambda p: [ln for ln in Path(p).read_text().splitlines() if not ln.startswith("#")]
    assert rows(out) == rows(gamut.CIE_TABLE_PATH)


def test_spectral_locus_matches_colour_science():
    wl, xy = gamut.spectral_locus()
    np.testing.assert_allclose(xy, colour.XYZ_to_xy(CMFS.values[::5]), atol=1e-14)
    # interpolated wavelengths lie between their 5 nm neighbours' CMFs
    w, xy_i = gamut.spectral_locus([520.0, 522.5])
    np.testing.assert_allclose(xy_i[0], xy[wl == 520][0], atol=1e-15)
    with pytest.raises(ValueError, match="wavelengths_nm"):
        gamut.spectral_locus([300.0])


# ---------------------------------------------------------------- in_gamut

def test_primaries_white_and_edges_are_inside():
    p = gamut.SRGB_PRIMARIES
    assert np.all(gamut.in_gamut(p))                              # corners: boundary inclusive
    assert gamut.in_gamut(gamut.D65_WHITE)
    mids = 0.5 * (p + np.roll(p, -1, axis=0))
    assert np.all(gamut.in_gamut(mids))                           # edge midpoints
    np.testing.assert_allclose(gamut.D65_WHITE, [0.3127, 0.3290])


def test_points_just_outside_are_outside():
    p = gamut.SRGB_PRIMARIES
    centroid = p.mean(axis=0)
    assert not np.any(gamut.in_gamut(p + 1e-6 * (p - centroid)))  # beyond each corner
    mids = 0.5 * (p + np.roll(p, -1, axis=0))
    edge = np.roll(p, -1, axis=0) - p
    normal = np.column_stack([edge[:, 1], -edge[:, 0]])           # outward for CCW R, G, B
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    assert not np.any(gamut.in_gamut(mids + 1e-7 * normal))
    assert np.all(gamut.in_gamut(mids - 1e-7 * normal))


def test_spectral_colours_are_outside_srgb():
    _, xy520 = gamut.spectral_locus([520.0])
    assert not gamut.in_gamut(xy520[0])
    wl, xy = gamut.spectral_locus()
    assert not np.any(gamut.in_gamut(xy))                         # no pure spectral colour fits


def test_in_gamut_equals_nonnegative_linear_rgb():
    """sRGB's triangle is exactly the chromaticities with R, G, B >= 0."""
    rng = np.random.default_rng(7)
    rgb = rng.uniform(-0.5, 1.0, (5000, 3))
    rgb = rgb[rgb.sum(1) > 0.1]
    margin = rgb.min(1) / rgb.sum(1)                               # keep clear of the edges
    rgb = rgb[np.abs(margin) > 1e-6]
    np.testing.assert_array_equal(gamut.in_gamut(xy_of(rgb)), rgb.min(1) >= 0.0)


def test_in_gamut_winding_shape_and_degenerate():
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 0.8, (4, 50, 2))
    inside = gamut.in_gamut(xy)
    assert inside.shape == (4, 50) and inside.dtype == bool
    np.testing.assert_array_equal(gamut.in_gamut(xy, gamut.SRGB_PRIMARIES[::-1]), inside)
    with pytest.raises(ValueError, match="xy"):
        gamut.in_gamut(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="primaries"):
        gamut.in_gamut(xy, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="collinear"):
        gamut.in_gamut(xy, [[0, 0], [0.5, 0.5], [1, 1]])


# ---------------------------------------------------------------- mixing lights

def _mix_xy(lights_xy, weights):
    """Chromaticity of the additive mix of lights (xy, luminance weights) via XYZ."""
    xyY = np.column_stack([lights_xy, np.ones(len(lights_xy))])
    xyz = color.xyY_to_xyz(xyY)
    return color.xyz_to_xyY(weights @ xyz)[..., :2]


def test_mix_line_endpoints_and_collinearity():
    c1, c2 = np.array([0.64, 0.33]), np.array([0.15, 0.06])
    pts = gamut.mix_line(c1, c2, 11)
    assert pts.shape == (11, 2)
    np.testing.assert_array_equal(pts[0], c1)
    np.testing.assert_allclose(pts[-1], c2, atol=1e-16)
    d = c2 - c1
    cross = d[0] * (pts[:, 1] - c1[1]) - d[1] * (pts[:, 0] - c1[0])
    np.testing.assert_allclose(cross, 0.0, atol=1e-16)
    with pytest.raises(ValueError, match="n"):
        gamut.mix_line(c1, c2, 1)


def test_every_mix_of_two_lights_is_on_their_line():
    """Additive mixing in XYZ lands on the xy segment, at t = (Y2/y2)/(Y1/y1 + Y2/y2)."""
    c1, c2 = np.array([0.70, 0.29]), np.array([0.08, 0.83])       # near 700 nm and 520 nm
    rng = np.random.default_rng(11)
    w = rng.uniform(0, 1, (500, 2))
    mixed = _mix_xy(np.stack([c1, c2]), w)
    d = c2 - c1
    t = (mixed - c1) @ d / (d @ d)
    np.testing.assert_allclose(c1 + t[:, None] * d, mixed, atol=1e-14)  # on the line
    assert np.all((t >= 0) & (t <= 1))                                   # between the lights
    t_pred = (w[:, 1] / c2[1]) / (w[:, 0] / c1[1] + w[:, 1] / c2[1])
    np.testing.assert_allclose(t, t_pred, atol=1e-12)
    line = gamut.mix_line(c1, c2, 1001)
    nearest = np.abs(line[None, :, 0] - mixed[:, None, 0]).min(1)
    assert nearest.max() < abs(d[0]) / 1000


def test_mix_triangle_contains_mixes_of_three_lights():
    c = np.array([[0.68, 0.31], [0.21, 0.71], [0.15, 0.05]])
    rng = np.random.default_rng(5)
    mixed = _mix_xy(c, rng.dirichlet([1, 1, 1], 1000))
    assert np.all(gamut.mix_triangle_contains(*c, mixed))
    assert np.all(gamut.mix_triangle_contains(*c, c))
    outside = 2 * c.mean(0) - c                                    # reflect corners through centroid
    outside = outside + 0.5 * (outside - c.mean(0))
    assert not np.any(gamut.mix_triangle_contains(*c, outside))
    # sRGB primaries mixed equal-energy give D65, inside sRGB
    assert gamut.mix_triangle_contains(*gamut.SRGB_PRIMARIES, xy_of(np.ones(3)))


# ---------------------------------------------------------------- gamut_map

WIDE = np.random.default_rng(9).uniform(-1.0, 3.0, (4000, 3))


@pytest.mark.parametrize("method", ["clip", "desaturate"])
def test_gamut_map_output_in_unit_cube(method):
    extremes = np.array([[np.nan, 0.5, 0.5], [np.inf, 0, 0], [-np.inf, 1, 1], [1e30, -1e30, 0],
                         [-5, -5, -5], [7, 7, 7]])
    out = gamut.gamut_map(np.vstack([WIDE, extremes]), method=method)
    assert np.all(np.isfinite(out)) and np.all((out >= 0) & (out <= 1))


@pytest.mark.parametrize("method", ["clip", "desaturate"])
def test_gamut_map_keeps_in_gamut_colours(method):
    rgb = np.random.default_rng(2).uniform(0, 1, (1000, 3))
    np.testing.assert_array_equal(gamut.gamut_map(rgb, method), rgb)
    assert gamut.gamut_map(rgb.astype(np.float32), method).dtype == np.float32


def test_clip_clamps_per_channel():
    np.testing.assert_array_equal(gamut.gamut_map(WIDE, "clip"), np.clip(WIDE, 0, 1))


def test_desaturate_keeps_luminance_and_hue_and_goes_just_far_enough():
    Y = color.luminance(WIDE)
    rgb = WIDE[(Y > 0.01) & (Y < 0.99)]                          # a grey of that Y exists
    out = gamut.gamut_map(rgb, "desaturate")
    np.testing.assert_allclose(color.luminance(out), color.luminance(rgb), atol=1e-12)
    moved = np.any((rgb < 0) | (rgb > 1), axis=1)
    keeps_hue = moved & (np.ptp(out, axis=1) > 1e-6)
    h_in, h_out = color.rgb_to_hsv(rgb[keeps_hue])[:, 0], color.rgb_to_hsv(out[keeps_hue])[:, 0]
    d = np.abs(h_in - h_out) % 360
    assert np.all(np.minimum(d, 360 - d) < 1e-6)
    # just far enough: a moved colour ends on the cube's surface
    on_surface = np.any((np.abs(out[moved]) < 1e-12) | (np.abs(out[moved] - 1) < 1e-12), axis=1)
    assert np.all(on_surface)
    # in xy it moved toward D65 along the line through it, and now lies in the triangle
    xy_in, xy_out = xy_of(rgb[keeps_hue]), xy_of(out[keeps_hue])
    a, b = xy_in - gamut.D65_WHITE, xy_out - gamut.D65_WHITE
    np.testing.assert_allclose(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], 0, atol=1e-9)
    assert np.all(gamut.in_gamut(xy_out, eps=1e-9))


def test_gamut_map_rejects_bad_input():
    with pytest.raises(ValueError, match="method"):
        gamut.gamut_map(np.zeros(3), "perceptual")
    with pytest.raises(ValueError, match="rgb"):
        gamut.gamut_map(np.zeros((2, 4)))


# ---------------------------------------------------------------- plot and CLI

def _synthetic_image():
    """8 x 8 RGBA: a left half inside sRGB, a right half with one negative channel."""
    img = np.ones((8, 8, 4), np.float32)
    img[:, :4, :3] = np.random.default_rng(4).uniform(0.1, 0.9, (8, 4, 3))
    img[:, 4:, :3] = [0.0, 1.0, 0.0]
    img[:, 4:, 0] = -0.2
    img[0, 0] = [0, 0, 0, 1]                       # black: no chromaticity, left out
    img[1, 0, 3] = 0.0                             # transparent: left out
    return img


def _assert_png(path):
    data = Path(path).read_bytes()
    assert len(data) > 1000 and data[:8] == PNG_SIGNATURE


def test_plot_chromaticity_writes_png(tmp_path):
    out = tmp_path / "g.png"
    stats = gamut.plot_chromaticity(_synthetic_image(), out, title="synthetic")
    _assert_png(out)
    assert stats["pixels"] == 62 and stats["plotted"] == 62
    assert stats["fraction_outside"] == pytest.approx(32 / 62)


def test_plot_chromaticity_subsamples_and_takes_rgb(tmp_path):
    img = np.random.default_rng(0).uniform(0.0, 1.0, (50, 40, 3))
    stats = gamut.plot_chromaticity(img, tmp_path / "s.png", max_points=300)
    assert stats["plotted"] == 300 and stats["pixels"] == 2000
    _assert_png(tmp_path / "s.png")
    stats = gamut.plot_chromaticity(np.zeros((4, 4, 3)), tmp_path / "black.png")
    assert stats == {"pixels": 0, "plotted": 0, "fraction_outside": 0.0}
    with pytest.raises(ValueError, match="image_linear_rgb"):
        gamut.plot_chromaticity(np.zeros((4, 4)), tmp_path / "x.png")


def _write_exr(path, channels):
    import OpenEXR
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, channels).write(str(path))


def test_read_image_linear_exr_layouts(tmp_path):
    img = _synthetic_image()
    _write_exr(tmp_path / "rgba.exr", {"RGBA": img})
    np.testing.assert_array_equal(gamut.read_image_linear(tmp_path / "rgba.exr"), img)
    _write_exr(tmp_path / "sep.exr", {c: np.ascontiguousarray(img[..., i]) for i, c in enumerate("RGB")})
    np.testing.assert_array_equal(gamut.read_image_linear(tmp_path / "sep.exr"), img[..., :3])
    _write_exr(tmp_path / "layer.exr", {f"ViewLayer.Combined.{c}": np.ascontiguousarray(img[..., i]) for i, c in enumerate("RGB")})
    np.testing.assert_array_equal(gamut.read_image_linear(tmp_path / "layer.exr"), img[..., :3])


def test_read_image_linear_png_is_srgb_decoded(tmp_path):
    from PIL import Image
    a = np.array([[[255, 128, 0], [10, 20, 30]]], np.uint8)
    Image.fromarray(a).save(tmp_path / "t.png")
    lin = gamut.read_image_linear(tmp_path / "t.png")
    np.testing.assert_allclose(lin, color.srgb_decode(a / 255.0), atol=1e-7)
    assert lin[0, 0, 0] == pytest.approx(1.0)


def test_main_exr_default_output(tmp_path, capsys):
    _write_exr(tmp_path / "render.exr", {"RGBA": _synthetic_image()})
    assert gamut.main([str(tmp_path / "render.exr")]) == 0
    _assert_png(tmp_path / "render_gamut.png")
    assert "51.61% outside sRGB" in capsys.readouterr().out


def test_main_png_with_output(tmp_path):
    from PIL import Image
    Image.fromarray(np.full((6, 6, 3), 200, np.uint8)).save(tmp_path / "a.png")
    assert gamut.main([str(tmp_path / "a.png"), "-o", str(tmp_path / "plot.png")]) == 0
    _assert_png(tmp_path / "plot.png")


def test_main_missing_file_fails_naming_the_path(tmp_path, capsys):
    missing = tmp_path / "no_such_image.exr"
    assert gamut.main([str(missing)]) != 0
    err = capsys.readouterr().err
    assert str(missing) in err and "no such file" in err
    assert not (tmp_path / "no_such_image_gamut.png").exists()


def test_main_unreadable_file_and_bad_arguments(tmp_path, capsys):
    bad = tmp_path / "junk.png"
    bad.write_bytes(b"not an image")
    assert gamut.main([str(bad)]) == 1
    assert str(bad) in capsys.readouterr().err
    assert gamut.main([]) == 2                     # usage error returns, does not exit
