"""Augmenting paths through strip patches: leftover triangles covered by
re-pairing the 1xk patches around them (matching theory, kept rectangular).

A 1xk patch is a zigzag of 2k triangles t0 .. t(2k-1) in which t(2i), t(2i+1)
share the diagonal of cell i and t(2i+1), t(2i+2) share the rung between
cells i and i+1.  Pairing it shifted by one -- (x, t0), (t1, t2), ... for a
free triangle x across a side of t0 -- is again a 1xk strip when every new
pair is a candidate quad (Q <= q_max) and the new rungs (the old diagonals)
make a grid of distinct vertices; it covers x and frees t(2k-1) instead.
Shifts chain: the freed triangle may lie at the end of another strip.  A
path ends where the triangle it frees (or the leftover one it started from)
meets a free partner y: the pair (x, y) is then laid as one more cell at the
end of a strip next to it (no new patch), or, where the price allows, as a
new 1x1 patch.  Every augmentation covers two more triangles.

Nothing is timed: paths are searched depth first to a fixed number of
shifts with a counted node budget, leftover triangles in index order, so the
result is deterministic.  Every strip made is re-checked from its triangles.
"""
from __future__ import annotations

import math
from typing import List, Optional

import numpy as np

from .direct import Grower, Growing, _edge_k

INF = math.inf
# Strip shifts on one augmenting path, and search nodes per leftover triangle.
MAX_SHIFTS = 6
NODES_PER_START = 400
# Rounds over all leftover triangles (a round can open paths for the next).
ROUNDS = 3


def _adjacent_edge(NB, a, b):
    """Local edge of a across which b lies, or -1."""
    base = 3 * a
    for e in range(3):
        if NB[base + e] == b:
            return e
    return -1


def strip_sequence(p: Growing, NB) -> Optional[list]:
    """Triangles of a non-periodic 1xk (or kx1) patch in zigzag order, or None."""
    if p.periodic[0] or p.periodic[1]:
        return None
    cells = p.cells
    if len(cells) == 1:
        line = list(cells[0])
    elif len(cells[0]) == 1:
        line = [row[0] for row in cells]
    else:
        return None
    seq = []
    k = len(line)
    for i, (a, b) in enumerate(line):
        if k == 1:
            seq += [a, b]
            break
        if i + 1 < k:
            na, nb = line[i + 1]
            # the second triangle of this cell touches the next cell
            if _adjacent_edge(NB, b, na) >= 0 or _adjacent_edge(NB, b, nb) >= 0:
                seq += [a, b]
            else:
                seq += [b, a]
        else:
            prev = seq[-1]
            seq += [a, b] if _adjacent_edge(NB, prev, a) >= 0 else [b, a]
    return seq


def strip_from_sequence(g: Grower, seq) -> Optional[Growing]:
    """The 1xk patch whose cells pair seq as (s0, s1), (s2, s3), ..., or None
    when that is no valid strip: a pair that is not a candidate quad, a rung
    that is not shared, or a vertex twice in the grid."""
    T, NB, Q, OPP = g.T, g.NB, g.Q, g.OPP
    n = len(seq)
    if n < 2 or n % 2 or len(set(seq)) != n:
        return None
    k = n // 2
    quads = []                                  # cyclic corners x, d, y, c per cell
    for j in range(k):
        a, b = seq[2 * j], seq[2 * j + 1]
        e = _adjacent_edge(NB, a, b)
        if e < 0 or Q[3 * a + e] == INF:
            return None
        x, y, c = T[3 * a + e], T[3 * a + (e + 1) % 3], T[3 * a + (e + 2) % 3]
        quads.append((x, OPP[3 * a + e], y, c))
    rungs = [None] * (k + 1)
    for j in range(1, k):
        a, b = seq[2 * j - 1], seq[2 * j]
        e = _adjacent_edge(NB, a, b)
        if e < 0:
            return None
        rungs[j] = (T[3 * a + e], T[3 * a + (e + 1) % 3])

    def sides(q):
        return [(q[i], q[(i + 1) % 4]) for i in range(4)]

    def opposite(q, r):
        s = sides(q)
        for i in range(4):
            if set(s[i]) == set(r):
                return s[(i + 2) % 4]
        return None

    if k == 1:
        q = quads[0]
        rungs[0] = (q[3], q[0])                 # c - x, a side in s0
        rungs[1] = opposite(q, rungs[0])
    else:
        rungs[0] = opposite(quads[0], rungs[1])
        rungs[k] = opposite(quads[k - 1], rungs[k - 1])
        if rungs[0] is None or rungs[k] is None:
            return None
    top = [rungs[0][0]]
    bot = [rungs[0][1]]
    for j in range(k):
        q = quads[j]
        i = q.index(top[-1]) if top[-1] in q else -1
        if i < 0 or bot[-1] not in q:
            return None
        nxt = q[(i + 1) % 4] if q[(i - 1) % 4] == bot[-1] else (q[(i - 1) % 4] if q[(i + 1) % 4] == bot[-1] else None)
        if nxt is None or nxt not in rungs[j + 1]:
            return None
        other = rungs[j + 1][1] if rungs[j + 1][0] == nxt else rungs[j + 1][0]
        # the bottom side of the cell must be a side too
        ib = q.index(bot[-1])
        if other not in (q[(ib + 1) % 4], q[(ib - 1) % 4]) or other == nxt:
            return None
        top.append(nxt)
        bot.append(other)
    allv = top + bot
    if len(set(allv)) != len(allv):
        return None
    cells = [[(seq[2 * j], seq[2 * j + 1]) for j in range(k)]]
    return growing_from([top, bot], cells, T)


