"""Build the installable add-on: ``python addon/build.py [--platforms P ...] [--no-wheels] [--out dist]``.

Writes into ``dist/``:

* ``illum-<version>.zip`` — legacy add-on (Blender 3.x/4.x "Install from
  Disk"): one folder ``illum/`` holding the add-on with the repository's
  ``engine/`` vendored as ``illum/vendor/engine`` (``_vendor.py`` puts
  ``vendor/`` on ``sys.path``).  numba must already be importable by that
  Blender's Python (Debian's blender: ``apt install python3-numba``).
* ``illum-<version>-<platform>.zip`` for each platform (``windows_x64``,
  ``macos_arm64``, ``linux_x64``: Blender's name for a split build,
  ``blender --command extension build --split-platforms``; no ``macos_x64``,
  see :data:`NOT_SHIPPED`) — extension
  (Blender 4.2+): the same files at the top level, ``wheels/`` with that
  platform's CPython 3.11 wheels of :data:`WHEELS` (``pip download`` at build
  time, the same pinned versions for every platform) and a manifest whose
  ``platforms = ["<platform>"]`` and ``wheels = [...]`` name that platform and
  its wheels, as Blender's split build does.  A platform whose download fails
  is left out and named on stderr; with no wheels at all (``--no-wheels``,
  offline) one ``illum-<version>-extension.zip`` without wheels is written
  instead and says so: numba must then be installed into Blender's Python by
  hand.

The wheels are what the add-on's code imports that Blender's Python lacks
(Blender bundles numpy): numba and llvmlite for every render, OpenEXR, Pillow
and pypng for image textures read as Cycles reads them (engine.shader.imagefile:
EXR files, 16-bit PNGs, PREMUL 8-bit files).

Only the standard library is needed; numpy comes with Blender.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SKIP_DIRS = {"__pycache__", ".pytest_cache", "vendor", "wheels"}
SKIP_FILES = {"build.py"}

# The extension's wheels, one version for every platform: numba and llvmlite as the
# test suite runs them (numba 0.68 supports the numpy 1.26 Blender 4.2 - 5.0 bundle).
WHEELS = ("numba==0.68.1", "llvmlite==0.50.0", "OpenEXR==3.5.5", "pillow==13.0.0",
          "pypng==0.20220715.0")
PYTHON = "3.11"          # Blender 4.2 - 5.0's Python

# Blender platform -> pip --platform tags (pip expands a macOS tag to older releases
# and universal2 itself; manylinux is listed down from glibc 2.28, Blender 4.2's floor).
# macOS 12: numba 0.63+ has no macOS 11 wheels (Blender 4.2 itself starts at 11.2).
PLATFORMS = {
    "windows-x64": ["win_amd64"],
    "macos-arm64": ["macosx_12_0_arm64"],
    "linux-x64": [f"manylinux_2_{m}_x86_64" for m in range(28, 16, -1)] + ["manylinux2014_x86_64"],
}
NOT_SHIPPED = {
    "macos-x64": "numba has no macOS x86_64 wheels after 0.62.1 (0.63 dropped Intel Macs), and with "
                 "0.62.1 / llvmlite 0.45.1 LLVM spent over 15 min optimising LOCAL's parallel row "
                 "kernel (engine/integrators/local.py _local_rows) without finishing, where 0.68.1 "
                 "compiles it in 37 s on the same machine; "
                 "Blender 5.0 has no Intel Mac build either (4.5 LTS is the last)",
}


def version():
    text = open(os.path.join(HERE, "blender_manifest.toml"), encoding="utf-8").read()
    return re.search(r'^version\s*=\s*"([^"]+)"', text, re.M).group(1)


def zip_name(ver, platform=None):
    """Blender's file name for a (split) build: ``illum-0.1.0-linux_x64.zip``."""
    return f"illum-{ver}-{platform.replace('-', '_')}.zip" if platform else f"illum-{ver}-extension.zip"


def _copy_tree(src, dst, skip_files=()):
    for dirpath, dirnames, filenames in os.walk(src):
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS and not d.startswith(".")]
        rel = os.path.relpath(dirpath, src)
        os.makedirs(os.path.join(dst, rel), exist_ok=True)
        for f in filenames:
            if f in skip_files or f.endswith((".pyc", ".nbi", ".nbc")):
                continue
            shutil.copy2(os.path.join(dirpath, f), os.path.join(dst, rel, f))


def stage(dst):
    """The add-on folder with ``vendor/engine`` inside it."""
    _copy_tree(HERE, dst, SKIP_FILES)
    _copy_tree(os.path.join(ROOT, "engine"), os.path.join(dst, "vendor", "engine"))
    return dst


def _zip(folder, zip_path, prefix="", extra=()):
    """Zip ``folder``; ``extra`` (path in zip, file) pairs are stored as they are
    (wheels are zips already, as Blender's build stores them)."""
    with zipfile.ZipFile(zip_path, "w", zipfile.ZIP_DEFLATED) as z:
        for dirpath, _, filenames in os.walk(folder):
            for f in sorted(filenames):
                full = os.path.join(dirpath, f)
                z.write(full, os.path.join(prefix, os.path.relpath(full, folder)))
        for arc, full in extra:
            z.write(full, arc, compress_type=zipfile.ZIP_STORED)


def _canon(name):
    return re.sub(r"[-_.]+", "_", name).lower()


def _wanted(filename):
    """True when a wheel file is one of the pinned :data:`WHEELS` (name and version)."""
    parts = filename[:-4].split("-")
    return len(parts) >= 5 and any(
        _canon(parts[0]) == _canon(n) and parts[1] == v for n, v in (w.split("==") for w in WHEELS))


