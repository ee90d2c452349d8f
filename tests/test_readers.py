"""Issue 14: our own OBJ, STL, PLY and OFF readers read every file exactly as written, or refuse it
naming the line (or record); polygons are triangulated, never dropped; nothing needs FreeCAD."""
import struct

import numpy as np
import pytest

import meshgen
from freecad.quadpatch.core import decompose
from freecad.quadpatch.core.model import MeshError
from freecad.quadpatch.meshio import announced_triangles, estimated_triangles, read_mesh_file

SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)


def read(tmp_path, name, data):
    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return read_mesh_file(path)


def refusal(tmp_path, name, data):
    """The message of the MeshError reading ``data`` gives, without the leading path."""
    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    with pytest.raises(MeshError) as info:
        read_mesh_file(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    return message[len(f"{path}: "):]


# --------------------------------------------------------------------------- OBJ

def test_obj_bom_indentation_crlf_comments_and_continuation(tmp_path):
    text = ("# comment\r\nv 0 0 0\r\n\t v 1 0 0 # the rest of a line is a comment too\r\nv 1 1 \\\r\n 0\r\n"
            "  v 0 1 0\r\ng group\r\nf 1 2 3\r\n f 1 3 4\r\n")
    m = read(tmp_path, "a.obj", b"\xef\xbb\xbf" + text.encode())
    assert m.vertices.tolist() == SQUARE.tolist()
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert (m.format, m.polygons_triangulated, m.unused_vertices, m.warnings) == ("obj", 0, 0, [])


def test_obj_with_old_mac_line_ends(tmp_path):
    m = read(tmp_path, "cr.obj", "v 0 0 0\rv 1 0 0\rv 1 1 0\rv 0 1 0\rf 1 2 3\rf 1 3 4\r")
    assert m.vertices.tolist() == SQUARE.tolist() and m.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]


def test_obj_w_and_colour_after_the_coordinates_are_not_coordinates(tmp_path):
    m = read(tmp_path, "w.obj", "v 0 0 0 1\nv 1 0 0 0.5\nv 1 1 0 0.2 0.3 0.4\nv 0 1 0 1 0.2 0.3 0.4\nf 1 2 3 4\n")
    assert m.vertices.tolist() == SQUARE.tolist()


def test_obj_relative_indices_and_slash_forms(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2//1 3/1\nv 0 1 0\nf -4/1 -2 -1\nf -4 -3 -2\n"
    m = read(tmp_path, "r.obj", text)
    # -1 is the last vertex before the line: 3 on line 6's side of line 7, 4 after it
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 2]]


def test_obj_digits_are_kept_bit_for_bit(tmp_path):
    rng = np.random.default_rng(3)
    V = rng.standard_normal((300, 3)) * 10.0 ** rng.integers(-300, 300, (300, 1))
    V[:3] = [[-0.0, 5e-324, 1.7976931348623157e308], [0.1, 1 / 3, -2.5e-310], [1e22, 123456789.123456789, 7]]
    T = rng.integers(0, 300, (100, 3))
    T[0] = [0, 1, 2]
    meshgen.write_obj(tmp_path / "d.obj", V, T)
    m = read_mesh_file(tmp_path / "d.obj")
    used = np.unique(T)
    assert np.array_equal(m.vertices.view(np.int64), V[used].view(np.int64))    # -0.0 stays -0.0
    assert np.array_equal(m.file_vertex, used)


def test_obj_unused_vertices_are_left_out_and_duplicates_kept(tmp_path):
    text = "v 9 9 9\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 0 0\nv 8 8 8\nf 2 3 4\nf 5 4 3\n"
    m = read(tmp_path, "u.obj", text)
    assert m.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0]]   # the repeated point is not merged
    assert m.triangles.tolist() == [[0, 1, 2], [3, 2, 1]]
    assert m.file_vertex.tolist() == [1, 2, 3, 4] and m.unused_vertices == 2
    assert m.warnings == ["2 vertices that no face uses were left out"]


