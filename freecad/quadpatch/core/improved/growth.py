"""Direct decomposition: rectangles grown on the triangle mesh itself.

The paper fixes the triangle pairing first (areas) and only then looks for
grids in the quad mesh it happened to make; every irregular quad vertex that
pairing created splits a polygon.  Here (the paper's own "future work") a
patch starts from the best free quad and grows one whole row or column at a
time, and the pairing of each new row is *chosen* for the grid: the triangle
across each edge of the side can pair with either of its two other
neighbours, and a two-state dynamic programme along the side picks the
consistent choice of least total Q.  A row that would reuse a vertex of the
patch, take a used triangle, or hold a quad with Q > q_max is refused; a row
whose far side is the patch's opposite side closes the patch into a tube (or,
both ways, a torus).

Small patches grow on the side whose new row has the best mean Q; big ones
take their sides in turn, so that growth costs O(cells), not O(cells x
perimeter).  A patch grows at both ends, and what grows at its front (a row
before the first, a column before the first) goes into deques rather than
lists (add_row's cheap_front), or a long patch would cost O(cells x length).
"""
from __future__ import annotations

from collections import deque
from operator import itemgetter
from typing import List

import numpy as np

from ..model import Patch
from ..quality import Candidates
from ..topology import Topology
from .state import INF, GrowthState, Growing

# Above this many grid rows + columns, sides are taken in turn.
ROUND_ROBIN_ABOVE = 48
TOP, RIGHT, BOTTOM, LEFT = range(4)
# Row-cache marker: no row can be laid across this side (see side_row).
BLOCKED = ()
_FIRST, _LAST = itemgetter(0), itemgetter(-1)


def end_edge(tri, c, u, wv):
    """(triangle, local edge) of the new side edge u - wv of cell c: it lies in
    c's first triangle if wv is that triangle's apex, else in its second."""
    t = c[2]
    b = 3 * t
    x0, x1 = tri[b], tri[b + 1]
    if wv != x0 and wv != x1 and wv != tri[b + 2]:
        t = c[3]
        b = 3 * t
        x0, x1 = tri[b], tri[b + 1]
    # edge_index(tri, t, u, wv), inline
    if x0 != u and x0 != wv:
        return t, 1
    if x1 != u and x1 != wv:
        return t, 2
    return t, 0


# ------------------------------------------------------------------ one row
def best_row(state: GrowthState, tks, line, closed):
    """Best new row across a side; None when no row can be laid (nor
    can one once more triangles are used), False when the best row
    cannot be used (it would not close, or holds a triangle twice).

    tks: (triangle, local edge) inside the patch per side edge; line: the
    side's vertices.  Returns (w, chosen, total Q) where w are the new
    vertices (one per side vertex) and chosen holds per new cell
    (w_left, w_right, t, t2, q).
    """
    NB, used = state.nbr, state.used
    k = len(tks)
    if k == 1:
        return best_cell(state, tks[0], line[0], closed)
    across = []
    for ti, ki in tks:                  # cheap test first: the row's first triangles are free
        t = NB[3 * ti + ki]
        if t < 0 or used[t]:
            return None
        across.append(t)
    # Two-state DP along the side: neighbouring cells share a new vertex.
    # Per cell, option A pairs t across the edge after the side edge, B
    # across the edge before it (either may be missing: None, cost INF);
    # ties go to A, and to the earlier predecessor, as everywhere.  An
    # option is (w_left, w_right, t, t2, q); cost_a / cost_b are the least
    # totals of a consistent row so far ending in option A / B of the
    # previous cell (prev_a / prev_b), back_a / back_b which of those the
    # current option A / B follows (0 = A, 1 = B, -1 = neither).
    opts = []
    backs = [None]
    prev_a = prev_b = None
    cost_a = cost_b = INF
    cells = zip(tks, across, line)
    T, Q, OPP = state.tri, state.quality, state.opposite
    for (ti, _), t, u in cells:
        b = 3 * t
        e = 0 if NB[b] == ti else (1 if NB[b + 1] == ti else 2)
        x = T[b + (e + 2) % 3]
        fwd = T[b + e] == u             # edge e runs u -> v inside t
        opt_a = opt_b = None
        e1 = b + (e + 1) % 3            # (v, x) if fwd else (u, x)
        q = Q[e1]
        if q < INF:
            t2 = NB[e1]
            if not used[t2]:
                opt_a = (x, OPP[e1], t, t2, q) if fwd else (OPP[e1], x, t, t2, q)
        e2 = b + (e + 2) % 3            # (x, u) if fwd else (x, v)
        q = Q[e2]
        if q < INF:
            t2 = NB[e2]
            if not used[t2]:
                opt_b = (OPP[e2], x, t, t2, q) if fwd else (x, OPP[e2], t, t2, q)
        if opt_a is None:
            if opt_b is None:
                return None
        if prev_a is None and prev_b is None:   # the first cell
            new_a = INF if opt_a is None else opt_a[4]
            new_b = INF if opt_b is None else opt_b[4]
        else:
            back_a = back_b = -1
            new_a = new_b = INF
            # The same test for opt_a and opt_b, written out twice: as a local
            # function it made the whole growth 1-5 % slower on the cow, fandisk
            # and bunny, and the cow's time budget is the tightest.
            if opt_a is not None:
                w0, t2 = opt_a[0], opt_a[3]
                best = INF
                if cost_a < best and prev_a[1] == w0 and prev_a[3] != t and prev_a[2] != t2 and prev_a[3] != t2:
                    best = cost_a
                    back_a = 0
                if cost_b < best and prev_b[1] == w0 and prev_b[3] != t and prev_b[2] != t2 and prev_b[3] != t2:
                    best = cost_b
                    back_a = 1
                new_a = best + opt_a[4]
            if opt_b is not None:
                w0, t2 = opt_b[0], opt_b[3]
                best = INF
                if cost_a < best and prev_a[1] == w0 and prev_a[3] != t and prev_a[2] != t2 and prev_a[3] != t2:
                    best = cost_a
                    back_b = 0
                if cost_b < best and prev_b[1] == w0 and prev_b[3] != t and prev_b[2] != t2 and prev_b[3] != t2:
                    best = cost_b
                    back_b = 1
                new_b = best + opt_b[4]
            if back_a < 0 and back_b < 0:
                return None             # no consistent row: every cost is INF from here on
            backs.append((back_a, back_b))
        opts.append((opt_a, opt_b))
        prev_a, prev_b, cost_a, cost_b = opt_a, opt_b, new_a, new_b
    return _traced_row(opts, backs, cost_a, cost_b, closed)


