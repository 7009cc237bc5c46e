"""Image error metrics on linear values, and the error-against-time log.

* ``rmse`` — root mean squared error over pixels and RGB channels;
* ``relmse`` — relative MSE, mean((x − r)² / (r² + ε)), robust to bright
  pixels dominating (Rousselle et al. 2011's form, ε = 1e-2);
* ``flip`` — HDR-FLIP (Andersson et al. 2021), a perceptual difference for
  linear HDR images, from NVIDIA's maintained ``flip-evaluator`` package
  (optional: None where it is not installed);
* ``time_to_error`` — the time a log-log-interpolated error curve needs to
  reach a target error.
"""
from __future__ import annotations

import numpy as np


def _rgb(a):
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] < 3:
        raise ValueError(f"image: expected (H, W, 3 or 4), got {a.shape}")
    return a[..., :3]


def rmse(img, ref, mask=None) -> float:
    d = _rgb(img) - _rgb(ref)
    if mask is not None:
        d = d[mask]
    return float(np.sqrt(np.mean(d * d)))


def relmse(img, ref, eps=1e-2, mask=None) -> float:
    x, r = _rgb(img), _rgb(ref)
    e = (x - r) ** 2 / (r * r + eps)
    if mask is not None:
        e = e[mask]
    return float(np.mean(e))


def flip(img, ref):
    """Mean HDR-FLIP error (0 = identical), or None without flip-evaluator."""
    try:
        import flip_evaluator
    except ImportError:
        return None
    x = np.ascontiguousarray(np.clip(_rgb(img), 0, None), dtype=np.float32)
    r = np.ascontiguousarray(np.clip(_rgb(ref), 0, None), dtype=np.float32)
    if min(x.shape[:2]) < 8:
        return None          # FLIP's filters need a few pixels
    _, mean, _ = flip_evaluator.evaluate(r, x, "HDR")
    return float(mean)


def error_map(img, ref):
    """(H,W) per-pixel RMS error over RGB, for reports."""
    d = _rgb(img) - _rgb(ref)
    return np.sqrt(np.mean(d * d, axis=2))


def time_to_error(times, errors, target):
    """Seconds at which the error curve (times, errors) reaches ``target``,
    interpolated on log-log axes between the bracketing runs; None if never
    reached, extrapolation is not done."""
    t = np.asarray(times, np.float64)
    e = np.asarray(errors, np.float64)
    order = np.argsort(t)
    t, e = t[order], e[order]
    for i in range(len(t)):
        if e[i] <= target:
            if i == 0:
                return float(t[0])
            lt0, lt1 = np.log(t[i - 1]), np.log(t[i])
            le0, le1 = np.log(e[i - 1]), np.log(e[i])
            if le1 == le0:
                return float(t[i])
            f = (np.log(target) - le0) / (le1 - le0)
            return float(np.exp(lt0 + f * (lt1 - lt0)))
    return None
