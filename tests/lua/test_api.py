"""The gr functions and node methods: what each call puts into the render job."""
import math
import os

import numpy as np
import pytest

from rtpy.compile.flatten import DEFAULT_MATERIAL
from rtpy.scene import transforms as tf
from rtpy.scene.nodes import BOX, CSG, MESH, SPHERE

from ..conftest import MODERN, OLD, needs_corpus, run_scene, scene_error, write_scene

CAMERA = "{0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0.1, 0.2, 0.3}, {}"


def job_of(tmp_path, body, root="root", camera=CAMERA, **kw):
    """Run `body`, then gr.render(root, ...); the single job."""
    text = body + f"gr.render({root}, 'out.png', 8, 8, {camera})\n"
    jobs, _ = run_scene(tmp_path, text, render=False, **kw)
    assert len(jobs) == 1
    return jobs[0]


def instances(tmp_path, body, **kw):
    return job_of(tmp_path, "root = gr.node('root')\n" + body, **kw).instances


def error(tmp_path, body):
    message = scene_error(tmp_path, body)
    prefix = f"{tmp_path / 'scene.lua'}:"
    assert message.startswith(prefix), message
    return message[len(prefix):]


# -- nodes and primitives ------------------------------------------------------------------

def test_transform_nodes_have_no_primitive(tmp_path):
    assert instances(tmp_path, "n = gr.node('n')\nj = gr.joint('j', {-10, 0, 10}, {0, 0, 0})\n"
                               "root:add_child(n)\nn:add_child(j)\n") == ()


def test_sphere_and_cube_are_unit_primitives(tmp_path):
    (s, c) = instances(tmp_path, "s = gr.sphere('ball')\nc = gr.cube('box')\n"
                                 "root:add_child(s)\nroot:add_child(c)\n")
    assert (s.name, s.primitive, c.name, c.primitive) == ("ball", SPHERE, "box", BOX)
    np.testing.assert_array_equal(s.world_from_object, np.eye(4))
    np.testing.assert_array_equal(c.world_from_object, np.eye(4))
    assert s.mesh is None and c.mesh is None


def test_nh_sphere_matrix_is_centre_and_radius(tmp_path):
    (s,) = instances(tmp_path, "root:add_child(gr.nh_sphere('s', {1, -2, 3}, 2.5))\n")
    assert (s.name, s.primitive) == ("s", SPHERE)
    np.testing.assert_allclose(s.world_from_object, tf.translation(1, -2, 3) @ tf.scaling(2.5, 2.5, 2.5))


def test_nh_box_matrix_is_corner_and_size(tmp_path):
    (b,) = instances(tmp_path, "root:add_child(gr.nh_box('b', {-1, 0, 2}, 3))\n")
    assert (b.name, b.primitive) == ("b", BOX)
    m = b.world_from_object
    np.testing.assert_allclose(m @ [0, 0, 0, 1], [-1, 0, 2, 1])  # corner
    np.testing.assert_allclose(m @ [1, 1, 1, 1], [2, 3, 5, 1])   # corner + size


def test_nh_primitive_transforms_apply_after_its_own_placement(tmp_path):
    (s,) = instances(tmp_path, "s = gr.nh_sphere('s', {1, 0, 0}, 1)\ns:translate(0, 5, 0)\n"
                               "root:add_child(s)\n")
    np.testing.assert_allclose(s.world_from_object[:3, 3], [1, 5, 0])


def test_joint_ranges_must_be_triples(tmp_path):
    assert error(tmp_path, "j = gr.joint('j', {0, 1}, {0, 0, 0})\n") == (
        "1: gr.joint: argument 2 (x_range {min, init, max}) must have exactly 3 numbers, got 2")


def test_node_name_must_be_a_string(tmp_path):
    assert error(tmp_path, "n = gr.node(42)\n") == (
        "1: gr.node: argument 1 (name) must be a string, got 42")


def test_vector_must_have_three_numbers(tmp_path):
    assert error(tmp_path, "s = gr.nh_sphere('s', {0, 0, 0, 0}, 1)\n") == (
        "1: gr.nh_sphere: argument 2 (centre) must have exactly 3 numbers, got 4")
    assert error(tmp_path, "s = gr.nh_sphere('s', {0, 'a', 0}, 1)\n") == (
        "1: gr.nh_sphere: argument 2 (centre)[2] must be a number, got the string 'a'")
    assert error(tmp_path, "s = gr.nh_sphere('s', 5, 1)\n") == (
        "1: gr.nh_sphere: argument 2 (centre) must be a table of 3 numbers {x, y, z}, got 5")


def test_infinite_radius_is_refused(tmp_path):
    assert error(tmp_path, "s = gr.nh_sphere('s', {0, 0, 0}, 1/0)\n") == (
        "1: gr.nh_sphere: argument 3 (radius) is infinite")


# -- materials and lights --------------------------------------------------------------------

def test_material_values(tmp_path):
    (s,) = instances(tmp_path, "m = gr.material({0.1, 0.2, 0.3}, {0.4, 0.5, 0.6}, 25)\n"
                               "s = gr.sphere('s')\ns:set_material(m)\nroot:add_child(s)\n")
    assert (s.material.kd, s.material.ks, s.material.shininess) == ((0.1, 0.2, 0.3), (0.4, 0.5, 0.6), 25.0)


def test_negative_shininess_is_refused(tmp_path):
    assert error(tmp_path, "m = gr.material({1, 1, 1}, {1, 1, 1}, -3)\n") == (
        "1: gr.material: argument 3 (shininess) must not be negative, got -3")


def test_material_is_inherited_from_the_nearest_ancestor(tmp_path):
    body = ("a = gr.material({1, 0, 0}, {0, 0, 0}, 1)\nb = gr.material({0, 1, 0}, {0, 0, 0}, 1)\n"
            "g = gr.node('g')\ng:set_material(a)\nroot:add_child(g)\n"
            "s1 = gr.sphere('s1')\ng:add_child(s1)\n"
            "s2 = gr.sphere('s2')\ns2:set_material(b)\ng:add_child(s2)\n"
            "s3 = gr.sphere('s3')\nroot:add_child(s3)\n")
    s1, s2, s3 = instances(tmp_path, body)
    assert s1.material.kd == (1, 0, 0)
    assert s2.material.kd == (0, 1, 0)
    assert s3.material is DEFAULT_MATERIAL


def test_light_values(tmp_path):
    job = job_of(tmp_path, "root = gr.node('root')\nl = gr.light({1, 2, 3}, {0.9, 0.8, 0.7}, {1, 0.5, 0.25})\n",
                 camera="{0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {l, l}")
    assert len(job.lights) == 2
    light = job.lights[0]
    assert (light.position, light.colour, light.falloff) == ((1, 2, 3), (0.9, 0.8, 0.7), (1, 0.5, 0.25))


def test_light_falloff_all_zero_is_refused(tmp_path):
    message = error(tmp_path, "l = gr.light({0, 0, 0}, {1, 1, 1}, {0, 0, 0})\n")
    assert message.startswith("1: gr.light: argument 3 (falloff")
    assert "must be non-negative and not all zero" in message


# -- gr.render -------------------------------------------------------------------------------

def test_render_snapshot(tmp_path):
    body = "root = gr.node('root')\nl = gr.light({0, 5, 0}, {1, 1, 1}, {1, 0, 0})\n"
    text = body + ("gr.render(root, 'pic.png', 64, 32, {1, 2, 30}, {0, 0, -10}, {0, 1, 1}, 60,"
                   " {0.1, 0.2, 0.3}, {l})\n")
    (job,), _ = run_scene(tmp_path, text, render=False)
    assert (job.output, job.width, job.height) == ("pic.png", 64, 32)
    assert job.ambient == (0.1, 0.2, 0.3)
    assert len(job.lights) == 1 and job.lights[0].position == (0, 5, 0)
    cam = job.camera
    np.testing.assert_allclose(cam.eye, [1, 2, 30])
    np.testing.assert_allclose(cam.forward, [0, 0, -1])  # view is a direction, normalised
    np.testing.assert_allclose(cam.up, [0, 1, 0], atol=1e-15)  # up made orthogonal to view
    np.testing.assert_allclose(cam.right, [1, 0, 0], atol=1e-15)
    frame = np.array([cam.forward, cam.right, cam.up])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(np.array([cam.right, cam.up, -cam.forward])) == pytest.approx(1)
    assert cam.tan_half_fov == pytest.approx(math.tan(math.radians(30)))


