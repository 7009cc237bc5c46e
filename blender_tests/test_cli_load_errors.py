"""Scene-builder and .blend load failures through ``illum render`` (issue 23): one
``illum: error:`` line naming the file and the cause, no traceback (``--debug`` adds it)."""
import subprocess
import sys

import pytest

pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed")

CASES = {
    "syntax.py": (b"def build(:\n", "SyntaxError: invalid syntax (line 1)"),
    "raises.py": (b"def build():\n    raise KeyError('nope')\n", "the builder failed: KeyError: 'nope'"),
    "nobuild.py": (b"x = 1\n", "defines no build()"),
    "random.blend": (bytes(range(256)) * 4, "Blender cannot open it"),
    "empty.blend": (b"", "Blender cannot open it"),
    "truncated.blend": (b"BLENDER-v300REND", "Blender cannot open it"),
    "folder.blend": (None, "is a directory"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_a_bad_scene_file_is_one_clear_line(tmp_path, name):
    data, word = CASES[name]
    path = tmp_path / name
    if data is None:
        path.mkdir()
    else:
        path.write_bytes(data)
    cmd = [sys.executable, "-m", "engine.cli", "render", str(path), "-o", str(tmp_path / "o.png"), "-q"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("illum: error:")]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert name in lines[0] and word in lines[0], lines[0]
    assert "Traceback" not in r.stderr
    if name == "raises.py":
        r = subprocess.run(cmd + ["--debug"], capture_output=True, text=True, timeout=300)
        assert r.returncode == 2 and "Traceback" in r.stderr and "KeyError" in r.stderr
