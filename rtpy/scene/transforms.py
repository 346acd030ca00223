"""4x4 affine matrices for node:translate, node:scale and node:rotate.

A node records its transform calls in order; the scene's era decides how they
compose (SPEC.md "Two eras, two transform orders"):

    2005 era:  M = T1 · T2 · ... · Tn   (each new transform on the right)
    2015 era:  M = Tn · ... · T2 · T1   (each new transform on the left)
"""
import math

import numpy as np

OLD_ERA = "2005"
MODERN_ERA = "2015"


def translation(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def scaling(x: float, y: float, z: float) -> np.ndarray:
    return np.diag([x, y, z, 1.0])


def rotation(axis: str, degrees: float) -> np.ndarray:
    """Right-handed rotation about a coordinate axis ('x', 'y' or 'z', either case)."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis.lower()]
    m = np.eye(4)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def compose(ops: list, era: str) -> np.ndarray:
    """The node matrix from its transform calls, in call order, for an era."""
    m = np.eye(4)
    for op in ops:
        m = m @ op if era == OLD_ERA else op @ m
    return m
