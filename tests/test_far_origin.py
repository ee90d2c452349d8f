"""The workbench far from the origin (issue 14, point 3): the exact importer and the feature on its meshes.

FreeCAD's meshes hold float32 points, so fandisk (a part a few units across)
moved 1e9 from the origin, where float32 points lie 64 units apart, is
destroyed by FreeCAD's own import.  Imported through freecad.quadpatch.importer
it must decompose exactly as at the origin, and its shape must land where the
mesh is, also after the document is saved and reopened.  Headless FreeCAD, as
tests/test_feature.py.
"""
import contextlib
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import meshgen
from freecad.quadpatch import fcenv

try:
    FreeCAD = fcenv.load_freecad()
except fcenv.FreeCADNotFound:
    pytest.skip("FreeCAD is not installed", allow_module_level=True)

import Mesh  # noqa: E402

from freecad.quadpatch import exactmesh, feature, importer, make_patches  # noqa: E402
from freecad.quadpatch import core  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
OFFSETS = (1e6, 1e9)
FAST = {"degree": 1}          # the decomposition is what differs; degree 1 builds in a third of the time


@pytest.fixture(scope="module")
def fandisk():
    return meshgen.fandisk()


def write(folder, kind, vertices, triangles, offset):
    """fandisk moved by ``offset``, every coordinate written with all its digits."""
    path = os.path.join(str(folder), f"fandisk_{offset:g}.{kind}")
    v = vertices + offset
    if kind == "obj":
        meshgen.write_obj(path, v, triangles)
        return path
    if kind == "stl":
        text = meshgen.stl_ascii(v, triangles).decode()
    elif kind == "off":
        text = f"OFF\n{len(v)} {len(triangles)} 0\n" + _rows("", v, "%r") + _rows("3 ", triangles, "%d")
    else:
        text = (f"ply\nformat ascii 1.0\nelement vertex {len(v)}\nproperty double x\nproperty double y\n"
                f"property double z\nelement face {len(triangles)}\nproperty list uchar int vertex_indices\n"
                f"end_header\n" + _rows("", v, "%r") + _rows("3 ", triangles, "%d"))
    with open(path, "w") as f:
        f.write(text)
    return path


def _rows(prefix, array, fmt):
    return "".join(prefix + " ".join(fmt % x for x in row) + "\n" for row in array.tolist())


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("FarOrigin")
    name = d.Name
    yield d
    if name in FreeCAD.listDocuments():
        FreeCAD.closeDocument(name)


@contextlib.contextmanager
def capturing():
    """The Decompositions the feature computes, in order, while the block runs (a spy on the core's decompose)."""
    calls = []
    real = core.decompose
    core.decompose = lambda *args, **kwargs: calls.append(real(*args, **kwargs)) or calls[-1]
    try:
        yield calls
    finally:
        core.decompose = real


@pytest.fixture
def seen():
    with capturing() as calls:
        yield calls


def outcome(obj, dec):
    """What must not depend on where the part is: the counts, the faces' patches and every patch's grid."""
    return {"counts": (obj.Status, obj.Patches, obj.Quads, obj.LeftoverTriangles, obj.Faces),
            "face_patch": list(obj.FacePatch),
            "grids": [(p.grid.tolist(), p.periodic) for p in dec.patches],
            "leftover": dec.leftover_triangles.tolist()}


def centre_and_size(box):
    return np.array([box.Center.x, box.Center.y, box.Center.z]), max(box.XLength, box.YLength, box.ZLength)


@pytest.fixture(scope="module")
def at_origin(fandisk, tmp_path_factory):
    """The workbench's result for fandisk at the origin, per (file kind, degree) that the tests compare with."""
    folder = tmp_path_factory.mktemp("origin")
    results = {}
    for kind, degree in (("obj", 1), ("obj", 3), ("stl", 1)):
        d = FreeCAD.newDocument("Origin")
        try:
            with capturing() as calls:
                obj = make_patches(importer.insert(write(folder, kind, *fandisk, 0.0), d.Name), degree=degree)
            results[kind, degree] = outcome(obj, calls[-1]), centre_and_size(obj.Shape.BoundBox)
        finally:
            FreeCAD.closeDocument(d.Name)
    return results


# --- the importer -----------------------------------------------------------------------------

