"""Shadow rays: cast_shadow_rays against each sample's ray built here and traced alone
by brute force (-n)."""
from dataclasses import replace

import numpy as np
import pytest

from rtpy.compile.world import build_world
from rtpy.lua.runtime import load_scene
from rtpy.render.intersect import instances_left, intersect_any, intersect_closest
from rtpy.render.records import RayBatch, nothing_left
from rtpy.render.sampling import salt, uniform
from rtpy.scene.nodes import BOX, CONE, CSG, CYLINDER, MESH, PLANE, SPHERE, TORUS
from rtpy.shading.lights import CHUNK, cast_shadow_rays, samples_per_light
from rtpy.shading.surface import surface_frames

# A floor under spheres and a tetrahedron, lit by a plane light and a point light.
SCENE = """
root = gr.node('root')
grey = gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 0)
f = gr.cube('floor')
f:scale(20, 1, 20)
f:translate(-10, -1, -10)
f:set_material(grey)
root:add_child(f)
for i = 0, 5 do
  s = gr.sphere('s' .. i)
  s:scale(0.4, 0.4, 0.4)
  s:translate(-2.5 + i, 1 + 0.3 * i, 0.5 * (i % 3) - 0.5)
  s:set_material(grey)
  root:add_child(s)
end
t = gr.mesh('tetra', {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}},
            {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}})
t:translate(-0.5, 0.5, 1.5)
t:set_material(grey)
root:add_child(t)
lamp = gr.planelight({-1, 4, -1}, {1, 4, -1}, {-1, 4, 1}, {1, 1, 1}, {1, 0, 0})
bulb = gr.light({3, 3, 2}, {1, 1, 1}, {1, 0, 0})
gr.render(root, 'out.png', 8, 8, {0, 10, 0}, {0, -1, 0}, {0, 0, -1}, 30, {0, 0, 0}, {lamp, bulb})
"""


def world_and_surfaces(tmp_path, n=700, seed=3):
    """The scene's world and the surface points that n rays straight down meet (more than
    ten chunks of the kernel, so its tasks and their boundaries are exercised)."""
    (tmp_path / "scene.lua").write_text(SCENE)
    # (tables for gr.mesh read as the 2005 framework; the transforms here are 2015 order)
    world = build_world(load_scene(tmp_path / "scene.lua", era="2015", echo=lambda *a: None)[0])
    rng = np.random.default_rng(seed)
    xz = rng.uniform(-4, 4, (n, 2))
    origin = np.stack([xz[:, 0], np.full(n, 6.0), xz[:, 1]], axis=1)
    down = np.tile([0.0, -1.0, 0.0], (n, 1))
    rays = RayBatch(origin, down, np.full(n, np.inf), np.arange(n, dtype=np.int64),
                    np.ones((n, 3)), rng.integers(0, 2 ** 40, n), nothing_left(n))
    hits, *_ = intersect_closest(rays, world.geometry, True)
    surfaces = surface_frames(rays, hits, world, False)
    assert surfaces.size == n
    return world, surfaces, rays.path[surfaces.ray]


