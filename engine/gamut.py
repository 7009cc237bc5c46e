"""Gamuts on the CIE 1931 xy chromaticity diagram (issue #10; course notes 9.1).

Additive mixing is a straight line in XYZ, and the projection ``XYZ -> xy`` maps
lines to lines, so every colour obtainable by mixing two lights lies on the
segment between their chromaticities, and every mix of three lights inside
their triangle. A display's gamut is the triangle of its primaries; the
visible colours are bounded by the spectral locus (monochromatic light,
CIE 1931 2 degree observer) closed by the purple line.

The colour-matching functions are read from ``engine/data/cie1931_2deg_5nm.csv``
(written once by ``scripts/make_cie_table.py`` from colour-science), so the
engine does not need colour-science at run time.

Command line: ``illum gamut IMAGE [-o OUT.png]`` is ``main(argv)``.
"""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

import numpy as np

from . import color

__all__ = [
    "SRGB_PRIMARIES", "D65_WHITE", "CIE_TABLE_PATH",
    "cie1931_cmfs", "spectral_locus",
    "in_gamut", "gamut_map", "mix_line", "mix_triangle_contains",
    "plot_chromaticity", "read_image_linear", "main",
]

SRGB_PRIMARIES = color.REC709_PRIMARIES_XY   # (3, 2) xy of R, G, B (ITU-R BT.709 / sRGB)
D65_WHITE = color.D65_WHITE_XY               # (2,) xy of D65 as sRGB specifies it
CIE_TABLE_PATH = Path(__file__).resolve().parent / "data" / "cie1931_2deg_5nm.csv"

# Wavelengths (nm) labelled on the spectral locus of the plot.
_LABELLED_NM = (460, 470, 480, 490, 500, 510, 520, 530, 540, 550,
                560, 570, 580, 590, 600, 620, 700)


# ---------------------------------------------------------------- spectral locus

@functools.lru_cache(maxsize=1)
def cie1931_cmfs() -> tuple[np.ndarray, np.ndarray]:
    """CIE 1931 2 degree colour-matching functions from the shipped table.

    Returns ``(wavelengths (N,) nm, cmf (N, 3) = xbar, ybar, zbar)``, read-only
    float64, 360-830 nm every 5 nm (N = 95).
    """
    data = np.loadtxt(CIE_TABLE_PATH, delimiter=",", comments="#", skiprows=2)
    wl, cmf = data[:, 0].copy(), data[:, 1:4].copy()
    wl.setflags(write=False)
    cmf.setflags(write=False)
    return wl, cmf


def spectral_locus(wavelengths_nm=None) -> tuple[np.ndarray, np.ndarray]:
    """Chromaticities of monochromatic light.

    wavelengths_nm : (M,) nm, or None for the table's own 360-830 nm, 5 nm grid;
    other wavelengths are linearly interpolated in the CMFs (360-830 nm only).
    Returns ``(wavelengths (M,), xy (M, 2))``.
    """
    wl, cmf = cie1931_cmfs()
    if wavelengths_nm is not None:
        w = np.atleast_1d(np.asarray(wavelengths_nm, dtype=np.float64))
        if np.any((w < wl[0]) | (w > wl[-1])):
            raise ValueError(f"spectral_locus: wavelengths_nm must lie in [{wl[0]:g}, {wl[-1]:g}] nm")
        cmf = np.stack([np.interp(w, wl, cmf[:, i]) for i in range(3)], axis=-1)
        wl = w
    return np.array(wl), color.xyz_to_xyY(cmf)[:, :2]


# ---------------------------------------------------------------- triangles

def _as_xy(a, name: str, func: str) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{func}: {name} must have shape (..., 2), got {arr.shape}")
    return arr


