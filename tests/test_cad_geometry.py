"""The CAD layer's numpy half (no FreeCAD): canonical edge curves, patch nets, BRep topology."""
import copy

import numpy as np
import pytest

import cad_helpers as H
from freecad.quadpatch.cad.edgecurves import build_mesh_edges
from cad_reference import evaluate_net, patch_net
from freecad.quadpatch.cad.patchsurface import net_flux_volume
from freecad.quadpatch.cad.topology import assemble
from freecad.quadpatch.core.model import MeshError, Patch


def _boundary_rows(net, m, n):
    """Bezier boundary poles of a (non-periodic, degree 3) net, side by side in CCW order."""
    P = net.poles
    return [P[:, 0], P[-1, :], P[::-1, -1], P[0, ::-1]]


def test_grid_vertices_are_poles_and_on_the_surface():
    dec = H.sheet()
    e = build_mesh_edges(dec.vertices, dec.triangles, dec.leftover_triangles)
    for p in dec.patches:
        net = patch_net(p.grid, dec.vertices, e)
        m, n = p.shape
        assert net.poles.shape == (3 * m + 1, 3 * n + 1, 3)
        assert np.array_equal(net.poles[::3, ::3], dec.vertices[p.grid])
        u, v = np.meshgrid(np.arange(m + 1.0), np.arange(n + 1.0), indexing="ij")
        assert np.allclose(evaluate_net(net, u, v), dec.vertices[p.grid], atol=1e-12)


def test_neighbouring_patches_share_bit_identical_boundary_poles():
    """Patch 0's lower side meets patches 1 and 2 (a T-junction): the poles along it must be the same numbers."""
    dec = H.sheet()
    e = build_mesh_edges(dec.vertices, dec.triangles, dec.leftover_triangles)
    nets = [patch_net(p.grid, dec.vertices, e) for p in dec.patches]
    top = nets[0].poles[-1]           # row 3 of the sheet, columns 0..8, poles 0..24
    left = nets[1].poles[0]           # row 3, columns 0..4
    mid = nets[2].poles[0]            # row 3, columns 4..6
    assert np.array_equal(top[:13], left)
    assert np.array_equal(top[12:19], mid)
    # the boundary is curved (not a polyline) away from the leftover triangles...
    chord = (top[0] + top[3]) / 2
    assert np.linalg.norm((top[1] + top[2]) / 2 - chord) > 1e-4
    # ...and straight where it borders the leftover triangles (columns 6..8)
    for k in (18, 21):
        a, b = top[k], top[k + 3]
        assert np.allclose(top[k + 1], a + (b - a) / 3, atol=1e-14)
        assert np.allclose(top[k + 2], a + 2 * (b - a) / 3, atol=1e-14)


def test_edge_curves_do_not_depend_on_vertex_order_of_the_query():
    dec = H.cube(k=4, sphere=True)
    e = build_mesh_edges(dec.vertices, dec.triangles)
    a, b = dec.triangles[:, 0], dec.triangles[:, 1]
    fwd = e.controls(a, b)
    back = e.controls(b, a)
    assert np.array_equal(fwd, back[:, ::-1])


def test_flat_regions_and_creases_stay_straight():
    dec = H.cube(k=4, sphere=False)
    e = build_mesh_edges(dec.vertices, dec.triangles)
    assert e.straight.all()


def test_periodic_net_drops_the_repeated_row_and_closes():
    dec = H.torus(m=12, n=6)
    e = build_mesh_edges(dec.vertices, dec.triangles)
    p = dec.patches[0]
    net = patch_net(p.grid, dec.vertices, e, periodic=p.periodic)
    assert net.uperiodic and net.vperiodic
    assert net.poles.shape == (36, 18, 3)
    assert net.umults == [3] * 13 and net.vmults == [3] * 7
    # evaluating at the seam from both sides gives the same points
    v = np.linspace(0, 6, 13)
    assert np.allclose(evaluate_net(net, np.zeros_like(v), v), evaluate_net(net, np.full_like(v, 12.0), v), atol=1e-12)


