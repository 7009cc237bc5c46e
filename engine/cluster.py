"""Rendering on a Dask cluster: frames as tasks, stills split into tiles.

Dask distributed (the ``cluster`` extra: ``pip install illum[cluster]``) is the engine:
a ``Client`` submits tasks to a scheduler — ``local:N`` starts a ``LocalCluster`` of N
worker processes on this machine, ``tcp://HOST:8786`` joins an existing one (``dask
scheduler`` / ``dask worker tcp://HOST:8786``).  There is no scheduler, queue or
transport of illum's own here: only the split of the work, the check of the workers
and the merge of what comes back.

* **Frames are tasks.**  The client exports each frame to an ``engine.Scene`` (a .blend
  or a builder needs bpy, which only the client has; workers need numpy + numba) and
  submits ``render(scene, settings)`` with the scene as the task's argument, so the
  scheduler keeps it and re-runs the task on another worker if one dies.  At most
  ``2 x workers`` frames are in flight: the client exports the next frame while the
  workers render.  Each finished frame is written at once, atomically (a temporary
  file renamed onto the name), with a sidecar ``OUT.illum.json`` holding the hash of
  everything that determines the image; ``resume`` skips frames whose file and hash
  are there.
* **A still is split into tiles** of its render region: the scene is scattered once to
  every worker (``broadcast``: a worker that dies loses no data), each task renders its
  tile as a render border.  Every (pixel, sample, dimension) draws from its own stream
  and the film sums each pixel's samples in sample order, so a tile's pixels are the
  single-machine render's bit for bit.  Adaptive sampling (``noise_threshold``, per
  pixel) looks at the 3 x 3 neighbourhood at every convergence check, so a pixel's
  history depends on pixels up to one more pixel away per check: each tile is rendered
  with a halo as wide as the number of checks and cropped — exact again.  A
  whole-image stop (time limit; the noise threshold of modes without per-pixel
  adaptive sampling) depends on every pixel and is refused.
* **Workers are checked before any work**: each must import the engine and numba and
  carry the same engine (a hash of its sources) and numba / numpy versions as the
  client, else a ``ValueError`` names the worker; every task checks again (a worker
  that joins later is refused too).

Splitting a still by sample ranges (each worker samples [s0, s1) of the whole image,
the client adds the sums) is not done: the film adds each pixel's samples one after
the other in float32, and partial sums added afterwards round differently, so that
merge could not equal the single-machine render bit for bit.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

_FINGERPRINT = None     # the engine's source hash, computed once per process


def _dask():
    """The Dask distributed names this module uses, or a ValueError with the install line."""
    try:
        from dask import distributed
    except ImportError as exc:
        raise ValueError(f"rendering on a cluster needs Dask distributed: install illum's [cluster] extra "
                         f"(pip install 'illum[cluster]', i.e. 'dask[distributed]') ({exc})") from None
    return distributed


# ---------------------------------------------------------------- workers
def engine_fingerprint():
    """sha256 (hex, 16 digits) of the engine's Python sources: two processes with the same
    value run the same kernels."""
    global _FINGERPRINT
    if _FINGERPRINT is None:
        h = hashlib.sha256()
        root = Path(__file__).resolve().parent
        for p in sorted(root.rglob("*.py")):
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
        _FINGERPRINT = h.hexdigest()[:16]
    return _FINGERPRINT


def worker_info():
    """What a worker runs (called on every worker by ``check_workers``)."""
    import platform
    import socket
    info = {"engine": engine_fingerprint(), "numpy": np.__version__, "pid": os.getpid(),
            "host": socket.gethostname(), "python": platform.python_version()}
    try:
        import numba
        info["numba"] = numba.__version__
        info["threads"] = numba.config.NUMBA_NUM_THREADS
    except ImportError as exc:
        info["numba"] = None
        info["numba_error"] = str(exc)
    return info


_COMPARED = ("engine", "numba", "numpy")


def client_info():
    return {k: v for k, v in worker_info().items() if k in _COMPARED}


def check_workers(client):
    """{worker address: worker_info()} after checking every worker against this process;
    a ValueError names the first worker that cannot render what this process would."""
    infos = client.run(worker_info, on_error="return")
    if not infos:
        raise ValueError(f"cluster {client.scheduler.address}: no workers are connected")
    mine = client_info()
    for addr, info in sorted(infos.items()):
        if isinstance(info, BaseException):
            raise ValueError(f"cluster worker {addr}: cannot run the engine "
                             f"({type(info).__name__}: {info}); install illum and numba there")
        if info.get("numba") is None:
            raise ValueError(f"cluster worker {addr}: numba is not importable "
                             f"({info.get('numba_error', 'missing')}); install numba there")
        for k in _COMPARED:
            if info.get(k) != mine[k]:
                raise ValueError(f"cluster worker {addr} ({info.get('host')}): {k} {info.get(k)} differs "
                                 f"from this machine's {mine[k]}: refused (its images would not be the "
                                 f"same); install the same illum there")
    return infos


def _here():
    """(address, pid) of the worker running the current task."""
    try:
        return _dask().get_worker().address, os.getpid()
    except ValueError:          # not on a worker (a direct call)
        return "local", os.getpid()


def _check_self(expected):
    mine = client_info()
    if mine != expected:
        addr = _here()[0]
        diff = ", ".join(f"{k} {mine[k]} vs {expected[k]}" for k in _COMPARED if mine[k] != expected[k])
        raise ValueError(f"cluster worker {addr}: refused ({diff} on the client)")


def connect(address, timeout=30):
    """(Client, close()) for ``local:N`` (a LocalCluster of N worker processes here) or a
    scheduler address (``tcp://HOST:8786``, given up after ``timeout`` seconds)."""
    d = _dask()
    address = str(address)
    if address.startswith("local:"):
        n = address[len("local:"):]
        if not n.isdigit() or int(n) < 1:
            raise ValueError(f"--cluster {address!r}: expected local:N with N >= 1 workers")
        cluster = d.LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True,
                                 dashboard_address=":0")
        client = d.Client(cluster)

        def close():
            client.close()
            cluster.close()
        return client, close
    if "://" not in address and ":" not in address:
        raise ValueError(f"--cluster {address!r}: expected local:N or a scheduler address tcp://HOST:PORT")
    try:
        client = d.Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"--cluster {address}: cannot reach the scheduler ({exc})") from None
    return client, client.close


