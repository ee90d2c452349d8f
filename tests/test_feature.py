"""The QuadPatch document object without a GUI: create, recompute, edit, save/reopen, undo, errors.

Most tests run the feature on stand-in layers (tests/gui_macros/standin.py) so
that they test the feature, not the decomposition; the last ones run it on the
real core and CAD layers.
"""
import json
import math
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "gui_macros"))

from freecad.quadpatch import fcenv  # noqa: E402

try:
    FreeCAD = fcenv.load_freecad()
except fcenv.FreeCADNotFound:
    pytest.skip("FreeCAD is not installed", allow_module_level=True)

import Mesh  # noqa: E402

import standin  # noqa: E402
from freecad.quadpatch import feature, make_patches  # noqa: E402
from freecad.quadpatch.core import MeshError  # noqa: E402


@pytest.fixture
def layers(monkeypatch):
    standin.CALLS.clear()
    standin.install(monkeypatch)
    return standin


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("QuadPatchTest")
    d.UndoMode = 1
    name = d.Name
    yield d
    if name in FreeCAD.listDocuments():
        FreeCAD.closeDocument(name)


def add_mesh(doc, nx=6, ny=4, name="Grid"):
    v, t = standin.height_field(nx, ny)
    obj = doc.addObject("Mesh::Feature", name)
    obj.Mesh = standin.make_mesh(v, t)
    return obj


def topology(mesh_obj):
    points, facets = mesh_obj.Mesh.Topology
    return [tuple(p) for p in points], list(facets)


def test_make_patches_builds_the_shape_and_results_from_the_mesh(layers, doc):
    mesh = add_mesh(doc)
    before = topology(mesh)
    obj = make_patches(mesh)
    assert obj.TypeId == "Part::FeaturePython" and feature.is_quadpatch(obj)
    assert obj.Source is mesh
    # 6x4 grid: two 5x2 patches, the last column of cells (8 triangles) left over.
    assert (obj.Patches, obj.Quads, obj.LeftoverTriangles, obj.Faces) == (2, 20, 8, 10)
    assert obj.Coverage == pytest.approx(100 * 40 / 48, abs=0.01)
    assert obj.Status == "OK"
    assert len(obj.Shape.Faces) == 10 and list(obj.FacePatch) == [0, 1] + [-1] * 8
    assert topology(mesh) == before, "the source mesh must never be modified"
    assert "Touched" not in obj.State and len(layers.CALLS) == 1
    doc.recompute()
    assert len(layers.CALLS) == 1, "an up-to-date feature must not be rebuilt"
    assert mesh.isValid() and "Touched" not in mesh.State


def test_keywords_follow_the_core_and_properties_take_degrees(layers, doc):
    defaults = feature.Params()
    assert defaults.method != "paper" and defaults.min_patch_quads != 4 and defaults.periodic
    obj = make_patches(add_mesh(doc), q_max=1.0, phi_min=2.5, method="paper", min_polygon_quads=3,
                       min_patch_quads=4, periodic=False, degree=2, keep_triangles=False)
    params = layers.CALLS[-1][2]
    assert params.q_max == pytest.approx(1.0) and params.phi_min == pytest.approx(2.5)
    assert (params.method, params.min_polygon_quads, params.min_patch_quads, params.periodic) == \
        ("paper", 3, 4, False)
    assert feature.parameters(obj)["Qmax"] == pytest.approx(math.degrees(1.0))
    assert obj.Degree == 2 and obj.Faces == 2  # no triangle faces kept
    obj2 = make_patches(add_mesh(doc, name="Other"), Qmax=45.0)
    assert layers.CALLS[-1][2].q_max == pytest.approx(math.pi / 4)
    assert obj2.Qmax.Value == pytest.approx(45.0)


