"""Textures of the scene graph (manual §3.6): a bitmap mapped by the surface's (u, v),
or a solid texture, a function of the point in object ('l') or world ('w') space.

`material:set_texture(t)` makes t the material's diffuse colour kd; `set_bump(t)`
makes t a height field that tilts the shading normal (docs/textures.md).
"""
from dataclasses import dataclass

import numpy as np

BITMAP, CHECKERBOARD, SIMPLENOISE, WOODGRAIN, MARBLE = 0, 1, 2, 3, 4
TEXTURE_NAMES = {BITMAP: "bitmap", CHECKERBOARD: "checkerboard", SIMPLENOISE: "simplenoise",
                 WOODGRAIN: "woodgrain", MARBLE: "marble"}
LOCAL, WORLD = 0, 1  # the coordinate system of a solid texture ('l', 'w')


@dataclass(frozen=True, eq=False)
class BitmapTexture:
    """gr.bitmap_texture(file): pixels (h, w, 3) uint8, the image's top row first (each
    value v is the colour v/255); (u, v) = (0, 0) is its bottom left corner."""
    name: str
    pixels: np.ndarray


@dataclass(frozen=True, eq=False)
class SolidTexture:
    """A solid texture: kind CHECKERBOARD, SIMPLENOISE, WOODGRAIN or MARBLE, its
    colours (two, or three for marble), space LOCAL or WORLD, the scale the point
    is multiplied by, and marble's stripes per unit and octaves."""
    kind: int
    colours: tuple
    space: int
    scale: float
    stripes: float = 0.0
    octaves: int = 0
