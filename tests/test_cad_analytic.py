"""Primitives found on FreeCAD-tessellated Part solids, and the analytic geometry's OCC conventions."""
import numpy as np
import pytest

try:
    from freecad.quadpatch.fcenv import load_freecad, load_part
    FreeCAD = load_freecad()
    Part = load_part()
    import MeshPart
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch.cad.analytic import Frame, boundary_loops  # noqa: E402
from freecad.quadpatch.core.primitives import segment  # noqa: E402
from freecad.quadpatch.meshio import mesh_to_arrays  # noqa: E402

KIND = {"Plane": "plane", "Cylinder": "cylinder", "Cone": "cone", "Sphere": "sphere", "Toroid": "torus"}


def _cube_minus_cylinders():
    V = FreeCAD.Vector
    box = Part.makeBox(20, 20, 20)
    return box.cut(Part.makeCylinder(5, 40, V(10, 10, -10))).cut(Part.makeCylinder(5, 40, V(-10, 10, 10), V(1, 0, 0)))


SHAPES = {
    "box": lambda: Part.makeBox(10, 8, 6),
    "cylinder": lambda: Part.makeCylinder(4, 10),
    "cone": lambda: Part.makeCone(4, 1, 8),
    "sphere": lambda: Part.makeSphere(5),
    "cube_minus_cylinders": _cube_minus_cylinders,
}


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_one_region_per_original_face_of_the_same_kind(name):
    shape = SHAPES[name]()
    mesh = MeshPart.meshFromShape(Shape=shape, LinearDeflection=0.1, AngularDeflection=0.5236, Relative=False)
    V, T = mesh_to_arrays(mesh)
    seg = segment(V, T)
    assert (seg.region >= 0).all(), name
    assert sorted(p.kind for p in seg.primitives) == sorted(KIND[type(f.Surface).__name__] for f in shape.Faces)
    assert (seg.max_distance <= seg.tol).all()
    for p in seg.primitives:               # each region's surface is one of the original faces' surfaces
        faces = [f for f in shape.Faces if KIND[type(f.Surface).__name__] == p.kind]
        if p.kind in ("cylinder", "sphere"):
            assert min(abs(f.Surface.Radius - p.radius) for f in faces) < 10 * seg.tol


def test_cylinder_lateral_region_has_two_boundary_loops():
    shape = Part.makeCylinder(4, 10)
    V, T = mesh_to_arrays(MeshPart.meshFromShape(Shape=shape, LinearDeflection=0.1, AngularDeflection=0.5236,
                                                 Relative=False))
    seg = segment(V, T)
    lateral = [i for i, p in enumerate(seg.primitives) if p.kind == "cylinder"][0]
    loops = boundary_loops(T, seg.region)
    assert len(loops[lateral]) == 2
    assert all(len(loops[i]) == 1 for i, p in enumerate(seg.primitives) if p.kind == "plane")


@pytest.mark.parametrize("make,frame", [
    (lambda: Part.makeCylinder(2, 5), Frame("cylinder", np.zeros(3), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]),
                                            radius=2.0)),
    (lambda: Part.makeSphere(2), Frame("sphere", np.zeros(3), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]),
                                       radius=2.0)),
    (lambda: Part.makeTorus(5, 1), Frame("torus", np.zeros(3), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]),
                                         radius=5.0, minor=1.0)),
    (lambda: Part.makeCone(3, 1, 4), Frame("cone", np.zeros(3), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]),
                                           radius=3.0, half_angle=-np.arctan(0.5))),
])
def test_frame_parametrisation_is_opencascades(make, frame):
    surface = make().Faces[0].Surface
    u = np.array([0.0, 0.3, 2.0, 4.0])
    v = np.array([0.1, 0.7, -0.4, 1.2])
    mine = frame.point(u, v)
    occ = np.array([tuple(surface.value(float(a), float(b))) for a, b in zip(u, v)])
    assert np.abs(mine - occ).max() < 1e-12
    back = frame.point(*frame.uv(mine).T)
    assert np.abs(back - mine).max() < 1e-12
