"""Image files -> ``texture.ImageSpec``: PNG (8 and 16 bit), other Pillow formats, OpenEXR.

What: ``load_image_file(path)`` reads a file into an ImageSpec with rows bottom-up
(row 0 is v = 0, as Blender stores pixels) and the dtype the file has: uint8,
uint16, float16 or float32 (texture.py's storage kinds).  No format is decoded
here by hand, each goes to a maintained library:

* 16-bit PNG (grey, grey+alpha, RGB, RGBA, interlaced or not): pypng (``png``),
  because Pillow reduces 16-bit colour PNGs to 8 bits.  Values are the file's
  (sBIT is not applied, as libpng does not by default); a tRNS chunk is ignored.
* every other raster format Pillow opens (8-bit PNG, JPEG, TIFF, ...): Pillow.
* ``.exr``: OpenEXR (R, G, B[, A], Y[, A], or the first layer.R/.G/.B).

The readers are imported when a file is read, so importing this module (and
texture.py, which re-exports ``load_image_file``) needs none of them.  ImageSpec
is imported inside the functions too: texture.py imports this module at its end.
"""
from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .texture import ImageSpec


def _missing(name, path, why) -> ImageSpec:
    from .texture import ImageSpec
    spec = ImageSpec(name, None, source=str(path), missing=True)
    spec.warnings.append(f"image {name!r}: cannot read {path}: {why}; renders magenta")
    return spec


def load_image_file(path, colorspace=None, alpha_mode="STRAIGHT", name=None) -> ImageSpec:
    """Read a PNG (8/16 bit; other Pillow formats too) or EXR (half/float) into an ImageSpec.

    Rows come out bottom-up.  colorspace None: "sRGB" for 8/16-bit files, "Linear
    Rec.709" for EXR (Blender's defaults).  As Cycles' OIIO loader, what the file
    says decides association, not STRAIGHT/PREMUL: PNG alpha is straight, EXR
    alpha premultiplied (CHANNEL_PACKED and NONE are kept).  An unreadable or
    missing file gives ImageSpec(missing=True) with a warning naming the path.
    """
    from .texture import ImageSpec
    path = os.fspath(path)
    name = name or os.path.basename(path)
    if not os.path.isfile(path):
        return _missing(name, path, "no such file")
    exr = path.lower().endswith(".exr")
    try:
        pixels = _read_exr(path) if exr else _read_raster(path)
    except Exception as e:       # noqa: BLE001 — any reader failure is a missing image
        return _missing(name, path, f"{type(e).__name__}: {e}")
    pixels = np.ascontiguousarray(pixels[::-1])
    if colorspace is None:
        colorspace = "Linear Rec.709" if pixels.dtype.kind == "f" else "sRGB"
    if alpha_mode in ("STRAIGHT", "PREMUL"):
        alpha_mode = "PREMUL" if exr else "STRAIGHT"
    return ImageSpec(name, pixels, colorspace, alpha_mode, None, path)


def _read_exr(path):
    import OpenEXR
    with OpenEXR.File(path, separate_channels=True) as f:
        ch = {k: np.asarray(c.pixels) for k, c in f.channels().items()}
    for names in (("R", "G", "B", "A"), ("R", "G", "B"), ("Y", "A"), ("Y",)):
        if all(k in ch for k in names):
            break
    else:
        pre = sorted(k[:-1] for k in ch if k.endswith(".R") and k[:-1] + "G" in ch and k[:-1] + "B" in ch)
        if pre:
            names = tuple(pre[0] + c for c in "RGBA" if pre[0] + c in ch)
        elif len(ch) == 1:
            names = tuple(ch)
        else:
            raise ValueError(f"no R,G,B / Y channels (has {sorted(ch)[:8]})")
    planes = [ch[k] for k in names]
    dt = np.float16 if all(p.dtype == np.float16 for p in planes) else np.float32
    return np.stack([p.astype(dt, copy=False) for p in planes], axis=2)


def _read_raster(path):
    """(H, W, C) pixels, top row first: 16-bit PNGs through pypng, the rest through Pillow."""
    import png
    with open(path, "rb") as fh:
        reader = png.Reader(file=fh)
        try:
            reader.validate_signature()
        except (png.FormatError, EOFError):
            reader = None                # not a PNG: Pillow decides what it is
        if reader is not None:
            reader.process_chunk()       # IHDR (first by the spec); a broken one raises
            if getattr(reader, "bitdepth", None) == 16:
                return _read_png16(reader)
    return _read_pillow(path)


def _read_png16(reader):
    """A 16-bit PNG (any colour type, interlaced or not) -> (H, W, C) uint16, top row first."""
    width, height, values, info = reader.read_flat()     # array('H'), native byte order
    planes = info["planes"]
    if len(values) != height * width * planes:
        raise ValueError(f"PNG has {len(values)} values, IHDR says {height}x{width}x{planes}")
    return np.frombuffer(values, np.uint16).reshape(height, width, planes)


def _read_pillow(path):
    from PIL import Image
    with Image.open(path) as im:
        im.load()
        if im.mode in ("L", "LA", "RGB", "RGBA"):
            a = np.asarray(im)
        elif im.mode.startswith("I;16"):
            a = np.asarray(im).astype(np.uint16)
        elif im.mode == "I":
            a = np.clip(np.asarray(im), 0, 65535).astype(np.uint16)
        elif im.mode == "F":
            a = np.asarray(im, dtype=np.float32)
        else:
            alpha = im.mode in ("PA", "RGBa", "La") or "transparency" in im.info
            a = np.asarray(im.convert("RGBA" if alpha else "RGB"))
    return a if a.ndim == 3 else a[:, :, None]