def test_leftover_price_and_phi_floor_reach_the_core(layers, doc):
    obj = make_patches(add_mesh(doc))
    params = layers.CALLS[-1][2]
    core = feature.Params()
    assert (params.leftover_price, params.phi_floor) == (core.leftover_price, core.phi_floor)  # exactly
    assert obj.LeftoverPrice == core.leftover_price and obj.PhiFloor.Value == pytest.approx(120.0)
    obj2 = make_patches(add_mesh(doc, name="Other"), leftover_price=1.0, phi_floor=2.0)
    params = layers.CALLS[-1][2]
    assert params.leftover_price == 1.0 and params.phi_floor == pytest.approx(2.0)
    assert obj2.PhiFloor.Value == pytest.approx(math.degrees(2.0))      # keywords in radians, property in degrees
    obj2.PhiFloor = 130.0
    obj2.LeftoverPrice = 0.7
    doc.recompute()
    params = layers.CALLS[-1][2]
    assert params.phi_floor == pytest.approx(math.radians(130.0)) and params.leftover_price == pytest.approx(0.7)
    obj2.LeftoverPrice = 0.0                                            # the core's own validation message
    doc.recompute()
    assert "leftover_price" in obj2.Status and obj2.Shape.isNull()


def test_changing_a_parameter_and_recomputing_rebuilds(layers, doc):
    obj = make_patches(add_mesh(doc))
    calls = len(layers.CALLS)
    obj.KeepTriangles = False
    assert "Touched" in obj.State
    doc.recompute()
    assert len(layers.CALLS) == calls + 1
    assert obj.Faces == 2 and len(obj.Shape.Faces) == 2 and list(obj.FacePatch) == [0, 1]
    obj.Qmax = 30.0
    doc.recompute()
    assert layers.CALLS[-1][2].q_max == pytest.approx(math.radians(30.0))


def test_a_refused_parameter_sets_status_not_an_exception(layers, doc):
    obj = make_patches(add_mesh(doc))
    obj.Degree = 9
    doc.recompute()                       # must not raise
    assert "degree" in obj.Status and obj.Status != "OK"
    assert obj.Shape.isNull() and obj.Faces == 0 and list(obj.FacePatch) == []
    obj.MinPolygonQuads = 0               # the core's own validation message
    doc.recompute()
    assert "min_polygon_quads" in obj.Status
    obj.Degree, obj.MinPolygonQuads = 3, 2
    doc.recompute()
    assert obj.Status == "OK" and obj.Faces == 10


def test_a_mesh_without_triangles_raises_and_leaves_the_document_as_it_was(layers, doc):
    empty = doc.addObject("Mesh::Feature", "Empty")
    empty.Mesh = Mesh.Mesh()
    names = [o.Name for o in doc.Objects]
    with pytest.raises(MeshError, match="no triangles"):
        make_patches(empty)
    assert [o.Name for o in doc.Objects] == names


def test_bad_arguments_are_refused_with_a_clear_message(layers, doc):
    box = doc.addObject("Part::Box", "Box")
    with pytest.raises(MeshError, match="needs a Mesh object"):
        make_patches(box)
    with pytest.raises(MeshError, match="needs a Mesh object"):
        make_patches(None)
    mesh = add_mesh(doc)
    names = [o.Name for o in doc.Objects]
    with pytest.raises(MeshError, match="unknown QuadPatch parameter 'qmax'"):
        make_patches(mesh, qmax=1.0)
    with pytest.raises(MeshError, match="parameter method='fast' is refused"):
        make_patches(mesh, method="fast")
    with pytest.raises(MeshError, match="parameter degree='three' is refused"):
        make_patches(mesh, degree="three")
    assert [o.Name for o in doc.Objects] == names


def test_unlinking_the_source_reports_it(layers, doc):
    obj = make_patches(add_mesh(doc))
    obj.Source = None
    doc.recompute()
    assert "no source mesh" in obj.Status and obj.Shape.isNull()