def test_degree_one_net_is_the_grid():
    dec = H.sheet()
    e = build_mesh_edges(dec.vertices, dec.triangles, degree=1)
    p = dec.patches[0]
    net = patch_net(p.grid, dec.vertices, e, degree=1)
    assert np.array_equal(net.poles, dec.vertices[p.grid])
    assert net.umults == [2, 1, 1, 2]


def test_flux_volume_of_a_closed_net_set_matches_the_mesh_for_flat_faces():
    dec = H.cube(k=3, split=False)
    e = build_mesh_edges(dec.vertices, dec.triangles)
    vol = sum(net_flux_volume(patch_net(p.grid, dec.vertices, e)) for p in dec.patches)
    assert abs(abs(vol) - H.mesh_volume(dec)) < 1e-9


@pytest.mark.parametrize("maker", [H.sheet, H.cube, H.torus, H.two_components])
def test_assembly_is_deterministic_and_leaves_the_input_alone(maker):
    dec = maker()
    before = copy.deepcopy(dec)
    a = assemble(dec)
    b = assemble(maker())
    assert a.text == b.text
    assert np.array_equal(dec.vertices, before.vertices) and np.array_equal(dec.triangles, before.triangles)
    for p, q in zip(dec.patches, before.patches):
        assert np.array_equal(p.grid, q.grid)


def test_assembly_counts_for_the_sheet():
    dec = H.sheet()
    a = assemble(dec)
    assert a.face_patch == [0, 1, 2] + [-1] * len(dec.leftover_triangles)
    # the free boundary is the sheet's own boundary: 2 * (6 + 8) mesh edges
    assert a.free_mesh_edges == 28
    assert a.nonmanifold_segments == 0 and a.inconsistent_segments == 0
    assert len(a.components) == 1 and not a.components[0]["closed"]
    assert assemble(dec, keep_triangles=False).face_patch == [0, 1, 2]


def test_closed_inputs_close_and_enclose_the_right_volume():
    for dec in (H.cube(), H.two_components()):
        a = assemble(dec, degree=1)
        assert all(c["closed"] for c in a.components)
        assert a.free_segments == 0 and a.inconsistent_segments == 0
        assert a.volume == pytest.approx(H.mesh_volume(dec), rel=1e-12)


def test_bad_input_raises_mesh_error():
    dec = H.sheet()
    with pytest.raises(MeshError):
        assemble(dec, degree=2)
    bad = H.sheet()
    bad.patches[0] = Patch(grid=bad.patches[0].grid, triangles=bad.patches[0].triangles, periodic=(True, False))
    with pytest.raises(MeshError):
        assemble(bad)
    empty = H.sheet(blocks=())
    with pytest.raises(MeshError):
        assemble(empty, keep_triangles=False)
    holey = H.sheet()
    holey.patches[0] = Patch(grid=holey.patches[0].grid[:, ::2].copy(), triangles=holey.patches[0].triangles)
    with pytest.raises((MeshError, ValueError)):
        assemble(holey)


