"""Affine transforms as the kernels keep them: one (24,) float64 row per object.

Row layout (shared by moving objects, engine/motion.py, and instances,
engine/accel/instance.py): [0:12] the 3×4 object-to-world matrix, row-major;
[12:24] its inverse.  A ray enters an object's frame through the inverse
(origin and direction; the direction is NOT renormalised, so the hit distance
t is the same in both frames); hit points leave through the matrix and
normals through its inverse transpose.
"""
import math

import numba as nb
import numpy as np
from .._jit import INLINE


@nb.njit(cache=True, error_model="numpy")
def inverse_affine(a, out, o):
    """Inverse of the 3×4 affine a[0:12] into out[o:o+12] (identity if singular)."""
    m00, m01, m02, m03 = a[0], a[1], a[2], a[3]
    m10, m11, m12, m13 = a[4], a[5], a[6], a[7]
    m20, m21, m22, m23 = a[8], a[9], a[10], a[11]
    c00 = m11 * m22 - m12 * m21
    c01 = m12 * m20 - m10 * m22
    c02 = m10 * m21 - m11 * m20
    det = m00 * c00 + m01 * c01 + m02 * c02
    if abs(det) < 1e-300:
        for k in range(12):
            out[o + k] = 0.0
        out[o + 0] = 1.0
        out[o + 5] = 1.0
        out[o + 10] = 1.0
        return
    inv = 1.0 / det
    i00 = c00 * inv
    i01 = (m02 * m21 - m01 * m22) * inv
    i02 = (m01 * m12 - m02 * m11) * inv
    i10 = c01 * inv
    i11 = (m00 * m22 - m02 * m20) * inv
    i12 = (m02 * m10 - m00 * m12) * inv
    i20 = c02 * inv
    i21 = (m01 * m20 - m00 * m21) * inv
    i22 = (m00 * m11 - m01 * m10) * inv
    out[o + 0], out[o + 1], out[o + 2] = i00, i01, i02
    out[o + 4], out[o + 5], out[o + 6] = i10, i11, i12
    out[o + 8], out[o + 9], out[o + 10] = i20, i21, i22
    out[o + 3] = -(i00 * m03 + i01 * m13 + i02 * m23)
    out[o + 7] = -(i10 * m03 + i11 * m13 + i12 * m23)
    out[o + 11] = -(i20 * m03 + i21 * m13 + i22 * m23)


def pack_affine(matrices):
    """(N,4,4) object-to-world matrices → (max(N,1), 24) rows (module doc).

    The inverse is numpy's (LU, float64) rather than the cofactor kernel, so
    badly scaled matrices keep full precision."""
    m = np.asarray(matrices, np.float64).reshape(-1, 4, 4)
    out = np.zeros((max(m.shape[0], 1), 24))
    out[:, [0, 5, 10, 12, 17, 22]] = 1.0
    if m.shape[0]:
        out[:m.shape[0], :12] = m[:, :3, :].reshape(-1, 12)
        out[:m.shape[0], 12:] = np.linalg.inv(m)[:, :3, :].reshape(-1, 12)
    return np.ascontiguousarray(out)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def xform_point(m, o, x, y, z):
    """Point through the 3×4 matrix at m[o:o+12] (o = 0: to world, 12: to object)."""
    return (m[o] * x + m[o + 1] * y + m[o + 2] * z + m[o + 3],
            m[o + 4] * x + m[o + 5] * y + m[o + 6] * z + m[o + 7],
            m[o + 8] * x + m[o + 9] * y + m[o + 10] * z + m[o + 11])


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def xform_vector(m, o, x, y, z):
    """Direction through the linear part of the matrix at m[o:o+12] (not renormalised)."""
    return (m[o] * x + m[o + 1] * y + m[o + 2] * z,
            m[o + 4] * x + m[o + 5] * y + m[o + 6] * z,
            m[o + 8] * x + m[o + 9] * y + m[o + 10] * z)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def xform_normal(m, x, y, z):
    """Normal to world: inverse transpose = transpose of the inverse (m[12:24]), renormalised."""
    nx = m[12] * x + m[16] * y + m[20] * z
    ny = m[13] * x + m[17] * y + m[21] * z
    nz = m[14] * x + m[18] * y + m[22] * z
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    if ln == 0.0:
        return x, y, z
    return nx / ln, ny / ln, nz / ln
