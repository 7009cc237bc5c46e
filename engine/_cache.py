"""Where numba keeps compiled kernels: a directory named by the engine's sources.

numba re-validates a cached function only against the file that defines it,
but the render kernels compile code from many files into themselves (the
shader evaluator, the BSDFs, the traversal): after an edit to
``engine/shader/svm.py`` a kernel of ``engine/integrators/path.py`` would be
loaded from the cache with the old evaluator inside.  So the cache lives in
``engine/__pycache__/numba-<ILLUM_NUMBA_INLINE or default>-<hash>``, the hash
taken over every ``engine/**/*.py`` and the numba version: any change to any
source is a fresh cache, never a stale kernel.  Older siblings of the same
inlining setting are removed (inlined and called helpers keep a cache each).
A NUMBA_CACHE_DIR set
by the caller (benchmarks, the Blender 3.4 tests) is left alone.  Where the
package directory is not writable the user's cache directory is used.
"""
import glob
import hashlib
import os
import re
import shutil
import sys

_ROOT = os.path.dirname(os.path.abspath(__file__))


def source_hash():
    h = hashlib.sha1()
    # sources, and the data some kernels read as compile-time constants (albedo tables)
    for path in sorted(glob.glob(os.path.join(_ROOT, "**", "*.py"), recursive=True)
                       + glob.glob(os.path.join(_ROOT, "data", "*.npz"))):
        h.update(os.path.relpath(path, _ROOT).encode())
        with open(path, "rb") as fh:
            h.update(fh.read())
    try:
        from importlib.metadata import version
        h.update(version("numba").encode())
    except Exception:          # noqa: BLE001  (numba importable without metadata: Debian's)
        pass
    return h.hexdigest()[:16]


def _writable(d):
    try:
        os.makedirs(d, exist_ok=True)
        probe = os.path.join(d, ".probe")
        with open(probe, "w"):
            pass
        os.remove(probe)
        return True
    except OSError:
        return False


def configure():
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    # inlined and called helpers (engine/_jit.py) compile to different kernels: a cache each,
    # neither removing the other's
    prefix = "numba-" + (os.environ.get("ILLUM_NUMBA_INLINE") or "default") + "-"
    name = prefix + source_hash()
    base = os.path.join(_ROOT, "__pycache__")
    if not _writable(os.path.join(base, name)):
        base = os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "illum")
        os.makedirs(os.path.join(base, name), exist_ok=True)
    for old in glob.glob(os.path.join(base, "numba-*")):
        stem = os.path.basename(old)
        legacy = re.fullmatch(r"numba-[0-9a-f]{16}", stem) is not None   # before the prefix
        if stem != name and (stem.startswith(prefix) or legacy):
            shutil.rmtree(old, ignore_errors=True)
    d = os.path.join(base, name)
    os.environ["NUMBA_CACHE_DIR"] = d
    if "numba" in sys.modules:               # imported before the engine: re-read the setting
        from numba.core import config
        config.reload_config()
    return d
