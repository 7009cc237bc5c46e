"""Rendering on a Dask cluster (engine/cluster.py): a LocalCluster of 2 worker processes.

Frames rendered as tasks and a still split into tiles equal the single-machine render bit
for bit; a worker killed mid-render changes nothing (Dask runs its tasks elsewhere); an
interrupted animation resumes with only the missing frames; a worker with another engine
or without numba is refused before any work is sent; RADIOSITY / HYBRID solve once and the
workers display the shared solution (a tiled still, frames where only the camera moves)."""
import copy
import os
import signal
import sys
import time

import numpy as np
import pytest

pytest.importorskip("dask.distributed", reason="the [cluster] extra (dask[distributed]) is not installed")
from dask.distributed import Client, LocalCluster   # noqa: E402

from engine import RenderSettings, render            # noqa: E402
from engine import cluster                           # noqa: E402
from engine.demo import demo_scene                   # noqa: E402
from engine.imageio import read_exr                  # noqa: E402

W, H = 24, 18


def frame_scene(f):
    """The demo box with the camera moving 4 cm to the right per frame."""
    s = demo_scene(W, H)
    s.camera.matrix = s.camera.matrix.copy()
    s.camera.matrix[0, 3] += 0.04 * f
    return s


def settings(**kw):
    return RenderSettings(**dict(dict(mode="PATH", samples=6, seed=5, max_depth=3, threads=1), **kw))


@pytest.fixture(scope="module")
def client():
    # Worker processes inherit this environment: NUMBA_CACHE_DIR / ILLUM_NUMBA_INLINE, so
    # they load the kernels this process compiled instead of compiling them again.
    cl = LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0")
    c = Client(cl)
    yield c
    c.close()
    cl.close()


@pytest.fixture
def two_workers(client):
    client.wait_for_workers(2, timeout=60)
    return client


@pytest.fixture(scope="module")
def local():
    """Single-machine renders, one per (frame, settings)."""
    cache = {}

    def get(f, st):
        k = (f, repr(st))
        if k not in cache:
            cache[k] = render(frame_scene(f), st)
        return cache[k]
    return get


def _assert_frames(tmp_path, frames, st, local, pattern="f_####.exr"):
    for f in frames:
        img, _ = read_exr(tmp_path / cluster.frame_path(pattern, f))
        ref = local(f, st).image
        assert np.array_equal(img, ref), (f, float(np.abs(img - ref).max()))


def test_frames_equal_local_renders(two_workers, local, tmp_path):
    st = settings()
    rep = cluster.render_frames(two_workers, [1, 2, 3], frame_scene, st, str(tmp_path / "f_####.exr"))
    assert rep["written"] and sorted(rep["written"]) == [1, 2, 3] and not rep["cancelled"]
    _assert_frames(tmp_path, [1, 2, 3], st, local)
    # the frames differ (the camera moves): the comparison above is not of one image thrice
    assert not np.array_equal(local(1, st).image, local(3, st).image)
    assert sum(w["tasks"] for w in rep["throughput"].values()) == 3


@pytest.mark.parametrize("kw", [{}, {"noise_threshold": 0.2, "adaptive_min_samples": 4, "samples": 40}],
                         ids=["fixed", "adaptive"])
def test_tiled_still_equals_local_render(two_workers, kw):
    st = settings(**kw)
    ref = render(frame_scene(0), st)
    out = cluster.render_tiles(two_workers, frame_scene(0), st, tiles=5)
    assert out.stats["cluster"]["tiles"] >= 4
    assert np.array_equal(out.image, ref.image), float(np.abs(out.image - ref.image).max())
    assert set(out.passes) == set(ref.passes)
    for k in ref.passes:
        assert np.array_equal(out.passes[k], ref.passes[k]), k
    if kw:      # adaptive sampling really stopped pixels at different counts
        n = ref.passes["Sample Count"]
        assert n.min() < n.max() and out.stats["cluster"]["halo"] > 0


