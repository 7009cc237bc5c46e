"""Image files through maintained libraries: OpenEXR (linear, 32-bit float,
with passes as extra channel layers) and Pillow (8-bit sRGB PNG).

Arrays are (H,W,C) float32, top row first.
"""
from __future__ import annotations

import os

import numpy as np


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
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))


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
    Image.fromarray(arr, "RGBA" if arr.shape[2] == 4 else "RGB").save(str(path))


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