def test_smooth_sides_make_c2_surfaces_with_one_pole_per_vertex_plus_a_ring():
    dec = H.cube(k=6, sphere=True, split=False)
    grids = [(p.grid, p.periodic) for p in dec.patches]
    e = build_mesh_edges(dec.vertices, dec.triangles, grids=grids)
    assert (e.partner >= 0).any() and e.c2.any()
    c1 = build_mesh_edges(dec.vertices, dec.triangles, grids=grids, c2=False)
    assert not c1.c2.any()
    plain = build_mesh_edges(dec.vertices, dec.triangles)
    from freecad.quadpatch.cad.patchsurface import bezier_poles
    for p in dec.patches:
        net = patch_net(p.grid, dec.vertices, e)
        m, n = p.shape
        # on a smooth sphere every side is one C2 spline: every knot simple
        assert net.umults == [4] + [1] * (m - 1) + [4] and net.vmults == [4] + [1] * (n - 1) + [4]
        assert net.poles.shape == (m + 3, n + 3, 3)
        u, v = np.meshgrid(np.arange(m + 1.0), np.arange(n + 1.0), indexing="ij")
        assert np.allclose(evaluate_net(net, u, v), dec.vertices[p.grid], atol=1e-14)
        B = bezier_poles(net)
        for Q in (B, np.swapaxes(B, 0, 1)):
            k = (Q.shape[0] - 1) // 3
            for i in range(1, k):
                left = Q[3 * i] - 2 * Q[3 * i - 1] + Q[3 * i - 2]
                right = Q[3 * i + 2] - 2 * Q[3 * i + 1] + Q[3 * i]
                assert np.allclose(left, right, atol=1e-13), "not C2 across a knot line"
                assert np.allclose(Q[3 * i] - Q[3 * i - 1], Q[3 * i + 1] - Q[3 * i], atol=1e-13)
        # C1 sides (c2=False): multiplicity 2, one pole row fewer per knot than C0
        net1 = patch_net(p.grid, dec.vertices, c1)
        assert net1.umults == [4] + [2] * (m - 1) + [4] and net1.poles.shape == (2 * m + 2, 2 * n + 2, 3)
        assert np.allclose(evaluate_net(net1, u, v), dec.vertices[p.grid], atol=1e-14)
        # sides that join only C0 (no grid lines known): every cell its own Bezier
        full = np.asarray(patch_net(p.grid, dec.vertices, plain).poles)
        assert full.shape == (3 * m + 1, 3 * n + 1, 3)
    # sides shared by two patches are the same curves (up to rounding)
    from freecad.quadpatch.cad.patchsurface import bezier_poles
    nets = [patch_net(p.grid, dec.vertices, e) for p in dec.patches]
    curves = {}
    for p, net in zip(dec.patches, nets):
        B = bezier_poles(net)
        g = p.grid
        for verts, row in ((g[:, 0], B[:, 0]), (g[-1, :], B[-1, :]), (g[:, -1], B[:, -1]), (g[0, :], B[0, :])):
            key = tuple(verts) if verts[0] < verts[-1] else tuple(verts[::-1])
            r = row if verts[0] < verts[-1] else row[::-1]
            if key in curves:
                assert np.allclose(curves[key], r, atol=1e-15)
            curves[key] = r


def test_edges_beside_leftover_triangles_stay_on_their_chord_when_they_continue_a_curve():
    dec = H.sheet()
    e = build_mesh_edges(dec.vertices, dec.triangles, dec.leftover_triangles,
                         grids=[(p.grid, p.periodic) for p in dec.patches])
    tri_edges = np.unique(e.lookup(dec.triangles[dec.leftover_triangles][:, [0, 1, 2]].ravel(),
                                   dec.triangles[dec.leftover_triangles][:, [1, 2, 0]].ravel()))
    assert e.straight[tri_edges].all()
    uneven = tri_edges[(e.partner[tri_edges] >= 0).any(axis=1)]
    assert len(uneven) > 0  # some of them do continue a curved patch side C1
    a, b = dec.vertices[e.ends[uneven, 0]], dec.vertices[e.ends[uneven, 1]]
    for k in range(2):
        p = e.inner[uneven, k]
        s = np.einsum("ij,ij->i", p - a, b - a) / np.einsum("ij,ij->i", b - a, b - a)
        assert np.allclose(p, a + s[:, None] * (b - a), atol=1e-14)   # on the line
        assert np.all((s > 0) & (s < 1))                              # and between its ends
    assert not e.linear[uneven].any()


@pytest.mark.parametrize("maker", [lambda: H.sheet(), lambda: H.cube(k=5, sphere=True, split=True),
                                   lambda: H.cube(k=6, sphere=True, split=False), lambda: H.torus(m=12, n=6)])
