"""The uniform cubic spline toolkit under the CAD layer (numpy only, no FreeCAD)."""
import math

import numpy as np
import pytest

from freecad.quadpatch.cad import splines as S
from freecad.quadpatch.cad.breptext import pole_quantum
from freecad.quadpatch.cad.edgecurves import build_mesh_edges

import cad_helpers as H


def _random_splines(seed, count=300):
    """(k, X, d_out, d_in, cont, Bezier net) of random uniform splines with 1..9 spans."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        k = int(rng.integers(1, 10))
        cont = rng.integers(0, 3, size=k - 1)
        X, d_out, d_in = (rng.normal(size=(k + 1, 3)) for _ in range(3))
        yield k, X, d_out, d_in, cont, S.hermite_bezier(X, d_out, d_in, cont)


def test_hermite_bezier_interpolates_and_has_the_continuity_asked_for():
    for k, X, d_out, d_in, cont, B in _random_splines(7):
        assert B.shape == (3 * k + 1, 3)
        assert np.array_equal(B[::3], X)
        assert np.allclose(B[1], X[0] + d_out[0] / 3) and np.allclose(B[-2], X[-1] - d_in[-1] / 3)
        for i in range(1, k):
            first_l, first_r = B[3 * i] - B[3 * i - 1], B[3 * i + 1] - B[3 * i]
            second_l = B[3 * i] - 2 * B[3 * i - 1] + B[3 * i - 2]
            second_r = B[3 * i + 2] - 2 * B[3 * i + 1] + B[3 * i]
            c = cont[i - 1]
            if c >= 1:
                assert np.allclose(first_l, first_r)
            if c == 2:
                assert np.allclose(second_l, second_r)
            if c == 0:
                # a C0 knot keeps both given derivatives
                assert np.allclose(3 * first_r, d_out[i]) and np.allclose(3 * first_l, d_in[i])


def test_bspline_form_has_one_pole_per_knot_multiplicity_and_round_trips_exactly():
    for k, X, d_out, d_in, cont, B in _random_splines(11):
        mults = S.mults_for(cont)
        P = S.bezier_to_bspline(B, mults)
        assert len(P) == sum(mults) - 4 == (k + 3) + int(np.sum(2 - cont))
        assert np.allclose(S.bspline_to_bezier(P, mults), B, atol=1e-12)


def test_bspline_conversion_works_along_any_axis_of_a_surface_net():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(5, 4, 3))
    cont = [2, 1, 0]
    B = S.hermite_bezier(X, np.zeros_like(X), np.zeros_like(X), cont, axis=0)
    P = S.bezier_to_bspline(B, S.mults_for(cont), axis=0)
    for j in range(4):
        assert np.allclose(P[:, j], S.bezier_to_bspline(B[:, j], S.mults_for(cont)))
    Xs = np.swapaxes(X, 0, 1)
    Bt = S.hermite_bezier(Xs, np.zeros_like(Xs), np.zeros_like(Xs), cont, axis=1)
    assert Bt.shape == (4, 13, 3) and np.allclose(np.swapaxes(Bt, 0, 1), B)


def test_thomas_solves_many_tridiagonal_systems_at_once():
    rng = np.random.default_rng(5)
    K, M = 9, 6
    a, c = rng.uniform(0, 1, (K, M)), rng.uniform(0, 1, (K, M))
    b = 3 + rng.uniform(0, 1, (K, M))
    d = rng.normal(size=(K, M))
    x = S.thomas(a, b, c, d)
    for j in range(M):
        A = np.diag(b[:, j]) + np.diag(a[1:, j], -1) + np.diag(c[:-1, j], 1)
        assert np.allclose(A @ x[:, j], d[:, j])


def test_smooth_chains_are_c2_through_every_joined_vertex_and_keep_their_end_tangents():
    dec = H.cube(k=6, sphere=True, split=False)
    grids = [(p.grid, p.periodic) for p in dec.patches]
    c1 = build_mesh_edges(dec.vertices, dec.triangles, grids=grids, c2=False)
    e = build_mesh_edges(dec.vertices, dec.triangles, grids=grids)
    assert np.array_equal(e.partner, c1.partner) and e.c2.any()
    ee, kk = np.nonzero(e.c2)
    for edge, end in zip(ee.tolist(), kk.tolist()):
        other = e.partner[edge, end]
        v = e.ends[edge, end]
        a = e.ends[edge, 1 - end]
        b = e.ends[other, 1 - e.end_of(np.array([other]), v)[0]]
        # Bezier nets of (a, v) and (v, b); C2 at v means equal second differences
        ca = e.controls(np.array([a]), np.array([v]))[0]
        cb = e.controls(np.array([v]), np.array([b]))[0]
        Vv = dec.vertices[v]
        assert np.allclose(Vv - ca[1], cb[0] - Vv, atol=1e-14)
        assert np.allclose(Vv - 2 * ca[1] + ca[0], cb[1] - 2 * cb[0] + Vv, atol=1e-13)
    # every handle not inside a chain (chain ends, joins to straight edges, free
    # ends) is the C1 construction's, so curves outside the chains do not change,
    # except where they leave a vertex a C2 chain runs through: their tangent plane
    # there is turned to contain the chain's tangent (G1 at that vertex)
    through = np.zeros(len(dec.vertices), bool)
    through[e.ends[e.c2]] = True
    keep = ~e.c2 & ~through[e.ends]
    assert keep.any() and (~keep).any()
    assert np.array_equal(e.inner[keep], c1.inner[keep])
    assert not np.allclose(e.inner[~keep], c1.inner[~keep])


@pytest.mark.parametrize("mesh", ["sphere", "torus", "cylinder"])
def test_chains_are_the_maximal_runs_of_linked_curved_edges(mesh):
    """edgecurves._chains (pointer jumping) against a plain walk along the links."""
    import meshgen
    from freecad.quadpatch.cad.edgecurves import _chains
    from freecad.quadpatch.core import decompose
    if mesh == "sphere":
        dec = H.cube(k=6, sphere=True, split=True)
    else:
        dec = decompose(*(meshgen.torus(30, 40) if mesh == "torus" else meshgen.cylinder(20, 30)))
    e = build_mesh_edges(dec.vertices, dec.triangles, dec.leftover_triangles,
                         grids=[(p.grid, p.periodic) for p in dec.patches], c2=False)
    P, ends = e.partner, e.ends
    curved = ~e.straight
    linked = (P >= 0) & curved[:, None] & curved[np.maximum(P, 0)]
    seen, expected = set(), set()

    def walk(edge, k):
        run = []
        while True:
            run.append(edge)
            seen.add(edge)
            nxt = int(P[edge, 1 - k])
            if not linked[edge, 1 - k] or nxt in seen:
                return run, bool(linked[edge, 1 - k]) and nxt == run[0]
            k = int(ends[nxt, 1] == ends[edge, 1 - k])
            edge = nxt

    active = np.flatnonzero(linked.any(axis=1)).tolist()
    for edge in active:
        if edge not in seen and not linked[edge].all():
            run, _ = walk(edge, 0 if not linked[edge, 0] else 1)
            if len(run) >= 2:
                expected.add((frozenset(run), False))
    for edge in active:
        if edge not in seen:
            run, closed = walk(edge, 0)
            assert closed
            if len(run) >= 3:
                expected.add((frozenset(run), True))
    got = set()
    for es, ks, closed in _chains(ends, P, linked):
        for row, krow in zip(es, ks):
            v_in, v_out = ends[row, krow], ends[row, 1 - krow]
            assert np.array_equal(v_out[:-1], v_in[1:])          # consecutive edges meet
            assert (v_out[-1] == v_in[0]) == closed
            got.add((frozenset(row.tolist()), closed))
    assert got == expected and expected
    if mesh != "sphere":
        assert any(closed for _, closed in got)


@pytest.mark.parametrize("diag", [1e-12, 1e-6, 0.25, 1.0, 170.0, 3e9])
def test_pole_quantum_keeps_vertices_within_1e_9_of_the_diagonal_and_edges_within_tolerance(diag):
    tol = max(1e-7, 1e-13 * diag)
    q = pole_quantum(diag, tol)
    assert q > 0 and math.isclose(math.log10(q), round(math.log10(q)))
    assert 0.87 * q <= 1e-9 * diag and 2 * 0.87 * q <= tol / 50
    assert q * 10 > min(5e-10 * diag, tol / 100) * 0.999   # the coarsest power of ten that does
    assert pole_quantum(0.0) == 0.0


def test_many_splines_at_once_give_the_same_bits_as_one_at_a_time():
    """hermite_bezier_lines / bezier_to_bspline_lines pad and batch; the numbers must not change at all."""
    rng = np.random.default_rng(17)
    for k in range(1, 9):
        L = 40
        cont = rng.integers(0, 3, size=(L, k - 1))
        cont[:5] = 2                                   # some all-C2, some without any C2 knot
        cont[5:10] = rng.integers(0, 2, size=(5, k - 1))
        X, d_out, d_in = (rng.normal(size=(L, k + 1, 3)) for _ in range(3))
        X[10:12] = 0.0                                  # signed zeros must survive too
        d_out[10:12] = -0.0
        B = S.hermite_bezier_lines(X, d_out, d_in, cont)
        for i in range(L):
            assert B[i].tobytes() == S.hermite_bezier(X[i], d_out[i], d_in[i], cont[i]).tobytes()
        mults = [S.mults_for(c) for c in cont]
        P = S.bezier_to_bspline_lines(B, mults, [1] * L)
        for i in range(L):
            one = S.bezier_to_bspline(B[i], mults[i])
            assert P[i, :len(one)].tobytes() == one.tobytes()
