"""Every rectangle of a re-packing zone, listed without building patches.

The re-packing (repack.py) lists every rectangle a zone of free triangles
holds: grown from each of the zone's candidate quads by the best row on
each side (growth.best_row), again and again, each distinct triangle set
once.  A zone holds a few hundred rectangles, most of which the branch and
bound never picks, so a rectangle here is only what its growth needs: its
boundary (the vertices along each side and the (triangle, local edge)
inside it per side edge), its triangles as a bit mask, its vertices as a
bit mask, and the rows already found across its sides.  The patch itself
(a :class:`~.state.Growing`) is made only for the rectangles a packing
picks, by replaying the rows that grew it (:meth:`ZoneRect.growing`), so it
is exactly the patch a listing of whole patches would have held.
"""
from __future__ import annotations

from .growth import BLOCKED, BOTTOM, LEFT, RIGHT, TOP, add_row, best_cell, best_row, end_edge, seed_patch
from .state import GrowthState

# The sides a rectangle can still grow on, by (periodic along rows, along columns).
GROWING_SIDES = {(False, False): (TOP, RIGHT, BOTTOM, LEFT), (True, False): (RIGHT, LEFT),
                 (False, True): (TOP, BOTTOM), (True, True): ()}


class ZoneRect:
    """One rectangle of a zone.

    key: bit mask of its triangles over the zone (bit i = the zone's i-th
    triangle); vmask: bit mask of its grid vertices (the zone's vertex
    bits); tris: its triangles; lines[s]: the grid vertices along side s
    (TOP, RIGHT, BOTTOM, LEFT; top and bottom left to right, left and right
    top to bottom); sides[s]: (triangle, local edge) inside it per edge of
    side s, in the same order; periodic: (along rows, along columns); rows:
    the row cache of growth.side_row, one entry per side.  parent, side,
    row and wraps: the rectangle it grew from and the row it took (None for
    a seed or a patch given whole, whose Growing is held from the start).
    """

    __slots__ = ("key", "vmask", "tris", "lines", "sides", "periodic", "rows", "parent", "side", "row", "wraps",
                 "patch")

    def __init__(self, key, vmask, tris, lines, sides, periodic, rows, parent=None, side=None, row=None,
                 wraps=False, patch=None):
        self.key, self.vmask, self.tris = key, vmask, tris
        self.lines, self.sides, self.periodic, self.rows = lines, sides, periodic, rows
        self.parent, self.side, self.row, self.wraps = parent, side, row, wraps
        self.patch = patch

    @classmethod
    def given(cls, key, patch):
        """A rectangle standing for a whole patch (a released greedy one): never grown further."""
        return cls(key, 0, (), None, None, None, None, patch=patch)

    def growing(self, state: GrowthState):
        """The rectangle as a Growing: its parent's, copied, with its row added (growth.add_row)."""
        if self.patch is None:
            chain = []
            rect = self
            while rect.patch is None:
                chain.append(rect)
                rect = rect.parent
            for rect_up in reversed(chain):
                q = rect.patch.copy()
                add_row(state, q, rect_up.side, rect_up.row[0], rect_up.row[1], rect_up.wraps)
                rect_up.patch = q
                rect = rect_up
        return self.patch


def _seed(state: GrowthState, a, b, r, key, vbit):
    """The 1x1 rectangle of candidate r (triangles a, b), its triangles left free."""
    p = seed_patch(state, a, b, state.corners[4 * r:4 * r + 4], take=False)
    (x, y), (z, w) = p.grid
    lines = ([x, y], [y, w], [z, w], [x, z])
    return ZoneRect(key, vbit[x] | vbit[y] | vbit[z] | vbit[w], (a, b), lines, p.sides, (False, False),
                    [None] * 4, patch=p)


def _rows(state: GrowthState, rect: ZoneRect, vbit):
    """(side, row, wraps, vertex mask of the row's new vertices) per side the
    rectangle can grow on: growth.side_row's rule and row cache (rect.rows),
    with the vertex set as a bit mask.  rect's triangles are free on entry
    and on return."""
    used = state.used
    tris = rect.tris
    for t in tris:
        used[t] = 1
    lines, sides, rows, vmask = rect.lines, rect.sides, rect.rows, rect.vmask
    per0, per1 = rect.periodic
    out = []
    for side in GROWING_SIDES[per0, per1]:
        got = rows[side]
        if got is BLOCKED:
            continue
        across = side == TOP or side == BOTTOM
        closed = per1 if across else per0
        if got is not None:
            for c in got[1]:
                if used[c[2]] or used[c[3]]:
                    got = None
                    break
        if got is None:
            tks = sides[side]
            if len(tks) == 1:       # growth.best_row's one-cell case
                got = best_cell(state, tks[0], lines[side][0], closed)
            else:
                got = best_row(state, tks, lines[side], closed)
            if not got:
                if got is None:
                    rows[side] = BLOCKED
                continue
            rows[side] = got
        w = got[0]
        if across:
            far = lines[BOTTOM] if side == TOP else lines[TOP]
            wraps = len(lines[LEFT]) >= 3 and w[0] == far[0] and w == far
        else:
            far = lines[RIGHT] if side == LEFT else lines[LEFT]
            wraps = len(lines[TOP]) >= 3 and w[0] == far[0] and w == far
        mask = 0
        if not wraps:
            for x in (w[:-1] if closed else w):
                bx = vbit[x]
                if mask & bx:
                    break
                mask |= bx
            else:
                if not mask & vmask:
                    out.append((side, got, False, mask))
            continue
        out.append((side, got, True, 0))
    for t in tris:
        used[t] = 0
    return out


