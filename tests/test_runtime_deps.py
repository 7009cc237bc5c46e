"""Declared dependencies: every third-party module that engine/ and addon/ import is a
runtime dependency in pyproject.toml (and, where the add-on's code reaches it, a wheel
the extension zips carry), comes with Blender, or is an optional extra imported under a
guard; and a venv holding only the declared runtime dependencies imports the engine,
renders every mode and runs ``illum render demo`` through the declared entry point."""
import ast
import importlib.util
import os
import re
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def _canon(name):
    return re.sub(r"[-_.]+", "-", name).lower()


def _req_name(req):
    return _canon(re.match(r"[A-Za-z0-9_.\-]+", req).group(0))


RUNTIME = {_req_name(r) for r in PROJECT["dependencies"]}
EXTRAS = {k: {_req_name(r) for r in v} for k, v in PROJECT["optional-dependencies"].items()}

# import name -> distribution
DIST = {"numpy": "numpy", "numba": "numba", "llvmlite": "llvmlite", "OpenEXR": "openexr",
        "PIL": "pillow", "png": "pypng", "tqdm": "tqdm", "matplotlib": "matplotlib"}
BLENDER = {"bpy", "mathutils", "gpu", "gpu_extras"}   # Blender's own modules: the add-on only
BUNDLED_WITH_BLENDER = {"numpy"}          # Blender's Python has numpy; the rest it lacks
OPTIONAL = {"pyoidn": "denoise", "flip_evaluator": "test", "dask": "cluster"}   # extras, imported under try/except
# Runtime dependencies the add-on never reaches: imported only inside these functions,
# which only the CLI's commands call (illum render's progress bar, illum compare / sheet / gamut).
CLI_ONLY = {"tqdm": {("engine/cli.py", "_progress_bar")},
            "matplotlib": {("reference/compare.py", "plot_error_vs_time"), ("engine/gamut.py", "plot_chromaticity"),
                           ("engine/sheet.py", "make_sheet"), ("engine/figures/cli.py", "make_figures")}}


def _imports():
    """[(top-level module, file, enclosing function or None, guarded by try/except)]."""
    std = set(sys.stdlib_module_names)
    found = []
    for top in ("engine", "addon", "reference"):       # reference/: illum compare and Cycles
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            tree = ast.parse(path.read_text())

            def visit(node, func, guarded):
                for child in ast.iter_child_nodes(node):
                    f, g = func, guarded
                    if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                        f = child.name if func is None else func
                    if isinstance(child, ast.Try) and child.handlers:
                        for part in child.body:
                            visit_one(part, f, True)
                        for part in child.handlers + child.orelse + child.finalbody:
                            visit_one(part, f, g)
                        continue
                    visit_one(child, f, g)

            def visit_one(child, func, guarded):
                mods = []
                if isinstance(child, ast.Import):
                    mods = [a.name for a in child.names]
                elif isinstance(child, ast.ImportFrom) and child.level == 0:
                    mods = [child.module]
                elif (isinstance(child, ast.Call) and getattr(child.func, "attr", getattr(child.func, "id", None))
                      == "import_module" and child.args and isinstance(child.args[0], ast.Constant)):
                    mods = [child.args[0].value]
                for m in mods:
                    name = m.split(".")[0]
                    if name not in std and name not in ("engine", "addon", "reference"):
                        found.append((name, rel, func, guarded))
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    visit(child, child.name if func is None else func, guarded)
                else:
                    visit(child, func, guarded)

            visit(tree, None, False)
    return found


IMPORTS = _imports()


def test_the_scan_sees_the_known_imports():
    """The scanner finds lazy, guarded and import_module imports (else the tests below prove nothing)."""
    got = {(m, f, fn, g) for m, f, fn, g in IMPORTS}
    assert ("pyoidn", "engine/denoise.py", "available", True) in got
    assert ("OpenEXR", "engine/shader/imagefile.py", "_read_exr", False) in got
    assert ("png", "engine/shader/imagefile.py", "_read_raster", False) in got
    assert ("numba", "engine/accel/intrinsics.py", None, False) in got
    assert ("llvmlite", "engine/accel/intrinsics.py", None, False) in got


def test_every_third_party_import_is_declared():
    bad = []
    for mod, path, func, guarded in IMPORTS:
        if mod in DIST:
            if DIST[mod] not in RUNTIME:
                bad.append(f"{path}: {mod} ({DIST[mod]}) is not in pyproject's dependencies")
        elif mod in BLENDER:
            if not path.startswith(("addon/", "reference/")):
                bad.append(f"{path}: the engine imports Blender's {mod}")
        elif mod in OPTIONAL:
            if OPTIONAL[mod] not in EXTRAS or _canon(mod) not in {_canon(d) for d in EXTRAS[OPTIONAL[mod]]}:
                bad.append(f"{path}: {mod} is not in the [{OPTIONAL[mod]}] extra")
            if not guarded:
                bad.append(f"{path}:{func}: optional {mod} imported without a try/except")
        else:
            bad.append(f"{path}:{func}: {mod} is neither declared, nor Blender's, nor an optional extra")
    assert bad == []