OBJ_REFUSED = [
    ("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n", "line 2: 'nan' is not a finite number"),
    ("v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n", "line 3: '-inf' is not a finite number"),
    ("v 0 0 0\nv 1 0 1e400\nv 0 1 0\nf 1 2 3\n", "line 2: '1e400' is not a finite number"),
    ("v 0 0 0\nv abc 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: 'abc' is not a number"),
    ("v 0 0 0\nv 0,5 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: '0,5' is not a number (the decimal separator must be '.')"),
    ("v 0 0 0\nv 1.2.3 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: '1.2.3' is not a number"),
    ("v 0 0 0\nv 1 0 0\nv 0 1e 0\nf 1 2 3\n", "line 3: '1e' is not a number"),
    ("v 0 0 0\nv 1_0 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: '1_0' is not a number"),
    ("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "line 2: a vertex needs 3 coordinates (x y z, then optionally w or r g b), "
                                           "found 2 numbers in 'v 1 0'"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "line 4: vertex index 0 (OBJ counts vertices from 1)"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
     "line 4: vertex index 4 is out of range (the file has 3 vertices, 1 to 3)"),
    ("v 0 0 0\nv 1 0 0\nf 1 2 -3\nv 0 1 0\n", "line 3: relative vertex index -3 reaches before the first vertex "
                                              "(only 2 vertices come before this line)"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "line 4: a face needs at least 3 vertices, found 2"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3.0\n", "line 4: '3.0' is not a whole number"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 /2 3\n", "line 4: a face corner starts with '/', without its vertex index"),
    ("v 0 0 \\\n0\nv 1 0 0\nv 0 1 x\nf 1 2 3\n", "line 4: 'x' is not a number"),     # continued lines still count
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles could be read from this file (it holds 3 vertices and no faces)"),
]


@pytest.mark.parametrize("text, message", OBJ_REFUSED, ids=[m[:40] for _, m in OBJ_REFUSED])
def test_obj_faults_are_refused_naming_the_line(tmp_path, text, message):
    assert refusal(tmp_path, "bad.obj", text) == message


# --------------------------------------------------------------------------- polygons

def test_a_convex_pentagon_is_a_fan_and_counted(tmp_path):
    m = read(tmp_path, "p.obj", "v 0 0 0\nv 2 0 0\nv 3 1 0\nv 1 3 0\nv -1 1 0\nf 1 2 3 4 5\n")
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]]
    assert m.polygons_triangulated == 1
    assert m.warnings == ["1 face with more than 3 corners was split into triangles"]


def test_a_polygon_without_area_is_fanned_and_said_so(tmp_path):
    m = read(tmp_path, "c.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nv 4 0 0\nf 1 2 3 4 5\n")
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]]
    assert m.warnings[1] == ("1 of them are not simple polygons (they cross or fold onto themselves) "
                             "and were split as fans from their first corner")


def _area_and_orientation(V, T):
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    z = np.cross(b - a, c - a)[:, 2]
    return z.sum() / 2, z


def test_a_concave_polygon_is_cut_into_ears_inside_it(tmp_path):
    # an L of six corners, concave at (1, 1): a fan from the first corner would leave the polygon
    m = read(tmp_path, "l.obj", "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 4 5 6 1 2 3\n")
    area, z = _area_and_orientation(m.vertices, m.triangles)
    assert len(m.triangles) == 4 and area == 3.0 and np.all(z > 0)   # no triangle folded over, none outside


def test_quads_split_from_the_first_corner_unless_that_folds(tmp_path):
    # a planar convex quad and a lifted (non-planar) one: diagonal 1-3, as written
    m = read(tmp_path, "q.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0.3\nv 0 1 0\nf 1 2 3 4\nf 2 3 4 1\n")
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [1, 2, 3], [1, 3, 0]]
    # a dart, concave at its fourth corner: 1-3 lies outside, so 2-4
    m = read(tmp_path, "d.obj", "v 0 0 0\nv 2 1 0\nv 0 2 0\nv 0.5 1 0\nf 1 2 3 4\n")
    assert m.triangles.tolist() == [[0, 1, 3], [1, 2, 3]]
    area, z = _area_and_orientation(m.vertices, m.triangles)
    assert area == 1.5 and np.all(z > 0)


