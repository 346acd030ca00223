"""The OBJ reader (gr.mesh(name, 'file.obj')): v, vt, vn, f in all their forms."""
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from rtpy.scene.obj import ObjError, _read_lines, _read_plain, read_obj, triangulate

from ..conftest import MODERN, needs_corpus

SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
UVS = "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.25 0.75\n"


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
    # texture coordinates
    (SQUARE + UVS + "f 1/1 2/2 3/3\nf 1/1 3/6 4/4\n", 11,
     "the face refers to texture coordinate 6, but the file has only 5"),
    (SQUARE + "f 1/1 2/1 3/1\n", 5, "the face refers to texture coordinate 1, but the file has only 0"),
    (SQUARE + "vt 0 0\nf 1/1 2/-2 3/1\n", 6,
     "cannot read 'f 1/1 2/-2 3/1' (index -2 counts back past the first of the 1 entries so far)"),
    (SQUARE + "vt 0 0\nf 1/0 2/1 3/1\n", 6, "(OBJ indices start at 1; 0 is not an index)"),
    (SQUARE + "vt\nf 1/1 2/1 3/1\n", 5, "cannot read 'vt' (expected 1 to 3 numbers after 'vt', got 0)"),
    (SQUARE + "vt 0.1 0.2 0.3 0.4\nf 1/1 2/1 3/1\n", 5, "(expected 1 to 3 numbers after 'vt', got 4)"),
    (SQUARE + "vt 0.5 0.5 nan\nf 1/1 2/1 3/1\n", 5, "(texture coordinates must be finite numbers)"),
    (SQUARE + "vt 0.5 0.5 abc\nf 1/1 2/1 3/1\n", 5, "cannot read 'vt 0.5 0.5 abc'"),
    (SQUARE + "vt nan 0\nf 1/1 2/1 3/1\n", 5, "(texture coordinates must be finite numbers)"),
    (SQUARE + "vt 0 inf\nf 1/1 2/1 3/1\n", 5, "(texture coordinates must be finite numbers)"),
    (SQUARE + "vt 0 one\nf 1//1 2//1 3//1\n", 5, "cannot read 'vt 0 one'"),
    # non-finite vertices and normals (a NaN vertex made its triangles vanish unsaid)
    ("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 1, "(coordinates must be finite numbers)"),
    ("v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n", 2, "(coordinates must be finite numbers)"),
    (SQUARE + "vn 0 nan 1\nf 1//1 2//1 3//1\n", 5, "(coordinates must be finite numbers)"),
    (SQUARE + "vn 0 -inf 1\nf 1//1 2//1 3//1\n", 5, "(coordinates must be finite numbers)"),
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


def test_a_byte_order_mark_is_skipped(tmp_path):
    """Before, the mark made the first line's 'v' another word: that vertex was lost,
    and the face was said to refer to one the file did not have."""
    path = tmp_path / "bom.obj"
    path.write_bytes(b"\xef\xbb\xbf" + (SQUARE + "f 1 2 3 4\n").encode())
    m = read_obj(path)
    assert len(m.vertices) == 4 and m.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]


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


def _outcome(read):
    """A reader's result, exactly (array bytes, dtypes and shapes), or its error message."""
    try:
        m = read()
    except ObjError as e:
        return "error", str(e)
    return tuple((a.dtype.str, a.shape, a.tobytes())
                 for a in (m.vertices, m.triangles, m.normals, m.normal_index))


@needs_corpus
@pytest.mark.parametrize("name", ["buckyball", "cow", "cube", "cylinder", "dodeca", "icosa",
                                  "mickey", "plane", "smstdodeca"])
def test_corpus_obj_files_take_the_fast_path_and_read_as_line_by_line(name):
    path = MODERN / f"{name}.obj"
    text = path.read_text(encoding="utf-8", errors="replace")
    assert _read_plain(text) is not None
    assert _outcome(lambda: _read_plain(text)) == _outcome(lambda: _read_lines(path, text))


_NUMBER = st.one_of(st.floats(allow_nan=False, width=64).map(repr),
                    st.sampled_from(["0", "-0", "1e3", "+.5", "5.", "1_0", "inf", "x", "1/2"]))
_INDEX = st.one_of(st.integers(-6, 9).map(str),
                   st.sampled_from(["99999999999999999999", "x", ""]))
