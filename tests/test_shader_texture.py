"""engine/shader/texture.py against an independent numpy statement of Cycles' CPU
image lookup (kernel/device/cpu/image.h, kernel/svm/image.h, scene/image.cpp)."""

import numpy as np
import pytest

from engine.shader import texture as T
from engine.shader.texture import (EXT_CLIP, EXT_EXTEND, EXT_MIRROR, EXT_REPEAT, INTERP_CLOSEST,
                                   INTERP_CUBIC, INTERP_LINEAR, INTERP_SMART, ImageSpec,
                                   build_atlas, image_from_array, load_image_file, tex_image_node,
                                   tex_lookup)

MAGENTA = (1.0, 0.0, 1.0, 1.0)


def look(atlas, tid, u, v, interp=INTERP_LINEAR, ext=EXT_REPEAT, linked=False):
    return np.array(tex_image_node(*atlas.args, tid, float(u), float(v), interp, ext, linked))


# ------------------------------------------------------------ numpy reference

def ref_frac(x):
    i = np.trunc(x) - (x < 0)          # Cycles: float_to_int(x) - (x < 0)
    return i.astype(np.int64), x - i


def ref_index(ext, i, n):
    """Wrapped index and an 'inside' mask (CLIP: no wrap, outside taps read 0)."""
    if ext == EXT_REPEAT:
        return np.mod(i, n), np.ones(i.shape, bool)
    if ext == EXT_EXTEND:
        return np.clip(i, 0, n - 1), np.ones(i.shape, bool)
    if ext == EXT_MIRROR:                       # reflect with the edge texel repeated
        m = np.mod(i, 2 * n)
        return np.where(m >= n, 2 * n - 1 - m, m), np.ones(i.shape, bool)
    inside = (i >= 0) & (i < n)
    return np.clip(i, 0, n - 1), inside


def ref_bspline(t):
    """Uniform cubic B-spline weights for taps -1, 0, 1, 2 (closed form)."""
    return [(1 - t) ** 3 / 6, (3 * t ** 3 - 6 * t ** 2 + 4) / 6,
            (-3 * t ** 3 + 3 * t ** 2 + 3 * t + 1) / 6, t ** 3 / 6]


def ref_lookup(img, u, v, interp, ext):
    """img (H, W, 4) float64 stored RGBA; u, v arrays -> (N, 4)."""
    h, w = img.shape[:2]

    def tap(ix, iy):
        x, okx = ref_index(ext, ix, w)
        y, oky = ref_index(ext, iy, h)
        return img[y, x] * (okx & oky)[:, None]

    if interp == INTERP_CLOSEST:
        return tap(ref_frac(u * w)[0], ref_frac(v * h)[0])
    ix, tx = ref_frac(u * w - 0.5)
    iy, ty = ref_frac(v * h - 0.5)
    if interp == INTERP_LINEAR:
        wx, wy, taps = [1 - tx, tx], [1 - ty, ty], (0, 1)
    else:                                      # Cubic, and Smart on Cycles' CPU
        wx, wy, taps = ref_bspline(tx), ref_bspline(ty), (-1, 0, 1, 2)
    out = np.zeros((u.size, 4))
    for j, dy in enumerate(taps):
        for i, dx in enumerate(taps):
            out += (wx[i] * wy[j])[:, None] * tap(ix + dx, iy + dy)
    return out


def coords(w, h, rng):
    """Random points over three periods plus exact texel edges and centres (also negative)."""
    u = list(rng.uniform(-2.2, 3.2, 300))
    v = list(rng.uniform(-2.2, 3.2, 300))
    for k in range(-2 * w, 2 * w + 1):
        u += [k / w, (k + 0.5) / w]
        v += [rng.uniform(-1, 2)] * 2
    for k in range(-2 * h, 2 * h + 1):
        v += [k / h, (k + 0.5) / h]
        u += [rng.uniform(-1, 2)] * 2
    return np.array(u), np.array(v)


# ------------------------------------------------------------ addressing

