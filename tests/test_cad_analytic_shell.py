"""All-analytic solids from FreeCAD-tessellated CAD parts: one exact face per original face, closed, valid."""
import os

import numpy as np
import pytest

try:
    from freecad.quadpatch.fcenv import load_freecad, load_part
    FreeCAD = load_freecad()
    Part = load_part()
    import MeshPart
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch.cad.analyticshell import AnalyticShellError, build_analytic_solid  # noqa: E402
from freecad.quadpatch.core.primitives import segment  # noqa: E402
from freecad.quadpatch.meshio import mesh_to_arrays  # noqa: E402

Vec = FreeCAD.Vector
KIND = {"Plane": "plane", "Cylinder": "cylinder", "Cone": "cone", "Sphere": "sphere", "Toroid": "torus"}


def _cube_cylinders():
    box = Part.makeBox(20, 20, 20)
    up, across = Part.makeCylinder(5, 40, Vec(10, 10, -10)), Part.makeCylinder(5, 40, Vec(-10, 10, 10), Vec(1, 0, 0))
    return box.fuse(up).fuse(across)


def _cube_minus_cylinders():
    box = Part.makeBox(20, 20, 20)
    up, across = Part.makeCylinder(5, 40, Vec(10, 10, -10)), Part.makeCylinder(5, 40, Vec(-10, 10, 10), Vec(1, 0, 0))
    return box.cut(up).cut(across)


def _filleted_box():
    box = Part.makeBox(20, 20, 20)
    return box.makeFillet(2, box.Edges)


SHAPES = {
    "box": lambda: Part.makeBox(10, 8, 6),
    "cylinder": lambda: Part.makeCylinder(4, 10),
    "cone": lambda: Part.makeCone(4, 1, 8),
    "sphere": lambda: Part.makeSphere(5),
    "torus": lambda: Part.makeTorus(5, 1.5),
    "cube_cylinders": _cube_cylinders,
    "cube_minus_cylinders": _cube_minus_cylinders,
    "filleted_box": _filleted_box,
}


@pytest.fixture(scope="module", params=sorted(SHAPES))
def built(request):
    original = SHAPES[request.param]()
    mesh = MeshPart.meshFromShape(Shape=original, LinearDeflection=0.1, AngularDeflection=0.5236, Relative=False)
    V, T = mesh_to_arrays(mesh)
    seg = segment(V, T)
    shape, report = build_analytic_solid(V, T, seg)
    return request.param, original, shape, report


#: Parts whose analytic shell OpenCASCADE 7.8 (FreeCAD 1.0) reads as an invalid solid, a known defect still
#: open (7.6 reads them valid): build_shape then falls back to patches (cad/build.py analytic_result).
INVALID_ON_OCC78 = ("cone", "cube_cylinders", "cube_minus_cylinders")
OCC78 = tuple(int(x) for x in Part.OCC_VERSION.split(".")[:2]) >= (7, 8)


def _known_defect(name):
    if OCC78 and name in INVALID_ON_OCC78:
        pytest.xfail(f"{name}: OpenCASCADE {Part.OCC_VERSION} reads its analytic shell as invalid (known defect)")


def test_one_valid_closed_solid_with_the_original_faces(built):
    name, original, shape, report = built
    _known_defect(name)
    assert shape.ShapeType == "Solid" and shape.isValid() and shape.Shells[0].isClosed(), name
    kinds = sorted(KIND[type(f.Surface).__name__] for f in shape.Faces)
    assert kinds == sorted(KIND[type(f.Surface).__name__] for f in original.Faces), name
    assert report["faces"] == len(original.Faces)


def test_volume_is_the_original_parts(built):
    name, original, shape, report = built
    _known_defect(name)
    assert abs(shape.Volume - original.Volume) <= 1e-3 * original.Volume, name


#: Round trips that take OpenCASCADE's STEP reader a minute or more (polyline edges between curved faces):
#: their solids are checked in memory above, their STEP files only by hand.
SLOW_ROUND_TRIPS = ("cube_minus_cylinders", "filleted_box")


def test_step_round_trip_keeps_the_solid(built, tmp_path):
    name, original, shape, report = built
    if name in SLOW_ROUND_TRIPS:
        pytest.skip(f"{name}: its STEP round trip takes minutes (polyline intersection edges)")
    path = os.path.join(str(tmp_path), f"{name}.step")
    shape.exportStep(path)
    back = Part.read(path)
    assert len(back.Solids) == 1 and back.isValid()
    assert len(back.Faces) == len(original.Faces)
    assert abs(back.Volume - original.Volume) <= 1e-3 * original.Volume


def test_triangles_outside_every_region_are_refused():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    T = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    seg = segment(V, T)
    seg.region[:] = -1
    with pytest.raises(AnalyticShellError):
        build_analytic_solid(V, T, seg)