def in_gamut(xy, primaries=SRGB_PRIMARIES, eps: float = 1e-12) -> np.ndarray:
    """Whether chromaticities lie in the triangle of three primaries.

    xy        : (..., 2) CIE xy.
    primaries : (3, 2) xy of the triangle's corners, either winding order.
    Returns bool (...,). Test by the signs of the three edge functions
    ``cross(b - a, p - a)``; a point on an edge or corner counts as inside
    (edge values down to ``-eps`` are accepted, to absorb rounding).
    Raises ValueError on wrong shapes or a degenerate (zero-area) triangle.
    """
    p = _as_xy(xy, "xy", "in_gamut")
    tri = np.asarray(primaries, dtype=np.float64)
    if tri.shape != (3, 2):
        raise ValueError(f"in_gamut: primaries must have shape (3, 2), got {tri.shape}")
    a, b, c = tri
    area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    if abs(area2) <= eps:
        raise ValueError("in_gamut: primaries span no area (collinear corners)")
    sign = np.sign(area2)                        # make counter-clockwise

    def edge(u, v):
        return sign * ((v[0] - u[0]) * (p[..., 1] - u[1]) - (v[1] - u[1]) * (p[..., 0] - u[0]))

    return (edge(a, b) >= -eps) & (edge(b, c) >= -eps) & (edge(c, a) >= -eps)


def mix_line(c1_xy, c2_xy, n: int = 50) -> np.ndarray:
    """The colours obtainable by mixing two lights: ``n`` points (n, 2) evenly
    spaced on the xy segment from ``c1_xy`` (2,) to ``c2_xy`` (2,), both ends included.

    Mixing luminances ``Y1, Y2`` lands at ``t = (Y2/y2) / (Y1/y1 + Y2/y2)`` along
    the segment (weights are X+Y+Z, not Y), so even spacing in xy is not even
    spacing in mixing ratio; the set of points is the same.
    """
    p1 = _as_xy(c1_xy, "c1_xy", "mix_line")
    p2 = _as_xy(c2_xy, "c2_xy", "mix_line")
    if p1.shape != (2,) or p2.shape != (2,):
        raise ValueError("mix_line: c1_xy and c2_xy must each have shape (2,)")
    if int(n) < 2:
        raise ValueError(f"mix_line: n must be >= 2, got {n}")
    t = np.linspace(0.0, 1.0, int(n))[:, None]
    return (1.0 - t) * p1 + t * p2


def mix_triangle_contains(c1, c2, c3, xy) -> np.ndarray:
    """Whether chromaticities ``xy`` (..., 2) can be mixed from three lights of
    chromaticities ``c1, c2, c3`` (2,) each: inside their triangle, boundary
    included. Returns bool (...,)."""
    tri = np.stack([np.asarray(c, dtype=np.float64) for c in (c1, c2, c3)])
    if tri.shape != (3, 2):
        raise ValueError("mix_triangle_contains: c1, c2, c3 must each have shape (2,)")
    return in_gamut(xy, tri)


# ---------------------------------------------------------------- gamut mapping

def gamut_map(rgb, method: str = "clip") -> np.ndarray:
    """Bring scene-linear Rec.709 RGB (..., 3) into the displayable cube [0, 1]^3.

    method:
      'clip'        clamp each channel to [0, 1] independently. Keeps in-range
                    channels, but shifts hue where one channel is cut.
      'desaturate'  move the colour on the straight line toward the grey of equal
                    luminance ``(Y, Y, Y)`` (in xy: toward the D65 white point, Y
                    unchanged) just far enough for every channel to lie in [0, 1]:
                    ``rgb' = Y + t (rgb - Y)`` with the largest ``t`` in [0, 1].
                    Keeps hue and luminance; colours already in [0, 1] are
                    unchanged. When Y itself is outside [0, 1] the grey is clamped
                    first (Y > 1 ends as white, Y < 0 as black).
    NaN becomes 0 and infinities clamp. float32 in -> float32 out.
    """
    a, dt = color._as_colour(rgb, "rgb", 3, "gamut_map")
    a = np.nan_to_num(a, nan=0.0, posinf=1e300, neginf=-1e300)
    if method == "clip":
        out = np.clip(a, 0.0, 1.0)
    elif method == "desaturate":
        grey = np.clip(a @ color.LUMINANCE_WEIGHTS, 0.0, 1.0)[..., None]
        d = a - grey
        with np.errstate(divide="ignore", invalid="ignore"):
            t_hi = np.where(a > 1.0, (1.0 - grey) / d, np.inf)    # d > 0 there
            t_lo = np.where(a < 0.0, grey / -d, np.inf)           # d < 0 there
        t = np.clip(np.minimum(t_hi, t_lo).min(axis=-1, keepdims=True), 0.0, 1.0)
        # t = 1 returns the input bit for bit (grey + (a - grey) may round); the clip
        # only absorbs rounding of the moved colours.
        out = np.clip(np.where(t >= 1.0, a, grey + t * d), 0.0, 1.0)
    else:
        raise ValueError(f"gamut_map: method must be 'clip' or 'desaturate', got {method!r}")
    return out.astype(dt, copy=False)


