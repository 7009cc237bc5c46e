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


def test_importing_every_engine_module_loads_no_blender():
    mods = sorted("engine." + ".".join(p.relative_to(ENGINE).with_suffix("").parts)
                  for p in ENGINE.rglob("*.py") if p.name != "__init__.py")
    code = ("import importlib, sys\n"
            f"for m in {mods!r}:\n    importlib.import_module(m)\n"
            "bad = [m for m in ('bpy', 'mathutils', 'bmesh') if m in sys.modules]\n"
            "print(bad); sys.exit(1 if bad else 0)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