@pytest.mark.parametrize("shape", [(3, 5), (7, 4), (1, 3)])
@pytest.mark.parametrize("ext", [EXT_REPEAT, EXT_EXTEND, EXT_CLIP, EXT_MIRROR])
@pytest.mark.parametrize("interp", [INTERP_CLOSEST, INTERP_LINEAR, INTERP_CUBIC, INTERP_SMART])
def test_addressing_matches_cycles_formulas(shape, ext, interp):
    rng = np.random.default_rng(hash((shape, ext, interp)) % 2 ** 32)
    h, w = shape
    px = rng.random((h, w, 4)).astype(np.float32)
    atlas = build_atlas([ImageSpec("a", px, "Non-Color")])
    u, v = coords(w, h, rng)
    got = np.array([look(atlas, 0, a, b, interp, ext) for a, b in zip(u, v)])
    want = ref_lookup(px.astype(np.float64), u, v, interp, ext)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_interpolation_and_extension_names():
    assert T.INTERPOLATION == {"Closest": 0, "Linear": 1, "Cubic": 2, "Smart": 3}
    assert T.EXTENSION == {"REPEAT": 0, "EXTEND": 1, "CLIP": 2, "MIRROR": 3}


def test_frac_quirk_and_pixel_centres():
    px = np.arange(5, dtype=np.float32).reshape(1, 5, 1)     # texel k has value k
    atlas = build_atlas([ImageSpec("a", px, "Non-Color")])
    # u * w = -1.0 exactly: Cycles' frac gives texel -2 (truncate, minus one), REPEAT -> 3
    assert look(atlas, 0, -1 / 5, 0.5, INTERP_CLOSEST)[0] == 3.0
    assert look(atlas, 0, -0.5 / 5, 0.5, INTERP_CLOSEST)[0] == 4.0
    # linear at a texel centre is that texel; halfway between centres the mean
    assert look(atlas, 0, 2.5 / 5, 0.5)[0] == pytest.approx(2.0, abs=1e-15)
    assert look(atlas, 0, 3.0 / 5, 0.5)[0] == pytest.approx(2.5, abs=1e-15)
    # cubic B-spline at a centre: (1 + 4*2 + 3) / 6 = 2 for a linear ramp
    assert look(atlas, 0, 2.5 / 5, 0.5, INTERP_CUBIC)[0] == pytest.approx(2.0, abs=1e-15)


def test_clip_outside_is_transparent_black():
    px = np.ones((3, 5, 3), np.float32)
    atlas = build_atlas([ImageSpec("a", px, "Linear")])
    for interp in range(4):
        assert tuple(look(atlas, 0, 1.5, 0.5, interp, EXT_CLIP)) == (0, 0, 0, 0)
        assert tuple(look(atlas, 0, 0.5, -0.6, interp, EXT_CLIP)) == (0, 0, 0, 0)
    # linear half a texel past the edge: half the weight is outside, alpha too
    np.testing.assert_allclose(look(atlas, 0, 1.0, 0.5, INTERP_LINEAR, EXT_CLIP), [0.5] * 4, atol=1e-15)


def test_nonfinite_coordinates_give_zero():
    atlas = build_atlas([ImageSpec("a", np.ones((2, 2, 4), np.float32), "Linear")])
    assert tuple(look(atlas, 0, np.nan, 0.5)) == (0, 0, 0, 0)
    assert tuple(look(atlas, 0, 0.5, np.inf)) == (0, 0, 0, 0)


# ------------------------------------------------------------ colour spaces

