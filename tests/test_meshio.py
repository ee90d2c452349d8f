"""Mesh files -> arrays: FreeCAD decides the topology, text files keep their double-precision digits."""
import numpy as np
import pytest

import meshgen
from freecad.quadpatch.meshio import read_mesh

# 0.1, 0.7, 1/3 ... are not float32 numbers: FreeCAD's float32 points would move them by ~1e-9
CORNERS = np.array([[0.1, 0.2, 0.3], [1.1, 0.2, 0.3], [1.1, 1.7, 0.3], [0.1, 1.7, 0.9], [0.6, 0.95, 1 / 3]])
FACES = [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)]


def _by_triangles(V, T):
    """Corner coordinates of every triangle, in a form independent of vertex numbering."""
    V = np.asarray(V)
    return sorted(tuple(sorted(map(tuple, V[list(t)]))) for t in T)


def test_obj_vertices_keep_the_file_digits_not_float32(tmp_path):
    path = tmp_path / "pyramid.obj"
    meshgen.write_obj(path, CORNERS, FACES)
    V, T = read_mesh(path)
    assert len(T) == 4
    assert _by_triangles(V, T) == _by_triangles(CORNERS, FACES)  # exact, not within float32's 6e-8
    assert np.any(V != V.astype(np.float32))


def test_unused_and_repeated_obj_vertices_still_map_to_their_digits(tmp_path):
    # an unused vertex first (FreeCAD drops it) and a corner written twice (FreeCAD merges it)
    pts = np.vstack([[[5.5, 5.1, 5.3]], CORNERS, CORNERS[:1]])
    faces = [(a + 1, b + 1, c + 1) for a, b, c in FACES]
    faces[0] = (6, 2, 5)
    path = tmp_path / "messy.obj"
    meshgen.write_obj(path, pts, faces)
    V, T = read_mesh(path)
    assert _by_triangles(V, T) == _by_triangles(CORNERS, FACES)


def test_two_file_values_on_one_float32_keep_freecads_point(tmp_path):
    # 0.1 and the next double after it round to the same float32: which digits are meant is unknowable
    close = np.nextafter(0.1, 1.0)
    pts = np.vstack([CORNERS, [[close, 0.2, 0.3]]])
    path = tmp_path / "clash.obj"
    meshgen.write_obj(path, pts, FACES + [(5, 1, 2)])
    V, T = read_mesh(path)
    at = np.abs(V - [0.1, 0.2, 0.3]).max(axis=1) < 1e-6
    assert at.any()
    assert np.all(V[at] == CORNERS[0].astype(np.float32).astype(np.float64))
    assert 1.1 in V[:, 0].tolist() and 0.9 in V[:, 2].tolist()  # the other points keep their digits


def test_ascii_stl_keeps_its_digits_and_binary_stl_its_float32(tmp_path):
    ascii_path = tmp_path / "p.stl"
    ascii_path.write_bytes(meshgen.stl_ascii(CORNERS, FACES))
    V, T = read_mesh(ascii_path)
    assert _by_triangles(V, T) == _by_triangles(CORNERS, FACES)

    bin_path = tmp_path / "b.stl"          # its header starts with "solid": still binary
    bin_path.write_bytes(meshgen.stl_binary(CORNERS, FACES))
    Vb, Tb = read_mesh(bin_path)
    c32 = CORNERS.astype(np.float32).astype(np.float64)
    assert _by_triangles(Vb, Tb) == _by_triangles(c32, FACES)


@pytest.mark.parametrize("junk", ["v 1 2\n", "v nan 0 0\n", "v a b c\n"])
def test_odd_vertex_lines_never_break_reading(tmp_path, junk):
    path = tmp_path / "odd.obj"
    meshgen.write_obj(path, CORNERS, FACES, header=junk)
    try:
        V, T = read_mesh(path)
    except Exception as exc:  # FreeCAD may refuse the file: then with our one-line error
        from freecad.quadpatch.core.model import MeshError
        assert isinstance(exc, MeshError)
        return
    assert len(T) >= 4 and np.all(np.isfinite(V))
    # A line of two numbers is not a triple, so the rest keep their digits; a
    # triple that is not three finite numbers sends the whole file back to
    # FreeCAD's float32 points (meshio.exact_points).
    c32 = CORNERS.astype(np.float32)
    hits = 0
    for x in V:
        hit = np.all(x.astype(np.float32) == c32, axis=1)
        if hit.any():
            hits += 1
            expect = CORNERS[hit][0] if junk == "v 1 2\n" else c32[hit][0].astype(np.float64)
            assert np.array_equal(x, expect), (x, expect)
    assert hits >= 4
