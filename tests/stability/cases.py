"""Stiff and extreme cases (issue: numerical stability), shared by the test
suite (tests/stability/test_stability.py) and the generated table
(docs/stability.md, written by ``python -m tests.stability.report``).

Each case builds a tiny scene and says what must hold for every mode: the
image is finite (no NaN, no Inf) and, where an answer is known, the answer.
A check returns (ok, detail) so the table can say what was measured.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from engine import Camera, Lights, Materials, Scene
from engine.demo import box, demo_scene, look_at, uv_sphere
from engine.scene import CAMERA_ORTHO

RES = 16


@dataclass
class Case:
    name: str
    what: str
    build: Callable[[], Scene]
    check: Callable | None = None           # (out, scene, mode) -> (ok, detail)
    samples: int = 4
    max_depth: int = 8
    options: dict = field(default_factory=dict)
    raises: dict = field(default_factory=dict)   # mode -> (exception type, message part) expected


def finite(out):
    img = out.image
    ok = bool(np.all(np.isfinite(img)) and all(np.all(np.isfinite(v)) for v in out.passes.values()))
    return ok, f"max {float(np.nanmax(img[..., :3])):.4g}" if ok else "non-finite pixels"


# ---------------------------------------------------------------- scenes
def plane(size=4.0, albedo=0.8, z=0.0, offset=(0, 0, 0), **mat):
    s = size / 2
    o = np.asarray(offset, np.float64)
    v = np.array([[-s, -s, z], [s, -s, z], [s, s, z], [-s, s, z]], np.float64) + o
    return v, np.array([[0, 1, 2], [0, 2, 3]], np.int32), Materials.make(1, kd=[[albedo] * 3], specular=[0.0], **mat)


def lit_plane(power=1000.0, height=2.0, scale=1.0, offset=(0, 0, 0), kind="POINT", res=RES, **mat):
    """A Lambert plane under a light straight above; ortho camera looking down."""
    v, t, m = plane(4.0 * scale, offset=offset, **mat)
    o = np.asarray(offset, np.float64)
    lm = np.eye(4)
    lm[:3, 3] = o + [0, 0, height * scale]
    kw = {}
    if kind == "AREA":
        kw = dict(size_x=[0.5 * scale], size_y=[0.5 * scale], shape=["SQUARE"])
    lights = Lights.make([kind], power=[power], matrix=[lm], radius=[0.0], **kw)
    cam = Camera(width=res, height=res, kind=CAMERA_ORTHO, ortho_scale=2.0 * scale,
                 matrix=look_at(o + [0, 0, 5 * scale], o, up=(0, 1, 0)),
                 clip_start=0.01 * scale, clip_end=100 * scale)
    return Scene(vertices=v.astype(np.float32), triangles=t, materials=m, lights=lights, camera=cam, name="lit_plane")


def point_value(power=1000.0, height=2.0, albedo=0.8):
    """Cycles' direct light of a Lambert plane right under a point light: ρ/π · P/(4π d²)."""
    return albedo / math.pi * power / (4 * math.pi * height * height)


