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
from typing import List

import numpy as np

from .model import Patch
from .quality import Candidates
from .topology import Topology

INF = math.inf
# Above this many grid rows + columns, sides are taken in turn.
ROUND_ROBIN_ABOVE = 48
TOP, RIGHT, BOTTOM, LEFT = range(4)
# A set of folds with at most this many edges per vertex is a line (a crease).
LINE_RATIO = 1.1


def _edge_index(tv, p, q):
    """Local index k of edge {p, q} in triangle tv (edge k = tv[k], tv[k+1])."""
    for k in range(3):
        a, b = tv[k], tv[(k + 1) % 3]
        if (a == p and b == q) or (a == q and b == p):
            return k
    raise AssertionError("edge not in triangle")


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

    def line(self, side):
        g = self.grid
        if side == TOP:
            return g[0]
        if side == BOTTOM:
            return g[-1]
        col = 0 if side == LEFT else len(g[0]) - 1
        return [row[col] for row in g]

    def opposite(self, side):
        return self.line((side + 2) % 4)


class Grower:
    def __init__(self, topo: Topology, cand: Candidates, opts=None):
        self.opts = opts or {}
        self.pen = self.opts.get("pen", 0.0)
        self.rr = self.opts.get("rr", ROUND_ROBIN_ABOVE)
        self.sidech = self.opts.get("side", "q")
        m = len(topo.tri)
        # Flat lists indexed 3*t + k: far cheaper to build than nested lists.
        self.T = topo.tri.ravel().tolist()
        self.NB = topo.nbr.ravel().tolist()
        qual = np.full((m, 3), INF)
        cq = self.opts.get("cost")
        if cq is None:
            cq = cand.q
        qual[cand.t[:, 0], cand.k[:, 0]] = cq
        qual[cand.t[:, 1], cand.k[:, 1]] = cq
        self.Q = qual.ravel().tolist()
        # OPP[t][k]: the vertex of the triangle across edge k that is not on it.
        nb = topo.nbr
        across = topo.tri[np.maximum(nb, 0)]                        # (m, 3, 3)
        e0 = topo.tri
        e1 = np.roll(topo.tri, -1, axis=1)
        off = (across != e0[:, :, None]) & (across != e1[:, :, None])
        opp = np.where(off.any(axis=2), across[np.arange(m)[:, None], np.arange(3)[None, :], off.argmax(axis=2)], -1)
        self.OPP = np.where(nb >= 0, opp, -1).ravel().tolist()
        self.used = bytearray((~topo.valid).astype(np.uint8).tobytes())
        self.log = None
        self.every = False

    # ------------------------------------------------------------------ one row
    def extend(self, tks, line, closed):
        """Best new row across a side, or None.

        tks: (triangle, local edge) inside the patch per side edge; line: the
        side's vertices.  Returns (w, chosen, total Q) where w are the new
        vertices (one per side vertex) and chosen holds per new cell
        (w_left, w_right, t, t2, q).
        """
        T, NB, Q, OPP, used = self.T, self.NB, self.Q, self.OPP, self.used
        k = len(tks)
        opts = []
        for i in range(k):
            ti, ki = tks[i]
            t = NB[3 * ti + ki]
            if t < 0 or used[t]:
                return None
            b = 3 * t
            e = 0 if NB[b] == ti else (1 if NB[b + 1] == ti else 2)
            x = T[b + (e + 2) % 3]
            fwd = T[b + e] == line[i]       # edge e runs u -> v inside t
            here = []
            e1 = b + (e + 1) % 3            # (v, x) if fwd else (u, x)
            q = Q[e1]
            if q < INF:
                t2 = NB[e1]
                if not used[t2]:
                    y = OPP[e1]
                    here.append((x, y, t, t2, q) if fwd else (y, x, t, t2, q))
            e2 = b + (e + 2) % 3            # (x, u) if fwd else (x, v)
            q = Q[e2]
            if q < INF:
                t2 = NB[e2]
                if not used[t2]:
                    y = OPP[e2]
                    here.append((y, x, t, t2, q) if fwd else (x, y, t, t2, q))
            if not here:
                return None
            if self.pen:
                here = [o[:4] + (o[4] + self.pen * self._blocked_beyond(o[3], o[0], o[1]),) for o in here]
            opts.append(here)
        # Two-state DP along the side: neighbouring cells share a new vertex.
        cost = [o[4] for o in opts[0]]
        back = [None]
        for i in range(1, k):
            prev = opts[i - 1]
            ncost = []
            nback = []
            for o in opts[i]:
                best = INF
                arg = -1
                for s in range(len(prev)):
                    p = prev[s]
                    c = cost[s]
                    if c < best and p[1] == o[0] and p[3] != o[2] and p[2] != o[3] and p[3] != o[3]:
                        best = c
                        arg = s
                ncost.append(best + o[4])
                nback.append(arg)
            cost = ncost
            back.append(nback)
        if self.every:
            rows = []
            for end in range(len(cost)):
                if cost[end] < INF:
                    got = self._trace(opts, back, end, cost[end], line, closed, k)
                    if got is not None:
                        rows.append(got)
            return rows
        end = 0 if len(cost) == 1 or cost[0] <= cost[1] else 1
        return self._trace(opts, back, end, cost[end], line, closed, k)

    def _trace(self, opts, back, end, total, line, closed, k):
        if total == INF:
            return None
        chosen = [None] * k
        s = end
        for i in range(k - 1, -1, -1):
            chosen[i] = opts[i][s]
            if i:
                s = back[i][s]
        w = [chosen[0][0]] + [c[1] for c in chosen]
        if closed and w[0] != w[-1]:
            return None
        tris = [c[2] for c in chosen] + [c[3] for c in chosen]
        if len(set(tris)) != len(tris):
            return None
        return w, chosen, total

    def _blocked_beyond(self, t2, x, y):
        T, NB, Q, used = self.T, self.NB, self.Q, self.used
        b = 3 * t2
        for j in range(3):
            a1, a2 = T[b + j], T[b + (j + 1) % 3]
            if (a1 == x and a2 == y) or (a1 == y and a2 == x):
                break
        nt = NB[b + j]
        if nt < 0 or used[nt]:
            return 1.0
        c = 3 * nt
        for j in range(3):
            if NB[c + j] != t2 and Q[c + j] < INF and not used[NB[c + j]]:
                return 0.0
        return 1.0

    def try_side(self, p: Growing, side, verts, cache):
        """(mean Q, w, chosen, wraps) for a new row across side, or None.

        cache[side] keeps the last row computed for an unchanged side; it is
        reused while all its triangles are still free.
        """
        closed = p.periodic[1] if side in (TOP, BOTTOM) else p.periodic[0]
        got = cache[side]
        if got is not None:
            used = self.used
            if any(used[c[2]] or used[c[3]] for c in got[1]):
                got = None
        if got is None:
            got = self.extend(p.sides[side], p.line(side), closed)
            if got is None:
                return None
            cache[side] = got
        w, chosen, total = got
        core = w[:-1] if closed else w
        wraps = w == p.opposite(side) and (len(p.grid) if side in (TOP, BOTTOM) else len(p.grid[0])) >= 3
        if not wraps and (len(set(core)) != len(core) or not verts.isdisjoint(core)):
            return None
        return total / len(chosen), w, chosen, wraps

    def apply(self, p: Growing, side, w, chosen, wraps, verts):
        T, used = self.T, self.used
        line = p.line(side)
        for c in chosen:
            used[c[2]] = 1
            used[c[3]] = 1
        if self.log is not None:
            for c in chosen:
                self.log.append(c[2])
                self.log.append(c[3])
        pairs = [(c[2], c[3]) for c in chosen]
        # Inner (triangle, edge) of the new far side and of the two new side ends.
        far = []
        for c in chosen:
            t2 = c[3]
            far.append((t2, _edge_index(T[3 * t2:3 * t2 + 3], c[0], c[1])))

        def end_edge(i, c, wv):
            # edge line[i] - wv lies in t (if wv is t's apex) or in t2
            t, t2 = c[2], c[3]
            tri = t if wv in T[3 * t:3 * t + 3] else t2
            return tri, _edge_index(T[3 * tri:3 * tri + 3], line[i], wv)

        first = end_edge(0, chosen[0], w[0])
        last = end_edge(len(line) - 1, chosen[-1], w[-1])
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
        else:
            verts.update(w[:-1] if (p.periodic[1] if side in (TOP, BOTTOM) else p.periodic[0]) else w)

    # ------------------------------------------------------------------ one patch
    def seed(self, t0, t1, corners) -> Growing:
        a, d, b, c = corners
        T = self.T
        self.used[t0] = 1
        self.used[t1] = 1
        if self.log is not None:
            self.log.append(t0)
            self.log.append(t1)
        v0, v1 = T[3 * t0:3 * t0 + 3], T[3 * t1:3 * t1 + 3]
        sides = [[(t1, _edge_index(v1, a, d))], [(t1, _edge_index(v1, d, b))],
                 [(t0, _edge_index(v0, c, b))], [(t0, _edge_index(v0, a, c))]]
        return Growing([[a, d], [c, b]], [[(t0, t1)]], [False, False], sides)

    def grow(self, p: Growing) -> Growing:
        """Extend p row by row until no side can take another row."""
        verts = {x for row in p.grid for x in row}
        blocked = [False] * 4
        cache = [None] * 4
        turn = 0
        while True:
            if p.periodic[0]:
                blocked[TOP] = blocked[BOTTOM] = True
            if p.periodic[1]:
                blocked[LEFT] = blocked[RIGHT] = True
            big = len(p.grid) + len(p.grid[0]) > self.rr
            best = None
            for i in range(4):
                side = (turn + i) % 4
                if blocked[side]:
                    continue
                got = self.try_side(p, side, verts, cache)
                if got is None:
                    blocked[side] = True
                    continue
                if self.sidech == "long":
                    key = (-len(got[2]), got[0])
                elif self.sidech == "short":
                    key = (len(got[2]), got[0])
                else:
                    key = got[0]
                if best is None or key < best[0]:
                    best = (key,) + got[1:] + (side,)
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