def test_defaults_are_the_core_s_and_the_preferences_page_shows_them():
    from freecad.quadpatch.core.parameters import BY_PROPERTY
    core = feature.Params()
    defaults = {p[0]: p[4] for p in feature.PARAMETERS}
    assert defaults["Qmax"] == pytest.approx(math.degrees(core.q_max))
    assert defaults["PhiMin"] == pytest.approx(math.degrees(core.phi_min))
    assert defaults["PhiFloor"] == pytest.approx(math.degrees(core.phi_floor))
    assert math.radians(defaults["PhiFloor"]) == core.phi_floor
    assert (defaults["Method"], defaults["MinPolygonQuads"], defaults["MinPatchQuads"], defaults["Periodic"],
            defaults["LeftoverPrice"]) == \
        (core.method, core.min_polygon_quads, core.min_patch_quads, core.periodic, core.leftover_price)
    assert (defaults["Degree"], defaults["KeepTriangles"]) == (3, True)
    # The preferences page (gui/preferences.py, checked in the GUI by tests/test_gui.py) shows
    # preference_defaults(): without saved preferences, the built-in defaults, each within its editor's range.
    grp = FreeCAD.ParamGet(feature.PREFERENCES)
    assert not any(grp.GetContents() or []), "no saved QuadPatch preferences expected in the test session"
    assert feature.preference_defaults() == defaults
    for name, value in defaults.items():
        p = BY_PROPERTY[name]
        if p.choices:
            assert value in p.choices
        elif p.kind != "bool":
            low, high, _step = p.editor_range()
            assert low <= value <= high, name


def test_proxy_state_is_json_safe():
    proxy = feature.QuadPatchFeature.__new__(feature.QuadPatchFeature)
    state = proxy.dumps()
    assert json.loads(json.dumps(state)) == state == proxy.__getstate__()
    proxy.loads(state)
    assert proxy.Type == feature.TYPE


def test_save_and_reopen_keeps_parameters_results_and_recomputes(layers, doc, tmp_path):
    mesh = add_mesh(doc)
    obj = make_patches(mesh, q_max=1.1, degree=2)
    path = str(tmp_path / "patches.FCStd")
    doc.saveAs(path)
    name, mesh_name = obj.Name, mesh.Name
    FreeCAD.closeDocument(doc.Name)
    reopened = FreeCAD.openDocument(path)
    try:
        again = reopened.getObject(name)
        assert feature.is_quadpatch(again)
        assert isinstance(again.Proxy, feature.QuadPatchFeature)
        assert again.Source is reopened.getObject(mesh_name)
        assert again.Qmax.Value == pytest.approx(math.degrees(1.1)) and again.Degree == 2
        assert (again.Patches, again.Faces, again.Status) == (2, 10, "OK")
        assert len(again.Shape.Faces) == 10
        assert again.getEditorMode("Patches") == ["ReadOnly"]
        assert set(again.getEditorMode("FacePatch")) == {"ReadOnly", "Hidden"}
        again.KeepTriangles = False
        reopened.recompute()
        assert again.Faces == 2 and len(again.Shape.Faces) == 2
    finally:
        FreeCAD.closeDocument(reopened.Name)


def test_a_document_saved_before_leftover_price_and_phi_floor_existed_loads_and_recomputes(layers, doc, tmp_path):
    obj = make_patches(add_mesh(doc), leftover_price=0.9, phi_floor=2.2)
    path = str(tmp_path / "new.FCStd")
    doc.saveAs(path)
    name = obj.Name
    obj.removeProperty("LeftoverPrice")      # what a document of the previous version holds
    obj.removeProperty("PhiFloor")
    assert "LeftoverPrice" not in obj.PropertiesList
    old_path = str(tmp_path / "old.FCStd")
    doc.saveAs(old_path)
    FreeCAD.closeDocument(doc.Name)
    for p, price, floor in ((path, 0.9, 2.2), (old_path, 0.4, 2 * math.pi / 3)):
        reopened = FreeCAD.openDocument(p)
        try:
            again = reopened.getObject(name)
            assert again.LeftoverPrice == pytest.approx(price)
            assert again.PhiFloor.Value == pytest.approx(math.degrees(floor))
            assert again.getGroupOfProperty("PhiFloor") == "Decomposition"
            again.touch()
            reopened.recompute()
            assert again.Status == "OK" and again.Faces == 10
            params = layers.CALLS[-1][2]
            assert params.leftover_price == pytest.approx(price) and params.phi_floor == pytest.approx(floor)
        finally:
            FreeCAD.closeDocument(reopened.Name)


