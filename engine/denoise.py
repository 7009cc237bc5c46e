"""Denoising with Intel Open Image Denoise (OIDN), through ``pyoidn``.

``denoise(image, albedo=None, normal=None, hdr=True)`` returns the denoised
image: OIDN's "RT" filter on the RGB channels, guided by the Denoising Albedo
and Denoising Normal passes when given (PATH writes them with Cycles'
definitions when ``options["denoising_passes"]`` is on); alpha and size are
kept.  ``pyoidn`` is an optional dependency (``pip install pyoidn``, or the
``denoise`` extra); without it ``denoise`` raises a ``DenoiseUnavailable``
(a RuntimeError) naming the install command, never an ImportError deep in a
render.  In Blender the add-on uses Blender's own OIDN (the compositor's
Denoise node) instead; this module never imports bpy.
"""
from __future__ import annotations

import time

import numpy as np

INSTALL = "pip install pyoidn"


class DenoiseUnavailable(RuntimeError):
    """pyoidn (Intel Open Image Denoise) is not installed."""


def available():
    """True when pyoidn can be imported."""
    try:
        import pyoidn  # noqa: F401
    except Exception:
        return False
    return True


def _oidn():
    try:
        import pyoidn
    except Exception as exc:      # ImportError, or a broken native library
        raise DenoiseUnavailable(
            f"denoising needs Intel Open Image Denoise through pyoidn, which could not be "
            f"imported ({exc}): {INSTALL}  (or pip install 'illum[denoise]')") from None
    return pyoidn


def _rgb(name, a, shape):
    a = np.asarray(a)
    if a.ndim != 3 or a.shape[:2] != shape or a.shape[2] < 3:
        raise ValueError(f"denoise: {name} has shape {a.shape}; expected ({shape[0]}, {shape[1]}, 3 or 4)")
    a = np.ascontiguousarray(a[..., :3], dtype=np.float32)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"denoise: {name} holds {int(np.sum(~np.isfinite(a)))} non-finite values")
    return a


def denoise(image, albedo=None, normal=None, hdr=True):
    """The denoised (H,W,C) float32 copy of ``image`` (C = 3 or 4; alpha is
    kept as it is).  ``albedo`` / ``normal``: (H,W,3) guides (a normal needs an
    albedo, as OIDN requires).  Raises ValueError on bad or non-finite input,
    DenoiseUnavailable when pyoidn is missing."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] not in (3, 4) or min(img.shape[:2]) == 0:
        raise ValueError(f"denoise: image has shape {img.shape}; expected (H, W, 3 or 4)")
    shape = img.shape[:2]
    color = _rgb("image", img, shape)
    if normal is not None and albedo is None:
        raise ValueError("denoise: a normal guide needs an albedo guide too (OIDN)")
    alb = None if albedo is None else np.clip(_rgb("albedo", albedo, shape), 0.0, 1.0)
    nrm = None if normal is None else np.clip(_rgb("normal", normal, shape), -1.0, 1.0)
    if hdr:
        color = np.maximum(color, 0.0)         # OIDN's HDR input is non-negative
    else:
        color = np.clip(color, 0.0, 1.0)
    pyoidn = _oidn()
    out = pyoidn.denoise(color, alb, nrm, hdr=bool(hdr))
    out = np.asarray(out, np.float32)
    if not np.all(np.isfinite(out)):          # never hand a NaN on
        raise RuntimeError("denoise: OIDN returned non-finite values")
    res = np.array(img, np.float32, copy=True)
    res[..., :3] = out
    return res


def denoise_output(out):
    """Denoise a RenderOutput in place, Cycles' way: the denoised image becomes
    ``out.image``, the raw one is kept as the "Noisy Image" pass, and
    ``out.stats["denoise"]`` records the guides used and the time taken."""
    p = out.passes
    alb, nrm = p.get("Denoising Albedo"), p.get("Denoising Normal")
    t0 = time.perf_counter()
    den = denoise(out.image, alb, nrm if alb is not None else None, hdr=True)
    dt = time.perf_counter() - t0
    p["Noisy Image"] = out.image
    out.image = den
    guides = [n for n, a in (("albedo", alb), ("normal", nrm)) if a is not None]
    out.stats["denoise"] = {"denoiser": "OIDN (pyoidn)", "guides": guides, "time": dt}
    out.stats.setdefault("timings", {})["denoise"] = dt
    return out