def misalignment(topo, cand, field):
    """sin^2 of the angle between each candidate's diagonal and a line field
    (given per welded vertex, (W, 3)); 0 where the field vanishes."""
    P = topo.points
    a, d, b, c = cand.corners.T
    diag = P[b] - P[a]
    diag /= np.linalg.norm(diag, axis=1)[:, None]
    n = np.cross(P[d] - P[c], diag)
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    f = field[a] + field[b] * np.sign((field[a] * field[b]).sum(1))[:, None]
    f = f - (f * n).sum(1)[:, None] * n
    fl = np.linalg.norm(f, axis=1)
    cos = np.where(fl > 1e-12, (f * diag).sum(1) / np.maximum(fl, 1e-300), 1.0)
    return 1.0 - cos ** 2


def fixed_field(topo, axis):
    F = np.zeros(3)
    if axis == "pca":
        P = topo.points - topo.points.mean(0)
        w, V = np.linalg.eigh(P.T @ P)
        F = V[:, -1]
    else:
        F["xyz".index(axis)] = 1.0
    return np.tile(F, (len(topo.points), 1))


def seed_order(topo, cand, how, cost=None):
    if how == "q":
        if cost is None:
            return range(len(cand.q))
        return np.argsort(cost, kind="stable").tolist()
    nv = len(topo.points)
    val = np.bincount(topo.tri[topo.valid].ravel(), minlength=nv)
    irr = val != 6
    bt = np.flatnonzero(((topo.nbr < 0) & topo.valid[:, None]).any(axis=1))
    # vertices on boundary / unpaired edges
    tri = topo.tri
    k = np.nonzero((topo.nbr < 0) & topo.valid[:, None])
    irr[tri[k[0], k[1]]] = True
    irr[tri[k[0], (k[1] + 1) % 3]] = True
    # vertex graph edges
    e0 = tri[topo.valid].ravel(); e1 = np.roll(tri[topo.valid], -1, axis=1).ravel()
    dist = np.where(irr, 0, 10**6)
    d = 0
    frontier = irr.copy()
    while frontier.any():
        d += 1
        nb = np.zeros(nv, bool)
        nb[e1[frontier[e0]]] = True
        nb[e0[frontier[e1]]] = True
        nb &= dist > d
        dist[nb] = d
        frontier = nb
    cd = dist[cand.corners].min(axis=1)
    return np.lexsort((np.arange(len(cd)), -cd)).tolist()


