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
perimeter).
"""
from __future__ import annotations

import math
from itertools import chain
from operator import itemgetter
from typing import List

import numpy as np

from .areas import edge_ranks
from .model import Patch
from .quality import Candidates
from .topology import Topology

INF = math.inf
# Above this many grid rows + columns, sides are taken in turn.
ROUND_ROBIN_ABOVE = 48
TOP, RIGHT, BOTTOM, LEFT = range(4)
# Row-cache marker: no row can be laid across this side (see Grower.try_side).
BLOCKED = ()
_FIRST, _LAST = itemgetter(0), itemgetter(-1)


def _edge_k(T, t, p, q):
    """Local index k of edge {p, q} in triangle t of the flat list T (no checks)."""
    b = 3 * t
    x = T[b]
    if x != p and x != q:
        return 1
    x = T[b + 1]
    if x != p and x != q:
        return 2
    return 0


def _end_edge(T, c, u, wv):
    """(triangle, local edge) of the new side edge u - wv of cell c: it lies in
    c's first triangle if wv is that triangle's apex, else in its second."""
    t = c[2]
    b = 3 * t
    if wv != T[b] and wv != T[b + 1] and wv != T[b + 2]:
        t = c[3]
        b = 3 * t
    return t, _edge_k(T, t, u, wv)


class Growing:
    """A patch under construction.

    grid: rows of vertex ids; cells: rows of (t, t2) triangle pairs;
    sides[s]: (triangle, local edge) inside the patch for each edge of side
    s, in the order of the side's vertices (top and bottom left to right,
    left and right top to bottom).
    """

    __slots__ = ("grid", "cells", "periodic", "sides")

    def __init__(self, grid, cells, periodic, sides):
        self.grid = grid
        self.cells = cells
        self.periodic = periodic
        self.sides = sides

    @property
    def quads(self):
        return len(self.cells) * len(self.cells[0])

    def tris(self):
        """The patch's triangles, cell by cell in row-major order (two per cell)."""
        return list(chain.from_iterable(chain.from_iterable(self.cells)))


