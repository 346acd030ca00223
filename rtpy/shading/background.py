"""What a ray that hits nothing sees: a sky gradient over world height.

    background(d) = (1 − s)·HORIZON + s·ZENITH,   s = clamp(d_y, 0, 1)
    below the horizon (d_y < 0):  (1 − s')·HORIZON + s'·GROUND,  s' = clamp(−2·d_y, 0, 1)

so every miss is defined by its direction alone (reflected rays see the same
sky as the camera) and the course's "not a flat colour" holds.
"""
from ..jit import scalar

ZENITH = (0.10, 0.22, 0.50)
HORIZON = (0.62, 0.72, 0.86)
GROUND = (0.22, 0.20, 0.24)


@scalar
def sky(dy):
    """The background colour (r, g, b) along a unit direction of height dy."""
    if dy >= 0.0:
        s = min(dy, 1.0)
        far = ZENITH
    else:
        s = min(-2.0 * dy, 1.0)
        far = GROUND
    return ((1.0 - s) * HORIZON[0] + s * far[0], (1.0 - s) * HORIZON[1] + s * far[1],
            (1.0 - s) * HORIZON[2] + s * far[2])


@scalar
def add_background(radiance, slot, weight, direction, inst):
    """radiance[slot[r]] += weight[r] · sky(direction[r]) for every ray r that hit nothing
    (inst[r] < 0). Serial, as `render/accumulate.py`: two rays may share a slot."""
    for r in range(inst.shape[0]):
        if inst[r] < 0:
            c0, c1, c2 = sky(direction[r, 1])
            s = slot[r]
            radiance[s, 0] += weight[r, 0] * c0
            radiance[s, 1] += weight[r, 1] * c1
            radiance[s, 2] += weight[r, 2] * c2
