"""Augmenting paths through strips and strip joins (core/improved/augment.py).

Hand-made meshes where the answer is known, checked from first principles
(tests/invariants.py) and against the candidate quads: every cell the
augmentation makes must be a candidate quad (Q <= q_max), every patch a grid.
"""
import math

import numpy as np
import pytest

import meshgen
from invariants import check_decomposition
from freecad.quadpatch.core.improved import augment as A
from freecad.quadpatch.core.improved.growth import grow_all, to_patches
from freecad.quadpatch.core.improved.state import GrowthState
from freecad.quadpatch.core.pipeline import _result, make_params
from freecad.quadpatch.core.quality import candidate_quads
from freecad.quadpatch.core.topology import build_topology, check_input

Q_MAX, PHI_MIN = math.pi / 2, 5 * math.pi / 6


def slash_row(ncells, drop_first_upper=True, drop_last_upper=False):
    """One row of unit squares, each split by the diagonal (j,0)-(j+1,1).

    Returns (vertices, triangles, U, L): U[j] / L[j] are the indices of the
    upper / lower triangle of cell j (None where dropped).  Triangles are
    listed L0, U0, L1, U1, ... (dropped ones left out).
    """
    V = [(j, 0.0, 0.0) for j in range(ncells + 1)] + [(j, 1.0, 0.0) for j in range(ncells + 1)]
    bot = lambda j: j
    top = lambda j: ncells + 1 + j
    T, U, L = [], [None] * ncells, [None] * ncells
    for j in range(ncells):
        L[j] = len(T)
        T.append((bot(j), bot(j + 1), top(j + 1)))
        if (j == 0 and drop_first_upper) or (j == ncells - 1 and drop_last_upper):
            continue
        U[j] = len(T)
        T.append((bot(j), top(j + 1), top(j)))
    return np.array(V, float), np.array(T), U, L


def prepare(V, T, q_max=Q_MAX):
    v, t = check_input(V, T)
    topo = build_topology(v, t)
    cand = candidate_quads(topo, q_max, PHI_MIN)
    g = GrowthState.of(topo, cand)
    return v, t, topo, cand, g


def take(g, strip):
    for row in strip.cells:
        for c in row:
            g.used[c[0]] = g.used[c[1]] = 1


def check(v, t, topo, cand, grown, q_max=Q_MAX):
    """Invariants, plus: every cell is a candidate quad; returns the decomposition."""
    patches = to_patches(grown, topo.rep)
    dec = _result(v, t, make_params(q_max=q_max, phi_min=PHI_MIN), topo, cand, patches, {}, {})
    check_decomposition(v, t, dec)
    pairs = {frozenset(p) for p in cand.t.tolist()}
    for p in dec.patches:
        tr = p.triangles.tolist()
        for i in range(0, len(tr), 2):
            assert frozenset((tr[i], tr[i + 1])) in pairs, "a cell that is not a candidate quad"
    return dec


def test_strip_sequence_round_trip():
    V, T, U, L = slash_row(4, drop_first_upper=False)
    v, t, topo, cand, g = prepare(V, T)
    seq = [L[0], U[0], L[1], U[1], L[2], U[2], L[3], U[3]]
    # square cells pair (L_j, U_j); the sequence must zigzag L0 U0 L1 ... or its reverse
    fwd = [U[0], L[0], U[1], L[1], U[2], L[2], U[3], L[3]]
    p = A.strip_from_sequence(g, fwd)
    assert p is not None and len(p.cells) == 1 and len(p.cells[0]) == 4
    s = A.strip_sequence(p, g.nbr)
    assert s in (fwd, fwd[::-1])
    again = A.strip_from_sequence(g, s)
    assert again is not None
    assert sorted(map(frozenset, again.cells[0])) == sorted(map(frozenset, p.cells[0]))
    assert A.strip_from_sequence(g, seq[::-1]) is None   # L3 and U2 share no edge: no zigzag
    grid = np.array(p.grid)
    assert grid.shape == (2, 5) and len(set(grid.ravel().tolist())) == 10


def test_strip_from_sequence_refuses_bad_sequences():
    V, T, U, L = slash_row(4, drop_first_upper=False)
    v, t, topo, cand, g = prepare(V, T)
    assert A.strip_from_sequence(g, [U[0], L[1]]) is None                 # not adjacent
    assert A.strip_from_sequence(g, [U[0], L[0], U[0], L[0]]) is None     # a triangle twice
    assert A.strip_from_sequence(g, [U[0], L[0], U[1]]) is None           # odd
    # with a q_max refusing the 45-degree parallelograms, the shifted pairing is no strip
    v, t, topo, cand, g = prepare(V, T, q_max=0.1)
    assert A.strip_from_sequence(g, [L[0], U[1], L[1], U[2]]) is None
    v, t, topo, cand, g = prepare(V, T)
    assert A.strip_from_sequence(g, [L[0], U[1], L[1], U[2]]) is not None


