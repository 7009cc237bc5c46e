"""Camera rays like Blender/Cycles: perspective, orthographic, thin lens.

The camera is packed into one float64 array (``pack_camera``) that njit
kernels read; ``camera_ray`` turns a raster position and a lens sample into a
world-space ray.  Conventions (shared/CYCLES.md, "Camera"):

* sensor fit AUTO: the larger image side spans ``sensor_width``; HORIZONTAL /
  VERTICAL: width spans sensor_width / height spans sensor_height.
  fov = 2 atan(0.5 * sensor / lens / aspect) as Cycles computes it.
* shift in units of the fitted image side (Cycles: viewplane offset
  2 * aspectratio * shift).
* depth of field: uniform disk of ``aperture_radius`` metres (regular polygon
  with ``aperture_blades`` > 2, rotated by ``aperture_rotation``), lens x
  divided by ``aperture_ratio``; the focus plane lies at ``focus_distance``
  along the view axis.
* raster x grows right from the left image edge, raster y grows DOWN from the
  top edge (images are stored top row first).
"""
import math

import numba as nb
import numpy as np

from .sampling import concentric_disk
from .scene import CAMERA_ORTHO, Camera
from ._jit import INLINE

# Layout of the packed camera array.
C_KIND = 0
C_MAT = 1            # 12 entries: 3x4 camera-to-world with unit axes, row-major
C_LEFT, C_RIGHT, C_BOTTOM, C_TOP = 13, 14, 15, 16   # view plane at z = -1 (persp) or metres (ortho)
C_APERTURE, C_FOCUS, C_BLADES, C_ROT, C_RATIO = 17, 18, 19, 20, 21
C_CLIP0, C_CLIP1 = 22, 23
C_WIDTH, C_HEIGHT = 24, 25
C_SHUTTER0, C_SHUTTER1 = 26, 27
C_SIZE = 28


def _fit(cam: Camera):
    """(horizontal, sensor, aspectratio) as Cycles' blender_camera_viewplane computes them."""
    xratio = cam.width * cam.pixel_aspect
    yratio = float(cam.height)
    if cam.sensor_fit == "AUTO":
        horizontal, sensor = xratio > yratio, cam.sensor_width
    elif cam.sensor_fit == "HORIZONTAL":
        horizontal, sensor = True, cam.sensor_width
    else:
        horizontal, sensor = False, cam.sensor_height
    aspect = xratio / yratio if horizontal else yratio / xratio
    return horizontal, sensor, aspect


def view_plane(cam: Camera):
    """(left, right, bottom, top) of the view plane, as Cycles' blender_camera_viewplane."""
    horizontal, sensor, aspect = _fit(cam)
    xaspect, yaspect = (aspect, 1.0) if horizontal else (1.0, aspect)
    if cam.kind == CAMERA_ORTHO:
        xaspect = xaspect * cam.ortho_scale / (aspect * 2.0)
        yaspect = yaspect * cam.ortho_scale / (aspect * 2.0)
        aspect = cam.ortho_scale / 2.0
        scale = 1.0
    else:
        # Screen units -> direction at z = -1: tan(fov/2) with Cycles' fov.
        scale = 0.5 * sensor / cam.lens_mm / aspect
    dx = 2.0 * aspect * cam.shift_x
    dy = 2.0 * aspect * cam.shift_y
    return ((-xaspect + dx) * scale, (xaspect + dx) * scale,
            (-yaspect + dy) * scale, (yaspect + dy) * scale)


def fov(cam: Camera):
    """Cycles' field of view (radians): 2 atan(0.5 sensor / lens / aspectratio),
    the angle spanned by the image side whose screen aspect is 1; 0 for ortho."""
    if cam.kind == CAMERA_ORTHO:
        return 0.0
    _, sensor, aspect = _fit(cam)
    return 2.0 * math.atan(0.5 * sensor / cam.lens_mm / aspect)


