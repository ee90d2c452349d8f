"""Exact re-packing of the small-patch zones the greedy growth leaves.

Greedy growth (growth.py) leaves its waste in narrow zones between the
big patches: 1x1 and 1xk patches and leftover triangles at the corners where
three or four big patches meet.  Growing them again in another order finds
nothing (tried: every local regrow order, seed look-ahead, LNS windows), but
the zones are small, so here each one is solved *exactly*: every rectangle
the zone holds is listed (growing from each of its quads by the same best-row
rule as growth.py; zonerects.py, which makes a patch only of the rectangles
picked) and a branch and bound picks the disjoint set of least cost, where a
patch costs 1 and a leftover triangle costs ``leftover_price``.
The greedy result is the first incumbent, so a zone only ever gets cheaper.
At prices above 1/2, augmenting paths through 1xk strips then take in
leftover triangles, and strips that meet end to end are joined (augment.py).

``price`` = 1 minimises CAD faces (patches + leftover triangles) and keeps
every 1x1 patch that cannot be bettered.  Below 1/2 a 1x1 patch is not worth
its face: the packer uses its two triangles elsewhere or leaves them.  The
default price (the ``leftover_price`` parameter's) gives the fewest patches,
with the coverage floor (floor.py) making up the coverage.

``improved_growing`` runs the growth, the re-packing and (above 1/2) the
augmenting paths on one :class:`~.state.GrowthState`.
"""
from __future__ import annotations

from typing import List

from ..parameters import BY_NAME
from ..quality import Candidates
from ..topology import Topology
from .augment import augment, merge_strips
from .growth import grow_all
from .state import GrowthState, Growing
from .zonerects import ZoneRect, zone_rectangles

# Price of one leftover triangle, in patches.  1 = fewest CAD faces; the
# default (between 1/4 and 1/2) drops 1x1 patches but keeps 1x2 ones, which
# gives the fewest patches.  Declared with the other parameters.
LEFTOVER_PRICE = BY_NAME["leftover_price"].default
# Patches of at most this many quads are released into zones.
ZONE_PATCH_QUADS = 4
# Zones of more triangles than this keep their greedy patches.
ZONE_TRIANGLES = 120
# Rectangles listed per zone, and branch-and-bound nodes per zone, before the
# search gives up and keeps the best packing found so far (never worse than
# the greedy one).  Counted, not timed, so the result is deterministic.
ZONE_RECTANGLES = 3000
ZONE_NODES = 2000


# ---------------------------------------------------------------------------- packing

class _BranchAndBound:
    """The search of :func:`best_packing`: a method, not a recursive closure,
    so that it leaves no reference cycle (decompose() runs with the
    collector paused)."""

    __slots__ = ("opts", "bound", "full", "best_val", "best_set", "node_cap", "nodes")

    def __init__(self, opts, bound, full, incumbent, node_cap):
        self.opts = opts            # opts[i]: (rect, value, index) of the rects whose lowest triangle is bit i, best first
        self.bound = bound          # bound[f]: the most that f free triangles can still gain
        self.full = full            # every triangle some rect covers
        self.best_val, self.best_set = incumbent[0], list(incumbent[1])
        self.node_cap = node_cap
        self.nodes = 0

    def search(self, covered, val, chosen):
        """Better packings than the best so far that extend chosen (covering covered, worth val)."""
        full, bound, opts = self.full, self.bound, self.opts
        while True:                 # the loop is the last branch: the lowest free triangle left over
            if self.nodes >= self.node_cap:
                return
            self.nodes += 1
            free = full & ~covered
            if not free:
                if val > self.best_val + 1e-9:
                    self.best_val, self.best_set = val, list(chosen)
                return
            if val + bound[free.bit_count()] <= self.best_val + 1e-9:
                return
            low = free & -free
            for r, v, k in opts[low.bit_length() - 1]:
                if not r & covered:
                    chosen.append(k)
                    self.search(covered | r, val + v, chosen)
                    chosen.pop()
            covered |= low