def reference(world, surfaces, paths, bounce, grid, use_bounds, seed=0):
    """V by hand: every sample's ray from p + scale·n_g, kept where both normals face it,
    and traced as a stored batch (`intersect_any`) per light and per chunk of CHUNK
    points, in the order point, sample: the batches the kernel's tasks queue, so that
    their packets and box tests are the same. Returns V, the rays, box and primitive tests."""
    counts = samples_per_light(world, grid)
    p, n, ng, scale = surfaces.p, surfaces.n, surfaces.ng, surfaces.scale
    left = instances_left(surfaces.inst, world.inst_type, surfaces.entering)
    o = p + scale[:, None] * ng
    visible = np.ones((surfaces.size, counts.size))
    cast = boxes = prims = 0
    for k, count in enumerate(counts):
        if count == 0:
            continue
        rays = []  # (point, origin, unnormalised direction) per facing sample, point-major
        for j in range(count):
            if world.light_is_area[k] and grid > 1:
                dim = salt(seed) + 2 * j
                u = np.array([(j % grid + uniform(q, 1024 * bounce + k, dim)) / grid for q in paths])
                v = np.array([(j // grid + uniform(q, 1024 * bounce + k, dim + 1)) / grid for q in paths])
            else:
                u = v = np.full(surfaces.size, 0.5 if world.light_is_area[k] else 0.0)
            c, e1, e2 = world.light_corner[k], world.light_edge1[k], world.light_edge2[k]
            lx, ly, lz = (c[a] + u * e1[a] + v * e2[a] - o[:, a] for a in range(3))
            faces = ((n[:, 0] * lx + n[:, 1] * ly + n[:, 2] * lz > 0)
                     & (ng[:, 0] * lx + ng[:, 1] * ly + ng[:, 2] * lz > 0))
            for i in np.flatnonzero(faces):
                rays.append((i, j, lx[i], ly[i], lz[i]))
        rays.sort(key=lambda r: (r[0], r[1]))
        reached = np.zeros(surfaces.size)
        for chunk in range(0, surfaces.size, CHUNK):
            batch = [r for r in rays if chunk <= r[0] < chunk + CHUNK]
            if not batch:
                continue
            idx = np.array([r[0] for r in batch])
            vec = np.array([r[2:] for r in batch])
            d = np.sqrt(vec[:, 0] * vec[:, 0] + vec[:, 1] * vec[:, 1] + vec[:, 2] * vec[:, 2])
            stored = RayBatch(o[idx], vec / d[:, None], d * (1.0 - 1e-9), idx, np.ones((idx.size, 3)),
                              idx, left[idx])
            blocked, b, q = intersect_any(stored, world.geometry, use_bounds)
            # skipping the instance each leaves changes no answer, only the tests made
            every, _, q_every = intersect_any(replace(stored, leaves=nothing_left(idx.size)),
                                              world.geometry, use_bounds)
            np.testing.assert_array_equal(blocked, every)
            assert q <= q_every
            np.add.at(reached, idx[~blocked], 1)
            cast += idx.size
            boxes += b
            prims += q
        visible[:, k] = reached / count
    return visible, cast, boxes, prims


@pytest.mark.parametrize("grid", [0, 1, 3, 4])
@pytest.mark.parametrize("use_bounds", [True, False])
def test_visible_fractions_are_those_of_every_samples_ray_traced_alone(tmp_path, grid, use_bounds):
    world, surfaces, paths = world_and_surfaces(tmp_path)
    assert surfaces.size > 10 * CHUNK
    want = reference(world, surfaces, paths, 2, grid, use_bounds)
    got = cast_shadow_rays(surfaces, paths, 2, world, grid, use_bounds)
    np.testing.assert_array_equal(got[0], want[0])
    assert got[1:] == want[1:]  # rays, box tests (packets as the kernel makes them), primitive tests
    visible = got[0]
    # the scene has shadows, penumbrae and lit points, for both lights
    for k in range(2):
        if k == 0 and grid == 0:
            assert (visible[:, 0] == 1).all()  # -s 0: the plane light casts no rays
            continue
        assert (visible[:, k] == 0).any() and (visible[:, k] == 1).any()
    if grid >= 3:
        assert ((visible[:, 0] > 0) & (visible[:, 0] < 1)).any()


def test_a_seed_moves_the_plane_lights_samples_and_leaves_point_lights_alone(tmp_path):
    world, surfaces, paths = world_and_surfaces(tmp_path, n=300)
    got = cast_shadow_rays(surfaces, paths, 1, world, 3, True, seed=5)
    want = reference(world, surfaces, paths, 1, 3, True, seed=5)
    np.testing.assert_array_equal(got[0], want[0])
    unseeded = cast_shadow_rays(surfaces, paths, 1, world, 3, True)
    assert (got[0][:, 0] != unseeded[0][:, 0]).any()  # the penumbrae's samples moved
    np.testing.assert_array_equal(got[0][:, 1], unseeded[0][:, 1])  # one ray to the bulb

def test_shadow_rays_skip_the_convex_solid_they_leave_outward_only(tmp_path):
    """A shadow ray leaving a sphere or box outward cannot meet it again, so it is not
    tested (`instances_left`): with the floor and spheres of SCENE, the floor's and
    spheres' own tests are gone. A ray leaving inward still meets it: from inside a
    closed box, under a light outside it, the box's floor sees no light."""
    world, surfaces, paths = world_and_surfaces(tmp_path)
    visible, cast, _, prims = cast_shadow_rays(surfaces, paths, 2, world, 1, True)
    # the same rays, testing every instance: as if every point were on the mesh
    mesh = np.flatnonzero(world.inst_type == MESH)[0]
    every, _, _, prims_every = cast_shadow_rays(
        replace(surfaces, inst=np.full_like(surfaces.inst, mesh)), paths, 2, world, 1, True)
    np.testing.assert_array_equal(visible, every)
    # about one test fewer per ray (two lights: up to a ray per point to each; a ray
    # blocked before it reaches its own instance's leaf saves none)
    on_mesh = (world.inst_type[surfaces.inst] == MESH).sum()
    assert cast >= prims_every - prims > 0.9 * (cast - 2 * on_mesh)
    inside = """
box = gr.cube('box')
box:scale(4, 4, 4)
box:translate(-2, -2, -2)
box:set_material(gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 0))
bulb = gr.light({0, 10, 0}, {1, 1, 1}, {1, 0, 0})
gr.render(box, 'out.png', 8, 8, {0, 0, 0}, {0, -1, 0}, {0, 0, -1}, 30, {0, 0, 0}, {bulb})
"""
    (tmp_path / "inside.lua").write_text(inside)
    world = build_world(load_scene(tmp_path / "inside.lua", echo=lambda *a: None)[0])
    n = 50
    rng = np.random.default_rng(5)
    origin = np.stack([rng.uniform(-1, 1, n), np.zeros(n), rng.uniform(-1, 1, n)], axis=1)
    rays = RayBatch(origin, np.tile([0.0, -1.0, 0.0], (n, 1)), np.full(n, np.inf),
                    np.arange(n, dtype=np.int64), np.ones((n, 3)), np.arange(n), nothing_left(n))
    hits, *_ = intersect_closest(rays, world.geometry, True)
    surfaces = surface_frames(rays, hits, world, False)
    assert surfaces.size == n and not surfaces.entering.any()
    visible, cast, _, prims = cast_shadow_rays(surfaces, np.arange(n), 0, world, 1, True)
    assert cast == n and prims == n and (visible == 0).all()


def test_the_instance_left_is_a_plane_or_a_convex_solid_left_outward():
    kinds = np.array([SPHERE, BOX, MESH, CYLINDER, CONE, TORUS, PLANE, CSG], np.int32)
    inst = np.repeat(np.arange(kinds.size, dtype=np.int32), 2)
    outward = np.tile([True, False], kinds.size)
    left = instances_left(inst, kinds, outward)
    expected = {SPHERE: (0, -1), BOX: (1, -1), MESH: (-1, -1), CYLINDER: (3, -1),
                CONE: (4, -1), TORUS: (-1, -1), PLANE: (6, 6), CSG: (-1, -1)}
    assert left.dtype == np.int32
    assert [tuple(left[2 * i: 2 * i + 2]) for i in range(kinds.size)] == \
        [expected[k] for k in kinds]
