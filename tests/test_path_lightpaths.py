"""PATH's Cycles light-path options (issue 16), each against what Cycles' definition says:

* clamp_direct / clamp_indirect (Cycles' film_clamp_light): each contribution is scaled so
  that |R| + |G| + |B| <= 3 x clamp; direct = light found by the camera ray and at the first
  vertex, indirect = the rest.  A firefly scene (a small lamp seen only through a mirror from a
  diffuse floor, plus a sun lighting the floor directly) bounds every pixel;
* caustics_reflective / caustics_refractive: after a diffuse bounce the glossy / refraction
  lobes are dropped, so the floor around a glass or metal sphere is the floor of the same
  scene with a sphere that has only what is left (a black dielectric's Fresnel reflection,
  or a black body): per-pixel Z-tests between the two renders;
* filter_glossy: a sharp glossy floor seen by a diffuse wall, lit by a sun: the wall's
  pixel converges to the quadrature of Cycles' blurred lobe (α = ½ √(1 − p / filter_glossy)
  with p the wall's cosine pdf), independent of the renderer, and its variance drops.
"""
import math

import numpy as np
import pytest

from engine.demo import look_at, quad, uv_sphere
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene
from engine.stattest import z_test


def _sun(direction, strength):
    """A sun (angle 0: delta) shining from ``direction`` (towards the sun)."""
    d = np.asarray(direction, np.float64)
    d /= np.linalg.norm(d)
    x = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x -= d * (x @ d)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(d, x), d
    return m, strength


def _parts(*parts):
    """Concatenate (vertices, triangles, material index) parts into Scene arrays."""
    v, t, mat, off = [], [], [], 0
    for pv, pt, m in parts:
        v.append(pv)
        t.append(pt + off)
        mat.append(np.full(len(pt), m, np.int32))
        off += len(pv)
    return np.concatenate(v).astype(np.float32), np.concatenate(t), np.concatenate(mat)


# ---------------------------------------------------------------- clamps
SUN_E = 2.0          # W/m², straight down on the floor: direct light D = 0.8/π · 2 per channel
D_FLOOR = 0.8 / math.pi * SUN_E


def firefly_scene(lamp_color=(1.0, 1.0, 1.0), sun=True, w=48, h=48):
    """Lambert floor (0.8) at z = 0 and a vertical mirror at x = 1 (facing -x); a 0.3 m square
    lamp at (0.5, 0, 1) facing the mirror (+x), so that the floor x < 0 the camera sees is behind
    it: that floor sees the lamp only in the mirror (floor → mirror → lamp: indirect light found
    by BSDF sampling, i.e. fireflies).  A sun straight down adds the direct part D_FLOOR."""
    fv, ft = quad([-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0])
    mv, mt = quad([1, -5, 0], [1, 5, 0], [1, 5, 5], [1, -5, 5])
    v, t, mat = _parts((fv, ft, 0), (mv, mt, 1))
    mats = Materials.make(2, base_color=[(0.8,) * 3, (1.0,) * 3], specular=[0.0, 0.5],
                          metallic=[0.0, 1.0], roughness=[0.0, 0.0])
    lm = _sun((-1, 0, 0), 0)[0]               # local +Z = -x: emits along local -Z = +x
    lm[:3, 3] = (0.5, 0.0, 1.0)
    kinds, power, matrix, color = ["AREA"], [100.0], [lm], [lamp_color]
    if sun:
        sm, s = _sun((0, 0, 1), SUN_E)
        kinds, power, matrix, color = kinds + ["SUN"], power + [s], matrix + [sm], color + [(1, 1, 1)]
    lights = Lights.make(kinds, power=power, matrix=matrix, color=color, size_x=[0.3, 0.3][:len(kinds)],
                         angle=[0.0] * len(kinds))
    cam = Camera(width=w, height=h, kind=1, ortho_scale=1.5,
                 matrix=look_at([-0.8, 0, 5], [-0.8, 0, 0], (0, 1, 0)))
    return Scene(vertices=v, triangles=t, material=mat, materials=mats, lights=lights, camera=cam)


