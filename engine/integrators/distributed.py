"""DISTRIBUTED: distributed ray tracing (Cook, Porter & Carpenter 1984).

WHITTED's ray tree (engine/integrators/raytree.py) with its rays
distributed over the dimensions they integrate:

* pixel area — supersampling patterns (engine/aa.py; JITTERED by default),
  through the film's pixel filter;
* lens — the thin-lens camera (engine/camera.py: aperture_radius,
  focus_distance, blades, ratio), one lens point per pixel sample;
* time — one shutter time per pixel sample (DIM_TIME, camera.shutter),
  at which moving objects are intersected (engine/motion.py);
* reflection / refraction directions — Phong lobes about the ideal
  directions for rough materials (roughness ≥ 0.05), exponent materials.n,
  and one glossy ray weighted by ks;
* light area — soft shadows: area lights (rectangle, square, disk, ellipse;
  radiance P/(πA) one-sided along local −Z), point / spot lights with a
  radius (Cycles 5.0 soft-falloff disk facing the point, or a sphere), suns
  with an angle (a cone; disk radiance S/(π sin²(angle/2))), sampled with
  ``options["shadow_samples"]`` (default 16, rounded up to a square)
  jittered shadow rays; the occluded fraction is the shadow's strength.

Diffuse surfaces get exactly Cycles' direct light (sampling by area, pdf
1/A, cos θ cos θ_l / r²), so DISTRIBUTED converges to Cycles with
diffuse_bounces = 0 on diffuse scenes with area lights, depth of field and
motion blur (blender_tests/test_raytracing_cycles.py).

Options: shadow_samples, glossy (True), glossy_ks (True), motion_blur
(True), fresnel, adaptive, adaptive_threshold, adaptive_depth, spectral
and dispersion (hero-wavelength spectral trees, Cauchy glass: raytree.py).
"""
from ..render import register_mode
from .raytree import RayTreeIntegrator


class Distributed(RayTreeIntegrator):
    mode = "DISTRIBUTED"
    distributed = True


register_mode("DISTRIBUTED", Distributed)
