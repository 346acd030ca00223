"""Flatten the scene DAG into a list of instances with world matrices.

A node under several parents (instancing) yields one instance per path from the
root. A geometry node without a material inherits the nearest ancestor's; with
none at all it gets DEFAULT_MATERIAL (a grey, so a forgotten set_material shows).
"""
import numpy as np

from ..scene.job import Instance
from ..scene.nodes import Material, Node
from ..scene.transforms import compose

DEFAULT_MATERIAL = Material((0.5, 0.5, 0.5), (0.0, 0.0, 0.0), 0.0)
MAX_DEPTH = 256  # a cycle (a node added under itself) would recurse forever


class CycleError(ValueError):
    pass


def flatten(root: Node, era: str) -> list[Instance]:
    out: list[Instance] = []
    _walk(root, np.eye(4), None, era, out, 0)
    return out


def _walk(node: Node, parent: np.ndarray, material, era, out, depth):
    if depth > MAX_DEPTH:
        raise CycleError(f"node '{node.name}' is its own ancestor (a cycle in add_child)")
    m = parent @ compose(node.ops, era)
    material = node.material or material
    if node.is_geometry:
        out.append(Instance(node.name, node.primitive, m @ node.primitive_matrix,
                            material or DEFAULT_MATERIAL, node.mesh, node.params))
    for child in node.children:
        _walk(child, m, material, era, out, depth + 1)