def _path(scene, samples, spectral=False, max_depth=1, **options):
    st = RenderSettings(mode="PATH", samples=samples, max_depth=max_depth, seed=3, filter="GAUSSIAN",
                        filter_width=0.01, options=dict(options, spectral=spectral))
    return render(scene, st)


def _rgb(out):
    return out.image[..., :3].astype(np.float64)


def _direct(scene):
    """The direct part of each 1-spp pixel of ``_path(scene, 1)``: the same sample with
    max_depth 0 (same streams: the same light chosen for the first vertex's NEE, which is
    D_FLOOR / P(sun) or 0 — one light sample per vertex)."""
    return _rgb(_path(scene, 1, max_depth=0))


def test_clamp_indirect_bounds_every_pixel_and_leaves_direct_light_alone(keep_images):
    sc = firefly_scene()
    c = 0.5
    free, out, direct = _rgb(_path(sc, 1)), _rgb(_path(sc, 1, clamp_indirect=c)), _direct(sc)
    keep_images("clamp_indirect", out, free)
    ind, ind_free = out - direct, free - direct
    # unclamped: fireflies far above the bound; clamped: every pixel's indirect part within [0, c]
    assert ind_free.max() > 50 * c, ind_free.max()
    assert ind.min() > -1e-5 and ind.max() <= c * (1 + 1e-5), (ind.min(), ind.max())
    assert (ind.max(axis=2) > 0.99 * c).sum() >= 5          # the fireflies sit at the bound
    # the direct part (the sun's NEE at the first vertex, up to D_FLOOR / P(sun) > c) is never
    # touched by the indirect clamp: pixels without a firefly are exactly the unclamped ones
    quiet = ind_free.max(axis=2) < 1e-6
    assert quiet.mean() > 0.5 and direct[quiet].max() > 1.2 * c
    np.testing.assert_array_equal(out[quiet], free[quiet])
    st = _path(sc, 1, clamp_indirect=c).stats["path"]
    assert st["clamp_indirect"] == c and st["clamp_direct"] == 0.0


def test_clamp_is_on_the_sum_of_the_channels_not_the_largest():
    """A red lamp (1, 0.1, 0.1): Cycles' limit is |R| + |G| + |B| <= 3c, so a firefly keeps
    R = 3c / 1.2 = 2.5 c (a max-component clamp would stop at c)."""
    c = 0.5
    out = _path(firefly_scene(lamp_color=(1.0, 0.1, 0.1), sun=False), 1, clamp_indirect=c)
    rgb = out.image[..., :3].astype(np.float64)
    s = np.abs(rgb).sum(axis=2)
    assert s.max() <= 3 * c * (1 + 1e-5)
    assert rgb[..., 0].max() == pytest.approx(2.5 * c, rel=1e-4)


def test_clamp_direct_clamps_first_vertex_light_not_the_indirect():
    c = 0.1                                 # below D_FLOOR = 0.509: the sun's NEE is clamped
    sc = firefly_scene()
    out, free, direct = _rgb(_path(sc, 1, clamp_direct=c)), _rgb(_path(sc, 1)), _direct(sc)
    assert direct.min() == 0.0 and direct.max() > 5 * c
    clamped = np.where(direct > 0, c, 0.0)  # white: |R| + |G| + |B| = 3 D scaled to 3 c
    np.testing.assert_allclose(_rgb(_path(sc, 1, max_depth=0, clamp_direct=c)), clamped, rtol=1e-6)
    # fireflies (indirect) pass unclamped: the image minus its clamped direct part is the free one's
    assert (free - direct).max() > 50 * c
    np.testing.assert_allclose(out - clamped, free - direct, rtol=1e-4, atol=1e-5)


def test_directly_seen_emission_is_direct_light():
    """Cycles clamps emission found by the camera ray with the DIRECT clamp (film_write_surface
    _emission: bounce − 1 = −1 < 1): the indirect clamp leaves it, the direct clamp scales it."""
    v, t = quad([-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0])
    le = (50.0, 5.0, 5.0)
    sc = Scene(vertices=v, triangles=t, materials=Materials.make(1, base_color=[(0.0,) * 3],
                                                                 specular=[0.0], emission=[le]),
               lights=Lights.empty(), material=np.zeros(2, np.int32),
               camera=Camera(width=4, height=4, kind=1, ortho_scale=0.5,
                             matrix=look_at([0, 0, 3], [0, 0, 0], (0, 1, 0))))
    np.testing.assert_allclose(_path(sc, 2, clamp_indirect=0.1).image[..., :3], np.broadcast_to(le, (4, 4, 3)),
                               rtol=1e-6)
    k = 3 * 1.0 / sum(le)
    np.testing.assert_allclose(_path(sc, 2, clamp_direct=1.0).image[..., :3],
                               np.broadcast_to(np.multiply(le, k), (4, 4, 3)), rtol=1e-5)


