"""addon/build.py: the legacy zip (engine vendored), the extension layout, and one
extension zip per platform checked against its manifest and Blender's rules."""
import glob
import importlib.util
import os
import re
import subprocess
import sys
import time
import tomllib
import zipfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PLATFORMS = ("windows-x64", "macos-arm64", "linux-x64")   # macos-x64: build.NOT_SHIPPED
# Blender's platform names (blender_ext.py: platform_from_this_system's system-machine pairs)
BLENDER_PLATFORMS = {"windows-x64", "windows-arm64", "macos-x64", "macos-arm64", "linux-x64", "linux-arm64"}


def _build_module():
    # Loaded by path: putting addon/ on sys.path would shadow the `engine` package
    # with addon/engine.py for every later test.
    spec = importlib.util.spec_from_file_location("illum_addon_build",
                                                  os.path.join(ROOT, "addon", "build.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _validators():
    """{Blender version: its bl_pkg/cli/blender_ext.py}: the installed bpy's and those of
    the .venv-bpy4* environments .ci/run makes beside .venv (Blender 4.2 LTS, 4.5 LTS)."""
    found, pythons = {}, {}
    pattern = os.path.join("lib", "python3*", "site-packages", "bpy", "*", "scripts", "addons_core",
                           "bl_pkg", "cli", "blender_ext.py")
    prefixes = [sys.prefix] + sorted(glob.glob(os.path.join(ROOT, ".venv-bpy4*")))
    for prefix in prefixes:
        for tool in glob.glob(os.path.join(prefix, pattern)):
            ver = tool.split(os.sep + "bpy" + os.sep)[1].split(os.sep)[0]
            found.setdefault(ver, tool)
            pythons.setdefault(ver, sys.executable if prefix == sys.prefix
                               else os.path.join(prefix, "bin", "python"))
    return found, pythons


VALIDATORS, BLENDER_PYTHONS = _validators()


def _load_tool(ver):
    spec = importlib.util.spec_from_file_location(f"blender_ext_{ver.replace('.', '_')}", VALIDATORS[ver])
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_legacy_zip_and_extension(tmp_path):
    build = _build_module()
    legacy, zips, errors = build.build(str(tmp_path / "dist"), wheels=False)
    names = zipfile.ZipFile(legacy).namelist()
    assert "illum/__init__.py" in names and "illum/blender_manifest.toml" in names
    assert "illum/vendor/engine/__init__.py" in names and "illum/vendor/engine/scene.py" in names
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    assert list(zips) == [None] and errors == {}
    ext, wheels = zips[None]
    assert os.path.basename(ext) == f"illum-{build.version()}-extension.zip" and wheels == []
    z = zipfile.ZipFile(ext)
    enames = z.namelist()
    assert "blender_manifest.toml" in enames and "vendor/engine/render.py" in enames
    assert not any(n.endswith(".whl") for n in enames)
    manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
    assert "wheels" not in manifest and sorted(manifest["platforms"]) == sorted(PLATFORMS)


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
    pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed")
    if not VALIDATORS:
        pytest.skip("this bpy has no bl_pkg/cli/blender_ext.py")
    build = _build_module()
    _, zips, _ = build.build(str(tmp_path / "dist"), wheels=False)
    src = tmp_path / "src"
    zipfile.ZipFile(zips[None][0]).extractall(src)
    for ver, tool in VALIDATORS.items():
        out = tmp_path / f"out-{ver}"
        out.mkdir()
        p = subprocess.run([sys.executable, tool, "build", "--source-dir", str(src),
                            "--output-dir", str(out)], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0 and any(f.endswith(".zip") for f in os.listdir(out)), (ver, p.stdout + p.stderr)


# ---------------------------------------------------------------- one zip per platform

def test_macos_x64_is_refused_with_its_reason(tmp_path):
    build = _build_module()
    assert set(build.PLATFORMS) == set(PLATFORMS) and set(build.NOT_SHIPPED) == {"macos-x64"}
    with pytest.raises(ValueError, match="macos-x64: not built: numba has no macOS x86_64 wheels"):
        build.build(str(tmp_path / "dist"), platforms=["linux-x64", "macos-x64"])
    assert not (tmp_path / "dist").exists()


@pytest.fixture(scope="session")
def platform_build(tmp_path_factory):
    """All four platform zips, built once per session (the wheels downloaded once into
    a session cache): (legacy zip, {platform: (zip, wheels)}, {platform: error}, seconds)."""
    build = _build_module()
    base = tmp_path_factory.mktemp("platform_build")
    t0 = time.perf_counter()
    legacy, zips, errors = build.build(str(base / "dist"), platforms=PLATFORMS,
                                       wheel_cache=str(base / "wheels"))
    return build, zips, errors, time.perf_counter() - t0


def _zip_for(platform_build, plat):
    build, zips, errors, seconds = platform_build
    if plat in errors:
        pytest.skip(f"{plat}: its wheels could not be downloaded, so no zip was built "
                    f"(offline?): {errors[plat][-300:]}")
    print(f"[build of {len(zips)} platform zips: {seconds:.1f} s]")
    return build, zips[plat]


def _wheel_dist(filename):
    name, ver = filename.split("-")[:2]
    return re.sub(r"[-_.]+", "-", name).lower(), ver


@pytest.mark.parametrize("plat", PLATFORMS)
def test_platform_zip_carries_its_wheels(platform_build, plat):
    """The zip is named as Blender names a split build; its manifest says this platform
    alone and lists exactly the wheels it holds, each of which Blender's own wheel rules
    (blender_ext.py: wheel platform tag -> Blender platform; python tag) accept for it."""
    build, (path, wheels) = _zip_for(platform_build, plat)
    ver = build.version()
    assert os.path.basename(path) == f"illum-{ver}-{plat.replace('-', '_')}.zip"
    z = zipfile.ZipFile(path)
    names = z.namelist()
    manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
    assert manifest["platforms"] == [plat] and plat in BLENDER_PLATFORMS
    assert manifest["id"] == "illum" and manifest["version"] == ver
    listed = manifest["wheels"]
    assert all(w.startswith("./wheels/") for w in listed), listed
    in_zip = sorted(n for n in names if n.endswith(".whl"))
    assert sorted(w[2:] for w in listed) == in_zip == sorted(f"wheels/{w}" for w in wheels)
    for n in in_zip:                        # a whole wheel, not a truncated download
        assert zipfile.ZipFile(z.open(n)).testzip() is None, n
    # every pinned distribution once, at the pinned version
    pins = {re.sub(r"[-_.]+", "-", n).lower(): v for n, v in (w.split("==") for w in build.WHEELS)}
    dists = [_wheel_dist(os.path.basename(w)) for w in listed]
    assert sorted(dists) == sorted(pins.items()), (dists, pins)
    assert "__init__.py" in names and "vendor/engine/render.py" in names
    if not VALIDATORS:
        pytest.skip("no bpy with bl_pkg/cli/blender_ext.py: Blender's wheel rules not checked")
    for bver in VALIDATORS:
        tool = _load_tool(bver)
        for w in listed:
            assert tool.blender_platform_compatible_with_wheel_platform_from_filepath(plat, w), (bver, plat, w)
            for other in BLENDER_PLATFORMS - {plat}:   # nothing for another platform slipped in
                tag = os.path.basename(w)[:-4].split("-")[-1]
                assert tag == "any" or not tool.blender_platform_compatible_with_wheel_platform_from_filepath(
                    other, w), (bver, other, w)
            pyvers = tool.python_versions_from_wheel(os.path.basename(w))
            assert not isinstance(pyvers, str) and ((3, 11) in pyvers or (3,) in pyvers), (bver, w, pyvers)


@pytest.mark.parametrize("bver", ["4.2", "5.0"])
@pytest.mark.parametrize("plat", PLATFORMS)
def test_platform_zip_passes_blender_validate(platform_build, plat, bver):
    """``blender_ext.py validate`` of Blender 4.2 LTS (.venv-bpy42) and 5.0 (bpy) accepts it."""
    _, (path, _) = _zip_for(platform_build, plat)
    if bver not in VALIDATORS:
        pytest.skip(f"no Blender {bver} extension validator (bpy {bver} under .venv or .venv-bpy42); "
                    f"found {sorted(VALIDATORS)}")
    p = subprocess.run([sys.executable, VALIDATORS[bver], "validate", path],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "Success" in p.stdout, p.stdout + p.stderr


def test_platform_zips_match_blenders_split_build(platform_build, tmp_path):
    """Blender's own ``extension build --split-platforms``, given the same files with every
    platform's wheels, writes the same zip names, the same files in each and the same
    per-platform wheel lists as build.py."""
    build, zips, errors, _ = platform_build
    if errors:
        pytest.skip(f"wheels missing for {sorted(errors)} (offline?): no complete set to compare")
    if not VALIDATORS:
        pytest.skip("no bpy with bl_pkg/cli/blender_ext.py")
    src = tmp_path / "src"
    first = next(iter(zips.values()))[0]
    with zipfile.ZipFile(first) as z:
        z.extractall(src, [n for n in z.namelist() if not n.endswith(".whl")])
    wheels = []
    for plat, (path, names) in zips.items():
        with zipfile.ZipFile(path) as z:
            for n in names:
                if not (src / "wheels" / n).exists():
                    z.extract(f"wheels/{n}", src)
                    wheels.append(n)
    text = (src / "blender_manifest.toml").read_text()
    text = re.sub(r"^platforms = .*$", "platforms = [" + ", ".join(f'"{p}"' for p in zips) + "]", text, flags=re.M)
    text = re.sub(r"^wheels = \[.*?\]\n", "wheels = [" + ", ".join(f'"./wheels/{w}"' for w in sorted(wheels))
                  + "]\n", text, flags=re.M | re.S)
    (src / "blender_manifest.toml").write_text(text)
    for bver, tool in VALIDATORS.items():
        out = tmp_path / f"out-{bver}"
        out.mkdir()
        p = subprocess.run([sys.executable, tool, "build", "--split-platforms", "--source-dir", str(src),
                            "--output-dir", str(out)], capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, (bver, p.stdout + p.stderr)
        assert sorted(os.listdir(out)) == sorted(os.path.basename(z[0]) for z in zips.values()), bver
        for plat, (path, names) in zips.items():
            theirs = zipfile.ZipFile(out / os.path.basename(path))
            ours = zipfile.ZipFile(path)
            assert sorted(theirs.namelist()) == sorted(ours.namelist()), (bver, plat)
            gen = tomllib.loads(theirs.read("blender_manifest.toml").decode())["build"]["generated"]
            mine = tomllib.loads(ours.read("blender_manifest.toml").decode())
            assert gen["platforms"] == mine["platforms"] == [plat], (bver, plat)
            assert sorted(gen["wheels"]) == sorted(mine["wheels"]), (bver, plat)


INSTALL = r"""
import os, sys
import bpy
import addon_utils
r = bpy.ops.extensions.package_install_files(filepath=sys.argv[-1], repo="user_default", enable_on_install=True)
mods = [m.__name__ for m in addon_utils.modules() if m.__name__.endswith(".illum")]
site = bpy.utils.user_resource("EXTENSIONS", path=os.path.join(".local", "lib", "python3.11", "site-packages"))
bpy.context.scene.render.engine = "ILLUM"
print("RESULT", repr((sorted(r), [m for m in mods if addon_utils.check(m)[1]],
      sorted(f[:-len(".dist-info")] for f in os.listdir(site) if f.endswith(".dist-info")),
      bpy.context.scene.render.engine)), flush=True)
# bpy 4.2.23 segfaults at interpreter exit once addon.properties.register() has run (from
# the repository too, and after unregister; bpy 5.0 exits cleanly): not what this checks
os._exit(0)
"""


@pytest.mark.parametrize("bver", ["4.2", "5.0"])
def test_this_platforms_zip_installs_in_blender(platform_build, bver, tmp_path):
    """Blender (4.2 LTS from .venv-bpy42, 5.0 the bpy at hand) installs this machine's
    platform zip from disk into a scratch user directory: the add-on is enabled, ILLUM
    is a render engine, and every wheel the manifest lists is installed.  (The script
    leaves with os._exit: bpy 4.2.23 segfaults at exit after the add-on's properties
    were registered, a separate bug.)"""
    if bver not in VALIDATORS:
        pytest.skip(f"no Blender {bver} (bpy {bver} under .venv or .venv-bpy42); found {sorted(VALIDATORS)}")
    plat = _load_tool(bver).platform_from_this_system()
    if plat not in PLATFORMS:
        pytest.skip(f"this machine is {plat}: no zip for it")
    _, (path, wheels) = _zip_for(platform_build, plat)
    env = {k: v for k, v in os.environ.items() if not k.startswith("BLENDER_USER")}
    env["BLENDER_USER_RESOURCES"] = str(tmp_path / "user")
    p = subprocess.run([BLENDER_PYTHONS[bver], "-c", INSTALL, path], capture_output=True, text=True,
                       timeout=300, env=env, cwd=str(tmp_path))
    line = [l for l in p.stdout.splitlines() if l.startswith("RESULT ")]
    assert p.returncode == 0 and line, p.stdout[-2000:] + p.stderr[-2000:]
    ops, enabled, dists, engine = eval(line[0][len("RESULT "):])
    assert ops == ["FINISHED"] and enabled == ["bl_ext.user_default.illum"] and engine == "ILLUM"
    assert dists == sorted("-".join(w.split("-")[:2]) for w in wheels), (dists, wheels)