# --------------------------------------------------------------------------- STL

def _facet(*corners, normal="0 0 1"):
    return (f"facet normal {normal}\n  outer loop\n" + "".join(f"    vertex {c}\n" for c in corners)
            + "  endloop\nendfacet\n")


TWO = _facet("0 0 0", "1 0 0", "1 1 0") + _facet("0 0 0", "1 1 0", "0 1 0")


def test_ascii_stl_triangles_keep_their_own_corners_and_digits(tmp_path):
    m = read(tmp_path, "a.stl", "solid a\n" + _facet("0.1 0.2 0.3", "1.1 0.2 0.3", "1 1 0") + TWO + "endsolid a\n")
    assert m.vertices[:3].tolist() == [[0.1, 0.2, 0.3], [1.1, 0.2, 0.3], [1, 1, 0]]
    assert m.triangles.tolist() == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]     # no point merged: the core welds
    assert (m.format, m.single_precision, m.warnings) == ("stl-ascii", False, [])


@pytest.mark.parametrize("tail", [b"", b"\0" * 300, b"exported by SomeCAD, units mm\n", b"\r\n\r\n"],
                         ids=["none", "nul", "text", "blank"])
def test_ascii_stl_padding_after_endsolid_and_one_facet(tmp_path, tail):
    m = read(tmp_path, "one.stl", ("solid x\n" + _facet("0 0 0", "1 0 0", "0 1 0") + "endsolid x\n").encode() + tail)
    assert m.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]] and m.triangles.tolist() == [[0, 1, 2]]


def test_ascii_stl_case_crlf_and_several_solids(tmp_path):
    text = ("SOLID A\n" + TWO.upper() + "ENDSOLID A\nsolid b\n" + _facet("0 0 1", "1 0 1", "0 1 1") + "endsolid\n")
    m = read(tmp_path, "u.stl", text.replace("\n", "\r\n"))
    assert len(m.triangles) == 3 and m.vertices[-1].tolist() == [0, 1, 1]


STL_REFUSED = [
    ("solid t\n" + _facet("0 0 0", "nan 0 0", "1 1 0") + "endsolid t\n", "line 5: 'nan' is not a finite number"),
    ("solid t\n" + _facet("0 0 0", "1 0,5 0", "1 1 0") + "endsolid t\n",
     "line 5: '0,5' is not a number (the decimal separator must be '.')"),
    ("solid t\n" + _facet("0 0 0", "1 0 0", "1 1 0", "0 1 0") + "endsolid t\n",
     "line 2: the facet has 4 vertex lines; an STL facet is a triangle (3)"),
    ("solid t\n" + TWO + _facet("0 0 0", "1 0 0") + "endsolid t\n",
     "line 16: the facet has 2 vertex lines; an STL facet is a triangle (3)"),
    ("solid t\n" + _facet("0 0 0", "1 0", "1 1 0") + "endsolid t\n",
     "line 5: a vertex needs 3 coordinates, found 2 numbers in 'vertex 1 0'"),
    ("solid t\n" + TWO.replace("  outer loop\n", "", 1) + "endsolid t\n",
     "line 3: expected 'outer loop', found 'vertex 0 0 0'"),
    ("solid t\n" + TWO + "vertex 0 0 0\nendsolid t\n", "line 16: expected 'facet' or 'endsolid', found 'vertex 0 0 0'"),
    ("solid t\n" + TWO + "endsolid t\nfacet normal 0 0 1\n",
     "line 17: the ASCII STL file is truncated ('facet normal 0 0 1' after the last 'endsolid', "
     "which does not end a solid)"),
    ("solid t\n" + TWO, "the ASCII STL file is truncated (it does not end with 'endsolid')"),
    ("this is not a mesh\n", "too short to be an STL file (19 bytes)"),
]