def download_wheels(dst, platform):
    """pip download the pinned wheels for one Blender platform into ``dst`` (a cache:
    files already there are not fetched again) → (wheel paths, error text or None)."""
    os.makedirs(dst, exist_ok=True)
    have = [f for f in os.listdir(dst) if f.endswith(".whl") and _wanted(f)]
    if len(have) < len(WHEELS):
        cmd = [sys.executable, "-m", "pip", "download", "--only-binary=:all:", "--no-deps",
               "--implementation", "cp", "--python-version", PYTHON, "--dest", dst]
        for tag in PLATFORMS[platform]:
            cmd += ["--platform", tag]
        try:
            p = subprocess.run(cmd + list(WHEELS), capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.TimeoutExpired) as exc:
            return [], f"pip download failed: {exc}"
        have = [f for f in os.listdir(dst) if f.endswith(".whl") and _wanted(f)]
        if p.returncode != 0 or len(have) < len(WHEELS):
            return [], f"pip download for {platform} failed (offline?):\n{p.stderr[-800:]}"
    return [os.path.join(dst, f) for f in sorted(have)], None


def write_manifest(folder, wheels, platforms):
    """The staged manifest with ``platforms`` and ``wheels`` (names in ``./wheels/``)."""
    path = os.path.join(folder, "blender_manifest.toml")
    text = open(path, encoding="utf-8").read()
    listed = ", ".join(f'"{p}"' for p in platforms)
    text, n = re.subn(r"^platforms\s*=.*$", f"platforms = [{listed}]", text, flags=re.M)
    assert n == 1, "blender_manifest.toml must have one top-level platforms = [...] line"
    if wheels:
        # Top-level key: it must come before the first [table] header.
        items = ",\n".join(f'  "./wheels/{w}"' for w in wheels)
        entry = f"wheels = [\n{items},\n]\n\n"
        m = re.search(r"^\[", text, re.M)
        text = text[:m.start()] + entry + text[m.start():] if m else text + "\n" + entry
    open(path, "w", encoding="utf-8").write(text)


def build(out_dir, wheels=True, platforms=None, wheel_cache=None):
    """Build the legacy zip and the extension zips.

    Returns ``(legacy_zip, {platform: (zip, [wheel names])}, {platform: error})``;
    with no wheels (``wheels=False`` or every download failed) the dict holds one
    entry under ``None``: ``illum-<version>-extension.zip`` without wheels."""
    platforms = list(platforms or PLATFORMS)
    for p in platforms:
        if p in NOT_SHIPPED:
            raise ValueError(f"{p}: not built: {NOT_SHIPPED[p]}")
    unknown = [p for p in platforms if p not in PLATFORMS]
    if unknown:
        raise ValueError(f"unknown platform(s) {unknown}: choose from {list(PLATFORMS)}")
    os.makedirs(out_dir, exist_ok=True)
    ver = version()
    zips, errors = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        cache = wheel_cache or os.path.join(tmp, "wheels")
        legacy = stage(os.path.join(tmp, "illum"))
        legacy_zip = os.path.join(out_dir, f"illum-{ver}.zip")
        _zip(legacy, legacy_zip, prefix="illum")
        ext = stage(os.path.join(tmp, "ext"))
        shutil.copy2(os.path.join(ext, "blender_manifest.toml"), os.path.join(tmp, "manifest.toml"))
        for plat in (platforms if wheels else []):
            paths, err = download_wheels(os.path.join(cache, plat), plat)
            if err:
                errors[plat] = err
                print(f"build: {plat}: no extension zip: {err}", file=sys.stderr)
                continue
            names = [os.path.basename(p) for p in paths]
            shutil.copy2(os.path.join(tmp, "manifest.toml"), os.path.join(ext, "blender_manifest.toml"))
            write_manifest(ext, names, [plat])
            path = os.path.join(out_dir, zip_name(ver, plat))
            _zip(ext, path, extra=[(f"wheels/{n}", p) for n, p in zip(names, paths)])
            zips[plat] = (path, names)
        if not zips:
            if wheels:
                print("build: no wheels could be downloaded: extension built WITHOUT wheels",
                      file=sys.stderr)
            write_manifest(ext, [], platforms)
            path = os.path.join(out_dir, zip_name(ver))
            _zip(ext, path)
            zips[None] = (path, [])
    return legacy_zip, zips, errors


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "dist"))
    ap.add_argument("--platforms", nargs="+", default=list(PLATFORMS), choices=[*PLATFORMS, *NOT_SHIPPED],
                    metavar="PLATFORM", help=f"extension platforms (default: all of {', '.join(PLATFORMS)})")
    ap.add_argument("--no-wheels", action="store_true",
                    help="download nothing: one extension zip without wheels")
    ap.add_argument("--wheel-cache", default=None,
                    help="keep downloaded wheels here (<dir>/<platform>/) for the next build")
    a = ap.parse_args(argv)
    try:
        legacy, zips, errors = build(a.out, wheels=not a.no_wheels, platforms=a.platforms,
                                     wheel_cache=a.wheel_cache)
    except ValueError as exc:
        ap.error(str(exc))
    print(legacy)
    for plat, (path, names) in zips.items():
        size = os.path.getsize(path) / 2**20
        print(f"{path}  ({size:.1f} MiB; " + ("wheels: " + ", ".join(names) if names else "no wheels") + ")")
    return 1 if errors and a.platforms and not a.no_wheels else 0


if __name__ == "__main__":
    sys.exit(main())