def _traced_row(opts, backs, cost_a, cost_b, closed):
    """best_row's result from its DP tables: the cheaper final option traced
    back through ``backs``; None, False or (w, chosen, total) as there."""
    s = 0 if cost_a <= cost_b else 1
    total = cost_a if s == 0 else cost_b
    if total == INF:
        return None
    k = len(opts)
    chosen = [None] * k
    for i in range(k - 1, -1, -1):
        chosen[i] = opts[i][s]
        if i:
            s = backs[i][s]
    w = [chosen[0][0]] + [c[1] for c in chosen]
    if closed and w[0] != w[-1]:
        return False
    tris = [c[2] for c in chosen] + [c[3] for c in chosen]
    if len(set(tris)) != len(tris):
        return False
    return w, chosen, total


def best_cell(state: GrowthState, tk, u, closed):
    """best_row() for a one-edge side: the better of the (at most) two cells."""
    T, NB, Q, OPP, used = state.tri, state.nbr, state.quality, state.opposite, state.used
    ti, ki = tk
    t = NB[3 * ti + ki]
    if t < 0 or used[t]:
        return None
    b = 3 * t
    e = 0 if NB[b] == ti else (1 if NB[b + 1] == ti else 2)
    x = T[b + (e + 2) % 3]
    fwd = T[b + e] == u
    best = None
    e1 = b + (e + 1) % 3
    q = Q[e1]
    if q < INF:
        t2 = NB[e1]
        if not used[t2]:
            y = OPP[e1]
            best = (x, y, t, t2, q) if fwd else (y, x, t, t2, q)
    e2 = b + (e + 2) % 3
    q2 = Q[e2]
    if q2 < INF and (best is None or q2 < best[4]):
        t2 = NB[e2]
        if not used[t2]:
            y = OPP[e2]
            best = (y, x, t, t2, q2) if fwd else (x, y, t, t2, q2)
    if best is None:
        return None
    w = [best[0], best[1]]
    if closed and w[0] != w[1]:
        return False
    return w, [best], best[4]


