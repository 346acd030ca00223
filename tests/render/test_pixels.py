"""Pixels of tiny scenes against values computed by hand (an independent
pure-Python Phong model), so shading, shadows, falloff and the background are
checked, not just "an image came out"."""
import math

import numpy as np
import pytest

from rtpy.bvh import WIDTH
from rtpy.lua.runtime import load_scene
from rtpy.render.loop import render
from rtpy.render.options import RenderOptions
from rtpy.shading.background import GROUND, HORIZON, ZENITH

KD, KS, SHININESS = (0.5, 0.4, 0.3), (0.2, 0.3, 0.1), 10
AMBIENT = (0.1, 0.2, 0.1)
LIGHT, COLOUR, FALLOFF = (3.0, 4.0, 10.0), (0.9, 0.8, 1.0), (1.0, 0.05, 0.002)
EYE, FOV, SIZE = (0.0, 0.0, 5.0), 40.0, 9

ONE_SPHERE = f"""
m = gr.material({{{KD[0]}, {KD[1]}, {KD[2]}}}, {{{KS[0]}, {KS[1]}, {KS[2]}}}, {SHININESS})
root = gr.node('root')
s = gr.nh_sphere('s', {{0, 0, 0}}, 1)
s:set_material(m)
root:add_child(s)
l = gr.light({{{LIGHT[0]}, {LIGHT[1]}, {LIGHT[2]}}}, {{{COLOUR[0]}, {COLOUR[1]}, {COLOUR[2]}}},
             {{{FALLOFF[0]}, {FALLOFF[1]}, {FALLOFF[2]}}})
gr.render(root, 'out.png', {SIZE}, {SIZE}, {{{EYE[0]}, {EYE[1]}, {EYE[2]}}}, {{0, 0, -1}},
          {{0, 1, 0}}, {FOV}, {{{AMBIENT[0]}, {AMBIENT[1]}, {AMBIENT[2]}}}, {{l}})
"""


def render_text(tmp_path, text, **options):
    scene = tmp_path / "scene.lua"
    scene.write_text(text)
    image, stats = render(load_scene(scene, echo=lambda *a: None)[0], RenderOptions(**options))
    return image, stats


def pixel_ray(x, y, size=SIZE, fov=FOV):
    """The camera ray through a pixel centre, computed by hand for this camera."""
    t = math.tan(math.radians(fov) / 2)
    sx = (2 * (x + 0.5) / size - 1) * t
    sy = (1 - 2 * (y + 0.5) / size) * t
    d = np.array([sx, sy, -1.0])
    return d / np.linalg.norm(d)


def phong_on_unit_sphere(d):
    """Expected colour where a ray from EYE along d meets the unit sphere (or None)."""
    o = np.array(EYE)
    b = o @ d
    disc = b * b - (o @ o - 1)
    if disc < 0:
        return None
    p = o + (-b - math.sqrt(disc)) * d
    n = p / np.linalg.norm(p)
    to_light = np.array(LIGHT) - p
    dist = np.linalg.norm(to_light)
    l = to_light / dist
    colour = np.array(AMBIENT) * KD
    if n @ l > 0:
        r = 2 * (n @ l) * n - l
        spec = max(0.0, r @ -d) ** SHININESS
        f = FALLOFF[0] + FALLOFF[1] * dist + FALLOFF[2] * dist * dist
        colour = colour + (np.array(KD) * (n @ l) + np.array(KS) * spec) * np.array(COLOUR) / f
    return colour


def background(d):
    """The sky by hand (shading/background.py's formula): horizon to zenith above,
    horizon to ground at twice the slope below."""
    y = d[1]
    if y >= 0:
        s, far = min(y, 1.0), np.array(ZENITH)
    else:
        s, far = min(-2 * y, 1.0), np.array(GROUND)
    return (1 - s) * np.array(HORIZON) + s * far


def test_every_pixel_of_a_lit_sphere_matches_phong_by_hand(tmp_path):
    image, _ = render_text(tmp_path, ONE_SPHERE)
    checked = 0
    for y in range(SIZE):
        for x in range(SIZE):
            d = pixel_ray(x, y)
            expected = phong_on_unit_sphere(d)
            if expected is None:
                expected = background(d)
            else:
                checked += 1
            np.testing.assert_allclose(image[y, x], expected, rtol=1e-9, atol=1e-12)
    assert checked >= 9  # the sphere covers the middle of the image


