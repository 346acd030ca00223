"""The renderer's intersection stages: the top-level BVH walk against -n (every instance)."""
import numpy as np
from hypothesis import given, settings, strategies as st

from rtpy.compile.world import build_world
from rtpy.lua.runtime import load_scene
from rtpy.render.intersect import intersect_any, intersect_closest
from rtpy.render.records import RayBatch

TETRA = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
SHAPES = ["gr.sphere('s{i}')", "gr.cube('c{i}')", "gr.mesh('m{i}', 'tetra.obj')",
          "gr.cylinder('y{i}', 1, 0.5, 2)", "gr.cone('k{i}')", "gr.torus('t{i}', 0.3, 1)",
          "gr.nh_box('b{i}', {{0, 0, 0}}, 1)", "gr.nh_sphere('n{i}', {{0, 0, 0}}, 1)"]


def random_world(tmp_path, rng, n):
    """n instances of every kind of primitive, scattered, scaled and turned at random
    (some overlapping, some nested), so the top-level tree has several levels."""
    lines = ["plain = gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 0)", "root = gr.node('root')"]
    for i in range(n):
        x, y, z = rng.uniform(-6, 6, 3)
        sx, sy, sz = rng.uniform(0.3, 2.5, 3)
        axis = "xyz"[rng.integers(3)]
        lines += [f"local p{i} = gr.node('p{i}')",
                  f"p{i}:translate({x:.6f}, {y:.6f}, {z:.6f})",
                  f"p{i}:rotate('{axis}', {rng.uniform(0, 360):.3f})",
                  f"p{i}:scale({sx:.6f}, {sy:.6f}, {sz:.6f})",
                  f"local g{i} = " + SHAPES[i % len(SHAPES)].format(i=i),
                  f"g{i}:set_material(plain)", f"p{i}:add_child(g{i})", f"root:add_child(p{i})"]
    lines.append("gr.render(root, 'out.png', 4, 4, {0, 0, 30}, {0, 0, -1}, {0, 1, 0}, 50,"
                 " {0, 0, 0}, {gr.light({0, 20, 0}, {1, 1, 1}, {1, 0, 0})})")
    (tmp_path / "tetra.obj").write_text(TETRA)
    (tmp_path / "scene.lua").write_text("\n".join(lines))
    return build_world(load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0])


def random_rays(rng, n):
    """Rays from all around and from inside the cloud, aimed into it, some along the
    axes (zero direction components, which the slab test must survive)."""
    origin = rng.uniform(-15, 15, (n, 3))
    direction = rng.uniform(-6, 6, (n, 3)) - origin
    direction[: n // 8, :] *= rng.integers(0, 2, (n // 8, 3))  # zero components
    direction[: n // 8, 0] += (direction[: n // 8] == 0).all(axis=1)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    t_max = np.where(rng.random(n) < 0.5, np.inf, rng.uniform(1, 30, n))
    z = np.zeros(n, np.int64)
    return RayBatch(origin, direction, t_max, z, np.ones((n, 3)), z)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_top_level_walk_finds_the_hits_of_every_instance_tried_in_turn(tmp_path_factory, seed):
    rng = np.random.default_rng(seed)
    world = random_world(tmp_path_factory.mktemp("w"), rng, 40)
    rays = random_rays(rng, 1500)
    walk, boxes, _ = intersect_closest(rays, world.geometry, True)
    every, boxes_n, _ = intersect_closest(rays, world.geometry, False)
    np.testing.assert_array_equal(walk.t, every.t)
    np.testing.assert_array_equal(walk.inst, every.inst)
    assert 0.05 < np.isfinite(walk.t).mean() < 0.95  # the rays meet and miss things
    assert boxes > 0 and boxes_n == 0  # -n: no tree at either level
    # any hit: blocked before t_max exactly when there is a closest hit
    blocked, _, _ = intersect_any(rays, world.geometry, True)
    np.testing.assert_array_equal(blocked, np.isfinite(walk.t))
    blocked_n, _, _ = intersect_any(rays, world.geometry, False)
    np.testing.assert_array_equal(blocked_n, blocked)
