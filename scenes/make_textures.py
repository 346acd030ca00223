"""Draws the images scenes/textures.lua uses: bricks.png (colour) and
bricks-height.png (its bump map: bricks high, mortar low, with rounded edges).
Run from this folder: python make_textures.py"""
import numpy as np
from PIL import Image

SIZE, ROWS, COLUMNS, MORTAR = 256, 8, 4, 5  # pixels; bricks per side; mortar width

y, x = np.mgrid[0:SIZE, 0:SIZE].astype(float)
row = y // (SIZE / ROWS)
shift = np.where(row % 2 == 1, SIZE / COLUMNS / 2, 0.0)  # every other row half a brick on
bx = (x + shift) % (SIZE / COLUMNS)  # position inside a brick
by = y % (SIZE / ROWS)
edge = np.minimum.reduce([bx, SIZE / COLUMNS - bx, by, SIZE / ROWS - by])  # to the mortar
height = np.clip((edge - MORTAR / 2) / MORTAR, 0, 1) ** 0.5
rng = np.random.default_rng(488)
brick = rng.uniform(0.75, 1.0, (ROWS, COLUMNS + 1))[row.astype(int), ((x + shift) // (SIZE / COLUMNS)).astype(int)]
speckle = rng.uniform(0.9, 1.0, (SIZE, SIZE))
red = np.where(height > 0, brick * speckle, 0.8)
colour = np.stack([0.62 * red + 0.1, 0.25 * red + 0.12, 0.18 * red + 0.1], axis=-1)
colour = np.where(height[..., None] > 0, colour, 0.75 * speckle[..., None])
Image.fromarray((255 * colour).round().astype(np.uint8)).save("bricks.png")
Image.fromarray((255 * height).round().astype(np.uint8)).save("bricks-height.png")