# ---------------------------------------------------------------- plot

def plot_chromaticity(image_linear_rgb, out_png, title: str | None = None,
                      max_points: int = 50000) -> dict:
    """Write a CIE 1931 xy diagram of an image's colours to ``out_png``.

    image_linear_rgb : (H, W, 3) or (H, W, 4) scene-linear Rec.709 (alpha, if
        any, drops fully transparent pixels).
    Draws the spectral locus with some wavelengths labelled, the purple line,
    the sRGB triangle and the D65 white point, and scatters up to ``max_points``
    pixels (a fixed-seed subsample, so the plot is reproducible) at their
    chromaticities in their own colour (sRGB-encoded, clipped). Black and
    non-finite pixels have no chromaticity and are left out.
    Returns ``{'pixels': N with a chromaticity, 'plotted': n,
    'fraction_outside': share of the N outside the sRGB triangle}``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    img = np.asarray(image_linear_rgb)
    if img.ndim != 3 or img.shape[-1] not in (3, 4):
        raise ValueError(
            f"plot_chromaticity: image_linear_rgb must have shape (H, W, 3) or (H, W, 4), got {img.shape}")
    px = img.reshape(-1, img.shape[-1]).astype(np.float64)
    rgb = px[:, :3]
    keep = np.all(np.isfinite(rgb), axis=-1)
    if px.shape[1] == 4:
        keep &= px[:, 3] > 0.0
    rgb = rgb[keep]
    xyz = color.linear_rgb_to_xyz(rgb)
    has_xy = xyz.sum(axis=-1) > 0.0
    rgb, xy = rgb[has_xy], color.xyz_to_xyY(xyz[has_xy])[:, :2]
    n_px = len(xy)
    outside = ~in_gamut(xy) if n_px else np.zeros(0, bool)
    frac = float(outside.mean()) if n_px else 0.0
    if n_px > max_points:
        pick = np.sort(np.random.default_rng(0).choice(n_px, int(max_points), replace=False))
        rgb, xy = rgb[pick], xy[pick]

    fig = Figure(figsize=(7.0, 8.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    wl, locus = spectral_locus()
    ax.fill(locus[:, 0], locus[:, 1], color="0.95", zorder=0)
    ax.plot(locus[:, 0], locus[:, 1], "k-", lw=1.2, zorder=4, label="spectral locus (CIE 1931 2°)")
    ax.plot(locus[[0, -1], 0], locus[[0, -1], 1], "--", color="purple", lw=1.0, label="purple line")
    _, lab_xy = spectral_locus(_LABELLED_NM)
    for nm, (x, y) in zip(_LABELLED_NM, lab_xy):
        out_dir = np.array([x, y]) - D65_WHITE
        out_dir /= np.linalg.norm(out_dir)
        ax.plot([x], [y], "k.", ms=3)
        ax.annotate(f"{nm}", (x, y), xytext=tuple(14 * out_dir), textcoords="offset points",
                    ha="center", va="center", fontsize=7, zorder=5)
    tri = np.vstack([SRGB_PRIMARIES, SRGB_PRIMARIES[:1]])
    ax.plot(tri[:, 0], tri[:, 1], "-", color="0.3", lw=1.0, label="sRGB / Rec.709 gamut")
    if len(xy):
        colours = color.srgb_encode(np.clip(rgb, 0.0, 1.0))
        ax.scatter(xy[:, 0], xy[:, 1], c=colours, s=4, marker="o", linewidths=0, zorder=3,
                   label=f"pixels ({len(xy)} of {n_px} shown): {frac:.2%} outside sRGB")
    else:
        ax.plot([], [], " ", label="no pixel has a chromaticity (all black or transparent)")
    ax.plot([D65_WHITE[0]], [D65_WHITE[1]], "k+", ms=10, mew=1.5, zorder=4, label="D65 white")
    ax.set_xlim(-0.05, 0.8)
    ax.set_ylim(-0.05, 0.9)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.set_title(title or "CIE 1931 xy chromaticity")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.95, bottom=0.17)
    from .imageio import atomic_path
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png")
    return {"pixels": n_px, "plotted": int(len(xy)), "fraction_outside": frac}


# ---------------------------------------------------------------- image input

def _read_exr(path: Path) -> np.ndarray:
    import OpenEXR

    try:
        channels = OpenEXR.File(str(path)).channels()
    except RuntimeError as e:                    # OpenEXR reports every failure so
        raise ValueError(f"not a readable OpenEXR file ({e})") from None
    px = {k: np.asarray(v.pixels) for k, v in channels.items()}
    for key in ("RGBA", "RGB"):                  # interleaved by the reader
        if key in px:
            return px[key].astype(np.float32)
    if all(k in px for k in "RGB"):
        keys = ["R", "G", "B"] + (["A"] if "A" in px else [])
        return np.stack([px[k] for k in keys], axis=-1).astype(np.float32)
    # Multilayer files (Blender's "ViewLayer.Combined") come grouped per layer.
    layers = sorted((k for k, v in px.items() if v.ndim == 3 and v.shape[-1] in (3, 4)),
                    key=lambda k: (not k.endswith("Combined"), k))
    if layers:
        return px[layers[0]].astype(np.float32)
    if "Y" in px:                                # luminance-only image
        return np.repeat(px["Y"][..., None], 3, axis=-1).astype(np.float32)
    raise ValueError(f"no RGB channels in EXR (channels: {sorted(px)})")


def _read_pillow(path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            has_alpha = im.mode in ("RGBA", "LA", "PA") or "transparency" in im.info
            a = np.asarray(im.convert("RGBA" if has_alpha else "RGB"), dtype=np.float64) / 255.0
    except UnidentifiedImageError:
        raise ValueError("not an image Pillow can read") from None
    a[..., :3] = color.srgb_decode(a[..., :3])   # 8-bit files are sRGB-encoded
    return a.astype(np.float32)


def read_image_linear(path) -> np.ndarray:
    """Read an image as scene-linear RGB(A), (H, W, 3 or 4) float32, top row first.

    ``.exr``: pixel values as stored (already linear), via the OpenEXR package;
    RGBA / RGB / separate R, G, B channels, or the first (preferably 'Combined')
    layer of a multilayer file. Anything else: Pillow, 8-bit sRGB decoded to linear.
    Raises FileNotFoundError or ValueError with the reason.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no such file: {p}")
    if p.suffix.lower() == ".exr":
        return _read_exr(p)
    return _read_pillow(p)