def test_creation_and_edits_undo_and_redo(layers, doc):
    mesh = add_mesh(doc)
    doc.recompute()
    doc.openTransaction("Decompose")
    obj = make_patches(mesh)
    doc.commitTransaction()
    name = obj.Name
    doc.openTransaction("Edit")
    obj.KeepTriangles = False
    doc.recompute()
    doc.commitTransaction()
    assert obj.Faces == 2
    doc.undo()
    assert obj.KeepTriangles is True and obj.Faces == 10 and len(obj.Shape.Faces) == 10
    doc.undo()
    assert doc.getObject(name) is None
    doc.redo()
    assert doc.getObject(name) is not None and doc.getObject(name).Faces == 10
    doc.redo()
    assert doc.getObject(name).Faces == 2


def test_preferences_give_the_defaults(layers, doc):
    grp = FreeCAD.ParamGet(feature.PREFERENCES)
    grp.SetFloat("Qmax", 60.0)
    grp.SetInt("Method", feature.METHODS.index("paper"))
    grp.SetBool("KeepTriangles", False)
    grp.SetFloat("LeftoverPrice", 1.0)       # what the preferences page's double spin boxes write
    grp.SetFloat("PhiFloor", 140.0)
    try:
        obj = make_patches(add_mesh(doc))
        assert feature.Params().method != "paper"
        assert obj.Qmax.Value == pytest.approx(60.0) and obj.Method == "paper" and obj.KeepTriangles is False
        assert obj.LeftoverPrice == 1.0 and obj.PhiFloor.Value == pytest.approx(140.0)
        obj2 = make_patches(add_mesh(doc, name="Other"), keep_triangles=True)   # explicit beats preference
        assert obj2.KeepTriangles is True
    finally:
        grp.RemFloat("Qmax")
        grp.RemInt("Method")
        grp.RemBool("KeepTriangles")
        grp.RemFloat("LeftoverPrice")
        grp.RemFloat("PhiFloor")
    assert feature.preference_defaults()["Qmax"] == 90.0


def test_a_failed_recompute_is_marked_by_freecad_and_keeps_the_reason(layers, doc):
    obj = make_patches(add_mesh(doc))
    console = feature.FreeCAD.Console
    error_output = {n: console.GetStatus(n, "Err") for n in feature._observers()}
    obj.MinPolygonQuads = 0
    doc.recompute()
    # FreeCAD's own error mark (the tree's overlay), the reason in Status and as FreeCAD's status string.
    assert not obj.isValid() and "Invalid" in obj.State and "Touched" in obj.State
    assert "min_polygon_quads" in obj.Status and obj.getStatusString() == obj.Status
    assert obj.Shape.isNull() and obj.Faces == 0 and list(obj.FacePatch) == [] and list(obj.PatchGrid) == []
    # Its traceback is not printed (execute printed one line), but error output is back once the recompute is over.
    assert {n: console.GetStatus(n, "Err") for n in feature._observers()} == error_output
    obj.MinPolygonQuads = 2
    doc.recompute()
    assert obj.isValid() and obj.State == ["Up-to-date"] and obj.Status == "OK" and obj.Faces == 10


def test_make_patches_reports_a_failure_itself_and_removes_the_feature(layers, doc):
    mesh = add_mesh(doc)
    names = [o.Name for o in doc.Objects]
    with pytest.raises(feature.QuadPatchError, match="degree"):
        make_patches(mesh, degree=9)
    assert [o.Name for o in doc.Objects] == names
    assert not feature._QUIET and not feature._WAITED, "no object left marked quiet"