def test_shift_then_extend_covers_both_isolated_triangles():
    # L0 isolated (U0 missing); strip on cells 1..2 paired squarely; then the whole of cell 3
    # would be free (L3, U3) and the strip could simply be extended by it, so L3 is dropped:
    # U3 is left alone.  The slash parallelograms reach it instead: L0 + U1, L1 + U2 frees L2,
    # and (L2, U3) is the parallelogram across x = 3: the strip grows to 1x3 and covers
    # everything.
    V, T, U, L = slash_row(4, drop_first_upper=True)
    # drop L3 so that the square cell 3 cannot simply be appended
    keep = [i for i in range(len(T)) if i != L[3]]
    remap = {old: new for new, old in enumerate(keep)}
    T = T[keep]
    U = [remap.get(x) if x is not None else None for x in U]
    L = [remap.get(x) if x is not None and x in remap else None for x in L]
    v, t, topo, cand, g = prepare(V, T)
    strip = A.strip_from_sequence(g, [U[1], L[1], U[2], L[2]])
    assert strip is not None
    take(g, strip)
    grown = [strip]
    before = check(v, t, topo, cand, grown)
    assert sorted(before.leftover_triangles.tolist()) == sorted([L[0], U[3]])
    # nothing pairs directly: L0's and U3's only candidate partners are in the strip
    nb = topo.nbr
    assert not any(x in (L[0], U[3]) for x in nb[L[0]].tolist() + nb[U[3]].tolist())
    st = {}
    out = A.augment(g, grown, stats=st)
    after = check(v, t, topo, cand, out)
    assert after.stats["leftover_triangles"] == 0
    assert after.stats["patches"] == 1
    assert st["extended"] == 1 and st["shifts"] == 1 and st["new_1x1"] == 0
    assert after.patches[0].shape in ((1, 3), (3, 1))


def test_a_freed_pair_extends_the_strip_and_an_unreachable_triangle_stays():
    # L0 isolated (U0 dropped), a strip on cell 1, cell 2 free: L0 + U1 shift the strip,
    # which frees L1; (L1, U2) is laid as one more cell; L2 has no free partner left.
    V, T, U, L = slash_row(3, drop_first_upper=True)
    v, t, topo, cand, g = prepare(V, T)
    strip = A.strip_from_sequence(g, [U[1], L[1]])
    take(g, strip)
    st = {}
    out = A.augment(g, [strip], allow_new=True, stats=st)
    dec = check(v, t, topo, cand, out)
    assert dec.stats["patches"] == 1
    assert dec.stats["leftover_triangles"] == 1
    assert st["extended"] == 1 and st["new_1x1"] == 0


@pytest.mark.parametrize("allow_new", [False, True])
def test_a_free_pair_no_strip_can_take_becomes_a_1x1_only_when_allowed(allow_new):
    V, T, U, L = slash_row(1, drop_first_upper=False)
    v, t, topo, cand, g = prepare(V, T)
    st = {}
    out = A.augment(g, [], allow_new=allow_new, stats=st)
    dec = check(v, t, topo, cand, out)
    assert st["new_1x1"] == int(allow_new)
    assert dec.stats["patches"] == int(allow_new)
    assert dec.stats["leftover_triangles"] == (0 if allow_new else 2)


def test_merge_joins_strips_end_to_end():
    V, T, U, L = slash_row(4, drop_first_upper=False)
    v, t, topo, cand, g = prepare(V, T)
    a = A.strip_from_sequence(g, [U[0], L[0], U[1], L[1]])
    b = A.strip_from_sequence(g, [U[2], L[2], U[3], L[3]])
    take(g, a)
    take(g, b)
    st = {}
    out = A.merge_strips(g, [a, b], stats=st)
    dec = check(v, t, topo, cand, out)
    assert st["joins"] == 1
    assert dec.stats["patches"] == 1 and dec.stats["leftover_triangles"] == 0
    assert dec.patches[0].shape in ((1, 4), (4, 1))


def test_augmenting_paths_on_fandisks_greedy_patches_cover_more_without_a_new_patch():
    """A real mesh where a path shifts a strip: two more triangles covered, no patch added."""
    from freecad.quadpatch.core.model import Params
    v0, t0 = meshgen.fandisk()
    v, t = check_input(v0, t0)
    topo = build_topology(v, t)
    p = Params()
    cand = candidate_quads(topo, p.q_max, p.phi_min, p.phi_floor)
    g, grown = grow_all(topo, cand)
    n_before = len(grown)
    free_before = sum(1 for x in g.used if not x)
    st = {}
    out = A.augment(g, list(grown), stats=st)
    dec = check(v, t, topo, cand, out, q_max=p.q_max)
    assert st["extended"] >= 1 and st["shifts"] >= 1
    assert dec.stats["patches"] == n_before
    assert dec.stats["leftover_triangles"] == free_before - 2 * st["extended"]
