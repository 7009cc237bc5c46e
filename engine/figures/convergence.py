"""Convergence figures: radiosity's Jacobi / Gauss–Seidel / progressive
refinement on one closed box, and PATH's error against samples."""
import math

import numpy as np

from ..demo import quad


def box_scene():
    """A unit box seen from inside (faces pointing in), one wall (x = 0) red (material 1)."""
    from ..scene import Camera, Lights, Materials, Scene
    a = 1.0
    faces = [quad([0, 0, 0], [0, a, 0], [a, a, 0], [a, 0, 0]), quad([0, 0, a], [a, 0, a], [a, a, a], [0, a, a]),
             quad([0, 0, 0], [a, 0, 0], [a, 0, a], [0, 0, a]), quad([0, a, 0], [0, a, a], [a, a, a], [a, a, 0]),
             quad([0, 0, 0], [0, 0, a], [0, a, a], [0, a, 0]), quad([a, 0, 0], [a, a, 0], [a, a, a], [a, 0, a])]
    vs, ts, mat = [], [], []
    for i, (v, t) in enumerate(faces):
        vs.append(v); ts.append(t[:, [0, 2, 1]] + 4 * i); mat += [1 if i == 4 else 0] * 2
    sc = Scene(vertices=np.concatenate(vs), triangles=np.concatenate(ts), material=np.array(mat, np.int32),
               materials=Materials.make(2), lights=Lights.empty(), camera=Camera(width=8, height=8))
    return sc


def box_patches(patch_size=0.25, k=4):
    """Patches and ray-cast form factors (rows balanced: an enclosure) of
    box_scene; the ceiling's middle patches emit, one wall is red."""
    from ..accel import build_bvh
    from ..radiosity import formfactors as ff
    from ..radiosity.patches import make_patches
    sc = box_scene()
    p = make_patches(sc, patch_size)
    F = ff.raycast_matrix(build_bvh(sc.vertices, sc.triangles), p, ff.sample_points(p, k))
    ff.normalize_rows(F, "all")
    rho = np.where((p.material == 1)[:, None], [0.75, 0.2, 0.2], [0.75, 0.75, 0.75])
    E = np.zeros((p.count, 3))
    c = p.centroid
    lamp = (p.normal[:, 2] < -0.9) & (np.abs(c[:, 0] - 0.5) < 0.3) & (np.abs(c[:, 1] - 0.5) < 0.3)
    E[lamp] = 10.0
    return p, F.astype(np.float64), rho, E


def radiosity_convergence(patch_size=0.25, tol=1e-6):
    """Residual / unshot energy against work (sweeps; progressive: shots / P) of the
    three solvers, and their final agreement with the direct (LU) solve."""
    from ..radiosity import solvers
    p, F, rho, E = box_patches(patch_size)
    P = p.count
    ref = solvers.direct(F, rho, E, p.area).B
    out = {"patches": P, "tol": tol}
    for name, sol in (("jacobi", solvers.jacobi(F, rho, E, p.area, tol=tol, max_iter=100000)),
                      ("gauss_seidel", solvers.gauss_seidel(F, rho, E, p.area, tol=tol, max_iter=100000)),
                      ("progressive", solvers.progressive(rho, E, p.area, F=F, tol=tol, max_iter=1000 * P,
                                                          log_every=max(1, P // 8)))):
        B = sol.B + rho * sol.ambient if name == "progressive" else sol.B
        work = [r["iteration"] / (P if name == "progressive" else 1) for r in sol.log]
        err = [r["unshot"] if name == "progressive" else r["residual"] for r in sol.log]
        out[name] = {"iterations": sol.iterations, "halt": sol.halt, "work_sweeps": work, "error": err,
                     "sweeps": sol.iterations / (P if name == "progressive" else 1),
                     "rel_error_vs_direct": float(np.sum(p.area[:, None] * np.abs(B - ref))
                                                  / np.sum(p.area[:, None] * np.abs(ref)))}
    out["theory_jacobi_sweeps"] = math.log(tol) / math.log(0.75)
    return out


def fig_radiosity(fig, patch_size=0.25):
    data = radiosity_convergence(patch_size)
    ax = fig.add_subplot()
    for name, style in (("jacobi", "-"), ("gauss_seidel", "--"), ("progressive", ":")):
        d = data[name]
        ax.semilogy(d["work_sweeps"], d["error"], style, label=f"{name} ({d['sweeps']:.1f} sweeps)")
    ax.set_xlabel("work (sweeps of the matrix; progressive: shots / patches)")
    ax.set_ylabel("relative residual (progressive: unshot energy)")
    ax.set_title(f"Radiosity solvers on a closed box, {data['patches']} patches, ρ = 0.75")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return data


def path_error(width=24, height=18, spp=(1, 2, 4, 8, 16), ref_spp=256, seed=0):
    """RMSE of PATH renders of the sphere-on-plane scene against a ref_spp render
    (another seed), and the fitted exponent of RMSE ∝ spp^k (Monte Carlo: −1/2)."""
    from ..demo import sphere_on_plane
    from ..render import RenderSettings, render
    sc = sphere_on_plane({"base_color": (0.8, 0.3, 0.2)}, w=width, h=height)
    ref = render(sc, RenderSettings(mode="PATH", samples=ref_spp, seed=seed + 1000, max_depth=4)).image[..., :3]
    rmse = []
    for n in spp:
        img = render(sc, RenderSettings(mode="PATH", samples=n, seed=seed, max_depth=4)).image[..., :3]
        rmse.append(float(np.sqrt(np.mean((img - ref) ** 2))))
    # the reference's own noise (variance ref_spp/spp times smaller) flattens the fit a little
    k, c = np.polyfit(np.log(spp), np.log(rmse), 1)
    return {"spp": list(spp), "ref_spp": ref_spp, "rmse": rmse, "exponent": float(k),
            "width": width, "height": height}


def fig_path(fig, **kw):
    data = path_error(**kw)
    ax = fig.add_subplot()
    s = np.array(data["spp"], float)
    ax.loglog(s, data["rmse"], "o-", label=f"PATH (fitted exponent {data['exponent']:.2f})")
    ax.loglog(s, data["rmse"][0] * s ** -0.5, "k:", label="∝ 1/√N")
    ax.set_xlabel("samples per pixel"); ax.set_ylabel(f"RMSE against {data['ref_spp']} spp")
    ax.set_title("Path tracing: error against samples")
    ax.legend(fontsize=8)
    return data
