"""convert --analytic: a mesh exported from CAD, all of it on planes and cylinders, becomes the part's own faces."""
import json
import os

import pytest

import meshgen

try:
    from freecad.quadpatch.fcenv import load_part
    Part = load_part()
    import FreeCAD
    import MeshPart
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch import cli  # noqa: E402


@pytest.fixture(scope="module")
def cube_cylinders(tmp_path_factory):
    """(STL path, the original solid): a 20 mm cube fused with two crossing r = 5 cylinders, as MeshPart tessellates it."""
    box = Part.makeBox(20, 20, 20)
    c1 = Part.makeCylinder(5, 40, FreeCAD.Vector(10, 10, -10))
    c2 = Part.makeCylinder(5, 40, FreeCAD.Vector(-10, 10, 10), FreeCAD.Vector(1, 0, 0))
    solid = box.fuse([c1, c2]).removeSplitter()
    mesh = MeshPart.meshFromShape(Shape=solid, LinearDeflection=0.08, AngularDeflection=0.5236)
    path = tmp_path_factory.mktemp("cad") / "cubecylinders.stl"
    mesh.write(str(path))
    return path, solid


def _convert(tmp_path, mesh, *options):
    out, report = tmp_path / "out.step", tmp_path / "out.json"
    assert cli.main(["convert", str(mesh), "-o", str(out), "--json", str(report), *options]) == 0
    return json.loads(report.read_text()), Part.read(str(out))


def test_an_all_analytic_part_gets_its_own_faces(tmp_path, cube_cylinders):
    mesh, original = cube_cylinders
    if tuple(int(x) for x in Part.OCC_VERSION.split(".")[:2]) >= (7, 8):
        pytest.xfail(f"OpenCASCADE {Part.OCC_VERSION} reads this analytic shell as invalid (known defect): "
                     "convert falls back to patches")
    report, back = _convert(tmp_path, mesh, "--analytic")
    assert report["faces"] == len(original.Faces) == 14
    assert report["face_kinds"] == {"plane": 10, "cylinder": 4}
    assert report["valid"] is True and report["closed"] is True
    assert len(back.Solids) == 1 and back.isValid() and len(back.Faces) == 14
    assert abs(back.Volume - original.Volume) <= 1e-3 * original.Volume
    kinds = sorted(f.Surface.TypeId for f in back.Faces)
    assert kinds.count("Part::GeomPlane") == 10 and kinds.count("Part::GeomCylinder") == 4


def test_an_invalid_analytic_shell_falls_back_to_patches(tmp_path, cube_cylinders, monkeypatch):
    from freecad.quadpatch.cad import analyticshell
    build = analyticshell.build_analytic_solid

    def broken(*args, **kwargs):          # as OpenCASCADE 7.8 reads some of these shells
        shape, report = build(*args, **kwargs)
        return shape.Faces[0], report     # a lone face: not a valid closed solid
    monkeypatch.setattr(analyticshell, "build_analytic_solid", broken)
    mesh, _ = cube_cylinders
    report, back = _convert(tmp_path, mesh, "--analytic")
    assert report["faces"] > 14 and report["valid"] is True and len(back.Solids) == 1


def test_without_the_option_the_same_part_is_patches(tmp_path, cube_cylinders):
    mesh, _ = cube_cylinders
    report, _ = _convert(tmp_path, mesh)
    assert report["faces"] > 14 and "face_kinds" not in report


def test_a_freeform_mesh_is_built_as_without_the_option(tmp_path):
    path = tmp_path / "torus.obj"
    V, T = meshgen.torus(24, 36)
    meshgen.write_obj(str(path), meshgen.perturb(V, 0.01), T)
    with_it, _ = _convert(tmp_path, path, "--analytic")
    os.remove(tmp_path / "out.step")
    without, _ = _convert(tmp_path, path)
    assert with_it["faces"] == without["faces"] and with_it["patches"] == without["patches"] >= 1
