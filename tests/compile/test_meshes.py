"""Mesh tables: the corner normals smooth shading interpolates."""
import warnings

import numpy as np
import pytest

from rtpy.compile.meshes import corner_normals
from rtpy.scene.nodes import MeshData

TETRA = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], float)
FACES = np.array([(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)], np.int32)


@pytest.mark.parametrize("scale", [1e-309, 1e-300, 1e-160, 1.0, 1e160, 1e300])
def test_corner_normals_do_not_depend_on_the_mesh_size(scale):
    """The area-weighted normals of a mesh and of the same mesh scaled are the same
    unit vectors, near either end of the doubles too, with no warning (before, the cross
    products overflowed at 1e300, inf/inf = NaN, or underflowed to 0 at 1e-300)."""
    expected = corner_normals(MeshData(TETRA, FACES))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = corner_normals(MeshData(TETRA * scale, FACES))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-15)


def test_given_normals_of_any_length_are_made_unit():
    normals = np.array([(0, 0, 1e300), (3e-310, 0, 0), (0, 0, 0)])
    mesh = MeshData(TETRA, FACES[:1], normals=normals, normal_index=np.array([[0, 1, 2]], np.int32))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = corner_normals(mesh)
    np.testing.assert_array_equal(got, [[[0, 0, 1], [1, 0, 0], [0, 0, 0]]])