# ---------------------------------------------------------------- CLI

def main(argv: list[str] | None = None) -> int:
    """``illum gamut IMAGE [-o OUT.png] [--title T] [--max-points N]``.

    Writes the chromaticity plot of IMAGE (default ``<IMAGE stem>_gamut.png``
    beside it) and prints where it went and the share outside sRGB.
    Returns 0 on success, 1 when the image cannot be read or the plot not
    written (with a message naming the path on stderr), 2 on bad arguments.
    """
    ap = argparse.ArgumentParser(prog="illum gamut",
                                 description="Plot an image's colours on the CIE 1931 xy diagram.")
    ap.add_argument("image", help="EXR (linear) or PNG/JPEG (sRGB) image")
    ap.add_argument("-o", "--output", help="output PNG (default: IMAGE stem + '_gamut.png')")
    ap.add_argument("--title", default=None, help="plot title (default: the image's file name)")
    ap.add_argument("--max-points", type=int, default=50000, help="pixels scattered at most")
    try:
        args = ap.parse_args(sys.argv[1:] if argv is None else list(argv))
    except SystemExit as e:                      # --help or a usage error: return, not exit
        return int(e.code or 0)
    image = Path(args.image)
    out = Path(args.output) if args.output else image.with_name(image.stem + "_gamut.png")
    try:
        img = read_image_linear(image)
    except FileNotFoundError:
        print(f"illum gamut: error: cannot read image '{image}': no such file", file=sys.stderr)
        return 1
    except (OSError, ValueError) as e:
        print(f"illum gamut: error: cannot read image '{image}': {e}", file=sys.stderr)
        return 1
    try:
        stats = plot_chromaticity(img, out, title=args.title or image.name,
                                  max_points=args.max_points)
    except (OSError, ValueError) as e:
        print(f"illum gamut: error: cannot write plot '{out}': {e}", file=sys.stderr)
        return 1
    print(f"wrote {out}: {stats['pixels']} pixels, "
          f"{stats['fraction_outside']:.2%} outside sRGB")
    return 0
