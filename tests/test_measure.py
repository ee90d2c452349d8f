"""cad.measure (the report's measurements in numpy) against OpenCASCADE's own, on small generated shapes.

Every figure is checked against what FreeCAD's OpenCASCADE measures on the shape it read from the same
BRep text: surface points and derivatives, face normals along the edges (through the edges' own pcurves),
vertex distances, edge gaps, and the default ``Shape.Volume`` / ``Shape.Area`` (BRepGProp's non-adaptive
Gauss rule, which measure emulates); the exact volume and area against the assembly's own quadrature and,
with the second reader's venv (cadquery-ocp, OCCT 8), against OpenCASCADE's adaptive integration.
"""
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

try:
    from freecad.quadpatch.fcenv import load_freecad, load_part
    FreeCAD = load_freecad()
    Part = load_part()
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

import cad_helpers as H  # noqa: E402
from freecad.quadpatch.cad import measure as M  # noqa: E402
from freecad.quadpatch.cad.build import shape_from_brep_text  # noqa: E402
from freecad.quadpatch.cad.steptext import step_text  # noqa: E402
from freecad.quadpatch.cad.topology import assemble  # noqa: E402

HERE = Path(__file__).resolve().parent

CASES = {
    "cube": H.cube,
    "sphere": lambda: H.cube(sphere=True),
    "torus": H.torus,
    "sheet": H.sheet,
    "two-components": H.two_components,
    "planar-triangles": lambda: H.cube(sphere=True),     # built with flat triangle faces (curved_triangles=False)
}


@pytest.fixture(scope="module")
def built():
    """name -> (Decomposition, Assembly, FreeCAD shape, measure's records)."""
    out = {}
    for name, make in CASES.items():
        dec = make()
        asm = assemble(dec, curved_triangles=(name != "planar-triangles"))
        out[name] = (dec, asm, shape_from_brep_text(asm.text), M.read_shape(asm))
    return out


def _vec(v):
    return np.array([v.x, v.y, v.z])


@pytest.mark.parametrize("name", list(CASES))
def test_surfaces_evaluate_as_occ_does(built, name):
    """Every face's surface: point and first derivatives equal OCC's at random parameters and at knots."""
    _, _, shape, sh = built[name]
    rng = np.random.default_rng(1)
    assert len(shape.Faces) == len(sh.face_surface)
    for fi, face in enumerate(shape.Faces):
        u0, u1, v0, v1 = face.ParameterRange
        u = np.concatenate([rng.uniform(u0, u1, 12), [u0, u1, math.floor((u0 + u1) / 2)]])
        v = np.concatenate([rng.uniform(v0, v1, 12), [v1, v0, math.floor((v0 + v1) / 2)]])
        P, Su, Sv = sh.surfaces.evaluate(np.full(len(u), sh.face_surface[fi]), u, v)
        s = face.Surface
        for k in range(len(u)):
            scale = 1.0 + np.abs(P[k]).max()
            assert np.linalg.norm(P[k] - _vec(s.value(u[k], v[k]))) <= 1e-13 * scale
            if hasattr(s, "getDN"):
                assert np.linalg.norm(Su[k] - _vec(s.getDN(u[k], v[k], 1, 0))) <= 1e-11 * scale
                assert np.linalg.norm(Sv[k] - _vec(s.getDN(u[k], v[k], 0, 1))) <= 1e-11 * scale


def _face_of(faces, surf, uv):
    """The face (of faces) whose surface is surf: compared away from the edge, at its parameter range's centre."""
    for f in faces:
        u0, u1, v0, v1 = f.ParameterRange
        c = ((u0 + u1) / 2, (v0 + v1) / 2)
        if (f.Surface.value(*c) - surf.value(*c)).Length < 1e-12:
            return f
    raise AssertionError("no face has the pcurve's surface")


