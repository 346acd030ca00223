"""Scene graph → World: instancing, bounds, materials, features, the top level."""
import numpy as np
import pytest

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


# -- textures ----------------------------------------------------------------------------------

RENDER = "gr.render(root, 'out.png', 4, 4, {0, 0, 20}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n"


def world_from(tmp_path, body):
    (tmp_path / "scene.lua").write_text("root = gr.node('root')\n" + body + RENDER)
    return build_world(load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0])


def _png(path, pixels):
    from PIL import Image
    Image.fromarray(np.asarray(pixels, np.uint8)).save(path)


def _spheres(*materials):
    return "".join(f"s{i} = gr.sphere('s{i}')\ns{i}:set_material({m})\nroot:add_child(s{i})\n"
                   for i, m in enumerate(materials))


TEXTURE_MATERIALS = """
check = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'w', 2)
wood = gr.woodgrain_texture({0.6, 0.3, 0.1}, {0.3, 0.2, 0.1}, 'l', 0.5)
a = gr.material({1, 1, 1}, {0, 0, 0}, 1)
a:set_texture(check)
b = gr.material({1, 1, 1}, {0, 0, 0}, 1)
b:set_texture(check)
b:set_bump(wood)
c = gr.material({1, 1, 1}, {0, 0, 0}, 1)
d = gr.material({1, 1, 1}, {0, 0, 0}, 1)
d:set_bump(check)
"""


def test_materials_point_at_shared_texture_table_entries_or_minus_one(tmp_path):
    from rtpy.scene.textures import CHECKERBOARD, LOCAL, WOODGRAIN, WORLD
    w = world_from(tmp_path, TEXTURE_MATERIALS + _spheres("a", "b", "c", "d", "a"))
    assert w.inst_material.tolist() == [0, 1, 2, 3, 0]
    assert w.mat_texture.tolist() == [0, 0, -1, -1]
    assert w.mat_bump.tolist() == [-1, 1, -1, 0]
    assert w.mat_texture.dtype == w.mat_bump.dtype == np.int32
    t = w.textures
    assert t.kind.tolist() == [CHECKERBOARD, WOODGRAIN]
    assert t.space.tolist() == [WORLD, LOCAL]
    np.testing.assert_array_equal(t.colour[0], [[1, 0, 0], [0, 0, 1], [0, 0, 0]])
    np.testing.assert_array_equal(t.colour[1], [[0.6, 0.3, 0.1], [0.3, 0.2, 0.1], [0, 0, 0]])
    np.testing.assert_array_equal(t.param, [[2, 0, 0], [0.5, 0, 0]])
    assert t.size.tolist() == [[0, 0], [0, 0]]
    assert w.features.has_textures


def test_marble_texture_table_entry_has_three_colours_stripes_and_octaves(tmp_path):
    from rtpy.scene.textures import MARBLE
    body = ("m = gr.material({1, 1, 1}, {0, 0, 0}, 1)\n"
            "m:set_texture(gr.marble_texture({1, 1, 1}, {0.5, 0.5, 0.5}, {0, 0, 0.25}, 'l', 3, 7, 5))\n")
    t = world_from(tmp_path, body + _spheres("m")).textures
    assert t.kind.tolist() == [MARBLE]
    np.testing.assert_array_equal(t.colour[0], [[1, 1, 1], [0.5, 0.5, 0.5], [0, 0, 0.25]])
    np.testing.assert_array_equal(t.param[0], [3, 7, 5])


def test_scene_without_textures_has_an_empty_texture_table(tmp_path):
    w = world_from(tmp_path, "m = gr.material({1, 1, 1}, {0, 0, 0}, 1)\n" + _spheres("m", "m"))
    assert w.mat_texture.tolist() == [-1] and w.mat_bump.tolist() == [-1]
    assert len(w.textures.kind) == 0 and not w.features.has_textures


def test_a_bump_map_alone_calls_for_the_texture_stage(tmp_path):
    w = world_from(tmp_path, TEXTURE_MATERIALS + _spheres("c", "d"))
    assert w.mat_texture.tolist() == [-1, -1] and w.mat_bump.tolist() == [-1, 0]
    assert w.features.has_textures and len(w.textures.kind) == 1


def test_textured_materials_no_geometry_shows_call_for_no_texture_stage(tmp_path):
    """Textured materials that are never set, set on a node without geometry, or set on
    a CSG node whose operands show their own materials: no texture stage."""
    body = TEXTURE_MATERIALS + ("g = gr.node('g')\ng:set_material(a)\nroot:add_child(g)\n"
                                "p = gr.sphere('p')\np:set_material(c)\nq = gr.cube('q')\n"
                                "q:set_material(c)\nx = gr.csg('x', 'u', p, q)\nx:set_material(b)\n"
                                "root:add_child(x)\n" + _spheres("c"))
    w = world_from(tmp_path, body)
    assert w.mat_texture.tolist() == [-1] and w.mat_bump.tolist() == [-1]
    assert not w.features.has_textures and len(w.textures.kind) == 0


