"""meshio: read_mesh / read_mesh_file keep every file's own digits, merge nothing, and fall back to
FreeCAD's Mesh module only for formats our readers do not know."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import meshgen
from freecad.quadpatch.core.model import MeshError
from freecad.quadpatch.fcenv import load_mesh
from freecad.quadpatch.meshio import read_mesh, read_mesh_file

# 0.1, 0.7, 1/3 ... are not float32 numbers: FreeCAD's float32 points would move them by ~1e-9
CORNERS = np.array([[0.1, 0.2, 0.3], [1.1, 0.2, 0.3], [1.1, 1.7, 0.3], [0.1, 1.7, 0.9], [0.6, 0.95, 1 / 3]])
FACES = [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _mesh_module():
    """FreeCAD's Mesh module, or None where FreeCAD is not installed."""
    try:
        return load_mesh()
    except ImportError:
        return None


Mesh = _mesh_module()
needs_freecad = pytest.mark.skipif(Mesh is None, reason="FreeCAD is not available")


def test_obj_vertices_keep_the_file_digits_not_float32(tmp_path):
    path = tmp_path / "pyramid.obj"
    meshgen.write_obj(path, CORNERS, FACES)
    V, T = read_mesh(path)
    assert V.dtype == np.float64 and T.dtype == np.int64
    assert np.array_equal(V, CORNERS) and T.tolist() == [list(f) for f in FACES]
    assert np.any(V != V.astype(np.float32))


def test_unused_vertices_are_left_out_and_repeated_ones_kept(tmp_path):
    # an unused vertex first (left out) and a corner written twice (kept: the core welds it)
    pts = np.vstack([[[5.5, 5.1, 5.3]], CORNERS, CORNERS[:1]])
    faces = [(a + 1, b + 1, c + 1) for a, b, c in FACES]
    faces[0] = (6, 2, 5)
    path = tmp_path / "messy.obj"
    meshgen.write_obj(path, pts, faces)
    V, T = read_mesh(path)
    assert np.array_equal(V, np.vstack([CORNERS, CORNERS[:1]]))
    assert T.tolist() == [[5, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]


def test_two_values_on_one_float32_keep_their_own_digits(tmp_path):
    # 0.1 and the next double after it round to the same float32: FreeCAD merged them into one point
    close = np.nextafter(0.1, 1.0)
    pts = np.vstack([CORNERS, [[close, 0.2, 0.3]]])
    path = tmp_path / "clash.obj"
    meshgen.write_obj(path, pts, FACES + [(5, 1, 2)])
    V, T = read_mesh(path)
    assert np.array_equal(V, pts) and T[-1].tolist() == [5, 1, 2]


def test_ascii_stl_keeps_its_digits_and_binary_stl_its_float32(tmp_path):
    ascii_path = tmp_path / "p.stl"
    ascii_path.write_bytes(meshgen.stl_ascii(CORNERS, FACES))
    V, T = read_mesh(ascii_path)
    assert np.array_equal(V, CORNERS[np.array(FACES).ravel()]) and T.tolist() == [[0, 1, 2], [3, 4, 5], [6, 7, 8],
                                                                                [9, 10, 11]]
    bin_path = tmp_path / "b.stl"          # its header starts with "solid": still binary
    bin_path.write_bytes(meshgen.stl_binary(CORNERS, FACES))
    m = read_mesh_file(bin_path)
    assert np.array_equal(m.vertices, CORNERS[np.array(FACES).ravel()].astype(np.float32).astype(np.float64))
    assert (m.format, m.single_precision) == ("stl-binary", True)


@pytest.mark.parametrize("junk, message", [("v 1 2\n", "line 1: a vertex needs 3 coordinates"),
                                           ("v nan 0 0\n", "line 1: 'nan' is not a finite number"),
                                           ("v a b c\n", "line 1: 'a' is not a number")])
def test_odd_vertex_lines_are_refused_with_their_line(tmp_path, junk, message):
    path = tmp_path / "odd.obj"
    meshgen.write_obj(path, CORNERS, FACES, header=junk)
    with pytest.raises(MeshError) as info:
        read_mesh(path)
    assert str(info.value).startswith(f"{path}: {message}")


def test_read_mesh_gives_the_arrays_of_read_mesh_file(tmp_path):
    path = tmp_path / "q.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\nf 1 2 3 4\n")
    V, T = read_mesh(path)
    m = read_mesh_file(path)
    assert np.array_equal(V, m.vertices) and np.array_equal(T, m.triangles)
    assert T.tolist() == [[0, 1, 2], [0, 2, 3]] and (m.polygons_triangulated, m.unused_vertices) == (1, 1)