def _copy(p):
    return Growing([r[:] for r in p.grid], [r[:] for r in p.cells], p.periodic[:], [x[:] for x in p.sides])


def _tris(p):
    return [t for row in p.cells for c in row for t in c]


def direct_patches(topo: Topology, cand: Candidates, **opts) -> List[Patch]:
    """Grow a patch from every free quad, best quad first."""
    opts = dict(opts)
    if opts.get("field"):
        mis = misalignment(topo, cand, fixed_field(topo, opts["field"]))
        opts["cost"] = np.round(cand.q + opts.get("lam", 1.0) * mis, 9)
    g = Grower(topo, cand, opts)
    used = g.used
    T0 = cand.t[:, 0].tolist()
    T1 = cand.t[:, 1].tolist()
    corners = cand.corners.ravel().tolist()
    rep = topo.rep
    grown = []
    for r in seed_order(topo, cand, opts.get("seed", "q"), opts.get("cost")):
        a, b = T0[r], T1[r]
        if used[a] or used[b]:
            continue
        grown.append(g.grow(g.seed(a, b, corners[4 * r:4 * r + 4])))
    lim = opts.get("lns", 0)
    if lim:
        grown = (_lns_window if opts.get("window") else _lns)(g, topo, cand, grown, lim, opts)
        grown = [p for p in grown if p is not None]
    if opts.get("zones"):
        grown = (_zones2 if opts.get("peel") else _zones)(g, topo, cand, grown, opts["zones"], opts)
    patches = []
    for p in grown:
        if p is None:
            continue
        patches.append(Patch(grid=rep[np.array(p.grid, dtype=np.int64)],
                             triangles=np.array(p.cells, dtype=np.int64).reshape(-1),
                             periodic=(p.periodic[0], p.periodic[1])))
    return patches