def test_a_csg_operands_texture_calls_for_the_texture_stage(tmp_path):
    csg = ("p = gr.sphere('p')\np:set_material(a)\nq = gr.cube('q')\n"
           "x = gr.csg('x', '{op}', q, p)\nx:set_material(c)\nroot:add_child(x)\n")
    w = world_from(tmp_path, TEXTURE_MATERIALS + csg.format(op="u"))
    assert w.inst_material.tolist() == [-1, 0, 1]  # q shows the CSG node's c, p its own a
    assert w.mat_texture.tolist() == [-1, 0] and w.features.has_textures
    # in q minus p, p's faces show q's material (c): a's texture shows nowhere
    w = world_from(tmp_path, TEXTURE_MATERIALS + csg.format(op="d"))
    assert w.inst_material.tolist() == [-1, 0, 0]
    assert w.mat_texture.tolist() == [-1] and not w.features.has_textures


def test_bitmap_pixels_in_the_texture_table_are_the_png_values_top_row_first(tmp_path):
    from rtpy.scene.textures import BITMAP, LOCAL
    top, bottom = [[255, 0, 0], [0, 128, 0], [0, 0, 51]], [[10, 20, 30], [255, 255, 255], [0, 0, 0]]
    _png(tmp_path / "wide.png", [top, bottom])
    _png(tmp_path / "tall.png", [[[1, 2, 3]], [[4, 5, 6]]])
    body = ("wide = gr.bitmap_texture('wide.png')\ntall = gr.bitmap_texture('tall.png')\n"
            "m = gr.material({1, 1, 1}, {0, 0, 0}, 1)\nm:set_texture(wide)\nm:set_bump(tall)\n"
            "n = gr.material({1, 1, 1}, {0, 0, 0}, 1)\nn:set_texture(gr.bitmap_texture('wide.png'))\n"
            + _spheres("m", "n"))
    w = world_from(tmp_path, body)
    assert w.mat_texture.tolist() == [0, 0] and w.mat_bump.tolist() == [1, -1]
    t = w.textures
    assert t.kind.tolist() == [BITMAP, BITMAP] and t.space.tolist() == [LOCAL, LOCAL]
    assert t.size.tolist() == [[3, 2], [1, 2]]  # (width, height)
    o = t.pixel_offset
    assert t.pixels.dtype == np.uint8 and len(t.pixels) >= o[1] + 2
    np.testing.assert_array_equal(t.pixels[o[0]:o[0] + 6], np.array(top + bottom))
    np.testing.assert_array_equal(t.pixels[o[1]:o[1] + 2], [[1, 2, 3], [4, 5, 6]])
    assert o[1] >= o[0] + 6 or o[1] + 2 <= o[0]  # the two images do not overlap


def test_local_texture_frame_is_the_inverse_of_the_geometry_nodes_matrix(tmp_path):
    """(Made only when the scene has a texture: an inverse per instance costs large
    scenes without any.)"""
    body = ("s = gr.nh_sphere('s', {1, 2, 3}, 2)\ns:translate(0, 0, 4)\ns:scale(2, 1, 1)\n"
            "m = gr.material({1, 1, 1}, {0, 0, 0}, 1)\n"
            "m:set_texture(gr.checkerboard_texture({1, 1, 1}, {0, 0, 0}, 'l', 1))\n"
            "s:set_material(m)\nroot:add_child(s)\n")
    w = world_from(tmp_path, body)
    node = np.array([[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 4], [0, 0, 0, 1.0]])  # T·S either era
    np.testing.assert_allclose(w.local_from_world[0], np.linalg.inv(node)[:3], atol=1e-12)
    np.testing.assert_allclose(w.world_from_object[0, :, :3], np.diag([4, 2, 2]), atol=1e-12)


# -- texture coordinates of meshes ---------------------------------------------------------

FULLMESH = ("m = gr.fullmesh('fm', {generate}, {{{{0, 0, 0}}, {{2, 0, 0}}, {{2, 1, 0}}, {{0, 1, 0}}, "
            "{{1, 1, 2}}}}, {{{{0, 0}}, {{1, 0}}, {{1, 1}}, {{0, 1}}, {{0.5, 0.25}}}}, "
            "{{{{0, 0, 2}}, {{0, 3, 4}}, {{1, 0, 0}}}}, {{{{0, 1, 2, 3}}, {{3, 2, 4}}}}, "
            "{{{{4, 3, 2, 1}}, {{0, 1, 2}}}}, {{{{0, 1, 0, 1}}, {{2, 2, 1}}}})\n"
            "root:add_child(m)\n")