def test_old_whole_sample_clamp_still_scales_the_largest_channel():
    c = 0.3                                 # whole sample, largest channel (its documented meaning)
    sc = firefly_scene(lamp_color=(1.0, 0.1, 0.1))
    out, free = _rgb(_path(sc, 1, clamp=c)), _rgb(_path(sc, 1))
    big = free.max(axis=2) > c
    assert big.mean() > 0.5 and (free.max(axis=2) > 100 * c).any()
    np.testing.assert_allclose(out.max(axis=2)[big], c, rtol=1e-5)
    np.testing.assert_allclose(out[big], free[big] * (c / free.max(axis=2)[big])[:, None], rtol=1e-5)
    np.testing.assert_array_equal(out[~big], free[~big])


def test_spectral_kernel_clamps_contributions_too():
    c = 0.5
    out = _path(firefly_scene(sun=False), 1, spectral=True, clamp_indirect=c)
    s = np.abs(out.image[..., :3].astype(np.float64)).sum(axis=2)
    free = _path(firefly_scene(sun=False), 1, spectral=True)
    assert np.abs(free.image[..., :3]).sum(axis=2).max() > 50 * c
    assert s.max() <= 3 * c * (1 + 1e-4) and (s > 2.9 * c).sum() >= 5


@pytest.mark.parametrize("name, value", [("clamp_direct", -1.0), ("clamp_indirect", float("nan")),
                                         ("filter_glossy", -0.5)])
def test_bad_values_are_refused(name, value):
    with pytest.raises(ValueError, match=name):
        _path(firefly_scene(w=2, h=2), 1, **{name: value})


# ---------------------------------------------------------------- caustics
GLASS = dict(base_color=(1.0, 1.0, 1.0), transmission=1.0, roughness=0.0, ior=1.5, specular=0.5)
METAL = dict(base_color=(1.0, 1.0, 1.0), metallic=1.0, roughness=0.0)
BLACK_DIELECTRIC = dict(base_color=(0.0, 0.0, 0.0), roughness=0.0, ior=1.5, specular=0.5)
BLACK = dict(base_color=(0.0, 0.0, 0.0), specular=0.0)


def sphere_scene(sphere, w=40, h=40):
    """A sphere of ``sphere`` (Materials columns, radius 0.5) hovering 0.3 m over a Lambert
    floor, lit by a 1 m square lamp up at +x aimed at it: a glass ball focuses the lamp
    about 0.7 m off to -x on the floor (outside the sphere's footprint), a mirror ball throws
    its reflection to +x; an orthographic camera looks straight down on 4 x 4 m."""
    fv, ft = quad([-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0])
    sv, st, sn = uv_sphere([0, 0, 0.8], 0.5, 48, 24)
    v, t, mat = _parts((fv, ft, 0), (sv, st, 1))
    normals = np.concatenate([np.repeat([[[0, 0, 1]] * 3], 2, axis=0), sn[st]]).astype(np.float32)
    smooth = np.concatenate([np.zeros(2, bool), np.ones(len(st), bool)])
    cols = {k: [] for k in ("base_color", "transmission", "roughness", "ior", "specular", "metallic")}
    for m in (dict(base_color=(0.8,) * 3, specular=0.0), sphere):
        full = {**dict(transmission=0.0, roughness=0.0, ior=1.5, specular=0.5, metallic=0.0), **m}
        for k in cols:
            cols[k].append(full[k])
    lamp = np.array([1.5, 0.0, 2.5])
    lm = _sun(lamp - [0.0, 0.0, 0.8], 0)[0]          # emits along local -Z: at the sphere
    lm[:3, 3] = lamp
    lights = Lights.make(["AREA"], power=[300.0], matrix=[lm], size_x=[1.0], size_y=[1.0])
    cam = Camera(width=w, height=h, kind=1, ortho_scale=4.0,
                 matrix=look_at([0, 0, 5], [0, 0, 0], (0, 1, 0)))
    return Scene(vertices=v, triangles=t, normals=normals, smooth=smooth, material=mat,
                 materials=Materials.make(2, **cols), lights=lights, camera=cam)


