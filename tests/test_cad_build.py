"""build_shape on hand-built decompositions: topology, exact vertices, closure, orientation."""
import numpy as np
import pytest

import cad_helpers as H
from freecad.quadpatch.core.model import MeshError

try:
    from freecad.quadpatch.fcenv import load_part
    Part = load_part()
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch.cad import build_shape  # noqa: E402
from freecad.quadpatch.cad.build import VOLUME_TOLERANCE  # noqa: E402


def _max_vertex_distance(res, dec):
    """Largest OCC distance of a patch's grid vertex from its face (independent of the surface parameters)."""
    worst = 0.0
    for face, p in zip(res.shape.Faces, res.face_patch):
        if p < 0:
            continue
        for vid in np.unique(dec.patches[p].grid):
            worst = max(worst, face.distToShape(Part.Vertex(*dec.vertices[vid]))[0])
    return worst


def _diag(dec):
    return float(np.linalg.norm(dec.vertices.max(0) - dec.vertices.min(0)))


@pytest.mark.parametrize("degree", [3, 1])
def test_open_sheet_with_t_junctions_is_one_valid_shell_with_the_mesh_boundary_free(degree):
    dec = H.sheet()
    res = build_shape(dec, degree=degree)
    s = res.shape
    assert isinstance(s, Part.Shell)
    assert s.isValid()
    assert len(s.Faces) == 3 + len(dec.leftover_triangles)
    assert res.report["faces"] == len(s.Faces) and res.report["shells"] == 1 and res.report["solids"] == 0
    free = s.getFreeEdges().Edges
    # the sheet's boundary is 2 * (6 + 8) unit-spaced-in-xy mesh edges, all straight
    V, T = dec.vertices, dec.triangles
    e = np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    uniq, cnt = np.unique(e, axis=0, return_counts=True)
    boundary = uniq[cnt == 1]
    mesh_len = np.linalg.norm(V[boundary[:, 0]] - V[boundary[:, 1]], axis=1).sum()
    assert sum(x.Length for x in free) == pytest.approx(mesh_len, rel=1e-9)
    bverts = set(boundary.ravel().tolist())
    for x in free:
        for v in x.Vertexes:
            d = np.linalg.norm(V - np.array([v.X, v.Y, v.Z]), axis=1)
            assert d.min() < 1e-12 and int(d.argmin()) in bverts
    assert res.report["free_mesh_edges"] == len(boundary)
    assert _max_vertex_distance(res, dec) <= 1e-9 * _diag(dec)


def test_face_patch_follows_the_shape_faces():
    dec = H.sheet()
    res = build_shape(dec)
    for face, p in zip(res.shape.Faces, res.face_patch):
        if p < 0:
            # a flat leftover triangle is a plane, a curved one a bicubic face with one collapsed side
            assert len(face.Vertexes) == 3 and (face.Surface.TypeId == "Part::GeomPlane"
                                                or sum(e.Degenerated for e in face.Edges) == 1)
        else:
            m, n = dec.patches[p].shape
            assert face.Surface.TypeId == "Part::GeomBSplineSurface"
            # u runs along the side of fewer spans (OpenCASCADE's default mass integration resolves it)
            assert face.ParameterRange == pytest.approx((0, m, 0, n) if m <= n else (0, n, 0, m))


def test_t_junction_faces_share_edges_not_copies():
    """The top patch's lower side meets two patches and two triangles: every such join is one shared TopoDS edge."""
    res = build_shape(H.sheet())
    faces = res.shape.Faces
    uses = {}
    for fi, f in enumerate(faces):
        for e in f.Edges:
            uses.setdefault(e.hashCode(), set()).add(fi)
    top_edges = [e for e in faces[0].Edges if len(uses[e.hashCode()]) == 2]
    neighbours = set().union(*(uses[e.hashCode()] for e in top_edges)) - {0}
    assert {1, 2} <= neighbours and any(res.face_patch[n] < 0 for n in neighbours)


@pytest.mark.parametrize("degree", [3, 1])
@pytest.mark.parametrize("maker", [lambda: H.cube(k=4), lambda: H.cube(k=6, sphere=True), H.torus,
                                   lambda: H.torus(halves=True)], ids=["cube", "cubesphere", "torus", "tube-halves"])
def test_closed_inputs_give_one_valid_solid_without_free_edges(maker, degree):
    dec = maker()
    res = build_shape(dec, degree=degree)
    s = res.shape
    assert isinstance(s, Part.Solid)
    assert s.isValid() and s.isClosed()
    assert len(s.Shells) == 1 and s.Shells[0].isClosed()
    assert len(s.Shells[0].getFreeEdges().Edges) == 0
    assert res.report["closed"] and res.report["valid"] and res.report["free_edges"] == 0
    assert s.Volume > 0  # outward orientation (OCC's estimate is rough but has the right sign)
    assert res.report["volume"] > 0
    assert _max_vertex_distance(res, dec) <= 1e-9 * _diag(dec)
    assert res.report["max_vertex_distance"] <= 1e-9 * _diag(dec)
    assert res.report["max_gap"] <= 1e-9 * _diag(dec)
    if degree == 1:  # bilinear cells stay within a hair of their two triangles
        assert res.report["volume_error"] < 1e-3


