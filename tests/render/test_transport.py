"""Light transport end to end: mirrors, glass, soft shadows, stage selection
(issue: reflection, refraction, soft shadows, anti-aliasing)."""
import math
from dataclasses import replace

import numba
import numpy as np
import pytest

from rtpy.lua.runtime import load_scene
from rtpy.render.loop import render
from rtpy.render.options import RenderOptions
from rtpy.render.records import RayBatch, nothing_left
from rtpy.compile.world import build_world
from rtpy.render.intersect import intersect_closest
from rtpy.shading.lights import cast_shadow_rays
from rtpy.shading.secondary import spawn_reflected_rays, spawn_refracted_rays
from rtpy.shading.surface import surface_frames


def job_of(tmp_path, text, name="scene.lua"):
    scene = tmp_path / name
    scene.write_text(text)
    return load_scene(scene, echo=lambda *a: None)[0]


def image_of(tmp_path, text, **options):
    return render(job_of(tmp_path, text), RenderOptions(**options))


CAMERA = "{0, 0, 10}, {0, 0, -1}, {0, 1, 0}, 40"


def mirror_scene(mirrored: bool) -> str:
    """A red sphere in front of a mirror filling the view (z = 0), or, mirrored,
    no mirror and the sphere and its light reflected through z = 0."""
    z, lz = (-4, -10) if mirrored else (4, 10)
    mirror = "" if mirrored else """
    mirror = gr.cube('mirror')
    mirror:scale(200, 200, 1)
    mirror:translate(-100, -100, -1)
    mirror:set_material(gr.rr_material({0, 0, 0}, {1, 1, 1}, 1e6, 1, 0, 1))
    root:add_child(mirror)"""
    return f"""
    root = gr.node('root')
    s = gr.nh_sphere('s', {{1, 0.5, {z}}}, 1)
    s:set_material(gr.material({{0.8, 0.2, 0.1}}, {{0.5, 0.5, 0.5}}, 20))
    root:add_child(s){mirror}
    l = gr.light({{0, 20, {lz}}}, {{1, 1, 1}}, {{1, 0, 0}})
    gr.render(root, 'out.png', 31, 31, {CAMERA}, {{0.1, 0.1, 0.1}}, {{l}})
    """


def test_mirror_shows_the_reflected_scene(tmp_path):
    seen, stats = image_of(tmp_path, mirror_scene(False), depth=1)
    expected, _ = image_of(tmp_path, mirror_scene(True))
    # pixels whose camera ray meets the mirror, not the real sphere in front of it
    direct, _ = image_of(tmp_path, mirror_scene(False), depth=0)
    mirror_pixels = direct.sum(axis=2) < 1e-6
    assert mirror_pixels.mean() > 0.8
    np.testing.assert_allclose(seen[mirror_pixels], expected[mirror_pixels], atol=1e-9)
    assert (expected[mirror_pixels].max(axis=1) > 0.3).sum() > 10  # the reflection shows
    assert stats.reflected_rays > 0 and "spawn_reflected_rays" in stats.stages_ran


GLASS_BALL = f"""
root = gr.node('root')
b = gr.nh_sphere('b', {{0, 0, 0}}, 1.5)
b:set_material(gr.rr_material({{0, 0, 0}}, {{1, 1, 1}}, 10, 0, 1, IOR))
root:add_child(b)
gr.render(root, 'out.png', 15, 15, {CAMERA}, {{0.3, 0.3, 0.3}}, {{}})
"""


def test_index_one_leaves_the_background_behind_a_sphere_unchanged(tmp_path):
    image, stats = image_of(tmp_path, GLASS_BALL.replace("IOR", "1"), depth=2)
    empty, _ = image_of(tmp_path, GLASS_BALL.replace("IOR", "1").replace("root:add_child(b)", ""),
                        depth=2)
    np.testing.assert_allclose(image, empty, atol=1e-12)
    assert stats.refracted_rays > 0


def test_glass_bends_what_is_behind_it(tmp_path):
    image, _ = image_of(tmp_path, GLASS_BALL.replace("IOR", "1.5"), depth=3)
    empty, _ = image_of(tmp_path, GLASS_BALL.replace("IOR", "1.5").replace("root:add_child(b)", ""),
                        depth=3)
    assert np.abs(image - empty).max() > 0.05