def _child(state: GrowthState, rect: ZoneRect, side, got, wraps, mask, key):
    """rect grown by the row got across side (growth.add_row on the boundary only)."""
    T = state.tri
    w, chosen = got[0], got[1]
    far = []
    tris = list(rect.tris)
    for c in chosen:
        t2 = c[3]
        tris.append(c[2])
        tris.append(t2)
        b = 3 * t2
        x = T[b]
        if x != c[0] and x != c[1]:
            far.append((t2, 1))
        else:
            x = T[b + 1]
            far.append((t2, 2) if x != c[0] and x != c[1] else (t2, 0))
    lines, sides = list(rect.lines), list(rect.sides)
    line = lines[side]
    first = end_edge(T, chosen[0], line[0], w[0])
    last = end_edge(T, chosen[-1], line[-1], w[-1])
    lines[side] = w
    sides[side] = far
    if side == TOP or side == LEFT:      # the new row goes before the first
        a, b = (LEFT, RIGHT) if side == TOP else (TOP, BOTTOM)
        lines[a] = [w[0]] + lines[a]
        lines[b] = [w[-1]] + lines[b]
        sides[a] = [first] + sides[a]
        sides[b] = [last] + sides[b]
    else:
        a, b = (LEFT, RIGHT) if side == BOTTOM else (TOP, BOTTOM)
        lines[a] = lines[a] + [w[0]]
        lines[b] = lines[b] + [w[-1]]
        sides[a] = sides[a] + [first]
        sides[b] = sides[b] + [last]
    periodic = rect.periodic
    if wraps:
        periodic = (True, periodic[1]) if side == TOP or side == BOTTOM else (periodic[0], True)
    rows = rect.rows
    inherit = [None] * 4
    opposite = (side + 2) % 4
    inherit[opposite] = rows[opposite]
    # A side where no row fits still has none with one more edge and more
    # triangles used (its failing cells, or run of cells, are still there).
    if rows[(side + 1) % 4] is BLOCKED:
        inherit[(side + 1) % 4] = BLOCKED
    if rows[(side + 3) % 4] is BLOCKED:
        inherit[(side + 3) % 4] = BLOCKED
    return ZoneRect(key, rect.vmask | mask, tris, lines, sides, periodic, inherit, rect, side, got, wraps)


def zone_rectangles(state: GrowthState, comp: list, bit: dict, cap: int):
    """{key: ZoneRect} of every rectangle of free triangles in the zone comp,
    keyed by its triangles' bits (bit: triangle -> its bit), in the order
    found: seeded on each of the zone's candidate quads (a triangle's best
    first), then grown by best rows, the newest rectangle first.  None when
    there are more than cap."""
    used, T = state.used, state.tri
    T0, T1 = state.first, state.second
    RANK = state.ranks()
    vbit = {}
    for t in comp:
        b = 3 * t
        for x in (T[b], T[b + 1], T[b + 2]):
            if x not in vbit:
                vbit[x] = 1 << len(vbit)
    rects = {}
    frontier = []
    for t in comp:
        for r in sorted((RANK[3 * t], RANK[3 * t + 1], RANK[3 * t + 2])):   # the triangle's candidates, best first
            if r < 0:
                continue
            a, b = T0[r], T1[r]         # a candidate of t's: t is a or b
            if not used[a] and not used[b]:
                key = bit[a] | bit[b]
                if key not in rects:
                    rects[key] = rect = _seed(state, a, b, r, key, vbit)
                    frontier.append(rect)
    while frontier:
        rect = frontier.pop()
        pkey = rect.key
        grown = []
        for side, got, wraps, mask in _rows(state, rect, vbit):
            key = pkey
            for c in got[1]:
                key |= bit[c[2]] | bit[c[3]]
            if key not in rects:
                grown.append(_child(state, rect, side, got, wraps, mask, key))
        for child in grown:
            if child.key not in rects:
                rects[child.key] = child
                frontier.append(child)
                if len(rects) > cap:
                    return None
    return rects