def growing_from(grid, cells, T) -> Growing:
    """A Growing with its side bookkeeping derived from grid and cells."""
    m, n = len(cells), len(cells[0])

    def inner(i, j, p, q):
        for t in cells[i][j]:
            tv = T[3 * t:3 * t + 3]
            if p in tv and q in tv:
                return (t, _edge_k(T, t, p, q))
        raise AssertionError("side edge not in its cell")

    top = [inner(0, j, grid[0][j], grid[0][j + 1]) for j in range(n)]
    bottom = [inner(m - 1, j, grid[m][j], grid[m][j + 1]) for j in range(n)]
    left = [inner(i, 0, grid[i][0], grid[i + 1][0]) for i in range(m)]
    right = [inner(i, n - 1, grid[i][n], grid[i + 1][n]) for i in range(m)]
    return Growing([list(r) for r in grid], [list(r) for r in cells], [False, False], [top, right, bottom, left])


def _free_triangles(used):
    return np.flatnonzero(np.frombuffer(bytes(used), dtype=np.uint8) == 0).tolist()


class _State:
    """Patches, triangle owners and free flags, changed and undone in place."""

    def __init__(self, g: Grower, grown: List[Growing]):
        self.g = g
        self.grown = grown
        m = len(g.T) // 3
        self.owner = [-1] * m
        for i, p in enumerate(grown):
            for t in p.tris():
                self.owner[t] = i
        self.seqs = {}

    def seq(self, i):
        s = self.seqs.get(i)
        if s is None:
            s = strip_sequence(self.grown[i], self.g.NB)
            self.seqs[i] = s if s is not None else False
        return s or None