def test_nets_computed_together_are_bit_identical_to_nets_computed_alone(maker):
    """patch_nets batches patches by their grid sizes; no net may depend on the company it is computed in."""
    from freecad.quadpatch.cad.patchsurface import patch_nets
    dec = maker()
    grids = [(p.grid, p.periodic) for p in dec.patches]
    for scale in (1.0, 0.7):
        e = build_mesh_edges(dec.vertices, dec.triangles, dec.leftover_triangles, grids=grids, handle_scale=scale)
        together = patch_nets([p.grid for p in dec.patches], dec.vertices, e, periodic=[p.periodic for p in dec.patches],
                              scale=scale)
        for p, net in zip(dec.patches, together):
            alone = patch_net(p.grid, dec.vertices, e, periodic=p.periodic, scale=scale)
            assert net.poles.tobytes() == alone.poles.tobytes() and net.poles.shape == alone.poles.shape
            assert (net.umults, net.vmults) == (alone.umults, alone.vmults)


def _pieces_walk(flat_a, flat_b, flat_e, starts, is_break, n_edges):
    """topology._pieces one piece at a time: the reference it is checked against."""
    seg_of_edge = np.full(n_edges, -1, np.int64)
    seg_verts = []
    seg_eids = []
    rec = []
    for si in range(len(starts) - 1):
        eids = flat_e[starts[si]:starts[si + 1]]
        seq = np.append(flat_a[starts[si]:starts[si + 1]], flat_b[starts[si + 1] - 1])
        L = len(seq) - 1
        cuts = [0] + (np.flatnonzero(is_break[seq[1:-1]]) + 1).tolist() + [L]
        for s0, s1 in zip(cuts[:-1], cuts[1:]):
            verts = seq[s0:s1 + 1]
            pe = eids[s0:s1]
            closed = verts[0] == verts[-1]
            seg = int(seg_of_edge[pe[0]])
            if seg < 0:
                forward = bool(verts[1] <= verts[-2]) if closed else bool(verts[0] < verts[-1])
                seg = len(seg_verts)
                seg_of_edge[pe] = seg
                seg_verts.append(verts if forward else verts[::-1].copy())
                seg_eids.append(pe if forward else pe[::-1].copy())
                same = forward
            else:
                canon = seg_verts[seg]
                if len(canon) != len(verts) or np.any(seg_of_edge[pe] != seg):
                    raise AssertionError("sides do not meet along whole segments")
                same = bool(verts[1] == canon[1]) if closed else bool(verts[0] == canon[0])
            rec.append((si, seg, same, s0, s1))
    r = np.asarray(rec, dtype=np.int64).reshape(-1, 5)
    return (r[:, 0], r[:, 1], r[:, 2].astype(bool), r[:, 3], r[:, 4],
            np.concatenate(seg_verts) if seg_verts else np.zeros(0, np.int64),
            np.concatenate(seg_eids) if seg_eids else np.zeros(0, np.int64),
            np.array([len(e) for e in seg_eids], dtype=np.int64))



@pytest.mark.parametrize("maker", [H.sheet, lambda: H.cube(k=5, sphere=True), H.torus, H.two_components])
def test_segments_matched_in_numpy_are_those_of_the_walk(maker, monkeypatch):
    """assemble() matches side pieces into segments in numpy; a one-piece-at-a-time walk is the reference."""
    import freecad.quadpatch.cad.topology as topo
    real = topo._pieces
    calls = []

    def both(*args):
        got = real(*args)
        ref = _pieces_walk(*args)
        assert got is not None
        assert len(got) == len(ref) and all(np.array_equal(a, b) for a, b in zip(got, ref))
        calls.append(1)
        return got

    monkeypatch.setattr(topo, "_pieces", both)
    for degree in (1, 3):
        assemble(maker(), degree=degree)
    assert len(calls) == 2
