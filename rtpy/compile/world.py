"""The World: the frozen record of NumPy arrays that kernels see, and its features.

Built from a RenderJob's instances. Every array is float64 or int32 with the
shape given below; `geometry` and `lights` give the tuples that kernels take
(numba cannot take a dataclass), in the order the kernels unpack them.
"""
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..bvh import BVH, build_bvh
from ..csg import CSG_OPCODE
from ..scene.job import Instance, RenderJob
from ..scene.nodes import (BOX, CONE, CSG, CYLINDER, MAX_CSG_PRIMITIVES, MESH, PLANE, SPHERE,
                           TORUS, PlaneLight)
from ..shapes.box import BOX_BOUNDS
from ..shapes.cone import CONE_BOUNDS
from ..shapes.cylinder import CYLINDER_BOUNDS
from ..shapes.plane import PLANE_BOUNDS
from ..shapes.sphere import SPHERE_BOUNDS
from ..shapes.torus import torus_bounds
from .meshes import MeshTable, pack_meshes
from .textures import TextureTable, pack_textures

# object-space bounds of the canonical primitives (the torus's depend on its tube)
CANONICAL_BOUNDS = {SPHERE: SPHERE_BOUNDS, BOX: BOX_BOUNDS, CYLINDER: CYLINDER_BOUNDS,
                    CONE: CONE_BOUNDS, PLANE: PLANE_BOUNDS}


def canonical_bounds(primitive, params) -> tuple:
    """Object-space (lo, hi) of a non-mesh primitive with its shape parameters."""
    if primitive == TORUS:
        return torus_bounds(params[0])
    return CANONICAL_BOUNDS[primitive]


@dataclass(frozen=True)
class Features:
    """Which effects the scene calls for; the render builds its stages from these."""
    has_reflection: bool
    has_refraction: bool
    has_area_lights: bool
    n_lights: int
    n_csg: int = 0  # CSG solids: intersection sweeps their operands' crossings (csg.py)
    has_textures: bool = False  # a material has a texture or a bump map (apply_textures)


@dataclass(frozen=True)
class World:
    """Arrays of a compiled scene (n instances, m materials, L lights).

    inst_type (n,) int32            SPHERE, BOX, MESH, CYLINDER, CONE, TORUS, PLANE or CSG
    inst_mesh (n,) int32            mesh id for MESH instances, tree id for CSG, else -1
    inst_material (n,) int32        (CSG: -1; its faces show their primitives')
    object_from_world (n, 3, 4)     affine inverse of the instance matrix (CSG: identity)
    normal_from_object (n, 3, 3)    inverse transpose of its linear part, negated for a
                                    CSG operand seen from inside (Instance.inside_out)
    inst_lo, inst_hi (n, 3)         world-space bounds
                                    The first n_top instances are the scene's, under the
                                    top-level BVH; after them come the primitives of CSG
                                    trees, reached only through their tree.
    csg_program (c,) int32          every tree in postfix: a primitive's instance (>= 0)
                                    or an operator (csg.CSG_OPCODE, < 0)
    csg_start (trees + 1,) int32    tree k is csg_program[csg_start[k]:csg_start[k + 1]]
                                    A CSG instance's inst_params row is (length of its
                                    program, 0, 0, 0).
    inst_params (n, 4)              shape parameters in object space (scene/nodes.py
                                    Node.params): cylinder (base, top radius over the larger),
                                    torus (tube over major radius); zeros otherwise
    top                             bvh.BVH over those bounds (the top level)
    mat_kd, mat_ks (m, 3), mat_shininess (m,)
    mat_reflective, mat_refractive, mat_ior (m,)
    light_position (L, 3)           point light position; plane light centre
    light_corner, light_edge1, light_edge2 (L, 3)
                                    plane light p1, p2 − p1, p3 − p1 (zero for points)
    light_is_area (L,) bool
    light_colour, light_falloff (L, 3)
    ambient (3,)
    meshes                          MeshTable (packed triangles, see meshes.py)
    mat_texture, mat_bump (m,) int32
                                    the material's texture and bump map in `textures`,
                                    or -1
    textures                        TextureTable (compile/textures.py)
    world_from_object (n, 3, 4)     the instance matrix (hit points re-projected onto the
                                    surface go back to world space with it, and with its
                                    linear part the tangents ∂p/∂u, ∂p/∂v)
    local_from_world (n, 3, 4)      a solid texture's 'l' frame (Instance.world_from_local),
                                    inverted (zeros in a scene without textures)
    """
    inst_type: np.ndarray
    inst_mesh: np.ndarray
    inst_material: np.ndarray
    object_from_world: np.ndarray
    normal_from_object: np.ndarray
    inst_lo: np.ndarray
    inst_hi: np.ndarray
    top: BVH
    mat_kd: np.ndarray
    mat_ks: np.ndarray
    mat_shininess: np.ndarray
    mat_reflective: np.ndarray
    mat_refractive: np.ndarray
    mat_ior: np.ndarray
    light_position: np.ndarray
    light_corner: np.ndarray
    light_edge1: np.ndarray
    light_edge2: np.ndarray
    light_is_area: np.ndarray
    light_colour: np.ndarray
    light_falloff: np.ndarray
    ambient: np.ndarray
    meshes: MeshTable
    features: Features
    names: tuple
    inst_params: np.ndarray
    csg_program: np.ndarray
    csg_start: np.ndarray
    mat_texture: np.ndarray
    mat_bump: np.ndarray
    textures: TextureTable
    local_from_world: np.ndarray
    world_from_object: np.ndarray

    @property
    def geometry(self) -> tuple:
        """What intersection kernels take: instances, the mesh table (6 arrays), then the
        instances' shape parameters (index 12). The CSG programs ride at the end of the
        second array, `mesh_or_program`: every array of the tuple costs each traced ray
        (trace_ray takes it by value), and two more made cast_shadow_rays 25-40% slower."""
        return ((self.inst_type, self.mesh_or_program, self.object_from_world,
                 self.top.bounds, self.top.child, self.top.prim_order) + self.meshes.arrays
                + (self.inst_params,))

    @cached_property
    def mesh_or_program(self) -> np.ndarray:
        """inst_mesh, then csg_program; a CSG instance's entry is where its program
        starts in it (its inst_params[:, 0] the program's length)."""
        n = self.inst_type.shape[0]
        entry = self.inst_mesh.copy()
        trees = self.inst_type == CSG
        entry[trees] = n + self.csg_start[self.inst_mesh[trees]]
        return np.concatenate([entry, self.csg_program]).astype(np.int32)

    @property
    def n_lights(self) -> int:
        return self.light_position.shape[0]


