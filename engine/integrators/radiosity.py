"""RADIOSITY and HYBRID modes (the pipeline lives in engine/radiosity/).

Prepare (the constructor) solves — or reuses a cached solution — and puts
its timings, memory, convergence log ("radiosity_log") and whether it was
reused into ctx.stats; render_rows displays.  Passes: "Patch Index" (1,
the patch under the pixel centre, -1 for the world) and "Radiosity" (3,
the unshaded flat patch radiosity B in W/m²).

Back faces.  Patches are one-sided (engine/radiosity/__init__.py): a face
seen from behind shows the radiosity of its front, where Cycles shades both
sides alike.  A mesh whose normals face away from the light and the camera (a
room or box with its normals pointing out, the camera inside) then comes out
several times too dark.  Before the solve ``back_view`` traces a coarse grid
of camera rays (at most 32 x 32, through pixel centres) and counts the
diffuse faces seen from behind their patches' side; where that is more than
``BACK_VIEW_WARN`` (1 %) of the hits, the render warns, naming the objects
and the share of the view.
"""
import math

import numpy as np

from ..modespec import value
from ..radiosity import clamp_light_sizes, options_from, solve_scene
from ..camera import generate_rays, pixel_spread
from ..radiosity.display import hybrid_rows, radiosity_rows
from ..radiosity.emission import pack_radiosity_lights
from ..radiosity.patches import flipped_triangles
from ..render import register_mode
from .common import plan_flags


BACK_VIEW_WARN = 0.01       # share of the camera's hits on patch backs that warns