def _occ_normals(shape, edge, t):
    """The two (face-oriented) unit normals OCC gives at parameter t of a shape edge, through its own pcurves."""
    faces = shape.ancestorsOfType(edge, Part.Face)
    out = []
    for idx in range(2):
        c2, surf, _placement, _a, _b = edge.curveOnSurface(idx)
        uv = c2.value(t)
        f = _face_of(faces, surf, uv)
        out.append(_vec(f.normalAt(uv.x, uv.y)))
    return out


@pytest.mark.parametrize("name", ["sphere", "sheet", "two-components", "planar-triangles", "cube"])
def test_continuity_normals_are_occs(built, name):
    """The normals (face orientation applied) at t = k / 6 of every edge of two faces are face.normalAt's there,
    and the angles between them agree within 1e-6 degrees."""
    dec, asm, shape, sh = built[name]
    eb = M.edge_breaks(asm, dec, sh)
    mids = eb.points[:, 2]
    checked = 0
    for e in shape.Edges:
        if e.Degenerated or len(shape.ancestorsOfType(e, Part.Face)) != 2:
            continue
        a, b = e.FirstParameter, e.LastParameter
        i = int(np.argmin(np.linalg.norm(mids - _vec(e.valueAt(a + (b - a) * 3 / 6)), axis=1)))
        for k in range(5):
            t = a + (b - a) * (k + 1) / 6
            assert np.linalg.norm(eb.points[i, k] - _vec(e.valueAt(t))) < 1e-12 * (1 + np.abs(mids).max())
            n1, n2 = _occ_normals(shape, e, t)
            mine = eb.normals[i, k]
            same = np.linalg.norm(mine[0] - n1) + np.linalg.norm(mine[1] - n2)
            swapped = np.linalg.norm(mine[0] - n2) + np.linalg.norm(mine[1] - n1)
            assert min(same, swapped) < 1e-9
            occ = math.degrees(math.atan2(np.linalg.norm(np.cross(n1, n2)), float(n1 @ n2)))
            assert abs(occ - eb.angle[i, k]) < 1e-6
        checked += 1
    assert checked == np.count_nonzero(sh.use_surf[eb.edge, 0] != sh.use_surf[eb.edge, 1])
    assert checked > 0


def test_continuity_classes_creases_by_the_mesh(built):
    """The cube's sides meet at 90 degrees: the edges along them are creases (and so are edges whose point
    is nearest to such a mesh edge, as continuity.py has it); a sphere has none."""
    dec, asm, _, sh = built["cube"]
    c = M.continuity(asm, dec, sh)
    eb = M.edge_breaks(asm, dec, sh)
    assert c["crease_edges"] == np.count_nonzero(eb.crease) > 0
    assert np.all(eb.crease[eb.worst > 1.0]) and np.allclose(eb.worst[eb.worst > 1.0], 90.0)
    assert c["smooth_edges"] + c["crease_edges"] == len(eb.edge)
    dec, asm, _, sh = built["sphere"]
    s = M.continuity(asm, dec, sh)
    assert s["crease_edges"] == 0 and s["smooth_edges"] > 0
    assert sum(k["smooth_edges"] for k in s["by_kind"].values()) == s["smooth_edges"]
    assert 0.0 <= s["median_deg"] <= s["p99_deg"] <= s["max_deg"] < 5.0


def _occ_vertex_distance(shape, dec, asm):
    """Largest distance of a vertex from its face, by OCC: patches evaluated at the grid parameters, a curved
    triangle's corners at its net's corners (v = 1 is its collapsed corner), a flat one's by distToShape."""
    worst = 0.0
    transposed = asm.brep.transposed
    sh = M.read_shape(asm)
    for fi, p in enumerate(asm.face_patch):
        face = shape.Faces[fi]
        if p < 0:
            corners = dec.vertices[dec.triangles[asm.face_triangle[fi]]]
            if isinstance(face.Surface, Part.Plane):
                worst = max([worst] + [face.distToShape(Part.Vertex(FreeCAD.Vector(*x)))[0] for x in corners])
            else:
                at = [_vec(face.Surface.value(u, v)) for u, v in ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0))]
                worst = max([worst] + [min(float(np.linalg.norm(q - x)) for q in at) for x in corners])
            continue
        g = np.asarray(dec.patches[p].grid)
        swap = (int(sh.face_surface[fi]) + 1) in transposed
        for i in range(g.shape[0]):
            for j in range(g.shape[1]):
                q = face.Surface.value(float(j), float(i)) if swap else face.Surface.value(float(i), float(j))
                worst = max(worst, float(np.linalg.norm(_vec(q) - dec.vertices[g[i, j]])))
    return worst