def test_render_oblique_camera_is_orthonormal(tmp_path):
    job = job_of(tmp_path, "root = gr.node('root')\n",
                 camera="{0, 2, 30}, {0.3, -0.2, -1}, {0.1, 1, 0.2}, 50, {0, 0, 0}, {}")
    cam = job.camera
    frame = np.array([cam.forward, cam.right, cam.up])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(cam.forward, np.array([0.3, -0.2, -1]) / np.linalg.norm([0.3, -0.2, -1]))
    assert cam.up @ [0.1, 1, 0.2] > 0


def test_render_up_parallel_to_view_is_refused(tmp_path):
    text = "gr.render(gr.node('r'), 'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 0, 2}, 50, {0, 0, 0}, {})\n"
    assert error(tmp_path, text) == "1: gr.render: argument 7 (up) is parallel to the view direction"


def test_root_render_method_names_its_own_argument_positions(tmp_path):
    """root:render has no root argument, so view is its argument 5."""
    text = "gr.node('r'):render('o.png', 8, 8, {0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 50, {0, 0, 0}, {})\n"
    assert error(tmp_path, text) == "1: node 'r':render: argument 5 (view) has zero length"


@pytest.mark.parametrize("view", ["{0, 1e308, -1e308}", "{0, 0, -1e-320}"])
def test_render_view_directions_near_the_ends_of_the_doubles(tmp_path, view):
    """A direction is a direction however long: each vector is divided by its largest
    coordinate before its norm, which overflowed (a wrong 'parallel' error) or
    underflowed ('zero length')."""
    job = job_of(tmp_path, "root = gr.node('root')\n",
                 camera=f"{{0, 0, 5}}, {view}, {{0, 1, 0}}, 50, {{0, 0, 0}}, {{}}")
    expected = np.array([0, 1, -1]) / math.sqrt(2) if "308" in view else np.array([0, 0, -1])
    np.testing.assert_allclose(job.camera.forward, expected, atol=1e-15)


@pytest.mark.parametrize("body, said", [
    ("m = gr.rr_material({0, 0, 0}, {1, 1, 1}, 10, 0, 1, 1e300)\n",
     "1: gr.rr_material: argument 6 (ior) must be from 0.001 to 1000, got 1e+300"),
    ("m = gr.rr_material({0, 0, 0}, {1, 1, 1}, 10, 0, 1, 1e-4)\n",
     "1: gr.rr_material: argument 6 (ior) must be from 0.001 to 1000, got 0.0001"),
    ("l = gr.planelight({0, 5, 0}, {1e308, 5, 0}, {0, 5, 1e308}, {1, 1, 1}, {1, 0, 0})\n",
     "1: gr.planelight: p1, p2 and p3 are too far apart: the light's area overflows"),
    ("l = gr.planelight({0, 5, 0}, {1, 5, 0}, {2, 5, 0}, {1, 1, 1}, {1, 0, 0})\n",
     "1: gr.planelight: p1, p2 and p3 must span a parallelogram (they are collinear)"),
    ("l = gr.planelight({0, 0, 0}, {1e-160, 0, 0}, {0, 1e-160, 0}, {1, 1, 1}, {1, 0, 0})\n",
     "1: gr.planelight: p1, p2 and p3 are too close together: the light's area underflows to 0"),
    ("root = gr.node('root')\ns = gr.nh_sphere('s', {0, 0, 0}, 1)\nroot:add_child(s)\n"
     "s:scale(1e200, 1e200, 1e200)\ns:scale(1e200, 1e200, 1e200)\n"
     "gr.render(root, 'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n",
     "6: gr.render: node 's': its transforms overflow (a matrix entry beyond ±1.8e308)"),
    ("root = gr.node('root')\ns = gr.nh_sphere('s', {0, 0, 0}, 1)\nroot:add_child(s)\n"
     "s:scale(1e-200, 1e-200, 1e-200)\ns:scale(1e-200, 1e-200, 1e-200)\n"
     "gr.render(root, 'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n",
     "6: gr.render: node 's': its transforms cannot be undone (a scale that underflows to "
     "0, or whose inverse overflows)"),
])
def test_values_that_overflow_the_doubles_are_refused(tmp_path, body, said):
    """Each of these was taken: numpy warned on stderr, and the picture lost the
    sphere, or had NaN pixels (an ior of 1e300), or the light (the scale that
    underflows: "LinAlgError: Singular matrix" when the render began)."""
    with np.errstate(all="raise"):  # (and no numpy warning on the way)
        assert error(tmp_path, body) == said


def test_a_tiny_scale_that_can_be_undone_is_kept(tmp_path):
    """1e-200 once has an inverse of 1e200 (its determinant, 1e-600, underflows: the
    check is the inverse itself, not the determinant)."""
    inst, = instances(tmp_path, "s = gr.nh_sphere('s', {0, 0, 0}, 1)\nroot:add_child(s)\n"
                                "s:scale(1e-200, 1e-200, 1e-200)\n")
    assert inst.world_from_object[0, 0] == 1e-200


def test_render_file_name_with_a_nul_is_refused(tmp_path):
    text = "gr.render(gr.node('r'), 'a\\0b.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n"
    assert error(tmp_path, text) == (
        "1: gr.render: argument 2 (file) holds a NUL character, which no file name may")


@pytest.mark.parametrize("fov", ["0", "180", "-5"])
def test_render_fov_out_of_range_is_refused(tmp_path, fov):
    text = f"gr.render(gr.node('r'), 'o.png', 8, 8, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, {fov}, {{0, 0, 0}}, {{}})\n"
    assert error(tmp_path, text) == (
        f"1: gr.render: argument 8 (fov) must be between 0 and 180 degrees, got {fov}")


def test_render_size_must_be_whole(tmp_path):
    text = "gr.render(gr.node('r'), 'o.png', 8.5, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n"
    assert error(tmp_path, text) == (
        "1: gr.render: argument 3 (width) must be a whole number from 1 to 16384, got 8.5")


def test_render_root_must_be_a_node(tmp_path):
    text = "gr.render({}, 'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n"
    assert error(tmp_path, text) == "1: gr.render: argument 1 (root) must be a node, got a table"


def test_render_with_missing_arguments(tmp_path):
    assert error(tmp_path, "gr.render(gr.node('r'), 'o.png', 8, 8)\n") == (
        "1: gr.render: expects 10 arguments (root, file, width, height, eye, view, up, fov, "
        "ambient, lights), got 4")


def test_node_render_equals_gr_render(tmp_path):
    body = "root = gr.node('root')\nroot:translate(1, 2, 3)\nroot:add_child(gr.nh_sphere('s', {0, 0, 0}, 2))\n"
    call = "'x.png', 16, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 40, {0.1, 0.1, 0.1}, {}"
    jobs, _ = run_scene(tmp_path, body + f"gr.render(root, {call})\nroot:render({call})\n", render=False)
    a, b = jobs
    assert (a.output, a.width, a.height, a.ambient, a.era) == (b.output, b.width, b.height, b.ambient, b.era)
    for field in ("eye", "forward", "right", "up"):
        np.testing.assert_array_equal(getattr(a.camera, field), getattr(b.camera, field))
    assert a.camera.tan_half_fov == b.camera.tan_half_fov
    assert len(a.instances) == len(b.instances) == 1
    np.testing.assert_array_equal(a.instances[0].world_from_object, b.instances[0].world_from_object)


