"""Light evaluation for the classic models, shared by LOCAL and later modes.

For a shading point P, light i gives the incident intensity ``Ii`` (RGB), the
unit vector ``L`` from P towards the light and the distance to it.  ``Ii`` is
defined (shared/DESIGN.md, "Units and conventions") so that a Lambert-only
material ``kd = base colour`` shaded as ``kd · Ii · (L·N)`` equals Cycles'
direct light exactly:

* POINT (homogeneous w = 1): ``Ii = colour · P / (4 π² d²)``; the radius is
  ignored — the light is a point at its centre (soft lights: DISTRIBUTED).
* SPOT: the point value times Cycles' cone factor
  ``smoothstep(f) = 3f² − 2f³``, ``f = clamp((cos α − cos(size/2)) /
  ((1 − cos(size/2)) · blend), 0, 1)``, α measured in the light's local frame
  (the world ray to P through the inverse light matrix, so object scale
  squashes the cone as in Cycles).  blend = 0 (or size 0) is a hard edge:
  factor 1 for cos α > cos(size/2), else 0.  Size 180° lights the half space
  in front of the light.
* SUN (directional, w = 0): ``Ii = colour · S / π`` from ``L = −direction``,
  distance = inf; the angular diameter is ignored (a delta light).
* AREA: treated as a point at its centre with a one-sided cosine lobe, the
  far-field limit of Cycles' area light (radiance P / (π A), one-sided, along
  local −Z): radiant intensity ``P cos θ_l / π``, so
  ``Ii = colour · P · max(cos θ_l, 0) / (π² d²)`` with θ_l the angle between
  the light's emission axis and the direction to P.  Exact as d ≫ size;
  spread is ignored.  Size and soft shadows belong to DISTRIBUTED.
* emissive triangles (``mesh_lights``, kind LIGHT_MESH): a point at the
  centroid with a two-sided cosine lobe, ``Ii = A Le |cos θ_l| / (π d²)`` (the
  AREA rule with P = π A Le); DISTRIBUTED samples the triangle.
* AMBIENT lights are not directional: ``ambient(scene)`` returns
  ``Ia = world radiance + Σ colour · power`` of the AMBIENT lights, so
  ``ka = kd`` reproduces an unoccluded uniform world.

``pack_lights(lights)`` turns the table into one float64 (L, LP_SIZE) array
that the njit ``light_incident(lp, i, px, py, pz)`` reads.
"""
import math

import numba as nb
import numpy as np

from .scene import LIGHT_AMBIENT, LIGHT_AREA, LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN
from ._jit import INLINE

# Layout of one packed light row.
LP_KIND = 0
LP_RGB = 1          # 3: colour x power (W, or W/m^2 for the sun)
LP_POS = 4          # 3: world position
LP_DIR = 7          # 3: unit emission direction (world image of local -Z)
LP_INV = 10         # 9: inverse of the light matrix' 3x3 part, row-major (spot cone frame)
LP_COS_HALF = 19    # cos(spot_size / 2)
LP_SMOOTH = 20      # (1 - cos_half) * blend: width of the smoothstep in cos alpha
LP_SIZE = 24

LIGHT_MESH = 5      # engine-internal: one emissive triangle as a light (mesh_lights)
MAX_MESH_LIGHTS = 256   # emissive triangles the classic modes take as lights (the brightest)
MESH_LIGHT_EPS = 1e-4   # relative: a shadow ray to a point on an emissive triangle stops this short

INV_4PI2 = 1.0 / (4.0 * math.pi * math.pi)
INV_PI = 1.0 / math.pi
INV_PI2 = 1.0 / (math.pi * math.pi)