def _lns(g, topo, cand, grown, lim, opts):
    """Release each small patch; let its neighbours grow into the space, then
    reseed what is left; keep the change if it saves patches."""
    m = len(topo.tri)
    owner = [-1] * m
    for i, p in enumerate(grown):
        for t in _tris(p):
            owner[t] = i
    used, NB = g.used, g.NB
    T0 = cand.t[:, 0].tolist()
    T1 = cand.t[:, 1].tolist()
    corners = cand.corners.ravel().tolist()
    # candidate ranks per triangle
    rk = np.concatenate([np.arange(len(T0)), np.arange(len(T0))])
    tt = np.concatenate([cand.t[:, 0], cand.t[:, 1]])
    o = np.lexsort((rk, tt))
    tt, rk = tt[o], rk[o]
    start = np.searchsorted(tt, np.arange(m + 1)).tolist()
    rk = rk.tolist()
    accept_loss = opts.get("loss", 0)
    queue = sorted((p.quads, i) for i, p in enumerate(grown) if p.quads <= lim)
    stats = [0, 0]
    for _, si in queue:
        S = grown[si]
        if S is None or S.quads > lim:
            continue
        st = _tris(S)
        nbrs = sorted({owner[NB[3 * t + k]] for t in st for k in range(3)
                       if NB[3 * t + k] >= 0 and owner[NB[3 * t + k]] not in (-1, si)},
                      key=lambda j: (-grown[j].quads, j))
        stats[0] += 1
        saved = {j: _copy(grown[j]) for j in nbrs}
        for t in st:
            used[t] = 0
        g.log = []
        for j in nbrs:
            g.grow(grown[j])
        # reseed what is still free of S (and around)
        new = []
        for r in sorted({r for t in st for r in rk[start[t]:start[t + 1]]}):
            a, b = T0[r], T1[r]
            if used[a] or used[b]:
                continue
            new.append(g.grow(g.seed(a, b, corners[4 * r:4 * r + 4])))
        log = g.log
        g.log = None
        dp = len(new) - 1
        gain = len(log) - len(st)
        if (dp < 0 and gain >= -accept_loss) or (dp == 0 and gain > 0):
            stats[1] += 1
            grown[si] = None
            for j in nbrs:
                for row in grown[j].cells:
                    for c in row:
                        owner[c[0]] = owner[c[1]] = j
            for p in new:
                grown.append(p)
                k = len(grown) - 1
                for t in _tris(p):
                    owner[t] = k
            # newly free leftovers: S triangles not re-covered
            for t in st:
                if not used[t]:
                    owner[t] = -1
        else:
            for t in log:
                used[t] = 0
            for t in st:
                used[t] = 1
            for j in nbrs:
                grown[j] = saved[j]
    if opts.get("verbose"):
        print("lns tried", stats[0], "accepted", stats[1])
    return grown


def _lns_window(g, topo, cand, grown, lim, opts):
    """Release a small patch and all its neighbours; regrow the window from
    its quads in other orders; keep the best if it saves patches."""
    import random
    m = len(topo.tri)
    owner = [-1] * m
    for i, p in enumerate(grown):
        for t in _tris(p):
            owner[t] = i
    used, NB = g.used, g.NB
    T0 = cand.t[:, 0].tolist()
    T1 = cand.t[:, 1].tolist()
    corners = cand.corners.ravel().tolist()
    rk = np.concatenate([np.arange(len(T0)), np.arange(len(T0))])
    tt = np.concatenate([cand.t[:, 0], cand.t[:, 1]])
    o = np.lexsort((rk, tt))
    tt, rk = tt[o], rk[o]
    start = np.searchsorted(tt, np.arange(m + 1)).tolist()
    rk = rk.tolist()
    tries = opts.get("tries", 3)
    accept_loss = opts.get("loss", 0)
    rng = random.Random(12345)
    queue = sorted((p.quads, i) for i, p in enumerate(grown) if p.quads <= lim)
    stats = [0, 0, 0]
    for _, si in queue:
        S = grown[si]
        if S is None or S.quads > lim:
            continue
        st = _tris(S)
        W = [si] + sorted({owner[NB[3 * t + k]] for t in st for k in range(3)
                           if NB[3 * t + k] >= 0 and owner[NB[3 * t + k]] not in (-1, si)})
        wt = [t for j in W for t in _tris(grown[j])]
        if len(wt) > opts.get("maxwin", 10**9):
            continue
        stats[0] += 1
        ranks = sorted({r for t in wt for r in rk[start[t]:start[t + 1]]})
        sr = rk[start[st[0]]:start[st[0] + 1]]
        best = None
        for k in range(tries):
            if k == 0:
                order = [r for r in ranks if r in sr] + [r for r in ranks if r not in sr]
            elif k == 1:
                order = ranks[::-1]
            else:
                order = ranks[:]
                rng.shuffle(order)
            for t in wt:
                used[t] = 0
            g.log = []
            new = []
            for r in order:
                a, b = T0[r], T1[r]
                if used[a] or used[b]:
                    continue
                new.append(g.grow(g.seed(a, b, corners[4 * r:4 * r + 4])))
            log = g.log
            g.log = None
            for t in log:
                used[t] = 0
            key = (len(new) - len(W), -(len(log) - len(wt)))
            dp, gain = key[0], -key[1]
            if ((dp < 0 and gain >= -accept_loss) or (dp == 0 and gain > 0)) and (best is None or key < best[0]):
                best = (key, new, log, k)
        if best is None:
            for t in wt:
                used[t] = 1
            continue
        stats[1] += 1
        stats[2] += -best[0][0]
        _, new, log, _k = best
        for t in wt:
            owner[t] = -1
        for j in W:
            grown[j] = None
        for p in new:
            grown.append(p)
            kk = len(grown) - 1
            for t in _tris(p):
                used[t] = 1
                owner[t] = kk
    if opts.get("verbose"):
        print("window tried", stats[0], "accepted", stats[1], "saved", stats[2])
    return grown


