"""The render plan: each feature is left out exactly when the scene cannot use it."""
import numpy as np
import pytest

from engine import Camera, Lights, Materials, Scene
from engine.demo import box, demo_scene, look_at, uv_sphere
from engine.plan import is_convex_surface, make_plan


def sphere_scene(camera_inside=False, **mat):
    v, t, n = uv_sphere([0, 0, 0], 1.0, 24, 12)
    eye = [0, 0, 0.2] if camera_inside else [0, -5, 0]
    cam = Camera(width=8, height=8, matrix=look_at(eye, [0, 1, 0.2] if camera_inside else [0, 0, 0]))
    return Scene(vertices=v, triangles=t, materials=Materials.make(1, **mat),
                 lights=Lights.make(["POINT"], position=[[0, -3, 3]]), camera=cam)


def test_convexity():
    v, t = box([0, 0, 0], [1, 2, 3])
    assert is_convex_surface(v.astype(np.float32), t)
    sc = demo_scene(8, 8)
    assert not is_convex_surface(sc.vertices, sc.triangles)


def test_lone_sphere_needs_no_shadows_or_interreflection():
    p = make_plan(sphere_scene())
    assert p.convex and p.closed and not p.shadows and p.shadow_test == "side" and not p.interreflection
    assert not p.reflection and not p.refraction and not p.dof and not p.motion and not p.world_light
    assert any("convex" in s for s in p.left_out)


def test_inside_a_closed_sphere_lit_from_outside_needs_shadows():
    p = make_plan(sphere_scene(camera_inside=True))
    assert p.shadows and p.interreflection


def test_demo_box_needs_shadows_and_area_lights():
    p = make_plan(demo_scene(8, 8))
    assert p.shadows and p.area_lights and p.interreflection and not p.convex
    assert p.world_light            # the demo's dim world


def test_specular_materials_are_detected():
    assert make_plan(sphere_scene(mirror=[[1, 1, 1]])).reflection
    assert make_plan(sphere_scene(transmission=[1.0])).refraction
    assert make_plan(sphere_scene(metallic=[1.0], roughness=[0.3])).glossy
    assert not make_plan(sphere_scene(metallic=[1.0], roughness=[0.0])).glossy


def test_zero_power_lights_cast_no_shadows():
    sc = demo_scene(8, 8)
    sc.lights.power[:] = 0
    assert make_plan(sc).shadows and not make_plan(sc).area_lights   # the demo's dim world still lights it
    sc.world[:] = 0
    p = make_plan(sc)
    assert not p.shadows and not p.area_lights


def test_pruned_shadows_give_the_same_image_bit_for_bit():
    """LOCAL with shadow rays on a lone sphere: the plan skips them (nothing
    can block a light) and the image is identical to the unpruned render."""
    from engine import RenderSettings, render
    sc = sphere_scene()
    pruned = render(sc, RenderSettings(mode="LOCAL", samples=2, shadows=True))
    assert pruned.stats["local"]["shadow_rays"] == 0
    assert any("shadows" in s and "convex" in s for s in pruned.stats["left_out"])
    full = render(sc, RenderSettings(mode="LOCAL", samples=2, shadows=True, options={"prune": False}))
    assert full.stats["local"]["shadow_rays"] > 0 and not full.stats["plan"]["convex"]
    assert np.array_equal(pruned.image, full.image)


def test_parallel_faces_facing_the_same_way_are_not_convex():
    """Two stacked triangles both facing up: every vertex is on one side of
    each plane, yet the upper one shadows the lower — orientation decides."""
    v = np.array([[-20, -20, 0], [20, -20, 0], [0, 20, 0], [-0.5, -0.5, 1.5], [0.5, -0.5, 1.5], [0, 0.5, 1.5]],
                 np.float32)
    sc = Scene(vertices=v, triangles=np.array([[0, 1, 2], [3, 5, 4]], np.int32), materials=Materials.make(1),
               lights=Lights.make(["POINT"], position=[[0, 0, 3]]),
               camera=Camera(width=8, height=8, matrix=look_at([0, -6, 6], [0, 0, 0])))
    p = make_plan(sc)
    assert p.shadows and p.interreflection


