"""What a scene needs, and what the renderer can leave out.

``make_plan(scene, settings)`` inspects the scene once and returns a
``RenderPlan``: one boolean per feature the integrators can skip, each with
the reason it was decided, and the list ``left_out`` that ends up in
``stats["left_out"]`` and Blender's stats line.  Every decision is exact (a
pruned render equals the unpruned one), never a guess from sampling:

* **shadow rays** — replaced by an exact test without rays when all geometry
  lies on one convex surface (every vertex on one side of every triangle's
  plane): a segment from a point towards a light in front of the point's own
  plane leaves through the outside half-space and cannot be blocked, and a
  segment between two points inside a convex set stays inside.  For a CLOSED
  convex surface (a lone sphere, a box, the furnace) a light behind the face's
  plane is blocked by the far side, so "blocked ⟺ behind the geometric plane"
  (shading normals may still face the light at a smooth terminator: the test
  keeps the ray-traced answer there too).  For an open convex surface this
  only holds when it is flat-shaded (and opaque: light behind a face would
  pass a transmissive one).  Lights of zero power are never tested.  A world
  of non-zero radiance and emissive meshes are emitters too (PATH samples
  them): a convex interior keeps its shadow rays when the world is lit.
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

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from .scene import LIGHT_AMBIENT, LIGHT_AREA, LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN

CONVEXITY_LIMIT = 4e8       # triangle x vertex pairs; beyond this the O(T·V) test is not run (assume concave)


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
    closed: bool = False
    orientation: str | None = None  # convex_orientation(): "out", "in", "flat" or None
    shadow_test: str = "rays"      # "rays", or "side": blocked iff the light is behind the geometric plane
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
                                              "interreflection", "convex", "closed", "max_useful_depth")}


@nb.njit(cache=True, parallel=True)
def _orientation_flags(P, a, n, tol):
    """Per triangle: bit 1 = some vertex in front of its plane, bit 2 = some
    vertex behind it (early exit once both are seen)."""
    T = a.shape[0]
    flags = np.zeros(T, np.int8)
    for t in nb.prange(T):
        f = 0
        for j in range(P.shape[0]):
            d = (P[j, 0] - a[t, 0]) * n[t, 0] + (P[j, 1] - a[t, 1]) * n[t, 1] + (P[j, 2] - a[t, 2]) * n[t, 2]
            if d > tol:
                f |= 1
            elif d < -tol:
                f |= 2
            if f == 3:
                break
        flags[t] = f
    return flags


def convex_orientation(vertices, triangles, rel_tol=1e-6):
    """'out' when every vertex lies behind (or on) every triangle's plane — the
    triangles bound a convex set and face away from it; 'in' when every vertex
    lies in front (convex, facing into it: a room seen from inside); 'flat'
    when all geometry lies in one plane; None otherwise.  Orientation matters:
    two parallel triangles facing the same way are 'one side' of each other's
    planes yet one shadows the other."""
    T = triangles.shape[0]
    if T == 0:
        return None
    used = np.unique(triangles)
    P = vertices[used].astype(np.float64)
    v = vertices.astype(np.float64)
    a = np.ascontiguousarray(v[triangles[:, 0]])
    n = np.cross(v[triangles[:, 1]] - a, v[triangles[:, 2]] - a)
    n = np.ascontiguousarray(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300))
    tol = rel_tol * (float(np.ptp(P, axis=0).max()) or 1.0)
    flags = _orientation_flags(P, a, n, tol)
    front, behind = bool(np.any(flags & 1)), bool(np.any(flags & 2))
    if front and behind:
        return None
    if not front and not behind:
        return "flat"          # all geometry in one plane
    return "in" if front else "out"


def is_convex_surface(vertices, triangles, rel_tol=1e-6):
    """True when the triangles bound a convex set with consistent orientation."""
    return convex_orientation(vertices, triangles, rel_tol) is not None


class _FacePlanes:
    """The triangles' planes (point a, unit normal n), computed once per plan,
    for the side-of-plane questions the convexity decisions ask."""

    def __init__(self, scene):
        v = scene.vertices.astype(np.float64)
        t = scene.triangles
        self.a = v[t[:, 0]]
        n = np.cross(v[t[:, 1]] - self.a, v[t[:, 2]] - self.a)
        self.n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        self.tol = 1e-9 * max(float(np.ptp(v, axis=0).max()), 1e-30)

    def _side(self, point):
        return np.einsum("tk,tk->t", np.asarray(point, np.float64) - self.a, self.n)

    def front_of_some(self, point):
        """Strictly in front of at least one plane (for a closed 'out' surface:
        outside the convex body)."""
        return bool(np.any(self._side(point) > self.tol))

    def inside_all(self, point):
        """Strictly in front of every plane (inside an 'in' convex interior)."""
        return bool(np.all(self._side(point) > self.tol))


def is_closed_surface(vertices, triangles):
    """True when every edge (vertices welded by exact position) is shared by
    exactly two triangles: the surface bounds a volume."""
    if triangles.shape[0] == 0:
        return False
    # weld by position to a grid of 1e-7 of the size: seams and poles of
    # tessellated surfaces repeat vertices at (nearly) the same place
    v = np.asarray(vertices, np.float64)
    q = np.round((v - v.min(axis=0)) / (max(float(np.ptp(v, axis=0).max()), 1e-30) * 1e-7))
    _, weld = np.unique(q, axis=0, return_inverse=True)
    t = weld.reshape(-1)[triangles]
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def _varying_closures(scene, used):
    """Closure kinds (and "emission", "transparent") the node materials in use
    that vary over the surface may produce at some hit."""
    table = scene.shader_table() if hasattr(scene, "shader_table") else None
    out = set()
    if table is None:
        return out
    for i in used:
        p = table.programs[int(i)] if int(i) < len(table.programs) else None
        if p is not None and table.varying[int(i)]:
            out |= p.uses
    return out


def _used_materials(scene):
    return np.unique(scene.material) if scene.triangle_count else np.zeros(0, np.int32)


def _moves(scene):
    om = scene.object_motion
    ins = getattr(scene, "instances", None)
    if ins is not None and ins.moving().any():
        return True
    if om is None:
        return False
    return bool(np.any(np.abs(om - np.eye(4)) > 1e-12))


INSTANCED_FLATTEN_LIMIT = 200_000   # flattened triangles up to which geometric proofs expand instances


def flatten_reason(scene, settings, mode):
    """Why ``mode`` must render ``scene``'s instances flattened (Scene.flattened()),
    or None when it traces them as instances.  The reasons are per-instance data
    a mode keeps per triangle: radiosity patches, light-sampling tables of
    emissive triangles, LOCAL's per-face / per-corner colours and world-space
    vertex-normal averaging."""
    if getattr(scene, "instances", None) is None:
        return None
    if mode in ("RADIOSITY", "HYBRID"):
        return f"{mode} patches and form factors are per instance"
    m = scene.materials
    proto = scene.prototype_mask()
    if mode == "PATH" and np.any(m.emission[scene.material[proto]] > 0):
        return "PATH samples emissive instanced triangles as lights, one table row per instance"
    if mode == "LOCAL":
        shading = getattr(settings, "shading", "AUTO")
        if shading in ("FLAT", "GOURAUD"):
            return f"LOCAL {shading} shading evaluates lights per face / corner of every instance"
        opts = getattr(settings, "options", None) or {}
        if (scene.normals is None and np.any(scene.smooth[proto])) or \
                (opts.get("smooth_flat", False) and shading == "PHONG"):
            return "LOCAL averages vertex normals in world space (per instance)"
    return None


def make_plan(scene, settings=None) -> RenderPlan:
    """Decide what ``scene`` needs (see the module docstring).  With instances
    the geometric proofs (convexity, closedness) run on the flattened scene up
    to INSTANCED_FLATTEN_LIMIT triangles and are not attempted beyond it."""
    p = RenderPlan()
    geo = scene
    if getattr(scene, "instances", None) is not None:
        ins = scene.instances
        nv = scene.vertices.shape[0] + sum(
            np.unique(scene.triangles[scene.object_index == o]).size * int(np.sum(ins.object == o))
            for o in np.unique(ins.object))
        ft = scene.flattened_triangle_count
        geo = scene.flattened() if ft <= INSTANCED_FLATTEN_LIMIT and ft * nv <= CONVEXITY_LIMIT else None
    lt = scene.lights
    m = scene.materials
    used = _used_materials(scene)
    power = lt.power * lt.color.max(axis=1) if lt.count else np.zeros(0)
    shadowing = [i for i in range(lt.count) if lt.kind[i] != LIGHT_AMBIENT and power[i] > 0]

    mu = used
    # node materials that vary over the surface: their rows are averages, so what
    # their closures could do at some hit decides (engine/shader: Program.uses)
    may = _varying_closures(scene, mu)
    # -- specular materials ---------------------------------------------------
    refl = bool(np.any(m.mirror[mu] > 0) or np.any(m.metallic[mu] > 0)) if mu.size else False
    refr = bool(np.any(m.transmittance[mu] > 0) or np.any(m.transmission[mu] > 0)) if mu.size else False
    refl = refl or bool(may & {"bsdf_principled", "bsdf_glossy", "bsdf_anisotropic", "bsdf_glass",
                               "bsdf_refraction"})
    refr = refr or bool(may & {"bsdf_principled", "bsdf_glass", "bsdf_refraction", "transparent"})
    if not refl:
        p.leave_out("reflection", "no material in use has mirror reflectance or metallic")
    if not refr:
        p.leave_out("refraction", "no material in use transmits")
    spec = (m.specular[mu] > 0) | (m.metallic[mu] > 0) | (m.transmission[mu] > 0) if mu.size else np.zeros(0, bool)
    rough = (m.roughness[mu] > 0) & (m.roughness[mu] < 1) if mu.size else np.zeros(0, bool)
    if not np.any(spec & rough) and not (may & {"bsdf_principled", "bsdf_glossy", "bsdf_anisotropic",
                                                  "bsdf_glass", "bsdf_refraction"}):
        p.leave_out("glossy", "no rough specular lobe in use")

    # -- shadows --------------------------------------------------------------
    # Whatever emits can be shadowed: lights with power, emissive meshes in use
    # (PATH samples them) and a non-black world (PATH samples its directions).
    world_on = bool(np.any(scene.world > 0))
    emissive_on = bool(mu.size and np.any(m.emission[mu] > 0)) or "emission" in may
    pairs = float(geo.triangle_count) * float(geo.vertices.shape[0]) if geo is not None else math.inf
    # Convexity proofs are about the frame-time geometry: objects moving within
    # the shutter (relative to each other) void them.
    moving = _moves(scene) and scene.camera.shutter[1] > scene.camera.shutter[0]
    orient = convex_orientation(geo.vertices, geo.triangles) \
        if pairs <= CONVEXITY_LIMIT and not moving else None
    p.convex = orient is not None
    p.orientation = orient
    p.closed = p.convex and is_closed_surface(geo.vertices, geo.triangles)
    cam_pos = np.asarray(scene.camera.matrix)[:3, 3]
    positional = [i for i in shadowing if lt.kind[i] != LIGHT_SUN]
    planes = _FacePlanes(geo) if p.convex else None      # only convex scenes ask side questions
    seen_from_outside = p.closed and planes.front_of_some(cam_pos) and \
        all(lt.kind[i] == LIGHT_SUN or planes.front_of_some(lt.matrix[i, :3, 3]) for i in shadowing)
    if not shadowing and not world_on and not emissive_on:
        p.leave_out("shadows", "nothing emits: no light with power, no emissive surface, a black world")
    elif orient == "flat":
        p.leave_out("shadows", "all geometry lies in one plane: nothing can block a light")
    elif orient == "in" and not world_on and len(positional) == len(shadowing) and \
            all(planes.inside_all(lt.matrix[i, :3, 3]) for i in shadowing):
        p.leave_out("shadows", "a convex interior with every light inside and a black world: every "
                               "segment from a surface to a light stays inside, nothing can block it")
    elif orient == "out" and seen_from_outside:
        p.shadow_test = "side"
        p.leave_out("shadows", "one closed convex body seen and lit from outside: a light is blocked exactly "
                               "when it is behind the face's plane (tested without rays)")
    elif orient == "out" and not geo.smooth.any() and not refr and planes.front_of_some(cam_pos):
        p.leave_out("shadows", "one flat-shaded opaque convex surface facing outwards: a light in front of "
                               "a face cannot be blocked, one behind it gives no light")

    # -- lights ---------------------------------------------------------------
    if not any(lt.kind[i] == LIGHT_AREA for i in shadowing):
        p.leave_out("area_lights", "no area light with power")
    if not emissive_on:
        p.leave_out("emissive_meshes", "no emissive material in use")
    ambient = any(lt.kind[i] == LIGHT_AMBIENT and power[i] > 0 for i in range(lt.count))
    if not (np.any(scene.world > 0) or ambient):
        p.leave_out("world_light", "the world is black")

    # -- camera ---------------------------------------------------------------
    if scene.camera.aperture_radius <= 0:
        p.leave_out("dof", "aperture 0 (pinhole camera)")
    if not moving:
        p.leave_out("motion", "nothing moves within the shutter")

    # -- interreflection ------------------------------------------------------
    if orient == "flat":
        p.leave_out("interreflection", "all geometry lies in one plane: no surface sees another")
    elif orient == "out" and seen_from_outside:
        p.leave_out("interreflection", "one closed convex body seen and lit from outside: no lit, visible "
                                       "surface sees another")
    specular_depth = 64 if (refl or refr) else 1
    p.max_useful_depth = specular_depth if not p.interreflection else 64
    if settings is not None:
        p.max_useful_depth = min(p.max_useful_depth, int(settings.max_depth))
    return p


def light_kind_names(kinds):
    names = {LIGHT_AMBIENT: "ambient", LIGHT_SUN: "sun", LIGHT_POINT: "point", LIGHT_SPOT: "spot", LIGHT_AREA: "area"}
    return [names[int(k)] for k in kinds]
