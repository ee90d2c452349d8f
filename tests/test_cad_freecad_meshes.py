"""FreeCAD-made meshes (MeshPart) through the real core and the CAD layer: closed, valid, exact, right volume."""
import numpy as np
import pytest

try:
    from freecad.quadpatch.fcenv import load_freecad, load_part
    FreeCAD = load_freecad()
    Part = load_part()
    import MeshPart
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch.cad import build_shape  # noqa: E402
from freecad.quadpatch.core import decompose  # noqa: E402
from freecad.quadpatch.meshio import mesh_to_arrays  # noqa: E402


def _cube_cylinders():
    """The paper's CubeCylinders: a box pierced by two perpendicular cylinders (fused)."""
    box = Part.makeBox(10, 10, 10)
    c1 = Part.makeCylinder(3, 20, FreeCAD.Vector(5, 5, -5))
    c2 = Part.makeCylinder(3, 20, FreeCAD.Vector(-5, 5, 5), FreeCAD.Vector(1, 0, 0))
    return box.fuse(c1).fuse(c2)


def _fillet_box():
    box = Part.makeBox(10, 8, 6)
    return box.makeFillet(2, box.Edges[:4])


SHAPES = {
    "box": lambda: Part.makeBox(10, 8, 6),
    "cubecylinders": _cube_cylinders,
    "cylinder": lambda: Part.makeCylinder(4, 10),
    "sphere": lambda: Part.makeSphere(5),
    "torus": lambda: Part.makeTorus(6, 2),
    "fillet": _fillet_box,
}


def _mesh(shape, angular):
    m = MeshPart.meshFromShape(Shape=shape, LinearDeflection=0.05, AngularDeflection=angular, Relative=False)
    return mesh_to_arrays(m)


def _mesh_volume(V, T):
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    return abs(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


@pytest.fixture(scope="module", params=sorted(SHAPES))
def converted(request):
    V, T = _mesh(SHAPES[request.param](), angular=0.12)
    dec = decompose(V, T)
    return request.param, V, T, dec, build_shape(dec)


def test_closed_mesh_gives_one_valid_closed_solid(converted):
    name, V, T, dec, res = converted
    s = res.shape
    assert isinstance(s, Part.Solid), name
    assert s.isValid() and s.isClosed()
    assert len(s.Shells) == 1 and len(s.Shells[0].getFreeEdges().Edges) == 0
    assert res.report["free_edges"] == 0 and res.report["closed"] and res.report["valid"]
    assert len(s.Faces) == len(dec.patches) + len(dec.leftover_triangles) - len(dec.degenerate_triangles)


def test_volume_within_half_a_percent_of_the_mesh(converted):
    name, V, T, dec, res = converted
    assert res.report["mesh_volume"] == pytest.approx(_mesh_volume(V, T), rel=1e-12)
    assert res.report["volume_error"] < 0.005, name
    # these meshes are fine enough that the smooth fit needs no shortened handles
    assert res.report["handle_scale"] == 1.0, name


def test_every_patch_vertex_lies_on_its_face(converted):
    name, V, T, dec, res = converted
    diag = float(np.linalg.norm(V.max(0) - V.min(0)))
    faces = res.shape.Faces
    worst = 0.0
    rng = np.random.default_rng(0)
    for face, p in zip(faces, res.face_patch):
        if p < 0:
            continue
        g = dec.patches[p].grid
        # corners, plus a deterministic sample (OCC's projection on big faces is slow)
        ids = np.unique(np.concatenate([g[[0, 0, -1, -1], [0, -1, 0, -1]], rng.choice(g.ravel(), min(g.size, 40))]))
        for vid in ids:
            worst = max(worst, face.distToShape(Part.Vertex(*V[vid]))[0])
    assert worst <= 1e-9 * diag
    assert res.report["max_vertex_distance"] <= 1e-9 * diag


def test_patches_exist_and_leftover_triangles_are_planes_or_collapsed_bicubics(converted):
    name, V, T, dec, res = converted
    assert len(dec.patches) >= 1
    for face, p in zip(res.shape.Faces, res.face_patch):
        if p < 0:
            assert len(face.Vertexes) == 3 and (face.Surface.TypeId == "Part::GeomPlane"
                                                or sum(e.Degenerated for e in face.Edges) == 1)


def test_degree_one_also_closes(converted):
    name, V, T, dec, res = converted
    r1 = build_shape(dec, degree=1)
    assert isinstance(r1.shape, Part.Solid) and r1.shape.isValid()
    assert r1.report["free_edges"] == 0
    assert r1.report["volume_error"] < 0.005
