"""A render job: what one gr.render call asked for, snapshotted at the call."""
from dataclasses import dataclass

import numpy as np

from .camera import Camera
from .nodes import Material, MeshData, PointLight


@dataclass(frozen=True)
class Instance:
    """One primitive placed in the world (a path from the root to a geometry node).

    world_from_object (4, 4); params: the shape's 4 parameters (nodes.Node.params);
    mesh is set only for primitive == MESH, csg only for primitive == CSG (its
    operands' instances, each in world space). inside_out: a CSG operand that an odd
    number of differences subtract, whose faces the solid sees from inside.
    world_from_local (4, 4): the frame of a solid texture's 'l' coordinates, the
    geometry node's own (its transforms, without the primitive's size and place that
    world_from_object adds: a cylinder of radius 2 is 2 units wide there), or for a
    CSG operand the CSG node's, so that one texture runs through the whole solid.
    """
    name: str
    primitive: int
    world_from_object: np.ndarray
    material: Material
    mesh: MeshData | None
    params: tuple
    csg: "CsgTree | None" = None
    inside_out: bool = False
    world_from_local: np.ndarray | None = None


@dataclass(frozen=True)
class CsgTree:
    """A boolean of two solids (gr.csg): op 'u', 'i' or 'd' (a minus b); a and b are
    Instances (the primitives) or CsgTrees."""
    op: str
    a: "Instance | CsgTree"
    b: "Instance | CsgTree"


@dataclass(frozen=True)
class RenderJob:
    output: str
    width: int
    height: int
    camera: Camera
    ambient: tuple
    lights: tuple[PointLight, ...]
    instances: tuple[Instance, ...]
    era: str
    era_reason: str
    scene_file: str