def test_depth_zero_is_the_direct_image_exactly(tmp_path):
    rr = GLASS_BALL.replace("IOR", "1.5").replace("{{}}", "{{l}}").replace(
        "gr.render", "l = gr.light({3, 3, 8}, {1, 1, 1}, {1, 0, 0})\ngr.render")
    rr = rr.replace("{0, 0, 0}}, {1, 1, 1}}", "{0.4, 0.5, 0.6}}, {1, 1, 1}}")
    rr = rr.replace("gr.rr_material({0, 0, 0}, {1, 1, 1}, 10, 0, 1, 1.5)",
                    "gr.rr_material({0.4, 0.5, 0.6}, {0.7, 0.7, 0.7}, 10, 0.5, 0.5, 1.5)")
    plain = rr.replace("gr.rr_material({0.4, 0.5, 0.6}, {0.7, 0.7, 0.7}, 10, 0.5, 0.5, 1.5)",
                       "gr.material({0.4, 0.5, 0.6}, {0.7, 0.7, 0.7}, 10)")
    assert plain != rr
    a, stats = image_of(tmp_path, rr, depth=0)
    b, _ = image_of(tmp_path, plain, depth=0)
    assert np.array_equal(a, b)
    assert stats.reflected_rays == stats.refracted_rays == 0
    assert "spawn_refracted_rays" not in stats.stages_ran


def test_flat_slab_displaces_a_ray_as_snell_says(tmp_path):
    """A ray through a slab of thickness T leaves parallel to itself, shifted
    sideways by T·sin(θi − θt)/cos θt."""
    T, ior, theta = 0.5, 1.5, math.radians(35)
    job = job_of(tmp_path, f"""
    root = gr.node('root')
    slab = gr.cube('slab')
    slab:scale(100, 100, {T})
    slab:translate(-50, -50, -{T})
    slab:set_material(gr.rr_material({{0, 0, 0}}, {{1, 1, 1}}, 10, 0, 1, {ior}))
    root:add_child(slab)
    gr.render(root, 'out.png', 1, 1, {CAMERA}, {{0, 0, 0}}, {{}})
    """)
    world = build_world(job)
    d = np.array([[math.sin(theta), 0.0, -math.cos(theta)]])
    rays = RayBatch(np.array([[0.0, 0.0, 2.0]]), d, np.array([np.inf]), np.zeros(1, np.int64),
                    np.ones((1, 3)), np.zeros(1, np.int64), nothing_left(1))
    for _ in range(2):  # in through the top face, out through the bottom
        hits, *_ = intersect_closest(rays, world.geometry, True)
        surfaces = surface_frames(rays, hits, world, False)
        rays, tir = spawn_refracted_rays(rays, surfaces, world)
        assert rays.size == 1 and not tir.any()
    np.testing.assert_allclose(rays.direction[0], d[0], atol=1e-14)
    theta_t = math.asin(math.sin(theta) / ior)
    shift = T * math.sin(theta - theta_t) / math.cos(theta_t)
    # perpendicular distance between the exit ray's line and the incoming ray's line
    offset = rays.origin[0] - np.array([0.0, 0.0, 2.0])
    lateral = np.linalg.norm(offset - (offset @ d[0]) * d[0])
    # up to the spawn offsets (64 u of the hit point's size, along the normal)
    assert lateral == pytest.approx(shift, abs=1e-8)


def glass_ball(tmp_path, reflective, refractive):
    """The World of a unit glass sphere (index 1.5) at the origin, instance 0."""
    return build_world(job_of(tmp_path, f"""
    root = gr.node('root')
    b = gr.nh_sphere('b', {{0, 0, 0}}, 1)
    b:set_material(gr.rr_material({{0, 0, 0}}, {{1, 1, 1}}, 10, {reflective}, {refractive}, 1.5))
    root:add_child(b)
    gr.render(root, 'out.png', 1, 1, {CAMERA}, {{0, 0, 0}}, {{}})
    """))


def one_ray(origin, direction):
    return RayBatch(np.array([origin]), np.array([direction]), np.array([np.inf]),
                    np.zeros(1, np.int64), np.ones((1, 3)), np.zeros(1, np.int64), nothing_left(1))


def test_beyond_the_critical_angle_no_refracted_ray_is_spawned(tmp_path):
    world = glass_ball(tmp_path, 0, 1)
    # from inside the sphere along +z at impact parameter sin 60°: the ray meets
    # the surface at 60° from its normal, beyond asin(1/1.5) = 41.8°
    b = math.sin(math.radians(60))
    rays = one_ray([0.0, b, -0.4], [0.0, 0.0, 1.0])
    hits, *_ = intersect_closest(rays, world.geometry, True)
    surfaces = surface_frames(rays, hits, world, False)
    assert not surfaces.entering[0]
    refracted, tir = spawn_refracted_rays(rays, surfaces, world)
    assert refracted.size == 0 and tir[0]


