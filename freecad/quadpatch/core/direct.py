"""Direct decomposition: rectangles grown on the triangle mesh itself.

The paper fixes the triangle pairing first (areas) and only then looks for
grids in the quad mesh it happened to make; every irregular quad vertex the
pairing created splits a polygon.  Here (the paper's own "future work") a
patch starts from the best free quad and grows one whole row or column at a
time, and the pairing of each new row is *chosen* for the grid: for every
edge of the side being extended, the triangle across it can pair with either
of its two other neighbours, and a two-state dynamic programme along the side
picks the consistent choice of least total Q.  Rows that would reuse a vertex
of the patch, use a taken triangle, or contain a quad with Q > q_max are
refused; a row whose far side is the patch's opposite side closes the patch
into a tube (or, both ways, a torus).
"""
from __future__ import annotations

import math
from heapq import heappop, heappush
from typing import List, Optional, Tuple

import numpy as np

from .model import Patch
from .quality import Candidates
from .topology import Topology

INF = math.inf
FRONTIER = False
LOOKAHEAD = 1
ROUND_ROBIN_ABOVE = 48


class Grower:
    mode = 'q'

    def __init__(self, topo: Topology, cand: Candidates):
        m = len(topo.tri)
        self.T = topo.tri.tolist()
        self.NB = topo.nbr.tolist()
        qual = np.full((m, 3), INF)
        qual[cand.t[:, 0], cand.k[:, 0]] = cand.q
        qual[cand.t[:, 1], cand.k[:, 1]] = cand.q
        self.Q = qual.tolist()
        self.used = bytearray((~topo.valid).astype(np.uint8).tobytes())
        # vertex -> triangles around it (CSR), for finding the triangle on an edge.
        flat = topo.tri.reshape(-1)
        order = np.argsort(flat, kind="stable")
        self.VS = np.searchsorted(flat[order], np.arange(len(topo.points) + 1)).tolist()
        self.VT = (order // 3).tolist()

    # ------------------------------------------------------------------ rows
    def _outer(self, u, v, inside):
        """(triangle, local edge) of the free triangle on edge u-v outside the patch."""
        T, VS, VT, used = self.T, self.VS, self.VT, self.used
        for i in range(VS[u], VS[u + 1]):
            t = VT[i]
            if used[t] or t in inside:
                continue
            tv = T[t]
            if v in tv:
                iu = tv.index(u)
                iv = tv.index(v)
                k = iu if (iu + 1) % 3 == iv else iv
                # Only manifold edges: the triangle across must be the patch's.
                if self.NB[t][k] < 0:
                    return None
                return t, k
        return None

    def extend(self, side: List[int], cells_in: set, closed: bool):
        """Best new row across side (vertex list), or None.

        Returns (w, pairs, q): new vertex list (same length), the triangle pair
        of each new cell, and the total Q.
        """
        T, NB, Q, used = self.T, self.NB, self.Q, self.used
        k = len(side) - 1
        opts = []   # per cell: list of (w_left, w_right, t, t2, q)
        for i in range(k):
            u, v = side[i], side[i + 1]
            hit = self._outer(u, v, cells_in)
            if hit is None:
                return None
            t, e = hit
            tv = T[t]
            x = tv[(e + 2) % 3]
            here = []
            # Edge e of t is u-v (some direction); the other two edges are x-u and v-x.
            for e2 in ((e + 1) % 3, (e + 2) % 3):
                q = Q[t][e2]
                if q == INF:
                    continue
                t2 = NB[t][e2]
                if t2 < 0 or used[t2] or t2 in cells_in:
                    continue
                a, b = tv[e2], tv[(e2 + 1) % 3]
                y = [p for p in T[t2] if p != a and p != b][0]
                if u in (a, b):       # t2 hangs on edge x-u: cell is u, v, x, y
                    here.append((y, x, t, t2, q))
                else:                 # t2 hangs on edge v-x: cell is u, v, y, x
                    here.append((x, y, t, t2, q))
            if not here:
                return None
            opts.append(here)
        # Two-state DP along the side: consecutive cells must agree on the
        # vertex between them.
        best = [(o[4], None) for o in opts[0]]
        back = [best]
        for i in range(1, k):
            cur = []
            for o in opts[i]:
                b = None
                for s, prev in enumerate(opts[i - 1]):
                    if back[-1][s][0] < INF and prev[1] == o[0] and prev[3] != o[2] and prev[2] != o[3] \
                            and prev[3] != o[3]:
                        c = back[-1][s][0] + o[4]
                        if b is None or c < b[0]:
                            b = (c, s)
                cur.append(b if b is not None else (INF, None))
            back.append(cur)
        end = min(range(len(back[-1])), key=lambda s: back[-1][s][0])
        total = back[-1][end][0]
        if total == INF:
            return None
        path = [end]
        for i in range(k - 1, 0, -1):
            path.append(back[i][path[-1]][1])
        path.reverse()
        chosen = [opts[i][s] for i, s in enumerate(path)]
        w = [chosen[0][0]] + [c[1] for c in chosen]
        pairs = [(c[2], c[3]) for c in chosen]
        if closed and w[0] != w[-1]:
            return None
        tris = [t for p in pairs for t in p]
        if len(set(tris)) != len(tris):
            return None
        return w, pairs, total

    # ------------------------------------------------------------------ patches
    def seed(self, t0: int, t1: int, corners) -> "Growing":
        a, d, b, c = corners
        return Growing([[a, d], [c, b]], [[(t0, t1)]], [False, False])

    def grow(self, p: "Growing") -> "Growing":
        """Extend p row by row, round the four sides, until every side is blocked."""
        grid, cells, periodic = p.grid, p.cells, p.periodic
        inside = {t for row in cells for pair in row for t in pair}
        verts = {x for row in grid for x in row}
        for t in inside:
            self.used[t] = 0
        blocked = [periodic[0], periodic[1], periodic[0], periodic[1]]    # top, right, bottom, left
        turn = 0
        while True:
            best = None
            # Small patches pick the side whose new row has the best mean Q;
            # big ones (where trying all four sides per row would make growth
            # quadratic) take the sides in turn.
            if len(grid) + len(grid[0]) > ROUND_ROBIN_ABOVE:
                sides = [(turn + i) % 4 for i in range(4)]
                turn = (turn + 1) % 4
                first_fit = True
            else:
                sides = range(4)
                first_fit = False
            for side in sides:
                if blocked[side]:
                    continue
                if side in (0, 2):
                    line = grid[0] if side == 0 else grid[-1]
                    closed = periodic[1]
                    opposite = grid[-1] if side == 0 else grid[0]
                else:
                    col = 0 if side == 3 else len(grid[0]) - 1
                    line = [row[col] for row in grid]
                    closed = periodic[0]
                    ocol = len(grid[0]) - 1 if side == 3 else 0
                    opposite = [row[ocol] for row in grid]
                got = self.extend(line, inside, closed)
                if got is None:
                    blocked[side] = True
                    continue
                w, pairs, total = got
                core = w[:-1] if closed else w
                wraps = w == opposite and (len(grid) if side in (0, 2) else len(grid[0])) >= 3
                fresh = len(set(core)) == len(core) and not (set(core) & verts)
                if not (wraps or fresh):
                    blocked[side] = True
                    continue
                score = total / len(pairs) if self.mode == "q" else (-len(pairs) if self.mode == "long" else len(pairs))
                if best is None or score < best[0]:
                    best = (score, side, w, pairs, wraps, core)
                if first_fit:
                    break
            if best is None:
                break
            _, side, w, pairs, wraps, core = best
            for pr in pairs:
                inside.update(pr)
            if side == 0:
                grid.insert(0, w)
                cells.insert(0, pairs)
            elif side == 2:
                grid.append(w)
                cells.append(pairs)
            elif side == 3:
                for row, x in zip(grid, w):
                    row.insert(0, x)
                for row, pr in zip(cells, pairs):
                    row.insert(0, pr)
            else:
                for row, x in zip(grid, w):
                    row.append(x)
                for row, pr in zip(cells, pairs):
                    row.append(pr)
            if wraps:
                axis = 0 if side in (0, 2) else 1
                periodic[axis] = True
                blocked[side] = True
                blocked[(side + 2) % 4] = True
            else:
                verts.update(core)
        for t in inside:
            self.used[t] = 1
        return p

    def release(self, p: "Growing"):
        for row in p.cells:
            for a, b in row:
                self.used[a] = 0
                self.used[b] = 0


class Growing:
    """A patch under construction: vertex rows, triangle pairs per cell."""

    __slots__ = ("grid", "cells", "periodic")

    def __init__(self, grid, cells, periodic):
        self.grid = grid
        self.cells = cells
        self.periodic = periodic

    @property
    def quads(self):
        return len(self.cells) * len(self.cells[0])


def _seed_all(g: Grower, T0, T1, corners, out: list, tri_cands=None):
    """Seed patches best quad first; with tri_cands, prefer the best quad
    touching patches already made (so neighbours line up)."""
    used = g.used
    if tri_cands is None:
        r = 0
        n = len(T0)
        while True:
            trial = []
            k = r
            while k < n and len(trial) < LOOKAHEAD:
                a, b = T0[k], T1[k]
                if not used[a] and not used[b]:
                    trial.append(k)
                k += 1
            if not trial:
                return
            r = trial[0]
            best = None
            for c in trial:
                p = g.grow(g.seed(T0[c], T1[c], corners[c]))
                g.release(p)
                if best is None or p.quads > best[0]:
                    best = (p.quads, c)
            c = best[1]
            out.append(g.grow(g.seed(T0[c], T1[c], corners[c])))
        return
    S, FR = tri_cands
    NB = g.NB
    heap = []
    r = 0
    n = len(T0)
    while True:
        pick = None
        while heap:
            c = heappop(heap)
            if not used[T0[c]] and not used[T1[c]]:
                pick = c
                break
        if pick is None:
            while r < n and (used[T0[r]] or used[T1[r]]):
                r += 1
            if r == n:
                return
            pick = r
        p = g.grow(g.seed(T0[pick], T1[pick], corners[pick]))
        out.append(p)
        for row in p.cells:
            for pair in row:
                for t in pair:
                    for nb in NB[t]:
                        if nb >= 0 and not used[nb]:
                            for i in range(S[nb], S[nb + 1]):
                                heappush(heap, FR[i])


def direct_patches(topo: Topology, cand: Candidates, rounds: int = 2, small: int = 3) -> List[Patch]:
    """Grow patches from every free quad, best first; then dissolve the small
    ones, let the others grow into what they freed, and seed again."""
    g = Grower(topo, cand)
    T0 = cand.t[:, 0].tolist()
    T1 = cand.t[:, 1].tolist()
    corners = cand.corners.tolist()
    found: list = []
    from .areas import triangle_candidates
    start, fr, _ = triangle_candidates(cand, len(topo.tri))
    tc = (start.tolist(), fr.tolist()) if FRONTIER else None
    _seed_all(g, T0, T1, corners, found, tc)
    for _ in range(rounds):
        keep = [p for p in found if p.quads >= small]
        for p in found:
            if p.quads < small:
                g.release(p)
        keep.sort(key=lambda p: -p.quads)
        found = [g.grow(p) for p in keep]
        _seed_all(g, T0, T1, corners, found, tc)
    rep = topo.rep
    patches = []
    for p in found:
        gi = rep[np.array(p.grid, dtype=np.int64)]
        tris = np.array(p.cells, dtype=np.int64).reshape(-1)
        patches.append(Patch(grid=gi, triangles=tris, periodic=(p.periodic[0], p.periodic[1])))
    return patches