@pytest.mark.parametrize("offset", (0.0,) + OFFSETS)
def test_importer_keeps_every_digit_and_puts_the_offset_in_the_placement(fandisk, tmp_path, doc, offset):
    v, t = fandisk
    mesh = importer.insert(write(tmp_path, "obj", v, t, offset), doc.Name)
    assert mesh.TypeId == "Mesh::Feature" and mesh.Label == f"fandisk_{offset:g}"
    exact = np.array(getattr(mesh, exactmesh.VERTICES)).reshape(-1, 3)
    assert np.array_equal(exact, v + offset), "the file's double-precision vertices, unchanged and in order"
    base = mesh.Placement.Base
    origin = np.array([base.x, base.y, base.z])
    assert mesh.Placement.Rotation.isIdentity()
    if offset == 0:
        assert np.array_equal(origin, np.zeros(3)), "a part near the origin keeps an identity Placement"
    else:
        assert np.all(np.abs(origin - (v.min(0) + v.max(0)) / 2 - offset) <= 4), "the origin is near the centre"
    local_mesh = exactmesh.local_mesh(mesh)
    points = np.array([(p.x, p.y, p.z) for p in local_mesh.Topology[0]])
    assert np.array_equal(points, (exact - origin).astype(np.float32).astype(np.float64))
    assert [tuple(f) for f in local_mesh.Topology[1]] == [tuple(f) for f in t.tolist()]
    assert set(mesh.getEditorMode(exactmesh.VERTICES)) == {"ReadOnly", "Hidden"}
    assert "Touched" not in mesh.State


@pytest.mark.parametrize("kind", ["stl", "off", "ply"])
def test_every_format_keeps_every_digit(fandisk, tmp_path, doc, kind):
    v, t = fandisk
    mesh = importer.insert(write(tmp_path, kind, v, t, 1e9), doc.Name)
    exact = np.array(getattr(mesh, exactmesh.VERTICES)).reshape(-1, 3)
    points, facets = mesh.Mesh.Topology
    assert np.array_equal(exact[np.array(facets)], (v + 1e9)[t]), "the same triangles, corner for corner, exactly"
    assert np.abs(np.array([(p.x, p.y, p.z) for p in points]) - exact).max() < 1e-6


def test_an_stl_file_s_repeated_corners_become_shared_points(fandisk, tmp_path, doc):
    v, t = fandisk
    mesh = importer.insert(write(tmp_path, "stl", v, t, 1e9), doc.Name)
    assert mesh.Mesh.CountPoints == len(np.unique(v[t.ravel()], axis=0)) and mesh.Mesh.CountFacets == len(t)
    exact = np.array(getattr(mesh, exactmesh.VERTICES)).reshape(-1, 3)
    assert np.array_equal(np.unique(exact, axis=0), np.unique(v[t.ravel()] + 1e9, axis=0))


def test_open_makes_a_document_named_after_the_file(fandisk, tmp_path):
    path = write(tmp_path, "obj", *fandisk, 1e6)
    before = set(FreeCAD.listDocuments())
    mesh = importer.open(path)
    try:
        assert set(FreeCAD.listDocuments()) - before == {mesh.Document.Name}
        assert mesh.Document.Label == "fandisk_1e+06" and mesh.Mesh.CountFacets == len(fandisk[1])
    finally:
        FreeCAD.closeDocument(mesh.Document.Name)


def test_a_bad_file_raises_mesh_error_and_adds_nothing(tmp_path, doc):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nnot a mesh\n")
    docs = set(FreeCAD.listDocuments())
    for call in (lambda: importer.insert(str(bad), doc.Name), lambda: importer.open(str(bad)),
                 lambda: importer.insert(str(tmp_path / "missing.stl"), doc.Name)):
        with pytest.raises(core.MeshError):
            call()
    assert doc.Objects == [] and set(FreeCAD.listDocuments()) == docs


def test_the_import_type_is_registered_once():
    importer.register()
    assert importer.register() is False
    filters = [f for f in FreeCAD.getImportType().values()
               if importer.MODULE in ([f] if isinstance(f, str) else f)]
    for ext in ("obj", "stl", "ply", "off"):
        modules = FreeCAD.getImportType(ext)
        assert importer.MODULE in ([modules] if isinstance(modules, str) else modules), ext
    assert filters


