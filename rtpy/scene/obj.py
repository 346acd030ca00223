"""Wavefront OBJ reading for gr.mesh(name, 'file.obj').

Reads `v`, `vn`, `vt` and `f` with the forms `a`, `a/b`, `a/b/c` and `a//c`
(1-based, negative indices count back from the end). Polygons become a fan of
triangles. Anything else (o, g, s, usemtl, comments) is skipped.
"""
import math
from pathlib import Path

import numpy as np

from .nodes import MeshData


class ObjError(ValueError):
    """A malformed OBJ file; the message names the file and line."""


def triangulate(polygons: list[list[int]]) -> np.ndarray:
    """Fan-triangulate polygons given as lists of 0-based vertex indices."""
    tris = [(p[0], p[i], p[i + 1]) for p in polygons for i in range(1, len(p) - 1)]
    return np.array(tris, dtype=np.int32).reshape(-1, 3)


def polygon_of(polygons: list[list[int]]) -> np.ndarray:
    """The polygon each triangle of `triangulate(polygons)` comes from."""
    return np.repeat(np.arange(len(polygons)), [len(p) - 2 for p in polygons]).astype(np.int32)


def read_obj(path: Path) -> MeshData:
    # (text mode: "\r\n" and "\r" end lines as "\n" does, as in iterating the file; a
    # byte-order mark would have made the first line's "v" another word)
    text = Path(path).read_text(encoding="utf-8", errors="replace").removeprefix("\ufeff")
    mesh = _read_plain(text)
    return mesh if mesh is not None else _read_lines(path, text)


def _read_plain(text: str) -> MeshData | None:
    """The common case fast: a file of `v x y z` lines and triangles `f i j k` whose
    indices are plain numbers (the course's OBJ files are all such), anything else
    skipped as `_read_lines` skips it. The numbers are converted by numpy in one call
    per kind instead of line by line (the cow, 5 804 triangles: 12 ms against 43).
    None for any other file (normals, texture coordinates, other face forms, polygons, an index out of
    range, a malformed or infinite number), which `_read_lines` reads, or reports with its line
    number; a face of another form ends the scan at once."""
    coords, corners = [], []
    for line in text.split("\n"):
        words = line.split()
        if not words:
            continue
        if words[0] == "v":
            coords.append(words[1:4])
        elif words[0] == "f":
            if len(words) != 4 or "/" in line:
                return None
            corners.append(words[1:])
        elif words[0] in ("vn", "vt"):  # (left to `_read_lines`, which checks their numbers)
            return None
    if not corners:
        return None
    # np.array of strings converts each with float() or int() (so "1_0", "+1", "01" read
    # as they do line by line, and "1\x00" fails as it does there); `.astype` on an array
    # of strings would not
    try:  # (ragged rows, where a `v` has fewer numbers than another, are a ValueError too)
        vertices = np.array(coords, dtype=np.float64)
        index = np.array(corners, dtype=np.int64)
    except (ValueError, OverflowError):
        return None
    if (vertices.shape[1:] != (3,) or index.min() < 1 or index.max() > len(vertices)
            or not np.isfinite(vertices).all()):
        return None
    return MeshData(vertices, (index - 1).astype(np.int32))


def _read_lines(path: Path, text: str) -> MeshData:
    """Any OBJ file line by line: every face form, negative indices, polygons, vertex
    normals and texture coordinates, and errors that name the line (the file, for a
    file without faces)."""
    vertices, normals, uvs, faces, face_normals, face_uvs, face_lines = [], [], [], [], [], [], []
    for number, line in enumerate(text.split("\n"), 1):
        words = line.split()
        if not words:
            continue
        where = f"{path}:{number}"
        try:
            if words[0] == "v":
                vertices.append(_coords(words, 3))
            elif words[0] == "vn":
                normals.append(_coords(words, 3))
            elif words[0] == "vt":  # (u, v), v = 0 if only u is given; a third is unused
                uvs.append(_texture_coordinates(words))
            elif words[0] == "f":
                corners = [w.split("/") for w in words[1:]]
                if len(corners) < 3:
                    raise ObjError(f"{where}: a face needs at least 3 vertices, "
                                   f"got {len(corners)} in {line.strip()!r}")
                faces.append([_index(c[0], len(vertices)) for c in corners])
                face_normals.append([_index(c[2], len(normals)) if len(c) > 2 and c[2]
                                     else -1 for c in corners])
                face_uvs.append([_index(c[1], len(uvs)) if len(c) > 1 and c[1]
                                 else -1 for c in corners])
                face_lines.append(number)
        except ObjError:
            raise
        except (ValueError, IndexError) as e:
            raise ObjError(f"{where}: cannot read {line.strip()!r} ({e})") from None
    if not faces:
        raise ObjError(f"{path}: no faces")
    for face, normal_face, uv_face, number in zip(faces, face_normals, face_uvs, face_lines):
        for index, count, what in ((face, len(vertices), "vertex"),
                                   (normal_face, len(normals), "vertex normal"),
                                   (uv_face, len(uvs), "texture coordinate")):
            bad = [j for j in index if j >= count]  # negatives were checked per line
            if bad:
                raise ObjError(f"{path}:{number}: the face refers to {what} {bad[0] + 1}, "
                               f"but the file has only {count}")
    verts = np.array(vertices, dtype=np.float64).reshape(-1, 3)
    tris = triangulate(faces)
    mesh = MeshData(verts, tris, polygon=polygon_of(faces))
    if normals and all(i >= 0 for fn in face_normals for i in fn):
        mesh.normals = np.array(normals, dtype=np.float64)
        mesh.normal_index = triangulate(face_normals)
    if uvs and all(i >= 0 for fu in face_uvs for i in fu):
        mesh.uvs = np.array(uvs, dtype=np.float64)
        mesh.uv_index = triangulate(face_uvs)
    return mesh


def _coords(words: list[str], n: int) -> list[float]:
    if len(words) < n + 1:
        raise ValueError(f"expected {n} numbers after {words[0]!r}, got {len(words) - 1}")
    coords = [float(w) for w in words[1:n + 1]]
    if not all(math.isfinite(c) for c in coords):  # (a NaN vertex would silently vanish)
        raise ValueError("coordinates must be finite numbers")
    return coords


def _texture_coordinates(words: list[str]) -> list[float]:
    """(u, v) of `vt u [v [w]]`: v = 0 if missing, w checked and unused."""
    if not 2 <= len(words) <= 4:
        raise ValueError(f"expected 1 to 3 numbers after 'vt', got {len(words) - 1}")
    uvw = [float(w) for w in words[1:]]
    if not all(math.isfinite(c) for c in uvw):
        raise ValueError("texture coordinates must be finite numbers")
    return (uvw + [0.0])[:2]


def _index(word: str, count: int) -> int:
    i = int(word)
    if i == 0:
        raise ValueError("OBJ indices start at 1; 0 is not an index")
    if i < 0 and count + i < 0:
        raise ValueError(f"index {i} counts back past the first of the {count} entries so far")
    return i - 1 if i > 0 else count + i

