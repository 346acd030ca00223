"""The OBJ reader (gr.mesh(name, 'file.obj')): v, vt, vn, f in all their forms."""
import numpy as np
import pytest

from rtpy.scene.obj import ObjError, read_obj, triangulate

from ..conftest import MODERN, needs_corpus

SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"


def obj(tmp_path, text, name="m.obj"):
    path = tmp_path / name
    path.write_text(text)
    return read_obj(path)


def test_vertices_and_triangle(tmp_path):
    m = obj(tmp_path, "# a comment\no thing\nv 0 0 0\nv 1 0 0\nv 0 1.5 -2e-1\ns off\nf 1 2 3\n")
    np.testing.assert_array_equal(m.vertices, [[0, 0, 0], [1, 0, 0], [0, 1.5, -0.2]])
    assert m.vertices.dtype == np.float64
    assert m.triangles.tolist() == [[0, 1, 2]]
    assert m.triangles.dtype == np.int32
    assert m.normals.shape == (0, 3) and m.normal_index.shape == (0, 3)


@pytest.mark.parametrize("face", ["f 1 2 3 4", "f 1/1 2/2 3/3 4/4", "f 1/1/1 2/2/1 3/3/1 4/4/1",
                                  "f 1//1 2//1 3//1 4//1", "f -4 -3 -2 -1", "f -4/-4 -3/-3 -2/-2 -1/-1"])
def test_face_forms_give_the_same_triangles(tmp_path, face):
    text = SQUARE + "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n" + face + "\n"
    m = obj(tmp_path, text)
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]


def test_vertex_weight_and_extra_vt_coordinates_are_ignored(tmp_path):
    m = obj(tmp_path, "v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nvt 0.5 0.5 0\nf 1/1 2/1 3/1\n")
    assert m.vertices.shape == (3, 3)


def test_negative_indices_count_back_from_the_last_so_far(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nf -4 -1 -2\n"
    m = obj(tmp_path, text)
    assert m.triangles.tolist() == [[0, 1, 2], [0, 3, 2]]


def test_polygons_are_fan_triangulated(tmp_path):
    text = "".join(f"v {np.cos(a):.6f} {np.sin(a):.6f} 0\n" for a in np.linspace(0, 6, 6)) + \
        "f 1 2 3 4 5\nf 1 2 3 4 5 6\nf 6 5 4\n"
    m = obj(tmp_path, text)
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4],
                                    [0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5],
                                    [5, 4, 3]]


def test_triangulate_helper():
    assert triangulate([[3, 2, 1, 0]]).tolist() == [[3, 2, 1], [3, 1, 0]]
    assert triangulate([]).shape == (0, 3)


def test_vertex_normals_kept_when_every_corner_has_one(tmp_path):
    text = SQUARE + "vn 0 0 1\nvn 0 0.6 0.8\nf 1//1 2//2 3//1 4//2\n"
    m = obj(tmp_path, text)
    np.testing.assert_allclose(m.normals, [[0, 0, 1], [0, 0.6, 0.8]])
    assert m.normal_index.tolist() == [[0, 1, 0], [0, 0, 1]]
    assert m.normal_index.dtype == np.int32


def test_vertex_normals_with_texture_coordinates(tmp_path):
    text = SQUARE + "vt 0 0\nvn 1 0 0\nvn 0 1 0\nf 1/1/2 2/1/1 3/1/-1\n"
    m = obj(tmp_path, text)
    assert m.normal_index.tolist() == [[1, 0, 1]]


def test_vertex_normals_dropped_when_a_corner_has_none(tmp_path):
    text = SQUARE + "vn 0 0 1\nf 1//1 2//1 3\nf 1 3 4\n"
    m = obj(tmp_path, text)
    assert m.normals.shape == (0, 3) and m.normal_index.shape == (0, 3)
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]


@pytest.mark.parametrize("text, line, detail", [
    ("v 0 0 0\nv 1 0 zero\n", 2, "cannot read 'v 1 0 zero'"),
    ("v 0 0 0\nv 1 0\n", 2, "cannot read 'v 1 0' (expected 3 numbers after 'v', got 2)"),
    ("vn 0 1\n", 1, "cannot read 'vn 0 1' (expected 3 numbers after 'vn', got 2)"),
    (SQUARE + "f 1 2 x\n", 5, "cannot read 'f 1 2 x'"),
    (SQUARE + "f 1 2\n", 5, "a face needs at least 3 vertices, got 2 in 'f 1 2'"),
    (SQUARE + "\nf 0 1 2\n", 6, "cannot read 'f 0 1 2' (OBJ indices start at 1; 0 is not an index)"),
    (SQUARE + "f 1 2 9\n", 5, "the face refers to vertex 9, but the file has only 4"),
    (SQUARE + "f -1 -2 -5\n", 5, "cannot read 'f -1 -2 -5' (index -5 counts back past the first of the 4 entries so far)"),
    (SQUARE + "vn 0 0 1\nf 1//1 2//1 3//2\n", 6, "the face refers to vertex normal 2, but the file has only 1"),
])
def test_malformed_line_names_file_and_line(tmp_path, text, line, detail):
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(ObjError) as info:
        read_obj(path)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}: "), message
    assert detail in message


def test_file_without_faces_is_an_error(tmp_path):
    path = tmp_path / "empty.obj"
    path.write_text(SQUARE)
    with pytest.raises(ObjError, match=f"^{path}: no faces$"):
        read_obj(path)


def test_crlf_line_endings(tmp_path):
    path = tmp_path / "dos.obj"
    path.write_bytes((SQUARE + "f 1 2 3 4\n").replace("\n", "\r\n").encode())
    assert read_obj(path).triangles.tolist() == [[0, 1, 2], [0, 2, 3]]


@needs_corpus
@pytest.mark.parametrize("name", ["buckyball", "cow", "cube", "cylinder", "dodeca", "icosa",
                                  "mickey", "plane", "smstdodeca"])
def test_corpus_obj_files_read(name):
    path = MODERN / f"{name}.obj"
    m = read_obj(path)
    lines = path.read_text().splitlines()
    assert len(m.vertices) == sum(1 for l in lines if l.split()[:1] == ["v"])
    corners = [len(l.split()) - 1 for l in lines if l.split()[:1] == ["f"]]
    assert len(m.triangles) == sum(c - 2 for c in corners)
    assert m.triangles.min() >= 0 and m.triangles.max() < len(m.vertices)


@needs_corpus
def test_corpus_plane_obj_winding():
    """SOURCES.tsv: the 2015 plane.obj winding (f 1 2 3 / f 1 3 4) faces down."""
    m = read_obj(MODERN / "plane.obj")
    a, b, c = m.vertices[m.triangles[0]]
    assert np.cross(b - a, c - a)[1] < 0