def test_a_spawned_ray_skips_the_sphere_it_leaves_only_when_it_leaves_outward(tmp_path):
    """Through a glass sphere: at the entry, the mirror ray leaves outward and cannot
    meet the sphere again (`RayBatch.leaves` names it), the transmitted ray goes in and
    must meet it; at the exit, the other way round. Each ray then meets the sphere, or
    misses everything, as it should."""
    world = glass_ball(tmp_path, 0.5, 0.5)  # (a mirror as well: both rays at every hit)
    rays = one_ray([0.0, 0.3, 3.0], [0.0, 0.0, -1.0])
    for entering in (True, False):
        hits, *_ = intersect_closest(rays, world.geometry, True)
        assert hits.inst[0] == 0
        surfaces = surface_frames(rays, hits, world, False)
        assert surfaces.entering[0] == entering
        refracted, tir = spawn_refracted_rays(rays, surfaces, world)
        reflected = spawn_reflected_rays(rays, surfaces, world, tir)
        assert refracted.size == reflected.size == 1
        out, inside = (reflected, refracted) if entering else (refracted, reflected)
        assert out.leaves[0] == 0 and inside.leaves[0] == -1
        assert intersect_closest(inside, world.geometry, True)[0].inst[0] == 0
        # (and the skip lost nothing: testing the sphere, the outward ray misses it)
        every = replace(out, leaves=nothing_left(1))
        assert intersect_closest(every, world.geometry, True)[0].inst[0] == -1
        rays = refracted


LAMP_H, EDGE_H, HALF = 4.0, 1.0, 0.5  # light height, occluder edge height, light half-size


def shadow_scene(grid_text="") -> str:
    """A plane light 2·HALF wide at height LAMP_H over a floor; a large thin box
    covering x < 0 at height EDGE_H casts a shadow with a straight edge."""
    return f"""
    root = gr.node('root')
    f = gr.cube('floor')
    f:scale(40, 1, 40)
    f:translate(-20, -1, -20)
    f:set_material(gr.material({{0.8, 0.8, 0.8}}, {{0, 0, 0}}, 0))
    root:add_child(f)
    o = gr.cube('occluder')
    o:scale(20, 0.01, 20)
    o:translate(-20, {EDGE_H}, -10)
    o:set_material(gr.material({{0.1, 0.1, 0.1}}, {{0, 0, 0}}, 0))
    root:add_child(o)
    lamp = gr.planelight({{-{HALF}, {LAMP_H}, -{HALF}}}, {{{HALF}, {LAMP_H}, -{HALF}}},
                         {{-{HALF}, {LAMP_H}, {HALF}}}, {{1, 1, 1}}, {{1, 0, 0}})
    gr.render(root, 'out.png', 8, 8, {{0, 10, 0.01}}, {{0, -1, 0}}, {{0, 0, -1}}, 30,
              {{0, 0, 0}}, {{lamp}})
    """


def floor_visibility(tmp_path, xs, grid):
    """V of the plane light at floor points (x, 0, 0), through the real stages."""
    world = build_world(job_of(tmp_path, shadow_scene()))
    n = len(xs)
    origin = np.stack([xs, np.full(n, 5.0), np.zeros(n)], axis=1)
    down = np.tile([0.0, -1.0, 0.0], (n, 1))
    rays = RayBatch(origin + np.array([0, 0, 0.0]), down, np.full(n, np.inf),
                    np.arange(n, dtype=np.int64), np.ones((n, 3)), np.arange(n, dtype=np.int64),
                    nothing_left(n))
    # start below the occluder so the camera rays reach the floor
    rays = RayBatch(np.stack([xs, np.full(n, 0.5), np.zeros(n)], axis=1), down,
                    rays.t_max, rays.slot, rays.weight, rays.path, rays.leaves)
    hits, *_ = intersect_closest(rays, world.geometry, True)
    surfaces = surface_frames(rays, hits, world, False)
    np.testing.assert_allclose(surfaces.p[:, 1], 0.0, atol=1e-12)
    visible, *_ = cast_shadow_rays(surfaces, rays.path, 0, world, grid, True)
    return visible[:, 0]


def test_penumbra_width_matches_geometry(tmp_path):
    """Floor point x sees the light points x_l ≥ −k·x, k = H/h − 1, so
    V = clamp((HALF + k·x) / (2·HALF), 0, 1): umbra for x < −HALF/k, full light
    for x > HALF/k, linear in between."""
    k = LAMP_H / EDGE_H - 1
    xs = np.linspace(-1.0, 1.0, 81)
    grid = 10
    v = floor_visibility(tmp_path, xs, grid)
    expected = np.clip((HALF + k * xs) / (2 * HALF), 0, 1)
    assert np.abs(v - expected).max() <= 1.0 / grid + 1e-12
    assert (v[xs < -HALF / k - 1e-9] == 0).all()
    assert (v[xs > HALF / k + 1e-9] == 1).all()
    inside = (xs > -HALF / k + 0.05) & (xs < HALF / k - 0.05)
    assert ((v[inside] > 0) & (v[inside] < 1)).all()


