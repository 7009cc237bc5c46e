"""Image textures: the engine-side image record, one flat atlas, Cycles' CPU lookup.

What: ``ImageSpec`` (pixels as Blender stores them, rows bottom-up: row 0 is v = 0),
``build_atlas`` (three flat arrays, no RGBA expansion, no float copy of integer
images) and the numba lookups ``tex_lookup`` / ``tex_image_node`` returning what
Cycles' Image Texture node returns: scene-linear colour and alpha, unitless
(texture values, [0, 1] for 8/16-bit images).  Coordinates u, v are the node's
Vector x, y (one image spans [0, 1]^2).  Image files are read in imagefile.py
(``load_image_file``, re-exported here).

The maths matches Cycles 5.0 (read in blender/cycles at tag v5.0.0):

* ``src/kernel/device/cpu/image.h`` — texel addressing: ``frac`` (truncate, minus
  one below zero: x = -1.0 gives texel -2, weight 1), pixel centres (linear and
  cubic sample at ``x * width - 0.5``), wrap rules (REPEAT periodic, EXTEND clamp,
  MIRROR ``abs(x + (x < 0)) % 2w`` folded, CLIP: zero outside, and the whole
  sample zero when no tap is inside), the uniform cubic B-spline weights, and
  ``Smart`` = ``Cubic`` (the CPU kernel's ``default:`` branch).  Texels are read
  as ``byte / 255``, ``ushort / 65535``, half or float.
* ``src/kernel/svm/image.h`` — ``svm_image_texture``: interpolate the stored
  values, then divide colour by alpha when the node's Alpha output is linked
  (NODE_IMAGE_ALPHA_UNASSOCIATE, skipped for alpha 0 and 1), then decode sRGB
  (NODE_IMAGE_COMPRESS_AS_SRGB): Cycles keeps sRGB images encoded in storage —
  bytes, ushorts, halves and floats alike — and decodes after interpolation with
  ``color_srgb_to_linear`` (negative -> 0, ``c / 12.92`` below 0.04045, else
  ``((c + 0.055) / 1.055) ^ 2.4``; alpha untouched).  That is also why there is no
  256-entry byte table here: a table only equals Cycles for Closest.
  UDIM: tile = ``1001 + (int)u + 10 (int)v`` (C truncation, so u in (-1, 0) still
  picks column 0), only for ``0 <= (int)u < 10`` and ``(int)v >= 0``; a tile that is
  not there, and a missing image, give TEX_IMAGE_MISSING (1, 0, 1, 1).
* ``src/scene/image.cpp`` / ``image_oiio.cpp`` / ``blender/image.cpp`` — loading:
  straight alpha is associated at load in the stored (sRGB-encoded) values for
  4-channel images only, bytes and ushorts by integer ``c * a / max`` (truncating),
  not for data colour spaces, CHANNEL_PACKED or NONE; NONE sets alpha to 1; a pixel
  with any non-finite float channel becomes 0; an empty image is a 1x1 magenta one.

Differences, on purpose: halves are decoded exactly (IEEE, with subnormals), as
Cycles' GPU kernels do and its CPU kernel does after commit b5c7dd95 "Half float
denormals" (Feb 2026, on main, not in the v5.1.0 tag); 5.0's CPU decoder reads a
half 0 as 2^-15 (3.05e-5) and subnormals wrongly (Blender bug #152763).  Maths is float64
(Cycles: float32).  A 3-channel pixel with a NaN keeps alpha 1 (Cycles: 0).

Other colour spaces (util/image_metadata.cpp ``finalize`` and
``conform_pixels_to_metadata_type``, util/colorspace.cpp ``to_scene_linear``):
Cycles converts their texels to scene linear at load with OpenColorIO — 8/16-bit
images become half floats (float images keep their type), alpha is associated
first, then each texel is un-premultiplied, converted, premultiplied again; a
grey image takes the mean of the converted channels.  Here a space that is a
3x3 matrix after an optional transfer function (``ImageSpec.colorspace_matrix``
and ``colorspace_transfer``: "linear", "srgb", "gamma2.2", "gamma2.4", measured
from Blender's OCIO config by the add-on, addon/export/colorspace.py) is
converted the same way in ``build_atlas`` (stored as half, or float32 for float32
images: ``stats["shader"]["texture_bytes"]`` counts it).  A space without a
matrix (Filmic / AgX Log, ACEScc(t), PQ, HLG, view transforms: OCIO LUTs and
curves) is read as Linear with a warning naming the image and the space, and a
line in ``left_out`` (``Atlas.left_out``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from .._jit import INLINE

# ------------------------------------------------------------------ enums

INTERP_CLOSEST, INTERP_LINEAR, INTERP_CUBIC, INTERP_SMART = 0, 1, 2, 3
EXT_REPEAT, EXT_EXTEND, EXT_CLIP, EXT_MIRROR = 0, 1, 2, 3
INTERPOLATION = {"Closest": INTERP_CLOSEST, "Linear": INTERP_LINEAR,
                 "Cubic": INTERP_CUBIC, "Smart": INTERP_SMART}
EXTENSION = {"REPEAT": EXT_REPEAT, "EXTEND": EXT_EXTEND, "CLIP": EXT_CLIP, "MIRROR": EXT_MIRROR}

# storage kinds: which flat array and how a stored value reads as a float
KIND_U8, KIND_U16, KIND_HALF, KIND_F32 = 0, 1, 2, 3   # byte/255, ushort/65535, half bits, float
# colour-space codes
CS_LINEAR, CS_SRGB, CS_DATA = 0, 1, 2
# alpha codes (Blender's Image.alpha_mode)
ALPHA_STRAIGHT, ALPHA_PREMUL, ALPHA_CHANNEL_PACKED, ALPHA_NONE = 0, 1, 2, 3
ALPHA_MODES = {"STRAIGHT": ALPHA_STRAIGHT, "PREMUL": ALPHA_PREMUL,
               "CHANNEL_PACKED": ALPHA_CHANNEL_PACKED, "NONE": ALPHA_NONE}

# tex_info columns.  Rows 0..N-1 are the images in build_atlas order (tid = image
# index); the UDIM tiles of tiled images follow as extra rows.
TI_KIND = 0        # KIND_*
TI_OFFSET = 1      # first element in that kind's flat array (row-major H, W, C)
TI_WIDTH = 2
TI_HEIGHT = 3
TI_CHANNELS = 4    # 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA (as stored)
TI_COLORSPACE = 5  # CS_*
TI_ALPHA = 6       # ALPHA_*
TI_TILE_FIRST = 7  # tiled image: row of its first tile
TI_TILE_COUNT = 8  # tiled image: number of tile rows (0: not tiled)
TI_MISSING = 9     # 1: every lookup gives (1, 0, 1, 1)
TI_TILE_NUMBER = 10  # tile rows: the UDIM number (1001..); 0 otherwise
TI_IMAGE = 11      # the image index this row belongs to
TI_COLUMNS = 12

MISSING_RGBA = (1.0, 0.0, 1.0, 1.0)   # Cycles' TEX_IMAGE_MISSING_R/G/B/A

_SRGB_NAMES = {"sRGB", "srgb", "srgb_texture", "sRGB - Texture", "Utility - sRGB - Texture"}
_LINEAR_NAMES = {"Linear", "Linear Rec.709", "Linear Rec.709 (sRGB)", "scene_linear",
                 "lin_rec709", "Utility - Linear - sRGB"}
_DATA_NAMES = {"Non-Color", "Raw", "Generic Data", "Non-Colour Data", "Utility - Raw", "data"}
_DTYPES = {np.dtype(np.uint8): KIND_U8, np.dtype(np.uint16): KIND_U16,
           np.dtype(np.float16): KIND_HALF, np.dtype(np.float32): KIND_F32}


# transfer functions applied before a colour space's matrix (decode: encoded -> linear)
TRANSFERS = ("linear", "srgb", "gamma2.2", "gamma2.4")


def decode_transfer(c, transfer):
    """Encoded values -> linear by ``transfer`` (numpy, float64), as OpenColorIO does:
    "srgb" is OCIO's ExponentWithLinearTransform (gamma 2.4, offset 0.055: the power
    above the tangent point o / (g - 1), the tangent line below it and below 0),
    the gammas clamp negatives to 0 (OCIO's ExponentTransform)."""
    c = np.asarray(c, np.float64)
    if transfer == "linear":
        return c
    if transfer == "srgb":
        g, o = 2.4, 0.055
        xb = o / (g - 1.0)
        slope = g * (xb + o) ** (g - 1.0) / (1.0 + o) ** g
        return np.where(c < xb, c * slope, ((np.maximum(c, xb) + o) / (1.0 + o)) ** g)
    if transfer in ("gamma2.2", "gamma2.4"):
        return np.maximum(c, 0.0) ** float(transfer[5:])
    raise ValueError(f"colour transfer {transfer!r} not one of {TRANSFERS}")


def colorspace_code(name: str) -> int | None:
    """CS_* for a Blender colour-space name; None when not supported (read as linear)."""
    if name in _SRGB_NAMES:
        return CS_SRGB
    if name in _LINEAR_NAMES:
        return CS_LINEAR
    if name in _DATA_NAMES:
        return CS_DATA
    return None


# ------------------------------------------------------------------ ImageSpec

@dataclass
class ImageSpec:
    """One image as Blender holds it (module doc); ``warnings`` collects problems."""
    name: str
    pixels: np.ndarray | None
    colorspace: str = "sRGB"
    alpha_mode: str = "STRAIGHT"
    tiles: dict | None = None
    source: str = "packed"
    missing: bool = False
    warnings: list = field(default_factory=list)
    colorspace_matrix: np.ndarray | None = None   # (3, 3): linear(colorspace) -> scene linear
    colorspace_transfer: str = "linear"           # TRANSFERS: decoded before the matrix

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise ValueError(f"image {self.name!r}: name must be a str")
        n = self.name
        if not isinstance(self.colorspace, str):
            raise ValueError(f"image {n!r}: colorspace must be a str, got {self.colorspace!r}")
        if self.alpha_mode not in ALPHA_MODES:
            raise ValueError(f"image {n!r}: alpha_mode {self.alpha_mode!r} not one of {sorted(ALPHA_MODES)}")
        if self.colorspace_matrix is not None:
            m = np.asarray(self.colorspace_matrix, np.float64)
            if m.shape != (3, 3) or not np.all(np.isfinite(m)):
                raise ValueError(f"image {n!r}: colorspace_matrix must be a finite 3x3, got {m!r}")
            if self.colorspace_transfer not in TRANSFERS:
                raise ValueError(f"image {n!r}: colorspace_transfer {self.colorspace_transfer!r} "
                                 f"not one of {TRANSFERS}")
            if colorspace_code(self.colorspace) is not None:
                raise ValueError(f"image {n!r}: colour space {self.colorspace!r} is built in; "
                                 "give no colorspace_matrix")
            self.colorspace_matrix = m
        elif colorspace_code(self.colorspace) is None:
            self.warnings.append(f"image {n!r}: colour space {self.colorspace!r} is not supported "
                                 "(not a matrix: needs OpenColorIO); read as Linear (no conversion)")
        if self.missing:
            self.pixels = _EMPTY if self.pixels is None else self.pixels
            self.tiles = None
            return
        if self.tiles is not None:
            if not isinstance(self.tiles, dict) or not self.tiles:
                raise ValueError(f"image {n!r}: tiles must be a non-empty dict tile number -> pixels")
            given = self.tiles
            clean = {}
            for t in sorted(given):
                if not isinstance(t, (int, np.integer)) or not 1001 <= t <= 2000:
                    raise ValueError(f"image {n!r}: tiles key {t!r} is not a UDIM number 1001..2000")
                p = self._check(given[t], f"tiles[{t}]")
                if p is not None:
                    clean[int(t)] = p
            kinds = {(str(p.dtype), p.shape[2]) for p in clean.values()}
            if len(kinds) > 1:
                raise ValueError(f"image {n!r}: tiles differ in dtype or channel count {sorted(kinds)}")
            self.tiles = clean
            if not clean:
                self._set_missing("no tile has pixels")
                return
            # pixels: the caller's tile (cleaned) when it was one of them, else the first
            same = [int(t) for t in given if given[t] is self.pixels and int(t) in clean]
            self.pixels = clean[same[0] if same else min(clean)]
            return
        p = self._check(self.pixels, "pixels")
        if p is None:
            self._set_missing("0x0 image")
            return
        self.pixels = p

    def _set_missing(self, why):
        self.warnings.append(f"image {self.name!r} ({self.source}): {why}; renders magenta")
        self.missing = True
        self.tiles = None

    def _check(self, p, what):
        """Validated pixels (NaN/Inf pixels zeroed in a copy) or None for an empty array."""
        n = self.name
        if not isinstance(p, np.ndarray):
            raise ValueError(f"image {n!r}: {what} must be a numpy array, got {type(p).__name__}")
        if p.ndim != 3:
            raise ValueError(f"image {n!r}: {what} must be (H, W, C), got shape {p.shape}")
        if not 1 <= p.shape[2] <= 4:
            raise ValueError(f"image {n!r}: {what} has {p.shape[2]} channels (1..4 allowed)")
        if p.dtype not in _DTYPES:
            raise ValueError(f"image {n!r}: {what} dtype {p.dtype} not uint8/uint16/float16/float32")
        if p.shape[0] == 0 or p.shape[1] == 0:
            if what != "pixels":
                self.warnings.append(f"image {n!r}: {what} is 0x0; that tile renders magenta")
            return None
        if p.dtype.kind == "f":
            bad = ~np.isfinite(p).all(axis=2)
            nbad = int(bad.sum())
            if nbad:
                p = p.copy()
                p[bad] = 0
                self.warnings.append(f"image {n!r}: {what} has {nbad} pixel(s) with NaN/Inf; set to 0")
        return p


_EMPTY = np.zeros((0, 0, 4), np.uint8)
_EMPTY.setflags(write=False)


def image_from_array(name, array, colorspace=None, alpha_mode="STRAIGHT", top_down=False,
                     source="array") -> ImageSpec:
    """An ImageSpec from any (H, W) or (H, W, C) array; float64 -> float32.

    colorspace None: "sRGB" for uint8/uint16, "Linear Rec.709" for floats (Blender's
    default for byte and float images).  top_down: row 0 is the top (PIL/numpy image
    order) and is flipped to Blender's bottom-up order.
    """
    a = np.asarray(array)
    if a.dtype == np.float64:
        a = a.astype(np.float32)
    if a.ndim == 2:
        a = a[:, :, None]
    if top_down:
        a = a[::-1]
    a = np.ascontiguousarray(a)
    if colorspace is None:
        colorspace = "Linear Rec.709" if a.dtype.kind == "f" else "sRGB"
    return ImageSpec(name, a, colorspace, alpha_mode, None, source)


# ------------------------------------------------------------------ atlas

@dataclass
class Atlas:
    """Flat storage of all images: ``args`` are tex_lookup's first four arguments.

    u8: bytes; u16: ushorts and half bit patterns; f32: floats; info: (K, 12) int64
    rows (TI_* columns).  nbytes counts all four.
    """
    u8: np.ndarray
    u16: np.ndarray
    f32: np.ndarray
    info: np.ndarray
    names: list
    warnings: list
    left_out: list = field(default_factory=list)   # colour spaces read as Linear

    @property
    def args(self):
        return self.u8, self.u16, self.f32, self.info

    @property
    def nbytes(self) -> int:
        return self.u8.nbytes + self.u16.nbytes + self.f32.nbytes + self.info.nbytes


@nb.njit(cache=True, error_model="numpy")
def _to_u8(src, dst):
    for i in range(src.size):
        x = src[i] * np.float32(255.0) + np.float32(0.5)       # float32, as numpy's in-place ops
        dst[i] = np.uint8(min(max(x, np.float32(0.0)), np.float32(255.0)))


def float_to_uint8(buf):
    """round(buf · 255) as uint8 in one pass (a byte image's k / 255 floats back to k;
    Blender hands byte images to Python as float32)."""
    buf = np.ascontiguousarray(buf, np.float32)
    out = np.empty(buf.shape, np.uint8)
    _to_u8(buf.reshape(-1), out.reshape(-1))
    return out


@nb.njit(cache=True, error_model="numpy")
def _associate_int(px, top):
    """c <- c * a // top for the colour of every (n, 4) integer texel whose alpha is not full."""
    for i in range(px.shape[0]):
        a = np.uint32(px[i, 3])
        if a != top:
            for k in range(3):
                px[i, k] = (np.uint32(px[i, k]) * a) // np.uint32(top)


def _associate(dst, kind, cs, alpha):
    """Cycles' load-time association of straight alpha, in place, in stored values."""
    if dst.shape[2] != 4 or alpha != ALPHA_STRAIGHT or cs == CS_DATA:
        return
    if kind in (KIND_U8, KIND_U16):
        _associate_int(dst.reshape(-1, 4), 255 if kind == KIND_U8 else 65535)
        return
    for y0 in range(0, dst.shape[0], 256):          # bounded temporaries
        blk = dst[y0:y0 + 256]
        f = blk.astype(np.float32)
        blk[..., :3] = f[..., :3] * f[..., 3:4]


def float_to_half_image(f):
    """Cycles 5.0's CPU ``float_to_half_image`` (util/half.h before b5c7dd95) on a float32
    array: the mantissa truncated (not rounded), |f| < 2^-14 flushed to 0, |f| >= 2^16
    (and non-finite) clamped to ±65504; returns float16."""
    u = np.ascontiguousarray(f, np.float32).view(np.uint32)
    sign = (u & np.uint32(0x80000000)) >> np.uint32(16)
    exp = u & np.uint32(0x7F800000)
    v = ((u & np.uint32(0x7FFFFFFF)) >> np.uint32(13)) - np.uint32(0x1C000)
    v = np.where(exp < np.uint32(0x38800000), np.uint32(0), v)
    v = np.where(exp > np.uint32(0x47000000), np.uint32(0x7BFF), v)
    return (v | sign).astype(np.uint16).view(np.float16)


def to_scene_linear(px, alpha_mode, matrix, transfer):
    """Stored pixels of a matrix colour space -> Cycles' converted storage (module doc):
    half for 8/16-bit and half images, float32 for float32; associated alpha (RGBA),
    grey images one channel (the mean of the converted RGB), grey + alpha as RGBA.
    The arithmetic is float32 as Cycles'; halves are written by float_to_half_image."""
    out_t = np.float32 if px.dtype == np.float32 else np.float16

    def store(x):
        return x.astype(np.float32) if out_t == np.float32 else float_to_half_image(x)
    h, w, c = px.shape
    m = np.asarray(matrix, np.float64)
    # what OIIO / Cycles hold before the conversion: the file's values in the storage type
    if px.dtype == np.uint8:
        src = (px.astype(np.float32) / np.float32(255.0)).astype(out_t)
    elif px.dtype == np.uint16:
        src = (px.astype(np.float32) / np.float32(65535.0)).astype(out_t)
    else:
        src = px
    out = np.empty((h, w, 1 if c == 1 else 4), out_t)
    ignore = alpha_mode in ("CHANNEL_PACKED", "NONE")
    for y0 in range(0, h, 256):                                  # bounded temporaries
        blk = src[y0:y0 + 256]
        if c <= 2:
            rgb = np.repeat(blk[..., :1], 3, axis=2)
        else:
            rgb = blk[..., :3]
        a = blk[..., c - 1:c] if c in (2, 4) else np.ones(blk.shape[:2] + (1,), out_t)
        if c in (2, 4) and alpha_mode == "STRAIGHT":
            rgb = store(rgb.astype(np.float32) * a.astype(np.float32))   # associate (native type)
        f = rgb.astype(np.float32)
        af = a.astype(np.float32)
        div = ((af > 0.0) & (af != 1.0)) if c in (2, 4) and not ignore else np.zeros(af.shape, bool)
        f = np.where(div, f / np.where(div, af, np.float32(1.0)), f)
        f = (decode_transfer(f, transfer) @ m.T).astype(np.float32)
        f = np.where(div, f * af, f)
        if c == 1:
            out[y0:y0 + 256, :, 0] = store(f.mean(axis=2, dtype=np.float32))
        else:
            out[y0:y0 + 256, :, :3] = store(f)
            out[y0:y0 + 256, :, 3:] = a
    bad = ~np.isfinite(out.astype(np.float32)).all(axis=2)
    out[bad] = 0
    return out


def build_atlas(images: list) -> Atlas:
    """Pack ImageSpecs into one uint8, one uint16 (ushort and half bits) and one float32 array."""
    rows = []          # (image index, tile number, pixels or None)
    extra = []
    converted = set()  # images of a matrix colour space: converted to scene linear here
    left_out = []
    for i, im in enumerate(images):
        if not isinstance(im, ImageSpec):
            raise ValueError(f"build_atlas: images[{i}] is a {type(im).__name__}, not an ImageSpec")
        conv = im.colorspace_matrix is not None and not im.missing
        if conv:
            converted.add(i)

        def stored(p, im=im, conv=conv):
            return to_scene_linear(p, im.alpha_mode, im.colorspace_matrix,
                                   im.colorspace_transfer) if conv else p
        if im.colorspace_matrix is None and colorspace_code(im.colorspace) is None:
            what = f"image colour space {im.colorspace!r} (not a matrix: read as Linear)"
            if what not in left_out:
                left_out.append(what)
        if im.missing:
            rows.append((i, 0, None))
        elif im.tiles is not None:
            rows.append((i, 0, None))
            extra.extend((i, t, stored(p)) for t, p in sorted(im.tiles.items()))
        else:
            rows.append((i, 0, stored(im.pixels)))
    rows += extra
    size = [0, 0, 0]   # u8, u16 (ushort + half), f32
    slot = {KIND_U8: 0, KIND_U16: 1, KIND_HALF: 1, KIND_F32: 2}
    for _, _, p in rows:
        if p is not None:
            size[slot[_DTYPES[p.dtype]]] += p.size
    flat = [np.empty(size[0], np.uint8), np.empty(size[1], np.uint16), np.empty(size[2], np.float32)]
    info = np.zeros((len(rows), TI_COLUMNS), np.int64)
    fill = [0, 0, 0]
    first_tile = {}
    for r, (i, t, p) in enumerate(rows):
        im = images[i]
        cs = colorspace_code(im.colorspace)
        cs = CS_LINEAR if cs is None else cs
        info[r, TI_COLORSPACE] = cs
        am = im.alpha_mode
        if i in converted and am == "STRAIGHT":
            am = "PREMUL"                       # associated by the conversion
        info[r, TI_ALPHA] = ALPHA_MODES[am]
        info[r, TI_IMAGE] = i
        info[r, TI_TILE_NUMBER] = t
        if t:
            first_tile.setdefault(i, r)
            info[i, TI_TILE_FIRST] = first_tile[i]
            info[i, TI_TILE_COUNT] += 1
        if p is None:
            info[r, TI_MISSING] = 1 if im.missing else 0
            continue
        kind = _DTYPES[p.dtype]
        s = slot[kind]
        dst = flat[s][fill[s]:fill[s] + p.size]
        if kind == KIND_HALF:
            dst = dst.view(np.float16)
        dst = dst.reshape(p.shape)
        dst[...] = p
        _associate(dst, kind, cs, info[r, TI_ALPHA])
        info[r, TI_KIND] = kind
        info[r, TI_OFFSET] = fill[s]
        info[r, TI_HEIGHT], info[r, TI_WIDTH], info[r, TI_CHANNELS] = p.shape
        fill[s] += p.size
    warnings = [w for im in images for w in im.warnings]
    return Atlas(flat[0], flat[1], flat[2], info, [im.name for im in images], warnings, left_out)


# ------------------------------------------------------------------ numba lookup

@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def half_to_float(h):
    """IEEE binary16 bit pattern -> float (subnormals, inf and NaN included)."""
    h = int(h)
    e = (h >> 10) & 0x1F
    m = h & 0x3FF
    if e == 0:
        f = math.ldexp(float(m), -24)
    elif e == 31:
        f = math.inf if m == 0 else math.nan
    else:
        f = math.ldexp(float(1024 + m), e - 25)
    return -f if h & 0x8000 else f


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def srgb_to_linear(c):
    """Cycles' color_srgb_to_linear (util/color.h): negative -> 0."""
    if c < 0.04045:
        return 0.0 if c < 0.0 else c * (1.0 / 12.92)
    return ((c + 0.055) * (1.0 / 1.055)) ** 2.4


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _frac(x):
    """Cycles' frac(): (int, fraction) with the int truncated, minus 1 below zero."""
    i = int(x) - (1 if x < 0.0 else 0)
    return i, x - i


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _wrap(ext, x, n):
    """Texel index x wrapped into [0, n) by the extension; CLIP leaves it as is."""
    if ext == EXT_REPEAT:
        return x if 0 <= x < n else x % n         # the modulo (an integer division) when needed
    if ext == EXT_EXTEND:
        return 0 if x < 0 else (n - 1 if x >= n else x)
    if ext == EXT_MIRROR:
        m = abs(x + (1 if x < 0 else 0)) % (2 * n)
        return 2 * n - m - 1 if m >= n else m
    return x


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _read(tex_u8, tex_u16, tex_f32, kind, i):
    if kind == KIND_U8:
        return tex_u8[i] * (1.0 / 255.0)
    if kind == KIND_U16:
        return tex_u16[i] * (1.0 / 65535.0)
    if kind == KIND_HALF:
        return half_to_float(tex_u16[i])
    return float(tex_f32[i])


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _texel(tex_u8, tex_u16, tex_f32, kind, off, w, h, nch, no_alpha, x, y):
    """One texel as RGBA (C=1 grey, 2 grey+alpha, 3 RGB, 4 RGBA); (0,0,0,0) outside
    (Closest; _taps reads the linear and cubic footprints)."""
    if x < 0 or x >= w or y < 0 or y >= h:
        return 0.0, 0.0, 0.0, 0.0
    i = off + (y * w + x) * nch
    c0 = _read(tex_u8, tex_u16, tex_f32, kind, i)
    if nch == 1:
        return c0, c0, c0, 1.0
    c1 = _read(tex_u8, tex_u16, tex_f32, kind, i + 1)
    if nch == 2:
        return c0, c0, c0, (1.0 if no_alpha else c1)
    c2 = _read(tex_u8, tex_u16, tex_f32, kind, i + 2)
    if nch == 3:
        return c0, c1, c2, 1.0
    return c0, c1, c2, (1.0 if no_alpha else _read(tex_u8, tex_u16, tex_f32, kind, i + 3))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _weights(cubic, t):
    """Tap weights: Cycles' SET_CUBIC_SPLINE_WEIGHTS (taps -1..2) or linear (taps 0, 1)."""
    if not cubic:
        return 1.0 - t, t, 0.0, 0.0
    return ((((-1.0 / 6.0) * t + 0.5) * t - 0.5) * t + (1.0 / 6.0),
            ((0.5 * t - 1.0) * t) * t + (2.0 / 3.0),
            ((-0.5 * t + 0.5) * t + 0.5) * t + (1.0 / 6.0),
            (1.0 / 6.0) * t * t * t)


@nb.njit(cache=True, error_model="numpy")
def _taps(px, scale, half, off, w, h, nch, no_alpha, ext, ix, iy, first, n, wx, wy):
    """Σ_j Σ_i wy[j] wx[i] texel(ix + first + i, iy + first + j) as RGBA over the n x n
    footprint in one storage array ``px`` (a value is px[k] · scale, or half bits).
    The reads sit in this loop, not in an inlined helper taking the arrays (numba
    would incref and decref all three at every tap)."""
    r = g = b = a = 0.0
    for j in range(n):
        y = _wrap(ext, iy + first + j, h)
        for i in range(n):
            x = _wrap(ext, ix + first + i, w)
            if x < 0 or x >= w or y < 0 or y >= h:             # CLIP: (0, 0, 0, 0) outside
                tr = tg = tb = ta = 0.0
            else:
                k = off + (y * w + x) * nch
                tr = half_to_float(px[k]) if half else px[k] * scale
                tg = tb = tr
                ta = 1.0
                if nch == 2:
                    if not no_alpha:
                        ta = half_to_float(px[k + 1]) if half else px[k + 1] * scale
                elif nch >= 3:
                    tg = half_to_float(px[k + 1]) if half else px[k + 1] * scale
                    tb = half_to_float(px[k + 2]) if half else px[k + 2] * scale
                    if nch == 4 and not no_alpha:
                        ta = half_to_float(px[k + 3]) if half else px[k + 3] * scale
            wgt = wy[j] * wx[i]
            r += wgt * tr
            g += wgt * tg
            b += wgt * tb
            a += wgt * ta
    return r, g, b, a


@nb.njit(cache=True, error_model="numpy")
def _taps2(px, scale, half, off, w, h, nch, no_alpha, ext, ix, iy, wx0, wx1, wy0, wy1):
    """_taps' 2 x 2 (Linear) footprint with the four wraps computed once: the same
    weights and summation order as _taps (bit-identical); the constant-count tap loop
    is LLVM's to unroll."""
    x0, x1 = _wrap(ext, ix, w), _wrap(ext, ix + 1, w)
    y0, y1 = _wrap(ext, iy, h), _wrap(ext, iy + 1, h)
    xin0, xin1 = 0 <= x0 < w, 0 <= x1 < w
    yin0, yin1 = 0 <= y0 < h, 0 <= y1 < h
    ks = (off + (y0 * w + x0) * nch, off + (y0 * w + x1) * nch, off + (y1 * w + x0) * nch,
          off + (y1 * w + x1) * nch)
    inside = (yin0 and xin0, yin0 and xin1, yin1 and xin0, yin1 and xin1)
    ws = (wy0 * wx0, wy0 * wx1, wy1 * wx0, wy1 * wx1)
    r = g = b = a = 0.0
    for t in range(4):
        if inside[t]:
            k = ks[t]
            tr = half_to_float(px[k]) if half else px[k] * scale
            tg = tb = tr
            ta = 1.0
            if nch == 2:
                if not no_alpha:
                    ta = half_to_float(px[k + 1]) if half else px[k + 1] * scale
            elif nch >= 3:
                tg = half_to_float(px[k + 1]) if half else px[k + 1] * scale
                tb = half_to_float(px[k + 2]) if half else px[k + 2] * scale
                if nch == 4 and not no_alpha:
                    ta = half_to_float(px[k + 3]) if half else px[k + 3] * scale
            wgt = ws[t]
            r += wgt * tr
            g += wgt * tg
            b += wgt * tb
            a += wgt * ta
    return r, g, b, a


@nb.njit(cache=True, error_model="numpy")
def _interp(tex_u8, tex_u16, tex_f32, tex_info, row, u, v, interp, ext):
    """kernel_tex_image_interp for one atlas row: stored values, interpolated."""
    kind = tex_info[row, TI_KIND]
    off = tex_info[row, TI_OFFSET]
    w = tex_info[row, TI_WIDTH]
    h = tex_info[row, TI_HEIGHT]
    nch = tex_info[row, TI_CHANNELS]
    no_alpha = tex_info[row, TI_ALPHA] == ALPHA_NONE
    if interp == INTERP_CLOSEST:
        ix, _ = _frac(u * w)
        iy, _ = _frac(v * h)
        if ext == EXT_CLIP and (ix < 0 or ix >= w or iy < 0 or iy >= h):
            return 0.0, 0.0, 0.0, 0.0
        return _texel(tex_u8, tex_u16, tex_f32, kind, off, w, h, nch, no_alpha,
                      _wrap(ext, ix, w), _wrap(ext, iy, h))
    ix, tx = _frac(u * w - 0.5)
    iy, ty = _frac(v * h - 0.5)
    cubic = interp != INTERP_LINEAR          # Cubic and Smart (CPU: default branch)
    if ext == EXT_CLIP:
        lo, hi = (-2, 1) if cubic else (-1, 0)
        if ix < lo or ix >= w + hi or iy < lo or iy >= h + hi:
            return 0.0, 0.0, 0.0, 0.0
    if not cubic:
        if kind == KIND_U8:
            return _taps2(tex_u8, 1.0 / 255.0, False, off, w, h, nch, no_alpha, ext, ix, iy,
                          1.0 - tx, tx, 1.0 - ty, ty)
        if kind == KIND_U16:
            return _taps2(tex_u16, 1.0 / 65535.0, False, off, w, h, nch, no_alpha, ext, ix, iy,
                          1.0 - tx, tx, 1.0 - ty, ty)
        if kind == KIND_HALF:
            return _taps2(tex_u16, 1.0, True, off, w, h, nch, no_alpha, ext, ix, iy,
                          1.0 - tx, tx, 1.0 - ty, ty)
        return _taps2(tex_f32, 1.0, False, off, w, h, nch, no_alpha, ext, ix, iy,
                      1.0 - tx, tx, 1.0 - ty, ty)
    wx = _weights(cubic, tx)
    wy = _weights(cubic, ty)
    first, n = (-1, 4) if cubic else (0, 2)
    if kind == KIND_U8:
        return _taps(tex_u8, 1.0 / 255.0, False, off, w, h, nch, no_alpha, ext, ix, iy, first, n, wx, wy)
    if kind == KIND_U16:
        return _taps(tex_u16, 1.0 / 65535.0, False, off, w, h, nch, no_alpha, ext, ix, iy, first, n,
                     wx, wy)
    if kind == KIND_HALF:
        return _taps(tex_u16, 1.0, True, off, w, h, nch, no_alpha, ext, ix, iy, first, n, wx, wy)
    return _taps(tex_f32, 1.0, False, off, w, h, nch, no_alpha, ext, ix, iy, first, n, wx, wy)


@nb.njit(cache=True, error_model="numpy")
def tex_image_node(tex_u8, tex_u16, tex_f32, tex_info, tid, u, v, interp, extension, alpha_linked):
    """Cycles' Image Texture node (svm_image_texture) -> (r, g, b, a), scene-linear.

    Colour is associated with alpha (straight PNG alpha is premultiplied at load)
    unless ``alpha_linked`` (the node's Alpha output is used), when it is divided by
    alpha as Cycles does; data colour spaces, CHANNEL_PACKED and NONE are never
    touched.  Non-finite or |u|, |v| >= 1e12 coordinates give (0, 0, 0, 0).
    """
    if tid < 0 or tid >= tex_info.shape[0] or tex_info[tid, TI_MISSING] != 0:
        return MISSING_RGBA
    if not (abs(u) < 1e12 and abs(v) < 1e12):          # also NaN; keeps u * width in int64
        return 0.0, 0.0, 0.0, 0.0
    row = tid
    ntile = tex_info[tid, TI_TILE_COUNT]
    if ntile > 0:
        tx = int(u)          # C truncation, as svm_node_tex_image
        ty = int(v)
        row = -1
        if tx >= 0 and ty >= 0 and tx < 10:
            tile = 1001 + 10 * ty + tx
            first = tex_info[tid, TI_TILE_FIRST]
            for k in range(first, first + ntile):
                if tex_info[k, TI_TILE_NUMBER] == tile:
                    row = k
                    break
        if row < 0:
            return MISSING_RGBA
        u -= tx
        v -= ty
    r, g, b, a = _interp(tex_u8, tex_u16, tex_f32, tex_info, row, u, v, interp, extension)
    cs = tex_info[row, TI_COLORSPACE]
    am = tex_info[row, TI_ALPHA]
    if (alpha_linked and cs != CS_DATA and am != ALPHA_CHANNEL_PACKED and am != ALPHA_NONE
            and a != 1.0 and a != 0.0):
        inv = 1.0 / a
        r *= inv
        g *= inv
        b *= inv
    if cs == CS_SRGB:
        # a channel equal to one already decoded (grey images) reuses its pow (same input,
        # same float; zeros are decoded anyway, keeping the sign of a -0)
        rl = srgb_to_linear(r)
        gl = rl if g == r and r != 0.0 else srgb_to_linear(g)
        b = rl if b == r and r != 0.0 else (gl if b == g and g != 0.0 else srgb_to_linear(b))
        r, g = rl, gl
    return r, g, b, a


@nb.njit(cache=True, error_model="numpy")
def tex_lookup(tex_u8, tex_u16, tex_f32, tex_info, tid, u, v, interp, extension):
    """The node's Color/Alpha when its Alpha output is not linked (tex_image_node)."""
    return tex_image_node(tex_u8, tex_u16, tex_f32, tex_info, tid, u, v, interp, extension, False)


# ------------------------------------------------------------------ files

# Reading image files lives in imagefile.py; re-exported so callers keep working.
from .imagefile import load_image_file  # noqa: E402,F401
