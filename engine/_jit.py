"""How the kernels ask numba to inline small functions, per numba version.

numba >= 0.57 (the venv's 0.68): ``inline="always"`` — numba IR inlining,
which keeps nested tuples of arrays out of hot loops (NRT reference counts)
and lets a kernel's parfor see through its helpers.

numba < 0.57 (Debian's python3-numba 0.56, the Blender 3.4 binary): its IR
inliner deep-copies the callee's IR at every call site, and nested inlined
helpers multiply that: the PREVIEW kernel took about 7 minutes to compile
cold on one core.  There every helper is compiled as a function of its own
(``"never"``) and LLVM inlines what is small: the same kernel compiles in
about 20 s (measured: CPU time of a cold PREVIEW render, numba 0.56.4).

Every helper carries ``error_model="numpy"`` (1/0 = inf, as in the slab
tests): an IR-inlined function takes its caller's error model, a called one
its own.  The two alloca intrinsics (engine/accel/intrinsics.py) stay
inlined in every version: their stack must live in the caller's frame.
"""
import os

import numba as nb

# IR inlining is affordable from numba 0.57 on (module doc).  INLINE is what the
# helpers use; ILLUM_NUMBA_INLINE=always|never overrides it (benchmarks of the
# two) — not the traversal overloads', which follow IR_INLINING alone
# (engine/accel/instance.py).
IR_INLINING = nb.version_info[:2] >= (0, 57)
INLINE = os.environ.get("ILLUM_NUMBA_INLINE") or ("always" if IR_INLINING else "never")
if INLINE not in ("always", "never"):
    raise ValueError(f"ILLUM_NUMBA_INLINE={INLINE!r}: expected 'always' or 'never'")
