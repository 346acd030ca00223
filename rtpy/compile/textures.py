"""Packing a scene's textures into arrays for the texture stage (shading/textures.py).

Texture k: kind[k] (scene/textures.py: BITMAP, CHECKERBOARD ...), space[k] (LOCAL or
WORLD), colour[k] (3, 3) its colours (unused rows zero), param[k] = (scale, stripes
per unit, octaves); a bitmap's pixels are rows pixel_offset[k] .. + width·height of
`pixels` (P, 3) uint8 (as the file has them: a quarter of the memory float32 would
take), its top row first, size[k] = (width, height) (0, 0 for a solid).
"""
from dataclasses import dataclass

import numpy as np

from ..scene.textures import BITMAP, LOCAL, TEXTURE_NAMES, BitmapTexture


@dataclass(frozen=True)
class TextureTable:
    kind: np.ndarray
    space: np.ndarray
    colour: np.ndarray
    param: np.ndarray
    size: np.ndarray
    pixel_offset: np.ndarray
    pixels: np.ndarray

    def describe(self, bumps: int) -> str:
        """'3 (2 bitmap, 1 marble), 1 as bump map' for the statistics."""
        names = [TEXTURE_NAMES[int(k)] for k in self.kind]
        kinds = ", ".join(f"{names.count(n)} {n}" for n in dict.fromkeys(names))
        return f"{len(names)} ({kinds})" + (f", {bumps} as bump map{'s' * (bumps != 1)}"
                                              if bumps else "")

    @property
    def arrays(self) -> tuple:
        """What the texture kernel takes, in this order."""
        return (self.kind, self.space, self.colour, self.param, self.size,
                self.pixel_offset, self.pixels)


def pack_textures(textures: list) -> TextureTable:
    n = len(textures)
    kind, space = np.zeros(n, np.int32), np.zeros(n, np.int32)
    colour, param = np.zeros((n, 3, 3)), np.zeros((n, 3))
    size, offset = np.zeros((n, 2), np.int32), np.zeros(n, np.int64)
    pixels, at = [np.zeros((1, 3), np.uint8)], 1
    for k, tex in enumerate(textures):
        if isinstance(tex, BitmapTexture):
            h, w, _ = tex.pixels.shape
            kind[k], space[k], size[k], offset[k] = BITMAP, LOCAL, (w, h), at
            pixels.append(tex.pixels.reshape(-1, 3))
            at += w * h
        else:
            kind[k], space[k] = tex.kind, tex.space
            colour[k, :len(tex.colours)] = tex.colours
            param[k] = tex.scale, tex.stripes, tex.octaves
    return TextureTable(kind, space, colour, param, size, offset,
                        np.concatenate(pixels))