def test_node_render_argument_errors_count_from_file(tmp_path):
    text = "r = gr.node('r')\nr:render('o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 'wide', {0, 0, 0}, {})\n"
    assert error(tmp_path, text) == (
        "2: node 'r':render: argument 7 (fov) must be a number, got the string 'wide'")


def test_each_render_call_snapshots_the_transforms_at_that_time(tmp_path):
    text = ("root = gr.node('root')\ns = gr.sphere('s')\nroot:add_child(s)\n"
            "for i = 1, 3 do\n  s:translate(1, 0, 0)\n"
            "  gr.render(root, 'frame' .. i .. '.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n"
            "end\n")
    jobs, _ = run_scene(tmp_path, text, render=False)
    assert [j.output for j in jobs] == ["frame1.png", "frame2.png", "frame3.png"]
    assert [j.instances[0].world_from_object[0, 3] for j in jobs] == [1.0, 2.0, 3.0]


def test_each_render_call_snapshots_the_graph_at_that_time(tmp_path):
    text = ("root = gr.node('root')\n"
            "gr.render(root, 'a.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n"
            "root:add_child(gr.sphere('s'))\n"
            "gr.render(root, 'b.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {})\n")
    jobs, _ = run_scene(tmp_path, text, render=False)
    assert [len(j.instances) for j in jobs] == [0, 1]


# -- node methods ----------------------------------------------------------------------------

def test_rotate_axis_in_either_case(tmp_path):
    (a, b) = instances(tmp_path, "a = gr.sphere('a')\na:rotate('X', 30)\nroot:add_child(a)\n"
                                 "b = gr.sphere('b')\nb:rotate('x', 30)\nroot:add_child(b)\n")
    np.testing.assert_array_equal(a.world_from_object, b.world_from_object)
    np.testing.assert_allclose(a.world_from_object, tf.rotation("x", 30))


def test_rotate_is_right_handed(tmp_path):
    (s,) = instances(tmp_path, "s = gr.sphere('s')\ns:rotate('z', 90)\nroot:add_child(s)\n")
    np.testing.assert_allclose(s.world_from_object @ [1, 0, 0, 0], [0, 1, 0, 0], atol=1e-15)


def test_scale_by_zero_is_refused(tmp_path):
    assert error(tmp_path, "n = gr.node('n')\nn:scale(1, 0, 1)\n") == (
        "2: node 'n':scale: a scale factor of 0 flattens the node to nothing")


def test_translate_needs_three_numbers(tmp_path):
    assert error(tmp_path, "n = gr.node('n')\nn:translate(1, 2)\n") == (
        "2: node 'n':translate: expects 3 arguments (x, y, z), got 2")
    assert error(tmp_path, "n = gr.node('n')\nn:translate(1, 2, 'z')\n") == (
        "2: node 'n':translate: argument 3 (z) must be a number, got the string 'z'")


def test_add_child_needs_a_node(tmp_path):
    assert error(tmp_path, "n = gr.node('n')\nn:add_child(gr.material({1, 1, 1}, {0, 0, 0}, 1))\n") == (
        "2: node 'n':add_child: argument 1 (child) must be a node, got a Material")


def test_instancing_gives_one_instance_per_path(tmp_path):
    body = ("shared = gr.sphere('shared')\n"
            "for i = 1, 3 do\n  local p = gr.node('p' .. i)\n  p:translate(i, 0, 0)\n"
            "  p:add_child(shared)\n  root:add_child(p)\nend\n")
    insts = instances(tmp_path, body)
    assert [i.name for i in insts] == ["shared"] * 3
    assert [i.world_from_object[0, 3] for i in insts] == [1.0, 2.0, 3.0]


@needs_corpus
@pytest.mark.parametrize("folder", [OLD, MODERN], ids=["2005", "2015"])
def test_corpus_instance_scene_has_six_arches(folder):
    from rtpy.lua.runtime import load_scene
    (job,) = load_scene(folder / "instance.lua", echo=lambda *a: None)
    names = [i.name for i in job.instances]
    # the floor, the sphere, and 6 instanced arches of 2 pillars and a sphere each
    assert len(names) == 20
    assert sorted(set(names)) == ["p1", "p2", "plane", "s", "sphere"]
    assert (names.count("p1"), names.count("p2"), names.count("s")) == (6, 6, 6)
    pillars = np.array([i.world_from_object[:3, 3] for i in job.instances if i.name == "p1"])
    assert len(np.unique(pillars.round(9), axis=0)) == 6  # six different places


# -- gr.mesh ---------------------------------------------------------------------------------

def test_mesh_from_lua_tables_triangulates_polygons(tmp_path):
    body = ("m = gr.mesh('m', {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {-1, 0.5, 0}},"
            " {{0, 1, 2, 3}, {0, 1, 2, 3, 4}, {4, 2, 0}})\nroot:add_child(m)\n")
    (m,) = instances(tmp_path, body)
    assert (m.name, m.primitive) == ("m", MESH)
    np.testing.assert_array_equal(m.mesh.vertices[4], [-1, 0.5, 0])
    assert m.mesh.triangles.tolist() == [[0, 1, 2], [0, 2, 3],                # quad: 2
                                         [0, 1, 2], [0, 2, 3], [0, 3, 4],     # pentagon: 3
                                         [4, 2, 0]]                           # triangle: 1
    assert m.mesh.triangles.dtype == np.int32


def test_mesh_face_index_out_of_range_names_the_argument(tmp_path):
    message = error(tmp_path, "m = gr.mesh('m', {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 1, 3}})\n")
    assert message == "1: gr.mesh: argument 3 (faces)[2][3] must be a whole number from 0 to 2, got 3"


def test_mesh_face_index_is_zero_based(tmp_path):
    message = error(tmp_path, "m = gr.mesh('m', {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{-1, 0, 1}})\n")
    assert message == "1: gr.mesh: argument 3 (faces)[1][1] must be a whole number from 0 to 2, got -1"


def test_mesh_face_with_two_vertices_is_refused(tmp_path):
    message = error(tmp_path, "m = gr.mesh('m', {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1}})\n")
    assert message == "1: gr.mesh: argument 3 (faces)[1] must have at least 3 vertex indices, got 2"


def test_mesh_of_no_vertices_says_so(tmp_path):
    """(Before: "... must be a whole number from 0 to -1, got 0".)"""
    message = error(tmp_path, "m = gr.mesh('m', {}, {{0, 1, 2}})\n")
    assert message == "1: gr.mesh: argument 2 (vertices) is empty"


def test_mesh_vertex_must_be_three_numbers(tmp_path):
    message = error(tmp_path, "m = gr.mesh('m', {{0, 0, 0}, {1, 0}, {0, 1, 0}}, {{0, 1, 2}})\n")
    assert message == "1: gr.mesh: argument 2 (vertices)[2] must have exactly 3 numbers, got 2"


def test_mesh_wrong_argument_count(tmp_path):
    assert error(tmp_path, "m = gr.mesh('m')\n") == (
        "1: gr.mesh: expects (name, 'file.obj') or (name, vertices, faces), got 1 arguments")


def test_mesh_from_obj_file(tmp_path):
    write_scene(tmp_path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "quad.obj")
    (m,) = instances(tmp_path, "m = gr.mesh('q', 'quad.obj')\nroot:add_child(m)\n")
    assert (m.name, m.primitive) == ("q", MESH)
    assert m.mesh.vertices.shape == (4, 3)
    assert m.mesh.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]


def test_mesh_malformed_obj_names_file_and_line(tmp_path):
    write_scene(tmp_path, "v 0 0 0\nv 1 0 0\nv 1 x 0\nf 1 2 3\n", "bad.obj")
    message = error(tmp_path, "\nm = gr.mesh('q', 'bad.obj')\n")
    assert message.startswith(f"2: gr.mesh: {tmp_path.resolve() / 'bad.obj'}:3: cannot read 'v 1 x 0'")


