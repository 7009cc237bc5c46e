"""One entry point: ``render(scene, settings, progress=None, cancel=None)``.

The render loop is the same for every mode: build the acceleration structure,
let the mode's integrator prepare (radiosity solves here), then take samples
in passes over row chunks — each chunk a numba kernel call short enough
(~0.25 s) that cancel and progress stay responsive — until the sample count,
the time limit or the noise threshold is reached.  After every pass the
convergence log gets a row (time, samples, estimated RMSE from the per-pixel
variance), which is the "error against run time" of the mode.

Integrators register with ``register_mode(name, factory)``; a factory takes a
``RenderContext`` and returns an object with ``render_rows(y0, y1, s0, s1)``
(render rows [y0, y1) of the region for samples [s0, s1) into ctx.film,
returning the number of rays traced) and optionally ``samples_per_pixel``
(a fixed count for deterministic modes) and ``finish()``.
"""
from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass, field, asdict
from typing import Callable

import numpy as np

from .camera import pack_camera
from .film import FILTERS, Film
from .modespec import MODES, check_options, unread_options, value  # one declaration per mode
from .scene import Scene

ADAPTIVE_STEP = 16      # samples between two adaptive convergence checks
_REGISTRY: dict[str, Callable] = {}


def register_mode(name, factory):
    """Make ``name`` renderable by ``factory(ctx) -> integrator``."""
    if name not in MODES:
        raise ValueError(f"mode {name!r}: not one of {MODES}")
    _REGISTRY[name] = factory