def test_furnace_interior_with_light_inside_needs_no_shadow_test():
    v, t = box([-1, -1, -1], [1, 1, 1])
    t = t[:, ::-1].copy()
    sc = Scene(vertices=v.astype(np.float32), triangles=t, materials=Materials.make(1),
               lights=Lights.make(["POINT"], position=[[0, 0, 0.5]]),
               camera=Camera(width=8, height=8, matrix=look_at([0, -0.5, 0], [0, 1, 0]), clip_start=1e-3))
    p = make_plan(sc)
    assert not p.shadows and p.shadow_test == "rays" and p.interreflection
    sc.lights.matrix[0, :3, 3] = (0, 0, 3.0)           # the light outside the room: walls block it
    assert make_plan(sc).shadows


def _path_pair(sc, samples=8, **kw):
    from engine import RenderSettings, render
    pruned = render(sc, RenderSettings(mode="PATH", samples=samples, **kw))
    full = render(sc, RenderSettings(mode="PATH", samples=samples, options={"prune": False}, **kw))
    return pruned, full


def _lit_sphere(**mat):
    sc = sphere_scene(**mat)
    sc.camera = Camera(width=24, height=24, matrix=look_at([0, -5, 1], [0, 0, 0]))
    m = np.eye(4)
    m[:3, 3] = (2.0, -2.0, 2.5)
    m[:3, :3] = look_at([2.0, -2.0, 2.5], [0, 0, 0])[:3, :3]
    sc.lights = Lights.make(["POINT", "AREA"], power=[300.0, 200.0], position=[[-2, -3, 2], [0, 0, 0]],
                            radius=[0.3, 0.0], matrix=[np.eye(4), m], size_x=[0.0, 1.0], size_y=[0.0, 1.0])
    sc.lights.matrix[0, :3, 3] = (-2, -3, 2)
    sc.world = np.array([0.2, 0.25, 0.3], np.float32)
    return sc


def test_path_on_a_lone_sphere_skips_shadow_and_bounce_rays_bit_for_bit():
    """PATH consumes the plan: on one closed convex body seen and lit from
    outside, NEE uses the side-of-plane test and bounce rays leaving the body
    are not traced — the image is identical, with far fewer rays."""
    for mat in ({"specular": [0.5], "roughness": [0.4]}, {"transmission": [1.0], "roughness": [0.0], "ior": [1.5]}):
        pruned, full = _path_pair(_lit_sphere(**mat))
        assert np.array_equal(pruned.image, full.image), mat
        if "transmission" in mat:     # rays inside the glass are still traced
            assert pruned.stats["rays"] < full.stats["rays"]
        else:                         # only camera rays: NEE and every bounce need none
            assert pruned.stats["rays"] == 24 * 24 * 8 < full.stats["rays"]
        assert any("bounce rays" in s for s in pruned.stats["left_out"])
        assert not any("bounce rays" in s for s in full.stats["left_out"])


def test_path_on_one_plane_traces_only_camera_rays():
    from engine.demo import quad
    v, t = quad([-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0])
    sc = Scene(vertices=v.astype(np.float32), triangles=t, materials=Materials.make(1),
               lights=Lights.make(["POINT"], position=[[0.5, 0, 2]], radius=[0.2], power=[200.0]),
               camera=Camera(width=16, height=16, matrix=look_at([0, -3, 3], [0, 0, 0])),
               world=np.array([0.3, 0.3, 0.3], np.float32))
    pruned, full = _path_pair(sc)
    assert np.array_equal(pruned.image, full.image)
    assert pruned.stats["rays"] == 16 * 16 * 8           # camera rays only
    assert full.stats["rays"] > 2 * pruned.stats["rays"]


def test_path_inside_a_convex_room_needs_no_shadow_rays():
    v, t = box([-1, -1, -1], [1, 1, 1])
    t = t[:, ::-1].copy()
    sc = Scene(vertices=v.astype(np.float32), triangles=t, materials=Materials.make(1),
               lights=Lights.make(["POINT"], position=[[0, 0, 0.5]], radius=[0.1], power=[50.0]),
               camera=Camera(width=12, height=12, matrix=look_at([0, -0.5, 0], [0, 1, 0]), clip_start=1e-3))
    pruned, full = _path_pair(sc, samples=4)
    assert np.array_equal(pruned.image, full.image)
    assert pruned.stats["rays"] < full.stats["rays"]


