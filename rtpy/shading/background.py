"""What a ray that hits nothing sees: a sky gradient over world height.

    background(d) = (1 − s)·HORIZON + s·ZENITH,   s = clamp(d_y, 0, 1)
    below the horizon (d_y < 0):  (1 − s')·HORIZON + s'·GROUND,  s' = clamp(−d_y, 0, 1)·2

so every miss is defined by its direction alone (reflected rays see the same
sky as the camera) and the course's "not a flat colour" holds.
"""
import numpy as np

ZENITH = np.array([0.10, 0.22, 0.50])
HORIZON = np.array([0.62, 0.72, 0.86])
GROUND = np.array([0.22, 0.20, 0.24])


def background(direction: np.ndarray) -> np.ndarray:
    """Colours (n, 3) for unit directions (n, 3)."""
    y = direction[:, 1:2]
    up = np.clip(y, 0.0, 1.0)
    down = np.clip(-2.0 * y, 0.0, 1.0)
    return np.where(y >= 0, (1 - up) * HORIZON + up * ZENITH, (1 - down) * HORIZON + down * GROUND)
