"""WHITTED: Whitted (1979) ray trees — shadow rays, ideal reflection and
refraction, depth and contribution cut-offs (Hall & Greenberg 1983).

Per camera sample: nearest hit (the world colour where there is none); per
light a shadow ray (``any_hit`` from the offset origin, up to the light) and
the classic local model (settings.model: PHONG / BLINN_PHONG, engine.lights
intensities) where it is unoccluded; an ideally reflected ray weighted by
``materials.mirror`` and an ideally refracted ray (Snell, total internal
reflection) weighted by ``materials.transmittance``; ``options["fresnel"]``
= True replaces the weights of transmissive materials by exact dielectric
Fresnel ones.  The tree kernel, its stack and its termination rules are in
engine/integrators/raytree.py; the anti-aliasing patterns in engine/aa.py
(settings.aa_pattern, settings.samples; ``options["adaptive"]`` for Whitted's
adaptive subdivision, with an "AA Rays" pass).  ``options["spectral"]`` /
``["dispersion"]``: spectral trees with Cauchy glass (raytree.py's doc).

Lights are delta lights: point / spot from their centre, the sun as a
direction, area lights as a point with a cosine lobe (engine.lights); their
size is DISTRIBUTED's business (listed in stats["left_out"]).  The camera is
the scene's, thin lens included (its lens samples are per pixel sample).

Converges to Cycles with diffuse_bounces = 0 and glossy / transmission
bounces ≥ max_depth for point lights, Lambert (kd = base colour, ks = ka = 0,
black world), mirrors (mirror = 1 ↔ Principled metallic 1, roughness 0,
base 1) and smooth glass (transmittance 1 + fresnel ↔ transmission 1,
roughness 0): blender_tests/test_raytracing_cycles.py.

Stats: stats["raytree"] (all counters), and at the top level
rays_cut_depth, rays_cut_contribution, shadow_rays, reflection_rays,
refraction_rays, camera_rays, total_internal_reflections.
"""
from ..render import register_mode
from .raytree import RayTreeIntegrator


class Whitted(RayTreeIntegrator):
    mode = "WHITTED"
    distributed = False


register_mode("WHITTED", Whitted)