_CORNER = st.one_of(_INDEX, st.tuples(_INDEX, _INDEX).map("/".join),
                    st.tuples(_INDEX, _INDEX, _INDEX).map("/".join),
                    st.tuples(_INDEX, _INDEX).map("//".join))
_LINE = st.one_of(
    st.lists(_NUMBER, min_size=1, max_size=5).map(lambda w: " ".join(["v"] + w)),
    st.lists(_NUMBER, min_size=3, max_size=3).map(lambda w: " ".join(["vn"] + w)),
    st.just("vt 0.5 0.5"),
    st.lists(_CORNER, min_size=1, max_size=5).map(lambda w: " ".join(["f"] + w)),
    st.sampled_from(["", "# f 1 2 3", "o thing", "s off", "  \t", "\tv\t1 2\t3 ", "f 1 2 3 # x"]))


# what can keep a file that looks plain from being one: an index out of range or of
# another form, or a line the fast path must leave to the line-by-line reader
_FLAWS = st.sampled_from(["f 0 1 2", "f 1 2 {n+1}", "f -1 1 2", "f 1/1 2 3", "f 1 2 3\x00",
                          "f 1 2 99999999999999999999", "f 1 2", "f 1 2 3 1", "v 1 2",
                          "v 1\x00 2 3", "vn 0 1", "vn 0 0 1"])


@st.composite
def _plain_obj(draw):
    """Files the fast path takes (vertices of 3 numbers, triangles of indices in range,
    lines both readers skip), and half the time one flaw (`_FLAWS`) among them."""
    n = draw(st.integers(3, 8))
    lines = [f"v {draw(_NUMBER.filter(lambda w: w not in ('x', '1/2')))} 0 {k}" for k in range(n)]
    lines += [" ".join(["f"] + [str(draw(st.integers(1, n))) for _ in range(3)])
              for _ in range(draw(st.integers(1, 4)))]
    lines += draw(st.lists(st.sampled_from(["", "# c", "g g1", "usemtl m"]), max_size=3))
    if draw(st.booleans()):
        lines.append(draw(_FLAWS).replace("{n+1}", str(n + 1)))
    return draw(st.permutations(lines))


_TRIANGLE = ["v 0 0 0", "v 1 0 0", "v 0 1 0"]


@given(st.one_of(_plain_obj(), st.lists(_LINE, min_size=1, max_size=12)))
@example(["v 1 2", "v 3 4", "v 5 6", "f 1 2 3"])  # 2 numbers each: an error
@example(["v 1 2 3 1", "v 3 4 5 1", "v 5 6 7 1", "f 1 2 3"])  # the weight dropped
@example(["v 0 0 0", "v 1 0 0\x1cf 1 2 3", "v 0 1 0", "f 1 2 3"])  # \x1c is not a line end
@example(_TRIANGLE + ["f 1 2 4"])  # one past the last vertex
@example(_TRIANGLE + ["f 0 1 2"])  # 0 is no index
@example(_TRIANGLE + ["f 1 2 3\x00"])  # int() fails on it, np.array(...).astype would not
@example(_TRIANGLE + ["vn 0 1", "f 1 2 3"])  # a malformed normal
@example(_TRIANGLE + ["v 1 1 0", "f 1 2 3 4"])  # a quad
def test_the_fast_path_reads_what_the_line_by_line_reader_reads_or_leaves_it_to_it(lines):
    """Every file `_read_plain` takes gives what `_read_lines` gives, bit for bit, and
    every plain file that `_read_lines` reads is taken."""
    text = "\n".join(lines)
    path = Path("m.obj")
    fast = _read_plain(text)
    if fast is not None:
        assert _outcome(lambda: fast) == _outcome(lambda: _read_lines(path, text))
    if all(line.split()[:1] in ([], ["v"], ["o"], ["s"], ["g"], ["usemtl"], ["#"])
           or line.split()[:1] == ["f"] and len(line.split()) == 4
           and all(w.isdigit() for w in line.split()[1:]) for line in lines):
        plain = _outcome(lambda: _read_lines(path, text))
        if plain[0] != "error":  # a plain file that reads is read by the fast path
            assert fast is not None