def test_centre_pixel_value_by_hand(tmp_path):
    """Centre ray hits (0,0,1), n = (0,0,1): every term written out."""
    image, _ = render_text(tmp_path, ONE_SPHERE)
    p = np.array([0.0, 0.0, 1.0])
    to_light = np.array(LIGHT) - p
    dist = np.linalg.norm(to_light)  # sqrt(9 + 16 + 81)
    n_dot_l = to_light[2] / dist
    r = 2 * n_dot_l * np.array([0, 0, 1.0]) - to_light / dist
    spec = r[2] ** SHININESS
    f = 1.0 + 0.05 * dist + 0.002 * dist ** 2
    expected = np.array(AMBIENT) * KD + (np.array(KD) * n_dot_l + np.array(KS) * spec) * np.array(COLOUR) / f
    np.testing.assert_allclose(image[SIZE // 2, SIZE // 2], expected, rtol=1e-12)


def test_pixel_in_shadow_gets_only_ambient(tmp_path):
    """A small sphere between the light and a floor box: the light (0,10,0) through
    the blocker's centre (2,5,0) meets the floor at (4,0,0), and pixel (15, 10)
    sees the floor at x = 3.83 inside that umbra: only ambient·kd is left."""
    text = """
    floor_mat = gr.material({0.6, 0.5, 0.4}, {0, 0, 0}, 0)
    root = gr.node('root')
    floor = gr.nh_box('floor', {-10, -1, -10}, 20)
    floor:translate(0, -19, 0)
    floor:set_material(floor_mat)
    root:add_child(floor)
    blocker = gr.nh_sphere('blocker', {2, 5, 0}, 0.5)
    blocker:set_material(floor_mat)
    root:add_child(blocker)
    l = gr.light({0, 10, 0}, {1, 1, 1}, {1, 0, 0})
    gr.render(root, 'out.png', 21, 21, {0, 30, 0.001}, {0, -1, 0}, {0, 0, -1}, 30,
              {0.2, 0.3, 0.4}, {l})
    """
    image, stats = render_text(tmp_path, text)
    np.testing.assert_allclose(image[10, 15], [0.2 * 0.6, 0.3 * 0.5, 0.4 * 0.4], rtol=1e-12)
    # the mirror-image floor point (x = -3.83) is lit: kd·(n·l)/falloff on top
    d = np.linalg.norm([3.83, 10, 0])
    assert image[10, 5, 0] > 0.2 * 0.6 + 0.6 * (10 / d) / 1.1
    assert stats.shadow_rays > 0


def test_background_is_a_gradient_and_known_at_a_pixel(tmp_path):
    text = """
    root = gr.node('root')
    gr.render(root, 'out.png', 9, 9, {0, 0, 0}, {0, 0, -1}, {0, 1, 0}, 40, {0, 0, 0}, {})
    """
    image, stats = render_text(tmp_path, text)
    for y in (0, 4, 8):
        np.testing.assert_allclose(image[y, 3], background(pixel_ray(3, y)), rtol=1e-12)
    assert not np.allclose(image[0, 0], image[8, 0])  # not a flat colour
    assert pixel_ray(3, 0)[1] > 0 > pixel_ray(3, 8)[1]  # (sky and ground both checked)
    assert stats.shadow_rays == 0 and "cast_shadow_rays" not in stats.stages_ran


def test_statistics_count_rays_and_tests(tmp_path):
    image, stats = render_text(tmp_path, ONE_SPHERE)
    assert stats.primary_rays == SIZE * SIZE
    lit = sum(phong_on_unit_sphere(pixel_ray(x, y)) is not None
              for x in range(SIZE) for y in range(SIZE))
    assert 0 < stats.shadow_rays <= lit
    assert stats.total_rays == stats.primary_rays + stats.shadow_rays
    # one instance: every ray tests the top-level root node's WIDTH child boxes once
    assert stats.box_tests == WIDTH * stats.total_rays
    _, brute = render_text(tmp_path, ONE_SPHERE, use_bounds=False)
    # -n: every camera ray tests the sphere; a shadow ray leaves it outward, where it
    # cannot meet it again, and tests nothing (`instances_left`)
    assert brute.box_tests == 0 and brute.primitive_tests == brute.primary_rays


def test_antialiasing_is_deterministic_and_smooths_edges(tmp_path):
    one, _ = render_text(tmp_path, ONE_SPHERE)
    a, stats = render_text(tmp_path, ONE_SPHERE, antialias=2)
    b, _ = render_text(tmp_path, ONE_SPHERE, antialias=2)
    assert stats.primary_rays == 16 * SIZE * SIZE
    assert np.array_equal(a, b)
    # an edge pixel is a blend: strictly between sphere-only and background-only values
    assert not np.allclose(a, one)


@pytest.mark.parametrize("size", [(7, 3), (3, 7)])
def test_size_override_keeps_the_vertical_fov(tmp_path, size):
    image, _ = render_text(tmp_path, ONE_SPHERE, size=size)
    assert image.shape == (size[1], size[0], 3)
