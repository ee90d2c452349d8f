"""Tangent continuity (G1) of the CAD faces where the mesh is smooth, flat regions kept flat, curved triangles.

Measured from first principles: the two faces' normals at the same points of
their shared edges (OpenCASCADE, through FreeCAD), the nets' own normals at
the mesh vertices (numpy), and the edge curves' tangents against the mesh's
tangent planes.
"""
import math

import numpy as np
import pytest

import cad_helpers as H
from cad_reference import evaluate_net
from freecad.quadpatch.cad.edgecurves import build_mesh_edges
from freecad.quadpatch.cad.topology import assemble

try:
    from freecad.quadpatch.fcenv import load_freecad, load_part
    FreeCAD = load_freecad()
    Part = load_part()
except ImportError:  # pragma: no cover - FreeCAD missing
    Part = None

needs_freecad = pytest.mark.skipif(Part is None, reason="FreeCAD is not available")


def _normal_breaks(shape, samples=6):
    """Angles (degrees) between the two faces' normals at inner points of every edge shared by two faces."""
    faces_of = {}
    for f in shape.Faces:
        for e in f.Edges:
            if not e.Degenerated:
                faces_of.setdefault(e.hashCode(), []).append((f, e))
    out = []
    for uses in faces_of.values():
        if len(uses) != 2:
            continue
        (fa, e), (fb, _) = uses
        for t in np.linspace(e.FirstParameter, e.LastParameter, samples + 2)[1:-1]:
            p = e.valueAt(t)
            na = fa.normalAt(*fa.Surface.parameter(p))
            nb = fb.normalAt(*fb.Surface.parameter(p))
            out.append(math.degrees(math.acos(min(1.0, abs(na.dot(nb))))))
    return np.array(out)


def _net_normal(net, u, v, h=1e-6):
    """Unit normal of a numpy net at (u, v), by central differences (one-sided at the parameter ends)."""
    m, n = len(net.uknots) - 1, len(net.vknots) - 1
    u0, u1 = max(u - h, 0.0), min(u + h, m)
    v0, v1 = max(v - h, 0.0), min(v + h, n)
    su = evaluate_net(net, np.array(u1), np.array(v)) - evaluate_net(net, np.array(u0), np.array(v))
    sv = evaluate_net(net, np.array(u), np.array(v1)) - evaluate_net(net, np.array(u), np.array(v0))
    c = np.cross(su, sv)
    return c / np.linalg.norm(c)


@needs_freecad
def test_faces_of_a_smooth_closed_mesh_meet_tangentially_along_every_shared_edge():
    from freecad.quadpatch.cad import build_shape
    dec = H.cube(k=6, sphere=True)
    res = build_shape(dec, fit_volume=False)
    assert res.shape.isValid() and res.report["closed"]
    angles = _normal_breaks(res.shape)
    assert len(angles) > 100
    assert np.median(angles) <= 0.1 and angles.max() <= 1.0


def test_every_face_has_the_mesh_tangent_plane_at_every_vertex_of_its_sides():
    """At each side vertex, the net's normal is the normal of the mesh's tangent plane there (the
    sector the face is in), so all faces around a vertex share it (the mesh's own boundary, which
    stays a polyline, left out)."""
    for dec in (H.cube(k=6, sphere=True), H.sheet()):
        asm = assemble(dec)
        e = asm.edges
        on_boundary = np.zeros(len(dec.vertices), bool)
        on_boundary[e.ends[e.tri_count == 1].ravel()] = True
        worst = 0.0
        for p, net in zip(dec.patches, asm.nets):
            g = p.grid
            m, n = g.shape[0] - 1, g.shape[1] - 1
            for (i, j), (a, b) in [(((k, 0)), (g[k, 0], g[k, 1])) for k in range(1, m)] + \
                                  [(((k, n)), (g[k, n], g[k, n - 1])) for k in range(1, m)] + \
                                  [(((0, k)), (g[0, k], g[1, k])) for k in range(1, n)] + \
                                  [(((m, k)), (g[m, k], g[m - 1, k])) for k in range(1, n)]:
                if on_boundary[a]:
                    continue
                normal = e.tangent_normal(np.array(a), np.array(b))
                worst = max(worst, float(np.linalg.norm(np.cross(_net_normal(net, float(i), float(j)), normal))))
        assert worst < 1e-4


