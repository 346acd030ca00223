"""generate_camera_rays: the primary rays of a band of image rows.

Pixel (x, y), y down from the top row, sub-sample (i, j) of an n×n grid:

    u = (x + (i + ξ₁)/n) / W,   v = (y + (j + ξ₂)/n) / H
    d = normalise(forward + (2u − 1)·tan(fov/2)·(W/H)·right + (1 − 2v)·tan(fov/2)·up)

With n = 1 the ray goes through the pixel centre (ξ = ½); otherwise ξ is the
hash jitter of sampling.py: stratified, jittered, deterministic.
"""
import math

import numpy as np
from numba import prange

from ..jit import kernel
from ..scene.camera import Camera
from .records import RayBatch, nothing_left
from .sampling import salt, uniform


@kernel
def _camera_kernel(eye, forward, right, up, tan_half, width, height, row0, rows, side,
                   seed_salt, origin, direction):
    spp = side * side
    aspect = width / height
    for q in prange(rows * width):
        y = row0 + q // width
        x = q % width
        pixel = y * width + x
        for s in range(spp):
            if side == 1:
                jx, jy = 0.5, 0.5
            else:
                jx = (s % side + uniform(pixel, s, seed_salt)) / side
                jy = (s // side + uniform(pixel, s, seed_salt + 1)) / side
            sx = (2.0 * (x + jx) / width - 1.0) * tan_half * aspect
            sy = (1.0 - 2.0 * (y + jy) / height) * tan_half
            dx = forward[0] + sx * right[0] + sy * up[0]
            dy = forward[1] + sx * right[1] + sy * up[1]
            dz = forward[2] + sx * right[2] + sy * up[2]
            norm = math.sqrt(dx * dx + dy * dy + dz * dz)
            r = q * spp + s
            origin[r, 0], origin[r, 1], origin[r, 2] = eye[0], eye[1], eye[2]
            direction[r, 0], direction[r, 1], direction[r, 2] = dx / norm, dy / norm, dz / norm


def generate_camera_rays(camera: Camera, width: int, height: int, row0: int, rows: int,
                         side: int, seed: int = 0) -> RayBatch:
    """Rays of rows row0 .. row0+rows-1; ray q·spp + s is sample s of band pixel q.
    Its path id is its index among all the image's rays; `seed` picks the jitter."""
    n = rows * width * side * side
    origin, direction = np.empty((n, 3)), np.empty((n, 3))
    _camera_kernel(camera.eye, camera.forward, camera.right, camera.up, camera.tan_half_fov,
                   width, height, row0, rows, side, salt(seed), origin, direction)
    first = row0 * width * side * side
    return RayBatch(origin, direction, np.full(n, np.inf), np.arange(n, dtype=np.int64),
                    np.ones((n, 3)), np.arange(first, first + n, dtype=np.int64), nothing_left(n))