def test_killed_worker_changes_nothing(two_workers, local, tmp_path):
    st = settings(samples=48)
    pids = two_workers.run(os.getpid)
    killed = {}

    def progress(done, total, msg):
        # after the first frame: kill a worker that holds a task (running or queued on it)
        if done == 1 and not killed:
            for addr, keys in two_workers.processing().items():
                if keys:
                    killed.update(addr=addr, keys=list(keys))
                    os.kill(pids[addr], signal.SIGKILL)
                    break
    frames = [1, 2, 3, 4, 5, 6]
    rep = cluster.render_frames(two_workers, frames, frame_scene, st, str(tmp_path / "f_####.exr"),
                                progress=progress)
    assert killed, "no worker held a task after the first frame"
    assert sorted(rep["written"]) == frames
    # what the killed worker held finished on another worker
    by_key = {r["key"]: r["worker"] for r in rep["records"]}
    assert [k for k in killed["keys"] if k in by_key] and \
        all(by_key[k] != killed["addr"] for k in killed["keys"] if k in by_key)
    _assert_frames(tmp_path, frames, st, local)


def test_resume_after_interrupt(two_workers, local, tmp_path):
    st = settings()
    frames = [1, 2, 3, 4, 5]
    pattern = str(tmp_path / "f_####.exr")
    state = {"done": 0}

    def progress(done, total, msg):
        state["done"] = done
    rep = cluster.render_frames(two_workers, frames, frame_scene, st, pattern, progress=progress,
                                cancel=lambda: state["done"] >= 2)
    assert rep["cancelled"]
    first = sorted(rep["written"])
    assert 2 <= len(first) < len(frames)
    on_disk = sorted(f for f in frames if os.path.exists(cluster.frame_path(pattern, f)))
    assert on_disk == first                          # finished frames written, nothing else
    assert not [p for p in os.listdir(tmp_path) if ".part" in p]     # no temporary left behind
    rep2 = cluster.render_frames(two_workers, frames, frame_scene, st, pattern, resume=True)
    assert rep2["skipped"] == first and sorted(rep2["written"]) == [f for f in frames if f not in first]
    _assert_frames(tmp_path, frames, st, local)
    # another thread count renders the same images: still skipped
    rep_t = cluster.render_frames(two_workers, frames, frame_scene, settings(threads=2), pattern, resume=True)
    assert rep_t["skipped"] == frames and rep_t["written"] == []
    # other settings: a different hash, nothing is skipped
    rep3 = cluster.render_frames(two_workers, frames[:2], frame_scene, settings(seed=6), pattern, resume=True)
    assert rep3["skipped"] == [] and sorted(rep3["written"]) == frames[:2]


# Run on one worker through client.run(exec, code, {}): code, not a function of this module
# (which the workers could not import by name).
BREAK = {"engine": "import engine.cluster as c; c._FINGERPRINT = '0' * 16",
         "numba": "import sys; sys.modules['numba_saved'] = sys.modules['numba']; sys.modules['numba'] = None"}
MEND = {"engine": "import engine.cluster as c; c._FINGERPRINT = None",
        "numba": "import sys; sys.modules['numba'] = sys.modules.pop('numba_saved')"}


@pytest.mark.parametrize("what", ["engine", "numba"])
def test_mismatched_worker_refused(two_workers, tmp_path, what):
    cluster.check_workers(two_workers)              # both accepted (and the engine imported there)
    addr = sorted(two_workers.scheduler_info()["workers"])[1]
    two_workers.run(exec, BREAK[what], {}, workers=[addr])
    try:
        with pytest.raises(ValueError, match=f"worker {addr}.*" + ("engine 0000000000000000 differs"
                                                                    if what == "engine" else "numba is not")):
            cluster.render_frames(two_workers, [1, 2], frame_scene, settings(), str(tmp_path / "f_####.exr"))
        assert os.listdir(tmp_path) == []           # refused before any work
    finally:
        two_workers.run(exec, MEND[what], {}, workers=[addr])
    cluster.check_workers(two_workers)              # both accepted again


