"""Nodes, primitives, materials and lights of the scene graph.

The graph is a DAG: `add_child` may put one node under several parents
(instancing). Nodes keep their transform calls unevaluated (see transforms.py) so
the era can be decided after the script has shown which one it is.
"""
from dataclasses import dataclass, field

import numpy as np

SPHERE, BOX, MESH, CYLINDER, CONE, TORUS, PLANE, CSG = 0, 1, 2, 3, 4, 5, 6, 7
CSG_OPS = {"u": "union", "i": "intersection", "d": "difference"}
# the most primitives one CSG tree may hold: csg.py's `csg_hit` keeps a tree's crossings on
# the stack (bvh's 128-entry arrays), at most 4 per primitive (a torus), and the
# inside-mask is one int64 (here, not in csg.py, so that loading a scene imports no numba)
MAX_CSG_PRIMITIVES = 32
NO_PARAMS = (0.0, 0.0, 0.0, 0.0)


@dataclass(eq=False)
class Material:
    """Phong material: ambient·kd + Σ (kd·(n·l) + ks·(r·v)^shininess)·I/falloff.

    gr.rr_material adds the fractions of light reflected and refracted (each
    in [0, 1]) and the index of refraction; gr.material leaves them 0, 0, 1.
    texture (material:set_texture) replaces kd where it is set; bump
    (material:set_bump) tilts the shading normal (scene/textures.py)."""
    kd: tuple
    ks: tuple
    shininess: float
    reflective: float = 0.0
    refractive: float = 0.0
    ior: float = 1.0
    texture: object = None
    bump: object = None


@dataclass(eq=False)
class PointLight:
    position: tuple
    colour: tuple
    falloff: tuple  # c0, c1, c2: intensity / (c0 + c1·d + c2·d²)


@dataclass(eq=False)
class PlaneLight:
    """gr.planelight: the parallelogram p1 + s·(p2 − p1) + t·(p3 − p1), s, t ∈ [0, 1]."""
    p1: tuple
    p2: tuple
    p3: tuple
    colour: tuple
    falloff: tuple


@dataclass(eq=False)
class MeshData:
    """A polygon mesh, triangulated as a fan over each face.

    vertices (V, 3) float64; triangles (F, 3) int32, each polygon's fan in the order of
    the polygons. normals (N, 3) and normal_index (F, 3) int32 are the
    OBJ file's or gr.fullmesh's vertex normals (empty when it has none). uvs (U, 2)
    and uv_index (F, 3) int32 are gr.fullmesh's or the OBJ file's (`vt`) texture
    coordinates (empty when it has none). polygon (F,) int32: the face each
    triangle's fan comes from (empty: every triangle is a face of its own).
    """
    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    normal_index: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int32))
    uvs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    uv_index: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int32))
    polygon: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))


@dataclass(eq=False)
class Node:
    """A transform node (gr.node, gr.joint); geometry nodes add a primitive."""
    name: str
    ops: list = field(default_factory=list)
    children: list = field(default_factory=list)
    material: Material | None = None
    primitive: int | None = None
    # object space of the primitive inside this node (nh_sphere centre/radius ...)
    primitive_matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    # what the matrix cannot hold, in object space (World.inst_params):
    #   CYLINDER (base radius, top radius) over the larger one, which is an x-y
    #            scale in primitive_matrix, as the height is a z scale;
    #   TORUS    (tube radius / major radius,); the major radius is a scale.
    params: tuple = NO_PARAMS
    mesh: MeshData | None = None
    # gr.csg: primitive CSG, op 'u', 'i' or 'd' (CSG_OPS), operands (a, b): geometry
    # nodes of solid primitives or CSG nodes, each with its own transforms
    csg_op: str | None = None
    operands: tuple = ()

    @property
    def is_geometry(self) -> bool:
        return self.primitive is not None