def test_mesh_obj_outside_the_folder_is_refused(tmp_path):
    write_scene(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "tri.obj")
    message = scene_error(tmp_path / "sub", "m = gr.mesh('q', '../tri.obj')\n")
    assert message.startswith(f"{tmp_path / 'sub' / 'scene.lua'}:1: gr.mesh: '../tri.obj' is outside the scene's folder")


@needs_corpus
def test_corpus_mesh_tables_and_obj_files_agree():
    """The old hier.lua's inline dodecahedron and the modern dodeca.obj are the same mesh."""
    from rtpy.lua.runtime import load_scene
    old = {i.name: i for i in load_scene(OLD / "hier.lua", echo=lambda *a: None)[0].instances}
    new = {i.name: i for i in load_scene(MODERN / "hier.lua", echo=lambda *a: None)[0].instances}
    meshes = sorted(n for n, i in old.items() if i.primitive == MESH)
    assert meshes == sorted(n for n, i in new.items() if i.primitive == MESH)
    for name in meshes:
        a, b = old[name].mesh, new[name].mesh
        assert len(a.triangles) == len(b.triangles)
        np.testing.assert_allclose(np.sort(a.vertices, axis=0), np.sort(b.vertices, axis=0), atol=1e-6)


# -- gr.csg --------------------------------------------------------------------------------

def test_csg_is_one_instance_holding_its_operands_in_world_space(tmp_path):
    """Each operand keeps its own transforms under the CSG node's; a face shows its own
    primitive's material, or the CSG node's; b of a difference is turned inside out and
    shows a's material (the manual: "the left child always goes up")."""
    body = ("red = gr.material({1, 0, 0}, {0, 0, 0}, 1)\nblue = gr.material({0, 0, 1}, {0, 0, 0}, 1)\n"
            "grey = gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 1)\n"
            "a = gr.sphere('a')\na:set_material(red)\n"
            "b = gr.cube('b')\nb:set_material(blue)\nb:translate(1, 0, 0)\n"
            "c = gr.nh_sphere('c', {0, 2, 0}, 0.5)\n"
            "d = gr.csg('d', 'd', a, b)\n"
            "u = gr.csg('u', 'U', d, c)\nu:set_material(grey)\nu:translate(0, 0, -3)\n"
            "root:add_child(u)\n")
    (solid,) = instances(tmp_path, body)
    assert solid.primitive == CSG and solid.csg.op == "u" and solid.csg.a.op == "d"
    a, b, c = solid.csg.a.a, solid.csg.a.b, solid.csg.b
    assert (a.primitive, b.primitive, c.primitive) == (SPHERE, BOX, SPHERE)
    assert np.allclose(a.world_from_object, tf.translation(0, 0, -3))
    assert np.allclose(b.world_from_object, tf.translation(1, 0, -3))
    assert np.allclose(c.world_from_object, tf.translation(0, 2, -3) @ tf.scaling(0.5, 0.5, 0.5))
    assert (a.material.kd, b.material.kd, c.material.kd) == ((1, 0, 0), (1, 0, 0), (0.5, 0.5, 0.5))
    assert (a.inside_out, b.inside_out, c.inside_out) == (False, True, False)


def test_csg_subtracted_twice_faces_outward_again(tmp_path):
    body = ("a = gr.sphere('a')\nb = gr.sphere('b')\nc = gr.sphere('c')\n"
            "root:add_child(gr.csg('x', 'd', a, gr.csg('y', 'd', b, c)))\n")
    (solid,) = instances(tmp_path, body)
    assert (solid.csg.a.inside_out, solid.csg.b.a.inside_out, solid.csg.b.b.inside_out) == (
        False, True, False)


@pytest.mark.parametrize("body, message", [
    ("a = gr.sphere('a')\nx = gr.csg('x', 'X', a, a)\n",
     "2: gr.csg: argument 2 (op) must be 'u' (union), 'i' (intersection) or 'd' (difference), got 'X'"),
    ("a = gr.sphere('a')\nb = gr.sphere('b')\na:add_child(b)\nx = gr.csg('x', 'u', a, b)\n",
     "4: gr.csg: argument 3 (a) 'a' has children (add_child); an operand is one primitive or "
     "CSG node"),
    ("a = gr.sphere('a')\nn = gr.node('n')\nx = gr.csg('x', 'u', a, n)\n",
     "3: gr.csg: argument 4 (b) must be a primitive or CSG node, got the transform node 'n'"),
    ("m = gr.mesh('m', {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}})\na = gr.sphere('a')\n"
     "x = gr.csg('x', 'i', m, a)\n",
     "3: gr.csg: argument 3 (a) is the mesh 'm': a mesh has no inside that CSG could rely on; "
     "use solid primitives"),
    ("a = gr.sphere('a')\nx = gr.csg('x', 'u', a)\n",
     "2: gr.csg: expects 4 arguments (name, op, a, b), got 3"),
    ("x = gr.sphere('a')\nfor i = 1, 6 do x = gr.csg('x', 'u', x, x) end\n",
     "2: gr.csg: the solid would have 64 primitives; a CSG tree may have at most 32"),
])
def test_csg_arguments_are_checked(tmp_path, body, message):
    assert error(tmp_path, body) == message


def test_csg_of_32_primitives_is_allowed(tmp_path):
    body = "x = gr.sphere('a')\nfor i = 1, 5 do x = gr.csg('x', 'u', x, x) end\nroot:add_child(x)\n"
    (solid,) = instances(tmp_path, body)
    assert solid.primitive == CSG


def test_csg_operand_given_children_later_is_reported_at_the_render_call(tmp_path):
    body = ("a = gr.sphere('a')\nb = gr.sphere('b')\nroot = gr.node('root')\n"
            "root:add_child(gr.csg('x', 'u', a, b))\na:add_child(gr.cube('c'))\n")
    message = error(tmp_path, body + "gr.render(root, 'out.png', 8, 8, " + CAMERA + ")\n")
    assert message == ("6: gr.render: CSG operand 'a' has children (add_child); an operand is "
                       "one primitive or CSG node, so put the children elsewhere")


def test_csg_faces_cut_by_nested_differences_show_the_outermost_a(tmp_path):
    """In A − (C − D), D's faces bound A ∩ D: the manual's rule sends A's material up
    through both differences. In (A1 ∪ A2) − B, B's faces show A1's, the first
    primitive of a."""
    mats = "".join(f"{c} = gr.material({{{i}, 0, 0}}, {{0, 0, 0}}, 1)\n" for i, c in enumerate("mnpq", 1))
    body = mats + ("a = gr.sphere('a')\na:set_material(m)\nc = gr.sphere('c')\nc:set_material(n)\n"
                   "d = gr.sphere('d')\nd:set_material(p)\n"
                   "root:add_child(gr.csg('x', 'd', a, gr.csg('y', 'd', c, d)))\n"
                   "a1 = gr.sphere('a1')\na1:set_material(n)\na2 = gr.sphere('a2')\na2:set_material(p)\n"
                   "b = gr.sphere('b')\nb:set_material(q)\n"
                   "root:add_child(gr.csg('z', 'd', gr.csg('w', 'u', a1, a2), b))\n")
    first, second = instances(tmp_path, body)
    assert [leaf.material.kd[0] for leaf in (first.csg.a, first.csg.b.a, first.csg.b.b)] == [1, 1, 1]
    assert [leaf.material.kd[0] for leaf in (second.csg.a.a, second.csg.a.b, second.csg.b)] == [2, 3, 2]


@pytest.mark.parametrize("era, expected", [("2005", tf.translation(1, 0, 0) @ tf.scaling(2, 2, 2)),
                                           ("2015", tf.scaling(2, 2, 2) @ tf.translation(1, 0, 0))])
