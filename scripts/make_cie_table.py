"""Write engine/data/cie1931_2deg_5nm.csv from colour-science (run once; the CSV is committed).

The CIE 1931 2 degree standard observer colour-matching functions
xbar, ybar, zbar (CIE 015:2018, as tabulated by colour-science in
``colour.MSDS_CMFS['CIE 1931 2 Degree Standard Observer']``, 1 nm from 360 to
830 nm), sampled every 5 nm. The engine reads this table at run time for the
spectral locus so that colour-science stays a test-only dependency.

Usage:  python scripts/make_cie_table.py [OUT.csv]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "engine" / "data" / "cie1931_2deg_5nm.csv"


def main(argv: list[str] | None = None) -> int:
    import colour  # test/tooling dependency only

    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else DEFAULT_OUT
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    wl = cmfs.wavelengths
    keep = np.isclose(np.mod(wl, 5.0), 0.0)
    wl, xyz = wl[keep], cmfs.values[keep]
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="\n") as f:
        f.write(f"# CIE 1931 2-degree standard observer colour-matching functions, 5 nm, "
                f"from colour-science {colour.__version__} by scripts/make_cie_table.py\n")
        f.write("wavelength_nm,xbar,ybar,zbar\n")
        for w, (x, y, z) in zip(wl, xyz):
            f.write(f"{w:g},{float(x)!r},{float(y)!r},{float(z)!r}\n")
    print(f"wrote {out} ({len(wl)} rows, {wl[0]:g}-{wl[-1]:g} nm)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