def test_cli_frames_and_still(two_workers, tmp_path):
    from engine.cli import main
    import json
    addr = two_workers.scheduler.address
    base = ["render", "demo", "--width", str(W), "--height", str(H), "--mode", "path", "--samples", "4",
            "--seed", "2", "--threads", "1", "--max-depth", "3", "-q", "--cluster", addr]
    rc = main(base + ["--frames", "1-5", "--step", "2", "-o", str(tmp_path / "a_##.exr"),
                      "--json", str(tmp_path / "r.json")])
    assert rc == 0
    assert sorted(os.listdir(tmp_path)) == sorted(["a_01.exr", "a_03.exr", "a_05.exr", "r.json"]
                                                  + [f"a_0{i}.exr.illum.json" for i in (1, 3, 5)])
    report = json.loads((tmp_path / "r.json").read_text())
    assert sum(w["tasks"] for w in report["cluster"]["throughput"].values()) == 3
    assert all(w["units_per_second"] > 0 for w in report["cluster"]["throughput"].values())
    ref = render(demo_scene(W, H), RenderSettings(mode="PATH", samples=4, seed=2, threads=1, max_depth=3))
    assert np.array_equal(read_exr(tmp_path / "a_03.exr")[0], ref.image)
    rc = main(base + ["--frames", "1-5", "--step", "2", "-o", str(tmp_path / "a_##.exr"), "--resume",
                      "--json", str(tmp_path / "r.json")])
    assert rc == 0 and json.loads((tmp_path / "r.json").read_text())["cluster"]["skipped"] == [1, 3, 5]
    rc = main(base + ["--tiles", "3", "-o", str(tmp_path / "still.exr")])
    assert rc == 0 and np.array_equal(read_exr(tmp_path / "still.exr")[0], ref.image)


def test_bad_cluster_arguments(tmp_path, capsys):
    from engine.cli import main
    assert main(["render", "demo", "--frames", "1-3", "-o", str(tmp_path / "x.exr")]) == 2
    assert "need --cluster" in capsys.readouterr().err
    assert main(["render", "demo", "--frames", "3-1", "--cluster", "local:1", "-o", str(tmp_path / "x.exr")]) == 2
    assert "last frame is before the first" in capsys.readouterr().err
    assert main(["render", "demo", "--cluster", "local:zero", "-o", str(tmp_path / "x.exr")]) == 2
    assert "expected local:N" in capsys.readouterr().err
    assert cluster.frame_path("out.exr", 7) == "out0007.exr"
    assert cluster.frame_path("d/s_###_x.png", 12) == os.path.join("d", "s_012_x.png")


def test_ctrl_c_leaves_finished_frames(two_workers, tmp_path):
    """A real SIGINT to `illum render --frames … --cluster ADDR`: exit 130, every frame that
    finished is whole with its sidecar, no temporary file is left, the rest are not there."""
    import subprocess
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    n = 60
    cmd = [sys.executable, "-m", "engine.cli", "render", "demo", "--width", str(W), "--height", str(H),
           "--mode", "path", "--samples", "32", "--seed", "2", "--threads", "1", "--max-depth", "3", "-q",
           "--cluster", two_workers.scheduler.address, "--frames", f"1-{n}", "-o", str(tmp_path / "k_##.exr")]
    p = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not [f for f in os.listdir(tmp_path) if f.endswith(".illum.json")]:
        assert p.poll() is None, p.stderr.read()
        assert time.monotonic() - t0 < 120, "no frame written in 120 s"
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=120)
    err = p.stderr.read()
    assert rc == 130, err
    names = os.listdir(tmp_path)
    done = sorted(int(f[2:4]) for f in names if f.endswith(".exr"))
    assert 1 <= len(done) < n, err
    assert sorted(f for f in names if f.endswith(".illum.json")) == [f"k_{f:02d}.exr.illum.json" for f in done]
    assert not [f for f in names if ".part" in f]
    ref = render(demo_scene(W, H), RenderSettings(mode="PATH", samples=32, seed=2, threads=1, max_depth=3))
    for f in done:
        assert np.array_equal(read_exr(tmp_path / f"k_{f:02d}.exr")[0], ref.image), f