def cancelling_runner(after_reports=0):
    """A runner that, like the GUI's, stops at once when the user cancels: here, after some reports."""
    from freecad.quadpatch import hooks

    def runner(compute, bar):
        count = []

        def progress(stage, fraction):
            count.append(stage)
            if len(count) > after_reports:
                raise hooks.Cancelled()
        return compute(progress)
    return runner


def test_a_cancelled_make_patches_leaves_the_document_as_it_was(layers, doc, monkeypatch):
    from freecad.quadpatch import hooks
    mesh = add_mesh(doc)
    doc.recompute()
    names = [o.Name for o in doc.Objects]
    monkeypatch.setattr(hooks, "runner", cancelling_runner())
    with pytest.raises(feature.QuadPatchCancelled):
        make_patches(mesh)
    assert [o.Name for o in doc.Objects] == names and mesh.isValid()
    assert not feature._CANCELLED, "the cancel was taken note of"


def test_a_cancelled_plain_recompute_keeps_the_last_result_and_stays_to_be_done(layers, doc, monkeypatch):
    from freecad.quadpatch import hooks
    obj = make_patches(add_mesh(doc))
    shape_faces, results = len(obj.Shape.Faces), (obj.Patches, obj.Faces, obj.Status)
    obj.KeepTriangles = False
    monkeypatch.setattr(hooks, "runner", cancelling_runner())
    doc.recompute()
    assert (len(obj.Shape.Faces), (obj.Patches, obj.Faces, obj.Status)) == (shape_faces, results)
    assert not obj.isValid() and "Touched" in obj.State and "cancelled" in obj.getStatusString()
    monkeypatch.setattr(hooks, "runner", None)
    doc.recompute()
    assert obj.isValid() and obj.Faces == 2


def test_the_patch_lists_describe_each_patch_and_touching_patches_differ_in_colour(layers, doc):
    from freecad.quadpatch import colours
    obj = make_patches(add_mesh(doc))
    # Stand-in: a 6x4 grid cut into two 5x2 patches sharing a row of vertices, the last column left over.
    assert list(obj.PatchGrid) == [2, 5, 2, 5]
    triangle_patch = list(obj.TrianglePatch)
    assert len(triangle_patch) == 48 and triangle_patch.count(0) == triangle_patch.count(1) == 20
    assert triangle_patch.count(-1) == 8
    face_triangle = list(obj.FaceTriangle)
    assert face_triangle[:2] == [-1, -1] and sorted(face_triangle[2:]) == \
        sorted(k for k, p in enumerate(triangle_patch) if p < 0)
    colour = list(obj.PatchColour)
    assert len(colour) == 2 and colour[0] != colour[1], "the two patches touch"
    assert colours.face_rgb(obj.FacePatch, colour)[2] == colours.LEFTOVER


def test_colour_indices_separate_every_pair_of_touching_patches():
    from freecad.quadpatch import colours
    # A 6x6 board of patches, each touching its 8 neighbours (corners too): 4 colours would do.
    n = 6
    near = [[a * n + b for a in range(max(0, i - 1), min(n, i + 2)) for b in range(max(0, j - 1), min(n, j + 2))
             if (a, b) != (i, j)] for i in range(n) for j in range(n)]
    chosen = colours.colour_indices(near)
    assert all(chosen[k] != chosen[j] for k in range(n * n) for j in near[k])
    assert chosen == colours.colour_indices(near), "deterministic"
    assert len(set(chosen)) > 4, "the palette is used evenly, not just the first colours"


# --- the real layers --------------------------------------------------------