def test_world_light_and_emissive_meshes_cast_shadows():
    """With no lamp at all, a lit world or an emissive surface still needs
    shadow rays (PATH samples them): a sphere on a floor under the sky."""
    from engine.demo import sphere_on_plane
    sc = sphere_on_plane({}, lights=Lights.empty(), world=(0.8, 0.9, 1.0))
    assert make_plan(sc).shadows
    sc.world[:] = 0
    assert not make_plan(sc).shadows
    sc.materials.emission[1] = (2.0, 2.0, 2.0)
    assert make_plan(sc).shadows
    sc.materials.emission[1] = 0
    sc.world[:] = 0.5
    pruned, full = _path_pair(sc, samples=4)
    assert np.array_equal(pruned.image, full.image)


def test_a_convex_room_under_a_lit_world_keeps_its_shadow_rays():
    v, t = box([-1, -1, -1], [1, 1, 1])
    sc = Scene(vertices=v.astype(np.float32), triangles=t[:, ::-1].copy(), materials=Materials.make(1),
               lights=Lights.make(["POINT"], position=[[0, 0, 0.5]]),
               camera=Camera(width=8, height=8, matrix=look_at([0, -0.5, 0], [0, 1, 0]), clip_start=1e-3),
               world=np.array([1.0, 1.0, 1.0], np.float32))
    assert make_plan(sc).shadows


@pytest.mark.parametrize("mode", ["WHITTED", "DISTRIBUTED"])
def test_ray_trees_on_a_lone_sphere_skip_shadow_and_escaping_rays_bit_for_bit(mode):
    """WHITTED and DISTRIBUTED consume the plan too: the side-of-plane shadow
    test and children that leave the body outwards are not traced — identical
    images; mirror rays only camera rays, glass still traces its inside."""
    from engine import RenderSettings, render
    for mat in ({"ks": [[0.5, 0.5, 0.5]], "mirror": [[0.3, 0.3, 0.3]]},
                {"transmittance": [[0.9, 0.9, 0.9]], "ior": [1.5]}):
        sc = _lit_sphere(**mat)
        pruned = render(sc, RenderSettings(mode=mode, samples=4))
        full = render(sc, RenderSettings(mode=mode, samples=4, options={"prune": False}))
        assert np.array_equal(pruned.image, full.image), mat
        assert any("shadows" in s for s in pruned.stats["left_out"])
        if "mirror" in mat:
            assert pruned.stats["rays"] == 24 * 24 * 4 < full.stats["rays"]
        else:
            assert 24 * 24 * 4 < pruned.stats["rays"] < full.stats["rays"]


def test_moving_objects_void_the_convexity_proofs():
    sc = _lit_sphere()
    assert make_plan(sc).convex
    sc.object_index = np.zeros(sc.triangle_count, np.int32)
    d = np.repeat(np.eye(4)[None, None], 2, axis=1)
    d[0, 1, :3, 3] = (0.5, 0, 0)
    sc.object_motion, sc.motion_times = d, np.array([-0.5, 0.5])
    sc.camera.shutter = (-0.5, 0.5)
    p = make_plan(sc)
    assert p.motion and not p.convex and p.shadows and p.interreflection