def pack_camera(cam: Camera) -> np.ndarray:
    """The float64 array that ``camera_ray`` reads."""
    c = np.zeros(C_SIZE, np.float64)
    c[C_KIND] = cam.kind
    m = np.asarray(cam.matrix, np.float64)[:3, :4].copy()
    for k in range(3):   # remove scale: Blender cameras ignore object scale for rays
        ln = np.linalg.norm(m[:, k])
        m[:, k] /= ln
    c[C_MAT:C_MAT + 12] = m.reshape(-1)
    c[C_LEFT:C_TOP + 1] = view_plane(cam)
    c[C_APERTURE] = cam.aperture_radius
    c[C_FOCUS] = cam.focus_distance
    c[C_BLADES] = cam.aperture_blades
    c[C_ROT] = cam.aperture_rotation
    c[C_RATIO] = cam.aperture_ratio
    c[C_CLIP0] = cam.clip_start
    c[C_CLIP1] = cam.clip_end
    c[C_WIDTH] = cam.width
    c[C_HEIGHT] = cam.height
    c[C_SHUTTER0], c[C_SHUTTER1] = cam.shutter
    return c


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _polygon_lens(blades, rotation, u1, u2):
    """Uniform point in a regular polygon of ``blades`` sides, circumradius 1."""
    corner = math.floor(u1 * blades)
    if corner >= blades:
        corner = blades - 1
    u = u1 * blades - corner
    step = 2.0 * math.pi / blades
    a0 = corner * step + rotation
    a1 = a0 + step
    # Uniform point in the triangle (0, c0, c1).
    su = math.sqrt(u)
    b1 = 1.0 - su
    b2 = u2 * su
    x = b1 * math.cos(a0) + b2 * math.cos(a1)
    y = b1 * math.sin(a0) + b2 * math.sin(a1)
    return x, y


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def camera_ray(cam, fx, fy, lu, lv):
    """World ray through raster position (fx, fy) for lens sample (lu, lv).

    Returns (ox, oy, oz, dx, dy, dz, tmin, tmax): d is unit length, the ray
    covers the clip range [clip_start, clip_end] along the view axis.
    """
    W = cam[C_WIDTH]
    H = cam[C_HEIGHT]
    sx = cam[C_LEFT] + (cam[C_RIGHT] - cam[C_LEFT]) * (fx / W)
    sy = cam[C_TOP] - (cam[C_TOP] - cam[C_BOTTOM]) * (fy / H)
    if cam[C_KIND] == 1.0:  # orthographic: parallel rays along -Z
        px, py, pz = sx, sy, 0.0
        qx, qy, qz = 0.0, 0.0, -1.0
    else:
        px, py, pz = 0.0, 0.0, 0.0
        qx, qy, qz = sx, sy, -1.0
    if cam[C_APERTURE] > 0.0:
        if cam[C_BLADES] >= 3.0:
            ax, ay = _polygon_lens(cam[C_BLADES], cam[C_ROT], lu, lv)
        else:
            ax, ay = concentric_disk(lu, lv)
        ax = ax * cam[C_APERTURE] / cam[C_RATIO]
        ay = ay * cam[C_APERTURE]
        # Point on the focus plane z = -focus along the pinhole ray, then re-aim.
        f = cam[C_FOCUS]
        fxp = px + qx * f
        fyp = py + qy * f
        fzp = -f
        px, py = px + ax, py + ay
        qx, qy, qz = fxp - px, fyp - py, fzp - pz
    ln = math.sqrt(qx * qx + qy * qy + qz * qz)
    qx /= ln
    qy /= ln
    qz /= ln
    # t range from the clip planes, measured along the view axis (-Z).
    inv = 1.0 / (-qz) if qz < 0.0 else 1e30
    tmin = cam[C_CLIP0] * inv
    tmax = cam[C_CLIP1] * inv
    m = cam[C_MAT:C_MAT + 12]
    ox = m[0] * px + m[1] * py + m[2] * pz + m[3]
    oy = m[4] * px + m[5] * py + m[6] * pz + m[7]
    oz = m[8] * px + m[9] * py + m[10] * pz + m[11]
    dx = m[0] * qx + m[1] * qy + m[2] * qz
    dy = m[4] * qx + m[5] * qy + m[6] * qz
    dz = m[8] * qx + m[9] * qy + m[10] * qz
    return ox, oy, oz, dx, dy, dz, tmin, tmax


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def camera_forward(cam):
    """World-space unit view axis (local -Z)."""
    return -cam[C_MAT + 2], -cam[C_MAT + 6], -cam[C_MAT + 10]


@nb.njit(cache=True)
def generate_rays(cam, fx, fy, lu, lv):
    """Batch version of ``camera_ray`` for numpy callers: (N,) inputs → origins (N,3), dirs (N,3), tmin, tmax."""
    n = fx.shape[0]
    o = np.empty((n, 3), np.float64)
    d = np.empty((n, 3), np.float64)
    t0 = np.empty(n, np.float64)
    t1 = np.empty(n, np.float64)
    for i in range(n):
        ox, oy, oz, dx, dy, dz, a, b = camera_ray(cam, fx[i], fy[i], lu[i], lv[i])
        o[i, 0], o[i, 1], o[i, 2] = ox, oy, oz
        d[i, 0], d[i, 1], d[i, 2] = dx, dy, dz
        t0[i], t1[i] = a, b
    return o, d, t0, t1


def pixel_spread(cam: Camera, film=None):
    """The ray footprint the Bump node differentiates over (engine/shader/hit.py):
    for perspective cameras one pixel's width per unit distance (radians, the
    footprint grows with the ray length); for orthographic ones minus the pixel
    width in metres (a fixed footprint: Cycles' ray.dP = pixel width, dD = 0)."""
    left, right, _b, _t = view_plane(cam)
    width = cam.width if film is None else film.width
    w = float(abs(right - left) / max(width, 1))
    return -w if cam.kind == CAMERA_ORTHO else w
