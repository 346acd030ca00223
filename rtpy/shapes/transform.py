"""A world-space ray in an instance's object space."""
from ..jit import inline_scalar


@inline_scalar
def to_object(ofw, i, ox, oy, oz, dx, dy, dz):
    """The ray in instance i's object space (direction not normalised, so t is kept)."""
    m = ofw[i]
    return (m[0, 0] * ox + m[0, 1] * oy + m[0, 2] * oz + m[0, 3],
            m[1, 0] * ox + m[1, 1] * oy + m[1, 2] * oz + m[1, 3],
            m[2, 0] * ox + m[2, 1] * oy + m[2, 2] * oz + m[2, 3],
            m[0, 0] * dx + m[0, 1] * dy + m[0, 2] * dz,
            m[1, 0] * dx + m[1, 1] * dy + m[1, 2] * dz,
            m[2, 0] * dx + m[2, 1] * dy + m[2, 2] * dz)