@pytest.mark.parametrize("kind, message", [("missing", "no such file"), ("folder", "is a folder, not a mesh file"),
                                           ("empty", "the file is empty")])
def test_paths_that_are_not_mesh_files(tmp_path, kind, message):
    path = tmp_path / "x.obj"
    if kind == "folder":
        path.mkdir()
    elif kind == "empty":
        path.write_bytes(b"")
    with pytest.raises(MeshError) as info:
        read_mesh(path)
    assert str(info.value) == f"{path}: {message}"


#: Reads an OBJ and an STL with FreeCAD's modules blocked: any import of them raises, and is recorded
#: (a reader that caught the ImportError and went on would still be seen).  Only what ``import freecad``
#: itself loaded cannot be blocked: Debian 13's own /usr/lib/python3/dist-packages/freecad/__init__.py
#: imports FreeCAD, so there the namespace package cannot exist without it.
NO_FREECAD = """
import json, sys
import freecad
BLOCK = {"FreeCAD", "FreeCADGui", "Mesh", "MeshPart", "Part"} - set(sys.modules)
tried = []

class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCK:
            tried.append(name)
            raise ImportError("blocked by the test: " + name)

sys.meta_path.insert(0, Blocker())
from freecad.quadpatch.meshio import read_mesh
counts = [len(read_mesh(p)[1]) for p in sys.argv[1:]]
print(json.dumps({"counts": counts, "blocked": sorted(BLOCK), "tried": tried,
                  "freecad_init": getattr(freecad, "__file__", None)}))
"""


def _init_imports_freecad(init):
    """Whether the ``freecad`` package's own __init__.py (a system one: ours has none) imports FreeCAD."""
    if not init:
        return False
    with open(init, encoding="utf-8") as f:
        return "import FreeCAD" in f.read()


def test_our_formats_need_no_freecad(tmp_path):
    meshgen.write_obj(tmp_path / "a.obj", CORNERS, FACES)
    (tmp_path / "a.stl").write_bytes(meshgen.stl_binary(CORNERS, FACES))
    res = subprocess.run([sys.executable, "-c", NO_FREECAD, str(tmp_path / "a.obj"), str(tmp_path / "a.stl")],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    # Debian 13's freecad/__init__.py may print a notice first: the report is the last line
    report = json.loads(res.stdout.splitlines()[-1])
    assert report["counts"] == [4, 4] and report["tried"] == [], report
    assert {"FreeCADGui", "Mesh", "MeshPart", "Part"} <= set(report["blocked"]), report
    if not _init_imports_freecad(report["freecad_init"]):
        assert "FreeCAD" in report["blocked"], report


@needs_freecad
def test_other_formats_are_read_by_freecad(tmp_path):
    mesh = Mesh.Mesh()
    mesh.addFacet(0, 0, 0, 1, 0, 0, 0, 1, 0.1)
    mesh.addFacet(1, 0, 0, 1, 1, 0, 0, 1, 0.1)
    path = str(tmp_path / "m.bms")            # FreeCAD's own binary mesh format
    mesh.write(path)
    m = read_mesh_file(path)
    assert (m.format, m.single_precision, len(m.vertices), len(m.triangles)) == ("freecad", True, 4, 2)
    assert m.vertices[m.triangles[0]].tolist() == [[0, 0, 0], [1, 0, 0], np.float32([0, 1, 0.1]).tolist()]


@needs_freecad
def test_a_format_freecad_does_not_know_is_refused_in_one_sentence(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("hello")
    with pytest.raises(MeshError) as info:
        read_mesh(path)
    assert str(info.value).startswith(f"{path}: FreeCAD cannot read this file as a mesh (")