@pytest.mark.parametrize("data, outcome", [
    (b"v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r", [[0, 1, 2]]),  # old Mac line ends
    (b"v 0 0 0\rv 1 0\r", ":2: cannot read 'v 1 0' (expected 3 numbers after 'v', got 2)"),
    ("v 0 0 0\x85v 1 0 0\u2028v 0 1 0\nf 1 2 3".encode(),  # whitespace, not line ends
     ":2: the face refers to vertex 2, but the file has only 1"),
])
def test_lines_end_where_a_text_file_ends_them(tmp_path, data, outcome):
    path = tmp_path / "m.obj"
    path.write_bytes(data)
    if isinstance(outcome, list):
        assert read_obj(path).triangles.tolist() == outcome
    else:
        with pytest.raises(ObjError) as e:
            read_obj(path)
        assert str(e.value) == f"{path}{outcome}"


# -- texture coordinates (vt) ------------------------------------------------------------------



def test_texture_coordinates_kept_when_every_corner_has_one(tmp_path):
    text = SQUARE + UVS + "vn 0 0 1\nf 1/5/1 2/4/1 3/3/1 4/2/1\nf 3/1 4/-1 1/-5\n"
    m = obj(tmp_path, text)
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [2, 3, 0]]
    np.testing.assert_array_equal(m.uvs, [[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.25]])  # (no w)
    assert m.uvs.dtype == np.float64 and m.uv_index.dtype == np.int32
    assert m.uv_index.tolist() == [[4, 3, 2], [4, 2, 1], [0, 4, 0]]
    assert m.normals.shape == (0, 3)  # the second face's corners have no normal


def test_texture_coordinates_count_back_from_the_last_so_far(tmp_path):
    text = SQUARE + "vt 0 0\nvt 1 0\nf 1/-2 2/-1 3/-1\nvt 0.5 0.5\nf 1/-1 3/-3 4/-2\n"
    m = obj(tmp_path, text)
    assert m.uv_index.tolist() == [[0, 1, 1], [2, 0, 1]]


@pytest.mark.parametrize("faces", [
    "f 1/1 2/2 3/3\nf 1 3 4\n",          # a face without texture indices
    "f 1/1 2/2 3\n",                     # one corner without
    "f 1//1 2//1 3//1\n",                # normals but no texture indices
    "f 1/1/1 2//1 3/3/1\n",              # a//c among a/b/c
])
def test_texture_coordinates_dropped_when_a_corner_has_none(tmp_path, faces):
    m = obj(tmp_path, SQUARE + UVS + "vn 0 0 1\n" + faces)
    assert m.uvs.shape == (0, 2) and m.uv_index.shape == (0, 3)
    assert m.triangles[0].tolist() == [0, 1, 2]


def test_no_vt_lines_no_texture_coordinates(tmp_path):
    m = obj(tmp_path, SQUARE + "f 1 2 3 4\n")
    assert m.uvs.shape == (0, 2) and m.uv_index.shape == (0, 3)


def test_a_plain_file_with_vt_lines_reads_as_line_by_line_without_uvs(tmp_path):
    """Triangles of plain indices use no texture coordinates, whichever reader takes the file."""
    text = SQUARE + "vt 0 0\nvt 1 0.5\nf 1 2 3\nf 1 3 4\n"
    m = obj(tmp_path, text)
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert m.uvs.shape == (0, 2) and m.uv_index.shape == (0, 3)
    line_by_line = _read_lines(tmp_path / "m.obj", text)
    assert line_by_line.uvs.shape == (0, 2)
    assert _outcome(lambda: m) == _outcome(lambda: line_by_line)


def test_a_vt_line_of_one_number_has_v_0(tmp_path):
    """OBJ allows `vt u` (v defaults to 0)."""
    m = obj(tmp_path, SQUARE + "vt 0.5\nvt 0.25 1\nf 1/1 2/2 3/1\n")
    assert m.uvs.tolist() == [[0.5, 0.0], [0.25, 1.0]]


@pytest.mark.parametrize("vt", ["vt", "vt 0 one", "vt nan 0"])
def test_the_fast_path_leaves_a_malformed_vt_line_to_the_line_by_line_reader(vt):
    text = SQUARE + vt + "\nf 1 2 3\n"
    with pytest.raises(ObjError):
        _read_lines(Path("m.obj"), text)
    assert _read_plain(text) is None