def test_real_layers_on_a_folded_mesh(doc):
    v, t = standin.folded_mesh()
    mesh = doc.addObject("Mesh::Feature", "Folded")
    mesh.Mesh = standin.make_mesh(v, t)
    obj = make_patches(mesh)
    assert obj.Status == "OK", obj.Status
    assert obj.Patches >= 2 and obj.LeftoverTriangles >= 1
    assert obj.Faces == len(obj.Shape.Faces) == len(obj.FacePatch)
    assert obj.Patches == len({k for k in obj.FacePatch if k >= 0})
    assert obj.LeftoverTriangles == list(obj.FacePatch).count(-1)
    assert obj.Quads * 2 + obj.LeftoverTriangles == len(t)
    assert obj.Valid
    # The surfaces interpolate the mesh vertices: the shape spans the mesh's bounding box.
    bb = obj.Shape.BoundBox
    lo, hi = v.min(axis=0), v.max(axis=0)
    assert (bb.XMin, bb.YMin, bb.XMax, bb.YMax) == pytest.approx((lo[0], lo[1], hi[0], hi[1]), abs=1e-6)
    obj.KeepTriangles = False
    doc.recompute()
    assert obj.Faces == obj.Patches and -1 not in obj.FacePatch


def test_real_layers_keep_the_mesh_placement(doc):
    mesh = add_mesh(doc, nx=4, ny=4)
    mesh.Placement = FreeCAD.Placement(FreeCAD.Vector(100, 0, 0), FreeCAD.Rotation())
    obj = make_patches(mesh)
    assert obj.Shape.BoundBox.XMin == pytest.approx(100, abs=1e-6)


def test_real_layers_follow_method_and_leftover_price(doc):
    import meshgen
    from freecad.quadpatch.core import decompose
    from freecad.quadpatch.meshio import mesh_to_arrays
    # A noisy grid: irregular enough that the price matters, and the improved
    # method covers more than the paper's without the coverage floor binding.
    v, t = meshgen.grid(9, 11, seed=2)
    v = meshgen.perturb(v, 0.3, seed=2)
    mesh = doc.addObject("Mesh::Feature", "NoisyGrid")
    mesh.Mesh = standin.make_mesh(v, t)
    arrays = mesh_to_arrays(mesh.Mesh)

    def core(**params):
        dec = decompose(*arrays, **params)
        return dec.stats["patches"], dec.stats["leftover_triangles"]

    def shown(o):
        return o.Patches, o.LeftoverTriangles

    # On this mesh the three settings give three different results (the
    # same arrays as the feature's: FreeCAD's mesh renumbers the vertices).
    paper, cheap, dear = core(method="paper"), core(leftover_price=0.4), core(leftover_price=1.0)
    assert len({paper, cheap, dear}) == 3
    obj = make_patches(mesh, method="paper")
    assert obj.Method == "paper" and shown(obj) == paper
    obj.Method = "improved"
    doc.recompute()
    assert obj.LeftoverPrice == 0.4 and shown(obj) == cheap
    obj.LeftoverPrice = 1.0
    doc.recompute()
    assert obj.Status == "OK" and shown(obj) == dear
    assert obj.Faces == len(obj.Shape.Faces) == dear[0] + dear[1]


def test_real_layers_check_memory_once_before_the_work(doc, monkeypatch):
    """As run_convert: the CAD check before decomposing, not again after it
    (where the decomposition's own memory would count against the mesh)."""
    from freecad.quadpatch.cad.build import CAD_BYTES_PER_TRIANGLE
    from freecad.quadpatch.core import pipeline
    mesh = add_mesh(doc)
    ntri = mesh.Mesh.CountFacets
    calls = []

    def free():   # plenty for the first (CAD) check, then only enough for the core's own
        calls.append(1)
        return int(ntri * CAD_BYTES_PER_TRIANGLE / 0.8) + 1 if len(calls) == 1 else int(ntri * 2400 / 0.8)
    monkeypatch.setattr(pipeline, "available_memory", free)
    obj = make_patches(mesh)
    assert obj.Status == "OK", obj.Status
    assert len(calls) == 2
    monkeypatch.setattr(pipeline, "available_memory", lambda: 1000)
    obj.touch()
    doc.recompute()
    assert "converting it to CAD surfaces" in obj.Status and "memory" in obj.Status
