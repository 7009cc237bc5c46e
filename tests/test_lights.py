"""engine.lights: incident intensities in the DESIGN.md conventions and
Cycles' spot cone (CYCLES.md), evaluated against plain numpy formulas."""
import math

import numpy as np
import pytest

from engine.lights import ambient, light_incident, light_incident_batch, pack_lights, spot_factor
from engine.scene import Camera, Lights, Materials, Scene


def rot_x(a):
    m = np.eye(4)
    c, s = math.cos(a), math.sin(a)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    return m


def test_point_intensity_and_direction():
    lt = Lights.make(["POINT"], power=[1000.0], position=[(1.0, 2.0, 3.0)], color=[(1, 0.5, 0.25)])
    lp = pack_lights(lt)
    P = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 1.0], [4.0, -2.0, 3.5]])
    out = light_incident_batch(lp, 0, P)
    w = np.array([1.0, 2.0, 3.0]) - P
    d = np.linalg.norm(w, axis=1)
    np.testing.assert_allclose(out[:, :3], np.outer(1000 / (4 * np.pi ** 2 * d ** 2), [1, 0.5, 0.25]))
    np.testing.assert_allclose(out[:, 3:6], w / d[:, None])
    np.testing.assert_allclose(out[:, 6], d)


def test_point_lambert_gives_cycles_value():
    """kd * Ii * cos = 0.8 / pi * P / (4 pi d^2): 5.066 for 1000 W at 2 m (CYCLES.md)."""
    lp = pack_lights(Lights.make(["POINT"], power=[1000.0], position=[(0, 0, 2.0)]))
    ir = light_incident(lp, 0, 0.0, 0.0, 0.0)[0]
    assert abs(0.8 * ir - 5.066) < 5e-4


@pytest.mark.parametrize("size_deg,blend", [(45, 0.15), (90, 0.5), (30, 1.0), (120, 0.0)])
def test_spot_smoothstep(size_deg, blend):
    m = rot_x(0.3)
    m[:3, 3] = (0.0, 0.0, 3.0)
    size = math.radians(size_deg)
    lp = pack_lights(Lights.make(["SPOT"], power=[100.0], matrix=[m], spot_size=[size], spot_blend=[blend]))
    rng = np.random.default_rng(1)
    P = np.c_[rng.uniform(-4, 4, (500, 2)), np.zeros(500)]
    out = light_incident_batch(lp, 0, P)
    w = P - m[:3, 3]
    d = np.linalg.norm(w, axis=1)
    axis = -m[:3, 2]
    cos_a = w @ axis / d
    ch = math.cos(size / 2)
    if blend > 0:
        f = np.clip((cos_a - ch) / ((1 - ch) * blend), 0, 1)
        spot = 3 * f ** 2 - 2 * f ** 3
    else:
        spot = (cos_a > ch).astype(float)
    np.testing.assert_allclose(out[:, 0], 100 / (4 * np.pi ** 2 * d ** 2) * spot, rtol=1e-9, atol=1e-15)
    assert (spot > 0).any() and (spot == 0).any()


def test_spot_cone_measured_in_local_frame():
    """Object scale squashes the cone (Cycles measures alpha in the light's local frame)."""
    m = np.diag([2.0, 1.0, 1.0, 1.0])        # x stretched by 2
    lp = pack_lights(Lights.make(["SPOT"], power=[100.0], matrix=[m], spot_size=[math.radians(60)],
                                 spot_blend=[0.0]))
    # world direction (tan 40 deg, 0, -1): local x = tan(40)/2 -> local angle 22.8 deg < 30: lit
    t = math.tan(math.radians(40))
    assert spot_factor(lp, 0, t, 0.0, -1.0) == 1.0
    assert spot_factor(lp, 0, 0.0, t, -1.0) == 0.0     # along y the cone is unscaled: 40 > 30


def test_spot_extreme_cutoffs():
    for size, expect_lit in ((0.0, False), (math.pi, True)):
        for blend in (0.0, 0.5, 1.0):
            lp = pack_lights(Lights.make(["SPOT"], position=[(0, 0, 1.0)], spot_size=[size],
                                         spot_blend=[blend]))
            v = spot_factor(lp, 0, 0.3, 0.2, -1.0)
            assert np.isfinite(v) and 0.0 <= v <= 1.0
            if size == 0.0:
                assert v == 0.0
            elif blend == 0.0:
                assert v == 1.0
            assert spot_factor(lp, 0, 0.3, 0.2, 1.0) == 0.0   # behind the light


def test_sun():
    m = rot_x(0.5)
    lt = Lights.make(["SUN"], power=[4.0], matrix=[m], color=[(1, 1, 0.5)])
    r = light_incident(pack_lights(lt), 0, 10.0, -3.0, 2.0)
    np.testing.assert_allclose(r[:3], np.array([1, 1, 0.5]) * 4 / np.pi)
    np.testing.assert_allclose(r[3:6], m[:3, 2])       # towards the sun = local +Z
    assert r[6] == math.inf


def test_area_far_field_cosine_lobe():
    """Area light = point at its centre with intensity P cos / pi (far field of radiance P / (pi A))."""
    m = rot_x(0.0)
    m[:3, 3] = (0, 0, 5.0)
    lp = pack_lights(Lights.make(["AREA"], power=[300.0], matrix=[m]))
    P = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 1.0], [0.0, 0.0, 7.0]])
    out = light_incident_batch(lp, 0, P)
    w = P - m[:3, 3]
    d = np.linalg.norm(w, axis=1)
    cos_l = np.maximum(w @ np.array([0, 0, -1.0]) / d, 0)
    np.testing.assert_allclose(out[:, 0], 300 * cos_l / (np.pi ** 2 * d ** 2))
    assert out[2, 0] == 0.0                             # behind the one-sided emitter


def test_ambient_and_zero_power():
    lt = Lights.make(["AMBIENT", "AMBIENT", "POINT"], power=[0.5, 0.0, 0.0], color=[(1, 2, 3)] * 3)
    sc = Scene(vertices=np.zeros((0, 3)), triangles=np.zeros((0, 3), np.int32),
               materials=Materials.make(), lights=lt, camera=Camera(width=2, height=2),
               world=np.array([0.1, 0.2, 0.3], np.float32))
    np.testing.assert_allclose(ambient(sc), [0.6, 1.2, 1.8], rtol=1e-6)
    lp = pack_lights(lt)
    assert light_incident(lp, 0, 0.0, 0.0, 1.0)[:3] == (0.0, 0.0, 0.0)   # ambient: not directional
    assert light_incident(lp, 2, 0.0, 0.0, 1.0)[:3] == (0.0, 0.0, 0.0)   # zero power
    assert pack_lights(Lights.empty()).shape[0] == 0


def test_point_at_light_position_is_finite():
    lp = pack_lights(Lights.make(["POINT"], position=[(1.0, 1.0, 1.0)]))
    r = light_incident(lp, 0, 1.0, 1.0, 1.0)
    assert all(np.isfinite(r[:6])) and r[0] == 0.0
