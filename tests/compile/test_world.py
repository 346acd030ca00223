"""Scene graph → World: instancing, bounds, materials, features, the top level."""
import numpy as np

from rtpy.bvh import WIDTH, _empty_slots
from rtpy.compile.world import build_world, transform_bounds
from rtpy.lua.runtime import load_scene

SCENE = """
plain = gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 0)
mirror = gr.rr_material({0, 0, 0}, {1, 1, 1}, 10, REFLECT, REFRACT, 1.5)
root = gr.node('root')
tri = gr.mesh('tri', 'tri.obj')
tri:set_material(plain)
for i = 1, 3 do
  local n = gr.node('copy' .. i)
  n:translate(3 * i, 0, 0)
  n:add_child(tri)
  root:add_child(n)
end
s = gr.nh_sphere('s', {0, 5, 0}, 2)
s:set_material(mirror)
root:add_child(s)
c = gr.cube('c')
c:scale(1, 2, 3)
c:rotate('z', 90)
c:set_material(plain)
root:add_child(c)
gr.render(root, 'out.png', 4, 4, {0, 0, 20}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {LIGHTS})
"""


def world_of(tmp_path, reflect="0", refract="0", lights=""):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    text = SCENE.replace("REFLECT", reflect).replace("REFRACT", refract).replace("LIGHTS", lights)
    (tmp_path / "scene.lua").write_text(text)
    return build_world(load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0])


def test_instanced_mesh_is_packed_once_and_placed_three_times(tmp_path):
    w = world_of(tmp_path)
    assert w.inst_type.shape == (5,)
    meshes = w.inst_mesh[w.inst_mesh >= 0]
    assert meshes.tolist() == [0, 0, 0] and w.meshes.n_triangles == 1
    np.testing.assert_allclose(w.inst_lo[:3, 0], [3, 6, 9], atol=1e-9)


def test_world_bounds_contain_the_transformed_primitive(tmp_path):
    w = world_of(tmp_path)
    sphere = list(w.names).index("s")
    np.testing.assert_allclose(w.inst_lo[sphere], [-2, 3, -2], atol=1e-9)
    np.testing.assert_allclose(w.inst_hi[sphere], [2, 7, 2], atol=1e-9)
    cube = list(w.names).index("c")  # scale (1,2,3) then rotate 90° about z: x ∈ [-2, 0]
    np.testing.assert_allclose(w.inst_lo[cube], [-2, 0, 0], atol=1e-9)
    np.testing.assert_allclose(w.inst_hi[cube], [0, 1, 3], atol=1e-9)
    assert (w.inst_lo[cube] <= [-2, 0, 0]).all() and (w.inst_hi[cube] >= [0, 1, 3]).all()


def test_transform_bounds_never_shrink_an_object():
    rng = np.random.default_rng(3)
    for _ in range(50):
        m = np.eye(4)
        m[:3, :3] = rng.normal(size=(3, 3))
        m[:3, 3] = rng.normal(size=3) * 1e6
        lo, hi = transform_bounds(m, np.zeros(3), np.ones(3))
        corners = np.array([[x, y, z, 1] for x in (0, 1) for y in (0, 1) for z in (0, 1)]) @ m[:3].T
        assert (corners >= lo).all() and (corners <= hi).all()


def test_materials_are_shared_and_features_follow_them(tmp_path):
    w = world_of(tmp_path)
    assert w.mat_kd.shape == (2, 3)
    f = w.features
    assert not (f.has_reflection or f.has_refraction or f.has_area_lights) and f.n_lights == 0
    f = world_of(tmp_path, reflect="0.5").features
    assert f.has_reflection and not f.has_refraction
    f = world_of(tmp_path, refract="0.5",
                 lights="gr.planelight({0,9,0}, {1,9,0}, {0,9,1}, {1,1,1}, {1,0,0})").features
    assert f.has_refraction and f.has_area_lights and f.n_lights == 1


def test_plane_light_is_stored_as_corner_edges_and_centre(tmp_path):
    w = world_of(tmp_path, lights="gr.planelight({0,9,0}, {2,9,0}, {0,9,4}, {1,1,1}, {1,0,0}),"
                                   " gr.light({1,2,3}, {1,1,1}, {1,0,0})")
    assert w.light_is_area.tolist() == [True, False]
    np.testing.assert_allclose(w.light_edge1[0], [2, 0, 0])
    np.testing.assert_allclose(w.light_edge2[0], [0, 0, 4])
    np.testing.assert_allclose(w.light_position, [[1, 9, 2], [1, 2, 3]])


