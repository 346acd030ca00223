"""Packing every mesh of a scene into one set of arrays, shared by its instances.

Each mesh gets one BVH in its object space (rtpy/bvh.py), built once however many
instances use it; `packed` holds them all for the intersection kernels.
For shading, triangles of mesh k are rows tri_offset[k]:tri_offset[k+1] of
`triangles` (in the mesh's own order), whose entries index the concatenated
`vertices`. `corner_normals` (T, 3, 3) holds the
shading normal at each triangle corner for -p: the OBJ file's `vn` (or
gr.fullmesh's normals) where it has them, else the area-weighted average of the
faces around the vertex (a polygon counts once, with its whole area, not once per
triangle of its fan). `corner_uvs` (T, 3, 2) holds each corner's texture
coordinates (gr.fullmesh, OBJ `vt`), zeros for a mesh without them.
"""
from dataclasses import dataclass

import numpy as np

from ..bvh import PackedMeshes, build_mesh_bvh
from ..bvh import pack_meshes as pack_bvhs
from ..scene.nodes import MeshData


@dataclass(frozen=True)
class MeshTable:
    """vertices (V, 3) float64, triangles (T, 3) int32, tri_offset (M+1,) int32,
    corner_normals (T, 3, 3) float64, packed: the meshes' BVHs (bvh.PackedMeshes),
    corner_uvs (T, 3, 2) float64."""
    vertices: np.ndarray
    triangles: np.ndarray
    tri_offset: np.ndarray
    corner_normals: np.ndarray
    packed: PackedMeshes
    corner_uvs: np.ndarray

    @property
    def arrays(self) -> tuple:
        """What the intersection kernels take, in bvh.PackedMeshes.arrays order."""
        return self.packed.arrays

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)


def pack_meshes(meshes: list[MeshData]) -> MeshTable:
    vertices, triangles, normals, uvs, offsets = [], [], [], [], [0]
    base = 0
    for mesh in meshes:
        vertices.append(mesh.vertices)
        triangles.append(mesh.triangles + base)
        normals.append(corner_normals(mesh))
        uvs.append(mesh.uvs[mesh.uv_index] if len(mesh.uvs) else np.zeros((len(mesh.triangles), 3, 2)))
        base += len(mesh.vertices)
        offsets.append(offsets[-1] + len(mesh.triangles))
    if not meshes:
        return MeshTable(np.zeros((1, 3)), np.zeros((0, 3), np.int32),
                         np.zeros(1, np.int32), np.zeros((0, 3, 3)), pack_bvhs([]),
                         np.zeros((0, 3, 2)))
    packed = pack_bvhs([build_mesh_bvh(m.vertices, m.triangles) for m in meshes])
    return MeshTable(np.concatenate(vertices).astype(np.float64),
                     np.concatenate(triangles).astype(np.int32),
                     np.array(offsets, np.int32), np.concatenate(normals), packed,
                     np.concatenate(uvs).astype(np.float64))


def corner_normals(mesh: MeshData) -> np.ndarray:
    v, tri = mesh.vertices, mesh.triangles
    if len(mesh.normals):
        n = mesh.normals[mesh.normal_index]
    else:
        # (in coordinates scaled by a power of two, exactly, so that the products of
        # a mesh near 1e300 do not overflow nor those of one near 1e-300 underflow)
        largest = np.abs(v).max(initial=0.0)
        if 0.0 < largest < np.inf:
            v = np.ldexp(v, -np.frexp(largest)[1])  # (2.0 ** 1074 would overflow)
        face = np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])  # 2·area·n
        per_vertex = np.zeros_like(v)
        if len(mesh.polygon) and mesh.polygon[-1] + 1 < len(tri):
            # (some polygon has more than 3 corners) each polygon's whole area vector,
            # once at each of its corners
            area = np.stack([np.bincount(mesh.polygon, face[:, c]) for c in range(3)], axis=1)
            key = np.unique(np.repeat(mesh.polygon.astype(np.int64), 3) * len(v) + tri.ravel())
            polygon, vertex = np.divmod(key, len(v))
            for c in range(3):
                per_vertex[:, c] = np.bincount(vertex, area[polygon, c], minlength=len(v))
        else:
            for k in range(3):
                np.add.at(per_vertex, tri[:, k], face)
        n = per_vertex[tri]
    # each over its largest coordinate first, so that no norm overflows or underflows
    big = np.abs(n).max(axis=-1, keepdims=True)
    n = n / np.where(big > 0, big, 1.0)
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)