def test_csg_operands_compose_their_transforms_in_the_scene_era(tmp_path, era, expected):
    body = ("a = gr.sphere('a')\na:translate(1, 0, 0)\na:scale(2, 2, 2)\nb = gr.sphere('b')\n"
            "x = gr.csg('x', 'u', a, b)\nx:translate(0, 5, 0)\nroot:add_child(x)\n")
    (solid,) = instances(tmp_path, body, era=era)
    assert np.allclose(solid.csg.a.world_from_object, tf.translation(0, 5, 0) @ expected)


# -- textures (gr.*_texture, material:set_texture / set_bump) --------------------------------

def _png(tmp_path, pixels, name="tex.png", mode=None):
    """Write `pixels` (h, w, 3) or (h, w) uint8 as a PNG beside the scene; its path."""
    from PIL import Image
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.asarray(pixels, np.uint8), *([mode] if mode else [])).save(path)
    return path


TEXTURED = "s = gr.sphere('s')\ns:set_material(m)\nroot:add_child(s)\n"
PLAIN = "m = gr.material({1, 1, 1}, {0, 0, 0}, 1)\n"


@pytest.mark.parametrize("call, kind, colours, space, scale, stripes, octaves", [
    ("gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l', 2)", "CHECKERBOARD",
     ((1, 0, 0), (0, 0, 1)), "LOCAL", 2.0, 0.0, 0),
    ("gr.simplenoise_texture({0.5, 0.5, 0}, {0, 0.25, 1}, 'w', 0.5)", "SIMPLENOISE",
     ((0.5, 0.5, 0), (0, 0.25, 1)), "WORLD", 0.5, 0.0, 0),
    ("gr.woodgrain_texture({0.6, 0.3, 0.1}, {0.3, 0.1, 0}, 'L', 3)", "WOODGRAIN",
     ((0.6, 0.3, 0.1), (0.3, 0.1, 0)), "LOCAL", 3.0, 0.0, 0),
    ("gr.marble_texture({1, 1, 1}, {0.2, 0.2, 0.2}, {0, 0, 0.5}, 'W', 1.5, 4, 6)", "MARBLE",
     ((1, 1, 1), (0.2, 0.2, 0.2), (0, 0, 0.5)), "WORLD", 1.5, 4.0, 6),
])
def test_solid_texture_constructors_give_textures_set_texture_and_set_bump_take(
        tmp_path, call, kind, colours, space, scale, stripes, octaves):
    from rtpy.scene import textures as tx
    (s,) = instances(tmp_path, PLAIN + f"t = {call}\nm:set_texture(t)\nm:set_bump(t)\n" + TEXTURED)
    t = s.material.texture
    assert isinstance(t, tx.SolidTexture) and s.material.bump is t
    assert (t.kind, t.colours, t.space, t.scale, t.stripes, t.octaves) == (
        getattr(tx, kind), colours, getattr(tx, space), scale, stripes, octaves)
    assert s.material.kd == (1, 1, 1)  # (the texture replaces kd when shading, not here)


def test_marble_octaves_from_0_to_16_are_allowed(tmp_path):
    body = PLAIN + ("m:set_texture(gr.marble_texture({1, 1, 1}, {0, 0, 0}, {1, 0, 0}, 'l', 1, 0, 0))\n"
                    "m:set_bump(gr.marble_texture({1, 1, 1}, {0, 0, 0}, {1, 0, 0}, 'l', 1, -2.5, 16))\n")
    (s,) = instances(tmp_path, body + TEXTURED)
    assert (s.material.texture.octaves, s.material.bump.octaves) == (0, 16)
    assert s.material.bump.stripes == -2.5


def test_bitmap_texture_holds_the_image_top_row_first_over_255(tmp_path):
    from rtpy.scene.textures import BitmapTexture
    px = [[[255, 0, 0], [0, 255, 0], [0, 0, 255]],
          [[10, 20, 30], [255, 255, 255], [0, 0, 51]]]
    _png(tmp_path, px, "img/brick.png")
    body = PLAIN + "m:set_texture(gr.bitmap_texture('img/brick.png'))\n"
    (s,) = instances(tmp_path, body + TEXTURED)
    t = s.material.texture
    assert isinstance(t, BitmapTexture) and t.name == "img/brick.png"
    assert t.pixels.shape == (2, 3, 3) and t.pixels.dtype == np.uint8
    np.testing.assert_array_equal(t.pixels, np.array(px))
    assert s.material.bump is None


def test_bitmap_texture_of_a_grey_or_rgba_image_is_rgb(tmp_path):
    _png(tmp_path, [[0, 51], [255, 102]], "grey.png")
    _png(tmp_path, np.array([[[255, 102, 0, 7]]]), "alpha.png", "RGBA")
    body = PLAIN + ("m:set_texture(gr.bitmap_texture('grey.png'))\n"
                    "m:set_bump(gr.bitmap_texture('alpha.png'))\n")
    (s,) = instances(tmp_path, body + TEXTURED)
    np.testing.assert_array_equal(s.material.texture.pixels[:, :, 0], [[0, 51], [255, 102]])
    np.testing.assert_array_equal(s.material.texture.pixels[..., 0], s.material.texture.pixels[..., 2])
    np.testing.assert_array_equal(s.material.bump.pixels, [[[255, 102, 0]]])  # alpha dropped


def test_bitmap_texture_of_a_16_bit_grey_image_is_scaled_not_clipped(tmp_path):
    from PIL import Image
    Image.fromarray(np.array([[0, 1000, 32768, 65535]], np.uint16)).save(tmp_path / "h16.png")
    (s,) = instances(tmp_path, PLAIN + "m:set_bump(gr.bitmap_texture('h16.png'))\n" + TEXTURED)
    np.testing.assert_allclose(s.material.bump.pixels[0, :, 0] / 255,
                               np.array([0, 1000, 32768, 65535]) / 65535, atol=0.5 / 255)


def test_bitmap_file_named_twice_is_one_texture(tmp_path):
    _png(tmp_path, [[[1, 2, 3]]], "t.png")
    body = ("a = gr.material({1, 1, 1}, {0, 0, 0}, 1)\nb = gr.material({1, 1, 1}, {0, 0, 0}, 1)\n"
            "a:set_texture(gr.bitmap_texture('t.png'))\nb:set_texture(gr.bitmap_texture('./t.png'))\n"
            "s1 = gr.sphere('s1')\ns1:set_material(a)\nroot:add_child(s1)\n"
            "s2 = gr.sphere('s2')\ns2:set_material(b)\nroot:add_child(s2)\n")
    s1, s2 = instances(tmp_path, body)
    assert s1.material is not s2.material
    assert s1.material.texture is s2.material.texture


def test_set_texture_replaces_the_previous_texture(tmp_path):
    body = PLAIN + ("m:set_texture(gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l', 1))\n"
                    "m:set_texture(gr.woodgrain_texture({1, 0, 0}, {0, 0, 1}, 'l', 1))\n")
    (s,) = instances(tmp_path, body + TEXTURED)
    from rtpy.scene.textures import WOODGRAIN
    assert s.material.texture.kind == WOODGRAIN and s.material.bump is None


def test_bitmap_file_missing_names_the_path_tried(tmp_path):
    message = error(tmp_path, "\nt = gr.bitmap_texture('maps/nope.png')\n")
    assert message == ("2: gr.bitmap_texture: argument 1 (file): texture file not found "
                       f"(tried {tmp_path.resolve() / 'maps' / 'nope.png'})")


@pytest.mark.parametrize("data, detail", [
    (b"not an image at all\n", "cannot identify image file"),
    (b"", "cannot identify image file"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ""),  # header cut short (Pillow's words vary)
])
def test_bitmap_file_that_is_not_an_image_is_refused(tmp_path, data, detail):
    (tmp_path / "notes.png").write_bytes(data)
    message = error(tmp_path, "m = 1\nt = gr.bitmap_texture('notes.png')\n")
    assert message.startswith("2: gr.bitmap_texture: argument 1 (file): cannot read the image "
                              f"{tmp_path.resolve() / 'notes.png'} ("), message
    assert detail in message and message.endswith(")")


