"""Build the installable add-on: ``python addon/build.py [--no-wheels] [--out dist]``.

Writes into ``dist/``:

* ``illum-<version>.zip`` — legacy add-on (Blender 3.x/4.x "Install from
  Disk"): one folder ``illum/`` holding the add-on with the repository's
  ``engine/`` vendored as ``illum/vendor/engine`` (``_vendor.py`` puts
  ``vendor/`` on ``sys.path``).  numba must already be importable by that
  Blender's Python (Debian's blender: ``apt install python3-numba``).
* ``illum-<version>-extension.zip`` — extension (Blender 4.2+): the same files
  at the top level, ``wheels/`` with numba and llvmlite wheels for CPython
  3.11 / linux-x64 downloaded with ``pip download`` at build time, and the
  manifest's ``wheels = [...]`` listing them.  Offline, ``--no-wheels`` (or a
  failed download) builds it without wheels and says so: numba must then be
  installed into Blender's Python by hand.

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
# Pinned to the suite's versions; their wheels are manylinux_2_28 (Blender 4.2's glibc floor).
# With only manylinux2014 allowed pip fell back to numba 0.67 / llvmlite 0.49, whose LLVM
# spent over 12 min on LOCAL's parallel row kernel without finishing (Blender 4.5, cold);
# with 0.68.1 the whole cold LOCAL render took 62 s there.
WHEELS = ("numba==0.68.1", "llvmlite==0.50.0")
LINUX_TAGS = [f"manylinux_2_{m}_x86_64" for m in range(28, 16, -1)] + ["manylinux2014_x86_64"]


def version():
    text = open(os.path.join(HERE, "blender_manifest.toml"), encoding="utf-8").read()
    return re.search(r'^version\s*=\s*"([^"]+)"', text, re.M).group(1)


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


def _zip(folder, zip_path, prefix=""):
    with zipfile.ZipFile(zip_path, "w", zipfile.ZIP_DEFLATED) as z:
        for dirpath, _, filenames in os.walk(folder):
            for f in sorted(filenames):
                full = os.path.join(dirpath, f)
                z.write(full, os.path.join(prefix, os.path.relpath(full, folder)))


def download_wheels(dst, python="3.11", platforms=LINUX_TAGS):
    """pip download numba + llvmlite wheels → list of file names ([] when offline)."""
    os.makedirs(dst, exist_ok=True)
    cmd = [sys.executable, "-m", "pip", "download", "--only-binary=:all:", "--no-deps",
           "--python-version", python, "--dest", dst, *WHEELS]
    for tag in platforms:
        cmd += ["--platform", tag]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        print(f"build: pip download failed ({exc}): extension built WITHOUT wheels", file=sys.stderr)
        return []
    names = sorted(f for f in os.listdir(dst) if f.endswith(".whl"))
    if p.returncode != 0 or len(names) < len(WHEELS):
        print("build: pip download of numba/llvmlite failed (offline?): extension built WITHOUT "
              "wheels\n" + p.stderr[-800:], file=sys.stderr)
        return []
    return names


def write_manifest(folder, wheels):
    path = os.path.join(folder, "blender_manifest.toml")
    text = open(path, encoding="utf-8").read()
    if wheels:
        # Top-level key: it must come before the first [table] header.
        listed = ",\n".join(f'  "./wheels/{w}"' for w in wheels)
        entry = f"wheels = [\n{listed},\n]\n\n"
        m = re.search(r"^\[", text, re.M)
        text = text[:m.start()] + entry + text[m.start():] if m else text + "\n" + entry
    open(path, "w", encoding="utf-8").write(text)


def build(out_dir, wheels=True):
    """Build both zips; returns (legacy_zip, extension_zip, wheel names)."""
    os.makedirs(out_dir, exist_ok=True)
    ver = version()
    with tempfile.TemporaryDirectory() as tmp:
        legacy = stage(os.path.join(tmp, "illum"))
        legacy_zip = os.path.join(out_dir, f"illum-{ver}.zip")
        _zip(legacy, legacy_zip, prefix="illum")
        ext = stage(os.path.join(tmp, "ext"))
        names = download_wheels(os.path.join(ext, "wheels")) if wheels else []
        if not names:
            shutil.rmtree(os.path.join(ext, "wheels"), ignore_errors=True)
        write_manifest(ext, names)
        ext_zip = os.path.join(out_dir, f"illum-{ver}-extension.zip")
        _zip(ext, ext_zip)
    return legacy_zip, ext_zip, names


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "dist"))
    ap.add_argument("--no-wheels", action="store_true", help="do not download numba/llvmlite")
    a = ap.parse_args(argv)
    legacy, ext, names = build(a.out, wheels=not a.no_wheels)
    print(legacy)
    print(ext + ("  (wheels: " + ", ".join(names) + ")" if names else "  (no wheels)"))


if __name__ == "__main__":
    main()