def _floor_render(sphere, samples, **options):
    out = render(sphere_scene(sphere), RenderSettings(mode="PATH", samples=samples, max_depth=6, seed=5,
                                                      filter="GAUSSIAN", filter_width=0.01,
                                                      options=options))
    floor = out.passes["Depth"][..., 0] > 4.99        # the camera ray meets the floor first ...
    inner = floor.copy()                              # ... here and in the 8 pixels around
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            inner &= np.roll(np.roll(floor, dy, 0), dx, 1)
    return out, inner


@pytest.mark.parametrize("sphere, options, remains", [
    (GLASS, {"caustics_refractive": False}, BLACK_DIELECTRIC),     # only the Fresnel reflection
    (GLASS, {"caustics_refractive": False, "caustics_reflective": False}, BLACK),
    (METAL, {"caustics_reflective": False}, BLACK),
])
def test_caustics_off_is_the_scene_without_those_lobes_after_diffuse(sphere, options, remains, keep_images):
    spp = 256
    off, floor = _floor_render(sphere, spp, **options)
    alt, floor_alt = _floor_render(remains, spp)
    on, _ = _floor_render(sphere, spp)
    keep_images("off", off.image, alt.image)
    keep_images("on", on.image, alt.image)
    assert floor.sum() > 1400 and np.array_equal(floor, floor_alt)
    sel = lambda o: (o.image[floor][None], o.passes["Variance"][floor][None])   # noqa: E731
    res = z_test(*sel(off), *sel(alt))
    assert res.passed, res                                   # same floor, pixel by pixel
    z_off, z_on = _sum_z(off, alt, floor), _sum_z(on, alt, floor)
    assert abs(z_off) < 4, z_off                             # ... and in sum (power against a bias)
    assert z_on > 8, z_on                                    # the caustic is there when on


def _sum_z(a, b, mask):
    """Z of the difference of two renders' sums over the masked pixels (RGB mean)."""
    d = (a.image[mask][:, :3].astype(np.float64) - b.image[mask][:, :3]).mean(axis=1).sum()
    v = (a.passes["Variance"][mask].astype(np.float64) + b.passes["Variance"][mask]).mean(axis=1).sum() / 3
    return d / math.sqrt(v)


# ---------------------------------------------------------------- filter glossy
E_SUN = math.radians(60.0)                 # sun elevation, in the wall's front half (+y)
S_SUN = 3.0
RHO = 0.8
ALPHA0 = 0.2 ** 2                          # the floor's own GGX alpha (roughness 0.2)
H_WALL = 1.0                               # height of the wall point the camera sees


def glossy_floor_scene(w=4, h=4):
    """A Lambert wall (y = 0, facing +y) over a sharp white metal floor (z = 0, y in [-1, 50]);
    a sun from the wall's side lights both; an orthographic camera sees the wall point
    (0, 0, H_WALL) in every pixel."""
    wv, wt = quad([-50, 0, 0], [50, 0, 0], [50, 0, 50], [-50, 0, 50])
    fv, ft = quad([-50, -1, 0], [50, -1, 0], [50, 50, 0], [-50, 50, 0])
    v, t, mat = _parts((wv, wt, 0), (fv, ft, 1))
    mats = Materials.make(2, base_color=[(RHO,) * 3, (1.0,) * 3], specular=[0.0, 0.5],
                          metallic=[0.0, 1.0], roughness=[0.5, math.sqrt(ALPHA0)], multiscatter=[0, 0])
    sm, s = _sun((0, math.cos(E_SUN), math.sin(E_SUN)), S_SUN)
    lights = Lights.make(["SUN"], power=[s], matrix=[sm], angle=[0.0])
    cam = Camera(width=w, height=h, kind=1, ortho_scale=0.01,
                 matrix=look_at([0, 3, H_WALL], [0, 0, H_WALL], (0, 0, 1)))
    return Scene(vertices=v, triangles=t, material=mat, materials=mats, lights=lights, camera=cam)