@pytest.mark.parametrize("call, said", [
    ("gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'w', 1e308)",
     "gr.checkerboard_texture: argument 4 (scale) must be at most 1e+100, got 1e+308"),
    ("gr.marble_texture({1, 0, 0}, {0, 0, 1}, {0, 1, 0}, 'l', 1, -1e200, 4)",
     "gr.marble_texture: argument 6 (stripes_per_unit) must be at most 1e+100 either way, "
     "got -1e+200"),
])
def test_a_solid_texture_scale_that_would_overflow_is_refused(tmp_path, call, said):
    """Before, a point times the scale overflowed: NaN colours, drawn black, and a
    numpy warning on stderr."""
    assert error(tmp_path, f"t = {call}\n") == f"1: {said}"


def test_grey_images_convert_to_bytes_a_block_of_rows_at_a_time():
    """The blocks give what the whole image at once gives (rounded to nearest, NaN
    black, the ends clipped)."""
    from rtpy.lua.api import _grey_to_8bit
    rng = np.random.default_rng(3)
    ints = rng.integers(0, 65536, (37, 5)).astype(np.int32)
    ints[0, :3] = (0, 32768, 65535)
    floats = rng.uniform(-0.2, 1.2, (37, 5)).astype(np.float32)
    floats[0, 0] = np.nan
    for values, mode, full in ((ints, "I", 65535.0), (floats, "F", 1.0)):
        whole = np.rint(255 * np.clip(np.nan_to_num(values / full, nan=0.0), 0, 1)).astype(np.uint8)
        np.testing.assert_array_equal(_grey_to_8bit(values, mode, rows=4), whole)
    assert _grey_to_8bit(ints, "I")[0, :3].tolist() == [0, 128, 255]
    assert _grey_to_8bit(floats, "F")[0, 0] == 0


def test_an_eps_file_is_not_read_as_an_image(tmp_path, monkeypatch):
    """Pillow reads EPS by running Ghostscript, and a scene may not run programs: a
    `gs` first on the PATH is never run (before, twice)."""
    ran = tmp_path / "gs-ran"
    fake = tmp_path / "bin" / "gs"
    fake.parent.mkdir()
    fake.write_text(f"#!/bin/sh\ntouch {ran}\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}{os.pathsep}{os.environ['PATH']}")
    from PIL import EpsImagePlugin
    monkeypatch.setattr(EpsImagePlugin, "gs_binary", None)  # (Pillow looks for gs once)
    (tmp_path / "eps.png").write_bytes(b"%!PS-Adobe-3.0 EPSF-3.0\n%%BoundingBox: 0 0 8 8\nshowpage\n")
    message = error(tmp_path, "t = gr.bitmap_texture('eps.png')\n")
    assert message.startswith("1: gr.bitmap_texture: argument 1 (file): cannot read the image ")
    assert not ran.exists()


def test_an_image_too_big_for_the_memory_left_is_refused_in_words(tmp_path, monkeypatch):
    """Before, a MemoryError's empty message: 'scene.lua:2: ' and nothing else."""
    from PIL import ImageFile

    def no_memory(self):
        raise MemoryError()
    monkeypatch.setattr(ImageFile.ImageFile, "load", no_memory)
    _png(tmp_path, np.zeros((3, 5, 3), np.uint8), "t.png")
    message = error(tmp_path, "m = 1\nt = gr.bitmap_texture('t.png')\n")
    assert message == ("2: gr.bitmap_texture: argument 1 (file): cannot read the image "
                       f"{tmp_path.resolve() / 't.png'} (5×3 pixels, more than the memory left)")


def test_a_float_image_holding_nan_reads_as_black_without_a_warning(tmp_path):
    import warnings

    from PIL import Image
    Image.fromarray(np.array([[np.nan, 0.5]], np.float32), mode="F").save(tmp_path / "f.tif")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        (s,) = instances(tmp_path, PLAIN + "m:set_texture(gr.bitmap_texture('f.tif'))\n" + TEXTURED)
    assert s.material.texture.pixels[0, :, 0].tolist() == [0, 128]


def test_bitmap_file_whose_pixel_data_is_cut_short_is_refused(tmp_path):
    path = _png(tmp_path, np.random.default_rng(1).integers(0, 255, (64, 64, 3)), "cut.png")
    path.write_bytes(path.read_bytes()[:2000])
    message = error(tmp_path, "t = gr.bitmap_texture('cut.png')\n")
    assert message.startswith(f"1: gr.bitmap_texture: argument 1 (file): cannot read the image {path.resolve()} ("), message


def test_bitmap_file_outside_the_scene_folder_is_refused(tmp_path):
    _png(tmp_path, [[[1, 2, 3]]], "t.png")
    message = scene_error(tmp_path / "sub", "t = gr.bitmap_texture('../t.png')\n")
    assert message.startswith(f"{tmp_path / 'sub' / 'scene.lua'}:1: gr.bitmap_texture: "
                              "'../t.png' is outside the scene's folder"), message


@pytest.mark.parametrize("body, message", [
    ("t = gr.bitmap_texture(5)\n", "1: gr.bitmap_texture: argument 1 (file) must be a string, got 5"),
    ("t = gr.bitmap_texture()\n", "1: gr.bitmap_texture: expects 1 argument (file), got 0"),
    ("t = gr.bitmap_texture('a.png', 'b.png')\n",
     "1: gr.bitmap_texture: expects 1 argument (file), got 2"),
    # coord_system
    ("\nt = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'q', 1)\n",
     "2: gr.checkerboard_texture: argument 3 (coord_system) must be 'l' (local) or 'w' (world), got 'q'"),
    ("t = gr.woodgrain_texture({1, 0, 0}, {0, 0, 1}, 'local', 1)\n",
     "1: gr.woodgrain_texture: argument 3 (coord_system) must be 'l' (local) or 'w' (world), got 'local'"),
    ("t = gr.simplenoise_texture({1, 0, 0}, {0, 0, 1}, 1, 1)\n",
     "1: gr.simplenoise_texture: argument 3 (coord_system) must be a string, got 1"),
    ("t = gr.marble_texture({1, 0, 0}, {0, 0, 1}, {0, 1, 0}, '', 1, 2, 3)\n",
     "1: gr.marble_texture: argument 4 (coord_system) must be 'l' (local) or 'w' (world), got ''"),
    # scale
    ("t = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l', 0)\n",
     "1: gr.checkerboard_texture: argument 4 (scale) must be positive, got 0"),
    ("t = gr.simplenoise_texture({1, 0, 0}, {0, 0, 1}, 'w', -2)\n",
     "1: gr.simplenoise_texture: argument 4 (scale) must be positive, got -2"),
    ("t = gr.woodgrain_texture({1, 0, 0}, {0, 0, 1}, 'w', 'big')\n",
     "1: gr.woodgrain_texture: argument 4 (scale) must be a number, got the string 'big'"),
    ("t = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l', 1/0)\n",
     "1: gr.checkerboard_texture: argument 4 (scale) is infinite"),
    ("t = gr.marble_texture({1, 0, 0}, {0, 0, 1}, {0, 1, 0}, 'l', -0.5, 2, 3)\n",
     "1: gr.marble_texture: argument 5 (scale) must be positive, got -0.5"),
    # octaves and stripes
    ("t = gr.marble_texture({1, 0, 0}, {0, 0, 1}, {0, 1, 0}, 'l', 1, 2, 1.5)\n",
     "1: gr.marble_texture: argument 7 (octaves) must be a whole number from 0 to 16, got 1.5"),
    ("t = gr.marble_texture({1, 0, 0}, {0, 0, 1}, {0, 1, 0}, 'l', 1, 2, 17)\n",
     "1: gr.marble_texture: argument 7 (octaves) must be a whole number from 0 to 16, got 17"),
    ("t = gr.marble_texture({1, 0, 0}, {0, 0, 1}, {0, 1, 0}, 'l', 1, 2, -1)\n",
     "1: gr.marble_texture: argument 7 (octaves) must be a whole number from 0 to 16, got -1"),
    ("t = gr.marble_texture({1, 0, 0}, {0, 0, 1}, {0, 1, 0}, 'l', 1, 'many', 3)\n",
     "1: gr.marble_texture: argument 6 (stripes_per_unit) must be a number, got the string 'many'"),
    # colours
    ("t = gr.checkerboard_texture({1, 0}, {0, 0, 1}, 'l', 1)\n",
     "1: gr.checkerboard_texture: argument 1 (colour1) must have exactly 3 numbers, got 2"),
    ("t = gr.woodgrain_texture({1, 0, 0}, 'brown', 'l', 1)\n",
     "1: gr.woodgrain_texture: argument 2 (colour2) must be a table of 3 numbers {x, y, z}, "
     "got the string 'brown'"),
    ("t = gr.simplenoise_texture({1, 0, 0}, {0, 0, 1, 1}, 'l', 1)\n",
     "1: gr.simplenoise_texture: argument 2 (colour2) must have exactly 3 numbers, got 4"),
    ("t = gr.marble_texture({1, 0, 0}, {0, 0, 1}, {0, 'g', 0}, 'l', 1, 2, 3)\n",
     "1: gr.marble_texture: argument 3 (colour3)[2] must be a number, got the string 'g'"),
    # argument counts
    ("t = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l')\n",
     "1: gr.checkerboard_texture: expects 4 arguments (colour1, colour2, coord_system, scale), got 3"),
    ("t = gr.woodgrain_texture({1, 0, 0}, {0, 0, 1}, 'l', 1, 2)\n",
     "1: gr.woodgrain_texture: expects 4 arguments (colour1, colour2, coord_system, scale), got 5"),
    ("t = gr.marble_texture({1, 0, 0}, {0, 0, 1}, 'l', 1)\n",
     "1: gr.marble_texture: expects 7 arguments (colour1, colour2, colour3, coord_system, scale, "
     "stripes_per_unit, octaves), got 4"),
])
def test_texture_arguments_are_checked(tmp_path, body, message):
    assert error(tmp_path, body) == message