def side_row(state: GrowthState, p: Growing, side, verts, cache):
    """(mean Q, w, chosen, wraps) for a new row across side, or None.

    cache[side] keeps the last row computed for an unchanged side; it is
    reused while all its triangles are still free.  BLOCKED there means
    that no row can be laid across the side (best_row() gave None), which
    stays true while the side is unchanged.
    """
    got = cache[side]
    if got is BLOCKED:
        return None
    closed = p.periodic[1] if side == TOP or side == BOTTOM else p.periodic[0]
    g = p.grid
    if got is not None:
        used = state.used
        for c in got[1]:
            if used[c[2]] or used[c[3]]:
                got = None
                break
    if got is None:
        tks = p.sides[side]
        if len(tks) == 1:               # best_row's own shortcut, without making the line
            u = g[-1][0] if side == BOTTOM else (g[0][-1] if side == RIGHT else g[0][0])
            got = best_cell(state, tks[0], u, closed)
        else:
            if side == TOP:
                line = g[0]
            elif side == BOTTOM:
                line = g[-1]
            elif side == LEFT:
                line = list(map(_FIRST, g))
            else:
                line = list(map(_LAST, g))
            got = best_row(state, tks, line, closed)
        if not got:
            if got is None:
                cache[side] = BLOCKED
            return None
        cache[side] = got
    w, chosen, total = got
    core = w[:-1] if closed else w
    if side == TOP or side == BOTTOM:
        far = g[-1] if side == TOP else g[0]    # a list, or a deque (which never equals a list)
        wraps = len(g) >= 3 and w[0] == far[0] and w == list(far)
    else:
        col = len(g[0]) - 1 if side == LEFT else 0
        wraps = len(g[0]) >= 3 and w[0] == g[0][col] and w == [row[col] for row in g]
    if not wraps and (len(set(core)) != len(core) or not verts.isdisjoint(core)):
        return None
    return total / len(chosen), w, chosen, wraps


def lay_row(state: GrowthState, p: Growing, side, w, chosen, wraps, verts):
    """Lay the row (w, chosen) across side: its triangles become used and
    its vertices join verts (the patch's vertex set)."""
    used = state.used
    for c in chosen:
        used[c[2]] = 1
        used[c[3]] = 1
    add_row(state, p, side, w, chosen, wraps, cheap_front=True)
    if not wraps:
        verts.update(w[:-1] if (p.periodic[1] if side in (TOP, BOTTOM) else p.periodic[0]) else w)


def _deque_at(holder, i):
    """holder[i] as a deque, made one in place on the first insertion at its front."""
    x = holder[i]
    if type(x) is not deque:
        holder[i] = x = deque(x)
    return x


def _pushed_front(row, x):
    """row (as a deque) with x inserted before its first item."""
    if type(row) is not deque:
        row = deque(row)
    row.appendleft(x)
    return row


def add_row(state: GrowthState, p: Growing, side, w, chosen, wraps, cheap_front=False):
    """p's grid, cells, sides and periodicity with the row added (no used
    triangles or vertex set touched: the zone listing's children).

    cheap_front: a list that gets an item inserted at its front (the grid,
    the cells, a grid row, a side) becomes a deque first, so that growth at
    the front costs O(row), not O(patch) (a long patch would take quadratic
    time); Growing.hold_in_lists turns them back.  Without it p stays in
    lists."""
    T = state.tri
    pairs = []
    far = []            # inner (triangle, edge) of the new far side
    for c in chosen:
        t2 = c[3]
        pairs.append((c[2], t2))
        # edge_index(T, t2, c[0], c[1]) inline
        b = 3 * t2
        x = T[b]
        if x != c[0] and x != c[1]:
            far.append((t2, 1))
        else:
            x = T[b + 1]
            far.append((t2, 2) if x != c[0] and x != c[1] else (t2, 0))
    # ... and of the two new side ends (from the side's first and last vertex)
    g = p.grid
    if side == TOP:
        u0, u1 = g[0][0], g[0][-1]
    elif side == BOTTOM:
        u0, u1 = g[-1][0], g[-1][-1]
    elif side == LEFT:
        u0, u1 = g[0][0], g[-1][0]
    else:
        u0, u1 = g[0][-1], g[-1][-1]
    first = end_edge(T, chosen[0], u0, w[0])
    last = end_edge(T, chosen[-1], u1, w[-1])
    g, cells, sides = p.grid, p.cells, p.sides
    if side == TOP:
        if cheap_front:
            if type(g) is not deque:
                p.grid = g = deque(g)
                p.cells = cells = deque(cells)
            g.appendleft(w)
            cells.appendleft(pairs)
            _deque_at(sides, LEFT).appendleft(first)
            _deque_at(sides, RIGHT).appendleft(last)
        else:
            g.insert(0, w)
            cells.insert(0, pairs)
            sides[LEFT].insert(0, first)
            sides[RIGHT].insert(0, last)
        sides[TOP] = far
    elif side == BOTTOM:
        g.append(w)
        cells.append(pairs)
        sides[BOTTOM] = far
        sides[LEFT].append(first)
        sides[RIGHT].append(last)
    elif side == LEFT:
        if cheap_front:
            # Rows become deques here and are added at the ends only, so
            # when the end rows are deques, every row is.
            if type(g[0]) is deque and type(g[-1]) is deque and type(cells[0]) is deque and type(cells[-1]) is deque:
                for row, x in zip(g, w):
                    row.appendleft(x)
                for row, pr in zip(cells, pairs):
                    row.appendleft(pr)
            else:
                p.grid = deque(map(_pushed_front, g, w))
                p.cells = deque(map(_pushed_front, cells, pairs))
            _deque_at(sides, TOP).appendleft(first)
            _deque_at(sides, BOTTOM).appendleft(last)
        else:
            for row, x in zip(g, w):
                row.insert(0, x)
            for row, pr in zip(cells, pairs):
                row.insert(0, pr)
            sides[TOP].insert(0, first)
            sides[BOTTOM].insert(0, last)
        sides[LEFT] = far
    else:
        for row, x in zip(g, w):
            row.append(x)
        for row, pr in zip(cells, pairs):
            row.append(pr)
        sides[RIGHT] = far
        sides[TOP].append(first)
        sides[BOTTOM].append(last)
    if wraps:
        p.periodic[0 if side in (TOP, BOTTOM) else 1] = True