def srgb_piecewise(c):
    """IEC 61966-2-1 EOTF with Cycles' conventions: ``<`` at the seam, negative -> 0."""
    c = np.asarray(c, np.float64)
    with np.errstate(invalid="ignore"):
        return np.where(c < 0.04045, np.maximum(c, 0) / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def test_srgb_decode_formula():
    c = np.concatenate([np.linspace(-0.5, 2.0, 2001), [0.04045, 0.04045 + 1e-9, 1.0]])
    got = np.array([T.srgb_to_linear(x) for x in c])
    np.testing.assert_allclose(got, srgb_piecewise(c), rtol=1e-14, atol=1e-9)
    assert got[0] == 0.0                                         # negative -> 0 (Cycles)
    colour = pytest.importorskip("colour")
    k = np.linspace(0, 1, 1001)
    np.testing.assert_allclose([T.srgb_to_linear(x) for x in k], colour.models.eotf_sRGB(k),
                               rtol=1e-12, atol=1e-9)


def test_byte_srgb_closest_is_exact_table():
    px = np.arange(256, dtype=np.uint8).reshape(1, 256, 1)
    atlas = build_atlas([ImageSpec("a", px, "sRGB")])
    assert atlas.u8.dtype == np.uint8 and atlas.f32.size == 0
    got = np.array([look(atlas, 0, (k + 0.5) / 256, 0.5, INTERP_CLOSEST)[0] for k in range(256)])
    np.testing.assert_allclose(got, srgb_piecewise(np.arange(256) / 255.0), rtol=1e-14, atol=0)
    colour = pytest.importorskip("colour")
    np.testing.assert_allclose(got, colour.models.eotf_sRGB(np.arange(256) / 255.0), rtol=1e-12)


def test_srgb_decoded_after_interpolation():
    px = np.array([[[10], [250]]], np.uint8)                     # 2x1 grey
    atlas = build_atlas([ImageSpec("a", px, "sRGB")])
    got = look(atlas, 0, 0.5, 0.5, INTERP_LINEAR, EXT_EXTEND)[0]
    assert got == pytest.approx(float(srgb_piecewise(130 / 255)), rel=1e-13)
    assert abs(got - float(srgb_piecewise([10 / 255, 250 / 255]).mean())) > 0.1


def test_unsupported_colorspace_is_linear_with_warning():
    px = np.full((1, 1, 3), 0.25, np.float32)
    im = ImageSpec("tex", px, "XYZ")
    atlas = build_atlas([im])
    assert any("'tex'" in w and "'XYZ'" in w for w in atlas.warnings)
    assert tuple(look(atlas, 0, 0.5, 0.5)) == (0.25, 0.25, 0.25, 1.0)


# ------------------------------------------------------------ alpha

def one_pixel(dtype, cs, mode, rgba):
    return build_atlas([ImageSpec("p", np.array([[rgba]], dtype), cs, mode)])


def test_alpha_modes_byte_srgb():
    c, a = 201, 100
    prem = c * a // 255              # Cycles: truncating byte multiply (78, not round's 79)
    cases = {  # mode: (not linked, linked) encoded colour
        "STRAIGHT": (prem / 255, (prem / 255) / (a / 255)),
        "PREMUL": (c / 255, (c / 255) / (a / 255)),
        "CHANNEL_PACKED": (c / 255, c / 255),
        "NONE": (c / 255, c / 255),
    }
    for mode, (free, linked) in cases.items():
        at = one_pixel(np.uint8, "sRGB", mode, [c, c, c, a])
        alpha = 1.0 if mode == "NONE" else a / 255
        np.testing.assert_allclose(look(at, 0, .5, .5), [srgb_piecewise(free)] * 3 + [alpha], rtol=1e-13)
        np.testing.assert_allclose(look(at, 0, .5, .5, linked=True),
                                   [srgb_piecewise(linked)] * 3 + [alpha], rtol=1e-13)
    # data colour space: neither associated nor unassociated
    at = one_pixel(np.uint8, "Non-Color", "STRAIGHT", [c, c, c, a])
    np.testing.assert_allclose(look(at, 0, .5, .5, linked=True), [c / 255] * 3 + [a / 255], rtol=1e-14)
    # alpha 0 and 1: no division
    at = one_pixel(np.uint8, "Linear", "PREMUL", [c, c, c, 0])
    np.testing.assert_allclose(look(at, 0, .5, .5, linked=True), [c / 255] * 3 + [0], rtol=1e-14)


@pytest.mark.parametrize("dtype,top", [(np.uint16, 65535), (np.float16, 1.0), (np.float32, 1.0)])
def test_straight_alpha_associated_at_load(dtype, top):
    if top == 1:
        c, a = 0.7, 0.3
        prem = float(np.asarray(np.float32(dtype(c)) * np.float32(dtype(a))).astype(dtype))
        c, a = float(dtype(c)), float(dtype(a))
    else:
        c, a = 50003, 20000
        prem = (c * a // top) / top  # truncating: 15259, not 15260
        c, a = c / top, a / top
    at = one_pixel(dtype, "Linear", "STRAIGHT", [c * top] * 3 + [a * top])
    np.testing.assert_allclose(look(at, 0, .5, .5), [prem] * 3 + [a], rtol=1e-15)
    np.testing.assert_allclose(look(at, 0, .5, .5, linked=True), [prem / a] * 3 + [a], rtol=1e-14)


def test_grey_alpha_not_associated():
    """Cycles associates 4-channel images only; grey+alpha is expanded after that."""
    at = one_pixel(np.uint8, "Linear", "STRAIGHT", [200, 100])
    np.testing.assert_allclose(look(at, 0, .5, .5), [200 / 255] * 3 + [100 / 255], rtol=1e-14)
    at = one_pixel(np.uint8, "Linear", "NONE", [200, 100])
    assert look(at, 0, .5, .5)[3] == 1.0


# ------------------------------------------------------------ UDIM, missing

def test_udim_tile_pick():
    tiles = {1001: np.array([[[0.1], [0.2]]], np.float32),          # 2x1
             1002: np.full((3, 3, 1), 0.3, np.float32),
             1011: np.full((1, 1, 1), 0.4, np.float32)}
    im = ImageSpec("udim", None, "Linear", tiles=tiles)
    assert im.pixels is im.tiles[1001]
    at = build_atlas([ImageSpec("other", np.zeros((1, 1, 1), np.float32), "Linear"), im])
    L = lambda u, v: look(at, 1, u, v, INTERP_CLOSEST)[0]
    assert L(0.25, 0.5) == np.float32(0.1) and L(0.75, 0.5) == np.float32(0.2)
    assert L(1.5, 0.5) == np.float32(0.3) and L(0.5, 1.5) == np.float32(0.4)
    # (int)u truncates: u in (-1, 0) stays in tile 1001 with local u < 0 (REPEAT wraps)
    assert L(-0.25, 0.5) == np.float32(0.2)
    assert L(0.25, -0.5) == np.float32(0.1)
    for u, v in [(2.5, 0.5), (10.5, 0.5), (-1.5, 0.5), (0.5, -1.5), (1.5, 1.5)]:
        assert tuple(look(at, 1, u, v)) == MAGENTA
    assert at.info[1, T.TI_TILE_COUNT] == 3


def test_zero_size_image_and_tile_are_missing():
    im = ImageSpec("empty", np.zeros((0, 4, 3), np.uint8))
    assert im.missing and any("'empty'" in w and "0x0" in w for w in im.warnings)
    tiles = {1001: np.ones((1, 1, 1), np.float32), 1002: np.ones((0, 0, 1), np.float32)}
    ud = ImageSpec("ud", None, "Linear", tiles=tiles)
    assert sorted(ud.tiles) == [1001] and ud.warnings
    at = build_atlas([im, ud])
    assert tuple(look(at, 0, 0.5, 0.5)) == MAGENTA
    assert tuple(look(at, 1, 1.5, 0.5)) == MAGENTA
    assert tuple(look(at, -1, 0.5, 0.5)) == MAGENTA and tuple(look(at, 7, 0.5, 0.5)) == MAGENTA
    assert tex_lookup(*at.args, 0, 0.5, 0.5, 1, 0) == MAGENTA


def test_nan_pixels_zeroed_with_warning():
    px = np.full((2, 2, 4), 0.5, np.float32)
    px[0, 1, 2] = np.nan
    px[1, 0, 0] = np.inf
    im = ImageSpec("n", px, "Linear", "PREMUL")
    assert np.isnan(px[0, 1, 2])                                   # caller's array untouched
    assert (im.pixels[0, 1] == 0).all() and (im.pixels[1, 0] == 0).all()
    assert (im.pixels[0, 0] == 0.5).all()
    assert any("'n'" in w and "2 pixel" in w for w in im.warnings)
    at = build_atlas([im])
    assert tuple(look(at, 0, 0.75, 0.25, INTERP_CLOSEST)) == (0, 0, 0, 0)


@pytest.mark.parametrize("kw,field", [
    (dict(pixels=np.zeros((2, 2), np.uint8)), "pixels"),
    (dict(pixels=np.zeros((2, 2, 5), np.uint8)), "pixels"),
    (dict(pixels=np.zeros((2, 2, 3), np.int32)), "pixels"),
    (dict(pixels=np.zeros((2, 2, 3), np.uint8), alpha_mode="ALPHA"), "alpha_mode"),
    (dict(pixels=None, tiles={999: np.zeros((1, 1, 1), np.uint8)}), "tiles"),
    (dict(pixels=None, tiles={1001: np.zeros((1, 1, 1), np.uint8),
                              1002: np.zeros((1, 1, 3), np.uint8)}), "tiles"),
])
def test_validation_errors_name_image_and_field(kw, field):
    with pytest.raises(ValueError, match=f"'bad'.*{field}"):
        ImageSpec("bad", **kw)


# ------------------------------------------------------------ storage

def test_half_decode_all_bit_patterns():
    bits = np.arange(65536, dtype=np.uint16)
    want = bits.view(np.float16).astype(np.float64)
    got = np.array([T.half_to_float(b) for b in bits])
    finite = np.isfinite(want)
    assert np.array_equal(got[finite], want[finite])
    inf = np.isinf(want)
    assert np.array_equal(np.isnan(got), np.isnan(want)) and np.array_equal(got[inf], want[inf])
    assert np.signbit(got[0x8000]) and T.half_to_float(1) == 2.0 ** -24


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float16, np.float32])
def test_storage_round_trip(dtype):
    rng = np.random.default_rng(3)
    if np.dtype(dtype).kind == "u":
        top = np.iinfo(dtype).max
        px = rng.integers(0, top + 1, (3, 5, 3)).astype(dtype)
        want = px / top
    else:
        px = rng.uniform(-4, 4, (3, 5, 3)).astype(dtype)
        px[0, 0] = [6e-8, -1e-6, 60000] if dtype == np.float16 else [1e-30, -1e30, 0]
        want = px.astype(np.float64)
    at = build_atlas([ImageSpec("s", px, "Non-Color")])
    kind = {np.uint8: T.KIND_U8, np.uint16: T.KIND_U16, np.float16: T.KIND_HALF, np.float32: T.KIND_F32}
    assert at.info[0, T.TI_KIND] == kind[dtype]
    for y in range(3):
        for x in range(5):
            got = look(at, 0, (x + 0.5) / 5, (y + 0.5) / 3, INTERP_CLOSEST)
            np.testing.assert_allclose(got[:3], want[y, x], rtol=1e-15, atol=0)
            assert got[3] == 1.0


