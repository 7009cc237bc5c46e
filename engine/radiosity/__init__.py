"""Radiosity: diffuse interreflection on patches (Goral et al. 1984, Cohen &
Greenberg 1985, Cohen et al. 1988), view independent, shown with Gouraud
interpolation; the RADIOSITY and HYBRID modes (engine/integrators/radiosity.py).

Units: radiosity B, emission E and irradiances H, G are W/m² (radiosity,
not radiance); a Lambert surface shows radiance B / π.

``solve_scene(scene, bvh, options)`` runs the whole pipeline — patches (area
lights become emitting patches), the other lights shot once, form factors
(ray cast or hemicube; a stored matrix while
it fits ``ff_memory_mb``, else rows on the fly), the solver — and returns a
``RadiositySolution``.  Options (``RenderSettings.options``), with defaults:

  patch_size      None → a tenth of the scene's largest extent (m)
  ff_method       "raycast" | "hemicube"
  ff_samples      4      point pairs for near patch pairs (ray cast; square numbers)
  hemicube_res    128    pixels across the hemicube's top face
  hemicube_subdivide 1   m: the hemicube at the centres of m x m sub-triangles of
                  the sender, averaged (steps 1 and 5); 1 = the centroid alone
  normalize       "auto"  "all" where enclosure.prove_closed proves the scene closed,
                  else "over"; "over": rows summing above 1 are brought to 1; "all":
                  every row balanced to 1 (closed scenes); "none".  Both keep
                  reciprocity (formfactors.normalize_rows)
  symmetrize      False  average A_i F_ij and A_j F_ji (hemicube)
  solver          "auto" | "direct" | "cg" | "jacobi" | "gauss_seidel" | "sor" | "progressive"
                  (auto with a stored matrix: direct (float64 LU) up to
                  DIRECT_MAX_PATCHES = 2500, else CG where the matrix is reciprocal,
                  else direct where its float64 copy fits DIRECT_MEMORY_MB = 1024,
                  else Gauss–Seidel; without one progressive, substructured when
                  shoot_from allows; shoot_from "patches" → progressive)
  shoot_from      "auto"  progressive shooters: "elements" (every patch shoots),
                  "patches" (substructuring, Cohen et al. 1986: coarse patches of
                  about k² elements shoot to all elements, rows on the fly), "auto"
                  (patches when the matrix does not fit ff_memory_mb and k > 1)
  substructure    0      k, elements per coarse-patch edge; 0 = auto: k =
                  round(sqrt(P / shooters)) in 1..8
  shooters        1500   the coarse shooter count auto substructuring aims at
  area_lights     "patches" | "direct": area lights become emitting patches
                  (E = colour·P/A, ρ = 0, one-sided, invisible to the camera like
                  Cycles' default) or are shot once as direct light; a spread < 180°
                  is always shot once (stats["left_out"] says so)
  omega           1.0 (1.5 for "sor")
  tol             1e-4 relative error (Jacobi/GS/CG: the float64 residual must reach
                  tol·(1 − ‖ρF‖∞), since error ≤ residual / (1 − ‖ρF‖∞)), 1e-2 unshot
                  energy (progressive).  stats: "halt" (converged / stagnated /
                  iterations / time / cancel), "residual", "error_bound" (relative,
                  None where ‖ρF‖∞ ≥ 1), "row_sum" / "row_sum_raw" (after / before
                  normalisation, scene patches), "reciprocity" (relative
                  Σ_j |A_i F_ij − A_j F_ji| per row, max and total), "closed"
  max_iter        None → max(10000, 2 ln(1/tol)/(1 − ‖ρF‖∞)) sweeps / 50 P shots
  solve_time_limit 0 (s, 0 = none)
  ff_memory_mb    2048   the largest matrix stored (float32 P² bytes)
  light_samples   16     area-light samples per patch point when shooting lamps
  env_rays        64     rays per patch for the world's irradiance
  refine          0      adaptive refinement passes (split where node values jump)
  refine_threshold 0.15
  cache           True   reuse a solution while geometry/materials/lights match

Guards (issue 23: no silent wrong images).  Patches are one-sided: a face
seen from behind shows its front's radiosity, where Cycles shades both sides
(the RADIOSITY / HYBRID modes warn when the camera sees many faces from
behind: engine/integrators/radiosity.py).  Area lights smaller than
``MIN_LIGHT_SIZE`` (2**-12) of the scene's extent are meshed and sampled at
that size, their power kept (``clamp_light_sizes``, with a warning): below
it float32 corners can no longer carry the light's area (a 1e-10 m light came
out 400x too bright, a 1e-20 m one NaN); a light too large for the patch size
is refused before meshing with the patch-count estimate (patches.py,
MAX_PATCHES).  Emission whose radiosity could leave float32 (E / (1 - max ρ)
above 3.4e38) is refused with the material or light named, before the solve.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import cache as _cache
from . import emission as _em
from . import enclosure as _enc
from . import formfactors as _ff
from . import solvers as _sol
from .. import modespec as _modespec
from .display import bake_vertex_colors  # noqa: F401
from .patches import (Patches, default_patch_size, light_geometry, make_patches,  # noqa: F401
                      parent_of, refine_levels, substructure_levels)

# The radiosity options and their defaults (those of RADIOSITY's own, not every mode's):
# engine/modespec.py declares them (limits, docs)
DEFAULTS = {o.key: o.default for o in _modespec.SPECS["RADIOSITY"].options
            if set(o.modes) != set(_modespec.MODES)}


def options_from(settings_options):
    """The radiosity options (DEFAULTS updated by the known keys given)."""
    opt = dict(DEFAULTS)
    for k, v in (settings_options or {}).items():
        if k in opt:
            opt[k] = v
    return opt


@dataclass
class RadiositySolution:
    """A solved scene.  patches: ``Patches``; solution: ``solvers.Solution``;
    H_direct (P,3) irradiance from the lamps shot once, H_env (P,3) from the
    world and from the back faces of emissive meshes (both shot once), H_light_patches (P,3) the part of G that came straight from
    area-light patches (direct light, which HYBRID traces itself);
    stats: timings (s), memory (MB), convergence log, counts."""
    patches: Patches
    solution: _sol.Solution
    H_direct: np.ndarray
    H_env: np.ndarray
    H_light_patches: np.ndarray | None = None
    stats: dict = field(default_factory=dict)
    _node_rad: np.ndarray | None = None
    _node_ind: np.ndarray | None = None

    @property
    def B(self):
        return self.solution.B

    def display_B(self):
        """(P,3) radiosity with Cohen's ambient term added (progressive)."""
        s = self.solution
        return s.B + s.rho * s.ambient[None, :]

    def node_radiance(self):
        """(nodes,3) radiance B / π at the grid nodes (RADIOSITY's display)."""
        if self._node_rad is None:
            self._node_rad = self.patches.node_values(self.display_B()) / math.pi
        return self._node_rad

    def node_indirect(self):
        """(nodes,3) indirect irradiance G − H_light_patches + H_env + ambient at
        the nodes (HYBRID)."""
        if self._node_ind is None:
            s = self.solution
            g = s.G if self.H_light_patches is None else s.G - self.H_light_patches
            self._node_ind = self.patches.node_values(np.maximum(g, 0.0) + self.H_env + s.ambient[None, :])
        return self._node_ind