def build_world(job: RenderJob) -> World:
    n_top = len(job.instances)
    instances, program, start = _with_csg_operands(job.instances)
    n = len(instances)
    meshes, mesh_ids = [], {}
    materials, material_ids = [], {}
    inst_type = np.zeros(n, np.int32)
    inst_mesh = np.full(n, -1, np.int32)
    inst_material = np.zeros(n, np.int32)
    object_from_world = np.zeros((n, 3, 4))
    world_from_object = np.zeros((n, 3, 4))
    normal_from_object = np.zeros((n, 3, 3))
    inst_lo, inst_hi = np.zeros((n, 3)), np.zeros((n, 3))
    inst_params = np.zeros((n, 4))
    for i, inst in enumerate(instances):
        inst_type[i] = inst.primitive
        inst_params[i] = inst.params
        if inst.primitive == CSG:  # its operands carry their own matrices and materials
            inst_mesh[i] = (inst_type[:i] == CSG).sum()
            inst_material[i] = -1
        else:
            if inst.material not in material_ids:  # materials are shared by identity
                material_ids[inst.material] = len(materials)
                materials.append(inst.material)
            inst_material[i] = material_ids[inst.material]
        m = inst.world_from_object if inst.primitive != CSG else np.eye(4)
        inverse = np.linalg.inv(m)
        object_from_world[i] = inverse[:3, :]
        world_from_object[i] = m[:3, :]
        normal_from_object[i] = (-1.0 if inst.inside_out else 1.0) * inverse[:3, :3].T
        if inst.primitive == CSG:
            continue  # bounds from its operands', below
        if inst.primitive == MESH:
            if inst.mesh not in mesh_ids:  # one packed copy per mesh, shared by instances
                mesh_ids[inst.mesh] = len(meshes)
                meshes.append(inst.mesh)
            inst_mesh[i] = mesh_ids[inst.mesh]
            lo = inst.mesh.vertices.min(axis=0)
            hi = inst.mesh.vertices.max(axis=0)
        else:
            lo, hi = map(np.array, canonical_bounds(inst.primitive, inst_params[i]))
        inst_lo[i], inst_hi[i] = transform_bounds(m, lo, hi)
    for i in np.flatnonzero(inst_type[:n_top] == CSG):
        tree = program[start[inst_mesh[i]]:start[inst_mesh[i] + 1]]
        inst_lo[i], inst_hi[i] = _csg_bounds(tree, inst_lo, inst_hi)
        inst_params[i, 0] = len(tree)
    lights = job.lights
    area = [isinstance(lt, PlaneLight) for lt in lights]
    corner = np.array([lt.p1 if a else lt.position for lt, a in zip(lights, area)], float).reshape(-1, 3)
    edge1 = np.array([np.subtract(lt.p2, lt.p1) if a else (0, 0, 0) for lt, a in zip(lights, area)],
                     float).reshape(-1, 3)
    edge2 = np.array([np.subtract(lt.p3, lt.p1) if a else (0, 0, 0) for lt, a in zip(lights, area)],
                     float).reshape(-1, 3)
    textures, texture_ids = [], {}
    for tex in [t for mt in materials for t in (mt.texture, mt.bump) if t is not None]:
        if tex not in texture_ids:  # (by identity, as materials)
            texture_ids[tex] = len(textures)
            textures.append(tex)
    local_from_world = np.zeros((n, 3, 4))
    if textures:  # (inverses of every instance's frame: only for the texture stage)
        frames = [inst.world_from_local if inst.world_from_local is not None else np.eye(4)
                  for inst in instances]
        local_from_world = np.linalg.inv(np.array(frames).reshape(-1, 4, 4))[:, :3, :]
    mat_texture = np.array([texture_ids.get(mt.texture, -1) for mt in materials], np.int32)
    mat_bump = np.array([texture_ids.get(mt.bump, -1) for mt in materials], np.int32)
    reflective = np.array([mt.reflective for mt in materials], float)
    refractive = np.array([mt.refractive for mt in materials], float)
    # one instance per top-level leaf: an instance test (the ray moved into object space,
    # then the shape's own test or its mesh's tree) costs several box tests, which the
    # SAH's unit costs do not know; leaves of up to 8 made a ray test every instance of a
    # leaf it entered (docs/bvh.md, "The top level")
    top = build_bvh(inst_lo[:n_top], inst_hi[:n_top], max_leaf=1)
    return World(
        inst_type, inst_mesh, inst_material, object_from_world, normal_from_object,
        inst_lo, inst_hi, top,
        np.array([mt.kd for mt in materials], float).reshape(-1, 3),
        np.array([mt.ks for mt in materials], float).reshape(-1, 3),
        np.array([mt.shininess for mt in materials], float),
        reflective, refractive, np.array([mt.ior for mt in materials], float),
        corner + 0.5 * edge1 + 0.5 * edge2, corner, edge1, edge2, np.array(area, np.bool_),
        np.array([lt.colour for lt in lights], float).reshape(-1, 3),
        np.array([lt.falloff for lt in lights], float).reshape(-1, 3),
        np.array(job.ambient, float),
        pack_meshes(meshes),
        Features(has_reflection=bool((reflective > 0).any()),
                 has_refraction=bool((refractive > 0).any()),
                 has_area_lights=any(area), n_lights=len(lights),
                 n_csg=int((inst_type[:n_top] == CSG).sum()),
                 has_textures=bool(textures)),
        tuple(inst.name for inst in instances),
        inst_params, program, start,
        mat_texture, mat_bump, pack_textures(textures), local_from_world,
        world_from_object,
    )