def test_channel_expansion():
    at = build_atlas([ImageSpec("g", np.array([[[0.5]]], np.float32), "Linear"),
                      ImageSpec("ga", np.array([[[0.5, 0.25]]], np.float32), "Linear", "PREMUL"),
                      ImageSpec("rgb", np.array([[[0.1, 0.2, 0.3]]], np.float32), "Linear")])
    assert tuple(look(at, 0, .5, .5)) == (0.5, 0.5, 0.5, 1.0)
    assert tuple(look(at, 1, .5, .5)) == (0.5, 0.5, 0.5, 0.25)
    np.testing.assert_array_equal(look(at, 2, .5, .5), np.float32([0.1, 0.2, 0.3, 1.0]))


def test_atlas_memory_within_ten_percent():
    rng = np.random.default_rng(5)
    ims = [ImageSpec("rgb8", rng.integers(0, 256, (48, 64, 3)).astype(np.uint8)),
           ImageSpec("grey8", rng.integers(0, 256, (33, 17, 1)).astype(np.uint8)),
           ImageSpec("rgba16", rng.integers(0, 65536, (20, 30, 4)).astype(np.uint16)),
           ImageSpec("half", rng.random((25, 25, 3)).astype(np.float16), "Linear"),
           ImageSpec("float", rng.random((40, 10, 1)).astype(np.float32), "Non-Color"),
           ImageSpec("udim", None, "sRGB", tiles={1001: np.zeros((16, 16, 4), np.uint8),
                                                 1002: np.zeros((8, 8, 4), np.uint8)})]
    own = sum(sum(p.nbytes for p in im.tiles.values()) if im.tiles else im.pixels.nbytes for im in ims)
    at = build_atlas(ims)
    assert at.u8.nbytes + at.u16.nbytes + at.f32.nbytes == own
    assert at.nbytes <= 1.1 * own