def back_view(scene, cam, bvh, grid=32):
    """(share of the camera's diffuse hits that see a patch from behind, the
    objects those hits belong to, hits): camera rays through the centres of a
    coarse grid of at most grid x grid pixels (module doc).  cam: the packed
    camera; bvh: the scene's BVH."""
    W, H = scene.camera.width, scene.camera.height
    gx = np.minimum(np.arange(min(grid, W)) * W // min(grid, W), W - 1) + 0.5
    gy = np.minimum(np.arange(min(grid, H)) * H // min(grid, H), H - 1) + 0.5
    fx, fy = (a.ravel().astype(np.float64) for a in np.meshgrid(gx, gy))
    z = np.full(fx.shape, 0.5)
    o, d, t0, t1 = generate_rays(cam, fx, fy, z, z)
    t, prim, _u, _v = bvh.intersect(o + d * t0[:, None], d, np.maximum(t1 - t0, 0.0))
    hit = prim >= 0
    if not hit.any():
        return 0.0, [], 0
    p = prim[hit]
    m = scene.materials
    diffuse = (m.base_color.max(axis=1) * (1 - m.metallic) * (1 - m.transmission)) > 0
    p = p[diffuse[scene.material[p]]]
    if not len(p):
        return 0.0, [], 0
    n = scene.face_normals().astype(np.float64)[p]
    n[flipped_triangles(scene)[p]] *= -1.0            # the side the patches face
    back = np.einsum("ij,ij->i", n, d[hit][diffuse[scene.material[prim[hit]]]]) > 0.0
    names = list(scene.object_names or [])
    objs = sorted({int(o) for o in scene.object_index[p[back]]})
    return float(back.mean()), [names[o] if o < len(names) else f"object {o}" for o in objs], int(len(p))


def _warn_back_view(ctx, mode):
    share, objs, _n = back_view(ctx.scene, ctx.cam, ctx.bvh)
    if share > BACK_VIEW_WARN:
        shown = ", ".join(repr(o) for o in objs[:5]) + (f" and {len(objs) - 5} more" if len(objs) > 5 else "")
        ctx.stats["warnings"].append(
            f"{mode}: {100 * share:.0f} % of the camera's view sees diffuse faces from behind "
            f"(their normals face away: {shown}); radiosity patches are one-sided, so those show "
            "their front's light and can be much darker than Cycles, which shades both sides: "
            "flip the normals to face the light and camera, or render in PATH")


def _unoccluded(ctx):
    """(surfaces, lights) the render plan proves unblockable: patch-to-patch
    segments inside a convex interior or on one plane; segments to lights and
    the world when the plan's shadow test is 0, or when it is the side test of
    one closed convex body lit from outside (plan_flags' 2) and every patch
    faces the way its triangle winds (outwards): the solve traces a light or
    world direction from a patch only when it lies in front of the patch's
    plane, which is the triangle's own, and such a segment is never blocked.
    A patch turned inwards by its shading normals would trace into the body."""
    plan = ctx.plan
    surfaces = plan is not None and getattr(plan, "orientation", None) in ("in", "flat")
    shadow = plan_flags(ctx, record_escape=False)[0]
    lights = shadow == 0 or (shadow == 2 and not flipped_triangles(ctx.scene).any())
    return bool(surfaces), bool(lights)


class _Base:
    def _solve(self, ctx):
        self.ctx = ctx
        sc = ctx.scene
        opt = options_from(ctx.settings.options)
        tl = float(ctx.settings.time_limit or 0.0)
        if tl > 0 and not (opt["solve_time_limit"] and opt["solve_time_limit"] <= tl):
            opt["solve_time_limit"] = tl       # the render's time limit bounds the solve too
        self.shn = sc.shading_normals()
        sc, notes = clamp_light_sizes(sc)      # tiny area lights (engine/radiosity/__init__.py)
        ctx.stats["warnings"].extend(notes)
        self.lit_scene = sc

        def prog(f, msg):
            ctx.progress(f, msg)
        self.unoccluded = _unoccluded(ctx)
        sol = solve_scene(sc, ctx.bvh, opt, prog, ctx.cancel, self.unoccluded)
        self.sol = sol
        if sol is None:          # cancelled during the form factors: display nothing
            ctx.stats["radiosity_cancelled"] = True
            return False
        st = sol.stats
        ctx.stats["radiosity_log"] = list(st["log"])
        ctx.stats["radiosity"] = {k: v for k, v in st.items()
                                  if k not in ("log", "timings", "warnings", "left_out")}
        ctx.stats["radiosity_reused"] = bool(st.get("reused"))
        for k, v in st["timings"].items():
            ctx.stats["timings"]["radiosity_" + k] = v
        ctx.stats["warnings"].extend(st["warnings"])
        ctx.left_out.extend(x for x in st.get("left_out", []) if x not in ctx.left_out)
        p = sol.patches
        self.grid = (p.tri_level, p.tri_patch0, p.tri_node0, p.node_map)
        return True


class Radiosity(_Base):
    """Radiosity with Gouraud display (view-independent diffuse GI)."""

    def __init__(self, ctx):
        _warn_back_view(ctx, "RADIOSITY")
        if not self._solve(ctx):
            return
        self.node_rad = np.ascontiguousarray(self.sol.node_radiance())
        self.patch_B = np.ascontiguousarray(self.sol.display_B())
        self.pidx = ctx.film.add_pass("Patch Index", 1)
        self.rad = ctx.film.add_pass("Radiosity", 3)
        m = ctx.scene.materials
        if np.any(m.metallic > 0) or np.any(m.transmission > 0) or np.any(m.mirror > 0):
            ctx.left_out.append("specular reflection/refraction (RADIOSITY is diffuse only; use HYBRID)")
        ctx.left_out.append("back faces show their front's radiosity (one-sided patches)")

    def render_rows(self, y0, y1, s0, s1):
        if self.sol is None:
            return 0
        c = self.ctx
        sc, f = c.scene, c.film
        x0, _, x1, _ = c.region
        shade = sc.shader_table()
        radiosity_rows(c.bvh.data, c.cam, f.table, *self.grid, self.node_rad, self.patch_B,
                       sc.world_light()[0], f.width, x0, x1, y0, y1, s0, s1, c.settings.seed,
                       f.sum, f.sum_sq, f.count, f.nonfinite, f.depth, f.normal_sum,
                       sc.vertices, sc.triangles, self.shn, sc.smooth, self.pidx, self.rad,
                       shade.data, shade.max_regs + 1)
        return (x1 - x0) * (y1 - y0) * (s1 - s0 + 1)


class Hybrid(_Base):
    """Radiosity for diffuse indirect light + ray-traced direct light and
    ideal specular paths (engine/radiosity/display.py)."""

    def __init__(self, ctx):
        _warn_back_view(ctx, "HYBRID")
        if not self._solve(ctx):
            return
        sc = ctx.scene
        m = sc.materials
        self.node_G = np.ascontiguousarray(self.sol.node_indirect())
        bc = m.base_color.astype(np.float64)
        self.rho_m = np.ascontiguousarray(np.clip(bc * ((1 - m.metallic) * (1 - m.transmission))[:, None], 0, 1))
        self.emit_m = np.ascontiguousarray(m.emission.astype(np.float64))
        self.mirror_m = np.ascontiguousarray(np.clip(m.mirror.astype(np.float64)
                                                     + bc * m.metallic[:, None], 0, 1))
        self.trans_m = np.ascontiguousarray(m.transmission.astype(np.float64))
        self.ior_m = np.ascontiguousarray(m.ior.astype(np.float64))
        self.lr = pack_radiosity_lights(self.lit_scene.lights)
        self.shade = sc.shader_table()
        self.spread = pixel_spread(sc.camera)
        self.light_samples = int(value(ctx.settings.options, "hybrid_light_samples"))
        # the plan's shadow test (0: no lamp ray, 2: side of plane where it proves
        # a lamp visible) and escaping mirror / glass rays; the solve's own rays
        # follow self.unoccluded
        self.vis, self.escape = plan_flags(ctx)
        if np.any((m.roughness > 0.05) & ((m.metallic > 0) | (m.transmission > 0))):
            ctx.left_out.append("glossy roughness (HYBRID traces ideal mirror/glass paths)")
        ctx.left_out.append("lamps seen in mirrors; mesh emitters' direct light comes from the "
                            "radiosity solution (patch resolution)")

    def render_rows(self, y0, y1, s0, s1):
        if self.sol is None:
            return 0
        c = self.ctx
        sc, f = c.scene, c.film
        x0, _, x1, _ = c.region
        hybrid_rows(c.bvh.data, c.cam, f.table, *self.grid, self.node_G, sc.material,
                    self.rho_m, self.emit_m, self.mirror_m, self.trans_m, self.ior_m, self.lr,
                    self.light_samples, c.settings.max_depth, sc.world_light()[0], f.width,
                    x0, x1, y0, y1, s0, s1, c.settings.seed,
                    f.sum, f.sum_sq, f.count, f.nonfinite, f.depth, f.normal_sum,
                    sc.vertices, sc.triangles, self.shn, sc.smooth, self.shade.data,
                    self.shade.max_regs + 1, self.spread, self.vis, self.escape)
        return (x1 - x0) * (y1 - y0) * (s1 - s0)


register_mode("RADIOSITY", Radiosity)
register_mode("HYBRID", Hybrid)