def pack_lights(lights):
    """(L, LP_SIZE) float64 array of the light table (see the layout constants)."""
    L = lights.count
    lp = np.zeros((max(L, 1), LP_SIZE), np.float64)
    if L == 0:
        lp[0, LP_KIND] = -1.0       # a dummy row: numba wants a 2-D array
        return lp[:0]
    lp[:, LP_KIND] = lights.kind
    lp[:, LP_RGB:LP_RGB + 3] = lights.color.astype(np.float64) * lights.power[:, None]
    lp[:, LP_POS:LP_POS + 3] = lights.position
    lp[:, LP_DIR:LP_DIR + 3] = lights.direction
    for i in range(L):
        m = lights.matrix[i, :3, :3]
        try:
            inv = np.linalg.inv(m)
        except np.linalg.LinAlgError:
            inv = np.eye(3)
        lp[i, LP_INV:LP_INV + 9] = inv.reshape(-1)
    half = 0.5 * lights.spot_size
    cos_half = np.cos(half)
    cos_half = np.where(half >= 0.5 * np.pi, np.minimum(cos_half, 0.0), cos_half)
    lp[:, LP_COS_HALF] = cos_half
    lp[:, LP_SMOOTH] = (1.0 - cos_half) * lights.spot_blend
    return np.ascontiguousarray(lp)


def ambient(scene):
    """(3,) float64 ambient Ia: world radiance plus every AMBIENT light's colour x power."""
    ia = np.asarray(scene.world, np.float64).reshape(3).copy()
    lt = scene.lights
    for i in range(lt.count):
        if lt.kind[i] == LIGHT_AMBIENT:
            ia += lt.color[i].astype(np.float64) * lt.power[i]
    return ia


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def smoothstep01(f):
    """3f² − 2f³ on f clamped to [0, 1]."""
    if f <= 0.0:
        return 0.0
    if f >= 1.0:
        return 1.0
    return f * f * (3.0 - 2.0 * f)


def mesh_lights(scene, limit=MAX_MESH_LIGHTS):
    """Emissive triangles as lights for the classic modes: (lp rows (n, LP_SIZE),
    corners (n, 3, 3) float64, notes).  A row is kind LIGHT_MESH, LP_POS the
    centroid, LP_DIR the unit face normal, LP_RGB = π A Le (the power of a
    two-sided Lambert emitter of radiance Le over one side, so that
    light_incident's point approximation is Ii = A Le |cos θ_l| / (π d²) and
    the sampled area light of DISTRIBUTED is exact: Cycles' mesh emission is
    two-sided).  Textured emitters take their mean over the triangle
    (engine.lightsample).  More than ``limit`` emissive triangles: the brightest
    ``limit`` (by A · lum(Le)) and a note; instanced prototypes' emitters are
    left out (their triangles are not in world space)."""
    notes = []
    T = scene.triangle_count
    if T == 0:
        return np.zeros((0, LP_SIZE)), np.zeros((0, 3, 3)), notes
    emis = scene.materials.emission.astype(np.float64)[scene.material]
    lum = emis @ np.array([0.2126, 0.7152, 0.0722])
    if not np.any(lum > 0):
        return np.zeros((0, LP_SIZE)), np.zeros((0, 3, 3)), notes
    from .lightsample import _textured_emission
    emis = _textured_emission(scene, emis)
    lum = emis @ np.array([0.2126, 0.7152, 0.0722])
    ok = lum > 0
    if scene.instances is not None:
        proto = np.isin(scene.object_index, np.unique(scene.instances.object))
        if np.any(ok & proto):
            notes.append(f"{int(np.sum(ok & proto))} emissive triangles of instanced objects are "
                         "not lights in this mode (they still show their emission)")
        ok &= ~proto
    idx = np.flatnonzero(ok)
    c = scene.vertices.astype(np.float64)[scene.triangles[idx]]
    cr = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    area = 0.5 * np.linalg.norm(cr, axis=1)
    keep = area > 0
    idx, c, cr, area = idx[keep], c[keep], cr[keep], area[keep]
    if idx.size > limit:
        order = np.argsort(-(area * lum[idx]), kind="stable")[:limit]
        notes.append(f"{idx.size - limit} of {idx.size} emissive triangles are not lights in this "
                     f"mode (the {limit} brightest are; they all show their emission)")
        idx, c, cr, area = idx[order], c[order], cr[order], area[order]
    lp = np.zeros((idx.size, LP_SIZE))
    lp[:, LP_KIND] = LIGHT_MESH
    lp[:, LP_RGB:LP_RGB + 3] = math.pi * area[:, None] * emis[idx]
    lp[:, LP_POS:LP_POS + 3] = c.mean(axis=1)
    lp[:, LP_DIR:LP_DIR + 3] = cr / (2.0 * area[:, None])
    lp[:, LP_INV:LP_INV + 9] = np.eye(3).reshape(-1)
    return np.ascontiguousarray(lp), np.ascontiguousarray(c), notes


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def spot_factor(lp, i, wx, wy, wz):
    """Cycles' spot cone factor for the world vector w from the light to the point."""
    b = LP_INV
    lx = lp[i, b + 0] * wx + lp[i, b + 1] * wy + lp[i, b + 2] * wz
    ly = lp[i, b + 3] * wx + lp[i, b + 4] * wy + lp[i, b + 5] * wz
    lz = lp[i, b + 6] * wx + lp[i, b + 7] * wy + lp[i, b + 8] * wz
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    if ln == 0.0:
        return 0.0
    cos_a = -lz / ln                 # the light emits along local -Z
    cos_half = lp[i, LP_COS_HALF]
    smooth = lp[i, LP_SMOOTH]
    if smooth > 0.0:
        return smoothstep01((cos_a - cos_half) / smooth)
    return 1.0 if cos_a > cos_half else 0.0