def test_freecad_s_own_file_loading_reaches_the_importer(fandisk, tmp_path, doc):
    """What File > Import does once the user picks the filter: FreeCAD imports the module and calls insert()."""
    importer.register()
    FreeCAD.loadFile(write(tmp_path, "obj", *fandisk, 1e9), doc.Name, importer.MODULE)
    (mesh,) = doc.Objects
    assert exactmesh.VERTICES in mesh.PropertiesList and mesh.Placement.Base.x > 1e9 - 8


def test_starting_freecad_does_not_register_the_importer():
    """FreeCAD asks which module to use for every file whose extension two importers claim (STL and OFF
    would then ask on each open and drop): the filter is the user's choice (importer.register), the
    workbench's Import command needs none."""
    code = (f"import sys; sys.path.insert(0, {os.path.dirname(HERE)!r}); "
            "from freecad.quadpatch.fcenv import load_freecad; FreeCAD = load_freecad(); "
            f"exec(open({os.path.join(os.path.dirname(HERE), 'Init.py')!r}).read(), {{'FreeCAD': FreeCAD}}); "
            "print(FreeCAD.getImportType('stl'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "freecad.quadpatch" not in out, out


# --- the feature on imported meshes -----------------------------------------------------------

@pytest.mark.parametrize("kind", ["obj", "stl"])
@pytest.mark.parametrize("offset", OFFSETS)
def test_far_from_the_origin_the_decomposition_is_the_origin_s(fandisk, at_origin, tmp_path, doc, seen, kind, offset):
    mesh = importer.insert(write(tmp_path, kind, *fandisk, offset), doc.Name)
    obj = make_patches(mesh, **FAST)
    expected, (centre0, size0) = at_origin[kind, 1]
    assert outcome(obj, seen[-1]) == expected
    assert np.array_equal(seen[-1].vertices, np.array(getattr(mesh, exactmesh.VERTICES)).reshape(-1, 3)
                          - np.array(mesh.Placement.Base)), "decomposed in the mesh's own, exact coordinates"
    centre, size = centre_and_size(obj.Shape.BoundBox)
    assert np.abs(centre - (centre0 + offset)).max() <= 1e-6 * size0
    assert abs(size - size0) <= 1e-6 * size0


def test_bicubic_surfaces_at_1e9_are_the_origin_s_too(fandisk, at_origin, tmp_path, doc, seen):
    mesh = importer.insert(write(tmp_path, "obj", *fandisk, 1e9), doc.Name)
    obj = make_patches(mesh)
    expected, (centre0, size0) = at_origin["obj", 3]
    assert outcome(obj, seen[-1]) == expected
    assert obj.Degree == 3 and obj.Valid
    centre, _ = centre_and_size(obj.Shape.BoundBox)
    assert np.abs(centre - (centre0 + 1e9)).max() <= 1e-6 * size0
    assert obj.MaxDeviation <= 1e-6 * size0 and "Touched" not in obj.State


@pytest.mark.parametrize("offset", [0.0, 1e6])
def test_the_surfaces_pass_through_the_file_s_own_vertices(fandisk, tmp_path, doc, offset):
    """Every digit counts: float32 points would be off by up to a quarter of a millionth of the part."""
    v, t = fandisk
    obj = make_patches(importer.insert(write(tmp_path, "obj", v, t, offset), doc.Name), **FAST)
    corners = np.array([(p.X, p.Y, p.Z) for p in obj.Shape.Vertexes])
    nearest = [np.abs(v + offset - c).max(axis=1).min() for c in corners]
    assert max(nearest) <= 4 * np.spacing(offset + 20.0)     # a few double-precision steps at the part


@pytest.mark.parametrize("offset", OFFSETS)
def test_freecad_s_own_import_far_away_loses_the_part(fandisk, at_origin, tmp_path, doc, seen, offset):
    """Why the importer exists: the same file through FreeCAD's Mesh module gives another result (or none)."""
    mesh = doc.addObject("Mesh::Feature", "Own")
    own = Mesh.Mesh()
    own.read(write(tmp_path, "obj", *fandisk, offset))
    mesh.Mesh = own
    try:
        obj = make_patches(mesh, **FAST)
        got = outcome(obj, seen[-1])
    except feature.QuadPatchError as err:
        got = str(err)
    assert got != at_origin["obj", 1][0]


def test_save_and_reopen_keeps_the_exact_vertices_and_the_result(fandisk, at_origin, tmp_path, doc, seen):
    mesh = importer.insert(write(tmp_path, "obj", *fandisk, 1e9), doc.Name)
    obj = make_patches(mesh, **FAST)
    exact = list(getattr(mesh, exactmesh.VERTICES))
    path = str(tmp_path / "far.FCStd")
    doc.saveAs(path)
    names = mesh.Name, obj.Name
    FreeCAD.closeDocument(doc.Name)
    reopened = FreeCAD.openDocument(path)
    try:
        mesh, obj = (reopened.getObject(n) for n in names)
        assert getattr(mesh, exactmesh.VERTICES) == exact, "doubles survive the .FCStd bit for bit"
        assert mesh.Placement.Base == FreeCAD.Vector(*exactmesh.local_origin(fandisk[0] + 1e9))
        obj.touch()
        reopened.recompute()
        expected, (centre0, size0) = at_origin["obj", 1]
        assert outcome(obj, seen[-1]) == expected
        assert np.array_equal(seen[-1].vertices, np.reshape(exact, (-1, 3)) - np.array(mesh.Placement.Base))
        centre, _ = centre_and_size(obj.Shape.BoundBox)
        assert np.abs(centre - (centre0 + 1e9)).max() <= 1e-6 * size0
    finally:
        FreeCAD.closeDocument(reopened.Name)


def test_an_edited_mesh_falls_back_to_its_own_points(fandisk, tmp_path, doc, seen):
    mesh = importer.insert(write(tmp_path, "obj", *fandisk, 0.0), doc.Name)
    edited = mesh.Mesh.copy()
    edited.translate(1.0, 0.0, 0.0)        # the points no longer match the exact vertices
    mesh.Mesh = edited
    obj = make_patches(mesh, **FAST)
    assert obj.Status == "OK"
    points = np.array([(p.x, p.y, p.z) for p in exactmesh.local_mesh(mesh).Topology[0]])
    assert np.array_equal(seen[-1].vertices, points)


# --- placed meshes: the shape lands where the mesh is -----------------------------------------

def placed_grid(doc, placement):
    v, t = meshgen.curved_grid(8, 6, seed=3)
    mesh = doc.addObject("Mesh::Feature", "Placed")
    mesh.Mesh = Mesh.Mesh([[tuple(v[k]) for k in tri] for tri in t.tolist()])
    mesh.Placement = placement
    return mesh


def far_from_shape(obj, mesh):
    """Largest distance from a vertex of the feature's shape to the nearest point of the placed mesh."""
    points = np.array([(p.x, p.y, p.z) for p in mesh.Mesh.Topology[0]])
    corners = np.array([(p.X, p.Y, p.Z) for p in obj.Shape.Vertexes])
    return max(np.linalg.norm(points - c, axis=1).min() for c in corners)


def test_the_shape_of_a_placed_mesh_lands_on_the_mesh(doc, seen):
    placement = FreeCAD.Placement(FreeCAD.Vector(1e6, -250.0, 3.5), FreeCAD.Rotation(FreeCAD.Vector(1, 2, 3), 37))
    mesh = placed_grid(doc, placement)
    obj = make_patches(mesh, **FAST)
    assert obj.Status == "OK" and obj.Placement.Base == mesh.Placement.Base
    assert obj.Placement.Rotation.Q == pytest.approx(mesh.Placement.Rotation.Q, abs=1e-15)   # via a matrix
    assert far_from_shape(obj, mesh) <= 1e-9 * 1e6
    local = np.array([(p.x, p.y, p.z) for p in exactmesh.local_mesh(mesh).Topology[0]])
    assert np.array_equal(seen[-1].vertices, local), "decomposed in the mesh's own coordinates"
    assert "Touched" not in obj.State and obj.getEditorMode("Placement") == ["ReadOnly"]


def test_moving_the_mesh_moves_the_shape(doc):
    mesh = placed_grid(doc, FreeCAD.Placement())
    obj = make_patches(mesh, **FAST)
    before = obj.Shape.BoundBox
    mesh.Placement = FreeCAD.Placement(FreeCAD.Vector(0, 0, 1e9), FreeCAD.Rotation(FreeCAD.Vector(0, 0, 1), 90))
    doc.recompute()
    assert obj.Status == "OK" and far_from_shape(obj, mesh) <= 1e-6
    after = obj.Shape.BoundBox
    assert after.ZMin == pytest.approx(before.ZMin + 1e9, abs=1e-6)
    assert (after.XLength, after.YLength) == pytest.approx((before.YLength, before.XLength), abs=1e-6)
    assert math.isclose(obj.Placement.Base.z, 1e9)