@pytest.mark.parametrize("text, message", STL_REFUSED, ids=[m[:40] for _, m in STL_REFUSED])
def test_ascii_stl_faults_are_refused_naming_the_line(tmp_path, text, message):
    assert refusal(tmp_path, "bad.stl", text) == message


def _binary_stl(V, T, header=b"solid facet-exported binary STL", extra=b"", count=None):
    data = meshgen.stl_binary(V, T, count=count)
    return header.ljust(80, b" ")[:80] + data[80:] + extra


def test_binary_stl_with_a_solid_header_is_binary_and_float32(tmp_path):
    V = SQUARE + [0.1, 0.2, 0.3]
    m = read(tmp_path, "b.stl", _binary_stl(V, [[0, 1, 2], [0, 2, 3]]))
    assert m.vertices.tolist() == V[[0, 1, 2, 0, 2, 3]].astype(np.float32).astype(float).tolist()
    assert (m.format, m.single_precision, len(m.triangles)) == ("stl-binary", True, 2)


def test_binary_stl_faults_name_the_sizes_or_the_record(tmp_path):
    good = _binary_stl(SQUARE, [[0, 1, 2], [0, 2, 3]])
    assert refusal(tmp_path, "t.stl", good[:-7]) == (
        "not a complete binary STL file: its header announces 2 triangles (184 bytes) but the file has 177 bytes "
        "(truncated, or not an STL)")
    assert refusal(tmp_path, "l.stl", good + b"\0" * 10) == (
        "not a binary STL file as written: its header announces 2 triangles (184 bytes) but the file has 194 bytes, "
        "10 more (not an STL, or a wrong count)")
    bad = SQUARE.copy()
    bad[3, 2] = np.inf
    assert refusal(tmp_path, "n.stl", _binary_stl(bad, [[0, 1, 2], [0, 2, 3]])) == (
        "triangle record 2 of 2: a coordinate is NaN or infinite")


def test_float32_warning_for_a_binary_stl_far_from_the_origin(tmp_path):
    V, T = meshgen.fandisk()
    near = read(tmp_path, "near.stl", _binary_stl(V, T))
    assert near.warnings == []
    far = read(tmp_path, "far.stl", _binary_stl(V + 1e5, T))
    assert len(far.warnings) == 1
    assert far.warnings[0].startswith("this file stores single-precision (float32) coordinates")
    assert "move the part near the origin" in far.warnings[0] and "double precision" in far.warnings[0]


# --------------------------------------------------------------------------- PLY

def _ply(fmt, elements, body):
    head = f"ply\nformat {fmt} 1.0\ncomment test\n" + "".join(elements) + "end_header\n"
    return head.encode() + body


VERTEX = "element vertex {}\nproperty float x\nproperty float y\nproperty double z\n"
FACE = "element face {}\nproperty list uchar int vertex_indices\n"
GRID = np.array([[x, y, 0.0] for y in (0, 1) for x in (0, 1, 2, 3)])    # 0-3 bottom row, 4-7 top row
MIXED = [[0, 1, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7, 6]]
MIXED_TRIANGLES = [[0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6]]


def _binary_body(order, V, faces):
    body = b"".join(struct.pack(order + "ffd", *v) for v in V)
    return body + b"".join(struct.pack(f"{order}B{len(f)}i", len(f), *f) for f in faces)


@pytest.mark.parametrize("fmt, order", [("binary_little_endian", "<"), ("binary_big_endian", ">")])
def test_binary_ply_faces_of_mixed_sizes(tmp_path, fmt, order):
    m = read(tmp_path, "m.ply", _ply(fmt, [VERTEX.format(8), FACE.format(4)], _binary_body(order, GRID, MIXED)))
    assert m.vertices.tolist() == GRID.tolist() and m.triangles.tolist() == MIXED_TRIANGLES
    assert (m.format, m.polygons_triangulated, m.single_precision) == ("ply-" + fmt, 2, True)


