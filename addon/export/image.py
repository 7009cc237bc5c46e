"""Blender images → ``engine.shader.texture.ImageSpec`` rows (the scene's image list).

One row per (image, sequence frame); an image used by several nodes is read
once.  Rows bottom-up as Blender stores them.  Like Cycles (blender/image.cpp
"builtin" images versus OIIO files) two sources of pixels:

* Blender's own decoded buffer (``image.pixels``, ``foreach_get`` into a
  preallocated float32 array) for 8-bit images, EXR / HDR, packed, generated
  and unsaved (dirty) images.  What it holds (checked with bpy 5.0.1):
  - 8-bit (``is_float`` False): the file's bytes / 255, not converted from
    their colour space, straight alpha (Blender un-premultiplies a PREMUL
    8-bit file; alpha mode NONE sets alpha 1).  Stored as uint8, exact
    (round(x · 255)); ``colorspace`` the image's, ``alpha_mode`` 'STRAIGHT'
    for STRAIGHT and PREMUL images, else the image's — the bytes OIIO reads.
  - float: already scene-linear Rec.709 with premultiplied alpha (Blender
    converts at load), except data colour spaces (Non-Color), which stay raw.
    Stored as float32 (float16 with ``ImageTable(half_float=True)`` for
    ``use_half_precision`` images: Blender reports that flag True even for
    32-bit EXRs, so it is off by default to keep float files exact);
    ``colorspace`` :data:`LINEAR` ('Linear Rec.709'; 'Linear' in Blender 3.x)
    or the data space's name, ``alpha_mode`` 'PREMUL' when Blender
    premultiplied (STRAIGHT / PREMUL images), else the image's.  EXR file
    values come out exact.
* 16-bit PNG files on disk: read as the file's uint16 values by
  ``engine.shader.imagefile.load_image_file`` (pypng), sRGB-encoded, straight
  alpha, as Cycles' OIIO loader stores them (it interpolates encoded values
  and associates alpha in them).  Where that reader is unavailable (Blender
  3.4's Python) Blender's float buffer is used.
* EXR files on disk, and 8-bit files whose alpha mode is PREMUL: read by the
  same engine reader, as OIIO gives them to Cycles: an EXR's values as in the
  file (premultiplied by the format, even for a STRAIGHT image, which Blender's
  buffer would premultiply again), a PNG's bytes as in the file (straight by
  the format; Blender's buffer un-premultiplies a PREMUL image's bytes).

So ``colorspace`` / ``alpha_mode`` always describe the stored pixels.  A colour
space other than sRGB / linear / data gets its matrix (+ transfer) measured from
Blender's OCIO config (colorspace.py) as ``colorspace_matrix`` /
``colorspace_transfer``: the engine converts the texels as Cycles does; a space
that is not a matrix has none and is read as Linear with a warning.  (UDIM tiles
of mixed storage are unified to linear float first: only sRGB is decoded there.)

Sources: FILE (relative ``//`` paths and packed files: Blender resolves and
loads them itself), GENERATED (pixels as they are), SEQUENCE (the frame's
file, Blender's frame rule ``BKE_image_user_frame_get``), TILED (UDIM: each
tile from its own file or packed tile into ``tiles``; a tile that cannot be
read is left out and renders magenta; tiles of mixed storage are converted to
float32 linear premultiplied RGBA).  MOVIE and render results are not read.
A missing or unreadable image becomes a ``missing=True`` row whose pixels are
one magenta texel (1, 0, 1, 1) and ONE warning per image:
``"<where>: image 'I' (path) could not be read: rendering magenta as Cycles"``.
"""
import os
import re
import tempfile
from dataclasses import dataclass

import bpy
import numpy as np

MAGENTA = np.array([[[1.0, 0.0, 1.0, 1.0]]], np.float32)   # Cycles' TEX_IMAGE_MISSING_R/G/B/A


def _linear_name():
    items = bpy.types.ColorManagedInputColorspaceSettings.bl_rna.properties["name"].enum_items
    names = {i.identifier for i in items}
    return "Linear Rec.709" if "Linear Rec.709" in names or "Linear" not in names else "Linear"


LINEAR = _linear_name()


@dataclass
class _Row:
    """The fields of engine.shader.texture.ImageSpec (built in ImageTable.specs)."""
    name: str
    pixels: np.ndarray
    colorspace: str
    alpha_mode: str
    tiles: dict | None
    source: str
    missing: bool
    colorspace_matrix: object = None        # (3, 3) for a matrix colour space (colorspace.py)
    colorspace_transfer: str = "linear"