def convex_room():
    """A closed box seen from inside, a point and an area light inside, black world."""
    v, t = box([-1, -1, -1], [1, 1, 1])
    lm = np.eye(4)
    lm[:3, 3] = (0, 0, 0.9)
    lm[:3, :3] = np.diag([1, -1, -1])
    sc = Scene(vertices=v.astype(np.float32), triangles=t[:, ::-1].copy(),
               materials=Materials.make(1, kd=[[0.7, 0.6, 0.5]], base_color=[[0.7, 0.6, 0.5]], specular=[0.0]),
               lights=Lights.make(["POINT", "AREA"], power=[50.0, 80.0], radius=[0.0, 0.0],
                                  matrix=[np.eye(4), lm], size_x=[0.0, 0.5], size_y=[0.0, 0.5]),
               camera=Camera(width=24, height=24, matrix=look_at([0, -0.9, 0], [0, 1, 0]), clip_start=1e-3))
    sc.lights.matrix[0, :3, 3] = (0.3, 0.2, 0.3)
    return sc


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_radiosity_in_a_convex_room_traces_no_visibility_rays_bit_for_bit(mode):
    """Inside a convex room with the lights inside and a black world, no
    segment between surfaces or to a light can be blocked: the form factors,
    the lamps' shot and HYBRID's shadow rays skip their rays — same image."""
    from engine import RenderSettings, render
    sc = convex_room()
    o = {"patch_size": 0.1, "cache": False}
    pruned = render(sc, RenderSettings(mode=mode, samples=2, options=dict(o)))
    full = render(sc, RenderSettings(mode=mode, samples=2, options=dict(o, prune=False)))
    assert np.array_equal(pruned.image, full.image)
    assert any("patch-to-patch visibility" in s for s in pruned.stats["left_out"])
    assert not any("patch-to-patch visibility" in s for s in full.stats["left_out"])
    # a light outside the room: the walls block it, the rays come back
    sc.lights.matrix[0, :3, 3] = (0.3, 0.2, 3.0)
    again = render(sc, RenderSettings(mode=mode, samples=2, options=dict(o)))
    assert any("patch-to-patch visibility" in s for s in again.stats["left_out"])
    assert not any("visibility rays to lights" in s for s in again.stats["left_out"])


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_radiosity_on_a_lone_sphere_traces_no_lamp_or_escaping_rays_bit_for_bit(mode):
    """One closed convex body lit from outside: the solve's rays to lamps, area-light
    patches and the world leave the patch's own plane outwards and cannot be blocked,
    HYBRID's lamp shadow rays become the side-of-plane test and its mirror rays escape
    untraced — the same image.  Shading normals turning patches inwards void it."""
    from engine import RenderSettings, render
    o = {"cache": False}
    sc = _lit_sphere(mirror=[[0.3, 0.3, 0.3]], metallic=[0.3], transmission=[0.4])
    sc.normals = sc.vertices[sc.triangles].astype(np.float32)     # the unit sphere's own normals
    sc.smooth = np.ones(sc.triangle_count, bool)
    pruned = render(sc, RenderSettings(mode=mode, samples=2, options=dict(o)))
    full = render(sc, RenderSettings(mode=mode, samples=2, options=dict(o, prune=False)))
    assert np.array_equal(pruned.image, full.image)
    assert any("visibility rays to lights" in s for s in pruned.stats["left_out"])
    assert not any("visibility rays to lights" in s for s in full.stats["left_out"])
    assert any("bounce rays" in s for s in pruned.stats["left_out"]) == (mode == "HYBRID")
    sc.normals = -sc.normals                                           # patches now face inwards
    inward = render(sc, RenderSettings(mode=mode, samples=2, options=dict(o)))
    assert not any("visibility rays to lights" in s for s in inward.stats["left_out"])
    assert np.array_equal(inward.image, render(sc, RenderSettings(mode=mode, samples=2,
                                                                  options=dict(o, prune=False))).image)


@pytest.mark.parametrize("mode", ["WHITTED", "PATH"])
def test_an_open_convex_shell_skips_only_rays_leaving_it_outwards_bit_for_bit(mode):
    """An open hemisphere facing outwards is convex ('out') but not closed: its
    interreflection stays (the camera sees into the bowl), yet a ray leaving a face
    outwards stays in front of that face's plane, behind which all geometry lies —
    those are not traced; rays inside the bowl are.  Same image, fewer rays."""
    from engine import RenderSettings, render
    v, t, n = uv_sphere([0, 0, 0], 1.0, 24, 12)
    keep = v[t].mean(axis=1)[:, 2] > 0.0
    sc = Scene(vertices=v, triangles=t[keep], normals=n[t[keep]].astype(np.float32),
               smooth=np.ones(int(keep.sum()), bool),
               materials=Materials.make(1, kd=[[0.5, 0.5, 0.5]], mirror=[[0.5, 0.5, 0.5]],
                                        base_color=[[0.8, 0.8, 0.8]], metallic=[0.5], roughness=[0.2]),
               lights=Lights.make(["POINT"], position=[[0, -3, 3]], power=[300.0], radius=[0.2]),
               camera=Camera(width=24, height=24, matrix=look_at([0, -3, -2], [0, 0, 0.3])),
               world=np.array([0.3, 0.3, 0.3], np.float32))
    p = make_plan(sc)
    assert p.orientation == "out" and not p.closed and p.interreflection
    pruned = render(sc, RenderSettings(mode=mode, samples=4))
    full = render(sc, RenderSettings(mode=mode, samples=4, options={"prune": False}))
    assert np.array_equal(pruned.image, full.image)
    assert any("outwards are not traced" in s for s in pruned.stats["left_out"])
    assert not any(s.startswith("interreflection") for s in pruned.stats["left_out"])
    assert 24 * 24 * 4 < pruned.stats["rays"] < full.stats["rays"]