def _bare_seed(g, t0, t1, corners):
    a, d, b, c = corners
    T = g.T
    v0, v1 = T[3 * t0:3 * t0 + 3], T[3 * t1:3 * t1 + 3]
    sides = [[(t1, _edge_index(v1, a, d))], [(t1, _edge_index(v1, d, b))],
             [(t0, _edge_index(v0, c, b))], [(t0, _edge_index(v0, a, c))]]
    return Growing([[a, d], [c, b]], [[(t0, t1)]], [False, False], sides)


def _check_row(p, side, verts, got):
    w, chosen, total = got
    closed = p.periodic[1] if side in (TOP, BOTTOM) else p.periodic[0]
    core = w[:-1] if closed else w
    wraps = w == p.opposite(side) and (len(p.grid) if side in (TOP, BOTTOM) else len(p.grid[0])) >= 3
    if not wraps and (len(set(core)) != len(core) or not verts.isdisjoint(core)):
        return None
    return total / len(chosen), w, chosen, wraps


def _children(g, p):
    """Every rectangle one best row larger than p (p's triangles free on entry)."""
    used = g.used
    tris = _tris(p)
    for t in tris:
        used[t] = 1
    verts = {x for row in p.grid for x in row}
    out = []
    for side in range(4):
        if p.periodic[0] and side in (TOP, BOTTOM) or p.periodic[1] and side in (LEFT, RIGHT):
            continue
        if g.all_rows:
            g.every = True
            rows = g.extend(p.sides[side], p.line(side), p.periodic[1] if side in (TOP, BOTTOM) else p.periodic[0])
            g.every = False
            for row in rows or ():
                got = _check_row(p, side, verts, row)
                if got is None:
                    continue
                q = _copy(p)
                g.apply(q, side, got[1], got[2], got[3], set(verts))
                for c in got[2]:
                    used[c[2]] = used[c[3]] = 0
                out.append(q)
            continue
        got = g.try_side(p, side, verts, [None] * 4)
        if got is None:
            continue
        q = _copy(p)
        g.apply(q, side, got[1], got[2], got[3], set(verts))
        for c in got[2]:
            used[c[2]] = used[c[3]] = 0
        out.append(q)
    for t in tris:
        used[t] = 0
    return out