# ------------------------------------------------------------ files

def write_png16(path, a):
    """16-bit PNG writer through pypng: (H, W, C) ``a``, top row first, C = 1..4."""
    import png
    h, w, c = a.shape
    with open(path, "wb") as fh:
        png.Writer(w, h, greyscale=c < 3, alpha=c in (2, 4), bitdepth=16).write(
            fh, a.astype(np.uint16).reshape(h, w * c).tolist())


def test_png_8bit(tmp_path):
    from PIL import Image
    rng = np.random.default_rng(7)
    for c, mode in [(4, "RGBA"), (3, "RGB"), (1, "L")]:
        a = rng.integers(0, 256, (5, 3, c)).astype(np.uint8)
        Image.fromarray(a if c > 1 else a[..., 0], mode).save(tmp_path / f"p{c}.png")
        im = load_image_file(tmp_path / f"p{c}.png")
        assert im.pixels.dtype == np.uint8 and im.colorspace == "sRGB" and im.alpha_mode == "STRAIGHT"
        np.testing.assert_array_equal(im.pixels, a[::-1])              # bottom-up


@pytest.mark.parametrize("small", [False, True])
@pytest.mark.parametrize("c", [1, 2, 3, 4])
def test_png_16bit(tmp_path, c, small):
    from PIL import Image
    rng = np.random.default_rng(c)
    a = rng.integers(0, 65536, (20, 7, c)).astype(np.uint16)
    if small:                    # every byte 0..4: high and low bytes both matter, many repeats
        a = (rng.integers(0, 5, a.shape) * 256 + rng.integers(0, 5, a.shape)).astype(np.uint16)
    if c == 1:
        Image.fromarray(a[..., 0]).save(tmp_path / "g.png")             # Pillow writes I;16 itself
        path = tmp_path / "g.png"
    else:
        path = tmp_path / "c.png"
        write_png16(path, a)
        eight = np.asarray(Image.open(path))                           # Pillow: high byte only
        hi = (a >> 8).astype(np.uint8)
        if c == 2:
            hi = np.concatenate([hi[..., :1]] * 3 + [hi[..., 1:]], axis=2)
        np.testing.assert_array_equal(eight, hi)
    im = load_image_file(path, colorspace="Non-Color")
    assert im.pixels.dtype == np.uint16
    np.testing.assert_array_equal(im.pixels, a[::-1])
    at = build_atlas([im])
    got = look(at, 0, 0.5 / 7, 0.5 / 20, INTERP_CLOSEST)                 # bottom-left = last file row
    assert got[0] == a[-1, 0, 0] / 65535


