"""A render job: what one gr.render call asked for, snapshotted at the call."""
from dataclasses import dataclass

import numpy as np

from .camera import Camera
from .nodes import Material, MeshData, PointLight


@dataclass(frozen=True)
class Instance:
    """One primitive placed in the world (a path from the root to a geometry node).

    world_from_object (4, 4); params: the shape's 4 parameters (nodes.Node.params);
    mesh is set only for primitive == MESH.
    """
    name: str
    primitive: int
    world_from_object: np.ndarray
    material: Material
    mesh: MeshData | None
    params: tuple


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