def _ggx_f(wo, wi, alpha):
    """White-metal GGX reflection (F = 1), height-correlated Smith G2 (Heitz 2014), in a
    frame with the normal along +z: D G2 / (4 cosθo cosθi)."""
    h = wo + wi
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    a2 = alpha * alpha
    D = a2 / (np.pi * ((a2 - 1.0) * h[..., 2] ** 2 + 1.0) ** 2)

    def lam(z):
        t2 = np.maximum(1.0 - z * z, 0.0) / (z * z)
        return 0.5 * (np.sqrt(1.0 + a2 * t2) - 1.0)
    G2 = 1.0 / (1.0 + lam(wo[..., 2]) + lam(wi[..., 2]))
    return D * G2 / (4.0 * wo[..., 2] * wi[..., 2])


def wall_radiance_quadrature(filter_glossy, n=1200):
    """The wall pixel's value by quadrature over the wall's hemisphere (max_depth 1): the
    sun's direct light plus ρ/π ∫ cosθ L_floor(ω) dω, where the floor reflects the sun through
    GGX with Cycles' blur α = max(α0, ½ √(1 − p/filter_glossy)), p = cosθ/π the wall's
    sampling pdf of ω (Lambert)."""
    d = np.array([0.0, math.cos(E_SUN), math.sin(E_SUN)])
    direct = RHO / math.pi * S_SUN * d[1]
    mu = (np.arange(n) + 0.5) / n                          # cosθ to the wall normal (+y)
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    total = 0.0
    for m in mu:
        s = math.sqrt(1.0 - m * m)
        om = np.stack([s * np.cos(phi), np.full_like(phi, m), s * np.sin(phi)], axis=-1)
        down = om[:, 2] < -1e-9
        tt = H_WALL / -om[down, 2]
        qx, qy = tt * om[down, 0], tt * om[down, 1]
        inside = (np.abs(qx) <= 50) & (qy <= 50)
        wo = -om[down][inside]
        p = m / math.pi
        a = ALPHA0
        if filter_glossy > 0 and p < filter_glossy:
            a = max(a, 0.5 * math.sqrt(1.0 - p / filter_glossy))
        L = _ggx_f(wo, np.broadcast_to(d, wo.shape), a) * S_SUN * d[2]
        total += m * L.sum()
    integral = total * (1.0 / n) * (2 * np.pi / (2 * n))
    return direct, RHO / math.pi * integral


@pytest.mark.parametrize("fg", [1.0, 0.25])
def test_filter_glossy_converges_to_cycles_blurred_lobe(fg, keep_images):
    direct, caustic = wall_radiance_quadrature(fg)
    assert caustic > 0.3 * direct                  # the blurred floor's light is a large part
    out = _path(glossy_floor_scene(), 1024, filter_glossy=fg)
    keep_images(f"filter_glossy_{fg}", out.image)
    ref = np.full((4, 4, 3), direct + caustic)
    res = z_test(out.image, out.passes["Variance"], ref, None)
    assert res.passed, (res, out.image[..., 0].mean(), direct + caustic)
    m = out.image[..., :3].astype(np.float64).mean()
    se = math.sqrt(out.passes["Variance"].astype(np.float64).sum()) / out.image[..., :3].size
    assert abs(m - (direct + caustic)) < 4 * se + 1e-4, (m, se, direct, caustic)
    assert out.stats["path"]["filter_glossy"] == fg


def test_filter_glossy_reduces_variance():
    """The sharp lobe (α0 = 0.04) reflects the delta sun into a small cone: the wall's cosine
    samples rarely find it, with a large f when they do (fireflies); blurred, they always do."""
    sharp = _path(glossy_floor_scene(), 1024)
    blurred = _path(glossy_floor_scene(), 1024, filter_glossy=1.0)
    v_sharp = float(sharp.passes["Variance"].mean())
    v_blur = float(blurred.passes["Variance"].mean())
    assert v_blur * 20 < v_sharp, (v_blur, v_sharp)