def test_every_curve_leaves_its_ends_in_the_tangent_planes_there():
    """Smooth edges in their sector's plane, crease edges in both their sectors' planes (along the
    line where the two meet)."""
    import meshgen
    V, T = meshgen.fandisk()
    e = build_mesh_edges(V, T)
    curved = np.flatnonzero(~e.straight)
    creases = 0
    for k in (0, 1):
        t = e.inner[curved, k] - V[e.ends[curved, k]]
        t /= np.linalg.norm(t, axis=1)[:, None]
        for side in (0, 1):
            n = e.sector_normal[e.end_sector[curved, k, side]]
            assert np.abs(np.einsum("ij,ij->i", t, n)).max() < 1e-9
        creases += int(np.count_nonzero(e.end_sector[curved, k, 0] != e.end_sector[curved, k, 1]))
    assert creases > 100          # fandisk's creases are curves too, in both planes


def test_a_flat_region_stays_flat():
    """Flat data gives flat faces: every pole of every patch in the plane, the leftover triangles planar."""
    dec = H.sheet(height=lambda x, y: 0.0 * x)
    asm = assemble(dec)
    for net in asm.nets:
        assert np.all(net.poles[..., 2] == 0.0)
    assert "Fa" in asm.text and asm.text.count("\n1 ") >= len(dec.leftover_triangles)   # planes in the BRep text


def test_no_face_of_a_smooth_closed_mesh_turns_against_the_mesh():
    """On the cube-sphere every face normal stays within 30 degrees of the radial direction (no folds)."""
    dec = H.cube(k=6, sphere=True)
    asm = assemble(dec)
    worst = 1.0
    for net in asm.nets:
        m, n = len(net.uknots) - 1, len(net.vknots) - 1
        for u in np.linspace(0.05, m - 0.05, 4 * m):
            for v in np.linspace(0.05, n - 0.05, 4 * n):
                x = evaluate_net(net, np.array(u), np.array(v))
                c = abs(float(_net_normal(net, u, v) @ (x / np.linalg.norm(x))))
                worst = min(worst, c)
    assert worst > math.cos(math.radians(30.0))


@needs_freecad
def test_leftover_triangles_in_a_curved_region_are_curved_faces_on_their_own_corners(tmp_path):
    from freecad.quadpatch.cad import build_shape
    from freecad.quadpatch.cad.export import write_step
    dec = H.sheet()
    res = build_shape(dec, fit_volume=False)
    V = dec.vertices
    tri_faces = [(f, t) for f, t in zip(res.shape.Faces, res.face_triangle) if t >= 0]
    assert len(tri_faces) == len(dec.leftover_triangles)
    for face, t in tri_faces:
        assert face.Surface.TypeId == "Part::GeomBSplineSurface" and face.isValid()
        assert sum(1 for e in face.Edges if e.Degenerated) == 1
        corners = {tuple(np.round([v.X, v.Y, v.Z], 12)) for v in face.Vertexes}
        assert corners == {tuple(np.round(V[i], 12)) for i in dec.triangles[t]}
        centre = V[dec.triangles[t]].mean(axis=0)
        # curved: the face leaves its triangle's plane
        assert face.distToShape(Part.Vertex(*centre))[0] > 1e-4
    angles = _normal_breaks(res.shape)
    assert np.median(angles) <= 0.1
    path = tmp_path / "sheet.step"
    write_step(res.shape, str(path))
    back = Part.read(str(path))
    assert back.isValid() and len(back.Faces) == len(res.shape.Faces)