def test_fullmesh_uvs_reach_corner_uvs_per_triangle_corner(tmp_path):
    w = world_from(tmp_path, FULLMESH.format(generate="false"))
    mt = w.meshes
    assert mt.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [3, 2, 4]]
    assert mt.corner_uvs.shape == (3, 3, 2) and mt.corner_uvs.dtype == np.float64
    np.testing.assert_array_equal(mt.corner_uvs, [[[0.5, 0.25], [0, 1], [1, 1]],   # quad, fan
                                                  [[0.5, 0.25], [1, 1], [1, 0]],
                                                  [[0, 0], [1, 0], [1, 1]]])


def test_fullmesh_normals_reach_corner_normals_normalised(tmp_path):
    w = world_from(tmp_path, FULLMESH.format(generate="false"))
    n0, n1, n2 = [0, 0, 1], [0, 0.6, 0.8], [1, 0, 0]
    np.testing.assert_allclose(w.meshes.corner_normals, [[n0, n1, n0], [n0, n0, n1], [n2, n2, n1]],
                               atol=1e-15)


def test_fullmesh_generate_normals_averages_the_faces_by_area(tmp_path):
    """Even with normals given: each face around a vertex weighs in by its area (the sum
    of its fan's edge cross products), once: vertices 2 and 3 are corners of the quad
    (area 2, +z) and of the triangle (3, 2, 4) (area 2, -y), whatever the fan (vertex 3
    is in only one of the quad's triangles)."""
    w = world_from(tmp_path, FULLMESH.format(generate="true"))
    v = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0], [1, 1, 2]], float)
    cross = np.cross(v[2] - v[3], v[4] - v[3])
    np.testing.assert_allclose(cross, [0, -4, 0])
    unit = lambda x: np.array(x, float) / np.linalg.norm(x)
    z, n2, n3, n4 = [0, 0, 1], unit([0, -4, 4]), unit([0, -4, 4]), [0, -1, 0]
    np.testing.assert_allclose(w.meshes.corner_normals, [[z, z, n2], [z, n2, n3],
                                                         [n3, n2, n4]], atol=1e-12)
    np.testing.assert_allclose(w.meshes.corner_uvs[2], [[0, 0], [1, 0], [1, 1]])  # uvs kept


def test_meshes_without_uvs_get_zero_corner_uvs_after_those_with(tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.25 0.5\nvt 1 0.75\n"
                                      "f 1/2 2/1 3/2\n")
    (tmp_path / "plain.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    body = ("a = gr.mesh('a', 'plain.obj')\nroot:add_child(a)\n"
            "b = gr.mesh('b', 'tri.obj')\nroot:add_child(b)\n"
            "c = gr.mesh('c', {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}, {{0, 1, 3, 2}})\n"
            "root:add_child(c)\n")
    mt = world_from(tmp_path, body).meshes
    assert mt.tri_offset.tolist() == [0, 1, 2, 4]
    np.testing.assert_array_equal(mt.corner_uvs, [[[0, 0]] * 3,
                                                  [[1, 0.75], [0.25, 0.5], [1, 0.75]],
                                                  [[0, 0]] * 3, [[0, 0]] * 3])


@pytest.mark.parametrize("source", ["lua tables", "obj file"])
@pytest.mark.parametrize("start", range(5))
def test_averaged_normals_weigh_each_polygon_once_whatever_corner_its_fan_starts_at(
        tmp_path, start, source):
    """A non-planar pentagon and a triangle sharing an edge (gr.mesh tables, or an OBJ
    file): each vertex's normal is the sum of the area vectors (Newell) of the faces it
    is a corner of, normalised, however the pentagon's list is rotated (which moves its
    fan)."""
    v = np.array([[0, 0, 0], [2, 0, 0.3], [3, 1.5, 0], [1, 2.5, -0.2], [-0.5, 1.2, 0.1],
                  [1.5, -1.5, 1.0]])
    pentagon = [0, 1, 2, 3, 4]
    pentagon = pentagon[start:] + pentagon[:start]
    faces = [pentagon, [1, 0, 5]]
    if source == "obj file":
        (tmp_path / "m.obj").write_text("".join(f"v {p[0]} {p[1]} {p[2]}\n" for p in v)
                                        + "".join("f " + " ".join(str(i + 1) for i in f) + "\n"
                                                  for f in faces))
        w = world_from(tmp_path, "m = gr.mesh('m', 'm.obj')\nroot:add_child(m)\n")
    else:
        lua = ", ".join("{" + ", ".join(map(str, p)) + "}" for p in v)
        lua_faces = ", ".join("{" + ", ".join(map(str, f)) + "}" for f in faces)
        w = world_from(tmp_path, f"m = gr.mesh('m', {{{lua}}}, {{{lua_faces}}})\nroot:add_child(m)\n")

    def newell(face):
        p = v[face]
        return 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)

    expected = np.zeros_like(v)
    for face in faces:
        expected[face] += newell(face)
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    mt = w.meshes
    for t, corners in enumerate(mt.triangles):
        np.testing.assert_allclose(mt.corner_normals[t], expected[corners], atol=1e-12)