def _substructure_k(opt, P):
    """Elements per coarse-patch edge for substructured shooting (0/None: auto)."""
    k = opt["substructure"]
    if k:
        return max(1, int(k))
    # auto: P / k² ≈ opt["shooters"] coarse shooters, k in 1 .. 8
    return int(min(8, max(1, round(math.sqrt(P / max(1.0, float(opt["shooters"])))))))


def _no_lamps(patches):
    """Patches whose area-light patches are collapsed to a point, so the
    hemicube's z-buffer does not let a (transparent) lamp hide what is behind it."""
    if patches.light is None or not np.any(patches.light >= 0):
        return patches
    import dataclasses
    c = patches.corners.copy()
    lp = patches.light >= 0
    c[lp] = patches.centroid[lp][:, None, :]
    return dataclasses.replace(patches, corners=c)


def _light_columns(F, patches, FL, light_ids):
    """The area-light patches' part of a stored F: zeroes their rows and
    columns (so that row normalisation sees the scene only: a lamp is
    transparent, a patch sees the wall behind it as well as the lamp) and
    returns (lp, col) for ``F[:, lp] = col`` afterwards, col = F_jl =
    F_jL A_l / A_L from the accurate light factors FL (P, n).  Their rows stay
    0: light patches receive nothing."""
    lp = np.flatnonzero(patches.light >= 0) if patches.light is not None else np.zeros(0, np.int64)
    if lp.size == 0:
        return None
    pos = {int(L): i for i, L in enumerate(light_ids)}
    Li = np.array([pos[int(L)] for L in patches.light[lp]], np.int64)
    AL = np.bincount(patches.light[lp], weights=patches.area[lp])[patches.light[lp]]
    col = FL[:, Li] * (patches.area[lp] / AL)[None, :]           # (P, nlp) F_jl
    col[lp] = 0.0
    F[:, lp] = 0.0
    F[lp, :] = 0.0
    return lp, col.astype(F.dtype)


