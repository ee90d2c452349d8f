"""Our STEP files read by a second, independent OpenCASCADE (cadquery-ocp, OCCT 8), and FreeCAD's own mass properties.

The second reader runs in the venv that ``tools/run test`` makes (.venv-ocp in the repository, or the
python named by QUADPATCH_OCP_PYTHON); its tests skip, saying why, where there is none.  FreeCAD's default
``Shape.Volume`` / ``Area`` / ``CenterOfMass`` (OpenCASCADE's non-adaptive Gauss rule, what its property
view, measuring tools and FEM show) are checked against exact values: the report's volume (a per-cell
quadrature of the very faces) and, with the second reader, the adaptive integration.
"""
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

try:
    from freecad.quadpatch.fcenv import load_freecad, load_part
    FreeCAD = load_freecad()
    Part = load_part()
    import MeshPart
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

import cad_helpers as H  # noqa: E402
from freecad.quadpatch.cad import build_shape  # noqa: E402
from freecad.quadpatch.cad.export import write_step  # noqa: E402
from freecad.quadpatch.core import decompose  # noqa: E402
from freecad.quadpatch.meshio import mesh_to_arrays, read_mesh_file  # noqa: E402

HERE = Path(__file__).resolve().parent
READER = HERE / "second_reader.py"


def _cube_minus_cylinders():
    """A CubeCylinders-like part: a box with two perpendicular cylindrical holes, tessellated by FreeCAD."""
    box = Part.makeBox(10, 10, 10)
    c1 = Part.makeCylinder(3, 20, FreeCAD.Vector(5, 5, -5))
    c2 = Part.makeCylinder(3, 20, FreeCAD.Vector(-5, 5, 5), FreeCAD.Vector(1, 0, 0))
    m = MeshPart.meshFromShape(Shape=box.cut(c1).cut(c2), LinearDeflection=0.05, AngularDeflection=0.12,
                               Relative=False)
    return decompose(*mesh_to_arrays(m))


def _fandisk():
    mesh = read_mesh_file(str(HERE / "data" / "fandisk.obj"))
    return decompose(mesh.vertices, mesh.triangles)


CASES = {"cube-minus-cylinders": _cube_minus_cylinders, "fandisk": _fandisk, "sheet": H.sheet}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """name -> (BuildResult, STEP path), every case built once."""
    out = {}
    folder = tmp_path_factory.mktemp("second-reader")
    for name, make in CASES.items():
        res = build_shape(make())
        path = folder / f"{name}.step"
        write_step(res.shape, str(path))
        out[name] = (res, path)
    return out


@pytest.fixture(scope="module")
def second(built):
    """name -> what the second reader found in its STEP file."""
    py = H.ocp_python()
    if py is None:
        pytest.skip("no second OpenCASCADE: tools/run test makes .venv-ocp (cadquery-ocp), or set QUADPATCH_OCP_PYTHON")
    names = list(built)
    run = subprocess.run([py, str(READER)] + [str(built[n][1]) for n in names], capture_output=True, text=True,
                         timeout=1800)
    assert run.returncode == 0, run.stderr[-2000:]
    return dict(zip(names, (json.loads(line) for line in run.stdout.splitlines() if line.startswith("{"))))


@pytest.mark.parametrize("name", list(CASES))
def test_second_reader_finds_the_shape_we_wrote(built, second, name):
    res, _ = built[name]
    r = res.report
    got = second[name]
    assert got["faces"] == r["faces"] and got["shells"] == r["shells"] and got["solids"] == r["solids"]
    assert got["valid"] is True
    assert got["closed"] == r["closed"]


@pytest.mark.parametrize("name", ["cube-minus-cylinders", "fandisk"])
def test_freecad_default_volume_is_the_exact_one(built, name):
    """FreeCAD's Shape.Volume (non-adaptive Gauss) within 0.1 % of the faces' exact volume.

    Written with u along each patch's longer side it was 44 % short on the cube with holes."""
    res, _ = built[name]
    assert res.report["closed"]
    exact = res.report["volume"]
    assert abs(res.shape.Volume - exact) <= 1e-3 * exact, (res.shape.Volume, exact)


@pytest.mark.parametrize("name", ["cube-minus-cylinders", "fandisk"])
def test_freecad_default_area_and_centre_match_the_adaptive_ones(built, second, name):
    res, _ = built[name]
    got = second[name]
    assert abs(res.shape.Area - got["area_adaptive"]) <= 1e-3 * got["area_adaptive"]
    assert abs(got["volume_default"] - got["volume_adaptive"]) <= 1e-3 * got["volume_adaptive"]
    if name == "cube-minus-cylinders":
        c = res.shape.CenterOfMass
        off = np.linalg.norm(np.array([c.x, c.y, c.z]) - np.array(got["volume_adaptive_com"]))
        assert off <= 1e-4 * res.report["bbox_diagonal"]