def _pack(n, rects, values, incumbent, node_cap, must=0):
    """Disjoint rectangles (bit masks over n triangles) of greatest total value."""
    by_tri = [[] for _ in range(n)]
    for k, r in enumerate(rects):
        x = r
        while x:
            low = x & -x
            by_tri[low.bit_length() - 1].append(k)
            x ^= low
            break   # only the lowest triangle: branching is on the lowest uncovered one
    for lst in by_tri:
        lst.sort(key=lambda k: -values[k])
    dens = max((values[k] / rects[k].bit_count() for k in range(len(rects))), default=0.0)
    big = max((r.bit_count() for r in rects), default=1)
    best = [incumbent[0], incumbent[1]]
    full = 0
    for r in rects:
        full |= r
    nodes = [0]

    def rec(covered, val, chosen):
        if nodes[0] > node_cap:
            return
        nodes[0] += 1
        free = full & ~covered
        if not free:
            if val > best[0] + 1e-12:
                best[0], best[1] = val, list(chosen)
            return
        f = free.bit_count()
        if val + min(dens * f, f - (f + big - 1) // big) <= best[0] + 1e-12:
            return
        low = free & -free
        i = low.bit_length() - 1
        for k in by_tri[i]:
            r = rects[k]
            if r & covered == 0:
                chosen.append(k)
                rec(covered | r, val + values[k], chosen)
                chosen.pop()
        if not low & must:
            rec(covered | low, val, chosen)

    rec(0, 0.0, [])
    return best[0], best[1], nodes[0]


def _zones(g, topo, cand, grown, lim, opts):
    """Release all small patches; in each connected free region, enumerate
    the rectangles it holds and pick the best disjoint set exactly."""
    alpha = opts.get("alpha", 1.0)
    minq = opts.get("minq", 1)
    maxzone = opts.get("maxzone", 120)
    rect_cap = opts.get("rect_cap", 3000)
    node_cap = opts.get("node_cap", 2000)
    used, NB = g.used, g.NB
    g.all_rows = opts.get("all_rows", False)
    m = len(topo.tri)
    owner = [-1] * m
    for i, p in enumerate(grown):
        if p.quads <= lim:
            for t in _tris(p):
                owner[t] = i
                used[t] = 0
    T0 = cand.t[:, 0].tolist()
    T1 = cand.t[:, 1].tolist()
    corners = cand.corners.ravel().tolist()
    rk = np.concatenate([np.arange(len(T0)), np.arange(len(T0))])
    tt = np.concatenate([cand.t[:, 0], cand.t[:, 1]])
    o = np.lexsort((rk, tt))
    tt, rk = tt[o], rk[o]
    start = np.searchsorted(tt, np.arange(m + 1)).tolist()
    rk = rk.tolist()
    seen = bytearray(m)
    st = [0, 0, 0, 0]
    out = [p for p in grown if p.quads > lim]
    for t0 in range(m):
        if used[t0] or seen[t0]:
            continue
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
        orig = sorted({owner[t] for t in comp if owner[t] >= 0})
        if not orig:
            continue
        st[0] += 1
        origp = [grown[i] for i in orig]
        if len(comp) > maxzone or len(orig) < 2 and len(comp) == 2 * origp[0].quads and alpha * len(comp) > 1:
            out.extend(origp)
            continue
        local = {t: i for i, t in enumerate(comp)}
        # enumerate rectangles
        rects = {}
        frontier = []
        for t in comp:
            for r in rk[start[t]:start[t + 1]]:
                a, b = T0[r], T1[r]
                if (a == t or b == t) and not used[a] and not used[b]:
                    key = (1 << local[a]) | (1 << local[b])
                    if key not in rects:
                        p = _bare_seed(g, a, b, corners[4 * r:4 * r + 4])
                        rects[key] = p
                        frontier.append(p)
        over = False
        while frontier and not over:
            p = frontier.pop()
            for q in _children(g, p):
                key = 0
                for t in _tris(q):
                    key |= 1 << local[t]
                if key not in rects:
                    rects[key] = q
                    frontier.append(q)
                    if len(rects) > rect_cap:
                        over = True
                        break
        if over:
            st[3] += 1
            out.extend(origp)
            continue
        keys = [k for k in rects if k.bit_count() >= 2 * minq]
        values = [alpha * k.bit_count() - 1.0 for k in keys]
        # incumbent: the original small patches
        ival = 0.0
        ichosen = []
        kidx = {k: i for i, k in enumerate(keys)}
        ok = True
        for p in origp:
            if p.quads < minq or alpha * 2 * p.quads <= 1:
                continue
            key = 0
            for t in _tris(p):
                key |= 1 << local[t]
            if key not in kidx:
                ok = False
                break
            ichosen.append(kidx[key])
            ival += values[kidx[key]]
        if not ok:
            ival, ichosen = -1.0, []
        val, chosen, nodes = _pack(len(comp), keys, values, (ival, ichosen), node_cap)
        st.append(nodes)
        if not ok and val < 0:
            out.extend(origp)
            continue
        if chosen != ichosen:
            st[1] += 1
            st[2] += len(origp) - len(chosen)
        out.extend(rects[keys[k]] for k in chosen)
    for p in out:
        for t in _tris(p):
            used[t] = 1
    if opts.get("verbose"):
        nodes = sorted(st[4:])
        print("zones", st[0], "changed", st[1], "saved", st[2], "overcap", st[3], "nodes", sum(nodes), nodes[-10:])
    return out


def _make(g, grid, cells, periodic):
    """A Growing for a grid whose cells are known (sides re-derived)."""
    T = g.T

    def edge(cell, u, v):
        for t in cell:
            tv = T[3 * t:3 * t + 3]
            if u in tv and v in tv:
                return (t, _edge_index(tv, u, v))
        raise AssertionError("side edge not in its cell")

    rows, cols = len(cells), len(cells[0])
    top = [edge(cells[0][j], grid[0][j], grid[0][j + 1]) for j in range(cols)]
    bottom = [edge(cells[-1][j], grid[-1][j], grid[-1][j + 1]) for j in range(cols)]
    left = [edge(cells[i][0], grid[i][0], grid[i + 1][0]) for i in range(rows)]
    right = [edge(cells[i][-1], grid[i][-1], grid[i + 1][-1]) for i in range(rows)]
    return Growing(grid, cells, periodic, [top, right, bottom, left])


def _peel(g, p, side):
    """(p without its outer row on side, that row's triangles), or None."""
    grid, cells = p.grid, p.cells
    if side in (TOP, BOTTOM):
        if len(cells) < 2:
            return None
        if side == TOP:
            row, grid2, cells2 = cells[0], grid[1:], cells[1:]
        else:
            row, grid2, cells2 = cells[-1], grid[:-1], cells[:-1]
        tris = [t for c in row for t in c]
    else:
        if len(cells[0]) < 2:
            return None
        j = 0 if side == LEFT else -1
        tris = [t for r in cells for t in r[j]]
        if side == LEFT:
            grid2, cells2 = [r[1:] for r in grid], [r[1:] for r in cells]
        else:
            grid2, cells2 = [r[:-1] for r in grid], [r[:-1] for r in cells]
    return _make(g, [r[:] for r in grid2], [r[:] for r in cells2], [False, False]), tris


def _zones2(g, topo, cand, grown, lim, opts):
    """Like _zones, but the big patches around a zone give up their outer row
    facing it and may take back any rows the zone offers (one variant each)."""
    alpha = opts.get("alpha", 1.0)
    maxzone = opts.get("maxzone", 120)
    maxpeel = opts.get("maxpeel", 12)
    rect_cap = opts.get("rect_cap", 3000)
    node_cap = opts.get("node_cap", 2000)
    used, NB = g.used, g.NB
    g.all_rows = False
    m = len(topo.tri)
    grown = list(grown)
    owner = [-1] * m
    for i, p in enumerate(grown):
        for t in _tris(p):
            owner[t] = i
        if p.quads <= lim:
            for t in _tris(p):
                used[t] = 0
    small = [p.quads <= lim for p in grown]
    T0 = cand.t[:, 0].tolist()
    T1 = cand.t[:, 1].tolist()
    corners = cand.corners.ravel().tolist()
    rk = np.concatenate([np.arange(len(T0)), np.arange(len(T0))])
    tt = np.concatenate([cand.t[:, 0], cand.t[:, 1]])
    o = np.lexsort((rk, tt))
    tt, rk = tt[o], rk[o]
    start = np.searchsorted(tt, np.arange(m + 1)).tolist()
    rk = rk.tolist()
    seen = bytearray(m)
    st = [0, 0, 0, 0, 0]
    settled = []

    def component(seeds):
        comp = []
        for t0 in seeds:
            if not seen[t0] and not used[t0]:
                seen[t0] = 1
                comp.append(t0)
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

    for t0 in range(m):
        if used[t0] or seen[t0]:
            continue
        comp = component([t0])
        if not any(owner[t] >= 0 and small[owner[t]] for t in comp) or len(comp) > maxzone:
            continue
        st[0] += 1
        # peel the big neighbours' rows facing the zone
        zset = set(comp)
        anchors = sorted({owner[NB[3 * t + k]] for t in comp for k in range(3)
                          if NB[3 * t + k] >= 0 and used[NB[3 * t + k]] and owner[NB[3 * t + k]] >= 0
                          and not small[owner[NB[3 * t + k]]]})
        peeled = {}
        for bi in anchors:
            b = grown[bi]
            if b.periodic[0] or b.periodic[1]:
                continue
            cur, ptris = b, []
            for side in range(4):
                sd = cur.sides[side]
                if len(sd) > maxpeel:
                    continue
                if any(NB[3 * t + k] in zset for t, k in sd):
                    got = _peel(g, cur, side)
                    if got is not None:
                        cur, tr = got
                        ptris.extend(tr)
            if ptris:
                peeled[bi] = (cur, ptris)
        extra = [t for _, (_, tr) in peeled.items() for t in tr]
        for t in extra:
            used[t] = 0
        for t in comp:
            seen[t] = 0
        for t in extra:
            seen[t] = 0
        comp2 = component(comp + extra)
        if len(comp2) > maxzone:
            for t in comp2:
                seen[t] = 0
            for t in extra:
                used[t] = 1
            peeled = {}
            comp2 = component(comp)
            st[4] += 1
        comp = comp2
        anchors = sorted(peeled)
        na = len(anchors)
        local = {t: na + i for i, t in enumerate(comp)}
        ring = [u for t in comp for u in NB[3 * t:3 * t + 3] if u >= 0 and not used[u] and u not in local]
        for u in ring:
            used[u] = 3
        rects = {}
        frontier = []
        for t in comp:
            for r in rk[start[t]:start[t + 1]]:
                a, b = T0[r], T1[r]
                if (a == t or b == t) and not used[a] and not used[b] and a in local and b in local:
                    key = (1 << local[a]) | (1 << local[b])
                    if key not in rects:
                        p = _bare_seed(g, a, b, corners[4 * r:4 * r + 4])
                        rects[key] = (p, -1)
                        frontier.append(p)
        over = False
        while frontier and not over:
            p = frontier.pop()
            for q in _children(g, p):
                key = 0
                for t in _tris(q):
                    key |= 1 << local[t]
                if key not in rects:
                    rects[key] = (q, -1)
                    frontier.append(q)
                    if len(rects) > rect_cap:
                        over = True
                        break
        for ai, bi in enumerate(anchors):
            core_p, _ = peeled[bi]
            core = set(_tris(core_p))
            bit = 1 << ai
            orig_key = bit
            for t in _tris(grown[bi]):
                if t not in core:
                    orig_key |= 1 << local[t]
            rects[orig_key] = (grown[bi], bi)
            if bit not in rects:
                rects[bit] = (core_p, bi)
            fr = [core_p]
            count = 0
            while fr and not over:
                p = fr.pop()
                kids = _children(g, p)
                for t in core:
                    used[t] = 1
                for q in kids:
                    key = bit
                    for t in _tris(q):
                        if t not in core:
                            key |= 1 << local[t]
                    if key not in rects:
                        rects[key] = (q, bi)
                        fr.append(q)
                        count += 1
                        if count > rect_cap:
                            over = True
                            break
        if over:
            st[3] += 1
        keys = list(rects)
        values = [alpha * (k.bit_count() - 1) if rects[k][1] >= 0 else alpha * k.bit_count() - 1.0 for k in keys]
        kidx = {k: i for i, k in enumerate(keys)}
        orig_small = sorted({owner[t] for t in comp if owner[t] >= 0 and small[owner[t]]})
        ichosen = []
        ok = True
        for i in orig_small:
            key = 0
            for t in _tris(grown[i]):
                if t not in local:
                    raise AssertionError(("missing", i, t, used[t], owner[t], seen[t], grown[i].quads, t in comp, len(comp)))
                key |= 1 << local[t]
            if key not in kidx:
                ok = False
                break
            ichosen.append(kidx[key])
        for ai, bi in enumerate(anchors):
            key = 1 << ai
            for t in _tris(grown[bi]):
                if t in local:
                    key |= 1 << local[t]
            ichosen.append(kidx[key])
        ival = sum(values[k] for k in ichosen) if ok else -INF
        must = (1 << na) - 1
        val, chosen, nodes = _pack(na + len(comp), keys, values, (ival, ichosen), node_cap, must)
        if not ok and val == -INF:
            raise AssertionError("no packing")
        if sorted(chosen) != sorted(ichosen):
            st[1] += 1
            st[2] += len(orig_small) - (len(chosen) - na)
        for t in comp:
            used[t] = 0
            owner[t] = -1
        for i in orig_small:
            grown[i] = None
        settled.extend(comp)
        for k in chosen:
            p, bi = rects[keys[k]]
            if bi >= 0:
                grown[bi] = p
                idx = bi
            else:
                grown.append(p)
                small.append(True)
                idx = len(grown) - 1
            for t in _tris(p):
                used[t] = 1
                owner[t] = idx
        for u in ring:
            if used[u] == 3:
                used[u] = 0
        # what the zone left over stays out of later zones
        for t in comp:
            if not used[t]:
                used[t] = 2
    for t in settled:
        if used[t] == 2:
            used[t] = 0
    if opts.get("verbose"):
        print("zones", st[0], "changed", st[1], "saved", st[2], "overcap", st[3], "toobig", st[4])
    return [p for p in grown if p is not None]


def adaptive_candidates(topo: Topology, q_max: float, phi_min: float, phi_floor: float = 2 * math.pi / 3,
                        feature_edges: int = 50) -> Candidates:
    """candidate_quads, except that a fold below phi_min which belongs to no
    feature line (a connected set of at least feature_edges such folds) is
    taken as noise and allowed down to phi_floor.

    Scanned meshes carry isolated folds that stop every patch crossing them;
    real creases (fandisk's) are long chains and stay patch boundaries.
    """
    from .quality import Q_DECIMALS, quad_quality
    et, ek = topo.edge_tri, topo.edge_local
    tri = topo.tri
    t0, t1 = et[:, 0], et[:, 1]
    k0, k1 = ek[:, 0], ek[:, 1]
    a = tri[t0, k0]
    b = tri[t0, (k0 + 1) % 3]
    c = tri[t0, (k0 + 2) % 3]
    d = tri[t1, (k1 + 2) % 3]
    q, convex = quad_quality(topo.points, a, b, c, d, phi_min)
    sharp = q == 2 * math.pi
    if sharp.any() and phi_floor < phi_min:
        q_floor, _ = quad_quality(topo.points, a, b, c, d, phi_floor)
        # connected sets of folds (sharing a vertex), by label propagation on vertices
        sa, sb = a[sharp], b[sharp]
        nv = len(topo.points)
        label = np.arange(nv)
        while True:
            m = np.minimum(label[sa], label[sb])
            new = label.copy()
            np.minimum.at(new, sa, m)
            np.minimum.at(new, sb, m)
            new = new[new]
            if np.array_equal(new, label):
                break
            label = new
        comp = label[sa]
        size = np.bincount(comp, minlength=nv)[comp]
        # vertices per set: a crease is a line (about one vertex per edge),
        # noise is a blob (many more edges than vertices)
        ends = np.unique(np.concatenate([np.stack([comp, sa], 1), np.stack([comp, sb], 1)]), axis=0)
        nverts = np.bincount(ends[:, 0], minlength=nv)[comp]
        feature = (size >= feature_edges) & (size <= LINE_RATIO * nverts)
        noise = np.flatnonzero(sharp)[~feature]
        q = q.copy()
        q[noise] = q_floor[noise]
    q = np.round(q, Q_DECIMALS)
    ok = convex & (q <= q_max)
    idx = np.flatnonzero(ok)
    order = idx[np.argsort(q[idx], kind="stable")]
    return Candidates(
        t=np.stack([t0[order], t1[order]], axis=1),
        corners=np.stack([a[order], d[order], b[order], c[order]], axis=1),
        q=q[order],
        k=np.stack([k0[order], k1[order]], axis=1),
        considered=len(q),
        refused=len(q) - len(idx),
    )
