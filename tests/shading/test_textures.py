"""The texture stage (shading/textures.py): bitmap filtering, the solid textures'
formulas, bump gradients, and pictures whose pixels are computed by hand."""
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from rtpy.scene.textures import CHECKERBOARD, MARBLE, SIMPLENOISE, WOODGRAIN
from rtpy.shading.noise import perlin, turbulence
from rtpy.shading.textures import bitmap_colour, solid_colour, solid_gradient, surface_uv
from rtpy.scene.nodes import MESH
from tests.render.test_pixels import render_text

COLOURS = np.array([[0.9, 0.8, 0.7], [0.1, 0.2, 0.3], [0.5, 0.0, 1.0]])


def texels(h, w, seed=0):
    """A random 8-bit image and its colours (value/255)."""
    image = np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)
    return image, image / 255.0


# -- bitmaps ----------------------------------------------------------------------
def sample(image, u, v, wrap=True):
    h, w, _ = image.shape
    return np.array(bitmap_colour(image.reshape(-1, 3), 0, w, h, u, v, wrap, wrap))


def test_texel_centres_read_their_texel_with_v_up():
    image, colour = texels(5, 7)
    for j in range(5):
        for i in range(7):
            u, v = (i + 0.5) / 7, 1 - (j + 0.5) / 5  # row j from the top
            assert np.allclose(sample(image, u, v), colour[j, i], atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(st.floats(0, 1), st.floats(0, 1), st.integers(-3, 3), st.integers(-3, 3))
def test_bilinear_between_centres_and_repeating(ax, ay, ku, kv):
    """Between four texel centres the colour is the bilinear blend of them (an
    independent formula), and (u + k, v + l) reads what (u, v) reads."""
    image, colour = texels(4, 6, seed=3)
    i, j = 2, 1  # the cell between centres (2, 1), (3, 1), (2, 2), (3, 2)
    u, v = (i + 0.5 + ax) / 6, 1 - (j + 0.5 + ay) / 4
    expected = ((1 - ax) * (1 - ay) * colour[j, i] + ax * (1 - ay) * colour[j, i + 1]
                + (1 - ax) * ay * colour[j + 1, i] + ax * ay * colour[j + 1, i + 1])
    assert np.allclose(sample(image, u, v), expected, atol=1e-12)
    assert np.allclose(sample(image, u + ku, v + kv), expected, atol=1e-9)


def test_periodic_edges_wrap_to_the_far_side_and_others_stop():
    image, colour = texels(3, 4, seed=5)
    # u = 0 lies half way between the last and the first column's centres
    assert np.allclose(sample(image, 0.0, 1 - 0.5 / 3), 0.5 * (colour[0, 0] + colour[0, 3]))
    assert np.allclose(sample(image, 0.5 / 4, 1.0), 0.5 * (colour[0, 0] + colour[2, 0]))
    # clamped: the edge texels reach the edge, and u = 1 is the last column, not the first
    assert np.allclose(sample(image, 0.0, 1.0, wrap=False), colour[0, 0])
    assert np.allclose(sample(image, 1.0, 0.0, wrap=False), colour[2, 3])
    assert np.allclose(sample(image, 0.99, 0.5, wrap=False), colour[1, 3])


# -- solid textures ---------------------------------------------------------------------
def solid(kind, p, scale=1.0, stripes=0.0, octaves=0):
    return np.array(solid_colour(kind, COLOURS, scale, stripes, octaves, *p))


@settings(max_examples=200, deadline=None)
@given(st.tuples(*[st.floats(-50, 50)] * 3), st.floats(0.1, 10))
def test_checkerboard_is_the_parity_of_the_scaled_cell(p, scale):
    parity = sum(math.floor(scale * c) for c in p) % 2
    assert np.array_equal(solid(CHECKERBOARD, p, scale), COLOURS[parity])


@settings(max_examples=100, deadline=None)
@given(st.tuples(*[st.floats(-50, 50)] * 3), st.floats(0.1, 10))
def test_noise_and_wood_mix_the_two_colours(p, scale):
    n = perlin(*(scale * np.array(p)))
    t = min(1.0, max(0.0, (n + 1) / 2))
    assert np.allclose(solid(SIMPLENOISE, p, scale), (1 - t) * COLOURS[0] + t * COLOURS[1])
    t = 20 * n - math.floor(20 * n)
    assert np.allclose(solid(WOODGRAIN, p, scale), (1 - t) * COLOURS[0] + t * COLOURS[1])


@settings(max_examples=100, deadline=None)
@given(st.tuples(*[st.floats(-20, 20)] * 3), st.floats(0.1, 5), st.floats(0, 4),
       st.integers(0, 8))
def test_marble_runs_from_colour_3_through_2_to_1(p, scale, stripes, octaves):
    result = scale * turbulence(*(stripes * np.array(p)), octaves)
    t = 2 * abs(math.sin(stripes * math.pi * p[0] + result))
    expected = ((1 - t) * COLOURS[2] + t * COLOURS[1] if t <= 1
                else (2 - t) * COLOURS[1] + (t - 1) * COLOURS[0])
    assert np.allclose(solid(MARBLE, p, scale, stripes, octaves), expected, atol=1e-12)


def test_solid_textures_beyond_float_range_give_colour_1():
    """A scale or stripes so large that the scaled point or the phase overflows."""
    for kind in (CHECKERBOARD, SIMPLENOISE, WOODGRAIN, MARBLE):
        assert np.array_equal(solid(kind, (3.0, 0.5, 0.5), 1e308, 1e305, 4), COLOURS[0]), kind
    assert np.array_equal(solid(MARBLE, (3.0, 0.5, 0.5), 1.0, 1e308, 4), COLOURS[2])  # (sin(inf): t = 0)


def test_marble_is_continuous_where_its_two_ramps_meet():
    """At t = 1 both ramps give colour 2 (the manual's wording read literally would
    jump from colour 3 to colour 1 there)."""
    x = 1.0 / 6.0  # 2|sin(π x)| = 1 with stripes 1 and no turbulence
    below = solid(MARBLE, (x - 1e-9, 0, 0), 1.0, 1.0, 0)
    above = solid(MARBLE, (x + 1e-9, 0, 0), 1.0, 1.0, 0)
    assert np.allclose(below, COLOURS[1], atol=1e-7) and np.allclose(above, COLOURS[1], atol=1e-7)


@settings(max_examples=50, deadline=None)
@given(st.tuples(*[st.floats(-5, 5)] * 3), st.floats(0.5, 4))
def test_solid_gradient_is_the_chain_rule_through_the_frame(p, scale):
    """∇B of noise in a turned, scaled, moved frame against a difference quotient
    taken in world space directly."""
    kind = np.array([SIMPLENOISE], np.int32)
    colours = np.array([[[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    param = np.array([[scale, 0.0, 0.0]])
    c, s = math.cos(0.7), math.sin(0.7)
    frame = np.array([[2 * c, -2 * s, 0, 1.0], [s, c, 0, -2.0], [0, 0, 0.5, 3.0]])

    def height(q):
        x = frame[:, :3] @ q + frame[:, 3]
        return np.mean(solid_colour(SIMPLENOISE, colours[0], scale, 0.0, 0, *x))

    p = np.array(p)
    h = 1e-5
    expected = [(height(p + h * e) - height(p - h * e)) / (2 * h) for e in np.eye(3)]
    got = solid_gradient(0, kind, colours, param, frame, *p)
    assert np.allclose(got, expected, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("scale", [1.0, 30.0])
@pytest.mark.parametrize("far", [1e6, 1e7, 1e8])
def test_a_solid_bump_far_out_has_the_gradient_it_has_near_the_origin(far, scale):
    """The noise repeats every 256 units of its scaled coordinates, so ∇B at a point 256k/scale
    out equals ∇B near the origin: the difference step must stay at the features' size
    there (a step floored at a fraction of |q| too large washes the bumps out), and
    clear of q's rounding."""
    kind = np.array([SIMPLENOISE], np.int32)
    colours = np.array([[[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    param = np.array([[scale, 0.0, 0.0]])
    frame = np.hstack([np.eye(3), np.zeros((3, 1))])
    near = np.array([0.3712, 0.8127, 0.5318]) / scale
    shift = 256.0 * round(far * scale / 256.0) / scale
    reference = np.array(solid_gradient(0, kind, colours, param, frame, *near))
    got = np.array(solid_gradient(0, kind, colours, param, frame, *(near + shift)))
    assert np.linalg.norm(reference) > 0.1 * scale
    assert np.linalg.norm(got - reference) < 1e-2 * np.linalg.norm(reference), (got, reference)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=9, max_size=9),
       st.lists(st.floats(-2, 2), min_size=6, max_size=6),
       st.floats(0.01, 0.98), st.floats(0.01, 0.98))
def test_mesh_tangents_map_uv_steps_to_edges(corners, uvs, b1, b2):
    """A triangle's ∂p/∂u, ∂p/∂v take each edge's (Δu, Δv) to the edge, and (u, v)
    is the barycentric blend of the corners'."""
    vertices = np.array(corners).reshape(3, 3)
    corner_uvs = np.array(uvs).reshape(1, 3, 2)
    d = corner_uvs[0, 1:] - corner_uvs[0, 0]
    det = d[0, 0] * d[1, 1] - d[1, 0] * d[0, 1]
    if abs(det) < 1e-3:
        return
    b2 = min(b2, 0.99 - b1)
    triangles = np.array([[0, 1, 2]], np.int32)
    u, v, *t = surface_uv(MESH, 0, 0.0, 0.0, 0.0, np.zeros(4), b1, b2, vertices,
                          triangles, 0, corner_uvs)
    pu, pv = np.array(t[:3]), np.array(t[3:])
    for k in (1, 2):
        du, dv = corner_uvs[0, k] - corner_uvs[0, 0]
        assert np.allclose(du * pu + dv * pv, vertices[k] - vertices[0], atol=1e-9 / abs(det))
    b0 = 1 - b1 - b2
    assert np.allclose((u, v), b0 * corner_uvs[0, 0] + b1 * corner_uvs[0, 1] + b2 * corner_uvs[0, 2])


# -- pictures ----------------------------------------------------------------------------
QUADRANTS = {(False, True): (1.0, 0.0, 0.0), (True, True): (0.0, 1.0, 0.0),  # (right, top)
             (False, False): (0.0, 0.0, 1.0), (True, False): (1.0, 1.0, 1.0)}


def write_png(path, rows):
    Image.fromarray(np.asarray(rows, np.uint8)).save(path)


def quadrant_png(path, n=8):
    """Red top left, green top right, blue bottom left, white bottom right."""
    image = np.zeros((n, n, 3))
    for (right, top), colour in QUADRANTS.items():
        image[(slice(0, n // 2) if top else slice(n // 2, n)),
              (slice(n // 2, n) if right else slice(0, n // 2))] = colour
    write_png(path, 255 * image)


def ray_through(x, y, size, fov):
    t = math.tan(math.radians(fov) / 2)
    d = np.array([(2 * (x + 0.5) / size - 1) * t, (1 - 2 * (y + 0.5) / size) * t, -1.0])
    return d / np.linalg.norm(d)


SIZE, FOV = 24, 30
FACING = """
m = gr.material({{1, 1, 1}}, {{0, 0, 0}}, 0)
{setup}
root = gr.node('root')
{geometry}
root:add_child(g)
g:set_material(m)
gr.render(root, 'out.png', {size}, {size}, {{0.5, 0.5, 3}}, {{0, 0, -1}}, {{0, 1, 0}}, {fov},
          {{{ambient}}}, {{{lights}}})
"""
CUBE = "g = gr.cube('g')"
QUAD_MESH = """g = gr.fullmesh('g', false, {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}},
                {{0, 0}, {1, 0}, {1, 1}, {0, 1}}, {}, {{0, 1, 2, 3}}, {{0, 1, 2, 3}}, {})"""


def facing_scene(setup, geometry=CUBE, ambient="1, 1, 1", lights=""):
    return FACING.format(setup=setup, geometry=geometry, size=SIZE, fov=FOV,
                         ambient=ambient, lights=lights)


def facing_hits():
    """(x, y, p) of every pixel of facing_scene, p where its ray meets the plane z = 1
    of the face (u = x, v = y there)."""
    for y in range(SIZE):
        for x in range(SIZE):
            d = ray_through(x, y, SIZE, FOV)
            yield x, y, np.array([0.5, 0.5, 3.0]) + (-2.0 / d[2]) * d


BUMP_LIGHT = np.array([-2.0, 1.0, 4.0])


def bump_scene(setup, geometry=CUBE):
    """facing_scene lit by one white point light at BUMP_LIGHT, no ambient."""
    light = f"gr.light({{{BUMP_LIGHT[0]}, {BUMP_LIGHT[1]}, {BUMP_LIGHT[2]}}}, {{1, 1, 1}}, {{1, 0, 0}})"
    return facing_scene(setup, geometry, ambient="0, 0, 0", lights=light)


def diffuse(n, p, light=BUMP_LIGHT):
    to_light = (light - p) / np.linalg.norm(light - p)
    return max(0.0, n @ to_light)


@pytest.mark.parametrize("geometry, margin", [(CUBE, 0.0), (QUAD_MESH, 1 / 16)],
                         ids=["cube face", "fullmesh uvs"])
def test_a_bitmap_shows_upright_on_a_face(tmp_path, geometry, margin):
    """Lit by ambient 1 alone, each pixel is the texture at the (u, v) where its ray
    meets the face z = 1 (u = x, v = y): the image's top left quadrant is at the
    face's top left. A cube face stops at the image's edges; a mesh's uvs repeat, so
    its border blends with the far edge and is left out."""
    quadrant_png(tmp_path / "quad.png")
    image, stats = render_text(tmp_path, facing_scene(
        "m:set_texture(gr.bitmap_texture('quad.png'))", geometry))
    assert "apply_textures" in stats.stages_ran
    checked = 0
    for x, y, (u, v, _) in facing_hits():
        inside = margin + 1e-9 < u < 1 - margin - 1e-9 and margin + 1e-9 < v < 1 - margin - 1e-9
        if not inside or abs(u - 0.5) < 1 / 16 or abs(v - 0.5) < 1 / 16:
            continue  # (between texel centres of two quadrants the colours blend)
        assert np.allclose(image[y, x], QUADRANTS[(u > 0.5, v > 0.5)], atol=1e-12), (x, y, u, v)
        checked += 1
    assert checked > SIZE * SIZE // 3


SLOPE = 256 / 255  # ∂B/∂u of ramp.png: 1/255 a texel over 256 texels


def ramp_png(path):
    """A bump map rising by 1/255 per texel across its 256 columns, the same in every row."""
    write_png(path, np.tile(np.arange(256), (4, 1))[..., None].repeat(3, axis=2))


def camera_ray(eye, view, up, fov, size, x, y):
    """The ray through pixel (x, y)'s centre of a square image, as gr.render aims it."""
    w = np.asarray(view, float) / np.linalg.norm(view)
    right = np.cross(w, up)
    right /= np.linalg.norm(right)
    t = math.tan(math.radians(fov) / 2)
    d = w + (2 * (x + 0.5) / size - 1) * t * right + (1 - 2 * (y + 0.5) / size) * t * np.cross(right, w)
    return np.asarray(eye, float), d / np.linalg.norm(d)


def check_tilt(image, n, uv_of, margin):
    """Each pixel whose (u, v) = uv_of(p) lies margin inside the unit square is lit as the
    normal n would light it."""
    n = n / np.linalg.norm(n)
    checked = 0
    for x, y, p in facing_hits():
        u, v = uv_of(p)
        if not (margin < u < 1 - margin and 1e-6 < v < 1 - 1e-6):
            continue  # (near the u edges the ramp is flat, clamped, or meets its other end)
        assert np.allclose(image[y, x], diffuse(n, p), atol=1e-9), (x, y)
        checked += 1
    assert checked > SIZE * SIZE // 4


def test_a_ramp_bump_map_tilts_the_normal_by_its_slope(tmp_path):
    """The ramp on the face z = 1 (∂p/∂u = (1, 0, 0)): n' = normalise((0, 0, 1) −
    (256/255, 0, 0)), the diffuse light of each pixel computed by hand from a point light."""
    ramp_png(tmp_path / "ramp.png")
    image, _ = render_text(tmp_path, bump_scene("m:set_bump(gr.bitmap_texture('ramp.png'))"))
    check_tilt(image, np.array([-SLOPE, 0.0, 1.0]), lambda p: p[:2], 2 / 256)


def test_a_bump_on_skewed_tangents_solves_for_the_surface_gradient(tmp_path):
    """A gr.fullmesh parallelogram whose uvs make ∂p/∂u = (1, 0, 0), ∂p/∂v = (½, 1, 0):
    the surface gradient g with g·∂p/∂u = 256/255, g·∂p/∂v = 0 is 256/255·(1, −½, 0)
    (taking fu·∂p/∂u alone, without the metric, would tilt along x only)."""
    ramp_png(tmp_path / "ramp.png")
    mesh = """g = gr.fullmesh('g', false, {{0, 0, 1}, {1, 0, 1}, {1.5, 1, 1}, {0.5, 1, 1}},
                {{0, 0}, {1, 0}, {1, 1}, {0, 1}}, {}, {{0, 1, 2, 3}}, {{0, 1, 2, 3}}, {})"""
    image, _ = render_text(tmp_path, bump_scene("m:set_bump(gr.bitmap_texture('ramp.png'))", mesh))
    check_tilt(image, np.array([-SLOPE, SLOPE / 2, 1.0]), lambda p: (p[0] - 0.5 * p[1], p[1]),
               3 / 256)


def test_bumps_seen_from_inside_are_dents(tmp_path):
    """From inside the cube, looking at its face z = 1: the heights still rise outward
    (+z), so the normal facing the ray, (0, 0, −1), tilts the other way in x than
    seen from outside: normalise((0, 0, −1) + (256/255, 0, 0))."""
    ramp_png(tmp_path / "ramp.png")
    light = np.array([0.3, 0.6, 0.4])
    eye, view, up, fov, size = (0.5, 0.5, 0.3), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0), 60, 16
    image, _ = render_text(tmp_path, f"""
m = gr.material({{1, 1, 1}}, {{0, 0, 0}}, 0)
m:set_bump(gr.bitmap_texture('ramp.png'))
root = gr.node('root')
g = gr.cube('g')
g:set_material(m)
root:add_child(g)
gr.render(root, 'out.png', {size}, {size}, {{0.5, 0.5, 0.3}}, {{0, 0, 1}}, {{0, 1, 0}}, {fov},
          {{0, 0, 0}}, {{gr.light({{{light[0]}, {light[1]}, {light[2]}}}, {{1, 1, 1}}, {{1, 0, 0}})}})
""")
    n = np.array([SLOPE, 0.0, -1.0])
    n /= np.linalg.norm(n)
    checked = 0
    for y in range(size):
        for x in range(size):
            o, d = camera_ray(eye, view, up, fov, size, x, y)
            p = o + (1.0 - o[2]) / d[2] * d
            if not (2 / 256 < p[0] < 1 - 2 / 256 and 0 < p[1] < 1):
                continue
            assert np.allclose(image[y, x], diffuse(n, p, light), atol=1e-9), (x, y)
            checked += 1
    assert checked > size * size // 2


def test_periodic_coordinates_are_the_ones_that_go_round():
    from rtpy.scene.nodes import BOX, CONE, CYLINDER, PLANE, SPHERE, TORUS
    from rtpy.shapes.cylinder import BOTTOM, SIDE, TOP
    from rtpy.shading.textures import periodic
    assert periodic(SPHERE, 0) == (True, False)
    assert periodic(TORUS, 0) == (True, True) and periodic(MESH, 3) == (True, True)
    for kind in (CYLINDER, CONE):
        assert periodic(kind, SIDE) == (True, False)
        assert periodic(kind, TOP) == periodic(kind, BOTTOM) == (False, True)
    assert all(periodic(BOX, face) == (False, False) for face in range(6))
    assert periodic(PLANE, 0) == periodic(PLANE, 1) == (False, False)


def test_a_checkerboard_floor_at_y_0_has_no_rounding_noise(tmp_path):
    """The floor y = 0 lies on a cell boundary of the world checkerboard: every point
    of it is read just below (the side away from the camera), in the cells
    ⌊x⌋ + (−1) + ⌊z⌋, whatever the rounding of its hit points' y."""
    size, fov = 40, 60
    eye = np.array([0.3, 2.0, 3.0])
    view = np.array([0.0, -2.0, -3.0])
    image, _ = render_text(tmp_path, f"""
m = gr.material({{1, 1, 1}}, {{0, 0, 0}}, 0)
m:set_texture(gr.checkerboard_texture({{1, 1, 1}}, {{0, 0, 0}}, 'w', 1))
root = gr.node('root')
f = gr.plane('f')
f:scale(20, 1, 20)
f:set_material(m)
root:add_child(f)
gr.render(root, 'out.png', {size}, {size}, {{{eye[0]}, {eye[1]}, {eye[2]}}},
          {{{view[0]}, {view[1]}, {view[2]}}}, {{0, 1, 0}}, {fov}, {{1, 1, 1}}, {{}})
""")
    checked = 0
    for y in range(size):
        for x in range(size):
            _, d = camera_ray(eye, view, (0, 1, 0), fov, size, x, y)
            if d[1] >= 0:
                continue
            p = eye - eye[1] / d[1] * d
            if abs(p[0]) > 19 or abs(p[2]) > 19 or min(abs(p[0] - round(p[0])), abs(p[2] - round(p[2]))) < 1e-3:
                continue
            colour = 0.0 if (math.floor(p[0]) - 1 + math.floor(p[2])) % 2 else 1.0
            assert np.allclose(image[y, x], colour), (x, y, p)
            checked += 1
    assert checked > size * size // 3


SOLID_SPHERE = """
m = gr.material({{1, 1, 1}}, {{0, 0, 0}}, 0)
m:set_texture(gr.checkerboard_texture({{1, 1, 1}}, {{0.1, 0.2, 0.3}}, '{space}', 2))
root = gr.node('root')
{geometry}
g:set_material(m)
root:add_child(g)
gr.render(root, 'out.png', 20, 20, {{{ex}, {ey}, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 40, {{1, 1, 1}}, {{}})
"""


def solid_render(tmp_path, space, geometry, eye=(0.0, 0.0)):
    return render_text(tmp_path, SOLID_SPHERE.format(space=space, geometry=geometry,
                                                     ex=eye[0], ey=eye[1]))[0]


def test_a_local_texture_moves_with_its_node_and_a_world_one_does_not(tmp_path):
    here = "g = gr.nh_sphere('g', {0, 0, 0}, 1.3)"
    moved = "g = gr.nh_sphere('g', {0, 0, 0}, 1.3)\ng:translate(0.37, 0.21, 0)"
    local = solid_render(tmp_path, "l", here)
    assert np.allclose(solid_render(tmp_path, "l", moved, eye=(0.37, 0.21)), local)
    assert not np.allclose(solid_render(tmp_path, "w", moved, eye=(0.37, 0.21)), local)
    assert len(np.unique(local.reshape(-1, 3), axis=0)) >= 3  # checks and the sky


def test_local_means_the_nodes_frame_not_the_primitives(tmp_path):
    """gr.nh_sphere's centre and radius are the primitive's own placement, not a node
    transform: in an untransformed node 'l' is 'w' (in the canonical unit sphere's
    frame the checks would be 1/1.3 the size); a CSG operand's own transforms are in
    its solid's frame, so a solid texture runs through the whole solid."""
    sphere = "g = gr.nh_sphere('g', {0.2, 0.1, 0}, 1.3)"
    assert np.allclose(solid_render(tmp_path, "l", sphere), solid_render(tmp_path, "w", sphere))
    solid = """a = gr.nh_sphere('a', {0, 0, 0}, 1)
b = gr.sphere('b')
b:translate(0.8, 0.3, 0)
g = gr.csg('g', 'u', a, b)"""
    assert np.allclose(solid_render(tmp_path, "l", solid), solid_render(tmp_path, "w", solid))
    turned = solid.replace("g = gr.csg('g', 'u', a, b)", "g = gr.csg('g', 'u', a, b)\ng:rotate('z', 30)")
    assert not np.allclose(solid_render(tmp_path, "l", turned), solid_render(tmp_path, "w", turned))


LIT_SPHERE = """
m = gr.material({{0.2, 0.2, 0.2}}, {{0.5, 0.4, 0.3}}, 25)
{setup}
root = gr.node('root')
s = gr.nh_sphere('s', {{0, 0, 0}}, 1)
s:rotate('x', 30)
s:set_material(m)
root:add_child(s)
gr.render(root, 'out.png', 16, 16, {{0, 0, 4}}, {{0, 0, -1}}, {{0, 1, 0}}, 40, {{0.3, 0.3, 0.3}},
          {{gr.light({{2, 3, 4}}, {{1, 1, 1}}, {{1, 0, 0}})}})
"""


@pytest.mark.parametrize("setup", [
    "m:set_texture(gr.bitmap_texture('grey.png'))",
    "m:set_bump(gr.bitmap_texture('grey.png'))",
    "m:set_bump(gr.checkerboard_texture({0.4, 0.4, 0.4}, {0.4, 0.4, 0.4}, 'l', 3))",
    "m:set_texture(gr.marble_texture({0.2, 0.2, 0.2}, {0.2, 0.2, 0.2}, {0.2, 0.2, 0.2}, 'w', 1, 2, 3))",
], ids=["kd image", "flat bump", "flat solid bump", "kd marble"])
def test_a_texture_that_changes_nothing_leaves_the_picture_alone(tmp_path, setup):
    """A texture of the material's own kd everywhere, or a bump map with no slope: the
    texture stage runs and the picture is the untextured one, lights and specular
    highlights included."""
    write_png(tmp_path / "grey.png", np.full((3, 5, 3), 51))  # 51/255 = 0.2
    plain, plain_stats = render_text(tmp_path, LIT_SPHERE.format(setup=""))
    textured, stats = render_text(tmp_path, LIT_SPHERE.format(setup=setup))
    assert "apply_textures" in stats.stages_ran and "apply_textures" not in plain_stats.stages_ran
    assert np.allclose(textured, plain, atol=1e-12)


def test_a_bump_map_changes_the_lit_picture(tmp_path):
    write_png(tmp_path / "dots.png", 255 * (np.indices((16, 16)).sum(axis=0) % 4 == 0)[..., None].repeat(3, 2))
    plain, _ = render_text(tmp_path, LIT_SPHERE.format(setup=""))
    for setup in ("m:set_bump(gr.bitmap_texture('dots.png'))",
                  "m:set_bump(gr.simplenoise_texture({1, 1, 1}, {0, 0, 0}, 'l', 4))"):
        bumped, _ = render_text(tmp_path, LIT_SPHERE.format(setup=setup))
        changed = np.abs(bumped - plain).max(axis=2) > 1e-3
        assert changed.sum() > 20, setup
        # (the sky is not touched)
        assert np.allclose(bumped[0, 0], plain[0, 0])


def test_an_unused_texture_runs_no_stage(tmp_path):
    _, stats = render_text(tmp_path, LIT_SPHERE.format(
        setup="unused = gr.material({1, 1, 1}, {0, 0, 0}, 0)\n"
              "unused:set_texture(gr.checkerboard_texture({1, 1, 1}, {0, 0, 0}, 'w', 1))"))
    assert "apply_textures" not in stats.stages_ran


def face_pixels():
    """(x, y, p) of the pixels of facing_scene whose ray meets the cube's face z = 1 inside."""
    for x, y, p in facing_hits():
        if 1e-6 < p[0] < 1 - 1e-6 and 1e-6 < p[1] < 1 - 1e-6:
            yield x, y, p


def test_a_solid_bump_tilts_the_normal_by_its_tangential_gradient(tmp_path):
    """A world noise bump on the face z = 1: n' = normalise(n − (∇B − (∇B·n) n)), ∇B
    by a difference quotient of B = mean colour = 1 − (noise(3p) + 1)/2 taken here;
    the part of ∇B along the normal (which the noise has) must not tilt it."""
    scale = 3.0
    image, _ = render_text(tmp_path, bump_scene(
        f"m:set_bump(gr.simplenoise_texture({{1, 1, 1}}, {{0, 0, 0}}, 'w', {scale}))"))
    colours = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])

    def height(q):
        return np.mean(solid_colour(SIMPLENOISE, colours, scale, 0.0, 0, *q))

    n = np.array([0.0, 0.0, 1.0])
    checked = normal_part = 0
    for x, y, p in face_pixels():
        h = 1e-6
        g = np.array([(height(p + h * e) - height(p - h * e)) / (2 * h) for e in np.eye(3)])
        normal_part = max(normal_part, abs(g @ n))
        tilted = n - (g - (g @ n) * n)
        tilted /= np.linalg.norm(tilted)
        assert np.allclose(image[y, x], diffuse(tilted, p), atol=1e-6), (x, y, p)
        checked += 1
    assert checked > SIZE * SIZE // 3 and normal_part > 0.3  # (the test means something)


def test_a_bitmap_bump_differences_are_one_texel_apart_in_v(tmp_path):
    """A bump image 2 texels wide and 8 high, constant along u, its rows random greys:
    ∂B/∂v = (B(v + 1/8) − B(v − 1/8)) / (2/8), B the rows' clamped linear blend between
    texel centres, so n' = normalise(0, −∂B/∂v, 1) on the face (∂p/∂v = (0, 1, 0))."""
    w, h = 2, 8
    rows = np.random.default_rng(11).integers(90, 166, h)  # top row first
    write_png(tmp_path / "rows.png", np.repeat(rows[:, None, None], w, 1).repeat(3, 2))
    image, _ = render_text(tmp_path, bump_scene("m:set_bump(gr.bitmap_texture('rows.png'))"))
    bottom_up = rows[::-1] / 255.0

    def height(v):  # (np.interp clamps to the end values, as a box face does)
        return np.interp(v * h - 0.5, np.arange(h), bottom_up)

    checked = 0
    for x, y, p in face_pixels():
        v = p[1]
        fv = (height(v + 1 / h) - height(v - 1 / h)) / (2 / h)
        n = np.array([0.0, -fv, 1.0])
        n /= np.linalg.norm(n)
        assert np.allclose(image[y, x], diffuse(n, p), atol=1e-9), (x, y, v)
        checked += 1
    assert checked > SIZE * SIZE // 3


SCENES = Path(__file__).resolve().parents[2] / "scenes"


def test_the_textures_scene_renders_every_texture_without_nan():
    """scenes/textures.lua, small: every pixel finite, the texture stage ran and the
    statistics say so, and the textures show (the picture differs from the same scene
    with them taken off)."""
    from rtpy.lua.runtime import load_scene
    from rtpy.render.loop import render
    from rtpy.render.options import RenderOptions
    job = load_scene(SCENES / "textures.lua", echo=lambda *a: None)[0]
    image, stats = render(job, RenderOptions(size=(64, 40)))
    assert np.isfinite(image).all() and "apply_textures" in stats.stages_ran
    assert ("Textures:                    6 (1 checkerboard, 2 bitmap, 1 marble, 1 woodgrain, "
            "1 simplenoise), 2 as bump maps (apply_textures)") in stats.report().splitlines()
    for inst in job.instances:
        inst.material.texture = inst.material.bump = None
    plain, plain_stats = render(job, RenderOptions(size=(64, 40)))
    assert "apply_textures" not in plain_stats.stages_ran and "Textures" not in plain_stats.report()
    assert (np.abs(image - plain).max(axis=2) > 0.02).mean() > 0.3