def test_one_shadow_ray_gives_a_hard_shadow(tmp_path):
    xs = np.linspace(-1.0, 1.0, 81)
    v = floor_visibility(tmp_path, xs, 1)
    assert set(np.unique(v)) <= {0.0, 1.0}
    # the edge falls where the light's centre is cut off: x = 0
    np.testing.assert_array_equal(v, (xs > 0).astype(float) + (xs == 0) * v)


def test_soft_shadows_are_deterministic_across_threads(tmp_path):
    job = job_of(tmp_path, shadow_scene())
    options = RenderOptions(shadow_grid=4, antialias=1, size=(24, 24))
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one, _ = render(job, options)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two, _ = render(job, options)
        again, _ = render(job, options)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(one, two) and np.array_equal(two, again)
    assert 0 < one.mean()


def test_scenes_without_mirrors_or_glass_run_no_secondary_stage(tmp_path):
    _, stats = image_of(tmp_path, mirror_scene(True), depth=10)
    assert stats.reflected_rays == stats.refracted_rays == 0
    assert not {"spawn_reflected_rays", "spawn_refracted_rays", "compact"} & set(stats.stages_ran)
    assert stats.shadow_rays <= stats.primary_rays  # one point light: one ray per lit point


def test_plane_light_grid_sets_the_shadow_ray_count(tmp_path):
    job = job_of(tmp_path, shadow_scene())
    counts = {}
    for grid in (1, 3):
        _, stats = render(job, RenderOptions(shadow_grid=grid))
        counts[grid] = stats.shadow_rays
    assert counts[3] > 8 * counts[1] > 0


SCENES = __import__("pathlib").Path(__file__).resolve().parents[2] / "scenes"


@pytest.mark.parametrize("scene, options", [
    ("glass.lua", {"depth": 3}), ("mirrors.lua", {"depth": 3}), ("room.lua", {"shadow_grid": 3})])
def test_antialiasing_smooths_reflected_refracted_and_soft_shadow_edges(scene, options):
    job = load_scene(SCENES / scene, echo=lambda *a: None)[0]
    size = (48, 36)
    plain, _ = render(job, RenderOptions(size=size, **options))
    smooth, stats = render(job, RenderOptions(size=size, antialias=2, **options))
    again, _ = render(job, RenderOptions(size=size, antialias=2, **options))
    assert np.array_equal(smooth, again)  # deterministic jitter
    assert np.isfinite(smooth).all()
    assert abs(smooth.mean() - plain.mean()) < 0.02  # the same picture on average
    # closer to a 64-sample reference than one ray per pixel is: edges blended
    reference, _ = render(job, RenderOptions(size=size, antialias=3, **options))
    assert np.abs(smooth - reference).mean() < 0.6 * np.abs(plain - reference).mean()
    assert stats.primary_rays == 16 * size[0] * size[1]


def test_rays_per_bounce_shrink_as_rays_die():
    job = load_scene(SCENES / "mirrors.lua", echo=lambda *a: None)[0]
    _, stats = render(job, RenderOptions(size=(40, 30), depth=10))
    waves = stats.wave_rays
    assert waves[0] == stats.primary_rays
    assert all(b <= a for a, b in zip(waves, waves[1:]))
    assert sum(waves[1:]) == stats.reflected_rays
    assert len(waves) <= 11


def test_the_seed_reaches_the_pixel_and_the_shadow_jitter(tmp_path):
    """--seed: the same seed, the same bytes; another seed, another picture of the same
    scene (its noise moves, not its light); seed 0 is the picture of no seed. At one
    sample per pixel and a hard shadow (-s 1) nothing is jittered: the seed changes
    nothing."""
    text = shadow_scene()
    picture = {seed: image_of(tmp_path, text, size=(24, 24), antialias=1, shadow_grid=3,
                              seed=seed)[0] for seed in (0, 9)}
    np.testing.assert_array_equal(picture[0], image_of(tmp_path, text, size=(24, 24),
                                                       antialias=1, shadow_grid=3)[0])
    np.testing.assert_array_equal(picture[9], image_of(tmp_path, text, size=(24, 24),
                                                       antialias=1, shadow_grid=3, seed=9)[0])
    change = np.abs(picture[9] - picture[0])
    assert change.max() > 0 and change.mean() < 0.02
    for jittered in (dict(antialias=1), dict(shadow_grid=3)):  # each jitter on its own
        a, b = (image_of(tmp_path, text, size=(24, 24), seed=seed, **jittered)[0]
                for seed in (0, 9))
        assert (a != b).any(), jittered
    hard = [image_of(tmp_path, text, size=(24, 24), seed=seed)[0] for seed in (0, 9)]
    np.testing.assert_array_equal(hard[0], hard[1])
