"""Motion blur: object transforms sampled over the shutter.

Shutter in frames relative to the current frame (shared/CYCLES.md):
``motion_blur_shutter`` s with position CENTER → [−s/2, s/2], START → [0, s],
END → [−s, 0].  The position is ``render.motion_blur_position`` (4.x/5.0) or
``scene.cycles.motion_blur_position`` (3.x).  Each object instance's world
matrix is sampled at K times by ``frame_set(frame, subframe)`` and stored as
the delta M(t) · M(frame)⁻¹ (so shutter sample k moves the frame-time
geometry).  Only rigid transforms move; deforming meshes are exported at the
frame (a warning says so when that is asked for).
"""
import math

import numpy as np

MOTION_SAMPLES = 3


def shutter_position(scene):
    pos = getattr(scene.render, "motion_blur_position", None)
    if pos is None:
        cy = getattr(scene, "cycles", None)
        pos = getattr(cy, "motion_blur_position", "CENTER") if cy is not None else "CENTER"
    return pos


def shutter_interval(scene):
    """(t0, t1) in frames relative to the frame."""
    s = float(scene.render.motion_blur_shutter)
    pos = shutter_position(scene)
    if pos == "START":
        return (0.0, s)
    if pos == "END":
        return (-s, 0.0)
    return (-0.5 * s, 0.5 * s)


def sample_times(scene, k=MOTION_SAMPLES):
    t0, t1 = shutter_interval(scene)
    if t1 <= t0:
        return np.zeros(1)
    return np.linspace(t0, t1, k)


def set_time(frame_set, frame, t):
    """Move to ``frame + t`` (t may be negative): frame_set(int frame, subframe in [0,1))."""
    f = frame + t
    fi = math.floor(f)
    frame_set(int(fi), float(f - fi))


def object_motion(keys, matrices_at, frame, times, frame_set):
    """(O,K,4,4) deltas for instance identities ``keys`` (their frame-time matrices given).

    ``matrices_at()`` → {identity: 4×4} for the depsgraph at the current time.
    Instances absent at a sample time keep the identity delta.
    """
    O, K = len(keys), len(times)
    base = {k: np.asarray(m, np.float64) for k, m in keys}
    out = np.broadcast_to(np.eye(4), (O, K, 4, 4)).copy()
    inv = {}
    for i, (k, m) in enumerate(keys):
        try:
            inv[k] = np.linalg.inv(base[k])
        except np.linalg.LinAlgError:
            inv[k] = None
    try:
        for j, t in enumerate(times):
            set_time(frame_set, frame, float(t))
            mats = matrices_at()
            for i, (k, _) in enumerate(keys):
                m = mats.get(k)
                if m is not None and inv[k] is not None:
                    out[i, j] = np.asarray(m, np.float64) @ inv[k]
    finally:
        frame_set(int(frame), 0.0)
    return out