def best_packing(rects, values, incumbent, node_cap=ZONE_NODES):
    """Disjoint rectangles of greatest total value, by branch and bound.

    rects: bit masks over the zone's triangles; values: one per rect;
    incumbent: (value, list of rect indices) to beat.  Branches on the lowest
    uncovered triangle: one of the rects whose lowest triangle it is, or
    none.  Returns (value, chosen indices, nodes visited).
    """
    n = 0
    for r in rects:
        n = max(n, r.bit_length())
    by_low = [[] for _ in range(n)]
    for k, r in enumerate(rects):
        by_low[(r & -r).bit_length() - 1].append(k)
    for lst in by_low:
        lst.sort(key=lambda k: -values[k])
    opts = [[(rects[k], values[k], k) for k in lst] for lst in by_low]
    dens = max((values[k] / rects[k].bit_count() for k in range(len(rects))), default=0.0)
    big = max((r.bit_count() for r in rects), default=1)
    # every rect is worth at most dens per triangle and at most |R| - 1: with
    # f triangles free, at most bound[f] more can be gained
    bound = [min(dens * f, f - (f + big - 1) // big) for f in range(n + 1)]
    full = 0
    for r in rects:
        full |= r
    bb = _BranchAndBound(opts, bound, full, incumbent, node_cap)
    bb.search(0, 0.0, [])
    return bb.best_val, bb.best_set, bb.nodes


def _zone(state: GrowthState, t0: int, seen: bytearray) -> list:
    """The free triangles connected to t0 across edges (t0 first), marked in seen."""
    used, NB = state.used, state.nbr
    comp = [t0]
    seen[t0] = 1
    h = 0
    while h < len(comp):
        t = comp[h]
        h += 1
        for k in range(3):
            u = NB[3 * t + k]
            if u >= 0 and not used[u] and not seen[u]:
                seen[u] = 1
                comp.append(u)
    return comp


def _pack_zone(state: GrowthState, comp: list, orig: List[Growing], price: float, st: dict) -> List[Growing]:
    """The patches that replace orig, the released patches of the zone comp:
    the cheapest packing of the zone's rectangles, or orig's own patches
    worth their face where the zone is too big or its search capped.  st
    counts zones too big, capped and improved."""
    def worth(p):
        return price * 2 * p.quads > 1

    if len(comp) > ZONE_TRIANGLES:
        st["too_big"] += 1
        return [p for p in orig if worth(p)]
    if len(orig) == 1 and len(comp) == 2 * orig[0].quads:
        # a lone patch filling its zone: nothing to gain
        return [orig[0]] if worth(orig[0]) else []
    bit = {t: 1 << i for i, t in enumerate(comp)}

    def key_of(p):
        key = 0
        for t in p.tris():
            key |= bit[t]
        return key

    rects = zone_rectangles(state, comp, bit, ZONE_RECTANGLES)
    if rects is None:
        st["capped"] += 1
        return [p for p in orig if worth(p)]
    for p in orig:              # the greedy packing must be expressible
        key = key_of(p)
        if key not in rects:
            rects[key] = ZoneRect.given(key, p)
    keys = [k for k in rects if price * k.bit_count() > 1]
    values = [price * k.bit_count() - 1.0 for k in keys]
    index = {k: i for i, k in enumerate(keys)}
    inc = [index[key_of(p)] for p in orig if worth(p)]
    val, chosen, nodes = best_packing(keys, values, (sum(values[i] for i in inc), inc))
    if nodes >= ZONE_NODES:
        st["capped"] += 1
    if sorted(chosen) != sorted(inc):
        st["improved"] += 1
    return [rects[keys[i]].growing(state) for i in chosen]


def repack_zones(state: GrowthState, grown: List[Growing], price=LEFTOVER_PRICE,
                 zone_quads=ZONE_PATCH_QUADS, stats=None) -> List[Growing]:
    """Release every patch of at most zone_quads quads; in each connected
    region of free triangles, replace its patches by the cheapest packing.

    A patch whose triangles are worth more left over (price * triangles <= 1)
    is dissolved even where the zone is not searched, so the price means the
    same everywhere.  state.used is kept up to date.
    """
    used = state.used
    released = [i for i, p in enumerate(grown) if p.quads <= zone_quads]
    if not released:
        return grown
    owner = {}
    for i in released:
        for t in grown[i].tris():
            owner[t] = i
            used[t] = 0
    st = {"zones": 0, "improved": 0, "too_big": 0, "capped": 0}
    out = [p for p in grown if p.quads > zone_quads]
    seen = bytearray(len(used))
    for t0 in owner:                 # every zone holds a released patch
        if seen[t0]:
            continue
        comp = _zone(state, t0, seen)
        orig = [grown[i] for i in sorted({owner[t] for t in comp if t in owner})]
        st["zones"] += 1
        out.extend(_pack_zone(state, comp, orig, price, st))
    for p in out[len(grown) - len(released):]:
        for t in p.tris():
            used[t] = 1
    if stats is not None:
        stats.update(st)
    return out


def improved_growing(topo: Topology, cand: Candidates, price: float = LEFTOVER_PRICE,
                     zone_quads: int = ZONE_PATCH_QUADS):
    """(state, patches as Growing): greedy rows (growth.py), then each
    small-patch zone packed exactly, then (at prices above 1/2) augmenting
    paths and strip joins.  zone_quads = 0 stops after the greedy rows."""
    state, grown = grow_all(topo, cand)
    if zone_quads >= 1:
        grown = repack_zones(state, grown, price, zone_quads)
        if price * 2 > 1:
            # Leftover triangles covered through strips (paths may end in new
            # 1x1 patches), then strips joined end to end.  Below 1/2, with no
            # new patches allowed, this found 18 triangles on the bunny and
            # nothing elsewhere, for a tenth of the time on small meshes --
            # time the coverage floor (floor.py) makes better use of.
            grown = merge_strips(state, augment(state, grown, allow_new=True))
    return state, grown