def test_volume_of_a_fine_closed_surface_is_within_half_a_percent():
    # 96 x 48 quads: the mesh itself is within 0.4 % of the torus it samples
    res = build_shape(H.torus(m=96, n=48), check=False, fit_volume=False)
    assert res.report["volume_error"] < 0.005


def test_report_volume_agrees_with_a_tessellation_of_the_solid():
    res = build_shape(H.cube(k=6, sphere=True, split=False), check=False)
    pts, tris = res.shape.tessellate(0.002)
    P = np.array([(p.x, p.y, p.z) for p in pts])[np.asarray(tris)]
    vol = np.einsum("ij,ij->i", P[:, 0], np.cross(P[:, 1], P[:, 2])).sum() / 6
    assert vol == pytest.approx(res.report["volume"], rel=5e-3)
    assert abs(vol - res.report["mesh_volume"]) > abs(vol - res.report["volume"])


def test_periodic_torus_is_a_single_periodic_face():
    res = build_shape(H.torus())
    (face,) = res.shape.Faces
    assert face.Surface.isUPeriodic() and face.Surface.isVPeriodic()
    # two seam edges, each used twice (forward and reversed) by the face's one wire
    assert len(face.Edges) == 2 and len(face.OuterWire.OrderedEdges) == 4


def test_two_components_give_a_compound_of_two_solids():
    dec = H.two_components()
    res = build_shape(dec)
    s = res.shape
    assert isinstance(s, Part.Compound)
    assert len(s.Solids) == 2 and all(x.isValid() and x.isClosed() for x in s.Solids)
    assert res.report["solids"] == 2 and res.report["shells"] == 2
    assert res.report["volume"] == pytest.approx(H.mesh_volume(dec), rel=1e-9)


def test_without_triangles_the_closed_cube_is_an_open_shell_around_the_hole():
    dec = H.cube(k=4)
    res = build_shape(dec, keep_triangles=False)
    assert isinstance(res.shape, Part.Shell) and res.shape.isValid()
    assert res.report["triangle_faces"] == 0 and not res.report["closed"]
    # the two leftover cells of the +z side: their 6 outer sides are the hole
    assert res.report["free_mesh_edges"] == 6
    assert len(res.shape.getFreeEdges().Edges) == res.report["free_edges"]


def test_bad_input():
    with pytest.raises(MeshError):
        build_shape("not a decomposition")
    with pytest.raises(MeshError):
        build_shape(H.sheet(), degree=2)


def test_badly_wound_input_still_gives_an_outward_valid_solid():
    """Flip every other triangle's winding and the whole mesh: faces are re-oriented across shared edges."""
    dec = H.cube(k=4)
    T = dec.triangles.copy()
    T[::2] = T[::2, ::-1]
    dec.triangles = T[:, ::-1].copy()
    res = build_shape(dec)
    assert isinstance(res.shape, Part.Solid) and res.shape.isValid()
    assert res.report["inconsistent_edges"] == 0
    assert res.report["volume"] == pytest.approx(8.0, rel=1e-9)
    assert res.report["mesh_volume"] == pytest.approx(8.0, rel=1e-9)
    assert res.shape.Volume > 0


def test_coarse_closed_mesh_keeps_its_volume_by_shorter_handles():
    dec = H.cube(k=6, sphere=True, split=False)   # coarse: a smooth fit bulges 3 % past the triangles
    free = build_shape(dec, fit_volume=False, check=False)
    assert free.report["volume_error"] > 0.02 and free.report["handle_scale"] == 1.0
    fitted = build_shape(dec)
    assert fitted.report["volume_error"] <= VOLUME_TOLERANCE
    assert 0.0 < fitted.report["handle_scale"] < 1.0
    assert fitted.report["valid"] and fitted.report["closed"]
    assert fitted.report["max_vertex_distance"] <= 1e-9 * fitted.report["bbox_diagonal"]
    # shortened handles keep C1 joins (knot multiplicity >= 2); the free fit is C2 (some simple knots)
    def smallest_mult(res):
        return min(min(f.Surface.getUMultiplicities()[1:-1] + f.Surface.getVMultiplicities()[1:-1], default=3)
                   for f in res.shape.Faces if f.Surface.TypeId == "Part::GeomBSplineSurface")
    assert smallest_mult(fitted) >= 2 and smallest_mult(free) == 1