def _light_patch_irradiance(patches, FL, light_ids, sol, F):
    """(P,3) irradiance the area-light patches delivered (their shot part):
    what HYBRID subtracts from G because it ray traces the lamps itself."""
    out = np.zeros((patches.count, 3))
    if patches.light is None or not np.any(patches.light >= 0):
        return out
    lp = np.flatnonzero(patches.light >= 0)
    shot = sol.E[lp] - (sol.unshot[lp] if sol.unshot is not None else 0.0)
    if F is not None:
        return (F[:, lp].astype(np.float64) @ shot)
    for i, L in enumerate(light_ids):
        sel = patches.light[lp] == L
        a = patches.area[lp][sel]
        mean = (a[:, None] * shot[sel]).sum(axis=0) / a.sum()
        out += FL[:, i:i + 1] * mean[None, :]
    return out


SOLVERS = ("direct", "cg", "jacobi", "gauss_seidel", "sor", "progressive")
DIRECT_MAX_PATCHES = 2500   # auto: the largest system solved directly (LU 2500³·2/3 ≈ 10 GFLOP)
DIRECT_MEMORY_MB = 1024     # the largest float64 matrix (P² · 8 bytes) the direct solve builds


def _row_sum_stats(F, rows):
    if rows.size == 0:
        return {"min": 0.0, "max": 0.0, "mean": 0.0}
    rs = F[rows].sum(axis=1, dtype=np.float64)
    return {"min": float(rs.min()), "max": float(rs.max()), "mean": float(rs.mean())}


def _auto_solver(P, stats, opt):
    """auto with a stored matrix (module doc)."""
    fits = P * P * 8 / 2 ** 20 <= DIRECT_MEMORY_MB
    if P <= DIRECT_MAX_PATCHES and fits:
        return "direct"
    if stats.get("reciprocity", {}).get("max", 1.0) <= 1e-3:
        return "cg"
    return "direct" if fits else "gauss_seidel"


def _check_singular(F, rho, patches, stats):
    """A closed scene whose every reflecting patch has ρ·rowsum = 1 in some
    channel: (I − ρF) is singular, no finite radiosity exists.  Raise."""
    if not stats.get("closed") or stats.get("normalize") != "all":
        return
    scene = patches.light < 0 if patches.light is not None else np.ones(patches.count, bool)
    rs = np.empty(F.shape[0])
    _ff._row_sums(F, scene.astype(np.float64), rs)
    rs = rs[scene]
    active = rs >= 0.5                      # rows of the enclosure (formfactors.balance_rows)
    for ch in range(3):
        r = rho[scene, ch][active]
        if r.size and np.all(r * rs[active] >= 1.0 - 1e-9):
            raise ValueError(f"radiosity: the scene is closed ({stats.get('closed_why')}) and every "
                             f"surface reflects all light (ρ = {float(r.min()):g} in channel {'RGB'[ch]}): "
                             "(I − ρF) is singular, there is no finite radiosity.  Lower the albedo "
                             "below 1 or open the scene")