class Grower:
    def __init__(self, topo: Topology, cand: Candidates):
        m = len(topo.tri)
        # Flat lists indexed 3*t + k: far cheaper to build than nested lists.
        self.T = topo.tri.ravel().tolist()
        self.NB = topo.nbr.ravel().tolist()
        qual = np.full(3 * m, INF)
        qual[3 * cand.t[:, 0] + cand.k[:, 0]] = cand.q
        qual[3 * cand.t[:, 1] + cand.k[:, 1]] = cand.q
        self.Q = qual.tolist()
        self.cand = cand
        self._rank = None
        # candidates by rank: the two triangles, and the four corners flat
        self.lists = (cand.t[:, 0].tolist(), cand.t[:, 1].tolist(), cand.corners.ravel().tolist())
        # OPP[3*t + k]: the vertex of the triangle across edge k that is not on
        # it; the paired edges are exactly topology's edge_tri / edge_local.
        tri = topo.tri
        (t0, t1), (k0, k1) = topo.edge_tri.T, topo.edge_local.T
        opp = np.full(3 * m, -1, dtype=np.int64)
        opp[3 * t0 + k0] = tri[t1, (k1 + 2) % 3]
        opp[3 * t1 + k1] = tri[t0, (k0 + 2) % 3]
        self.OPP = opp.tolist()
        self.used = bytearray((~topo.valid).astype(np.uint8).tobytes())

    def ranks(self):
        """RANK[3*t + k]: rank of the candidate quad across edge k of t, or -1
        (made on first use: only the re-packing needs it)."""
        if self._rank is None:
            self._rank = edge_ranks(self.cand, len(self.Q) // 3).tolist()
        return self._rank

    # ------------------------------------------------------------------ one row
    def extend(self, tks, line, closed):
        """Best new row across a side; None when no row can be laid (nor
        can one once more triangles are used), False when the best row
        cannot be used (it would not close, or holds a triangle twice).

        tks: (triangle, local edge) inside the patch per side edge; line: the
        side's vertices.  Returns (w, chosen, total Q) where w are the new
        vertices (one per side vertex) and chosen holds per new cell
        (w_left, w_right, t, t2, q).
        """
        NB, used = self.NB, self.used
        k = len(tks)
        if k == 1:
            return self._extend1(tks[0], line[0], closed)
        across = []
        for ti, ki in tks:                  # cheap test first: the row's first triangles are free
            t = NB[3 * ti + ki]
            if t < 0 or used[t]:
                return None
            across.append(t)
        # Two-state DP along the side: neighbouring cells share a new vertex.
        # Per cell, option A pairs t across the edge after the side edge, B
        # across the edge before it (either may be missing: None, cost INF);
        # ties go to A, and to the earlier predecessor, as everywhere.
        opts = []
        backs = [None]
        pA = pB = None
        cA = cB = INF
        cells = zip(tks, across, line)
        T, Q, OPP = self.T, self.Q, self.OPP
        for (ti, _), t, u in cells:
            b = 3 * t
            e = 0 if NB[b] == ti else (1 if NB[b + 1] == ti else 2)
            x = T[b + (e + 2) % 3]
            fwd = T[b + e] == u             # edge e runs u -> v inside t
            oA = oB = None
            e1 = b + (e + 1) % 3            # (v, x) if fwd else (u, x)
            q = Q[e1]
            if q < INF:
                t2 = NB[e1]
                if not used[t2]:
                    oA = (x, OPP[e1], t, t2, q) if fwd else (OPP[e1], x, t, t2, q)
            e2 = b + (e + 2) % 3            # (x, u) if fwd else (x, v)
            q = Q[e2]
            if q < INF:
                t2 = NB[e2]
                if not used[t2]:
                    oB = (OPP[e2], x, t, t2, q) if fwd else (x, OPP[e2], t, t2, q)
            if oA is None:
                if oB is None:
                    return None
            if pA is None and pB is None:   # the first cell
                nA = INF if oA is None else oA[4]
                nB = INF if oB is None else oB[4]
            else:
                bA = bB = -1
                nA = nB = INF
                # The same test for oA and oB, written out twice: as a local
                # function it made the whole growth 1-5 % slower (cow, fandisk,
                # bunny, 2026-12-15), and the cow's time budget is the tightest.
                if oA is not None:
                    w0, t2 = oA[0], oA[3]
                    best = INF
                    if cA < best and pA[1] == w0 and pA[3] != t and pA[2] != t2 and pA[3] != t2:
                        best = cA
                        bA = 0
                    if cB < best and pB[1] == w0 and pB[3] != t and pB[2] != t2 and pB[3] != t2:
                        best = cB
                        bA = 1
                    nA = best + oA[4]
                if oB is not None:
                    w0, t2 = oB[0], oB[3]
                    best = INF
                    if cA < best and pA[1] == w0 and pA[3] != t and pA[2] != t2 and pA[3] != t2:
                        best = cA
                        bB = 0
                    if cB < best and pB[1] == w0 and pB[3] != t and pB[2] != t2 and pB[3] != t2:
                        best = cB
                        bB = 1
                    nB = best + oB[4]
                if bA < 0 and bB < 0:
                    return None             # no consistent row: every cost is INF from here on
                backs.append((bA, bB))
            opts.append((oA, oB))
            pA, pB, cA, cB = oA, oB, nA, nB
        s = 0 if cA <= cB else 1
        total = cA if s == 0 else cB
        if total == INF:
            return None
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

    def _extend1(self, tk, u, closed):
        """extend() for a one-edge side: the better of the (at most) two cells."""
        T, NB, Q, OPP, used = self.T, self.NB, self.Q, self.OPP, self.used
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

    def try_side(self, p: Growing, side, verts, cache):
        """(mean Q, w, chosen, wraps) for a new row across side, or None.

        cache[side] keeps the last row computed for an unchanged side; it is
        reused while all its triangles are still free.  BLOCKED there means
        that no row can be laid across the side (extend() gave None), which
        stays true while the side is unchanged.
        """
        got = cache[side]
        if got is BLOCKED:
            return None
        closed = p.periodic[1] if side == TOP or side == BOTTOM else p.periodic[0]
        g = p.grid
        if got is not None:
            used = self.used
            for c in got[1]:
                if used[c[2]] or used[c[3]]:
                    got = None
                    break
        if got is None:
            tks = p.sides[side]
            if side == TOP:
                line = g[0]
            elif side == BOTTOM:
                line = g[-1]
            elif side == LEFT:
                line = list(map(_FIRST, g))
            else:
                line = list(map(_LAST, g))
            got = self.extend(tks, line, closed)
            if not got:
                if got is None:
                    cache[side] = BLOCKED
                return None
            cache[side] = got
        w, chosen, total = got
        core = w[:-1] if closed else w
        if side == TOP or side == BOTTOM:
            wraps = len(g) >= 3 and w == (g[-1] if side == TOP else g[0])
        else:
            col = len(g[0]) - 1 if side == LEFT else 0
            wraps = len(g[0]) >= 3 and w[0] == g[0][col] and w == [row[col] for row in g]
        if not wraps and (len(set(core)) != len(core) or not verts.isdisjoint(core)):
            return None
        return total / len(chosen), w, chosen, wraps

    def apply(self, p: Growing, side, w, chosen, wraps, verts):
        """Lay the row (w, chosen) across side: its triangles become used and
        its vertices join verts (the patch's vertex set)."""
        used = self.used
        for c in chosen:
            used[c[2]] = 1
            used[c[3]] = 1
        self.add_row(p, side, w, chosen, wraps)
        if not wraps:
            verts.update(w[:-1] if (p.periodic[1] if side in (TOP, BOTTOM) else p.periodic[0]) else w)

    def add_row(self, p: Growing, side, w, chosen, wraps):
        """p's grid, cells, sides and periodicity with the row added (no used
        triangles or vertex set touched: the zone listing's children)."""
        T = self.T
        pairs = []
        far = []            # inner (triangle, edge) of the new far side
        for c in chosen:
            t2 = c[3]
            pairs.append((c[2], t2))
            # _edge_k(T, t2, c[0], c[1]) inline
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
        first = _end_edge(T, chosen[0], u0, w[0])
        last = _end_edge(T, chosen[-1], u1, w[-1])
        g, cells, sides = p.grid, p.cells, p.sides
        if side == TOP:
            g.insert(0, w)
            cells.insert(0, pairs)
            sides[TOP] = far
            sides[LEFT].insert(0, first)
            sides[RIGHT].insert(0, last)
        elif side == BOTTOM:
            g.append(w)
            cells.append(pairs)
            sides[BOTTOM] = far
            sides[LEFT].append(first)
            sides[RIGHT].append(last)
        elif side == LEFT:
            for row, x in zip(g, w):
                row.insert(0, x)
            for row, pr in zip(cells, pairs):
                row.insert(0, pr)
            sides[LEFT] = far
            sides[TOP].insert(0, first)
            sides[BOTTOM].insert(0, last)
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
    def seed(self, t0, t1, corners, take=True) -> Growing:
        """A 1x1 patch; take=False leaves its triangles free (for trial growth)."""
        a, d, b, c = corners
        T = self.T
        if take:
            self.used[t0] = 1
            self.used[t1] = 1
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

    def grow(self, p: Growing) -> Growing:
        """Extend p row by row until no side can take another row."""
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
                got = self.try_side(p, side, verts, cache)
                if got is None:
                    blocked[side] = True
                    continue
                if best is None or got[0] < best[0]:
                    best = got + (side,)
                if big:
                    break
            if best is None:
                return p
            _, w, chosen, wraps, side = best
            self.apply(p, side, w, chosen, wraps, verts)
            # Only the opposite side keeps its vertices (and so its row).
            cache[side] = cache[(side + 1) % 4] = cache[(side + 3) % 4] = None
            if big:
                turn = (side + 1) % 4


def grow_all(topo: Topology, cand: Candidates):
    """(grower, growing patches): a patch from every free quad, best quad first."""
    g = Grower(topo, cand)
    used = g.used
    T0, T1, corners = g.lists
    grown = []
    for r in range(len(T0)):
        a, b = T0[r], T1[r]
        if used[a] or used[b]:
            continue
        grown.append(g.grow(g.seed(a, b, corners[4 * r:4 * r + 4])))
    return g, grown


def to_patches(grown: List[Growing], rep: np.ndarray) -> List[Patch]:
    # One array conversion for all patches (most are small, and numpy's
    # per-call overhead would dominate them); each patch gets its own copy.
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


def direct_patches(topo: Topology, cand: Candidates) -> List[Patch]:
    """Grow a patch from every free quad, best quad first."""
    return to_patches(grow_all(topo, cand)[1], topo.rep)
