"""Colour spaces and conversions (issue #10; course notes 9.1).

Every conversion works on arrays whose last axis holds the colour components,
``(..., 3)`` (``(..., 4)`` for CMYK), and returns an array of the same leading
shape. ``float32`` in gives ``float32`` out; any other input (float64, ints,
lists) gives ``float64``. Arithmetic is done in float64 either way.

Conventions
-----------
* RGB is Blender's scene-linear Rec.709: the ITU-R BT.709 / sRGB primaries
  with the D65 white point (IEC 61966-2-1). Only ``srgb_encode`` /
  ``srgb_decode`` deal with the non-linear sRGB transfer curve; every other
  function expects and returns *linear* values unless it says otherwise.
* Hue ``H`` is in degrees, ``0 <= H < 360``; ``S`` and ``V`` are in ``[0, 1]``
  for RGB in ``[0, 1]``.
* XYZ is CIE 1931 XYZ scaled so that RGB white ``(1, 1, 1)`` has ``Y = 1``.

The RGB <-> XYZ matrices are not typed in: ``rgb_to_xyz_matrix`` derives them
from the primaries' chromaticities and the white point (SMPTE RP 177-1993,
"normalised primary matrix"), so the same code serves user-given primaries.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "REC709_PRIMARIES_XY", "D65_WHITE_XY",
    "RGB_TO_XYZ", "XYZ_TO_RGB", "LUMINANCE_WEIGHTS",
    "rgb_to_xyz_matrix",
    "rgb_to_hsv", "hsv_to_rgb",
    "rgb_to_cmy", "cmy_to_rgb", "rgb_to_cmyk", "cmyk_to_rgb",
    "linear_rgb_to_xyz", "xyz_to_linear_rgb", "xyz_to_xyY", "xyY_to_xyz",
    "srgb_encode", "srgb_decode", "luminance",
]


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


# ITU-R BT.709 primaries (= sRGB, IEC 61966-2-1), CIE 1931 xy; rows R, G, B.
REC709_PRIMARIES_XY = _frozen([[0.64, 0.33],
                               [0.30, 0.60],
                               [0.15, 0.06]])
# CIE standard illuminant D65 as sRGB specifies it (4 decimals), CIE 1931 xy.
D65_WHITE_XY = _frozen([0.3127, 0.3290])


# ---------------------------------------------------------------- helpers

def _as_colour(a, name: str, size: int, func: str) -> tuple[np.ndarray, np.dtype]:
    """``a`` as a float64 array with last axis ``size``, and the dtype to return."""
    arr = np.asarray(a)
    out_dtype = np.float32 if arr.dtype == np.float32 else np.float64
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(
            f"{func}: {name} must have shape (..., {size}), got {arr.shape}")
    return arr.astype(np.float64, copy=False), out_dtype


def _as_float(a) -> tuple[np.ndarray, np.dtype]:
    arr = np.asarray(a)
    out_dtype = np.float32 if arr.dtype == np.float32 else np.float64
    return arr.astype(np.float64, copy=False), out_dtype


def _xy_to_xyz_unit_y(xy: np.ndarray) -> np.ndarray:
    """Chromaticity (..., 2) -> XYZ (..., 3) with Y = 1: (x/y, 1, (1-x-y)/y)."""
    x, y = xy[..., 0], xy[..., 1]
    return np.stack([x / y, np.ones_like(x), (1.0 - x - y) / y], axis=-1)


# ---------------------------------------------------------------- RGB <-> XYZ

def rgb_to_xyz_matrix(primaries_xy, white_xy) -> np.ndarray:
    """Normalised primary matrix of an RGB space (SMPTE RP 177-1993).

    primaries_xy : (3, 2) float — CIE 1931 xy of the R, G, B primaries (rows).
    white_xy     : (2,) float   — xy of the white point, the colour of RGB (1,1,1).
    Returns M : (3, 3) float64 with ``XYZ = M @ RGB`` and ``M @ (1,1,1)`` the
    white point at luminance Y = 1.

    Derivation: column i of M is the primary's XYZ ``(x/y, 1, z/y) * S_i``;
    the scales ``S = P^-1 W`` make the three columns sum to the white
    ``W = (xw/yw, 1, zw/yw)``.
    Raises ValueError on a wrong shape, a non-positive y, or collinear primaries.
    """
    p = np.asarray(primaries_xy, dtype=np.float64)
    w = np.asarray(white_xy, dtype=np.float64)
    if p.shape != (3, 2):
        raise ValueError(f"rgb_to_xyz_matrix: primaries_xy must have shape (3, 2), got {p.shape}")
    if w.shape != (2,):
        raise ValueError(f"rgb_to_xyz_matrix: white_xy must have shape (2,), got {w.shape}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(w))):
        raise ValueError("rgb_to_xyz_matrix: primaries_xy and white_xy must be finite")
    if np.any(p[:, 1] <= 0.0):
        raise ValueError(f"rgb_to_xyz_matrix: primaries_xy needs y > 0 for every primary, got {p[:, 1]}")
    if w[1] <= 0.0:
        raise ValueError(f"rgb_to_xyz_matrix: white_xy needs y > 0, got {w[1]}")
    P = _xy_to_xyz_unit_y(p).T                 # columns: primaries at Y = 1
    W = _xy_to_xyz_unit_y(w)
    if abs(np.linalg.det(P)) < 1e-12:
        raise ValueError("rgb_to_xyz_matrix: primaries_xy are collinear (no RGB space)")
    S = np.linalg.solve(P, W)                  # per-primary luminance
    return P * S[np.newaxis, :]


RGB_TO_XYZ = _frozen(rgb_to_xyz_matrix(REC709_PRIMARIES_XY, D65_WHITE_XY))
XYZ_TO_RGB = _frozen(np.linalg.inv(RGB_TO_XYZ))
# Row Y of RGB_TO_XYZ: relative luminance of linear Rec.709 (~0.2126, 0.7152, 0.0722).
LUMINANCE_WEIGHTS = _frozen(RGB_TO_XYZ[1])


def linear_rgb_to_xyz(rgb) -> np.ndarray:
    """Scene-linear Rec.709 RGB (..., 3) -> CIE 1931 XYZ (..., 3), D65 white at Y = 1."""
    a, dt = _as_colour(rgb, "rgb", 3, "linear_rgb_to_xyz")
    return (a @ RGB_TO_XYZ.T).astype(dt, copy=False)


def xyz_to_linear_rgb(xyz) -> np.ndarray:
    """CIE 1931 XYZ (..., 3) -> scene-linear Rec.709 RGB (..., 3); inverse of
    ``linear_rgb_to_xyz``. Out-of-gamut colours give negative components (not clipped)."""
    a, dt = _as_colour(xyz, "xyz", 3, "xyz_to_linear_rgb")
    return (a @ XYZ_TO_RGB.T).astype(dt, copy=False)


def luminance(rgb) -> np.ndarray:
    """Relative luminance Y (...,) of scene-linear Rec.709 RGB (..., 3):
    the Y row of the RGB -> XYZ matrix (white (1,1,1) -> 1)."""
    a, dt = _as_colour(rgb, "rgb", 3, "luminance")
    return (a @ LUMINANCE_WEIGHTS).astype(dt, copy=False)


# ---------------------------------------------------------------- XYZ <-> xyY

def xyz_to_xyY(xyz, white_xy=D65_WHITE_XY) -> np.ndarray:
    """CIE XYZ (..., 3) -> xyY (..., 3): ``x = X/(X+Y+Z)``, ``y = Y/(X+Y+Z)``, Y kept.

    Where ``X+Y+Z == 0`` (black) the chromaticity is undefined; it is set to
    ``white_xy`` (default D65) with the input's Y, so there is no NaN.
    """
    a, dt = _as_colour(xyz, "xyz", 3, "xyz_to_xyY")
    w = np.asarray(white_xy, dtype=np.float64)
    if w.shape != (2,):
        raise ValueError(f"xyz_to_xyY: white_xy must have shape (2,), got {w.shape}")
    s = a.sum(axis=-1)
    ok = s != 0.0
    safe = np.where(ok, s, 1.0)
    x = np.where(ok, a[..., 0] / safe, w[0])
    y = np.where(ok, a[..., 1] / safe, w[1])
    return np.stack([x, y, a[..., 1]], axis=-1).astype(dt, copy=False)


def xyY_to_xyz(xyY) -> np.ndarray:
    """CIE xyY (..., 3) -> XYZ (..., 3): ``X = xY/y``, ``Z = (1-x-y)Y/y``.

    Where ``y == 0`` (no luminance can be expressed) the result is black (0, 0, 0).
    """
    a, dt = _as_colour(xyY, "xyY", 3, "xyY_to_xyz")
    x, y, Y = a[..., 0], a[..., 1], a[..., 2]
    ok = y != 0.0
    k = np.where(ok, Y / np.where(ok, y, 1.0), 0.0)
    return np.stack([x * k, np.where(ok, Y, 0.0), (1.0 - x - y) * k],
                    axis=-1).astype(dt, copy=False)


# ---------------------------------------------------------------- HSV

def rgb_to_hsv(rgb) -> np.ndarray:
    """RGB (..., 3) -> HSV (..., 3), the hexcone model (Smith 1978).

    ``V = max``, ``S = (max - min) / max`` (0 where max <= 0),
    ``H`` in degrees, ``0 <= H < 360`` (0 for greys, where max == min).
    Works on any RGB (linear or encoded); for RGB in [0, 1] S and V are in [0, 1].
    """
    a, dt = _as_colour(rgb, "rgb", 3, "rgb_to_hsv")
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    v = a.max(axis=-1)
    c = v - a.min(axis=-1)                       # chroma
    chromatic = c > 0.0
    cs = np.where(chromatic, c, 1.0)
    s = np.where(v > 0.0, c / np.where(v > 0.0, v, 1.0), 0.0)
    # Hue sector by which channel is the maximum (ties: R before G before B).
    h = np.where(v == r, np.mod((g - b) / cs, 6.0),
        np.where(v == g, (b - r) / cs + 2.0, (r - g) / cs + 4.0))
    h = np.where(chromatic, h * 60.0, 0.0)
    h = np.where(h >= 360.0, h - 360.0, h)       # mod(-tiny, 6) can round to 6
    return np.stack([h, s, v], axis=-1).astype(dt, copy=False)


def hsv_to_rgb(hsv) -> np.ndarray:
    """HSV (..., 3) with H in degrees -> RGB (..., 3); inverse of ``rgb_to_hsv``.

    H is taken modulo 360. Per channel n in (5, 3, 1) for (R, G, B):
    ``k = (n + H/60) mod 6``, ``channel = V - V S max(0, min(k, 4 - k, 1))``.
    """
    a, dt = _as_colour(hsv, "hsv", 3, "hsv_to_rgb")
    h6 = np.mod(a[..., 0], 360.0) / 60.0
    s, v = a[..., 1], a[..., 2]
    out = np.empty_like(a)
    for i, n in enumerate((5.0, 3.0, 1.0)):
        k = np.mod(n + h6, 6.0)
        out[..., i] = v - v * s * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)
    return out.astype(dt, copy=False)


# ---------------------------------------------------------------- CMY / CMYK

def rgb_to_cmy(rgb) -> np.ndarray:
    """RGB (..., 3) -> CMY (..., 3): ``(C, M, Y) = 1 - (R, G, B)`` (subtractive complement)."""
    a, dt = _as_colour(rgb, "rgb", 3, "rgb_to_cmy")
    return (1.0 - a).astype(dt, copy=False)


def cmy_to_rgb(cmy) -> np.ndarray:
    """CMY (..., 3) -> RGB (..., 3): ``(R, G, B) = 1 - (C, M, Y)``."""
    a, dt = _as_colour(cmy, "cmy", 3, "cmy_to_rgb")
    return (1.0 - a).astype(dt, copy=False)


def rgb_to_cmyk(rgb) -> np.ndarray:
    """RGB (..., 3) in [0, 1] -> CMYK (..., 4) by full grey-component replacement.

    ``K = 1 - max(R, G, B)``, ``C = (1 - R - K) / (1 - K)`` (likewise M, Y).
    Black (K = 1) gives ``(0, 0, 0, 1)`` rather than dividing by zero.
    """
    a, dt = _as_colour(rgb, "rgb", 3, "rgb_to_cmyk")
    k = 1.0 - a.max(axis=-1)
    d = 1.0 - k                                  # = max(R, G, B)
    ok = d > 0.0
    cmy = np.where(ok[..., None],
                   (1.0 - a - k[..., None]) / np.where(ok, d, 1.0)[..., None], 0.0)
    return np.concatenate([cmy, k[..., None]], axis=-1).astype(dt, copy=False)


def cmyk_to_rgb(cmyk) -> np.ndarray:
    """CMYK (..., 4) -> RGB (..., 3): ``R = (1 - C)(1 - K)`` (likewise G, B)."""
    a, dt = _as_colour(cmyk, "cmyk", 4, "cmyk_to_rgb")
    return ((1.0 - a[..., :3]) * (1.0 - a[..., 3:4])).astype(dt, copy=False)


# ---------------------------------------------------------------- sRGB transfer curve

def srgb_encode(linear) -> np.ndarray:
    """Linear -> sRGB-encoded values, the IEC 61966-2-1 piecewise curve, any shape.

    ``12.92 L`` for ``L <= 0.0031308``, else ``1.055 L^(1/2.4) - 0.055``.
    Negative values use odd symmetry, ``encode(-L) = -encode(L)`` (as extended
    sRGB / scRGB do), so the curve is invertible on the whole real line; clip
    to [0, 1] yourself for an 8-bit display value. NaN stays NaN.
    """
    a, dt = _as_float(linear)
    m = np.abs(a)
    with np.errstate(invalid="ignore"):
        e = np.where(m <= 0.0031308, 12.92 * m, 1.055 * np.power(m, 1.0 / 2.4) - 0.055)
    return (np.sign(a) * e).astype(dt, copy=False)


def srgb_decode(encoded) -> np.ndarray:
    """sRGB-encoded -> linear values (IEC 61966-2-1), any shape; inverse of ``srgb_encode``.

    ``V / 12.92`` for ``V <= 0.04045``, else ``((V + 0.055) / 1.055)^2.4``;
    negative values by odd symmetry like ``srgb_encode``. The standard's rounded
    constants make the two pieces miss by ~3e-8 at the seam, so the round trip
    is exact to 1e-12 relative except within ~1e-7 of the two thresholds.
    """
    a, dt = _as_float(encoded)
    m = np.abs(a)
    with np.errstate(invalid="ignore", over="ignore"):
        d = np.where(m <= 0.04045, m / 12.92, np.power((m + 0.055) / 1.055, 2.4))
    return (np.sign(a) * d).astype(dt, copy=False)