def augment(g: Grower, grown: List[Growing], allow_new: bool = False, stats=None) -> List[Growing]:
    """Cover leftover triangles two at a time by augmenting paths (see above).

    allow_new: a path may end in a new 1x1 patch where no strip can take its
    last pair.  g.used is kept up to date.
    """
    NB, Q, used = g.NB, g.Q, g.used
    st = _State(g, grown)
    owner = st.owner
    counts = {"extended": 0, "new_1x1": 0, "shifts": 0, "rounds": 0}

    def free(t):
        return t >= 0 and not used[t]

    def extend_with(x, y):
        """Lay the free pair (x, y) at the end of a strip next to it."""
        for u, v in ((x, y), (y, x)):
            for e in range(3):
                z = NB[3 * u + e]
                if z < 0 or z == v:
                    continue
                i = owner[z]
                if i < 0:
                    continue
                s = st.seq(i)
                if s is None:
                    continue
                if z == s[0]:
                    new = [v, u] + s
                elif z == s[-1]:
                    new = s + [u, v]
                else:
                    continue
                p = strip_from_sequence(g, new)
                if p is not None:
                    return i, p, new
        return None

    def commit(changes):
        final = {}
        for i, p, s in changes:
            final[i] = (p, s)            # a later change of the same strip wins
        for i in final:
            if i >= 0:
                for t in grown[i].tris():
                    if owner[t] == i:
                        owner[t] = -1
                        used[t] = 0
        for i, (p, s) in final.items():
            if i < 0:
                i = len(grown)
                grown.append(p)
            else:
                grown[i] = p
            st.seqs[i] = s
            for t in p.tris():
                owner[t] = i
                used[t] = 1

    budget = [0]

    def search(x, depth, path, allow):
        """Augmenting path from the free triangle x; path holds the strip
        changes so far as (index, new strip, new sequence), already applied
        to owner and used (so a triangle a shift took is not free, and one it
        freed is)."""
        budget[0] += 1
        if budget[0] > NODES_PER_START:
            return None
        base = 3 * x
        # terminal: a free partner
        for e in range(3):
            y = NB[base + e]
            if Q[base + e] == INF or not free(y):
                continue
            got = extend_with(x, y)
            if got is not None:
                return path + [got]
            if allow:
                p = strip_from_sequence(g, [x, y])
                if p is not None:
                    return path + [(-1, p, [x, y])]
        if depth >= MAX_SHIFTS:
            return None
        for e in range(3):
            y = NB[base + e]
            if y < 0 or Q[base + e] == INF:
                continue
            i = owner[y]
            if i < 0 or any(c[0] == i for c in path):
                continue
            s = st.seq(i)
            if s is None:
                continue
            if y == s[0]:
                new = [x] + s[:-1]
                f = s[-1]
            elif y == s[-1]:
                new = s[1:] + [x]
                f = s[0]
            else:
                continue
            p = strip_from_sequence(g, new)
            if p is None:
                continue
            # tentatively apply: x taken by strip i, f freed
            old_seq = st.seqs[i]
            st.seqs[i] = new
            owner[x] = i
            used[x] = 1
            owner[f] = -1
            used[f] = 0
            got = search(f, depth + 1, path + [(i, p, new)], allow)
            owner[f] = i
            used[f] = 1
            owner[x] = -1
            used[x] = 0
            st.seqs[i] = old_seq
            if got is not None:
                return got
        return None

    try:
        for allow in ((False, True) if allow_new else (False,)):
            for _ in range(ROUNDS):
                gained = 0
                counts["rounds"] += 1
                for a in _free_triangles(used):
                    if not free(a):
                        continue
                    budget[0] = 0
                    got = search(a, 0, [], allow)
                    if got is None:
                        continue
                    counts["shifts"] += len(got) - 1
                    if got[-1][0] < 0:
                        counts["new_1x1"] += 1
                    else:
                        counts["extended"] += 1
                    commit(got)
                    gained += 1
                if not gained:
                    break
    finally:
        del search  # a recursive closure is a reference cycle, and decompose() runs with the collector paused
    if stats is not None:
        stats.update(counts)
    return grown


def merge_strips(g: Grower, grown: List[Growing], stats=None) -> List[Growing]:
    """Join strips end to end: S + T as one strip, or re-paired shifted by
    one with a free triangle taken at one end and one freed at the other,
    or with free triangles taken at both ends.  Each join saves a patch and
    never lowers coverage; g.used is kept up to date."""
    NB, used = g.NB, g.used
    st = _State(g, grown)
    owner = st.owner
    alive = [True] * len(grown)
    joins = 0

    def free(t):
        return t >= 0 and not used[t]

    def free_next(t, avoid):
        for e in range(3):
            x = NB[3 * t + e]
            if free(x) and x not in avoid:
                yield x

    for _ in range(ROUNDS):
        changed = False
        for i in range(len(grown)):
            if not alive[i]:
                continue
            done = False
            for end in (-1, 0):
                s = st.seq(i)
                if s is None:
                    break
                S = s if end == -1 else s[::-1]
                for e in range(3):
                    z = NB[3 * S[-1] + e]
                    j = owner[z] if z >= 0 else -1
                    if j < 0 or j == i:
                        continue
                    t = st.seq(j)
                    if t is None or (z != t[0] and z != t[-1]):
                        continue
                    Tq = t if z == t[0] else t[::-1]
                    tries = [S + Tq]
                    tries += [[x] + S + Tq[:-1] for x in free_next(S[0], ())]
                    tries += [S[1:] + Tq + [y] for y in free_next(Tq[-1], ())]
                    tries += [[x] + S + Tq + [y] for x in free_next(S[0], ()) for y in free_next(Tq[-1], (x,))]
                    # prefer the join covering most
                    tries.sort(key=lambda q: -len(q))
                    for new in tries:
                        p = strip_from_sequence(g, new)
                        if p is None:
                            continue
                        for tt in s + t:
                            owner[tt] = -1
                            used[tt] = 0
                        for tt in new:
                            owner[tt] = i
                            used[tt] = 1
                        grown[i] = p
                        st.seqs[i] = new
                        alive[j] = False
                        st.seqs[j] = False
                        joins += 1
                        done = changed = True
                        break
                    if done:
                        break
                if done:
                    break
        if not changed:
            break
    if stats is not None:
        stats["joins"] = joins
    return [p for p, a in zip(grown, alive) if a]