@pytest.mark.parametrize("shape", [(20, 7), (9, 13), (1, 5), (3, 1)])
@pytest.mark.parametrize("c", [1, 2, 3, 4])
def test_png_16bit_interlaced(tmp_path, c, shape):
    """Adam7-interlaced 16-bit PNGs (written by pypng) load with their exact values."""
    import png
    from PIL import Image
    rng = np.random.default_rng(10 * c + shape[1])
    a = rng.integers(0, 65536, shape + (c,)).astype(np.uint16)
    path = tmp_path / "i.png"
    with open(path, "wb") as fh:
        png.Writer(shape[1], shape[0], greyscale=c < 3, alpha=c in (2, 4), bitdepth=16,
                   interlace=True).write(fh, a.reshape(shape[0], -1).tolist())
    with Image.open(path) as pil:
        assert pil.info.get("interlace") == 1
        eight = np.asarray(pil)
    if c == 1:
        np.testing.assert_array_equal(eight, a[..., 0])                # Pillow: I;16, all bits
    else:
        hi = (a >> 8).astype(np.uint8)                                 # Pillow: high byte only
        if c == 2:
            hi = np.concatenate([hi[..., :1]] * 3 + [hi[..., 1:]], axis=2)
        np.testing.assert_array_equal(eight, hi)
    im = load_image_file(path, colorspace="Non-Color")
    assert not im.missing and im.warnings == []
    assert im.pixels.dtype == np.uint16 and im.pixels.shape == shape + (c,)
    np.testing.assert_array_equal(im.pixels, a[::-1])                  # bottom-up
    at = build_atlas([im])
    h, w = shape
    for y in range(h):
        for x in range(w):
            got = look(at, 0, (x + 0.5) / w, (y + 0.5) / h, INTERP_CLOSEST)
            p = a[h - 1 - y, x] * (1.0 / 65535.0)         # file rows top-down; ushort * (1/65535)
            grey, alpha = c < 3, c in (2, 4)
            want = ([p[0]] * 3 if grey else list(p[:3])) + [p[-1] if alpha else 1.0]
            np.testing.assert_array_equal(got, want)