def test_ascii_ply_faces_of_mixed_sizes_keep_the_digits(tmp_path):
    V = GRID + [0.1, 1 / 3, 0.7]
    # plain floats: numpy 2's repr of an np.float64 is 'np.float64(0.1)', not a number
    body = "".join("%r %r %r\n" % tuple(v) for v in V.tolist()) + "".join(
        f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in MIXED)
    m = read(tmp_path, "a.ply", _ply("ascii", [VERTEX.format(8), FACE.format(4)], body.encode()))
    assert m.vertices.tolist() == V.tolist() and m.triangles.tolist() == MIXED_TRIANGLES
    assert (m.format, m.single_precision) == ("ply-ascii", False)


def test_binary_ply_of_any_layout(tmp_path):
    # colours and normals around x y z, an element before the vertices, extra face properties, a second list
    elements = ["element material 2\nproperty uchar r\nproperty list uchar float weights\n",
                "element vertex 4\nproperty uchar red\nproperty double x\nproperty double y\nproperty double z\n"
                "property float nx\n",
                "element face 2\nproperty short flags\nproperty list ushort uint vertex_index\nproperty list uchar "
                "float texcoord\nproperty float quality\n"]
    body = struct.pack("<BBf", 1, 1, 0.5) + struct.pack("<BB", 2, 0)
    body += b"".join(struct.pack("<Bdddf", 7, *v, 0.0) for v in SQUARE + 1e-3)
    body += struct.pack("<hH3IB6ff", 0, 3, 0, 1, 2, 6, *range(6), 1.0)
    body += struct.pack("<hH3IB0ff", 0, 3, 0, 2, 3, 0, 1.0)
    m = read(tmp_path, "x.ply", _ply("binary_little_endian", elements, body))
    assert m.vertices.tolist() == (SQUARE + 1e-3).tolist() and m.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert m.single_precision is False                      # double x y z


def test_ply_triangle_strips_alternate_and_restart(tmp_path):
    strip = [4, 0, 5, 1, 6, 2, -1, 6, 2, 7, 3, 3, 7]      # the last two make zero-area joins: left out
    elements = [VERTEX.format(8), "element tristrips 1\nproperty list int int vertex_indices\n"]
    body = b"".join(struct.pack("<ffd", *v) for v in GRID) + struct.pack(f"<i{len(strip)}i", len(strip), *strip)
    m = read(tmp_path, "s.ply", _ply("binary_little_endian", elements, body))
    assert m.triangles.tolist() == [[4, 0, 5], [5, 0, 1], [5, 1, 6], [6, 1, 2], [6, 2, 7], [7, 2, 3]]
    area, z = _area_and_orientation(m.vertices, m.triangles)
    assert area == 3.0 and np.all(z > 0)                      # every triangle wound the same way


def _ascii_ply(faces_text, nfaces=2, extra=""):
    body = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n" + faces_text + extra
    return _ply("ascii", [VERTEX.format(4), FACE.format(nfaces)], body.encode())


PLY_REFUSED = [
    (_ascii_ply("3 0 1 2\n3 0 2 3 1\n"), "line 16: the 'face' record holds 5 numbers but the header's layout takes 4"),
    (_ascii_ply("3 0 1 2\n4 0 2 3\n"), "line 16: the list 'vertex_indices' is longer than the record"),
    (_ascii_ply("3 0 1 2\n"), "the PLY header announces 2 'face' records but the file holds 1 (truncated?)"),
    (_ascii_ply("3 0 1 2\n3 0 2 3\n", extra="3 0 1 3\n"), "line 17: more records than the PLY header announces"),
    (_ascii_ply("3 0 1 2\n3 0 2 4\n"), "line 16: vertex index 4 is out of range (the file has 4 vertices, 0 to 3)"),
    (_ascii_ply("3 0 1 2\n2 0 2\n"), "line 16: a face needs at least 3 vertices, found 2"),
    (_ascii_ply("3 0 1 2\n3 0 2 3.5\n"), "line 16: vertex index 3.5 is not a whole number"),
    (_ascii_ply("3 0 1 2\n3 0 2 nan\n"), "line 16: 'nan' is not a finite number"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "the PLY header has no 'end_header' line "
                                                                      "(truncated, or not a PLY file)"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty real x\nend_header\n1\n",
     "line 4: unknown PLY property type 'real'"),
    (b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n",
     "the PLY file has no 'vertex' element"),
]


