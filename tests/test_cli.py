"""The `illum` command end to end: render the demo to PNG and EXR with a JSON
report, clear errors for bad input, Ctrl-C keeps the partial image."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

ILLUM = [sys.executable, "-m", "engine.cli"]


def run(*args, **kw):
    return subprocess.run(ILLUM + list(args), capture_output=True, text=True, timeout=600, **kw)


def test_render_demo_png_and_json(tmp_path):
    png, rep = tmp_path / "demo.png", tmp_path / "r.json"
    r = run("render", "demo", "-o", str(png), "--mode", "preview", "--samples", "2",
            "--width", "64", "--height", "48", "--json", str(rep), "-q")
    assert r.returncode == 0, r.stderr
    from PIL import Image
    im = np.asarray(Image.open(png))
    assert im.shape == (48, 64, 4) and im[..., :3].std() > 5
    report = json.loads(rep.read_text())
    st = report["stats"]
    assert st["rays"] == 64 * 48 * 2 and st["rays_per_second"] > 0
    assert {"bvh", "render", "total", "load"} <= set(st["timings"])
    assert report["log"] and report["settings"]["mode"] == "PREVIEW"


def test_mode_options_reach_the_settings(tmp_path):
    rep = tmp_path / "r.json"
    r = run("render", "-o", str(tmp_path / "o.png"), "--mode", "preview", "--samples", "1", "--width", "8",
            "--height", "8", "-q", "--option", "sampler=sobol", "--option", "clamp=2.5", "--json", str(rep))
    assert r.returncode == 0, r.stderr
    assert json.loads(rep.read_text())["settings"]["options"] == {"sampler": "sobol", "clamp": 2.5}
    bad = run("render", "--mode", "preview", "--option", "oops", cwd=tmp_path)
    assert bad.returncode == 2 and "KEY=VALUE" in bad.stderr


def test_render_exr_is_linear_with_passes(tmp_path):
    out = tmp_path / "d.exr"
    r = run("render", "-o", str(out), "--mode", "preview", "--samples", "1", "--width", "32", "--height", "24", "-q")
    assert r.returncode == 0, r.stderr
    from engine.imageio import read_exr
    img, passes = read_exr(out)
    assert img.shape == (24, 32, 4) and np.all(np.isfinite(img))
    assert "Depth" in passes and "Normal" in passes


@pytest.mark.parametrize("args, message", [
    (("render", "nowhere.blend"), "no such file"),
    (("render", "demo", "-o", "x.tiff", "--mode", "preview", "--samples", "1", "--width", "8", "--height", "8"), "unsupported extension"),
    (("render", "demo", "--samples", "0", "--mode", "preview"), "argument --samples: 0: expected a positive integer"),
])
def test_errors_are_clear(args, message, tmp_path):
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("signum, rc, word", [(signal.SIGINT, 130, "interrupted"),
                                              (signal.SIGTERM, 143, "terminated")])   # a farm manager's
def test_ctrl_c_or_sigterm_keeps_partial_image(tmp_path, signum, rc, word):
    out = tmp_path / "partial.png"
    p = subprocess.Popen(ILLUM + ["render", "demo", "-o", str(out), "--mode", "preview", "--samples", "100000",
                                  "--width", "64", "--height", "48"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # wait until rendering has started (the progress bar shows samples), then interrupt
    deadline = time.time() + 300
    buf = ""
    while time.time() < deadline and "sample" not in buf:
        buf += p.stderr.read(1) or ""
    p.send_signal(signum)
    _, err = p.communicate(timeout=120)
    assert p.returncode == rc, buf + err
    assert out.exists() and "partial image" in err and word in err
    from engine.imageio import read_image
    img = read_image(out)                       # whole (written atomically), not black
    assert img.shape == (48, 64, 4) and img[..., :3].max() > 0.05
    assert [f.name for f in tmp_path.iterdir()] == ["partial.png"]     # no temporary file left