def test_png_16bit_broken_is_missing(tmp_path):
    """A damaged 16-bit PNG is a missing image, not an 8-bit or partial read."""
    a = np.arange(2 * 3 * 3, dtype=np.uint16).reshape(2, 3, 3) * 3000
    write_png16(tmp_path / "ok.png", a)
    data = (tmp_path / "ok.png").read_bytes()
    (tmp_path / "short.png").write_bytes(data[:60])                    # cut inside IDAT
    crc = bytearray(data)
    crc[29] ^= 0xFF                                                     # IHDR's CRC
    (tmp_path / "crc.png").write_bytes(bytes(crc))
    for n in ("short.png", "crc.png"):
        im = load_image_file(tmp_path / n)
        assert im.missing and any(n in w for w in im.warnings), n
    np.testing.assert_array_equal(load_image_file(tmp_path / "ok.png").pixels, a[::-1])


@pytest.mark.parametrize("dtype", [np.float16, np.float32])
def test_exr(tmp_path, dtype):
    import OpenEXR
    rng = np.random.default_rng(11)
    a = rng.uniform(0, 8, (6, 5, 4)).astype(dtype)
    ch = {k: a[..., i].copy() for i, k in enumerate("RGBA")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, ch) as f:
        f.write(str(tmp_path / "a.exr"))
    with OpenEXR.File(header, {"Y": a[..., 0].copy()}) as f:
        f.write(str(tmp_path / "y.exr"))
    im = load_image_file(tmp_path / "a.exr")
    assert im.pixels.dtype == dtype and im.colorspace == "Linear Rec.709" and im.alpha_mode == "PREMUL"
    np.testing.assert_array_equal(im.pixels, a[::-1])
    y = load_image_file(tmp_path / "y.exr")
    np.testing.assert_array_equal(y.pixels[..., 0], a[::-1, :, 0])
    at = build_atlas([im])                                              # premultiplied: stored as is
    np.testing.assert_array_equal(look(at, 0, 0.5 / 5, 0.5 / 6, INTERP_CLOSEST), a[-1, 0].astype(np.float64))


def test_missing_or_broken_file_is_magenta(tmp_path):
    gone = tmp_path / "nope.png"
    im = load_image_file(gone)
    assert im.missing and any(str(gone) in w for w in im.warnings)
    (tmp_path / "junk.png").write_bytes(b"not a png")
    bad = load_image_file(tmp_path / "junk.png")
    assert bad.missing and any("junk.png" in w for w in bad.warnings)
    at = build_atlas([im, bad])
    assert tuple(look(at, 0, 0.3, 0.3)) == MAGENTA and tuple(look(at, 1, 0.3, 0.3)) == MAGENTA
    assert len(at.warnings) == 2


def test_image_from_array():
    a = np.arange(6, dtype=np.float64).reshape(2, 3)
    im = image_from_array("arr", a, top_down=True)
    assert im.pixels.dtype == np.float32 and im.pixels.shape == (2, 3, 1)
    assert im.colorspace == "Linear Rec.709" and im.pixels[0, 0, 0] == 3.0
    assert image_from_array("b", np.zeros((2, 2, 3), np.uint8)).colorspace == "sRGB"