# ---------------------------------------------------------------- radiosity solutions
CLEAR = "from engine.radiosity import cache; cache.clear()"
RAD_OPTIONS = {"patch_size": 0.4}       # coarse patches: a short solve


def _fresh_local(scene, st):
    """A single-machine render that solves radiosity itself (this process's cache emptied)."""
    from engine.radiosity import cache
    cache.clear()
    return render(scene, st)


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_tiled_still_gets_the_scattered_solution(two_workers, mode):
    """The client solves once and scatters the solution: the tiles display it (their
    render reports the solution reused, though no worker has solved this scene), and the
    merged image equals a single-machine render that solved for itself."""
    st = settings(mode=mode, samples=4, options=RAD_OPTIONS)
    ref = _fresh_local(frame_scene(0), st)
    assert not ref.stats["radiosity_reused"]
    two_workers.run(exec, CLEAR, {})
    from engine.radiosity import cache
    cache.clear()
    out = cluster.render_tiles(two_workers, frame_scene(0), st, tiles=4)
    assert np.array_equal(out.image, ref.image), float(np.abs(out.image - ref.image).max())
    for k in ref.passes:
        assert np.array_equal(out.passes[k], ref.passes[k]), k
    c = out.stats["cluster"]
    assert out.stats["radiosity_reused"] and c["radiosity_solve_seconds"] > 0
    # the control: without the scatter each tile solves on its worker (nothing to reuse)
    two_workers.run(exec, CLEAR, {})
    off = cluster.render_tiles(two_workers, frame_scene(0), st, tiles=4, scatter_radiosity=False)
    assert not off.stats["radiosity_reused"] and off.stats["cluster"]["radiosity_solve_seconds"] is None
    assert np.array_equal(off.image, ref.image)


def test_frames_share_a_solution_while_only_the_camera_moves(two_workers, tmp_path):
    """Frames 1-3 move the camera only: one solve (a task on one worker) serves all three;
    frame 4 doubles the lamps' power, a new solution.  Every frame equals a
    single-machine render that solved for itself."""
    st = settings(mode="RADIOSITY", samples=2, options=RAD_OPTIONS)

    def load(f):
        s = frame_scene(f)
        if f == 4:
            s.lights = copy.deepcopy(s.lights)
            s.lights.power = (s.lights.power * 2).astype(s.lights.power.dtype)
        return s
    two_workers.run(exec, CLEAR, {})
    rep = cluster.render_frames(two_workers, [1, 2, 3, 4], load, st, str(tmp_path / "r_#.exr"))
    assert sorted(rep["written"]) == [1, 2, 3, 4]
    assert rep["radiosity_solutions"] == 2
    assert all(r["radiosity_reused"] for r in rep["records"])      # no frame solved on its own
    for f in (1, 2, 3, 4):
        ref = _fresh_local(load(f), st).image
        img = read_exr(tmp_path / f"r_{f}.exr")[0]
        assert np.array_equal(img, ref), (f, float(np.abs(img - ref).max()))
    assert not np.array_equal(read_exr(tmp_path / "r_3.exr")[0], read_exr(tmp_path / "r_4.exr")[0])
    # the key leaves the camera out, not the lamps
    k1, k3, k4 = (cluster.radiosity_key(load(f), st) for f in (1, 3, 4))
    assert k1 == k3 != k4
    assert cluster.radiosity_key(load(1), settings()) is None                     # PATH: nothing to share
    no_cache = settings(mode="RADIOSITY", options=dict(RAD_OPTIONS, cache=False))
    assert cluster.radiosity_key(load(1), no_cache) is None