def centre_check(expect, rel):
    def check(out, scene, mode):
        ok, d = finite(out)
        if not ok:
            return ok, d
        c = float(out.image[RES // 2 - 1:RES // 2 + 1, RES // 2 - 1:RES // 2 + 1, :3].mean())
        if mode == "PREVIEW":
            return True, f"centre {c:.4g} (PREVIEW ignores lights)"
        # Radiosity shows patch values interpolated between vertices: its
        # contract is "minus discretisation error", allowed 10 % here.
        tol = max(rel, 0.10) if mode == "RADIOSITY" else rel
        return abs(c - expect) <= tol * expect, f"centre {c:.5g}, expected {expect:.5g} (±{100 * tol:.0f} %)"
    return check


def scaled(scale, offset=(0, 0, 0)):
    # Irradiance from a point light scales as P/d²: P × scale² keeps the image.
    return lambda: lit_plane(power=1000.0 * scale * scale, scale=scale, offset=offset)


def closed_box(albedo, emission=1.0):
    v, t = box([-1, -1, -1], [1, 1, 1])
    t = t[:, ::-1].copy()                    # normals facing inwards
    m = Materials.make(1, kd=[[albedo] * 3], specular=[0.0], emission=[[emission] * 3])
    cam = Camera(width=RES, height=RES, matrix=look_at([0, 0, 0], [0, 1, 0]), clip_start=1e-3)
    return Scene(vertices=v.astype(np.float32), triangles=t, materials=m, lights=Lights.empty(), camera=cam,
                 name=f"furnace_{albedo}")


def furnace_check(albedo, emission=1.0, depth=8):
    """A closed box of albedo ρ and emission E: radiance E/(1 − ρ) with unbounded
    bounces (RADIOSITY, HYBRID: within 0.5 %, the float32 ρ the scene stores);
    with Cycles' bounce limit d (d = 0: direct light only) the path has d + 2
    vertices that emit, E (1 − ρ^(d+2)) / (1 − ρ) (within 5 %: Monte Carlo).
    At ρ = 1 there is no finite answer: RADIOSITY and HYBRID refuse it (Case.raises)."""
    def check(out, scene, mode):
        ok, d = finite(out)
        if not ok or mode in ("PREVIEW", "LOCAL", "WHITTED", "DISTRIBUTED"):
            return ok, d + " (no interreflection in this mode)"
        c = float(out.image[..., :3].mean())
        r = float(np.float32(albedo))
        if r < 1.0:
            full = emission / (1 - r)
            trunc = emission * (1 - r ** (depth + 2)) / (1 - r)
        else:                 # ρ = 1: no finite answer; d bounces see E at each of d + 2 vertices
            full = math.inf
            trunc = emission * (depth + 2)
        rad = mode in ("RADIOSITY", "HYBRID")
        expect = full if rad else trunc
        tol = 0.005 if rad else 0.05
        good = abs(c - expect) / expect < tol
        return good, (f"mean {c:.6g}; expected {expect:.6g} (±{100 * tol:g} %; E/(1-ρ) = {full:.6g}, "
                      f"{depth}-bounce answer {trunc:.4g})")
    return check


def stiff_cases():
    """Closed boxes at ρ → 1 per radiosity solver: auto (direct LU), CG, and the
    chapter's Gauss–Seidel; the solved value against E/(1 − ρ)."""
    out = []
    for rho in (0.99, 0.999, 0.9999):
        for solver, tag in (("auto", ""), ("cg", "_cg"), ("gauss_seidel", "_gs")):
            out.append(Case(f"stiff_{rho}_box{tag}", f"closed box, albedo {rho}, radiosity solver {solver}",
                            (lambda r: lambda: closed_box(r))(rho), furnace_check(rho, depth=64),
                            max_depth=64, samples=16, options={"patch_size": 1.0, "solver": solver}))
    return out


def with_extra(scene_fn, extra_v, extra_t):
    sc = scene_fn()
    off = sc.vertices.shape[0]
    v = np.concatenate([sc.vertices, np.asarray(extra_v, np.float32)])
    t = np.concatenate([sc.triangles, np.asarray(extra_t, np.int32) + off])
    return Scene(vertices=v, triangles=t, materials=sc.materials, lights=sc.lights, camera=sc.camera,
                 material=np.concatenate([sc.material, np.zeros(len(extra_t), np.int32)]), name=sc.name)


def slivers():
    # Needle-thin and zero-area triangles scattered over the lit plane.
    rng = np.random.default_rng(3)
    v, t = [], []
    for i in range(40):
        p = rng.uniform(-1, 1, 3) * [1, 1, 0] + [0, 0, 0.3]
        v += [p, p + [1e-7, 0, 0], p + [0.5, 1e-6, 0]]        # sliver
        t.append([6 * i, 6 * i + 1, 6 * i + 2])
        v += [p, p, p + [0.2, 0, 0]]                           # degenerate (repeated vertex)
        t.append([6 * i + 3, 6 * i + 4, 6 * i + 5])
    return with_extra(lit_plane, v, t)


def coplanar():
    # Two coincident quads with different materials: the result must be deterministic.
    v1, t1, _ = plane()
    sc = lit_plane()
    v = np.concatenate([sc.vertices, v1.astype(np.float32)])
    t = np.concatenate([sc.triangles, t1 + 4])
    m = Materials.make(2, kd=[[0.8, 0.1, 0.1], [0.1, 0.1, 0.8]], specular=[0.0, 0.0])
    return Scene(vertices=v, triangles=t, materials=m, material=np.array([0, 0, 1, 1], np.int32),
                 lights=sc.lights, camera=sc.camera, name="coplanar")


def camera_inside_sphere():
    sv, st, sn = uv_sphere([0, 0, 0], 1.0, 24, 12)
    cam = Camera(width=RES, height=RES, matrix=look_at([0, 0, 0], [0, 1, 0]), clip_start=1e-3)
    return Scene(vertices=sv.astype(np.float32), triangles=st, normals=sn[st].astype(np.float32),
                 smooth=np.ones(len(st), bool), materials=Materials.make(1, specular=[0.0]),
                 lights=Lights.make(["POINT"], position=[[0, 0, 3]]), camera=cam, name="inside_sphere")


def light_on_surface():
    return lit_plane(height=0.0)


def light_inside_box():
    v, t = box([-1, -1, -1], [1, 1, 1])
    t = t[:, ::-1].copy()
    cam = Camera(width=RES, height=RES, matrix=look_at([0, -0.5, 0], [0, 1, 0]), clip_start=1e-3)
    lm = np.eye(4)
    lm[:3, 3] = [0, 0, 1.0]                                  # touching the ceiling
    return Scene(vertices=v.astype(np.float32), triangles=t, materials=Materials.make(1, specular=[0.0]),
                 lights=Lights.make(["POINT", "AREA"], power=[100, 100], matrix=[lm, lm], size_x=[0.5, 0.5]),
                 camera=cam, name="light_in_box")


def zero_area_light():
    sc = lit_plane(kind="AREA", power=100.0)
    sc.lights.size_x[:] = 0.0
    sc.lights.size_y[:] = 0.0
    return sc


def grazing():
    # Camera and light both 0.05° above the plane.
    v, t, m = plane(size=200.0)
    a = math.radians(0.05)
    cam = Camera(width=RES, height=RES, matrix=look_at([0, -50, 50 * math.tan(a)], [0, 0, 0]), clip_start=1e-3)
    lights = Lights.make(["SUN"], power=[5.0], matrix=[_sun_towards([0, math.cos(a), -math.sin(a)])], angle=[0.0])
    return Scene(vertices=v.astype(np.float32), triangles=t, materials=m, lights=lights, camera=cam, name="grazing")


def _sun_towards(d):
    d = np.asarray(d, np.float64)
    d /= np.linalg.norm(d)
    z = -d                                      # the light emits along local -Z
    x = np.cross([0, 0, 1], z) if abs(z[2]) < 0.99 else np.array([1.0, 0, 0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    return m


def material_scene(**mat):
    """A sphere of the given material over the lit plane (specular paths, exponents, IOR)."""
    sv, st, sn = uv_sphere([0, 0, 0.6], 0.5, 24, 12)
    sc = lit_plane()
    v = np.concatenate([sc.vertices, sv.astype(np.float32)])
    t = np.concatenate([sc.triangles, st + 4])
    normals = np.concatenate([np.repeat(sc.face_normals()[:, None, :], 3, axis=1), sn[st].astype(np.float32)])
    smooth = np.concatenate([np.zeros(2, bool), np.ones(len(st), bool)])
    m = Materials.make(2, kd=[[0.8] * 3, [0.5] * 3], specular=[0.0, 0.5],
                       **{k: [Materials.make(1).__dict__[k][0], val] for k, val in mat.items()})
    return Scene(vertices=v, triangles=t, normals=normals, smooth=smooth,
                 material=np.concatenate([np.zeros(2, np.int32), np.ones(len(st), np.int32)]),
                 materials=m, lights=sc.lights, camera=sc.camera, name="material")


def huge_emission():
    sc = closed_box(0.5, emission=1e30)
    return sc


def overflow_check(out, scene, mode):
    ok, d = finite(out)
    return ok, d + f"; clamped samples {out.stats.get('clamped_samples', 0)}"


def zero_check(out, scene, mode):
    ok, d = finite(out)
    if mode == "PREVIEW":
        return ok, d
    return ok and float(np.abs(out.image[..., :3]).max()) == 0.0, d


CASES = [
    Case("point_5066", "P = 1000 W at 2 m over albedo 0.8 (CYCLES.md's check)", lit_plane, centre_check(point_value(), 0.01)),
    Case("scale_1e-4", "the same scene 1e-4 times the size (power x 1e-8)", scaled(1e-4), centre_check(point_value(), 0.01)),
    Case("scale_1e5", "the same scene 1e5 times the size (power x 1e10)", scaled(1e5), centre_check(point_value(), 0.01)),
    Case("offset_1e6", "100 m scene 1e6 m from the origin", lambda: lit_plane(power=1000.0 * 2500, scale=50.0, offset=(1e6, 1e6, 1e6)),
         centre_check(point_value(), 0.01)),
    Case("grazing_0.05deg", "camera and sun 0.05° above a plane", grazing, None),
    Case("slivers_degenerate", "needle and zero-area triangles over the plane", slivers, None),
    Case("coplanar_overlap", "two coincident faces of different materials", coplanar, None),
    Case("camera_inside_object", "camera inside a closed sphere, light outside", camera_inside_sphere, None),
    Case("light_on_surface", "point light lying on the lit plane (d = 0)", light_on_surface, None),
    Case("light_inside_box", "point and area light touching the inside of a closed box", light_inside_box, None),
    Case("zero_size_area_light", "area light of size 0", zero_area_light, None),
    Case("power_0", "light power 0", lambda: lit_plane(power=0.0), zero_check),
    Case("power_1e12", "light power 1e12 W", lambda: lit_plane(power=1e12), centre_check(point_value(1e12), 0.01)),
    Case("phong_n_0", "Phong exponent 0", lambda: material_scene(n=0.0, ks=[0.5] * 3), None),
    Case("phong_n_1e6", "Phong exponent 1e6", lambda: material_scene(n=1e6, ks=[0.5] * 3), None),
    Case("ior_1", "glass of IOR 1.0", lambda: material_scene(ior=1.0, transmittance=[1.0] * 3, transmission=1.0, roughness=0.0), None),
    Case("ior_10", "glass of IOR 10", lambda: material_scene(ior=10.0, transmittance=[1.0] * 3, transmission=1.0, roughness=0.0), None),
    Case("roughness_0", "metal of roughness 0", lambda: material_scene(roughness=0.0, metallic=1.0, mirror=[1.0] * 3), None),
    Case("roughness_1", "metal of roughness 1", lambda: material_scene(roughness=1.0, metallic=1.0), None),
    Case("albedo_1_box", "closed box, albedo 1, emission 1, depth 8 (radiosity: a singular system, refused)",
         lambda: closed_box(1.0), furnace_check(1.0, depth=8), options={"patch_size": 1.0},
         raises={"RADIOSITY": (ValueError, "singular"), "HYBRID": (ValueError, "singular")}),
    Case("albedo_0.9_box", "closed box, albedo 0.9, emission 1 (radiosity rows balanced: a closed scene)",
         lambda: closed_box(0.9), furnace_check(0.9, depth=64), max_depth=64, samples=16),
    # Stiff radiosity: 1 m patches, rows balanced (the scene is proved closed); the
    # solved value against E/(1 − ρ) per solver.
    *stiff_cases(),
    Case("film_overflow", "emission 1e30 in a closed box", huge_emission, overflow_check),
]
