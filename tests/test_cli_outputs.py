"""Nothing lost, nothing silent (issue 23), for what ``illum`` writes:

* every output is written atomically (engine/imageio.py ``atomic_path``): a failing or
  killed write leaves the previous file whole and no temporary file behind;
* output paths (image, --json, the raw image beside a denoised one) are checked before the
  scene loads, so a missing or unwritable directory or an unknown extension costs no render;
* a write that still fails at the end keeps the finished render in the temporary directory
  and says where;
* SIGTERM (what a farm manager sends) is handled like Ctrl-C (tests/test_cli.py);
* every failure is one ``illum: error:`` line, the traceback only with ``--debug``.
"""
import glob
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from engine import imageio

ILLUM = [sys.executable, "-m", "engine.cli"]
SLOW = ["--mode", "preview", "--samples", "100000", "--width", "64", "--height", "48"]


def run(*args, timeout=120, **kw):
    t0 = time.perf_counter()
    r = subprocess.run(ILLUM + list(args), capture_output=True, text=True, timeout=timeout, **kw)
    return r, time.perf_counter() - t0


def _img(v):
    return np.full((4, 5, 4), v, np.float32)


@pytest.mark.parametrize("ext", [".png", ".exr"])
def test_a_failing_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch, ext):
    path = tmp_path / f"out{ext}"
    imageio.write_image(path, _img(0.25))
    before = path.read_bytes()

    class Boom(RuntimeError):
        pass

    if ext == ".png":
        from PIL import Image

        def save(self, fp, *a, **k):
            with open(fp, "wb") as f:
                f.write(b"\x89PNG half a file")           # a partial write, then the failure
            raise Boom("disk full")
        monkeypatch.setattr(Image.Image, "save", save)
    else:
        import OpenEXR

        class File:
            def __init__(self, *a, **k):
                pass

            def __enter__(self):
                return self

            def __exit__(self, *a):
                return False

            def write(self, fp):
                with open(fp, "wb") as f:
                    f.write(b"v/1\x01 half")
                raise Boom("disk full")
        monkeypatch.setattr(OpenEXR, "File", File)
    with pytest.raises(Boom):
        imageio.write_image(path, _img(0.75))
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == [path.name]


def test_a_write_replaces_whole_keeps_permissions_and_leaves_nothing_else(tmp_path):
    path = tmp_path / "o.png"
    imageio.write_image(path, _img(0.1))
    mask = os.umask(0)
    os.umask(mask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~mask          # not mkstemp's 0600
    os.chmod(path, 0o640)
    imageio.write_image(path, _img(0.9))
    assert os.stat(path).st_mode & 0o777 == 0o640
    got = imageio.read_image(path)
    assert got[..., 0].min() > 0.5
    assert os.listdir(tmp_path) == ["o.png"]


@pytest.mark.parametrize("args, word", [
    (["-o", "{tmp}/missing/dir/out.png"], "does not exist"),
    (["-o", "{tmp}/out.tiff"], "unsupported extension"),
    (["-o", "{tmp}"], "unsupported extension"),
    (["-o", "{tmp}/out.png", "--json", "{tmp}/nowhere/r.json"], "--json"),
    (["-o", "{tmp}/afile/out.png"], "does not exist"),                 # a file where a folder should be
])
def test_bad_output_paths_are_refused_before_any_work(tmp_path, args, word):
    (tmp_path / "afile").write_text("x")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    r, seconds = run("render", "demo", *args, *SLOW)
    assert r.returncode == 2 and word in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert seconds < 60                 # refused up front, not after 100 000 samples
    assert not glob.glob(str(tmp_path / "*.png"))


def test_a_write_failing_at_the_end_keeps_the_render(tmp_path):
    from engine.cli import _write_or_keep
    kept = []

    def write(p):
        if p == str(tmp_path / "gone" / "o.png"):
            raise FileNotFoundError(2, "No such file or directory")
        imageio.write_image(p, _img(0.5))
        kept.append(p)
    with pytest.raises(ValueError) as e:
        _write_or_keep(write, str(tmp_path / "gone" / "o.png"), "output")
    assert kept and os.path.exists(kept[0]) and kept[0] in str(e.value)
    assert "could not be written" in str(e.value)
    os.remove(kept[0])


def test_an_unexpected_error_is_one_line_and_debug_shows_the_traceback(tmp_path):
    # a --json value that is a directory passes argparse but not the output check: ValueError
    r, _ = run("render", "demo", "-o", str(tmp_path / "o.png"), "--json", str(tmp_path), "-q",
               "--mode", "preview", "--samples", "1")
    assert r.returncode == 2 and r.stderr.strip().startswith("illum: error: --json")
    assert "Traceback" not in r.stderr
    r, _ = run("render", "demo", "-o", str(tmp_path / "o.png"), "--option", "shadow_sample=1", "--debug")
    assert r.returncode == 2 and "did you mean" in r.stderr and "Traceback" in r.stderr


@pytest.mark.parametrize("args, word", [
    (["--width", "0", "--height", "10"], "--width"), (["--percent", "0"], "--percent"),
    (["--samples", "0"], "--samples"), (["--height", "-3"], "--height"),
])
def test_sizes_and_counts_below_one_are_refused(tmp_path, args, word):
    r, _ = run("render", "demo", "-o", str(tmp_path / "o.png"), "--mode", "preview", *args)
    assert r.returncode == 2 and word in r.stderr and "positive integer" in r.stderr, r.stderr


def test_the_demo_takes_one_side_or_a_percentage_keeping_its_aspect(tmp_path):
    for args, size in ((["--width", "64"], (48, 64)), (["--percent", "25"], (60, 80)),
                       (["--width", "40", "--height", "40"], (40, 40))):
        r, _ = run("render", "demo", "-o", str(tmp_path / "o.png"), "--mode", "preview", "--samples", "1",
                   "-q", *args)
        assert r.returncode == 0, r.stderr
        assert imageio.read_image(tmp_path / "o.png").shape[:2] == size, args


WRITER = r"""
import contextlib, sys, numpy as np
from engine import imageio
path = sys.argv[1]
img = np.random.default_rng(1).random((3000, 4000, 4), dtype=np.float32)   # seconds to encode
inner = imageio.atomic_path


@contextlib.contextmanager
def announced(p):
    with inner(p) as tmp:
        print("inside", flush=True)                  # the temporary file exists; encoding starts
        yield tmp
imageio.atomic_path = announced
imageio.write_image(path, img, {"Normal": img[..., :3], "Depth": img[..., :1], "Albedo": img[..., 1:4]})
print("done", flush=True)
"""

@pytest.mark.parametrize("ext", [".png", ".exr"])
def test_kill_9_during_a_write_leaves_the_old_file(tmp_path, ext):
    path = tmp_path / f"out{ext}"
    imageio.write_image(path, _img(0.25))
    before = path.read_bytes()
    p = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "inside"
    time.sleep(0.2)                                  # inside the encoder (it takes seconds)
    p.kill()                                         # SIGKILL: nothing of ours runs after it
    p.wait(timeout=60)
    assert p.returncode == -signal.SIGKILL, "the writer finished before the kill: make it slower"
    assert list(tmp_path.glob(f".out.*.part{ext}")), "killed before the write began: wait longer"
    assert path.read_bytes() == before               # the old file, byte for byte
    assert imageio.read_image(path)[..., 0].max() == pytest.approx(0.25, abs=0.01)