@nb.njit(cache=True)
def light_incident(lp, i, px, py, pz):
    """Incident intensity of light i at point P.

    Returns (ir, ig, ib, lx, ly, lz, dist): Ii per channel (module docstring),
    the unit vector towards the light and the distance to it (inf for a sun).
    AMBIENT lights (and a point at the light's position) give Ii = 0.
    """
    kind = int(lp[i, LP_KIND])
    r = lp[i, LP_RGB]
    g = lp[i, LP_RGB + 1]
    b = lp[i, LP_RGB + 2]
    if kind == LIGHT_SUN:
        return (r * INV_PI, g * INV_PI, b * INV_PI,
                -lp[i, LP_DIR], -lp[i, LP_DIR + 1], -lp[i, LP_DIR + 2], math.inf)
    if kind == LIGHT_AMBIENT or kind < 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0
    wx = px - lp[i, LP_POS]
    wy = py - lp[i, LP_POS + 1]
    wz = pz - lp[i, LP_POS + 2]
    d2 = wx * wx + wy * wy + wz * wz
    if not (d2 > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0
    d = math.sqrt(d2)
    lx = -wx / d
    ly = -wy / d
    lz = -wz / d
    if kind == LIGHT_POINT:
        s = INV_4PI2 / d2
    elif kind == LIGHT_SPOT:
        s = INV_4PI2 / d2 * spot_factor(lp, i, wx, wy, wz)
    elif kind == LIGHT_AREA:
        c = -(lp[i, LP_DIR] * lx + lp[i, LP_DIR + 1] * ly + lp[i, LP_DIR + 2] * lz)
        s = INV_PI2 / d2 * c if c > 0.0 else 0.0
    elif kind == LIGHT_MESH:                 # an emissive triangle: two-sided, at its centroid
        c = abs(lp[i, LP_DIR] * lx + lp[i, LP_DIR + 1] * ly + lp[i, LP_DIR + 2] * lz)
        s = INV_PI2 / d2 * c
        # the point lies ON a triangle of the BVH: the shadow ray must stop short of it by
        # more than float32 intersection error (the returned distance is its tmax)
        return r * s, g * s, b * s, lx, ly, lz, d * (1.0 - MESH_LIGHT_EPS)
    else:
        s = 0.0
    return r * s, g * s, b * s, lx, ly, lz, d


@nb.njit(cache=True)
def light_incident_batch(lp, i, points):
    """(N,7) rows of ``light_incident`` for (N,3) points (tests, numpy callers)."""
    n = points.shape[0]
    out = np.empty((n, 7), np.float64)
    for k in range(n):
        r = light_incident(lp, i, points[k, 0], points[k, 1], points[k, 2])
        for j in range(7):
            out[k, j] = r[j]
    return out