# ------------------------------------------------------------------ one patch
def seed_patch(state: GrowthState, t0, t1, corners, take=True) -> Growing:
    """A 1x1 patch; take=False leaves its triangles free (for trial growth)."""
    a, d, b, c = corners
    T = state.tri
    if take:
        state.used[t0] = 1
        state.used[t1] = 1
    # t0 holds the diagonal as its edge a -> b (then b -> c, c -> a); d is t1's apex.
    b0 = 3 * t0
    k0 = 0 if T[b0] == a else (1 if T[b0 + 1] == a else 2)
    b1 = 3 * t1
    j = 0 if T[b1] == d else (1 if T[b1 + 1] == d else 2)
    jn, jp = (j + 1) % 3, (j + 2) % 3        # edges d -> next and prev -> d of t1
    if T[b1 + jn] == a:
        ad, db = j, jp
    else:
        ad, db = jp, j
    sides = [[(t1, ad)], [(t1, db)], [(t0, (k0 + 1) % 3)], [(t0, (k0 + 2) % 3)]]
    return Growing([[a, d], [c, b]], [[(t0, t1)]], [False, False], sides)


def grow_patch(state: GrowthState, p: Growing) -> Growing:
    """Extend p row by row until no side can take another row.

    Rows are added at both ends, so while p grows its lists become deques
    where they grow at the front (add_row's cheap_front); p is returned in
    lists again."""
    verts = set().union(*p.grid)
    blocked = [False] * 4
    cache = [None] * 4
    turn = 0
    while True:
        if p.periodic[0]:
            blocked[TOP] = blocked[BOTTOM] = True
        if p.periodic[1]:
            blocked[LEFT] = blocked[RIGHT] = True
        big = len(p.grid) + len(p.grid[0]) > ROUND_ROBIN_ABOVE
        best = None
        for i in range(4):
            side = (turn + i) % 4
            if blocked[side]:
                continue
            got = side_row(state, p, side, verts, cache)
            if got is None:
                blocked[side] = True
                continue
            if best is None or got[0] < best[0]:
                best = got + (side,)
            if big:
                break
        if best is None:
            p.hold_in_lists()
            return p
        _, w, chosen, wraps, side = best
        lay_row(state, p, side, w, chosen, wraps, verts)
        # Only the opposite side keeps its vertices (and so its row).
        cache[side] = cache[(side + 1) % 4] = cache[(side + 3) % 4] = None
        if big:
            turn = (side + 1) % 4


def grow_all(topo: Topology, cand: Candidates):
    """(state, growing patches): a patch from every free quad, best quad first."""
    state = GrowthState.of(topo, cand)
    used = state.used
    T0, T1, corners = state.first, state.second, state.corners
    grown = []
    for r in range(len(T0)):
        a, b = T0[r], T1[r]
        if used[a] or used[b]:
            continue
        grown.append(grow_patch(state, seed_patch(state, a, b, corners[4 * r:4 * r + 4])))
    return state, grown


def to_patches(grown: List[Growing], rep: np.ndarray) -> List[Patch]:
    """The patches as Patch objects; rep: (W,) the input vertex of each welded vertex.

    One array conversion for all patches (most are small, and numpy's
    per-call overhead would dominate them); each patch gets its own copy.
    """
    verts, tris = [], []
    for p in grown:
        for row in p.grid:
            verts.extend(row)
        tris.extend(p.tris())
    allv = rep[np.array(verts, dtype=np.int64)]
    allt = np.array(tris, dtype=np.int64)
    out = []
    i = j = 0
    for p in grown:
        r, c = len(p.grid), len(p.grid[0])
        n = 2 * (r - 1) * (c - 1)
        out.append(Patch(grid=allv[i:i + r * c].reshape(r, c).copy(), triangles=allt[j:j + n].copy(),
                         periodic=(p.periodic[0], p.periodic[1])))
        i += r * c
        j += n
    return out

