"""Surface frames (shading/surface.py): hit points re-projected onto the surface, and
spawned rays that neither hit the surface they leave nor skip thin geometry beside it
(NUMERICS.md §3)."""
import math

import numpy as np
import pytest

from rtpy.compile.world import build_world
from rtpy.lua.runtime import load_scene
from rtpy.render.intersect import intersect_closest
from rtpy.shading.secondary import spawn_reflected_rays, spawn_refracted_rays
from rtpy.shading.surface import surface_frames
from tests.render.test_intersect import ray_batch

# two shells of one primitive, the inner one g smaller about its middle; glass of index 1,
# so a ray that enters the outer one goes on straight and must meet the inner one next
SHELLS = {
    "sphere": ("gr.sphere('{name}')", (0.0, 0.0, 0.0)),
    "box": ("gr.cube('{name}')", (0.5, 0.5, 0.5)),
    "cylinder": ("gr.cylinder('{name}', 1, 1, 1)", (0.0, 0.0, 0.5)),
    "cone": ("gr.cone('{name}')", (0.0, 0.0, 0.5)),
    "plane": ("gr.plane('{name}')", (0.0, 0.0, 0.0)),
    "mesh": ("gr.mesh('{name}', {{{{-1, -1, 0}}, {{1, -1, 0}}, {{1, 1, 0}}, {{-1, 1, 0}}}}, "
             "{{{{0, 1, 2, 3}}}})", (0.0, 0.0, 0.0)),
}


def shells_scene(tmp_path, kind, gap, at):
    """The outer shell, then the inner one (1 − gap smaller; a plane or mesh moved gap
    down instead), turned so that rays along −z meet a curved or flat face, at `at`."""
    make, middle = SHELLS[kind]
    lines = ["glass = gr.rr_material({0, 0, 0}, {1, 1, 1}, 10, 0, 1, 1)", "root = gr.node('root')"]
    for name, shrink in (("outer", 0.0), ("inner", gap)):
        lines.append(f"{name} = " + make.format(name=name))
        lines.append(f"{name}:translate({-middle[0]}, {-middle[1]}, {-middle[2]})")
        if kind in ("plane", "mesh"):
            lines.append(f"{name}:translate(0, {-shrink if kind == 'plane' else 0}, {-shrink if kind == 'mesh' else 0})")
        else:
            lines.append(f"{name}:scale({1 - shrink}, {1 - shrink}, {1 - shrink})")
        if kind in ("plane", "cylinder", "cone"):  # (the rays meet a plane's face, a wall)
            lines.append(f"{name}:rotate('x', 90)")
        lines.append(f"{name}:rotate('y', 17)")
        lines.append(f"{name}:translate({at}, {at / 3}, {-at / 2})")
        lines += [f"{name}:set_material(glass)", f"root:add_child({name})"]
    lines.append("gr.render(root, 'out.png', 1, 1, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 40, {0, 0, 0}, {})")
    (tmp_path / "shells.lua").write_text("\n".join(lines))
    # (a gr.mesh of Lua tables would make it a 2005 scene, whose transforms compose the other way)
    return load_scene(tmp_path / "shells.lua", era="2015", echo=lambda *a: None)[0]


def rays_at(at, n, rng, spread=0.5):
    origin = np.zeros((n, 3))
    origin[:, 0] = at + rng.uniform(-spread, spread, n)
    origin[:, 1] = at / 3 + rng.uniform(-spread, spread, n)
    origin[:, 2] = -at / 2 + 10.0
    direction = np.tile([0.0, 0.0, -1.0], (n, 1))
    direction[:, :2] += rng.uniform(-0.05, 0.05, (n, 2))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return ray_batch(origin, direction, np.full(n, np.inf))