def _solve_stats(F, c, sol, stats, solver):
    """Residual, error bound and halt warnings of a finished solve."""
    stats["residual"] = sol.residual
    if F is not None and c is not None and solver != "progressive":
        sol.error_bound = _sol.error_bound(F, sol.rho, sol.E, sol.B, c)
    elif F is not None and c is not None:
        # progressive: the bound of what is displayed (B + ρ · ambient)
        D = sol.B + sol.rho * sol.ambient[None, :]
        sol.error_bound = _sol.error_bound(F, sol.rho, sol.E, D, c)
    stats["error_bound"] = sol.error_bound
    if sol.halt in ("stagnated", "iterations", "time"):
        eb = "unknown" if sol.error_bound is None else f"{sol.error_bound:.3g}"
        stats["warnings"].append(f"radiosity solver {solver} stopped ({sol.halt}) before its tolerance "
                                 f"after {sol.iterations} iterations: relative residual "
                                 f"{sol.residual if sol.residual is not None else float('nan'):.3g}, "
                                 f"error bound {eb}")


MIN_LIGHT_SIZE = 2.0 ** -12      # smallest area-light side, relative to the scene's extent
_F32_MAX = float(np.finfo(np.float32).max)


def clamp_light_sizes(scene):
    """(scene, warnings): ``scene`` with every area light whose side (object
    scale included) is below MIN_LIGHT_SIZE of the scene's extent grown to it,
    its power unchanged, and a warning per light (module doc); the scene
    itself where none is.  A light of size 0 is left alone (it emits nothing)."""
    from dataclasses import replace
    from ..scene import AREA_DISK, LIGHT_AREA
    lt = scene.lights
    lo, hi = scene.bounds()
    ext = float(np.max(hi - lo)) if lt.count else 0.0
    if not (ext > 0.0 and np.isfinite(ext)):
        return scene, []
    floor = MIN_LIGHT_SIZE * ext
    sx, sy = lt.size_x.astype(np.float64).copy(), lt.size_y.astype(np.float64).copy()
    warnings = []
    for i in np.flatnonzero(lt.kind == LIGHT_AREA):
        m = lt.matrix[i, :3, :3].astype(np.float64)
        ax, ay = np.linalg.norm(m[:, 0]), np.linalg.norm(m[:, 1])
        square = lt.shape[i] in (0, AREA_DISK)
        wx = ax * sx[i]
        wy = ay * (sx[i] if square else sy[i])
        if not (wx > 0.0 and wy > 0.0) or min(wx, wy) >= floor:
            continue
        if square:
            sx[i] *= floor / min(wx, wy)
        else:
            sx[i] *= max(1.0, floor / wx)
            sy[i] *= max(1.0, floor / wy)
        name = lt.names[i] if i < len(lt.names) else f"light {i}"
        warnings.append(f"radiosity: area light {name!r} is {wx:.3g} x {wy:.3g} m, below {floor:.3g} m "
                        f"({MIN_LIGHT_SIZE:g} of the scene's {ext:.3g} m extent): meshed and sampled at "
                        f"{floor:.3g} m, its power kept")
    if not warnings:
        return scene, []
    lights = replace(lt, size_x=sx.astype(lt.size_x.dtype), size_y=sy.astype(lt.size_y.dtype))
    return replace(scene, lights=lights), warnings