# ------------------------------------------------------------ pixels
def float_to_uint8(buf):
    """round(buf · 255) as uint8 (engine.shader.texture.float_to_uint8: one numba pass)."""
    from .. import _vendor
    _vendor.load_engine()
    from importlib import import_module
    return import_module("engine.shader.texture").float_to_uint8(buf)


_DATA_NAMES = {"Non-Color", "Raw", "Generic Data"}


def _is_data(image):
    cs = image.colorspace_settings
    return bool(getattr(cs, "is_data", cs.name in _DATA_NAMES))


class Scratch:
    """A reusable float32 buffer for byte images (saves first-touch page faults)."""

    def __init__(self):
        self.buf = np.empty(0, np.float32)

    def get(self, n):
        if self.buf.size < n:
            self.buf = np.empty(n, np.float32)
        return self.buf[:n]


def read_pixels(image, half_float=False, scratch=None):
    """(pixels (H, W, C), colorspace, alpha_mode) of a loaded image, or None without data.

    ``image.size`` loads the buffer on first access; 0×0 means no data.
    scratch: a ``Scratch`` that byte images are read through (else a new array).
    """
    try:
        w, h = image.size
        c = image.channels
    except (RuntimeError, ReferenceError):
        return None
    if w <= 0 or h <= 0 or c <= 0 or not image.has_data:
        return None
    n = w * h * c
    buf = scratch.get(n) if scratch is not None and not image.is_float else np.empty(n, np.float32)
    try:
        image.pixels.foreach_get(buf)
    except (RuntimeError, TypeError, ValueError):
        return None
    am = image.alpha_mode
    if not image.is_float:
        px = float_to_uint8(buf).reshape(h, w, c)
        return px, image.colorspace_settings.name, ("STRAIGHT" if am == "PREMUL" else am)
    px = buf.reshape(h, w, c)
    if half_float and getattr(image, "use_half_precision", False):
        px = px.astype(np.float16)
    if _is_data(image):
        return px, image.colorspace_settings.name, am
    return px, LINEAR, ("PREMUL" if am in ("STRAIGHT", "PREMUL") else am)


def is_png16(path):
    """True for a PNG file of 16 bits per channel (its IHDR bit depth)."""
    try:
        with open(path, "rb") as f:
            head = f.read(25)
    except OSError:
        return False
    return len(head) == 25 and head[:8] == b"\x89PNG\r\n\x1a\n" and head[24] == 16


def _read_with_engine(path, like, dtype):
    """(pixels as in the file, colorspace, alpha_mode) by the engine's file reader when it
    stores them as ``dtype``, else None (no reader, e.g. no pypng: Blender's buffer instead).

    uint16: 16-bit PNGs as Cycles' OIIO stores them.  uint8: for a PREMUL 8-bit image
    Blender un-premultiplies the file's bytes (lossy); OIIO reads the bytes themselves."""
    try:
        from .. import _vendor
        _vendor.load_engine()
        from importlib import import_module
        load = import_module("engine.shader.imagefile").load_image_file
    except (ImportError, AttributeError):
        return None
    spec = load(path, colorspace=like.colorspace_settings.name, alpha_mode=like.alpha_mode,
                name=like.name)
    if spec.missing or spec.pixels is None or spec.pixels.dtype != dtype:
        return None
    return spec.pixels, spec.colorspace, spec.alpha_mode


def is_exr(path):
    """True for an OpenEXR file (its magic number)."""
    try:
        with open(path, "rb") as f:
            return f.read(4) == b"\x76\x2f\x31\x01"
    except OSError:
        return False


def _read_exr(path, like):
    """(float pixels as in the file, colorspace, alpha_mode) by the engine's reader, or None.

    Cycles reads EXR files with OIIO: the file's values, premultiplied as the format
    defines them, whatever the image's alpha mode says (STRAIGHT included), where
    Blender's own float buffer would premultiply a STRAIGHT image once more."""
    try:
        from .. import _vendor
        _vendor.load_engine()
        from importlib import import_module
        load = import_module("engine.shader.imagefile").load_image_file
    except (ImportError, AttributeError):
        return None
    spec = load(path, colorspace=like.colorspace_settings.name, alpha_mode=like.alpha_mode,
                name=like.name)
    if spec.missing or spec.pixels is None or spec.pixels.dtype.kind != "f":
        return None                                   # e.g. no OpenEXR module: Blender's buffer
    return spec.pixels, spec.colorspace, spec.alpha_mode


