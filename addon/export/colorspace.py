"""Image colour spaces of Blender's OpenColorIO config as a matrix (+ transfer).

Cycles converts the texels of an image whose colour space is neither sRGB,
scene linear nor data to scene linear at load with OpenColorIO
(engine/shader/texture.py, module doc).  The engine does it with a 3x3 matrix
after an optional transfer function ("srgb", "gamma2.2", "gamma2.4"), which
covers the config's linear spaces (Linear Rec.2020, ACEScg, ACES2065-1, Linear
CIE-XYZ D65 / E, Linear DCI-P3 D65, Linear FilmLight E-Gamut) and the display
encodings built on them (Display P3, Rec.1886, Rec.2020).

Decision: the transform is *measured* from Blender's own OCIO config rather than
read from its YAML text: Blender's Python has no YAML library (no PyYAML in
Blender nor in the bpy wheel) and the config composes its transforms across
spaces and roles, which only OCIO itself resolves.  A probe OpenEXR file of known
linear values (the identity, random colours in [0, 1], values above 1 and
below 0) is loaded once per colour space with that space set: Blender converts
a float file to scene linear at load with the very processor Cycles uses.  The
matrix is fitted (least squares) after each candidate transfer; a candidate is
accepted when it reproduces every probe value within ``TOLERANCE``.  A space no
candidate fits (Filmic / AgX Log, ACEScc / ACEScct, PQ, HLG, the view
transforms) gets None: the engine reads it as Linear, warns and lists it in
``left_out``.  Results are cached per colour-space name for the session.
"""
import os
import tempfile

import bpy
import numpy as np

TOLERANCE = 2e-4             # OCIO's CPU power / curve evaluation is within ~5e-5 of exact
_BUILTIN = {"sRGB", "Non-Color", "Linear Rec.709", "Linear", "scene_linear", "Raw",
            "Generic Data", "Linear Rec.709 (sRGB)"}
_cache = {}


def _probe_values():
    rng = np.random.default_rng(7)
    return np.concatenate([np.eye(3), rng.uniform(0.0, 1.0, (16, 3)),
                           [[1.7, 0.4, 0.05], [3.0, 2.0, 1.2], [0.003, 0.001, 0.02],
                            [0.02, 0.03, 0.01]]]).astype(np.float32)


_probe_path = None


def _probe_file():
    """The probe EXR (scene-linear float32 values, alpha 1), written once per session."""
    global _probe_path
    if _probe_path is not None and os.path.isfile(_probe_path):
        return _probe_path
    vals = _probe_values()
    n = len(vals)
    img = bpy.data.images.new("illum_colorspace_probe", n, 1, alpha=True, float_buffer=True)
    try:
        px = np.ones((1, n, 4), np.float32)
        px[0, :, :3] = vals
        img.pixels.foreach_set(px.ravel())
        path = os.path.join(tempfile.mkdtemp(prefix="illum_ocio_"), "probe.exr")
        sc = bpy.context.scene
        s = sc.render.image_settings
        keep = (s.file_format, s.color_depth)
        try:
            s.file_format, s.color_depth = "OPEN_EXR", "32"
            img.save_render(path, scene=sc)      # save_render writes EXR as scene linear
        finally:
            s.file_format, s.color_depth = keep
    finally:
        bpy.data.images.remove(img)
    _probe_path = path
    return path


def _measure(name):
    """Blender's conversion of the probe values from colour space ``name``, or None."""
    path = _probe_file()
    ident = bpy.data.images.load(path, check_existing=False)
    try:
        ident.colorspace_settings.name = "Linear Rec.709" if _has("Linear Rec.709") else "Linear"
        n = ident.size[0]
        base = np.empty(n * 4, np.float32)
        ident.pixels.foreach_get(base)
        ident.colorspace_settings.name = name
        out = np.empty(n * 4, np.float32)
        ident.pixels.foreach_get(out)
    finally:
        bpy.data.images.remove(ident)
    return base.reshape(n, 4)[:, :3].astype(np.float64), out.reshape(n, 4)[:, :3].astype(np.float64)


def _has(name):
    items = bpy.types.ColorManagedInputColorspaceSettings.bl_rna.properties["name"].enum_items
    return name in {i.identifier for i in items}


def fit(values, converted, transfers=None):
    """(matrix (3, 3), transfer, worst residual) that best maps ``values`` (N, 3) to
    ``converted`` (N, 3) as converted = matrix @ decode(values), or None when no
    transfer reproduces them within TOLERANCE (relative above 1)."""
    from .. import _vendor
    _vendor.load_engine()
    from importlib import import_module
    tex = import_module("engine.shader.texture")
    best = None
    for t in transfers or tex.TRANSFERS:
        x = tex.decode_transfer(values, t)
        m, *_ = np.linalg.lstsq(x, converted, rcond=None)
        m = m.T
        err = np.abs(x @ m.T - converted) / np.maximum(1.0, np.abs(converted))
        worst = float(err.max())
        if np.all(np.isfinite(m)) and worst <= TOLERANCE and (best is None or worst < best[2]):
            best = (m, t, worst)
    return best


def colorspace_transform(name):
    """(matrix (3, 3) float64, transfer) of Blender colour space ``name`` to scene
    linear, or None: built in (sRGB, linear, data: the engine knows them) or not a
    matrix (a LUT / log / view space: read as Linear with a warning)."""
    if name in _BUILTIN:
        return None
    if name not in _cache:
        got = None
        if _has(name):
            try:
                values, converted = _measure(name)
            except (RuntimeError, ValueError, OSError):
                values = None
            if values is not None and np.all(np.isfinite(converted)):
                f = fit(values, converted)
                got = None if f is None else (f[0], f[1])
        _cache[name] = got
    return _cache[name]