def _check_float32(scene, patches, E, rho):
    """Refuse emission whose radiosity could overflow float32 (module doc),
    naming the material or light that emits the most."""
    r = float(np.max(rho)) if rho.size else 0.0
    bound = E.max(axis=1) / (1.0 - r) if r < 1.0 else E.max(axis=1)
    if not bound.size or not (float(np.max(bound)) > _F32_MAX):
        return
    i = int(np.argmax(bound))
    li = int(patches.light[i]) if patches.light is not None else -1
    if li >= 0:
        lt = scene.lights
        what = f"light {lt.names[li]!r}" if li < len(lt.names) else f"light {li}"
        src = f"power {float(lt.power[li]):.3g} W"
    else:
        mi = int(patches.material[i])
        names = scene.materials.names
        what = f"material {names[mi]!r}" if mi < len(names) else f"material {mi}"
        src = f"emission {float(np.max(scene.materials.emission[mi])):.3g}"
    raise ValueError(f"radiosity: {what}: {src} makes a radiosity of up to {float(bound[i]):.3g} W/m² "
                     f"(emission {float(E[i].max()):.3g} W/m² over 1 - albedo {1.0 - r:.3g}), beyond "
                     f"float32's {_F32_MAX:.3g}: lower its strength (the image scales linearly)")