@pytest.mark.parametrize("body, message", [
    (PLAIN + "m:set_texture(m)\n",
     "2: material:set_texture: argument 1 (texture) must be a texture, got a Material"),
    (PLAIN + "m:set_texture(3)\n",
     "2: material:set_texture: argument 1 (texture) must be a texture, got 3"),
    (PLAIN + "m:set_texture(nil)\n",
     "2: material:set_texture: argument 1 (texture) must be a texture, got nil"),
    (PLAIN + "m:set_bump(gr.sphere('s'))\n",
     "2: material:set_bump: argument 1 (texture) must be a texture, got a Node"),
    (PLAIN + "m:set_bump('bump.png')\n",
     "2: material:set_bump: argument 1 (texture) must be a texture, got the string 'bump.png'"),
    (PLAIN + "m:set_texture()\n", "2: material:set_texture: expects 1 argument (texture), got 0"),
    (PLAIN + "t = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l', 1)\nm:set_bump(t, t)\n",
     "3: material:set_bump: expects 1 argument (texture), got 2"),
    ("t = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l', 1)\ns = gr.sphere('s')\ns:set_material(t)\n",
     "3: node 's':set_material: argument 1 (material) must be a material, got a SolidTexture"),
    ("t = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l', 1)\nt:set_texture(t)\n",
     "2: texture has no method 'set_texture'"),
])
def test_set_texture_and_set_bump_need_a_texture(tmp_path, body, message):
    assert error(tmp_path, body) == message


# -- the materials a render job holds ----------------------------------------------------------

def test_set_texture_after_a_render_changes_only_later_renders(tmp_path):
    call = "'{}.png', 8, 8, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 50, {{0, 0, 0}}, {{}}"
    text = ("root = gr.node('root')\n" + PLAIN + TEXTURED +
            f"gr.render(root, {call.format('a')})\n"
            "c = gr.checkerboard_texture({1, 0, 0}, {0, 0, 1}, 'l', 1)\nm:set_texture(c)\n"
            f"gr.render(root, {call.format('b')})\n"
            "m:set_texture(gr.woodgrain_texture({1, 0, 0}, {0, 0, 1}, 'l', 1))\nm:set_bump(c)\n"
            f"root:render({call.format('c')})\n")
    jobs, _ = run_scene(tmp_path, text, render=False)
    a, b, c = (j.instances[0].material for j in jobs)
    from rtpy.scene.textures import CHECKERBOARD, WOODGRAIN
    assert (a.texture, a.bump) == (None, None)
    assert b.texture.kind == CHECKERBOARD and b.bump is None
    assert c.texture.kind == WOODGRAIN and c.bump is b.texture  # (the texture itself is shared)
    assert len({id(a), id(b), id(c)}) == 3
    assert a.kd == b.kd == c.kd == (1, 1, 1)


def test_instances_sharing_a_material_share_one_copy_in_a_render(tmp_path):
    body = ("m = gr.material({0.2, 0.4, 0.6}, {0, 0, 0}, 1)\nn = gr.material({1, 1, 1}, {0, 0, 0}, 1)\n"
            "s = gr.sphere('s')\ns:set_material(m)\n"
            "for i = 1, 2 do local p = gr.node('p' .. i)\n  p:add_child(s)\n  root:add_child(p)\nend\n"
            "c = gr.cube('c')\nc:set_material(m)\nroot:add_child(c)\n"
            "o = gr.cube('o')\no:set_material(n)\nroot:add_child(o)\n"
            "a = gr.sphere('a')\na:set_material(m)\nb = gr.sphere('b')\nb:set_material(n)\n"
            "root:add_child(gr.csg('x', 'u', a, b))\n")
    s1, s2, c, o, x = instances(tmp_path, body)
    assert s1.material is s2.material is c.material is x.csg.a.material
    assert o.material is x.csg.b.material
    assert o.material is not s1.material
    assert s1.material.kd == (0.2, 0.4, 0.6) and o.material.kd == (1, 1, 1)


def test_each_render_call_copies_the_materials_again(tmp_path):
    call = "'o.png', 8, 8, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 50, {0, 0, 0}, {}"
    text = "root = gr.node('root')\n" + PLAIN + TEXTURED + f"gr.render(root, {call})\n" * 2
    (a, b), _ = run_scene(tmp_path, text, render=False)
    assert a.instances[0].material is not b.instances[0].material


def test_texture_frame_is_the_geometry_nodes_own_or_the_csg_nodes(tmp_path):
    """Instance.world_from_local: the node's transforms without the primitive's size and
    place (nh_sphere's centre and radius); for CSG operands, the CSG node's frame."""
    body = ("g = gr.node('g')\ng:translate(5, 0, 0)\nroot:add_child(g)\n"
            "s = gr.nh_sphere('s', {1, 2, 3}, 2)\ns:scale(1, 1, 3)\ng:add_child(s)\n"
            "a = gr.sphere('a')\na:translate(0, 1, 0)\nb = gr.cube('b')\n"
            "x = gr.csg('x', 'i', a, b)\nx:translate(0, 0, -4)\ng:add_child(x)\n")
    s, x = instances(tmp_path, body, era="2015")
    np.testing.assert_allclose(s.world_from_local, tf.translation(5, 0, 0) @ tf.scaling(1, 1, 3))
    np.testing.assert_allclose(s.world_from_object, tf.translation(5, 0, 0) @ tf.scaling(1, 1, 3)
                               @ tf.translation(1, 2, 3) @ tf.scaling(2, 2, 2))
    frame = tf.translation(5, 0, -4)
    for inst in (x, x.csg.a, x.csg.b):
        np.testing.assert_allclose(inst.world_from_local, frame)
    np.testing.assert_allclose(x.csg.a.world_from_object, frame @ tf.translation(0, 1, 0))