def _with_csg_operands(scene: tuple) -> tuple[list, np.ndarray, np.ndarray]:
    """The scene's instances followed by every CSG tree's primitives, and the trees in
    postfix (World.csg_program, csg_start)."""
    instances, program, start = list(scene), [], [0]
    for inst in scene:
        if inst.primitive == CSG:
            first = len(instances)
            _postfix(inst.csg, instances, program)
            start.append(len(program))
            if len(instances) - first > MAX_CSG_PRIMITIVES:  # (gr.csg refuses them first)
                raise ValueError(f"CSG {inst.name!r} has {len(instances) - first} primitives; "
                                 f"at most {MAX_CSG_PRIMITIVES} fit csg_hit's stacks")
    return instances, np.array(program, np.int32), np.array(start, np.int32)


def _postfix(node, instances: list, program: list) -> None:
    if isinstance(node, Instance):
        program.append(len(instances))
        instances.append(node)
        return
    _postfix(node.a, instances, program)
    _postfix(node.b, instances, program)
    program.append(CSG_OPCODE[node.op])


def _csg_bounds(tree: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple:
    """World bounds of a CSG tree (postfix): of a union, both operands'; of an
    intersection, their overlap (a point if there is none: the solid is empty); of
    a - b, a's."""
    stack = []
    for code in tree:
        if code >= 0:
            stack.append((lo[code], hi[code]))
            continue
        (b_lo, b_hi), (a_lo, a_hi) = stack.pop(), stack.pop()
        if code == CSG_OPCODE["u"]:
            stack.append((np.minimum(a_lo, b_lo), np.maximum(a_hi, b_hi)))
        elif code == CSG_OPCODE["i"]:
            o_lo = np.maximum(a_lo, b_lo)
            stack.append((o_lo, np.maximum(o_lo, np.minimum(a_hi, b_hi))))
        else:
            stack.append((a_lo, a_hi))
    return stack.pop()


def transform_bounds(m: np.ndarray, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """World bounds of an object-space box: the extent of its 8 transformed corners,
    widened by a few ulps so rounding in the transform never clips the object."""
    corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0])
                        for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    world = corners @ m[:3, :].T
    w_lo, w_hi = world.min(axis=0), world.max(axis=0)
    pad = 1e-12 * np.maximum(np.abs(w_lo), np.abs(w_hi)).max()
    return w_lo - pad, w_hi + pad