def test_rounded_poles_keep_every_promise_and_are_multiples_of_the_quantum():
    """The STEP-shortening rounding (breptext.pole_quantum) stays inside the issue's 1e-9 of the diagonal."""
    dec = H.cube(k=6, sphere=True, split=True)
    res = build_shape(dec)
    r = res.report
    q, qc = r["pole_quantum"], r["coarse_pole_quantum"]
    assert q > 0 and qc >= 100 * q and qc <= 1e-6 * r["bbox_diagonal"]
    assert r["valid"] and r["closed"]
    assert r["max_vertex_distance"] <= 1e-9 * r["bbox_diagonal"]
    assert r["max_gap"] <= 1e-7
    checked = 0
    for face, p in zip(res.shape.Faces, res.face_patch):
        s = face.Surface
        if p < 0:           # leftover triangles (curved ones are B-splines too, with their own poles)
            continue
        P = np.array([[(p.x, p.y, p.z) for p in row] for row in s.getPoles()])
        assert np.all(np.abs(P / q - np.round(P / q)) < 1e-3)
        # the interior poles no vertex rests on alone are on the coarse grid (netround)
        free = H.coarse_poles(s.getUMultiplicities(), s.getVMultiplicities())
        assert free.any() and np.all(np.abs(P[free] / qc - np.round(P[free] / qc)) < 1e-3)
        checked += 1
    assert checked == r["patches"]


@pytest.mark.parametrize("scale, offset", [(1e-9, 0.0), (1e-6, 0.0), (1e6, 0.0), (1e9, 0.0), (1.0, 1e9)],
                         ids=["1e-9", "1e-6", "1e6", "1e9", "far-from-origin"])
def test_the_same_part_is_a_valid_solid_at_any_scale(scale, offset):
    """Issue 6: tolerances follow the mesh's size (fandisk: patches, T-junctions and leftover triangles)."""
    import meshgen
    from freecad.quadpatch.core import decompose
    v, t = meshgen.fandisk()
    ref = decompose(v, t)
    dec = decompose(v * scale + offset, t)
    assert [p.grid.tolist() for p in dec.patches] == [p.grid.tolist() for p in ref.patches]
    res = build_shape(dec)
    r = res.report
    assert r["valid"] is True and r["closed"] is True and r["solids"] == 1 and r["free_edges"] == 0
    assert r["faces"] == len(ref.patches) + len(ref.leftover_triangles)
    # far from the origin doubles themselves are only good to ~1e-16 of the coordinates, and evaluating a
    # point of a face (in either parameter order) costs a few more ulps
    tol = max(1e-9 * _diag(dec), 2e-15 * float(np.abs(dec.vertices).max()))
    assert r["max_vertex_distance"] <= tol and r["max_gap"] <= tol
    assert r["volume_error"] < 0.005


def _inconsistent(case):
    from dataclasses import replace
    from freecad.quadpatch.core.model import Patch
    if case == "overlapping patches":
        return H.sheet(blocks=((0, 3, 0, 4), (2, 5, 2, 6)))
    d = H.sheet()
    p0 = d.patches[0]
    if case == "a patch triangle also left over":
        return replace(d, leftover_triangles=np.r_[d.leftover_triangles, p0.triangles[:2]])
    if case == "cells out of row-major order":
        return replace(d, patches=[Patch(grid=p0.grid[:, ::-1].copy(), triangles=p0.triangles)] + d.patches[1:])
    if case == "a grid vertex that is not its cell's":
        g = p0.grid.copy()
        g[1, 1] = g[2, 2]
        return replace(d, patches=[Patch(grid=g, triangles=p0.triangles)] + d.patches[1:])
    if case == "too few triangles":
        return replace(d, patches=[Patch(grid=p0.grid, triangles=p0.triangles[:-2])] + d.patches[1:])
    if case == "a triangle that does not exist":
        t = p0.triangles.copy()
        t[0] = len(d.triangles)
        return replace(d, patches=[Patch(grid=p0.grid, triangles=t)] + d.patches[1:])
    raise AssertionError(case)


@pytest.mark.parametrize("case, message", [
    ("overlapping patches", "used twice"),
    ("a patch triangle also left over", "used twice"),
    ("cells out of row-major order", "cell (0, 0)"),
    ("a grid vertex that is not its cell's", "cell (0, 0)"),
    ("too few triangles", "needs 48"),
    ("a triangle that does not exist", "does not exist"),
])
def test_an_inconsistent_decomposition_is_refused_before_any_face_is_made(case, message):
    # Without the check the first two built "valid" shapes with doubled faces.
    dec = _inconsistent(case)
    with pytest.raises(MeshError, match=message.replace("(", r"\(").replace(")", r"\)")):
        build_shape(dec)
    build_shape(H.sheet())      # the consistent original builds


def test_sides_that_share_edges_without_being_one_segment_are_reported():
    # Side 0 runs 0-1-2, side 1 runs 1-2-3 with no break vertex between: they
    # share edge 1-2 but are not the same segment, which only an inconsistent
    # decomposition can give; assemble turns the None into a MeshError.
    from freecad.quadpatch.cad.topology import _pieces
    a, b, e = (np.array(x, dtype=np.int64) for x in ([0, 1, 1, 2], [1, 2, 2, 3], [0, 1, 1, 2]))
    starts = np.array([0, 2, 4], dtype=np.int64)
    assert _pieces(a, b, e, starts, np.zeros(4, bool), 3) is None
    # cut at vertices 1 and 2, the shared edge becomes one segment of both sides
    got = _pieces(a, b, e, starts, np.array([False, True, True, False]), 3)
    assert got is not None and list(got[7]) == [1, 1, 1]
