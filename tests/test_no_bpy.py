"""The renderer never imports Blender (DESIGN.md): checked statically over the
source and dynamically by importing every engine module in a fresh process."""
import pathlib
import re
import subprocess
import sys

ENGINE = pathlib.Path(__file__).resolve().parents[1] / "engine"
PATTERN = re.compile(r"^\s*(import|from)\s+(bpy|mathutils|bmesh|bgl|gpu)\b|import_module\(\s*['\"](bpy|mathutils)", re.M)


def test_no_static_blender_imports():
    offenders = [str(p) for p in ENGINE.rglob("*.py") if PATTERN.search(p.read_text())]
    assert offenders == [], f"engine modules importing Blender: {offenders}"


def test_the_engine_never_imports_the_addon_or_the_reference():
    """engine → addon / reference would be a back edge: the add-on and Cycles' reference
    side (reference/) import the engine, never the other way round.  The one way from the
    engine to them is the ``illum`` command's dispatch by module name (engine/cli.py:
    ``illum render file.blend`` loads through addon.loader, ``illum compare`` runs
    reference.compare), as an entry point would."""
    edge = re.compile(r"^\s*(import|from)\s+(addon|reference)\b", re.M)
    offenders = [str(p) for p in ENGINE.rglob("*.py") if edge.search(p.read_text())]
    assert offenders == [], f"engine modules importing the add-on or reference/: {offenders}"
    addon_dir = ENGINE.parent / "addon"
    offenders = [str(p) for p in addon_dir.rglob("*.py")
                 if re.search(r"^\s*(import|from)\s+reference\b", p.read_text(), re.M)]
    assert offenders == [], f"add-on modules importing reference/ (it does not ship): {offenders}"


def test_importing_every_engine_module_loads_no_blender():
    mods = sorted("engine." + ".".join(p.relative_to(ENGINE).with_suffix("").parts)
                  for p in ENGINE.rglob("*.py") if p.name != "__init__.py")
    code = ("import importlib, sys\n"
            f"for m in {mods!r}:\n    importlib.import_module(m)\n"
            "bad = [m for m in ('bpy', 'mathutils', 'bmesh') if m in sys.modules]\n"
            "print(bad); sys.exit(1 if bad else 0)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_mode_renders_with_the_declared_runtime_dependencies_only():
    """scipy (a test extra) and the other test-only packages are not runtime
    dependencies: with them made unimportable, every engine module imports and
    RADIOSITY (the mode that used scipy.sparse for its patch graph) renders."""
    code = ("import sys\n"
            "for m in ('scipy', 'colour', 'hypothesis', 'flip_evaluator'):\n"
            "    sys.modules[m] = None\n"
            "import importlib, pathlib\n"
            f"root = pathlib.Path({str(ENGINE)!r})\n"
            "for p in sorted(root.rglob('*.py')):\n"
            "    if p.name != '__init__.py':\n"
            "        importlib.import_module('engine.' + '.'.join(p.relative_to(root).with_suffix('').parts))\n"
            "from engine import RenderSettings, render\n"
            "from engine.demo import demo_scene\n"
            "sc = demo_scene(24, 18)\n"
            "out = render(sc, RenderSettings(mode='RADIOSITY', samples=1))\n"
            "import numpy as np\n"
            "assert np.isfinite(out.image).all() and out.image[..., :3].mean() > 0.01\n"
            "print('ok')\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900,
                       cwd=str(ENGINE.parent))
    assert r.returncode == 0 and "ok" in r.stdout, r.stdout + r.stderr
