"""Flatten the scene DAG into a list of instances with world matrices.

A node under several parents (instancing) yields one instance per path from the
root. A geometry node without a material inherits the nearest ancestor's; with
none at all it gets DEFAULT_MATERIAL (a grey, so a forgotten set_material shows).

A CSG node becomes one instance holding its tree of operands (job.CsgTree), each
operand an instance in world space. Which material a face of the solid shows
follows the manual (§3.2: "in difference, the left child always goes up"): a face
of a primitive shows that primitive's material, except the faces that a
difference's b cuts into a, which show a's (the material of a's first primitive).

Materials are copied at the gr.render call (one copy per material, so instances
still share it), so that a set_texture after it changes only later renders.
"""
import copy

import numpy as np

from ..scene.job import CsgTree, Instance
from ..scene.nodes import CSG, NO_PARAMS, Material, Node
from ..scene.transforms import compose

DEFAULT_MATERIAL = Material((0.5, 0.5, 0.5), (0.0, 0.0, 0.0), 0.0)
MAX_DEPTH = 400  # levels of nodes below the root (each one or two Python calls of the walk)


class GraphError(ValueError):
    """A scene graph that cannot be flattened; reported at the gr.render call."""


class CycleError(GraphError):
    pass


def flatten(root: Node, era: str) -> list[Instance]:
    out: list[Instance] = []
    _walk(root, np.eye(4), None, _Context(era), out, ())
    return out


def _enter(node: Node, path: tuple, operand: bool) -> tuple:
    """The path from the root down to node (the nodes above it, then it), or a
    GraphError if node is already on it (a cycle) or it is too deep to walk."""
    if any(above is node for above in path):
        how = "ancestor or operand (a cycle in add_child or gr.csg)" if operand else (
            "ancestor (a cycle in add_child)")
        raise CycleError(f"node {node.name!r} is its own {how}")
    if len(path) >= MAX_DEPTH:
        raise GraphError(f"node {node.name!r} is {len(path)} levels below the root; "
                         f"rtpy walks at most {MAX_DEPTH}")
    return path + (node,)


class _Context:
    """What the whole walk shares: the era, and the copy made of each material met."""

    def __init__(self, era: str):
        self.era = era
        self.copies: dict = {}

    def own(self, material: Material | None) -> Material | None:
        """This render's copy of a node's material (one per material, so instances still
        share it)."""
        if material is None:
            return None
        if material not in self.copies:
            self.copies[material] = copy.copy(material)
        return self.copies[material]


def _matrix(node: Node, parent: np.ndarray, era: str) -> tuple[np.ndarray, np.ndarray]:
    """The world matrix m of node under parent (its transforms composed onto parent's)
    and m times its primitive's own matrix, or a GraphError if that overflows (a scale of 1e200 twice, say: the node would
    vanish from the picture unsaid) or cannot be inverted, which the renderer does
    (a scale of 1e-200 twice underflows to 0)."""
    with np.errstate(over="ignore", invalid="ignore", under="ignore", divide="ignore"):
        m = parent @ compose(node.ops, era)
        whole = m @ node.primitive_matrix
        if not (np.isfinite(m).all() and np.isfinite(whole).all()):
            raise GraphError(f"node {node.name!r}: its transforms overflow (a matrix entry "
                             f"beyond ±1.8e308)")
        try:
            inverse_ok = np.isfinite(np.linalg.inv(whole)).all()
        except np.linalg.LinAlgError:
            inverse_ok = False
    if not inverse_ok:
        raise GraphError(f"node {node.name!r}: its transforms cannot be undone (a scale "
                         f"that underflows to 0, or whose inverse overflows)")
    return m, whole


def _walk(node: Node, parent: np.ndarray, material, ctx: _Context, out, path):
    path = _enter(node, path, operand=False)
    m, whole = _matrix(node, parent, ctx.era)
    material = ctx.own(node.material) or material
    if node.primitive == CSG:
        out.append(Instance(node.name, CSG, m, material or DEFAULT_MATERIAL, None, NO_PARAMS,
                            csg=_csg_tree(node, m, material, ctx, False, None, path, m),
                            world_from_local=m))
    elif node.is_geometry:
        out.append(Instance(node.name, node.primitive, whole,
                            material or DEFAULT_MATERIAL, node.mesh, node.params,
                            world_from_local=m))
    for child in node.children:
        _walk(child, m, material, ctx, out, path)


def _csg_tree(node: Node, m, material, ctx, inside_out, owner, path, frame) -> CsgTree:
    """The tree of CSG node `node`, whose world matrix (its own transforms included)
    is m. inside_out: it is subtracted an odd number of times; owner: the material
    its faces show, when a difference above gave them a's; frame: the whole solid's
    world_from_local; path: the nodes from the root down to it."""
    a, b = node.operands
    b_owner = owner
    if node.csg_op == "d" and owner is None:
        b_owner = _first_material(a, material, ctx)
    return CsgTree(node.csg_op,
                   _operand(a, m, material, ctx, inside_out, owner, path, frame),
                   _operand(b, m, material, ctx, inside_out ^ (node.csg_op == "d"), b_owner,
                            path, frame))


def _operand(node: Node, parent, material, ctx, inside_out, owner, path, frame):
    path = _enter(node, path, operand=True)
    if node.children:
        raise GraphError(f"CSG operand {node.name!r} has children (add_child); an operand "
                         f"is one primitive or CSG node, so put the children elsewhere")
    m, whole = _matrix(node, parent, ctx.era)
    material = ctx.own(node.material) or material
    if node.primitive == CSG:
        return _csg_tree(node, m, material, ctx, inside_out, owner, path, frame)
    return Instance(node.name, node.primitive, whole,
                    owner or material or DEFAULT_MATERIAL, None, node.params,
                    inside_out=inside_out, world_from_local=frame)


def _first_material(node: Node, material, ctx):
    """The material of the first primitive of an operand (through a's, recursively)."""
    material = ctx.own(node.material) or material
    if node.primitive == CSG:
        return _first_material(node.operands[0], material, ctx)
    return material or DEFAULT_MATERIAL
