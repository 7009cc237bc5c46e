"""addon/build.py: the legacy zip (engine vendored) and the extension layout."""
import os
import subprocess
import sys
import zipfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _build_module():
    # Loaded by path: putting addon/ on sys.path would shadow the `engine` package
    # with addon/engine.py for every later test.
    import importlib.util
    spec = importlib.util.spec_from_file_location("illum_addon_build",
                                                  os.path.join(ROOT, "addon", "build.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_legacy_zip_and_extension(tmp_path):
    build = _build_module()
    legacy, ext, wheels = build.build(str(tmp_path / "dist"), wheels=False)
    names = zipfile.ZipFile(legacy).namelist()
    assert "illum/__init__.py" in names and "illum/blender_manifest.toml" in names
    assert "illum/vendor/engine/__init__.py" in names and "illum/vendor/engine/scene.py" in names
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    enames = zipfile.ZipFile(ext).namelist()
    assert "blender_manifest.toml" in enames and "vendor/engine/render.py" in enames
    assert wheels == []


def test_installed_zip_registers_with_vendored_engine(tmp_path):
    pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed")
    build = _build_module()
    legacy, _, _ = build.build(str(tmp_path / "dist"), wheels=False)
    zipfile.ZipFile(legacy).extractall(tmp_path / "addons")
    code = f"""
import sys
sys.path.insert(0, {str(tmp_path / 'addons')!r})
import illum
illum.register(); illum.unregister(); illum.register()
eng = illum._vendor.load_engine()
assert eng.__file__.startswith({str(tmp_path)!r}), eng.__file__
import bpy
bpy.context.scene.render.engine = 'ILLUM'
print('OK', eng.__file__)
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       cwd=str(tmp_path))
    assert "OK" in p.stdout, p.stdout[-2000:] + p.stderr[-2000:]


def test_manifest_validates_with_blender_ext(tmp_path):
    bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed")
    tool = None
    d = os.path.dirname(bpy.__file__)          # .../bpy/5.0/scripts/modules/bpy
    for _ in range(6):
        cand = os.path.join(d, "addons_core", "bl_pkg", "cli", "blender_ext.py")
        if os.path.isfile(cand):
            tool = cand
            break
        d = os.path.dirname(d)
    if tool is None:
        pytest.skip("this bpy has no bl_pkg/cli/blender_ext.py")
    build = _build_module()
    _, ext, _ = build.build(str(tmp_path / "dist"), wheels=False)
    src = tmp_path / "src"
    zipfile.ZipFile(ext).extractall(src)
    out = tmp_path / "out"
    out.mkdir()
    p = subprocess.run([sys.executable, tool, "build", "--source-dir", str(src),
                        "--output-dir", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and any(f.endswith(".zip") for f in os.listdir(out)), p.stdout + p.stderr