def test_top_level_bvh_covers_every_instance(tmp_path):
    w = world_of(tmp_path)
    assert sorted(w.top.prim_order.tolist()) == list(range(5))
    assert w.top.bounds.shape[1:] == (6, WIDTH)


def test_every_top_level_leaf_holds_one_instance(tmp_path):
    # an instance test costs several box tests: leaves of up to 8 (the SAH's choice for
    # these overlapping spheres) made each ray that entered one try all of them
    # (docs/bvh.md, "The top level")
    lines = ["m = gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 0)", "root = gr.node('root')"]
    for i in range(12):
        lines += [f"s{i} = gr.nh_sphere('s{i}', {{{0.1 * i}, 0, 0}}, 2)", f"s{i}:set_material(m)",
                  f"root:add_child(s{i})"]
    lines.append("gr.render(root, 'out.png', 4, 4, {0, 0, 20}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})")
    (tmp_path / "scene.lua").write_text("\n".join(lines))
    w = build_world(load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0])
    # (an empty slot points at a leaf too)
    leaves = w.top.child[(w.top.child < 0) & ~_empty_slots(w.top.bounds)]
    assert len(leaves) == 12 and ((~leaves) & 15 == 0).all()  # count - 1 in the low 4 bits


def test_a_mesh_of_nested_triangles_too_deep_for_the_sah_renders(tmp_path):
    """1000 triangles sharing a corner, each 0.9 times the last (one OBJ): the SAH chain
    was 46 levels deep and `rtpy render` stopped with "BVH too deep" (bvh.py, "Depth")."""
    from rtpy.render.loop import render
    from rtpy.render.options import RenderOptions
    rng = np.random.default_rng(7)
    lines = []
    for i, (tx, ty) in enumerate(rng.random((1000, 2)).tolist()):
        s = 0.9 ** i
        lines += ["v 0 0 0", f"v {s!r} 0 {s * tx!r}", f"v 0 {s!r} {s * ty!r}"]
    lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(1000)]
    (tmp_path / "chain.obj").write_text("\n".join(lines) + "\n")
    (tmp_path / "scene.lua").write_text("""
root = gr.node('root')
c = gr.mesh('chain', 'chain.obj')
c:set_material(gr.material({1, 0, 0}, {0, 0, 0}, 0))
root:add_child(c)
gr.render(root, 'out.png', 16, 16, {0.25, 0.25, 3}, {0, 0, -1}, {0, 1, 0}, 20, {1, 1, 1}, {})
""")
    job = load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0]
    image, stats = render(job, RenderOptions())
    assert (image[8, 8] == [1.0, 0.0, 0.0]).all()  # the chain's red, lit by the ambient alone
    assert stats.primitive_tests > 0


CSG_SCENE = """
red = gr.material({1, 0, 0}, {0, 0, 0}, 1)
glass = gr.rr_material({0, 0, 0}, {1, 1, 1}, 10, 0.1, 0.9, 1.5)
root = gr.node('root')
a = gr.sphere('a')
a:set_material(red)
b = gr.sphere('b')
b:set_material(red)
b:translate(1.5, 0, 0)
x = gr.csg('x', 'u', a, b)
x:set_material(glass)
root:add_child(x)
gr.render(root, 'out.png', 4, 4, {0, 0, 20}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})
"""


def test_a_csg_solid_is_one_top_level_instance_with_its_primitives_after(tmp_path):
    """The scene's instances come first, under the top-level tree; a union's bounds
    hold both operands; the CSG node's own material, which no face shows here (both
    operands have theirs), calls for no refraction stage."""
    (tmp_path / "scene.lua").write_text(CSG_SCENE)
    world = build_world(load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0])
    assert list(world.inst_type) == [7, 0, 0] and len(world.top.prim_order) == 1
    assert list(world.csg_program) == [1, 2, -1] and list(world.csg_start) == [0, 3]
    assert np.allclose(world.inst_lo[0], [-1, -1, -1], atol=1e-9)
    assert np.allclose(world.inst_hi[0], [2.5, 1, 1], atol=1e-9)
    assert world.inst_material[0] == -1 and world.features.n_csg == 1
    # what the kernels see: the program after the instances' entries, and its length
    assert list(world.geometry[1]) == [3, -1, -1, 1, 2, -1] and world.inst_params[0, 0] == 3
    assert not world.features.has_refraction and not world.features.has_reflection