# -- gr.fullmesh -----------------------------------------------------------------------------

QUAD_VERTS = "{{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {0, 1, 0}, {1, 2, 0}}"


def fullmesh(tmp_path, generate="false", uvs="{}", normals="{}", faces="{{0, 1, 2, 3}, {3, 2, 4}}",
             uv_faces="{}", normal_faces="{}", verts=QUAD_VERTS):
    body = (f"m = gr.fullmesh('fm', {generate}, {verts}, {uvs}, {normals}, {faces}, {uv_faces}, "
            f"{normal_faces})\nroot:add_child(m)\n")
    (m,) = instances(tmp_path, body)
    assert (m.name, m.primitive) == ("fm", MESH)
    return m.mesh


def test_fullmesh_keeps_uvs_and_normals_per_corner(tmp_path):
    mesh = fullmesh(tmp_path, uvs="{{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.5, 0.25}}",
                    normals="{{0, 0, 1}, {0, 0.6, 0.8}}",
                    uv_faces="{{4, 3, 2, 1}, {0, 1, 2}}", normal_faces="{{0, 1, 0, 1}, {1, 1, 0}}")
    assert mesh.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [3, 2, 4]]
    np.testing.assert_array_equal(mesh.vertices[4], [1, 2, 0])
    np.testing.assert_array_equal(mesh.uvs, [[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.25]])
    assert mesh.uv_index.tolist() == [[4, 3, 2], [4, 2, 1], [0, 1, 2]]
    np.testing.assert_array_equal(mesh.normals, [[0, 0, 1], [0, 0.6, 0.8]])
    assert mesh.normal_index.tolist() == [[0, 1, 0], [0, 0, 1], [1, 1, 0]]
    assert mesh.uv_index.dtype == mesh.normal_index.dtype == np.int32


def test_fullmesh_without_uv_or_normal_faces_has_neither(tmp_path):
    mesh = fullmesh(tmp_path, uvs="{{0, 0}}", normals="{{0, 0, 1}}")
    assert mesh.uvs.shape == (0, 2) and mesh.uv_index.shape == (0, 3)
    assert mesh.normals.shape == (0, 3) and mesh.normal_index.shape == (0, 3)
    assert mesh.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [3, 2, 4]]


def test_fullmesh_generate_normals_ignores_the_normals_given(tmp_path):
    mesh = fullmesh(tmp_path, generate="true", normals="{{1, 0, 0}}",
                    normal_faces="{{0, 0, 0, 0}, {0, 0, 0}}", uvs="{{0, 0}, {1, 1}}",
                    uv_faces="{{0, 1, 1, 0}, {1, 1, 0}}")
    assert mesh.normals.shape == (0, 3) and mesh.normal_index.shape == (0, 3)
    assert mesh.uv_index.tolist() == [[0, 1, 1], [0, 1, 0], [1, 1, 0]]  # uvs are kept


@pytest.mark.parametrize("args, message", [
    # an index out of range, counted from 0, named by face and corner (from 1)
    (dict(faces="{{0, 1, 2, 3}, {3, 2, 5}}"),
     "argument 6 (vert_faces)[2][3] must be a whole number from 0 to 4, got 5"),
    (dict(faces="{{0, 1, 2, -1}}"),
     "argument 6 (vert_faces)[1][4] must be a whole number from 0 to 4, got -1"),
    (dict(uvs="{{0, 0}, {1, 0}}", uv_faces="{{0, 1, 1, 0}, {0, 2, 1}}"),
     "argument 7 (uv_faces)[2][2] must be a whole number from 0 to 1, got 2"),
    (dict(normals="{{0, 0, 1}}", normal_faces="{{0, 0, 0, 0}, {0, 0, 1}}"),
     "argument 8 (normal_faces)[2][3] must be a whole number from 0 to 0, got 1"),
    (dict(uv_faces="{{0, 1, 2, 3}, {3, 2, 4}}"),
     "argument 7 (uv_faces)[1] refers to a list that is empty"),
    # uv_faces / normal_faces that do not match vert_faces
    (dict(uvs="{{0, 0}, {1, 0}, {1, 1}}", uv_faces="{{0, 1, 2, 0}}"),
     "argument 7 (uv_faces) must be empty or have one face per vert_faces face (2), got 1"),
    (dict(uvs="{{0, 0}, {1, 0}, {1, 1}}", uv_faces="{{0, 1, 2}, {0, 1, 2}}"),
     "argument 7 (uv_faces)[1] has 3 corners, but vert_faces[1] has 4"),
    (dict(normals="{{0, 0, 1}}", normal_faces="{{0, 0, 0, 0}, {0, 0, 0, 0}}"),
     "argument 8 (normal_faces)[2] has 4 corners, but vert_faces[2] has 3"),
    # the other arguments
    (dict(generate="1"), "argument 2 (generate_normals) must be true or false, got 1"),
    (dict(generate="'yes'"), "argument 2 (generate_normals) must be true or false, got the string 'yes'"),
    (dict(generate="nil"), "argument 2 (generate_normals) must be true or false, got nil"),
    (dict(faces="{}"), "argument 6 (vert_faces) is empty"),
    (dict(faces="{{0, 1}}"), "argument 6 (vert_faces)[1] must have at least 3 indices, got 2"),
    (dict(uvs="{{0, 0, 0}}"), "argument 4 (uvs)[1] must have exactly 2 numbers, got 3"),
    (dict(normals="{{0, 0, 1}, {0, 1}}"), "argument 5 (normals)[2] must have exactly 3 numbers, got 2"),
    (dict(verts="{{0, 0, 0}, {1, 0, 'z'}}", faces="{{0, 1, 1}}"),
     "argument 3 (verts)[2][3] must be a number, got the string 'z'"),
    (dict(uvs="5"), "argument 4 (uvs) must be a table, got 5"),
])
def test_fullmesh_arguments_are_checked(tmp_path, args, message):
    generate = args.pop("generate", "false")
    parts = dict(verts=QUAD_VERTS, uvs="{}", normals="{}", faces="{{0, 1, 2, 3}, {3, 2, 4}}",
                 uv_faces="{}", normal_faces="{}")
    parts.update(args)
    body = ("root = gr.node('root')\nm = gr.fullmesh('fm', {generate}, {verts}, {uvs}, {normals}, "
            "{faces}, {uv_faces}, {normal_faces})\n").format(generate=generate, **parts)
    assert error(tmp_path, body) == "2: gr.fullmesh: " + message


def test_fullmesh_wrong_argument_count(tmp_path):
    assert error(tmp_path, "m = gr.fullmesh('fm', false, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {}, {}, "
                           "{{0, 1, 2}})\n") == (
        "1: gr.fullmesh: expects 8 arguments (name, generate_normals, verts, uvs, normals, "
        "vert_faces, uv_faces, normal_faces), got 6")


def test_a_huge_image_neither_warns_nor_crashes(tmp_path, monkeypatch):
    """Pillow's 'decompression bomb' limits, made small here: above the warning limit
    the image reads without the two-line warning; above twice it, gr.bitmap_texture
    refuses it with one line."""
    import warnings

    from PIL import Image
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 100)
    _png(tmp_path, np.zeros((10, 15, 3), np.uint8), "big.png")
    _png(tmp_path, np.zeros((10, 25, 3), np.uint8), "bigger.png")
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        (s,) = instances(tmp_path, PLAIN + "m:set_texture(gr.bitmap_texture('big.png'))\n" + TEXTURED)
    assert s.material.texture.pixels.shape == (10, 15, 3)
    assert not [w for w in seen if issubclass(w.category, Image.DecompressionBombWarning)]
    message = scene_error(tmp_path, PLAIN + "m:set_texture(gr.bitmap_texture('bigger.png'))\n")
    assert "gr.bitmap_texture: argument 1 (file): cannot read the image" in message
    assert "exceeds limit" in message and "\n" not in message
