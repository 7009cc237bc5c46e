"""AUTO: the cheapest mode that reproduces what the scene contains.

The choice follows the render plan (engine/plan.py) and the materials and
lights the scene actually uses; the result should agree with PATH (the
reference mode) within that mode's tolerance, and cost less:

1. **LOCAL with shadow rays** — when nothing interreflects (a convex surface
   seen from outside, or a black-walled scene where ρ = 0), every material in
   use is pure Lambert (no specular, mirror, metallic, transmission), lights
   are point, spot or sun of angle 0 (LOCAL's Ii equals Cycles' direct light
   exactly for those), and there is no world light or emissive mesh to gather.
2. **HYBRID** — every material is pure Lambert but light interreflects
   (closed diffuse interiors): radiosity for the diffuse indirect light,
   ray-traced direct light.
3. **PATH** — anything glossy, specular, transmissive, or lit by what the
   classic modes cannot gather (caustics, world light on glossy, ...).

``stats["auto"]`` records the mode chosen and why.
"""
import dataclasses

import numpy as np

from ..render import _REGISTRY, register_mode
from ..scene import LIGHT_AMBIENT, LIGHT_AREA, LIGHT_SUN


def _lambert_only(scene):
    m = scene.materials
    used = np.unique(scene.material) if scene.triangle_count else np.zeros(0, np.int64)
    if used.size == 0:
        return True
    return not (np.any(m.specular[used] > 0) or np.any(m.metallic[used] > 0) or np.any(m.transmission[used] > 0)
                or np.any(m.mirror[used] > 0) or np.any(m.transmittance[used] > 0) or np.any(m.ks[used] > 0))


def _max_albedo(scene):
    used = np.unique(scene.material) if scene.triangle_count else np.zeros(0, np.int64)
    return float(scene.materials.base_color[used].max()) if used.size else 0.0


def choose(scene, plan):
    """(mode, reason) for AUTO; see the module docstring."""
    lt = scene.lights
    lit = [i for i in range(lt.count) if lt.power[i] > 0 and lt.color[i].max() > 0]
    point_like = all(lt.kind[i] != LIGHT_AREA and lt.kind[i] != LIGHT_AMBIENT
                     and not (lt.kind[i] == LIGHT_SUN and lt.angle[i] > 0)
                     and not (lt.kind[i] != LIGHT_SUN and lt.radius[i] > 0) for i in lit)
    lambert = _lambert_only(scene)
    no_inter = (not plan.interreflection) or _max_albedo(scene) == 0.0
    if lambert and no_inter and point_like and not plan.world_light and not plan.emissive_meshes:
        return "LOCAL", ("pure Lambert materials, no interreflection, point/spot/sun lights only, "
                         "no world or mesh light: direct light with shadow rays is exact")
    if lambert:
        return "HYBRID", ("pure Lambert materials with interreflection: radiosity for diffuse indirect "
                          "light, ray-traced direct light")
    return "PATH", "glossy, specular or transmissive materials need the full rendering equation"


def make_auto(ctx):
    mode, why = choose(ctx.scene, ctx.plan)
    if mode not in _REGISTRY:
        why += f" — but {mode} is not built, so PATH"
        mode = "PATH"
    ctx.stats["auto"] = {"mode": mode, "why": why}
    ctx.stats["mode"] = f"AUTO→{mode}"
    cyc = (ctx.settings.options or {}).get("cycles_light_paths")
    if cyc and mode != "PATH":     # the add-on's Cycles light paths (PATH records its own)
        ctx.stats["cycles_light_paths"] = dict(
            cyc, applied_by=mode, note=f"AUTO chose {mode}: the pixel filter and Max Bounces (its "
                                       "depth) apply; clamps, Filter Glossy and caustics are PATH's")
    if mode == "LOCAL":       # a copy: the caller's settings stay as they were
        ctx.settings = dataclasses.replace(ctx.settings, shadows=True, shading="AUTO", model="PHONG")
    return _REGISTRY[mode](ctx)


register_mode("AUTO", make_auto)
