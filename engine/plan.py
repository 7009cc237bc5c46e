"""What a scene needs, and what the renderer can leave out.

``make_plan(scene, settings)`` inspects the scene once and returns a
``RenderPlan``: one boolean per feature the integrators can skip, each with
the reason it was decided, and the list ``left_out`` that ends up in
``stats["left_out"]`` and Blender's stats line.  Every decision is exact (a
pruned render equals the unpruned one), never a guess from sampling:

* **shadow rays** — unnecessary when no segment from a surface point to a
  light can be blocked.  That is certain when all geometry lies on one convex
  surface (every vertex on one side of every triangle's plane): a segment from
  a point on a convex surface towards a light it faces leaves through the
  outside half-space of the point's own plane, and a segment between two
  points inside a convex set stays inside (the furnace, a closed box, a lone
  sphere).  Lights of zero power are never shadow-tested.
* **reflection / refraction rays** — only where a material that a triangle
  uses has mirror reflectance / transmittance (classic modes) or metallic /
  specular / transmission (physically based modes).
* **glossy sampling** — only for rough non-diffuse lobes.
* **area-light sampling**, **emissive meshes**, **world lighting** — only when
  such lights exist with non-zero power.
* **depth of field** — only for aperture > 0; **motion blur** — only when some
  object's transform changes within the shutter.
* **interreflection** — irrelevant for a single convex surface seen from
  outside (no surface sees another); ``max_useful_depth`` then drops to what
  the specular materials can still use.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .scene import LIGHT_AMBIENT, LIGHT_AREA, LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN

CONVEXITY_LIMIT = 20000     # triangles; beyond this the O(T·V) test is not run (assume concave)


@dataclass
class RenderPlan:
    shadows: bool = True
    reflection: bool = True
    refraction: bool = True
    glossy: bool = True
    area_lights: bool = True
    emissive_meshes: bool = True
    world_light: bool = True
    dof: bool = True
    motion: bool = True
    interreflection: bool = True
    convex: bool = False
    max_useful_depth: int = 64
    reasons: dict = field(default_factory=dict)
    left_out: list = field(default_factory=list)

    def leave_out(self, feature, why):
        setattr(self, feature, False)
        self.reasons[feature] = why
        self.left_out.append(f"{feature.replace('_', ' ')}: {why}")

    def as_dict(self):
        return {k: getattr(self, k) for k in ("shadows", "reflection", "refraction", "glossy", "area_lights",
                                              "emissive_meshes", "world_light", "dof", "motion",
                                              "interreflection", "convex", "max_useful_depth")}


def is_convex_surface(vertices, triangles, rel_tol=1e-6):
    """True when every vertex lies on one side of every triangle's plane
    (within rel_tol of the scene size): the triangles bound a convex set."""
    T = triangles.shape[0]
    if T == 0:
        return True
    used = np.unique(triangles)
    P = vertices[used].astype(np.float64)
    v = vertices.astype(np.float64)
    a, b, c = v[triangles[:, 0]], v[triangles[:, 1]], v[triangles[:, 2]]
    n = np.cross(b - a, c - a)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    size = float(np.ptp(P, axis=0).max()) or 1.0
    tol = rel_tol * size
    for s in range(0, T, 512):
        d = np.einsum("tvk,tk->tv", P[None, :, :] - a[s:s + 512, None, :], n[s:s + 512])
        if np.any((d.max(axis=1) > tol) & (d.min(axis=1) < -tol)):
            return False
    return True


def _used_materials(scene):
    return np.unique(scene.material) if scene.triangle_count else np.zeros(0, np.int32)


def _moves(scene):
    om = scene.object_motion
    if om is None:
        return False
    return bool(np.any(np.abs(om - np.eye(4)) > 1e-12))


def make_plan(scene, settings=None) -> RenderPlan:
    """Decide what ``scene`` needs (see the module docstring)."""
    p = RenderPlan()
    lt = scene.lights
    m = scene.materials
    used = _used_materials(scene)
    power = lt.power * lt.color.max(axis=1) if lt.count else np.zeros(0)
    shadowing = [i for i in range(lt.count) if lt.kind[i] != LIGHT_AMBIENT and power[i] > 0]

    # -- shadows --------------------------------------------------------------
    p.convex = scene.triangle_count <= CONVEXITY_LIMIT and is_convex_surface(scene.vertices, scene.triangles)
    if not shadowing:
        p.leave_out("shadows", "no light with power casts shadows")
    elif p.convex:
        p.leave_out("shadows", "all geometry lies on one convex surface: nothing can block a light")

    # -- specular materials ---------------------------------------------------
    mu = used
    refl = bool(np.any(m.mirror[mu] > 0) or np.any(m.metallic[mu] > 0)) if mu.size else False
    refr = bool(np.any(m.transmittance[mu] > 0) or np.any(m.transmission[mu] > 0)) if mu.size else False
    if not refl:
        p.leave_out("reflection", "no material in use has mirror reflectance or metallic")
    if not refr:
        p.leave_out("refraction", "no material in use transmits")
    spec = (m.specular[mu] > 0) | (m.metallic[mu] > 0) | (m.transmission[mu] > 0) if mu.size else np.zeros(0, bool)
    rough = (m.roughness[mu] > 0) & (m.roughness[mu] < 1) if mu.size else np.zeros(0, bool)
    if not np.any(spec & rough):
        p.leave_out("glossy", "no rough specular lobe in use")

    # -- lights ---------------------------------------------------------------
    if not any(lt.kind[i] == LIGHT_AREA for i in shadowing):
        p.leave_out("area_lights", "no area light with power")
    if not (mu.size and np.any(m.emission[mu] > 0)):
        p.leave_out("emissive_meshes", "no emissive material in use")
    ambient = any(lt.kind[i] == LIGHT_AMBIENT and power[i] > 0 for i in range(lt.count))
    if not (np.any(scene.world > 0) or ambient):
        p.leave_out("world_light", "the world is black")

    # -- camera ---------------------------------------------------------------
    if scene.camera.aperture_radius <= 0:
        p.leave_out("dof", "aperture 0 (pinhole camera)")
    if not _moves(scene) or scene.camera.shutter[1] <= scene.camera.shutter[0]:
        p.leave_out("motion", "nothing moves within the shutter")

    # -- interreflection ------------------------------------------------------
    if p.convex and _camera_outside_convex(scene):
        p.leave_out("interreflection", "one convex surface seen from outside: no surface sees another")
    specular_depth = 64 if (refl or refr) else 1
    p.max_useful_depth = specular_depth if not p.interreflection else 64
    if settings is not None:
        p.max_useful_depth = min(p.max_useful_depth, int(settings.max_depth))
    return p


def _camera_outside_convex(scene):
    """Is the camera outside the convex set bounded by the scene's triangles?"""
    if scene.triangle_count == 0:
        return True
    v = scene.vertices.astype(np.float64)
    t = scene.triangles
    a = v[t[:, 0]]
    n = np.cross(v[t[:, 1]] - a, v[t[:, 2]] - a)
    c = np.asarray(scene.camera.matrix)[:3, 3]
    centroid = v[np.unique(t)].mean(axis=0)
    # the camera is outside if it is on the far side of some face plane from the centroid
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    side_c = np.einsum("tk,tk->t", c - a, n)
    side_m = np.einsum("tk,tk->t", centroid - a, n)
    tol = 1e-9 * max(float(np.ptp(v, axis=0).max()), 1e-30)
    # outside: beyond some face plane from the centroid, or off the plane of a flat set
    return bool(np.any((side_c * side_m < 0) | ((np.abs(side_m) <= tol) & (np.abs(side_c) > tol))))


def light_kind_names(kinds):
    names = {LIGHT_AMBIENT: "ambient", LIGHT_SUN: "sun", LIGHT_POINT: "point", LIGHT_SPOT: "spot", LIGHT_AREA: "area"}
    return [names[int(k)] for k in kinds]
