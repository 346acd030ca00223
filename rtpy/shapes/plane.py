"""The bounded plane of gr.plane(name): y = 0 for -1 <= x, z <= 1 (closed ranges, so
neighbouring patches share their edges; NUMERICS.md §5), two-sided.

For CSG it behaves as a solid of zero thickness: a line that crosses it enters and
leaves at the same t (the +y face toward a ray coming from above, then the -y
face), so hits come in pairs like every other primitive's and a plane in a union
or difference adds a zero-length span that regularisation drops. A ray with
d_y = 0 (in or parallel to the plane) misses: no 0·inf.
"""
import math

from ..jit import scalar

INF = math.inf
TOP_FACE, BOTTOM_FACE = 0, 1  # the +y and the -y face
PLANE_BOUNDS = ((-1.0, 0.0, -1.0), (1.0, 0.0, 1.0))


@scalar
def plane_hits(ox, oy, oz, dx, dy, dz):
    """(2, t, t, inf, inf, entry face, exit face, -1, -1), or n = 0."""
    if dy == 0.0:
        return 0, INF, INF, INF, INF, -1, -1, -1, -1
    t = -oy / dy
    x = ox + t * dx
    z = oz + t * dz
    if not (-1.0 <= x <= 1.0 and -1.0 <= z <= 1.0):
        return 0, INF, INF, INF, INF, -1, -1, -1, -1
    if dy < 0.0:
        return 2, t, t, INF, INF, TOP_FACE, BOTTOM_FACE, -1, -1
    return 2, t, t, INF, INF, BOTTOM_FACE, TOP_FACE, -1, -1


@scalar
def intersect_plane(ox, oy, oz, dx, dy, dz, t_max):
    """Nearest t in (0, t_max) and the face the ray meets (the one facing it)."""
    n, t, _, _, _, face, _, _, _ = plane_hits(ox, oy, oz, dx, dy, dz)
    if n > 0 and 0.0 < t < t_max:
        return t, face
    return INF, -1


@scalar
def plane_normal(face):
    return 0.0, (1.0 if face == TOP_FACE else -1.0), 0.0


@scalar
def plane_uv(x, y, z):
    """The manual's 'distance along the plane in each of the two defining directions',
    scaled to [0, 1]: u = (x + 1)/2 along +x, v = (1 − z)/2 along −z, so that seen
    from above (+y) with −z up the image is upright and ∂p/∂u × ∂p/∂v = +y."""
    return 0.5 * (x + 1.0), 0.5 * (1.0 - z)


@scalar
def plane_tangents(x, y, z):
    return 2.0, 0.0, 0.0, 0.0, 0.0, -2.0
