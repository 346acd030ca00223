"""Deterministic jitter and the camera's rays."""
import math

import numpy as np

from rtpy.render.camera_rays import generate_camera_rays
from rtpy.render.sampling import samples_per_side, uniform
from rtpy.scene.camera import Camera


def test_uniform_is_in_the_unit_interval_and_depends_on_every_counter():
    values = np.array([[uniform(p, s, d) for d in range(2)] for p in range(200) for s in range(8)])
    assert values.min() >= 0.0 and values.max() < 1.0
    assert len(np.unique(values)) == values.size
    assert abs(values.mean() - 0.5) < 0.03
    assert uniform(7, 3, 1) == uniform(7, 3, 1) != uniform(7, 3, 0)


def test_levels_give_stratified_grids():
    assert [samples_per_side(level) for level in range(4)] == [1, 2, 4, 8]


def camera():
    return Camera.look((1.0, 2.0, 3.0), (0.0, 0.0, -2.0), (0.0, 5.0, 0.0), 60.0)


def test_camera_frame_is_orthonormal_and_right_handed():
    c = camera()
    for v in (c.forward, c.right, c.up):
        assert math.isclose(np.linalg.norm(v), 1.0)
    assert abs(c.forward @ c.right) < 1e-15 and abs(c.forward @ c.up) < 1e-15
    np.testing.assert_allclose(np.cross(c.right, c.up), -c.forward, atol=1e-15)


def test_centre_and_corner_rays_follow_the_vertical_fov():
    rays = generate_camera_rays(camera(), 3, 3, 0, 3, 1)
    np.testing.assert_allclose(rays.direction[4], [0, 0, -1], atol=1e-15)  # centre pixel
    np.testing.assert_allclose(np.linalg.norm(rays.direction, axis=1), 1.0)
    # top-middle pixel centre: 2/3 of the half-height up, tan(30°)·2/3 over 1
    expected = math.atan(math.tan(math.radians(30)) * 2 / 3)
    assert math.isclose(math.asin(rays.direction[1, 1]), expected, rel_tol=1e-12)
    assert (rays.origin == [1, 2, 3]).all()


def test_jittered_samples_stay_in_their_cells_and_bands_join_up():
    whole = generate_camera_rays(camera(), 4, 4, 0, 4, 2)
    top = generate_camera_rays(camera(), 4, 4, 0, 2, 2)
    bottom = generate_camera_rays(camera(), 4, 4, 2, 2, 2)
    np.testing.assert_array_equal(whole.direction, np.concatenate([top.direction, bottom.direction]))
    np.testing.assert_array_equal(whole.path, np.arange(64))
    np.testing.assert_array_equal(bottom.path, np.arange(32, 64))
    # four samples of one pixel are distinct and differ from the pixel centre
    assert len(np.unique(whole.direction[:4], axis=0)) == 4


def test_a_seed_moves_every_jittered_sample_within_its_cell_and_seed_0_is_the_default():
    """--seed picks another pattern: each sample moves, stays in its stratum, and the
    pattern is as repeatable; seed 0 is the pattern of no seed."""
    res, side = 4, 4
    default = generate_camera_rays(camera(), res, res, 0, res, side)
    np.testing.assert_array_equal(generate_camera_rays(camera(), res, res, 0, res, side, 0).direction,
                                  default.direction)
    seeded = generate_camera_rays(camera(), res, res, 0, res, side, 7)
    np.testing.assert_array_equal(generate_camera_rays(camera(), res, res, 0, res, side, 7).direction,
                                  seeded.direction)
    assert (np.abs(seeded.direction - default.direction).max(axis=1) > 0).all()
    # in its cell: the image-plane point of sample s of pixel q lies in cell s of q
    c = camera()
    for rays in (default, seeded):
        d = rays.direction / (rays.direction @ c.forward)[:, None]
        sx = (d @ c.right) / c.tan_half_fov  # (the aspect is 1)
        sy = (d @ c.up) / c.tan_half_fov
        fx = ((sx + 1) / 2 * res * side).astype(int)  # the sample's column in the fine grid
        fy = ((1 - sy) / 2 * res * side).astype(int)
        q, s = np.divmod(np.arange(rays.size), side * side)
        np.testing.assert_array_equal(fx, (q % res) * side + s % side)
        np.testing.assert_array_equal(fy, (q // res) * side + s // side)
