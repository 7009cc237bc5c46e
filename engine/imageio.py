"""Image files through maintained libraries: OpenEXR (linear, 32-bit float,
with passes as extra channel layers) and Pillow (8-bit sRGB PNG).

Arrays are (H,W,C) float32, top row first.

Every file is written atomically (``atomic_path``): into a temporary file in the target's
directory, flushed to disk, then renamed over the target — a render killed while writing
(kill -9, a second Ctrl-C), a full disk or a failing encoder leaves the previous file as it
was, and two renders writing the same name leave one whole file, never a mix.
"""
from __future__ import annotations

import contextlib
import os
import tempfile

import numpy as np

IMAGE_EXTENSIONS = (".exr", ".png")


def _umask():
    old = os.umask(0)
    os.umask(old)
    return old


@contextlib.contextmanager
def atomic_path(path):
    """Yields a temporary path beside ``path`` (same extension, so encoders pick the same
    format); when the block ends without an error the file is fsynced and renamed onto
    ``path`` (keeping an existing file's permissions); on any error it is removed and
    ``path`` is untouched."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    stem, ext = os.path.splitext(os.path.basename(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=f".part{ext}", dir=folder)
    os.close(fd)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        try:
            mode = os.stat(path).st_mode & 0o7777
        except OSError:
            mode = 0o666 & ~_umask()
        os.chmod(tmp, mode)
        os.replace(tmp, path)
        with contextlib.suppress(OSError):          # the rename itself, on disk
            dfd = os.open(folder, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise


def write_text(path, text):
    """Write a text file (JSON, CSV, HTML reports) atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)


def check_output(path, what="output", extensions=None):
    """Before any work: ``path`` can be written — its directory exists and is writable,
    it is not a directory, and its extension is one of ``extensions`` (when given).
    A ValueError names the path and what is wrong."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if extensions is not None and ext not in extensions:
        raise ValueError(f"{what} {path}: unsupported extension {ext!r} (use {' or '.join(extensions)})")
    if os.path.isdir(path):
        raise ValueError(f"{what} {path}: is a directory")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"{what} {path}: directory {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {path}: directory {folder} is not writable")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        # a read-only file in a writable directory would be replaced by the rename: refuse it
        raise ValueError(f"{what} {path}: the file is read-only")


def write_exr(path, image, passes=None):
    """Write linear RGBA (and passes: name -> (H,W,C)) as a 32-bit float EXR.

    Channel names follow Blender's multilayer habit: "R,G,B,A" for the
    combined image, "Depth.Z", "Normal.X/Y/Z", "<Pass>.R/G/B" for the rest.
    """
    import OpenEXR
    image = np.ascontiguousarray(image, dtype=np.float32)
    channels = {"RGBA": image if image.shape[2] == 4 else np.dstack([image, np.ones(image.shape[:2], np.float32)])}
    for name, buf in (passes or {}).items():
        buf = np.ascontiguousarray(buf, dtype=np.float32)
        c = buf.shape[2]
        if name == "Depth":
            channels["Depth.Z"] = buf[..., 0].copy()
            continue
        letters = "XYZ" if name == "Normal" else ("RGB" if c == 3 else "RGBA"[:c] if c <= 4 else None)
        if letters is None:
            for k in range(c):
                channels[f"{name}.{k}"] = buf[..., k].copy()
        else:
            for k in range(c):
                channels[f"{name}.{letters[k]}"] = buf[..., k].copy()
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_path(path) as tmp, OpenEXR.File(header, channels) as f:
        f.write(tmp)


def write_png(path, image, exposure=0.0):
    """Write an sRGB-encoded 8-bit PNG (values clipped to [0,1]; alpha kept)."""
    from PIL import Image
    from .color import srgb_encode
    img = np.asarray(image, dtype=np.float32)
    rgb = srgb_encode(np.clip(img[..., :3] * (2.0 ** exposure), 0.0, 1.0))
    out = [rgb]
    if img.shape[2] == 4:
        out.append(np.clip(img[..., 3:4], 0.0, 1.0))
    arr = np.clip(np.concatenate(out, axis=2) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    with atomic_path(path) as tmp:
        Image.fromarray(arr, "RGBA" if arr.shape[2] == 4 else "RGB").save(tmp, format="PNG")


def write_image(path, image, passes=None):
    """EXR (linear, with passes) or PNG (sRGB) by the file extension."""
    ext = os.path.splitext(str(path))[1].lower()
    if ext == ".exr":
        write_exr(path, image, passes)
    elif ext == ".png":
        write_png(path, image)
    else:
        raise ValueError(f"output {path}: unsupported extension {ext!r} (use .exr or .png)")


def read_exr(path):
    """(image (H,W,4) float32, {layer: (H,W,C)}) from an EXR written by write_exr or Blender."""
    import OpenEXR
    with OpenEXR.File(str(path), separate_channels=True) as f:
        ch = {k: np.asarray(v.pixels, dtype=np.float32) for k, v in f.channels().items()}
    def plane(names):
        return np.dstack([ch[n] for n in names]).astype(np.float32)
    if all(k in ch for k in "RGB"):
        rgb = plane("RGB")
        a = ch.get("A", np.ones(rgb.shape[:2], np.float32))
        image = np.dstack([rgb, a])
    else:   # Blender multilayer: ViewLayer.Combined.R ...
        pre = next((k[:-2] for k in ch if k.endswith("Combined.R")), None)
        if pre is None:
            raise ValueError(f"{path}: no R,G,B or Combined channels (has {sorted(ch)[:8]})")
        image = plane([pre + ".R", pre + ".G", pre + ".B", pre + ".A"])
    layers = {}
    for k in ch:
        if "." in k:
            layer, c = k.rsplit(".", 1)
            layers.setdefault(layer, []).append(c)
    passes = {layer: plane([f"{layer}.{c}" for c in sorted(cs)]) for layer, cs in layers.items()}
    return image, passes


def read_image(path):
    """Linear (H,W,4) float32 from an EXR (as stored) or PNG/JPEG (sRGB-decoded)."""
    ext = os.path.splitext(str(path))[1].lower()
    if not os.path.exists(str(path)):
        raise ValueError(f"image {path}: no such file")
    if ext == ".exr":
        return read_exr(path)[0]
    from PIL import Image
    from .color import srgb_decode
    arr = np.asarray(Image.open(str(path)).convert("RGBA"), dtype=np.float32) / 255.0
    arr[..., :3] = srgb_decode(arr[..., :3])
    return arr