def _solve_once(scene, bvh, opt, patches, progress, cancel, stats, light_geo=None, light_bvh=None):
    """One solve on ``patches``.  ``bvh`` answers patch-to-patch visibility,
    ``light_bvh`` (default: the same) visibility to lights and the world — an
    empty BVH where the render plan proves nothing can block."""
    light_bvh = bvh if light_bvh is None else light_bvh
    t0 = time.perf_counter()
    P = patches.count
    matrix_mb = P * P * 4 / 2 ** 20
    stats["matrix_mb"] = matrix_mb
    store = matrix_mb <= float(opt["ff_memory_mb"])
    solver = opt["solver"]
    if solver not in ("auto",) + SOLVERS:
        raise ValueError(f"options.solver = {solver!r}: expected auto, " + ", ".join(SOLVERS))
    if solver == "auto":
        solver = "matrix" if store and opt["shoot_from"] != "patches" else "progressive"
    if not store and solver != "progressive":
        stats["warnings"].append(f"{P} patches need {matrix_mb:.0f} MB > ff_memory_mb: "
                                 f"{solver} replaced by progressive refinement on the fly")
        solver = "progressive"
    shoot_from = opt["shoot_from"]
    if shoot_from not in ("auto", "patches", "elements"):
        raise ValueError(f"options.shoot_from = {shoot_from!r}: expected auto, patches or elements")
    coarse = parent = None
    if solver == "progressive" and (shoot_from == "patches" or (shoot_from == "auto" and not store)):
        k = _substructure_k(opt, P)
        if k > 1 or shoot_from == "patches":
            lev_c, lev_f = substructure_levels(patches.tri_level, k)
            patches = make_patches(scene, patches.patch_size, levels=lev_f, lights=light_geo)
            coarse = make_patches(scene, patches.patch_size, levels=lev_c, lights=light_geo)
            parent = parent_of(patches, coarse)
            store = False
            P = patches.count
            stats["patches"] = P
            stats["matrix_mb"] = matrix_mb = P * P * 4 / 2 ** 20
            stats["substructure"] = {"k": int(k), "shooters": int(coarse.count), "elements": int(P)}
    stats["timings"]["patches"] = stats["timings"].get("patches", 0.0) + time.perf_counter() - t0
    t0 = time.perf_counter()
    k = max(1, int(round(math.sqrt(max(1, int(opt["ff_samples"])))))) ** 2
    pts = _ff.sample_points(patches, k)
    rho = _em.patch_albedo(scene, patches)
    pmask, _ = _em.patch_lights(scene, opt["area_lights"])
    light_ids = np.unique(patches.light[patches.light >= 0]) if patches.light is not None else np.zeros(0, int)
    H_dir = _em.direct_irradiance(scene, light_bvh, patches, pts, opt["light_samples"], mask=~pmask)
    H_env = H_sky_rays = _em.environment_irradiance(scene, light_bvh, patches, pts, opt["env_rays"])
    H_back, back_note = _em.back_emission_irradiance(scene, light_bvh, patches, pts, opt["light_samples"])
    if back_note:
        stats.setdefault("left_out", []).append(back_note)
    H_env = H_env + H_back      # shot once and added to HYBRID's indirect light, as the world's
    E = _em.patch_emission(scene, patches) + rho * (H_dir + H_env)
    _check_float32(scene, patches, E, rho)
    FL = _em.light_patch_factors(scene, light_bvh, patches, pts, light_ids, opt["light_samples"])
    stats["timings"]["emission"] = time.perf_counter() - t0
    stats["area_lights"] = opt["area_lights"]
    stats["light_patches"] = int(np.sum(patches.light >= 0)) if patches.light is not None else 0
    stats["light_power_w"] = float(np.sum(patches.area[:, None] * E * (patches.light >= 0)[:, None])) \
        if patches.light is not None else 0.0
    stats["solver"] = solver + ("" if coarse is None else " (substructured)")
    stats["ff_method"] = opt["ff_method"] if coarse is None else "raycast (element to patch)"
    stats["ff_stored"] = bool(store)
    area = patches.area
    F = None
    t0 = time.perf_counter()
    if store:
        prog = (lambda f: progress(0.1 + 0.6 * f, f"form factors {100 * f:.0f} %")) if progress else None
        if opt["ff_method"] == "hemicube":
            F = _ff.hemicube_matrix(_no_lamps(patches), opt["hemicube_res"], prog, cancel,
                                    subdivide=opt["hemicube_subdivide"])
        else:
            F = _ff.raycast_matrix(bvh, patches, pts, prog, cancel)
        if F is None:
            return None
        if opt["symmetrize"]:
            _ff.symmetrize(F, area)
        lcols = _light_columns(F, patches, FL, light_ids)
        scene_rows = np.flatnonzero(patches.light < 0) if patches.light is not None else np.arange(P)
        stats["row_sum_raw"] = _row_sum_stats(F, scene_rows)
        normalize = opt["normalize"]
        if normalize == "auto":
            normalize = "all" if stats.get("closed") else "over"
        if normalize not in ("over", "all", "none"):
            raise ValueError(f"options.normalize = {normalize!r}: expected auto, over, all or none")
        stats["normalize"] = normalize
        stats["rows_normalized"] = _ff.normalize_rows(F, normalize)
        if normalize != "all" and not scene.world_varies and np.any(np.asarray(scene.world) > 0):
            # A uniform sky sees each patch through what its form factors leave:
            # f_sky,i = 1 − Σ_j F_ij (scene patches; lamps do not block the world), so
            # that ρ = 1 walls come out at the sky's radiance exactly (the furnace
            # test) instead of with the escape rays' independent noise.
            H_sky = _em.sky_complement(scene, F, patches)
            E = E + rho * (H_sky - H_sky_rays)
            H_env = H_env + H_sky - H_sky_rays
            stats["sky"] = "1 - form-factor row sum (uniform world)"
        # the enclosure's rules, on the scene's patches (lamps are transparent: added below)
        stats["row_sum"] = _row_sum_stats(F, scene_rows)
        stats["reciprocity"] = _ff.reciprocity_stats(F, area, scene_rows)
        if lcols is not None:
            F[:, lcols[0]] = lcols[1]
        stats["peak_matrix_mb"] = F.nbytes / 2 ** 20
    else:
        stats["peak_matrix_mb"] = 0.0
    stats["timings"]["form_factors"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    tol = opt["tol"]
    max_iter = opt["max_iter"]
    c = None
    if store and F is not None:
        _check_singular(F, rho, patches, stats)
        c = _sol.contraction(F, rho)
        stats["contraction"] = c
        if solver == "matrix":
            solver = _auto_solver(P, stats, opt)
        stats["solver"] = solver
    if store and solver in ("jacobi", "gauss_seidel", "sor", "cg") and F is not None:
        # The error of an iterate is bounded by residual / (1 − ‖ρF‖∞): on a stiff
        # system (ρ → 1 in a closed room) a small residual is not a small error.
        # tol is made to bound the relative ERROR: the residual must reach tol·(1 − ‖ρF‖∞).
        # The residual is accumulated in float64, so the tolerance is reachable.
        if c < 1.0 - 1e-12:
            tol = (tol or 1e-4) * (1.0 - c)
            if max_iter is None and solver != "cg":
                # Jacobi needs about ln(1/tol)/(1 − ρ) sweeps; give it twice that
                max_iter = int(min(1e6, max(10000, 2 * math.log(1.0 / tol) / (1.0 - c))))
        else:
            stats["warnings"].append(f"‖ρF‖∞ = {c:.6f} >= 1: the residual bounds no error; "
                                     "the solve stops at the residual tolerance or the cap")
        stats["residual_tolerance"] = tol
    tl = float(opt["solve_time_limit"] or 0.0)
    if solver == "direct":
        mb = P * P * 8 / 2 ** 20
        if mb > DIRECT_MEMORY_MB:
            raise ValueError(f"solver 'direct' needs a {mb:.0f} MB float64 matrix > DIRECT_MEMORY_MB "
                             f"= {DIRECT_MEMORY_MB}: use cg or gauss_seidel")
        sol = _sol.direct(F, rho, E, area)
    elif solver == "cg":
        sol = _sol.cg(F, rho, E, area, tol or 1e-4, max_iter, tl, cancel,
                      groups=patches.surface[patches.tri])
    elif solver == "jacobi":
        sol = _sol.jacobi(F, rho, E, area, tol or 1e-4, max_iter or 10000, tl, cancel)
    elif solver in ("gauss_seidel", "sor"):
        omega = opt["omega"] or (1.5 if solver == "sor" else 1.0)
        sol = _sol.gauss_seidel(F, rho, E, area, float(omega), tol or 1e-4, max_iter or 10000, tl, cancel)
    elif coarse is not None:
        rows = _ff.CoarseRows(bvh, patches, pts, coarse, parent, FL, light_ids)
        sol = _sol.progressive_substructured(rho, E, area, parent, coarse.area, rows, tol=tol or 1e-2,
                                             max_iter=max_iter, time_limit=tl, cancel=cancel,
                                             row_normalize={"none": False, "all": "all"}.get(
                                                 opt["normalize"], True))
        stats["timings"]["form_factors"] = float("nan")   # inside the solve
    elif store:
        sol = _sol.progressive(rho, E, area, F=F, tol=tol or 1e-2, max_iter=max_iter,
                               time_limit=tl, cancel=cancel, closed=stats.get("normalize") == "all")
    else:
        if opt["ff_method"] == "hemicube":
            base = _ff.HemicubeRows(_no_lamps(patches), opt["hemicube_res"], opt["hemicube_subdivide"])
        else:
            def base(i, out):
                return _ff.raycast_row(bvh, patches, pts, i, out)
        lpos = {int(L): j for j, L in enumerate(light_ids)}
        AL = np.bincount(np.maximum(patches.light, 0), weights=area * (patches.light >= 0)) \
            if patches.light is not None else None

        is_light = patches.light >= 0 if patches.light is not None else np.zeros(P, bool)

        def row(i, out):
            L = int(patches.light[i]) if patches.light is not None else -1
            if L >= 0:              # an area-light patch: its accurate row, F_ij = A_j F_jL / A_L
                np.multiply(area, FL[:, lpos[L]] / AL[L], out=out)
                return out
            base(i, out)
            out[is_light] = 0.0     # light patches receive nothing (transparent lamps)
            return out
        sol = _sol.progressive(rho, E, area, row=row, tol=tol or 1e-2, max_iter=max_iter,
                               time_limit=tl, cancel=cancel,
                               row_normalize=opt["normalize"] != "none")
        stats["timings"]["form_factors"] = float("nan")   # inside the solve
    stats["timings"]["solve"] = time.perf_counter() - t0
    stats["iterations"] = sol.iterations
    stats["halt"] = sol.halt
    _solve_stats(F, c, sol, stats, solver)
    if sol.halt == "diverged" or not np.all(np.isfinite(sol.B)):
        raise FloatingPointError(f"radiosity solver {solver} diverged (row sums "
                                 f"{stats.get('row_sum')}, max rho {float(rho.max()):.3f})")
    H_lp = _light_patch_irradiance(patches, FL, light_ids, sol, F)
    return RadiositySolution(patches=patches, solution=sol, H_direct=H_dir, H_env=H_env,
                             H_light_patches=H_lp, stats=stats)


def solve_scene(scene, bvh=None, options=None, progress=None, cancel=None, unoccluded=(False, False)):
    """Patches → emission → form factors → solve (module doc).  Returns a
    ``RadiositySolution``, or None when ``cancel()`` fired during the form
    factors.  Uses and fills the module cache when options["cache"].

    unoccluded = (surfaces, lights): what the render plan proved cannot be
    blocked — patch-to-patch segments (a convex interior, or all geometry in
    one plane) and segments to lights and the world (the plan's shadow test
    0); those visibility rays are then not traced (an empty BVH answers)."""
    opt = options_from(options)
    # unoccluded is not part of the key: skipping rays that cannot hit gives the same solution
    key = _cache.scene_key(scene, {k: v for k, v in opt.items() if k != "cache"})
    if opt["cache"]:
        hit = _cache.get(key)
        if hit is not None:
            hit.stats["reused"] = True
            return hit
    from ..accel import build_bvh
    if bvh is None:
        bvh = build_bvh(scene.vertices, scene.triangles)
    empty = build_bvh(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32)) if any(unoccluded) else None
    surf_bvh = empty if unoccluded[0] else bvh
    light_bvh = empty if unoccluded[1] else bvh
    stats = {"timings": {}, "warnings": [], "left_out": [], "reused": False, "log": []}
    if unoccluded[0]:
        stats["left_out"].append("patch-to-patch visibility rays: the plan proves no surface can block another")
    if unoccluded[1]:
        stats["left_out"].append("visibility rays to lights and the world: the plan proves nothing can block them")
    closed, why = _enc.prove_closed(scene.vertices, scene.triangles)
    stats["closed"] = bool(closed)
    stats["closed_why"] = why
    t0 = time.perf_counter()
    pmask, notes = _em.patch_lights(scene, opt["area_lights"])
    stats["left_out"].extend(notes)
    light_geo = light_geometry(scene.lights, pmask) if pmask.any() else None
    patch_size = opt["patch_size"] if opt["patch_size"] else default_patch_size(scene)
    patches = make_patches(scene, patch_size, lights=light_geo)
    stats["timings"]["patches"] = time.perf_counter() - t0
    result = None
    for rpass in range(int(opt["refine"]) + 1):
        stats["patches"] = patches.count
        if progress:
            progress(0.05, f"{patches.count} patches")
        result = _solve_once(scene, surf_bvh, opt, patches, progress, cancel, stats, light_geo, light_bvh)
        if result is None:
            return None
        patches = result.patches
        stats["log"].extend(dict(r, refine_pass=rpass) for r in result.solution.log)
        if rpass == int(opt["refine"]):
            break
        lev, changed = refine_levels(patches, patches.node_values(result.display_B()),
                                     float(opt["refine_threshold"]))
        stats.setdefault("refined_triangles", []).append(changed)
        if changed == 0:
            break
        patches = make_patches(scene, patch_size, levels=lev, lights=light_geo)
    stats["patch_size"] = patches.patch_size
    if opt["cache"]:
        _cache.put(key, result)
    return result