@pytest.mark.parametrize("data, message", PLY_REFUSED, ids=[m[:40] for _, m in PLY_REFUSED])
def test_ascii_ply_faults_are_refused_naming_the_line(tmp_path, data, message):
    assert refusal(tmp_path, "bad.ply", data) == message


def test_binary_ply_faults_name_the_record(tmp_path):
    fmt, els = "binary_little_endian", [VERTEX.format(8), FACE.format(4)]
    good = _binary_body("<", GRID, MIXED)
    assert refusal(tmp_path, "t.ply", _ply(fmt, els, good[:-5])) == (
        "the PLY header announces 4 'face' records but the file ends in record 4")
    assert refusal(tmp_path, "e.ply", _ply(fmt, els, good + b"xyz")) == (
        "3 bytes after the last record the PLY header announces (the header does not describe the data)")
    far = _binary_body("<", GRID, MIXED[:2] + [[1, 6, 9]] + MIXED[3:])
    assert refusal(tmp_path, "r.ply", _ply(fmt, els, far)) == (
        "face record 3: vertex index 9 is out of range (the file has 8 vertices, 0 to 7)")
    uniform = _binary_body("<", GRID, [[0, 1, 5], [1, 2, 6], [2, 3, 7]])[:-2]
    assert refusal(tmp_path, "u.ply", _ply(fmt, [VERTEX.format(8), FACE.format(3)], uniform)) == (
        "the PLY header announces 3 'face' records but the file ends in record 3")


# --------------------------------------------------------------------------- OFF

def test_off_with_comments_colours_and_quads(tmp_path):
    m = read(tmp_path, "c.off", "COFF # colours\n\n4 2 0\n0 0 0 1 0 0\n1 0 0 1 0 0 1\n1 1 0 0 1 0\n0 1 0 0 0 1\n"
                                "4 0 1 2 3 255 0 0\n3 0 2 3\n")
    assert m.vertices.tolist() == SQUARE.tolist() and m.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 2, 3]]
    assert (m.format, m.polygons_triangulated) == ("off", 1)


OFF_REFUSED = [
    ("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n", "the OFF header announces 4 vertices and 2 faces but the "
                                                          "file holds 5 lines after it (truncated?)"),
    ("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n",
     "line 8: more lines than the OFF header announces (4 vertices, 1 faces)"),
    ("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 4\n", "line 7: vertex index 4 is out of range "
                                                          "(the file has 4 vertices, 0 to 3)"),
    ("OFF 4 1 0\n0 0 0\n1 0\n1 1 0\n0 1 0\n3 0 1 2\n", "line 3: a vertex needs 3 numbers, found 2 numbers in '1 0'"),
    ("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2 3 4 5 6 7\n", "line 7: a face line holds n >= 3, then n "
                                                                    "vertex indices and at most 4 colour numbers, "
                                                                    "not '3 0 1 2 3 4 5 6 7'"),
    ("OFF\n4 1 0\n0 0 0\n1 0 x\n1 1 0\n0 1 0\n3 0 1 2\n", "line 4: 'x' is not a number"),
    ("OFF BINARY\n", "binary OFF files are not supported; save the mesh as ASCII OFF, OBJ or PLY"),
]


@pytest.mark.parametrize("text, message", OFF_REFUSED, ids=[m[:40] for _, m in OFF_REFUSED])
def test_off_faults_are_refused_naming_the_line(tmp_path, text, message):
    assert refusal(tmp_path, "bad.off", text) == message


# --------------------------------------------------------------------------- announced counts