def test_extension_zips_carry_what_the_addon_imports():
    """Every declared runtime dependency the add-on's code can reach is a wheel in
    addon/build.py's WHEELS, except numpy (Blender's Python has it); those it cannot
    reach are imported only inside the CLI-only functions named in CLI_ONLY."""
    spec = importlib.util.spec_from_file_location("illum_addon_build", ROOT / "addon" / "build.py")
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    carried = {_canon(w.split("==")[0]) for w in build.WHEELS}
    bad = []
    for mod, path, func, _ in IMPORTS:
        if mod not in DIST or mod in BUNDLED_WITH_BLENDER or path.startswith("reference/"):
            continue                    # (reference/ is not in the add-on's zips)
        if mod in CLI_ONLY:
            if (path, func) not in CLI_ONLY[mod]:
                bad.append(f"{path}:{func}: {mod} imported outside the CLI-only functions {sorted(CLI_ONLY[mod])}")
        elif DIST[mod] not in carried:
            bad.append(f"{path}:{func}: {mod} ({DIST[mod]}) is not carried in the extension zips")
    assert bad == []
    # the CLI-only functions are called by the CLI's commands, never by the add-on
    addon_src = "\n".join(p.read_text() for p in (ROOT / "addon").rglob("*.py") if p.name != "build.py")
    for mod, sites in CLI_ONLY.items():
        for path, func in sites:
            assert func not in addon_src, (mod, path, func)
    cli_modules = r"(engine\.(cli|sheet)|reference)\b"
    assert not re.search(rf"import_module\(\s*['\"]{cli_modules}|from\s+{cli_modules}|import\s+{cli_modules}",
                         addon_src)


SCRIPT = r"""
import importlib.metadata as md, json, os, re, sys, time, tomllib
import numpy as np
from packaging.requirements import Requirement   # matplotlib's dependency
root, out_dir = sys.argv[1], sys.argv[2]
project = tomllib.load(open(os.path.join(root, "pyproject.toml"), "rb"))["project"]
canon = lambda n: re.sub(r"[-_.]+", "-", n).lower()
# the venv holds the declared runtime dependencies and what they require, nothing else
want = [canon(re.match(r"[A-Za-z0-9_.\-]+", r).group(0)) for r in project["dependencies"]]
closure, todo = set(), list(want)
while todo:
    d = todo.pop()
    if d in closure:
        continue
    closure.add(d)
    for r in map(Requirement, md.requires(d) or []):
        if r.marker is None or r.marker.evaluate({"extra": ""}):
            todo.append(canon(r.name))
# (the project itself is no dependency: an editable install leaves its illum.egg-info in the
#  repository root, which PYTHONPATH puts on sys.path)
have = {canon(d.metadata["Name"]) for d in md.distributions()} - {"pip", "setuptools", canon(project["name"])}
assert have == closure, ("installed but not declared", sorted(have - closure), "missing", sorted(closure - have))
import engine
assert engine.__file__.startswith(root), engine.__file__
from engine import RenderSettings, render
from engine.render import MODES
from engine.demo import demo_scene
times = {}
for mode in MODES:
    t = time.perf_counter()
    img = np.asarray(render(demo_scene(16, 12), RenderSettings(mode=mode, samples=2)).image)
    assert img.shape[:2] == (12, 16) and np.isfinite(img).all() and img[..., :3].mean() > 0.01, (mode, img.mean())
    times[mode] = round(time.perf_counter() - t, 1)
# `illum render demo`, through the entry point pyproject declares for `illum`
target = project["scripts"]["illum"]
mod, func = target.split(":")
main = getattr(__import__(mod, fromlist=[func]), func)
png = os.path.join(out_dir, "demo.png")
t = time.perf_counter()
rc = main(["render", "demo", "-o", png, "--samples", "2", "--width", "32", "--height", "24"])
assert rc == 0 and os.path.getsize(png) > 0, rc
times["illum render demo"] = round(time.perf_counter() - t, 1)
from PIL import Image
assert Image.open(png).size == (32, 24)
print("OK", json.dumps(times))
"""


def test_declared_runtime_deps_import_and_render_every_mode(tmp_path):
    """A fresh venv with pyproject's runtime dependencies only (numpy held at constraints.txt's
    1.26.4) runs the repository's engine (PYTHONPATH: numba's kernel cache under engine/__pycache__
    is the suite's, so this is warm after the first run with the same ILLUM_NUMBA_INLINE)."""
    venv = tmp_path / "venv"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / ("Scripts" if os.name == "nt" else "bin") / "python"
    t1 = time.perf_counter()
    # numba and llvmlite at the suite's own versions: the kernel cache is keyed by numba's
    # version (engine/_cache.py), and another version would replace the suite's warm cache
    from importlib.metadata import version
    same = [f"{d}=={version(d)}" for d in ("numba", "llvmlite")]
    (tmp_path / "same.txt").write_text("\n".join(same) + "\n")
    p = subprocess.run([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                        "-c", str(ROOT / "constraints.txt"), "-c", str(tmp_path / "same.txt"),
                        *PROJECT["dependencies"]],
                       capture_output=True, text=True, timeout=900)
    t2 = time.perf_counter()
    if p.returncode != 0 and re.search(r"No matching distribution|Could not find a version|"
                                       r"Failed to establish|Temporary failure|Network is unreachable",
                                       p.stderr):
        pytest.skip(f"the runtime dependencies could not be installed (offline?): {p.stderr[-400:]}")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PYTHON", "VIRTUAL_ENV", "NUMBA_CACHE_DIR"))}
    env.update(PYTHONPATH=str(ROOT), PYTHONNOUSERSITE="1",
               ILLUM_NUMBA_INLINE=os.environ.get("ILLUM_NUMBA_INLINE", "never"))
    r = subprocess.run([str(py), "-c", SCRIPT, str(ROOT), str(tmp_path)], capture_output=True, text=True,
                       timeout=1800, cwd=str(tmp_path), env=env)
    t3 = time.perf_counter()
    print(f"[venv {t1 - t0:.1f} s, pip install {t2 - t1:.1f} s, renders {t3 - t2:.1f} s]")
    assert r.returncode == 0 and "OK" in r.stdout, r.stdout[-3000:] + r.stderr[-3000:]
    print(r.stdout.strip().splitlines()[-1])
