"""The improved method on long strips and scan-like meshes, and the deques it grows patches in.

A long strip is one patch grown one cell at a time at both ends; the growth
turns a patch's lists into deques where it grows at the front
(growth.add_row's cheap_front), so that a cell added before the first costs
O(1), not O(length).  These tests check what that must not change: the
decompositions (valid from first principles, with the patch counts the
list-based growth gave) and the Growing's content on its way through deques
and back to lists.  No timings here: those are in benchmarks/strips.py.
"""
from collections import deque

import pytest

import meshgen
from invariants import check_decomposition
from freecad.quadpatch.core.improved import growth
from freecad.quadpatch.core.improved.state import GrowthState, Growing
from freecad.quadpatch.core.pipeline import decompose
from freecad.quadpatch.core.quality import candidate_quads
from freecad.quadpatch.core.topology import build_topology, check_input


@pytest.mark.parametrize("rows, cols, seed", [(1, 5000, 0), (5000, 1, 0), (3, 3000, 4)])
def test_long_strip_is_one_patch(rows, cols, seed):
    """A planar unit strip is one rows x cols patch, whichever end growth started from."""
    v, t = meshgen.grid(rows, cols, seed=seed)
    dec = decompose(v, t, method="improved")
    check_decomposition(v, t, dec)
    assert dec.stats["patches"] == 1
    assert dec.stats["leftover_triangles"] == 0
    assert sorted(dec.patches[0].shape) == sorted((rows, cols))


@pytest.mark.parametrize("around, along", [(8, 2000), (2000, 8)])
def test_long_tube_is_one_periodic_patch(around, along):
    """A long (or wide) open tube is one patch, periodic around it: the wrap
    test must see a row equal to the far one even when the grid is held in
    deques."""
    v, t = meshgen.cylinder(around, along)
    dec = decompose(v, t, method="improved")
    check_decomposition(v, t, dec)
    assert dec.stats["patches"] == 1 and dec.stats["periodic_patches"] == 1
    assert dec.stats["leftover_triangles"] == 0


def test_noisy_grid_scan_keeps_its_decomposition():
    """A noisy 20,000-triangle grid (many small patches and zones): valid, and
    the patch and leftover counts the list-based growth gave (576 and 962)."""
    v, t = meshgen.big_grid(20000)
    v = meshgen.perturb(v, 0.3, seed=1)
    dec = decompose(v, t, method="improved")
    check_decomposition(v, t, dec)
    assert (dec.stats["patches"], dec.stats["leftover_triangles"]) == (576, 962)


def _state(rows, cols):
    v, t = meshgen.grid(rows, cols, diagonals="same")
    vv, tt = check_input(v, t)
    topo = build_topology(vv, tt)
    return GrowthState.of(topo, candidate_quads(topo, 1.0, 2.5))


def _content(p: Growing):
    return ([list(r) for r in p.grid], [list(r) for r in p.cells], list(p.periodic), [list(s) for s in p.sides])


@pytest.mark.parametrize("side", [growth.TOP, growth.RIGHT, growth.BOTTOM, growth.LEFT])
def test_rows_added_cheaply_at_the_front_match_lists(side):
    """add_row with cheap_front gives the patch add_row gives in lists; what
    got an item at its front is a deque (so that the next such insertion is
    O(1)), and hold_in_lists brings back plain lists with the same content."""
    state = _state(5, 5)
    seeds = [r for r in range(len(state.first)) if sorted((state.first[r], state.second[r])) == [24, 25]]
    r = seeds[0]                  # the middle quad of the 5 x 5 grid
    plain = growth.seed_patch(state, state.first[r], state.second[r], state.corners[4 * r:4 * r + 4])
    verts = set().union(*plain.grid)
    got = growth.side_row(state, plain, side, verts, [None] * 4)
    assert got is not None
    _, w, chosen, wraps = got
    cheap = plain.copy()
    growth.add_row(state, plain, side, w, chosen, wraps)
    growth.add_row(state, cheap, side, w, chosen, wraps, cheap_front=True)
    assert _content(cheap) == _content(plain)
    assert type(plain.grid) is list and all(type(row) is list for row in plain.grid)
    if side == growth.TOP:
        assert type(cheap.grid) is deque and type(cheap.cells) is deque
        assert type(cheap.sides[growth.LEFT]) is deque and type(cheap.sides[growth.RIGHT]) is deque
    if side == growth.LEFT:
        assert all(type(row) is deque for row in cheap.grid) and all(type(row) is deque for row in cheap.cells)
        assert type(cheap.sides[growth.TOP]) is deque and type(cheap.sides[growth.BOTTOM]) is deque
    cheap.hold_in_lists()
    assert type(cheap.grid) is list and all(type(row) is list for row in cheap.grid)
    assert type(cheap.cells) is list and all(type(row) is list for row in cheap.cells)
    assert all(type(s) is list for s in cheap.sides)
    assert _content(cheap) == _content(plain)


def test_grown_patches_are_in_lists():
    """grow_all hands the later stages (which copy with list.copy) plain lists."""
    v, t = meshgen.grid(6, 40, seed=2)
    vv, tt = check_input(v, t)
    topo = build_topology(vv, tt)
    _, grown = growth.grow_all(topo, candidate_quads(topo, 1.0, 2.5))
    for p in grown:
        assert type(p.grid) is list and all(type(row) is list for row in p.grid)
        assert type(p.cells) is list and all(type(row) is list for row in p.cells)
        assert all(type(s) is list for s in p.sides)