@pytest.mark.parametrize("kind", list(SHELLS))
@pytest.mark.parametrize("at", [0.0, 1e3, 1e6])
def test_a_ray_through_a_shell_meets_the_next_one_a_hair_inside(tmp_path, kind, at):
    """Gaps of 1e-12 of the scene's size (its distance from the origin, at least 1): the
    transmitted ray starts between the two shells and its next hit is the inner one.
    (A spawn offset of 1e-9 of the size would start it beyond the inner shell.)"""
    gap = 1e-12 * max(1.0, at)
    world = build_world(shells_scene(tmp_path, kind, gap, at))
    rays = rays_at(at, 400, np.random.default_rng(1), spread=0.3)
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    entered = np.flatnonzero(hits.inst == 0)
    assert entered.size > 100
    frames = surface_frames(rays, hits, world, False)
    refracted, _ = spawn_refracted_rays(rays, frames, world)
    assert refracted.size == entered.size
    after, _, _ = intersect_closest(refracted, world.geometry, True)
    assert (after.inst == 1).all(), np.unique(after.inst, return_counts=True)
    assert (after.t < 1e-3).all(), after.t.max()  # its near side (not its far side: the
    # origin was not pushed past it into the inner solid)


from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

CONVEX = {"sphere": "gr.sphere('s')", "box": "gr.cube('s')",
          "cylinder": "gr.cylinder('s', 1, 0.6, 2)", "cone": "gr.cone('s')"}


def one_solid(tmp_path, kind, scale, angles, at):
    text = f"""m = gr.rr_material({{0, 0, 0}}, {{1, 1, 1}}, 10, 1, 0, 1)
root = gr.node('root')
s = {CONVEX[kind]}
s:scale({scale[0]}, {scale[1]}, {scale[2]})
s:rotate('x', {angles[0]})
s:rotate('y', {angles[1]})
s:rotate('z', {angles[2]})
s:translate({at[0]}, {at[1]}, {at[2]})
s:set_material(m)
root:add_child(s)
gr.render(root, 'out.png', 1, 1, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 40, {{0, 0, 0}}, {{}})
"""
    (tmp_path / "solid.lua").write_text(text)
    return build_world(load_scene(tmp_path / "solid.lua", echo=lambda *a: None)[0])


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(list(CONVEX)),
       scale=st.tuples(*[st.floats(1e-2, 1e2)] * 3),
       angles=st.tuples(*[st.floats(0, 360)] * 3),
       distance=st.sampled_from([0.0, 1e-6, 1e3, 1e6, 1e10]),
       seed=st.integers(0, 2 ** 31), log_cos=st.floats(-9, 0))
def test_reflected_rays_never_hit_the_convex_solid_they_leave(tmp_path_factory, kind, scale,
                                                              angles, distance, seed, log_cos):
    """NUMERICS.md §3: hits from 1e-6 to 1e10 from the origin, at incidence cosines down to
    1e-9 (rays aimed past the solid's centre by a random amount): the mirror ray of
    every hit leaves the convex solid and meets nothing."""
    rng = np.random.default_rng(seed)
    at = distance * rng.normal(size=3) / math.sqrt(3)
    world = one_solid(tmp_path_factory.mktemp("s"), kind, scale, angles, at)
    centre = 0.5 * (world.inst_lo[0] + world.inst_hi[0])
    size = float(np.max(world.inst_hi[0] - world.inst_lo[0]))
    n = 64
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    # aim at points around the centre, some near the silhouette: grazing hits
    side = np.cross(d, rng.normal(size=3))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    reach = size * (0.5 - 0.5 * 10.0 ** log_cos) * rng.uniform(0, 1, (n, 1))
    origin = centre + reach * side - 3 * size * d
    rays = ray_batch(origin, d, np.full(n, np.inf))
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    assume((hits.inst == 0).sum() > 0)
    frames = surface_frames(rays, hits, world, False)
    reflected = spawn_reflected_rays(rays, frames, world, np.zeros(frames.size, np.bool_))
    after, _, _ = intersect_closest(reflected, world.geometry, True)
    assert (after.inst < 0).all(), after.t[after.inst >= 0]
