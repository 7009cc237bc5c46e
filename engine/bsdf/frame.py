"""Shared helpers of the BSDFs: shading frame, Fresnel terms, luminance.

Every BSDF works in the local shading frame (n = +z).  ``wo`` points towards
the viewer (the previous vertex), ``wi`` towards the light (the next vertex);
both unit length.  Values ``f`` never include the cosine factor.
"""
import math

import numba as nb
from .._jit import INLINE

INV_PI = 1.0 / math.pi


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def make_frame(nx, ny, nz):
    """Orthonormal tangents (t, b) of unit n: Duff et al. 2017, "Building an
    Orthonormal Basis, Revisited" (JCGT 6(1)).  Returns tx..tz, bx..bz."""
    s = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (s + nz)
    b = nx * ny * a
    return 1.0 + s * nx * nx * a, s * b, -s * nx, b, s + ny * ny * a, -ny


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def tangent_frame(nx, ny, nz, ux, uy, uz):
    """Orthonormal tangents (t, b) of unit n with t along the part of u orthogonal to n
    (Cycles' make_orthonormals_tangent: b = normalize(n × u), t = b × n); u parallel
    to n or zero: ``make_frame``.  Returns tx..tz, bx..bz."""
    bx, by, bz = ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux
    ln = math.sqrt(bx * bx + by * by + bz * bz)
    if not ln > 1e-12:
        return make_frame(nx, ny, nz)
    bx, by, bz = bx / ln, by / ln, bz / ln
    return by * nz - bz * ny, bz * nx - bx * nz, bx * ny - by * nx, bx, by, bz


@nb.njit(cache=True, error_model="numpy")
def valid_specular_normal(gx, gy, gz, ix, iy, iz, nx, ny, nz):
    """A specular closure's normal n bent towards the geometric normal g just enough that the
    mirror direction of i (towards the viewer, i·g >= 0) about it rises at least
    t = min(0.9 i·g, 0.01) above the surface (what Cycles' ensure_valid_specular_reflection
    does): n unchanged where its reflection is already that high.  In the plane of g and n,
    n' = (sqrt(1 − z²), z) with 2 (n'·i) z − i·g = t, a quadratic in z² whose one valid root
    depends on the sign of i's component along that plane's x axis."""
    d = nx * ix + ny * iy + nz * iz
    rx, ry, rz = 2.0 * d * nx - ix, 2.0 * d * ny - iy, 2.0 * d * nz - iz
    i_z = ix * gx + iy * gy + iz * gz
    t = min(0.9 * i_z, 0.01)
    if rx * gx + ry * gy + rz * gz >= t:
        return nx, ny, nz
    k = nx * gx + ny * gy + nz * gz
    xx, xy, xz = nx - k * gx, ny - k * gy, nz - k * gz
    ln = math.sqrt(xx * xx + xy * xy + xz * xz)
    if ln > 0.0:
        xx, xy, xz = xx / ln, xy / ln, xz / ln
    else:
        xx, xy, xz = nx, ny, nz
    i_x = ix * xx + iy * xy + iz * xz
    a = i_x * i_x + i_z * i_z
    if a <= 0.0:
        return nx, ny, nz
    b = 2.0 * (a + i_z * t)
    c = (t + i_z) * (t + i_z)
    disc = math.sqrt(max(b * b - 4.0 * a * c, 0.0))
    z2 = 0.25 * (b + disc) / a if i_x < 0.0 else 0.25 * (b - disc) / a
    z = math.sqrt(min(max(z2, 0.0), 1.0))
    x = math.sqrt(max(1.0 - z2, 0.0))
    return x * xx + z * gx, x * xy + z * gy, x * xz + z * gz


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def luminance(r, g, b):
    """Rec.709 luminance (Cycles' default for the linear scene space)."""
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def fresnel_dielectric(cos_i, eta):
    """Unpolarised Fresnel reflectance of a smooth dielectric interface.

    cos_i: cosine between the incident direction and the normal on the side
    of the incident medium (negative: arriving from the other side, then eta
    is inverted).  eta = n_transmitted / n_incident for cos_i > 0.
    Returns 1 under total internal reflection."""
    if cos_i < 0.0:
        eta = 1.0 / eta
        cos_i = -cos_i
    if cos_i > 1.0:
        cos_i = 1.0
    sin2_t = (1.0 - cos_i * cos_i) / (eta * eta)
    if sin2_t >= 1.0:
        return 1.0
    cos_t = math.sqrt(1.0 - sin2_t)
    r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return 0.5 * (r_par * r_par + r_perp * r_perp)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def schlick_weight(cos_i):
    """(1 − cos)^5 of Schlick's approximation."""
    m = 1.0 - cos_i
    if m < 0.0:
        m = 0.0
    if m > 1.0:
        m = 1.0
    m2 = m * m
    return m2 * m2 * m


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def refract(wox, woy, woz, hx, hy, hz, eta):
    """Refract wo about the (micro)normal h (on wo's side, wo·h > 0) into a
    medium of relative index eta.  Returns (ok, wix, wiy, wiz); ok False under
    total internal reflection."""
    c = wox * hx + woy * hy + woz * hz
    sin2_t = max(0.0, 1.0 - c * c) / (eta * eta)
    if sin2_t >= 1.0:
        return False, 0.0, 0.0, 0.0
    cos_t = math.sqrt(1.0 - sin2_t)
    k = c / eta - cos_t
    return True, -wox / eta + k * hx, -woy / eta + k * hy, -woz / eta + k * hz