def _read_file(path, like, half_float, scratch=None):
    """Pixels of one file on disk, decoded with ``like``'s colour space and alpha mode."""
    if not path or not os.path.isfile(path):
        return None
    if is_png16(path):
        got = _read_with_engine(path, like, np.uint16)
        if got is not None:
            return got
    if is_exr(path):
        got = _read_exr(path, like)
        if got is not None:
            return got
    try:
        tmp = bpy.data.images.load(path, check_existing=False)
    except RuntimeError:
        return None
    try:
        tmp.colorspace_settings.name = like.colorspace_settings.name
        tmp.alpha_mode = like.alpha_mode
        return read_pixels(tmp, half_float, scratch)
    finally:
        bpy.data.images.remove(tmp)


def _read_bytes(data, suffix, like, half_float, scratch=None):
    """Pixels of a packed file's bytes (written to a temporary file Blender can load)."""
    fd, path = tempfile.mkstemp(suffix=suffix or ".img", prefix="illum_tile_")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        return _read_file(path, like, half_float, scratch)
    finally:
        os.unlink(path)


# ------------------------------------------------------------ frames and tiles
def sequence_frame(image_user, frame):
    """The image-sequence frame number Blender shows at scene frame ``frame``.

    Blender's ``BKE_image_user_frame_get``: duration, start, offset, cyclic.
    ``frame`` None → the image user's current frame as Blender last computed it.
    """
    if image_user is None:
        return int(frame) if frame is not None else 1
    if frame is None:
        return int(image_user.frame_current)
    n = int(image_user.frame_duration)
    if n == 0:
        return 0
    cfra = int(frame) - int(image_user.frame_start) + 1
    cyclic = bool(image_user.use_cyclic)
    if cyclic:
        cfra %= n
        if cfra == 0:
            cfra = n
    cfra = min(max(cfra, 0), n)
    if cyclic:
        cfra %= n
        if cfra == 0:
            cfra = n
    return cfra + int(image_user.frame_offset)


_DIGITS = re.compile(r"(\d+)(\D*)$")


def sequence_path(path, frame):
    """``path`` with its file name's last number replaced by ``frame`` (same zero padding)."""
    head, tail = os.path.split(path)
    m = _DIGITS.search(tail)
    if m is None:
        return path
    digits = m.group(1)
    return os.path.join(head, tail[:m.start(1)] + str(frame).zfill(len(digits)) + m.group(2))


def tile_path(path, number):
    """A UDIM file path for tile ``number`` (<UDIM>, <UVTILE> or a 1001-style number)."""
    if "<UDIM>" in path:
        return path.replace("<UDIM>", str(number))
    if "<UVTILE>" in path:
        u, v = (number - 1001) % 10 + 1, (number - 1001) // 10 + 1
        return path.replace("<UVTILE>", f"u{u}_v{v}")
    return sequence_path(path, number)


def _abspath(image, path):
    return os.path.normpath(bpy.path.abspath(path, library=image.library))


