"""The re-packing's rectangle listing (core/improved/zonerects.py) against a listing of whole patches.

zonerects keeps only a rectangle's boundary and bit masks and makes the
patch (a Growing) of a rectangle only when asked.  Here every zone of the
greedy result is listed both ways: by zonerects, and by the plain rule on
whole patches (each rectangle a Growing, grown by growth.side_row and
growth.add_row on a copy of its parent, rows cached per side exactly as
side_row documents).  Both must find the same rectangles in the same order,
and every rectangle's patch, boundary and masks must be what its grid says.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import meshgen
from freecad.quadpatch.core.improved import growth, repack, zonerects
from freecad.quadpatch.core.improved.growth import BLOCKED, BOTTOM, LEFT, RIGHT, TOP
from freecad.quadpatch.core.model import Params
from freecad.quadpatch.core.quality import candidate_quads
from freecad.quadpatch.core.topology import build_topology, check_input

SETTINGS = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
CAP = 10 ** 6


def reference_listing(state, comp, bit):
    """{key: Growing}: the zone's rectangles grown as whole patches, newest first."""
    used, T0, T1, corners, rank = state.used, state.first, state.second, state.corners, state.ranks()
    rects, frontier = {}, []
    for t in comp:
        for r in sorted(rank[3 * t:3 * t + 3]):
            if r >= 0 and not used[T0[r]] and not used[T1[r]]:
                key = bit[T0[r]] | bit[T1[r]]
                if key not in rects:
                    rects[key] = p = growth.seed_patch(state, T0[r], T1[r], corners[4 * r:4 * r + 4], take=False)
                    frontier.append((p, key, [None] * 4))
    while frontier:
        p, pkey, rows = frontier.pop()
        for t in p.tris():
            used[t] = 1
        verts = set().union(*p.grid)
        sides = {(False, False): (TOP, RIGHT, BOTTOM, LEFT), (True, False): (RIGHT, LEFT),
                 (False, True): (TOP, BOTTOM), (True, True): ()}[tuple(p.periodic)]
        gots = [(s, g) for s in sides if rows[s] is not BLOCKED
                for g in [growth.side_row(state, p, s, verts, rows)] if g is not None]
        for t in p.tris():
            used[t] = 0
        for side, got in gots:
            key = pkey
            for c in got[2]:
                key |= bit[c[2]] | bit[c[3]]
            if key in rects:
                continue
            q = p.copy()
            growth.add_row(state, q, side, got[1], got[2], got[3])
            inherit = [None] * 4
            inherit[(side + 2) % 4] = rows[(side + 2) % 4]
            for s in ((side + 1) % 4, (side + 3) % 4):
                if rows[s] is BLOCKED:
                    inherit[s] = BLOCKED
            rects[key] = q
            frontier.append((q, key, inherit))
    return rects


def zones_of(v, t, zone_quads=repack.ZONE_PATCH_QUADS):
    """(state, zones): the greedy result with its small patches released, and
    each connected set of free triangles (by a plain breadth-first search)."""
    topo = build_topology(*check_input(v, t))
    cand = candidate_quads(topo, np.pi / 2, 5 * np.pi / 6, Params().phi_floor)
    state, grown = growth.grow_all(topo, cand)
    for p in grown:
        if p.quads <= zone_quads:
            for x in p.tris():
                state.used[x] = 0
    seen, zones = set(), []
    for t0 in range(len(state.used)):
        if state.used[t0] or t0 in seen:
            continue
        comp, todo = [], [t0]
        seen.add(t0)
        while todo:
            x = todo.pop(0)
            comp.append(x)
            for u in state.nbr[3 * x:3 * x + 3]:
                if u >= 0 and not state.used[u] and u not in seen:
                    seen.add(u)
                    todo.append(u)
        zones.append(comp)
    return state, zones


def check_listing(state, comp):
    bit = {x: 1 << i for i, x in enumerate(comp)}
    want = reference_listing(state, comp, bit)
    got = zonerects.zone_rectangles(state, comp, bit, CAP)
    assert list(got) == list(want)
    for key, rect in got.items():
        p, q = rect.growing(state), want[key]
        assert p.grid == q.grid and p.cells == q.cells and p.periodic == q.periodic and p.sides == q.sides
        assert sum(bit[x] for x in p.tris()) == key == rect.key
        g = p.grid
        assert list(rect.lines) == [[*g[0]], [row[-1] for row in g], [*g[-1]], [row[0] for row in g]]
        assert [list(s) for s in rect.sides] == p.sides
        assert tuple(rect.periodic) == tuple(p.periodic)
        assert all(not state.used[x] for x in p.tris())
    return len(got)


@SETTINGS
@given(m=st.integers(2, 12), n=st.integers(2, 12), d=st.sampled_from(meshgen.DIAGONALS), seed=st.integers(0, 999),
       noise=st.sampled_from([0.1, 0.3, 0.45]))
def test_listing_matches_whole_patches_on_noisy_grids(m, n, d, seed, noise):
    v, t = meshgen.grid(m, n, diagonals=d, seed=seed)
    state, zones = zones_of(meshgen.perturb(v, noise, seed=seed), t)
    before = bytes(state.used)
    for comp in zones:
        check_listing(state, comp)
    assert bytes(state.used) == before      # listing leaves every flag as it found it


@pytest.mark.parametrize("kind", ["cylinder", "torus"])
def test_listing_matches_whole_patches_on_closed_strips(kind):
    # Narrow tubes and tori: rows that close on themselves and rectangles that wrap.
    periodic = 0
    for m, n in ((3, 5), (3, 8), (4, 6), (5, 3)):
        v, t = getattr(meshgen, kind)(m, n, seed=m * n)
        state, zones = zones_of(v, t, zone_quads=10 ** 6)      # every patch released: one zone per part
        for comp in zones:
            if len(comp) <= 120:
                bit = {x: 1 << i for i, x in enumerate(comp)}
                check_listing(state, comp)
                periodic += sum(1 for r in zonerects.zone_rectangles(state, comp, bit, CAP).values()
                                if any(r.growing(state).periodic))
    assert periodic > 0


def test_listing_stops_at_the_cap():
    v, t = meshgen.grid(6, 6, seed=1)
    state, zones = zones_of(v, t, zone_quads=10 ** 6)
    comp = max(zones, key=len)
    bit = {x: 1 << i for i, x in enumerate(comp)}
    n = len(zonerects.zone_rectangles(state, comp, bit, CAP))
    assert n > 10
    assert zonerects.zone_rectangles(state, comp, bit, n - 1) is None
    assert len(zonerects.zone_rectangles(state, comp, bit, n)) == n


def test_a_given_patch_stands_for_itself():
    v, t = meshgen.grid(3, 3, seed=2)
    topo = build_topology(*check_input(v, t))
    state, grown = growth.grow_all(topo, candidate_quads(topo, np.pi / 2, 5 * np.pi / 6))
    rect = zonerects.ZoneRect.given(5, grown[0])
    assert rect.growing(state) is grown[0] and rect.key == 5
