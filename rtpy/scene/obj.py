"""Wavefront OBJ reading for gr.mesh(name, 'file.obj').

Reads `v`, `vn`, `vt` and `f` with the forms `a`, `a/b`, `a/b/c` and `a//c`
(1-based, negative indices count back from the end). Polygons become a fan of
triangles. Anything else (o, g, s, usemtl, comments) is skipped.
"""
from pathlib import Path

import numpy as np

from .nodes import MeshData


class ObjError(ValueError):
    """A malformed OBJ file; the message names the file and line."""


def triangulate(polygons: list[list[int]]) -> np.ndarray:
    """Fan-triangulate polygons given as lists of 0-based vertex indices."""
    tris = [(p[0], p[i], p[i + 1]) for p in polygons for i in range(1, len(p) - 1)]
    return np.array(tris, dtype=np.int32).reshape(-1, 3)


def read_obj(path: Path) -> MeshData:
    vertices, normals, faces, face_normals = [], [], [], []
    with open(path, encoding="utf-8", errors="replace") as f:
        for number, line in enumerate(f, 1):
            words = line.split()
            if not words:
                continue
            try:
                if words[0] == "v":
                    vertices.append([float(w) for w in words[1:4]])
                elif words[0] == "vn":
                    normals.append([float(w) for w in words[1:4]])
                elif words[0] == "f":
                    corners = [w.split("/") for w in words[1:]]
                    faces.append([_index(c[0], len(vertices)) for c in corners])
                    face_normals.append([_index(c[2], len(normals)) if len(c) > 2 and c[2]
                                         else -1 for c in corners])
            except (ValueError, IndexError) as e:
                raise ObjError(f"{path}:{number}: cannot read {line.strip()!r} ({e})") from None
    if not faces:
        raise ObjError(f"{path}: no faces")
    for number, face in enumerate(faces, 1):
        if len(face) < 3:
            raise ObjError(f"{path}: face {number} has fewer than 3 vertices")
    verts = np.array(vertices, dtype=np.float64).reshape(-1, 3)
    tris = triangulate(faces)
    if tris.size and (tris.min() < 0 or tris.max() >= len(verts)):
        raise ObjError(f"{path}: a face refers to a vertex that does not exist")
    mesh = MeshData(verts, tris)
    if normals and all(i >= 0 for fn in face_normals for i in fn):
        mesh.normals = np.array(normals, dtype=np.float64)
        mesh.normal_index = triangulate(face_normals)
    return mesh


def _index(word: str, count: int) -> int:
    i = int(word)
    return i - 1 if i > 0 else count + i