# ------------------------------------------------------------ the table
class ImageTable:
    """The images a scene's materials use; ``index`` → row id, ``specs`` → ImageSpec list.

    warnings: list the 'could not be read' messages are appended to.
    half_float: store float images flagged use_half_precision as float16.
    """

    def __init__(self, warnings=None, half_float=False):
        self.warnings = warnings if warnings is not None else []
        self.half_float = half_float
        self.rows = []
        self._ids = {}
        self._scratch = Scratch()

    def index(self, image, image_user=None, frame=None, where=""):
        """Row id of ``image`` (a bpy Image; None → -1) at scene frame ``frame``.

        image_user: the node's ``image_user`` (sequence frame rule); where: the
        warning's prefix, e.g. "material 'M': node 'Image Texture'".
        """
        if image is None:
            return -1
        image = getattr(image, "original", None) or image
        fnum = sequence_frame(image_user, frame) if image.source == "SEQUENCE" else None
        key = (image.name_full, fnum)
        if key not in self._ids:
            self._ids[key] = len(self.rows)
            self.rows.append(self._with_transform(self._read(image, fnum, where)))
        return self._ids[key]

    def specs(self):
        """The rows as ``engine.shader.texture.ImageSpec`` (the local record if absent)."""
        cls = _image_spec_class()
        self._scratch = Scratch()                 # let the byte-image read buffer go
        return [cls(**vars(r)) for r in self.rows]

    @staticmethod
    def _with_transform(row):
        """``row`` with the matrix (+ transfer) of its colour space when it is neither
        sRGB, linear nor data and Blender's OCIO config makes it one (colorspace.py)."""
        if row.missing or row.colorspace in _DATA_NAMES:
            return row
        from .colorspace import colorspace_transform
        got = colorspace_transform(row.colorspace)
        if got is not None:
            row.colorspace_matrix, row.colorspace_transfer = got[0], got[1]
        return row

    # ---------------------------------------------------------------
    def _missing(self, image, path, where, name=None, source=None):
        pre = f"{where}: " if where else ""
        self.warnings.append(f"{pre}image '{image.name}' ({path}) could not be read: "
                             "rendering magenta as Cycles")
        return _Row(name or image.name, MAGENTA.copy(), LINEAR, "STRAIGHT", None,
                    source or image.source, True)

    def _read(self, image, fnum, where):
        src = image.source
        if src == "TILED":
            return self._read_tiled(image, where)
        if src == "SEQUENCE":
            path = _abspath(image, sequence_path(image.filepath, fnum))
            got = _read_file(path, image, self.half_float, self._scratch)
            name = f"{image.name}#{fnum}"
            if got is None:
                return self._missing(image, path, where, name=name)
            return _Row(name, got[0], got[1], got[2], None, src, False)
        if src in ("MOVIE", "VIEWER"):
            return self._missing(image, f"{src.lower()} images are not supported", where)
        path = _abspath(image, image.filepath) if image.filepath else ""
        got = None
        if src == "FILE" and image.packed_file is None and not image.is_dirty:
            if image.is_float and is_png16(path):
                got = _read_with_engine(path, image, np.uint16)        # Cycles reads such files with OIIO
            elif image.is_float and is_exr(path):
                got = _read_exr(path, image)
            elif not image.is_float and image.alpha_mode == "PREMUL":
                got = _read_with_engine(path, image, np.uint8)
        if got is None:
            got = read_pixels(image, self.half_float, self._scratch)
        if got is None:
            return self._missing(image, path or ("packed" if image.packed_file else src.lower()),
                                 where)
        return _Row(image.name, got[0], got[1], got[2], None, src, False)

    def _read_tiled(self, image, where):
        packed = {getattr(p, "tile_number", 0): p for p in getattr(image, "packed_files", ())}
        raw = image.filepath_raw or image.filepath
        suffix = os.path.splitext(raw)[1]
        got = {}
        for t in image.tiles:
            n = int(t.number)
            px = None
            if n in packed and packed[n].packed_file is not None:
                px = _read_bytes(packed[n].packed_file.data, suffix, image,
                                 self.half_float, self._scratch)
            if px is None and raw:
                px = _read_file(_abspath(image, tile_path(raw, n)), image, self.half_float,
                                self._scratch)
            if px is None and not raw:        # generated tiles: Blender's buffer, first tile only
                px = (read_pixels(image, self.half_float, self._scratch)
                      if n == image.tiles[0].number else None)
            if px is None:
                self._missing(image, _abspath(image, tile_path(raw, n)) if raw else f"tile {n}",
                              where)
                continue
            got[n] = px
        if not got:
            return _Row(image.name, MAGENTA.copy(), LINEAR, "STRAIGHT", None, "TILED", True)
        tiles, cs, am = unify_tiles(got)
        return _Row(image.name, tiles[min(tiles)], cs, am, tiles, "TILED", False)


def linear_premultiplied(px, colorspace, alpha_mode):
    """(H, W, 4) float32 linear premultiplied pixels of stored ``px`` (mixed UDIM tiles)."""
    f = px.astype(np.float32)
    if px.dtype == np.uint8:
        f /= 255.0
    elif px.dtype == np.uint16:
        f /= 65535.0
    c = f.shape[2]
    if c < 3:
        f = np.concatenate([np.repeat(f[..., :1], 3, axis=2), f[..., 1:]], axis=2)
    if f.shape[2] == 3:
        f = np.concatenate([f, np.ones(f.shape[:2] + (1,), np.float32)], axis=2)
    if colorspace == "sRGB":
        rgb = f[..., :3]
        f[..., :3] = np.where(rgb <= 0.04045, rgb / 12.92, ((np.maximum(rgb, 0) + 0.055) / 1.055)
                              ** 2.4)
    if alpha_mode == "STRAIGHT" and colorspace not in _DATA_NAMES:
        f[..., :3] *= f[..., 3:]
    return f


def unify_tiles(got):
    """{tile: (pixels, colorspace, alpha_mode)} → (tiles, colorspace, alpha_mode), one storage."""
    kinds = {(p.dtype.str, p.shape[2], cs, am) for p, cs, am in got.values()}
    if len(kinds) == 1:
        _, _, cs, am = kinds.pop()
        return {n: p for n, (p, _, _) in got.items()}, cs, am
    return ({n: linear_premultiplied(p, cs, am) for n, (p, cs, am) in got.items()},
            LINEAR, "PREMUL")


def _image_spec_class():
    try:
        from .. import _vendor
        _vendor.load_engine()
        from importlib import import_module
        return import_module("engine.shader.texture").ImageSpec
    except (ImportError, AttributeError):
        return _Row