def test_announced_triangles_reads_only_the_header(tmp_path):
    stl = tmp_path / "huge.stl"                      # sparse: 5 GB announced, nothing written after the header
    with open(stl, "wb") as fh:
        fh.write(b"binary".ljust(80) + (10 ** 8).to_bytes(4, "little"))
        fh.truncate(84 + 50 * 10 ** 8)
    assert announced_triangles(stl) == 10 ** 8
    ply = tmp_path / "huge.ply"
    with open(ply, "wb") as fh:
        fh.write(_ply("binary_little_endian", [VERTEX.format(10 ** 8), FACE.format(2 * 10 ** 8)], b""))
        fh.truncate(10 ** 10)
    assert announced_triangles(ply) == 2 * 10 ** 8


def test_announced_triangles_of_each_format(tmp_path):
    V, T = meshgen.torus(8, 10)
    paths = {name: tmp_path / name for name in ("t.stl", "a.stl", "t.obj", "t.ply", "t.off", "t.amf")}
    paths["t.stl"].write_bytes(meshgen.stl_binary(V, T))
    paths["a.stl"].write_bytes(meshgen.stl_ascii(V, T))
    meshgen.write_obj(paths["t.obj"], V, T)
    body = "".join("%r %r %r\n" % tuple(v) for v in V.tolist()) + "".join("3 %d %d %d\n" % tuple(t) for t in T)
    paths["t.ply"].write_bytes(_ply("ascii", [VERTEX.format(len(V)), FACE.format(len(T))], body.encode()))
    paths["t.off"].write_text(f"OFF\n# c\n{len(V)} {len(T)} 0\n")
    paths["t.amf"].write_text("<amf/>")
    got = {name: announced_triangles(p) for name, p in paths.items()}
    size = {name: p.stat().st_size for name, p in paths.items()}
    assert got == {"t.stl": len(T), "a.stl": None, "t.obj": None, "t.ply": len(T),
                   "t.off": min(len(T), size["t.off"] // 8), "t.amf": None}
    # files without a header count get an estimate from their size, on the high side
    estimated = {name: estimated_triangles(p) for name, p in paths.items()}
    assert estimated == dict(got, **{"a.stl": size["a.stl"] // 200, "t.obj": size["t.obj"] // 30})
    assert len(T) <= estimated["t.obj"] < 3 * len(T) and len(T) <= estimated["a.stl"] < 3 * len(T)
    # a header that lies is capped by what the file can hold, so that the reader gives the truer message
    paths["t.stl"].write_bytes(meshgen.stl_binary(V, T, count=10 ** 9))
    assert announced_triangles(paths["t.stl"]) == len(T)


# --------------------------------------------------------------------------- far from the origin

@pytest.fixture(scope="module")
def fandisk_at_origin(tmp_path_factory):
    """fandisk as OBJ and ASCII STL with every digit: {format: (vertices, (patches, leftover))}."""
    V, T = meshgen.fandisk()
    folder = tmp_path_factory.mktemp("origin")
    return {ext: _read_and_decompose(folder, ext, V, T) for ext in ("obj", "stl")}


def _read_and_decompose(folder, ext, V, T):
    path = folder / f"fandisk.{ext}"
    if ext == "obj":
        meshgen.write_obj(path, V, T)
    else:
        path.write_bytes(meshgen.stl_ascii(V, T))
    m = read_mesh_file(path)
    dec = decompose(m.vertices, m.triangles)
    return m.vertices, (dec.stats["patches"], len(dec.leftover_triangles), dec.stats["welded_vertices"])


@pytest.mark.parametrize("offset", [1e6, 1e9])
@pytest.mark.parametrize("ext", ["obj", "stl"])
def test_fandisk_far_from_the_origin_reads_and_decomposes_as_at_the_origin(tmp_path, fandisk_at_origin, ext, offset):
    V, T = meshgen.fandisk()
    near, near_result = fandisk_at_origin[ext]
    far, far_result = _read_and_decompose(tmp_path, ext, V + offset, T)
    size = np.abs(near).max()
    assert np.abs((far - offset) - near).max() <= 1e-6 * size
    assert far_result == near_result and far_result[2] == len(V)     # no vertex merged, none lost
