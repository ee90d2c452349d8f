"""Short coordinates for the poles no vertex rests on alone (cad/netround.py; numpy only, no FreeCAD)."""
import numpy as np
import pytest

from freecad.quadpatch.cad import netround as NR
from freecad.quadpatch.cad import splines as S
from freecad.quadpatch.cad.edgecurves import build_mesh_edges
from cad_reference import basis_at_knots, evaluate_net, patch_net

import cad_helpers as H


def test_basis_at_knots_is_the_b_spline_basis_read_off_its_bezier_form():
    rng = np.random.default_rng(3)
    for _ in range(300):
        k = int(rng.integers(1, 10))
        mults = tuple([4] + [int(x) for x in rng.integers(1, 4, size=k - 1)] + [4])
        n_poles = sum(mults) - 4
        N = basis_at_knots(mults)
        ref = S.bspline_to_bezier(np.eye(n_poles), list(mults), axis=0)[0::3]
        assert N.shape == (k + 1, n_poles)
        assert np.allclose(N, ref, atol=1e-13)
        assert np.allclose(N.sum(axis=1), 1.0)


def test_coarse_quantum_is_a_power_of_ten_below_a_millionth_of_the_diagonal_and_not_below_the_fine_one():
    for diag in (1e-6, 0.25, 7.6, 13.0, 1e6):
        fine = 10.0 ** np.floor(np.log10(5e-10 * diag))
        q = NR.coarse_quantum(diag, fine)
        assert fine <= q <= 1e-6 * diag
        assert abs(np.log10(q) - round(np.log10(q))) < 1e-12
        assert q > 0.1e-6 * diag
    assert NR.coarse_quantum(1.0, 0.0) == 0.0
    assert NR.coarse_quantum(1.0, 1.0) == 1.0


def _patch_nets(dec):
    V = np.asarray(dec.vertices, dtype=np.float64)
    edges = build_mesh_edges(V, dec.triangles, straight_triangles=np.asarray(dec.leftover_triangles).ravel(),
                             grids=[(p.grid, p.periodic) for p in dec.patches])
    for p in dec.patches:
        yield np.asarray(p.grid), patch_net(p.grid, V, edges, 3, p.periodic), V


@pytest.mark.parametrize("dec", [H.cube(k=6, sphere=True, split=True), H.sheet(height=lambda x, y: 0.3 * np.sin(x) * np.cos(0.7 * y))],
                         ids=["split sphere-cube", "curved sheet"])
def test_round_net_keeps_sides_and_vertices_and_moves_the_surface_by_a_few_coarse_quanta(dec):
    fine, coarse = 1e-10, 1e-6
    coarse_poles = 0
    for g, net, V in _patch_nets(dec):
        X = V[g]
        r = NR.round_net(net, X, fine, coarse)
        assert (r.umults, r.vmults, r.uknots, r.vknots) == (net.umults, net.vmults, net.uknots, net.vknots)
        P, Q = net.poles, r.poles
        assert Q.shape == P.shape
        # sides are the edge curves' poles, rounded the way every other face sees them
        for side in (np.s_[0], np.s_[-1], np.s_[:, 0], np.s_[:, -1]):
            assert np.array_equal(Q[side], np.round(P[side] / fine) * fine)
        assert np.all(np.abs(Q / fine - np.round(Q / fine)) < 1e-3)
        # every interior pole that is not some interior vertex's central pole is on the coarse grid
        free = H.coarse_poles(net.umults, net.vmults)
        assert np.all(np.abs(Q[free] / coarse - np.round(Q[free] / coarse)) < 1e-6)
        coarse_poles += int(free.sum())
        # still through every grid vertex, to the fine rounding's 0.87 q
        m, n = g.shape[0] - 1, g.shape[1] - 1
        uu, vv = np.meshgrid(np.arange(m + 1.0), np.arange(n + 1.0), indexing="ij")
        assert np.abs(evaluate_net(r, uu, vv) - X).max() <= 0.87 * fine + 1e-13
        # and between them the surface moves by a few coarse quanta only
        uu, vv = np.meshgrid(np.linspace(0, m, 4 * m + 1), np.linspace(0, n, 4 * n + 1), indexing="ij")
        moved = np.linalg.norm(evaluate_net(r, uu, vv) - evaluate_net(net, uu, vv), axis=-1).max()
        assert moved <= 10 * coarse
    assert coarse_poles > 0


def test_nets_it_cannot_pin_down_are_rounded_fine_throughout():
    dec = H.torus(m=24, n=12)
    for g, net, V in _patch_nets(dec):
        assert net.uperiodic or net.vperiodic
        r = NR.round_net(net, V[g], 1e-10, 1e-6)
        assert np.array_equal(r.poles, np.round(net.poles / 1e-10) * 1e-10)


def test_banded_and_dense_solves_agree_and_big_patches_take_the_banded_one(monkeypatch):
    def height(x, y):
        return 0.5 * np.sin(0.3 * x) * np.cos(0.5 * y)

    (g, net, V), = list(_patch_nets(H.sheet(m=6, n=9, blocks=((0, 6, 0, 9),), height=height)))
    u, v = tuple(net.umults), tuple(net.vmults)
    fine_only = np.round(net.poles / 1e-10) * 1e-10

    def solved(dense):
        NR._SYSTEMS.clear()
        assert (NR._central(u)[4] is not None, NR._central(v)[4] is not None) == (dense, dense)
        return NR.round_net(net, V[g], 1e-10, 1e-6)

    with_dense = solved(True)
    default = NR.DENSE_KNOTS
    monkeypatch.setattr(NR, "DENSE_KNOTS", 0)
    banded = solved(False)
    monkeypatch.setattr(NR, "DENSE_KNOTS", default)
    NR._SYSTEMS.clear()
    assert np.abs(with_dense.poles - banded.poles).max() <= 1e-10 * 1.01
    assert not np.array_equal(with_dense.poles, fine_only)      # coarse rounding did apply
    m, n = g.shape[0] - 1, g.shape[1] - 1
    uu, vv = np.meshgrid(np.arange(m + 1.0), np.arange(n + 1.0), indexing="ij")
    for r in (with_dense, banded):
        assert np.abs(evaluate_net(r, uu, vv) - V[g]).max() <= 0.87e-10 + 1e-13
    # above DENSE_KNOTS knots a sequence has no dense form: a big patch is solved banded
    (_, big, _), = list(_patch_nets(H.sheet(m=6, n=80, blocks=((0, 6, 0, 80),), height=height)))
    assert len(big.vmults) - 1 > NR.DENSE_KNOTS and NR._central(tuple(big.vmults))[4] is None
    NR._SYSTEMS.clear()


def test_knot_sequences_that_are_not_clamped_cubic_have_no_central_system():
    for mults in [(3, 3, 3), (4, 4, 4), (2, 2), (4,), (4, 0, 4)]:
        assert NR._central(mults) is None
    assert NR._central((4, 4)) is not None


def test_every_clamped_cubic_knot_pattern_has_a_safe_central_system():
    """All multiplicity patterns up to 7 knots (every local configuration a longer one is made of):
    none falls back, each system is tridiagonal and diagonally dominant by at least 1/6."""
    import itertools
    smallest = 1.0
    for k in range(2, 8):
        for inner in itertools.product((1, 2, 3), repeat=k - 1):
            sysm = NR._central((4,) + inner + (4,))
            assert sysm is not None, inner
            sub, diag, sup = sysm[3]
            smallest = min(smallest, float(np.min(diag - np.abs(sub) - np.abs(sup))))
    assert smallest >= 1 / 6 - 1e-12