@pytest.mark.parametrize("name", list(CASES))
def test_vertex_distance_is_occs(built, name):
    dec, asm, shape, sh = built[name]
    mine = M.vertex_distance(asm, dec, sh)
    occ = _occ_vertex_distance(shape, dec, asm)
    assert abs(mine - occ) <= 1e-12 * (1 + np.abs(dec.vertices).max())
    assert mine < 1e-8


def _moved(asm, start, delta):
    """asm with the number at position start of its BRep number stream moved by delta (the records read it so)."""
    numbers = asm.brep.numbers().copy()
    numbers[start] += delta
    asm.brep.numbers = lambda: numbers
    return asm


def test_vertex_distance_sees_a_moved_pole():
    """Moving the corner pole of one patch surface in the records moves the measured distance by as much."""
    dec = H.sheet()
    asm = assemble(dec)
    assert M.vertex_distance(asm, dec) < 1e-8
    s = int(M.read_shape(asm).face_surface[asm.face_patch.index(0)])
    start = asm.brep.surfaces[s][1]                       # pole (0, 0): a corner, where a vertex is
    assert abs(M.vertex_distance(_moved(asm, start + 2, 0.25), dec) - 0.25) < 1e-9


@pytest.mark.parametrize("name", list(CASES))
def test_edge_gap_is_occs(built, name):
    """The largest distance between an edge's 3D curve and its faces (through their pcurves) at span points,
    as OCC evaluates the same pcurves and surfaces."""
    _, asm, shape, sh = built[name]
    mine = M.edge_gap(asm, 2, sh)
    worst = 0.0
    for e in shape.Edges:
        if e.Degenerated:
            continue
        a, b = e.FirstParameter, e.LastParameter
        pcurves = [r for r in (e.curveOnSurface(i) for i in range(4)) if r]
        for i in range(int(round(b - a))):
            for frac in (1 / 3, 2 / 3):
                t = a + i + frac
                on = [_vec(surf.value(c2.value(t).x, c2.value(t).y)) for c2, surf, _pl, _a, _b in pcurves]
                p3 = _vec(e.valueAt(t))
                worst = max([worst] + [float(np.linalg.norm(q - p3)) for q in on]
                            + [float(np.linalg.norm(on[0] - on[-1]))])
    assert abs(mine - worst) <= 1e-15 + 1e-6 * worst


def test_edge_gap_sees_a_moved_curve():
    dec = H.sheet()
    asm = assemble(dec)
    assert M.edge_gap(asm) < 1e-8
    sh = M.read_shape(asm)
    e = int(np.flatnonzero(~sh.degenerated & (sh.n_uses == 2))[0])
    start = asm.brep.curves3d[int(sh.curve[e])][1]
    assert M.edge_gap(_moved(asm, start + 3 + 2, 0.5)) > 0.05          # the second pole's z: inside the curve


@pytest.mark.parametrize("name", list(CASES))
def test_default_mass_is_freecads(built, name):
    """volume_default / area_default are FreeCAD's Shape.Volume / Shape.Area (BRepGProp's default rule)."""
    dec, asm, shape, sh = built[name]
    m = M.mass(asm, sh)
    assert abs(m["area_default"] - shape.Area) <= 1e-12 * shape.Area
    assert abs(m["volume_default"] - shape.Volume) <= 1e-12 * max(abs(shape.Volume), shape.Area ** 1.5)