def local_threads(address, n_workers):
    """numba threads per worker for ``local:N`` (this machine's cores split between the N
    processes, so that they do not oversubscribe it); None (numba's default, every core of
    the worker's machine) for a remote scheduler."""
    if str(address).startswith("local:"):
        return max(1, (os.cpu_count() or 1) // max(1, int(n_workers)))
    return None


# ---------------------------------------------------------------- tasks
def _render_task(scene, settings, expected, crop=None, border=None, solution=None):
    """Run on a worker: render ``scene`` with ``settings`` (a dict) and return arrays and
    stats; ``border`` (y0, y1, x0, x1) renders only those pixels (a render border), ``crop``
    (the same form) keeps only that part of the image and passes; ``solution`` (key,
    RadiositySolution) is put in the worker's radiosity cache first, so RADIOSITY / HYBRID
    display it instead of solving again."""
    _check_self(expected)
    if solution is not None:
        from .radiosity import cache
        if cache.get(solution[0]) is None:
            cache.put(*solution)
    if border is not None:
        scene = _bordered(scene, *border)
    from .render import RenderSettings, render
    addr, pid = _here()
    t0 = time.perf_counter()
    out = render(scene, RenderSettings(**settings))
    dt = time.perf_counter() - t0
    if settings.get("noise_threshold") and crop is not None and "adaptive" not in out.stats:
        raise ValueError(f"noise threshold in mode {out.stats['mode']}: it stops the whole image at once "
                         f"(no per-pixel adaptive sampling), which tiles cannot reproduce; render the still "
                         f"on one machine")
    image, passes = out.image, out.passes
    if crop is not None:
        y0, y1, x0, x1 = crop
        image = image[y0:y1, x0:x1].copy()
        passes = {k: v[y0:y1, x0:x1].copy() for k, v in passes.items()}
    return {"image": image, "passes": passes, "stats": out.stats, "log": out.log, "worker": addr,
            "pid": pid, "seconds": dt, "cancelled": out.cancelled}


# ---------------------------------------------------------------- radiosity
def radiosity_key(scene, settings):
    """The radiosity cache key (engine/radiosity/cache.py) a render of ``scene`` with
    ``settings`` (a RenderSettings) solves under, or None when it solves nothing to share:
    a mode other than RADIOSITY / HYBRID, or Reuse Solution off.  It repeats what
    ``render`` and the integrator do before ``solve_scene``: instances flattened, the
    render's time limit bounding the solve.  The key leaves the camera out (a solution is
    view independent), so frames where only the camera moves share one key."""
    if settings.mode not in ("RADIOSITY", "HYBRID"):
        return None
    from .radiosity import cache, options_from
    opt = options_from(settings.options)
    if not opt["cache"]:
        return None
    tl = float(settings.time_limit or 0.0)
    if tl > 0 and not (opt["solve_time_limit"] and opt["solve_time_limit"] <= tl):
        opt["solve_time_limit"] = tl
    if scene.instances is not None:
        from .plan import flatten_reason
        if flatten_reason(scene, settings, settings.mode) is not None:
            scene = scene.flattened()
    return cache.scene_key(scene, {k: v for k, v in opt.items() if k != "cache"})


def solve_radiosity(scene, settings, expected=None):
    """(key, RadiositySolution) that ``render(scene, settings)`` would solve, or None (see
    ``radiosity_key``).  It runs ``render`` itself on one pixel (a 1 x 1 render border):
    the solve then goes through exactly the single-machine path (plan, BVH, instancing,
    options) and lands in this process's cache, from where it is taken.  Runs on the client
    (a still) or as a task on one worker (frames; ``expected`` checks the worker)."""
    from .render import RenderSettings, render
    if isinstance(settings, dict):
        settings = RenderSettings(**settings)
    if expected is not None:
        _check_self(expected)
    key = radiosity_key(scene, settings)
    if key is None:
        return None
    from .radiosity import cache
    if cache.get(key) is None:
        x0, y0, _, _ = _region(scene)
        out = render(_bordered(scene, y0, y0 + 1, x0, x0 + 1), settings)
        if out.stats.get("radiosity_cancelled"):
            raise ValueError("radiosity solve cancelled")
    sol = cache.get(key)
    if sol is None:         # the key above no longer follows the integrator's: say so, never guess
        raise ValueError(f"radiosity solution of {settings.mode} not found under cluster.radiosity_key "
                         f"(engine/cluster.py and engine/integrators/radiosity.py disagree)")
    return key, sol


def _all_threads(settings):
    """``settings`` with every thread of this process: the client solves while the workers
    wait (the solution does not depend on the thread count)."""
    import dataclasses
    import numba
    return dataclasses.replace(settings, threads=numba.config.NUMBA_NUM_THREADS)


def _region(scene):
    from .render import region_of
    return region_of(scene.camera)


def throughput(records):
    """Per worker: tasks, seconds rendering, and the work per second (frames or pixel-samples)."""
    per = {}
    for r in records:
        w = per.setdefault(r["worker"], {"tasks": 0, "seconds": 0.0, "units": 0.0})
        w["tasks"] += 1
        w["seconds"] += r["seconds"]
        w["units"] += r["units"]
    for w in per.values():
        w["units_per_second"] = w["units"] / max(w["seconds"], 1e-9)
    return per


def _wait_some(futures, cancel, poll=0.2, once=False):
    """The futures that are done, waiting until one is or ``cancel()`` is true (``once``:
    for at most ``poll`` seconds)."""
    wait = _dask().wait
    while True:
        try:
            done, _ = wait(futures, timeout=poll, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        if done or once or cancel():
            return done


# ---------------------------------------------------------------- frames
def parse_frames(text, step=1):
    """[frames] from '1-250' or '7' (inclusive), every ``step``-th."""
    text = str(text).strip()
    try:
        a, _, b = text.partition("-") if not text.startswith("-") else (text, "", "")
        first, last = int(a), int(b) if b else int(a)
    except ValueError:
        raise ValueError(f"--frames {text!r}: expected FIRST-LAST (e.g. 1-250) or one frame") from None
    if last < first:
        raise ValueError(f"--frames {text!r}: the last frame is before the first")
    if int(step) < 1:
        raise ValueError(f"--step {step}: expected a positive integer")
    return list(range(first, last + 1, int(step)))


def frame_path(pattern, frame):
    """Blender's convention: the run of '#' in the name is the zero-padded frame number;
    a name without '#' gets four digits before its extension (out.exr -> out0001.exr)."""
    pattern = os.fspath(pattern)
    head, name = os.path.split(pattern)
    if "#" in name:
        i = name.index("#")
        j = i
        while j < len(name) and name[j] == "#":
            j += 1
        name = f"{name[:i]}{frame:0{j - i}d}{name[j:]}"
    else:
        stem, ext = os.path.splitext(name)
        name = f"{stem}{frame:04d}{ext}"
    return os.path.join(head, name)


def sidecar(path):
    return f"{path}.illum.json"


def frame_key(job, frame, settings):
    """sha256 of everything that makes frame ``frame``'s image: the job description (the
    scene file and its size / mtime, the resolution), the frame and the render settings
    (less ``threads``: an image does not depend on the thread count)."""
    settings = {k: v for k, v in settings.items() if k != "threads"}
    text = json.dumps({"job": job, "frame": frame, "settings": settings}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def frame_done(path, key):
    """True when ``path`` and its sidecar exist and the sidecar holds ``key``."""
    try:
        with open(sidecar(path), encoding="utf-8") as f:
            return json.load(f).get("key") == key and os.path.exists(path)
    except (OSError, ValueError):
        return False


def write_frame(path, key, image, passes, stats):
    """The image (atomically), then its sidecar (atomically): a frame counts as done only
    when both are whole."""
    from .imageio import write_image, write_text
    write_image(path, image, passes)
    write_text(sidecar(path), json.dumps({"key": key, "samples": stats.get("samples"),
                                          "mode": stats.get("mode")}, indent=1))


class FrameJob:
    """Frames rendered on ``client``'s workers, one step at a time: ``step()`` exports and
    submits frames up to the in-flight limit, waits up to ``poll`` seconds and writes what
    came back.  ``render_frames`` loops over it; Blender's modal operator
    (addon/cluster_ops.py) calls one step per timer tick, so the export (bpy) runs on the
    caller's thread and the UI stays live.

    load(frame) -> engine.Scene runs here, on the client (it may need bpy).  settings: a
    RenderSettings.  pattern: an output name with '#'s (``frame_path``) or a function
    frame -> path.  job: a JSON-able description of the scene for the resume hash.
    progress(done, total, message) after each frame.  RADIOSITY / HYBRID: a frame whose
    solution key (``radiosity_key``: the camera left out) was seen before gets that
    solution instead of solving again — the first such frame submits ``solve_radiosity``
    as a task of its own, and Dask moves its result to the workers that render the frames
    (``scatter_radiosity=False`` leaves every frame to solve on its worker)."""

    def __init__(self, client, frames, load, settings, pattern, job=None, resume=False, progress=None,
                 scatter_radiosity=True):
        _dask()
        self.client, self.load, self.progress = client, load, progress
        self.settings = settings.validate()
        self.sdict = asdict(self.settings)
        self.path = pattern if callable(pattern) else (lambda f: frame_path(pattern, f))
        self.expected = client_info()
        infos = check_workers(client)
        self.keys = {f: frame_key(job, f, self.sdict) for f in frames}
        self.queue = [f for f in frames if not (resume and frame_done(self.path(f), self.keys[f]))]
        skipped = [f for f in frames if f not in self.queue]
        self.report = {"frames": list(frames), "skipped": skipped, "written": [], "records": [],
                       "workers": {a: {k: i[k] for k in ("host", "pid", "threads")} for a, i in infos.items()},
                       "cancelled": False, "export_seconds": 0.0, "radiosity_solutions": 0}
        self.total, self.done = len(frames), len(skipped)
        self.limit = 2 * max(1, len(infos))
        self.pending = {}
        self.solutions = {} if scatter_radiosity else None      # radiosity key -> future (key, solution)
        self.t_start = time.perf_counter()
        self._say(f"{self.done}/{self.total} frames" + (f" ({len(skipped)} already written)" if skipped else ""))

    @property
    def finished(self):
        return not (self.queue or self.pending) or self.report["cancelled"]

    def _say(self, msg):
        if self.progress:
            self.progress(self.done, self.total, msg)

    def _submit(self, f):
        t0 = time.perf_counter()
        scene = self.load(f)
        sol = None
        if self.solutions is not None:
            key = radiosity_key(scene, self.settings)
            if key is not None:
                if key not in self.solutions:
                    while len(self.solutions) >= 2:     # animated geometry: keep the latest few
                        self.solutions.pop(next(iter(self.solutions)))
                    self.solutions[key] = self.client.submit(solve_radiosity, scene, self.sdict, self.expected,
                                                             pure=False)
                    self.report["radiosity_solutions"] += 1
                sol = self.solutions[key]
        self.report["export_seconds"] += time.perf_counter() - t0
        fut = self.client.submit(_render_task, scene, self.sdict, self.expected, None, None, sol, pure=False)
        self.pending[fut] = f

    def step(self, poll=0.2, cancel=None):
        """Submit what the in-flight limit allows, then write the frames that finish within
        ``poll`` seconds (or until ``cancel()``); returns the frames written."""
        cancel = cancel or (lambda: False)
        while self.queue and len(self.pending) < self.limit and not cancel():
            self._submit(self.queue.pop(0))
        if cancel():
            self.cancel()
            return []
        written = []
        for fut in _wait_some(list(self.pending), cancel, poll, once=True):
            f = self.pending.pop(fut)
            r = fut.result()
            path = self.path(f)
            write_frame(path, self.keys[f], r["image"], r["passes"], r["stats"])
            self.report["written"].append(f)
            self.report["records"].append({"frame": f, "key": fut.key, "worker": r["worker"], "pid": r["pid"],
                                           "seconds": r["seconds"], "units": 1.0,
                                           "samples": r["stats"].get("samples"), "output": path,
                                           "prepare_seconds": r["stats"]["timings"].get("prepare"),
                                           "radiosity_reused": r["stats"].get("radiosity_reused")})
            self.done += 1
            written.append(f)
            self._say(f"{self.done}/{self.total} frames")
        return written

    def cancel(self):
        """Stop: pending frames are cancelled on the cluster; every finished one is written."""
        self.report["cancelled"] = True
        self.close()

    def close(self):
        if self.pending:
            self.client.cancel(list(self.pending))
            self.pending = {}
        if self.solutions:
            self.client.cancel(list(self.solutions.values()))
            self.solutions = {}

    def result(self):
        """The report: frames written / skipped, per-task records, per-worker throughput."""
        self.close()
        rep = self.report
        rep["cancelled"] = rep["cancelled"] or bool(self.queue)
        rep["seconds"] = time.perf_counter() - self.t_start
        rep["throughput"] = throughput(rep["records"])
        return rep


def render_frames(client, frames, load, settings, pattern, job=None, resume=False,
                  progress=None, cancel=None, scatter_radiosity=True):
    """Render ``frames`` on ``client``'s workers, writing each to ``frame_path(pattern, f)``
    (``FrameJob`` says what the arguments mean); cancel() -> True or Ctrl-C stops: running
    frames are cancelled, every finished one is already written.  Returns the report."""
    cancel = cancel or (lambda: False)
    job = FrameJob(client, frames, load, settings, pattern, job=job, resume=resume, progress=progress,
                   scatter_radiosity=scatter_radiosity)
    try:
        while not job.finished:
            job.step(cancel=cancel)
    except KeyboardInterrupt:
        job.cancel()
    finally:
        job.close()
    return job.result()


# ---------------------------------------------------------------- tiles
def tile_grid(region, n):
    """``n`` tiles (y0, y1, x0, x1) of about equal area covering ``region`` (x0, y0, x1, y1),
    in rows then columns: about sqrt(n) rows, each with n // rows or one more columns and
    a height in proportion to its columns (fewer where a side has fewer pixels)."""
    x0, y0, x1, y1 = region
    w, h = x1 - x0, y1 - y0
    n = max(1, min(int(n), w * h))
    ny = max(1, min(h, n, round(math.sqrt(n * h / max(w, 1)))))
    cols = [min(w, n // ny + (1 if i < n % ny else 0)) for i in range(ny)]
    edges = np.round(y0 + h * np.concatenate([[0], np.cumsum(cols)]) / sum(cols)).astype(int)
    out = []
    for i, c in enumerate(cols):
        xs = np.linspace(x0, x1, c + 1).round().astype(int)
        out += [(int(edges[i]), int(edges[i + 1]), int(xs[j]), int(xs[j + 1]))
                for j in range(c) if edges[i + 1] > edges[i] and xs[j + 1] > xs[j]]
    return out


def adaptive_halo(settings):
    """Pixels of context a tile needs under per-pixel adaptive sampling: one per
    convergence check (module docstring), 0 without a noise threshold."""
    if not settings.noise_threshold:
        return 0
    from .render import ADAPTIVE_STEP, adaptive_min_samples
    m = adaptive_min_samples(settings)
    return 1 + max(0, math.ceil((settings.samples - m) / ADAPTIVE_STEP)) + 1


def _bordered(scene, y0, y1, x0, x1):
    """A shallow copy of ``scene`` whose camera renders only rows [y0, y1) x columns
    [x0, x1) (top row first), as a Blender render border."""
    cam = copy.copy(scene.camera)
    W, H = cam.width, cam.height
    cam.border = (x0 / W, 1.0 - y1 / H, x1 / W, 1.0 - y0 / H)
    out = copy.copy(scene)
    out.camera = cam
    return out


def render_tiles(client, scene, settings, tiles=None, progress=None, cancel=None, scatter_radiosity=True):
    """Render the still ``scene`` split into tiles on ``client``'s workers; returns a
    RenderOutput equal to ``engine.render(scene, settings)`` bit for bit (image and passes),
    with ``stats["cluster"]`` (tasks, per-worker throughput, scatter and merge times).
    RADIOSITY / HYBRID: the client solves once (``solve_radiosity``) and scatters the
    solution to every worker with the scene; ``scatter_radiosity=False`` leaves every tile
    to solve the whole scene again on its worker."""
    from .render import RenderOutput, region_of
    _dask()
    cancel = cancel or (lambda: False)
    settings = settings.validate()
    if settings.time_limit:
        raise ValueError("--time-limit with --cluster on a still: a time limit stops the whole image at "
                         "once, which tiles cannot reproduce; give --samples")
    sdict = asdict(settings)
    expected = client_info()
    infos = check_workers(client)
    n = tiles or 2 * len(infos)
    cam = scene.camera
    W, H = cam.width, cam.height
    rx0, ry0, rx1, ry1 = region_of(cam)
    grid = tile_grid((rx0, ry0, rx1, ry1), n)
    halo = adaptive_halo(settings)
    t0 = time.perf_counter()
    [scene_f] = client.scatter([scene], broadcast=True, hash=False)
    t_scatter = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solve_radiosity(scene, _all_threads(settings)) if scatter_radiosity else None
    t_solve = time.perf_counter() - t0
    sol_f, t_sol_scatter = None, 0.0
    if sol is not None:
        t0 = time.perf_counter()
        [sol_f] = client.scatter([sol], broadcast=True, hash=False)
        t_sol_scatter = time.perf_counter() - t0
    futures = {}
    for ti, (y0, y1, x0, x1) in enumerate(grid):
        b = (max(ry0, y0 - halo), min(ry1, y1 + halo), max(rx0, x0 - halo), min(rx1, x1 + halo))
        fut = client.submit(_render_task, scene_f, sdict, expected, (y0, y1, x0, x1), b, sol_f, pure=False)
        futures[fut] = ti
    image = np.zeros((H, W, 4), np.float32)
    passes, stats, records, logs = {}, None, [], {}
    rays = 0
    done = 0
    t_merge = 0.0
    t_render = time.perf_counter()
    cancelled = False
    pending = dict(futures)
    try:
        while pending:
            got = _wait_some(list(pending), cancel)
            if cancel():
                cancelled = True
                break
            for fut in got:
                ti = pending.pop(fut)
                r = fut.result()
                tm = time.perf_counter()
                y0, y1, x0, x1 = grid[ti]
                image[y0:y1, x0:x1] = r["image"]
                for k, v in r["passes"].items():
                    if k not in passes:     # unsampled pixels read as the film leaves them
                        passes[k] = np.full((H, W, v.shape[2]), 1e10 if k == "Depth" else 0.0, np.float32)
                    passes[k][y0:y1, x0:x1] = v
                t_merge += time.perf_counter() - tm
                rays += int(r["stats"].get("rays", 0))
                if stats is None or ti == 0:
                    stats = r["stats"]
                logs[ti] = r["log"]
                records.append({"tile": ti, "key": fut.key, "worker": r["worker"], "pid": r["pid"], "seconds": r["seconds"],
                                "units": float((y1 - y0) * (x1 - x0) * r["stats"].get("samples", 0))})
                done += 1
                if progress:
                    progress(done, len(grid), f"{done}/{len(grid)} tiles")
    except KeyboardInterrupt:
        cancelled = True
    finally:
        if pending:
            client.cancel(list(pending))
        client.cancel([scene_f] + ([sol_f] if sol_f is not None else []))
    wall = time.perf_counter() - t_render
    stats = dict(stats or {})
    stats["rays"] = rays
    stats["timings"] = dict(stats.get("timings", {}), render=wall,
                            total=wall + t_scatter + t_solve + t_sol_scatter)
    stats["rays_per_second"] = rays / max(wall, 1e-9)
    stats["cluster"] = {"tiles": len(grid), "halo": halo, "workers": len(infos), "scatter_seconds": t_scatter,
                        "merge_seconds": t_merge, "radiosity_solve_seconds": t_solve if sol else None,
                        "radiosity_scatter_seconds": t_sol_scatter if sol else None, "records": records, "throughput": throughput(records),
                        "pixel_samples_unit": "tile pixels x samples"}
    return RenderOutput(image=image, passes=passes, stats=stats, log=logs.get(0, []), cancelled=cancelled)