def _load_builtin_modes():
    # Each integrator module registers itself on import; a module that is not
    # written yet is simply absent, and its mode is reported as not built.
    import importlib
    for mod in ("preview", "local", "whitted", "distributed", "radiosity", "path", "auto"):
        try:
            importlib.import_module(f"engine.integrators.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name != f"engine.integrators.{mod}":
                raise


def available_modes():
    """Names of the modes that are built and can render, in MODES order."""
    _load_builtin_modes()
    return [m for m in MODES if m in _REGISTRY]


@dataclass
class RenderSettings:
    """What to render and when to stop.

    mode: one of MODES.  samples: samples per pixel (the halt count).
    max_depth: ray-tree / path depth.  seed: stream seed (images are a pure
    function of scene, settings and seed).  time_limit: seconds, 0 = none.
    noise_threshold: adaptive sampling (0 = off).  In modes that sample per
    pixel adaptively (PATH; the integrator's ``adaptive`` attribute) a pixel
    stops once its error estimate (Film.adaptive_error, the form of Cycles'
    test) falls below the threshold, after adaptive_min_samples (0 = auto:
    max(4, ceil(16 / threshold^0.3)), 64 at 0.01) and checked every
    ADAPTIVE_STEP samples; a converged pixel's unconverged neighbours keep
    it sampling (a 3×3 dilation of the unconverged set), and the render halts
    ("noise") when no pixel is left.  In the other modes the whole image
    stops when the estimated relative RMSE falls below it.  filter / filter_width: pixel filter.
    threads: numba threads (0 = all).  shading: AUTO/FLAT/GOURAUD/PHONG;
    model: PHONG/BLINN_PHONG (classic modes).  shadows: shadow rays in LOCAL.
    aa_pattern: GRID/RANDOM/JITTERED.  cutoff: ray-tree contribution cut-off.
    options: mode-specific extras, declared in engine/modespec.py (``illum modes
    --options``): a key no mode has is a ValueError with a did-you-mean, a value
    of the wrong type or out of range a ValueError naming it, and a key the
    chosen mode does not read a warning in ``stats["warnings"]``.
    """
    mode: str = "AUTO"
    samples: int = 16
    max_depth: int = 8
    seed: int = 0
    time_limit: float = 0.0
    noise_threshold: float = 0.0
    adaptive_min_samples: int = 0
    filter: str = "BLACKMAN_HARRIS"
    filter_width: float = 1.5
    threads: int = 0
    shading: str = "AUTO"
    model: str = "PHONG"
    shadows: bool = False
    aa_pattern: str = "JITTERED"
    cutoff: float = 1e-3
    options: dict = field(default_factory=dict)

    def validate(self):
        self.mode = str(self.mode).upper()
        if self.mode not in MODES:
            raise ValueError(f"settings.mode = {self.mode!r}: expected one of {MODES}")
        if int(self.samples) != self.samples or self.samples < 1:
            raise ValueError(f"settings.samples = {self.samples}: must be a positive integer")
        self.samples = int(self.samples)
        if int(self.max_depth) != self.max_depth or self.max_depth < 0:
            raise ValueError(f"settings.max_depth = {self.max_depth}: must be an integer >= 0")
        self.max_depth = int(self.max_depth)
        if int(self.adaptive_min_samples) != self.adaptive_min_samples or self.adaptive_min_samples < 0:
            raise ValueError(f"settings.adaptive_min_samples = {self.adaptive_min_samples}: must be an integer >= 0")
        self.adaptive_min_samples = int(self.adaptive_min_samples)
        for name in ("time_limit", "noise_threshold", "cutoff"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"settings.{name} = {v}: must be a finite number >= 0")
        fw = self.filter_width
        if isinstance(fw, bool) or not isinstance(fw, numbers.Real) or not (0.01 <= fw <= 10.0):
            raise ValueError(f"settings.filter_width = {fw!r}: must be a number in [0.01, 10] pixels "
                             f"(Cycles' limits)")
        self.filter_width = float(fw)
        if isinstance(self.threads, bool) or int(self.threads) != self.threads or self.threads < 0:
            raise ValueError(f"settings.threads = {self.threads!r}: must be an integer >= 0 (0 = all)")
        self.threads = int(self.threads)
        if self.filter not in FILTERS:
            raise ValueError(f"settings.filter = {self.filter!r}: expected one of {FILTERS}")
        if self.shading not in ("AUTO", "FLAT", "GOURAUD", "PHONG"):
            raise ValueError(f"settings.shading = {self.shading!r}: expected AUTO, FLAT, GOURAUD or PHONG")
        if self.model not in ("PHONG", "BLINN_PHONG"):
            raise ValueError(f"settings.model = {self.model!r}: expected PHONG or BLINN_PHONG")
        if self.aa_pattern not in ("GRID", "RANDOM", "JITTERED"):
            raise ValueError(f"settings.aa_pattern = {self.aa_pattern!r}: expected GRID, RANDOM or JITTERED")
        if self.options is not None and not isinstance(self.options, dict):
            raise ValueError(f"settings.options = {self.options!r}: expected a dict")
        self.options = check_options(self.mode, self.options)
        return self


@dataclass
class ProgressEvent:
    fraction: float
    phase: str
    message: str
    samples: int = 0
    _film: Film | None = None

    def image(self):
        """The current estimate (H,W,4) float32, or None before the first sample."""
        return None if self._film is None else self._film.image()


@dataclass
class RenderOutput:
    image: np.ndarray                   # (H,W,4) float32 linear RGBA, top row first
    passes: dict                        # Cycles pass names -> (H,W,C) float32
    stats: dict                         # timings, rays, samples, left_out, warnings
    log: list                           # convergence rows: time, samples, rmse_estimate
    cancelled: bool = False


@dataclass
class RenderContext:
    """What an integrator sees: the scene, its BVH, the packed camera, the
    film, the region, and where to put stats and left-out features."""
    scene: Scene
    settings: RenderSettings
    bvh: object
    cam: np.ndarray
    film: Film
    region: tuple                       # (x0, y0, x1, y1) pixels, rows top-first
    stats: dict
    left_out: list                      # strings: features skipped and why
    cancel: Callable[[], bool]
    progress: Callable[[float, str], None]
    plan: object = None                 # engine.plan.RenderPlan: what the scene can use
    accel: object = None                # engine.accel.instance.SceneAccel (base BVH + instances)

    def scene_accel(self):
        """The SceneAccel of the scene (built from ``bvh`` when a caller made the
        context without one, as the benchmarks do)."""
        if self.accel is None:
            from .accel.instance import SceneAccel
            self.accel = SceneAccel.build(self.scene, base=self.bvh)
        return self.accel

    def shadow_mode(self):
        """How to test visibility to lights: 1 = shadow rays; 0 = nothing can
        block a light; 2 = one closed convex body seen and lit from outside:
        blocked exactly when the light is behind the viewer-facing geometric
        plane (no ray needed).  Records what was skipped in left_out."""
        if self.skip("shadows"):
            return 2 if getattr(self.plan, "shadow_test", "rays") == "side" else 0
        return 1

    def skip(self, feature):
        """True when the plan says ``feature`` is not needed; records it in
        left_out (once) so the user sees what was skipped and why."""
        if self.plan is None or getattr(self.plan, feature, True):
            return False
        why = f"{feature.replace('_', ' ')}: {self.plan.reasons.get(feature, 'not needed')}"
        if why not in self.left_out:
            self.left_out.append(why)
        return True


def region_of(cam):
    """Pixel region (x0, y0, x1, y1) of the render border; rows counted from the top."""
    W, H = cam.width, cam.height
    xmin, ymin, xmax, ymax = cam.border
    x0, x1 = int(math.floor(xmin * W + 0.5)), int(math.floor(xmax * W + 0.5))
    y0, y1 = H - int(math.floor(ymax * H + 0.5)), H - int(math.floor(ymin * H + 0.5))
    x1, y1 = max(x1, x0 + 1), max(y1, y0 + 1)
    return max(0, x0), max(0, y0), min(W, x1), min(H, y1)


def _bounce_limit_bias(scene, settings, stats):
    """A warning naming what the bounce limit cuts in a closed scene (issue 17):
    a path of d bounces has d + 2 emitting vertices, so of the furnace answer
    E/(1 − ρ) the fraction ρ^(d+2) is missing (biased low, as Cycles at its cap)."""
    from .radiosity.enclosure import prove_closed
    d = int(settings.max_depth)
    db = settings.options.get("diffuse_bounces")
    if db is not None:
        d = min(d, int(db))
    m = scene.materials
    used = np.unique(scene.material) if scene.triangle_count else np.zeros(0, np.int64)
    if used.size == 0:
        return
    rho = float(np.max(m.kd[used]))
    if not 0.0 < rho or rho ** (d + 2) < 0.01 or not prove_closed(scene.vertices, scene.triangles)[0]:
        return
    if rho >= 1.0:
        stats["bounce_limit_bias"] = 1.0
        stats["warnings"].append(
            f"albedo {rho:g} in a closed scene: no light is ever absorbed, so the image grows with the "
            f"bounce limit ({d} here) without bound (Cycles the same); RADIOSITY refuses it as singular")
        return
    need = int(np.ceil(np.log(0.01) / np.log(rho))) - 2
    stats["bounce_limit_bias"] = rho ** (d + 2)
    stats["warnings"].append(
        f"bounce limit {d} in a closed scene of albedo up to {rho:g}: paths past {d} bounces are cut, "
        f"so up to ρ^(d+2) = {100 * rho ** (d + 2):.3g} % of the light is missing (biased low, as Cycles "
        f"at its cap); a limit of {need} bounces keeps it under 1 %, RADIOSITY solves it exactly")


def render(scene: Scene, settings: RenderSettings | None = None, progress=None, cancel=None) -> RenderOutput:
    """Render ``scene``; see the module docstring.  ``progress(event)`` gets a
    ProgressEvent; ``cancel()`` returning True stops within one chunk and the
    partial image is returned with ``cancelled=True``."""
    settings = (settings or RenderSettings()).validate()
    if not isinstance(scene, Scene):
        raise ValueError("scene: expected an engine.Scene")
    _load_builtin_modes()
    mode = settings.mode
    if mode == "AUTO" and "AUTO" not in _REGISTRY:
        # Until the planner picks per scene (engine/plan.py), AUTO falls back
        # to the most complete mode that is built.
        for m in ("PATH", "HYBRID", "WHITTED", "LOCAL", "PREVIEW"):
            if m in _REGISTRY:
                mode = m
                break
    if mode not in _REGISTRY:
        raise ValueError(f"mode {mode!r} is not built yet; available: {available_modes()}")

    import numba
    if settings.threads:
        numba.set_num_threads(max(1, min(int(settings.threads), numba.config.NUMBA_NUM_THREADS)))
    cancel = cancel or (lambda: False)
    t_start = time.perf_counter()
    stats = {"mode": mode, "requested_mode": settings.mode, "timings": {},
             "warnings": list(scene.warnings), "dropped_degenerate": scene.dropped_degenerate,
             "triangles": scene.triangle_count, "threads": numba.get_num_threads()}
    left_out: list = []
    for k, readers in unread_options(settings.mode, settings.options).items():
        stats["warnings"].append(f"settings.options[{k!r}] is not read by {settings.mode} "
                                 f"(it is an option of {', '.join(readers)}): ignored")

    def emit(fraction, phase, message="", samples=0, film=None):
        if progress is not None:
            progress(ProgressEvent(float(min(max(fraction, 0.0), 1.0)), phase, message, samples, film))

    # ---- instancing: traced as instances unless the mode needs per-instance data
    from .plan import RenderPlan, flatten_reason, make_plan
    prune = settings.options.get("prune", True)     # False renders with every feature on (comparisons)
    t0 = time.perf_counter()
    plan = make_plan(scene, settings) if prune else RenderPlan()
    if scene.instances is not None:
        effective = mode
        if mode == "AUTO" and "AUTO" in _REGISTRY:
            from .integrators.auto import choose
            effective = choose(scene, plan)[0]
        why = flatten_reason(scene, settings, effective)
        stats["instances"] = {"count": scene.instances.count, "flattened": why is not None,
                              "flattened_triangles": scene.flattened_triangle_count}
        if why is not None:
            left_out.append(f"instancing: {why}, so the instances were flattened "
                            f"({scene.flattened_triangle_count} triangles)")
            scene = scene.flattened()
            stats["triangles"] = scene.triangle_count
            plan = make_plan(scene, settings) if prune else RenderPlan()
    stats["timings"]["plan"] = time.perf_counter() - t0
    stats["plan"] = plan.as_dict()

    # ---- acceleration structure ---------------------------------------------
    emit(0.0, "bvh", "building BVH")
    t0 = time.perf_counter()
    from .accel.instance import SceneAccel
    accel = SceneAccel.build(scene)
    bvh = accel.base
    stats["timings"]["bvh"] = time.perf_counter() - t0

    # ---- node materials: what their closures leave out (engine/shader) ------
    table = scene.shader_table()
    for msg in table.left_out():
        left_out.append(msg)
    if table.uses("anisotropic") and mode not in ("PATH", "AUTO"):
        left_out.append(f"anisotropy: {mode}'s Phong lobes have no axis; the anisotropic GGX "
                        "lobes are shaded with α = sqrt(α_x α_y) (PATH models them)")
    stats["shader"] = table.stats()
    stats["world"] = dict(scene.world_light()[1])       # uniform, or a program and its map

    cam = scene.camera
    film = Film(cam.width, cam.height, settings.filter, settings.filter_width)
    film.opaque = not bool(value(settings.options, "film_transparent"))   # as Cycles
    region = region_of(cam)
    ctx = RenderContext(scene, settings, bvh, pack_camera(cam), film, region, stats, left_out,
                        cancel, lambda f, msg: emit(f, "prepare", msg), plan, accel)

    # ---- mode preparation (e.g. a radiosity solve) ---------------------------
    t0 = time.perf_counter()
    integrator = _REGISTRY[mode](ctx)
    holdout = None
    if not getattr(integrator, "handles_holdout", False):
        from .integrators.holdout import HoldoutPass
        holdout = HoldoutPass.make(ctx)
    stats["timings"]["prepare"] = time.perf_counter() - t0
    if mode in ("PATH", "AUTO"):
        _bounce_limit_bias(scene, settings, stats)
    total = int(getattr(integrator, "samples_per_pixel", settings.samples))
    stats["samples_requested"] = total

    # ---- sample passes over row chunks -------------------------------------
    x0, y0, x1, y1 = region
    rows = y1 - y0
    t_render = time.perf_counter()
    log = []
    rays = 0
    done = 0
    cancelled = False
    chunk_rows = max(2, min(rows, 8))
    pass_size = 1
    adaptive = bool(settings.noise_threshold) and bool(getattr(integrator, "adaptive", False))
    min_adaptive = adaptive_min_samples(settings) if adaptive else 0
    if adaptive:
        stats["adaptive"] = {"threshold": settings.noise_threshold, "min_samples": min_adaptive,
                             "step": ADAPTIVE_STEP}
    while done < total and not cancelled:
        if adaptive:        # passes end at the minimum and then every ADAPTIVE_STEP samples
            pass_size = min(pass_size, min_adaptive - done) if done < min_adaptive else ADAPTIVE_STEP
        s0, s1 = done, min(total, done + pass_size)
        y = y0
        while y < y1:
            ye = min(y1, y + chunk_rows)
            tc = time.perf_counter()
            rays += int(integrator.render_rows(y, ye, s0, s1) or 0)
            if holdout is not None:
                rays += holdout.rows(y, ye, s0, s1)
            dt = time.perf_counter() - tc
            # Aim for ~0.25 s per kernel call: responsive cancel and progress.
            per_row = dt / max(1, ye - y)
            chunk_rows = int(min(rows, max(2, 0.25 / max(per_row, 1e-6))))
            y = ye
            frac = (s0 + (s1 - s0) * (y - y0) / max(rows, 1)) / total
            emit(frac, "render", f"sample {s1}/{total}", s0, film)
            if cancel() or (settings.time_limit and time.perf_counter() - t_start > settings.time_limit):
                cancelled = cancel()
                break
        if y < y1:          # interrupted inside a pass
            break
        done = s1
        elapsed = time.perf_counter() - t_render
        err = _rmse_estimate(film, region)
        row = {"time": elapsed, "samples": done, "rays": rays, "rmse_estimate": err}
        if adaptive:
            if done >= min_adaptive:
                update_active(film, region, settings.noise_threshold)
            row["active_pixels"] = float(film.active[y0:y1, x0:x1].mean())
        log.append(row)
        if adaptive:
            if row["active_pixels"] == 0.0:
                stats["halt"] = "noise"
                break
        elif settings.noise_threshold and done >= 4 and err is not None:
            mean = float(np.mean(film.image()[y0:y1, x0:x1, :3]))
            if mean > 0 and err / mean < settings.noise_threshold:
                stats["halt"] = "noise"
                break
        if settings.time_limit and time.perf_counter() - t_start > settings.time_limit:
            stats["halt"] = "time"
            break
        pass_size = min(max(1, done), 64)
    stats.setdefault("halt", "cancel" if cancelled else ("samples" if done >= total else "time"))
    if hasattr(integrator, "finish"):
        integrator.finish()
    t_end = time.perf_counter()
    stats["timings"]["render"] = t_end - t_render
    stats["timings"]["total"] = t_end - t_start
    stats["samples"] = done
    if adaptive:
        n = film.count[y0:y1, x0:x1]
        stats["adaptive"].update(mean_samples=float(n.mean()), min_pixel_samples=int(n.min()),
                                 max_pixel_samples=int(n.max()),
                                 converged_pixels=float(1.0 - film.active[y0:y1, x0:x1].mean()))
    stats["rays"] = rays
    stats["rays_per_second"] = rays / max(t_end - t_render, 1e-9)
    stats["nonfinite_samples"] = int(film.nonfinite[:, 0].sum())
    stats["clamped_samples"] = int(film.nonfinite[:, 1].sum())
    if stats["nonfinite_samples"]:           # never silent (issue 23)
        stats["warnings"].append(f"{stats['nonfinite_samples']} samples were NaN or infinite and were "
                                 f"dropped (their pixels average the rest)")
    if stats["clamped_samples"]:
        from .film import SAMPLE_MAX
        stats["warnings"].append(f"{stats['clamped_samples']} samples exceeded {SAMPLE_MAX:g} W/(sr m²) "
                                 f"and were clamped to it")
    if settings.options.get("denoising_passes") and "Denoising Albedo" not in film.extra:
        left_out.append(f"denoising passes: {mode} does not write them (PATH does); a denoiser "
                        f"gets no albedo / normal guides")
    stats["left_out"] = left_out
    emit(1.0, "done", "done", done, film)

    image = film.image()
    # Outside the render border the image is transparent black, as in Blender.
    return RenderOutput(image=image, passes=film.passes(), stats=stats, log=log, cancelled=cancelled)


def adaptive_min_samples(settings):
    """The samples every pixel takes before its first convergence check."""
    if settings.adaptive_min_samples:
        return settings.adaptive_min_samples
    return max(4, math.ceil(16.0 / settings.noise_threshold ** 0.3))


def update_active(film, region, threshold):
    """Mark converged pixels of ``region`` inactive: error below ``threshold``
    and no unconverged pixel among the 8 neighbours.  Pixels never come back."""
    x0, y0, x1, y1 = region
    bad = film.adaptive_error()[y0:y1, x0:x1] >= threshold
    grown = bad.copy()
    grown[1:, :] |= bad[:-1, :]
    grown[:-1, :] |= bad[1:, :]
    g2 = grown.copy()
    g2[:, 1:] |= grown[:, :-1]
    g2[:, :-1] |= grown[:, 1:]
    film.active[y0:y1, x0:x1] &= g2.astype(np.uint8)


def _rmse_estimate(film, region):
    """Estimated RMSE of the image from the per-pixel variance of the mean."""
    x0, y0, x1, y1 = region
    n = film.count[y0:y1, x0:x1]
    if n.min() < 2:
        return None
    return float(np.sqrt(np.mean(film.variance()[y0:y1, x0:x1])))


def settings_dict(settings: RenderSettings):
    return asdict(settings)