@pytest.mark.parametrize("name", ["cube", "sphere", "torus", "two-components", "planar-triangles"])
def test_true_volume_is_the_assemblys(built, name):
    """volume_true (per Bezier cell) equals the assembly's own enclosed volume (patchsurface's quadrature)."""
    dec, asm, _, sh = built[name]
    m = M.mass(asm, sh)
    assert abs(m["volume_true"] - asm.volume) <= 1e-10 * asm.volume
    assert m["volume_error"] == pytest.approx(abs(m["volume_default"] - m["volume_true"]) / m["volume_true"])
    if name in ("cube", "two-components"):
        assert m["volume_true"] == pytest.approx(8.0 if name == "cube" else 16.0, rel=1e-12)


def test_true_area_converges():
    """area_true does not move when the cells are integrated with many more points, and its bound says so."""
    dec = H.torus()
    asm = assemble(dec)
    sh = M.read_shape(asm)
    m = M.mass(asm, sh)
    fine = M.AREA_ORDER
    try:
        M.AREA_ORDER = 30
        m30 = M.mass(asm, sh)
    finally:
        M.AREA_ORDER = fine
    assert abs(m["area_true"] - m30["area_true"]) <= 1e-11 * m30["area_true"]
    assert m["area_true_bound"] < 1e-9


#: OpenCASCADE's own adaptive integration of a STEP file: Gauss-Kronrod for the volume (its adaptive Gauss,
#: VolumeProperties with eps, stalls near 1e-7 on a periodic face: 58.7478793 for the torus, whose volume is
#: 58.7478672 by Gauss-Kronrod and by every cell quadrature), adaptive Gauss for the area.
_ADAPTIVE = """
import json, sys
from OCP.STEPControl import STEPControl_Reader
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps
for path in sys.argv[1:]:
    r = STEPControl_Reader(); r.ReadFile(path); r.TransferRoots(); s = r.OneShape()
    v, a = GProp_GProps(), GProp_GProps()
    BRepGProp.VolumePropertiesGK_s(s, v, 1e-12)
    BRepGProp.SurfaceProperties_s(s, a, 1e-12)
    print(json.dumps({"volume": v.Mass(), "area": a.Mass()}))
"""


def test_true_mass_and_breaks_are_the_second_readers(built, tmp_path):
    """The exact volume and area equal OpenCASCADE's adaptive integration (OCCT 8) of the STEP file, and the
    edges' normal breaks equal the second reader's, edge for edge (sorted)."""
    py = H.ocp_python()
    if py is None:
        pytest.skip("no second OpenCASCADE: tools/run test makes .venv-ocp (cadquery-ocp), or set QUADPATCH_OCP_PYTHON")
    names = ["sphere", "torus", "two-components"]
    paths = []
    for name in names:
        _, asm, _, _ = built[name]
        path = tmp_path / f"{name}.step"
        path.write_text(step_text(asm.brep, asm.root, marker_curve=asm.marker_curve, stamp="2000-01-01T00:00:00"))
        paths.append(str(path))
    runs = [subprocess.run(cmd + paths, capture_output=True, text=True, timeout=1800)
            for cmd in ([py, "-c", _ADAPTIVE], [py, str(HERE / "second_reader.py")])]
    for run in runs:
        assert run.returncode == 0, run.stderr[-2000:]
    adaptive, read = ([json.loads(line) for line in run.stdout.splitlines() if line.startswith("{")] for run in runs)
    for name, g, r in zip(names, adaptive, read):
        dec, asm, _, sh = built[name]
        m = M.mass(asm, sh)
        assert abs(m["volume_true"] - g["volume"]) <= 1e-8 * m["volume_true"], name
        assert abs(m["area_true"] - g["area"]) <= 1e-9 * m["area_true"], name
        mine = np.sort(M.edge_breaks(asm, dec, sh).worst)
        theirs = np.sort(np.array(r["breaks"]))
        assert len(mine) == len(theirs), name
        assert np.abs(mine - theirs).max() < 1e-5, name
