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

from typing import List, Optional

import numpy as np

from .state import INF, GrowthState, Growing, edge_index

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


def strip_from_sequence(state: GrowthState, seq) -> Optional[Growing]:
    """The 1xk patch whose cells pair seq as (s0, s1), (s2, s3), ..., or None
    when that is no valid strip: a pair that is not a candidate quad, a rung
    that is not shared, or a vertex twice in the grid."""
    T, NB, Q, OPP = state.tri, state.nbr, state.quality, state.opposite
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

    if k == 1:
        q = quads[0]
        rungs[0] = (q[3], q[0])                 # c - x, a side in s0
        rungs[1] = _opposite_side(q, rungs[0])
    else:
        rungs[0] = _opposite_side(quads[0], rungs[1])
        rungs[k] = _opposite_side(quads[k - 1], rungs[k - 1])
        if rungs[0] is None or rungs[k] is None:
            return None
    sides = _strip_sides(quads, rungs)
    if sides is None:
        return None
    top, bot = sides
    allv = top + bot
    if len(set(allv)) != len(allv):
        return None
    cells = [[(seq[2 * j], seq[2 * j + 1]) for j in range(k)]]
    return growing_from([top, bot], cells, T)


def _opposite_side(q, r):
    """The side of the quad q (cyclic corners) opposite its side r, or None if r is no side of q."""
    s = [(q[i], q[(i + 1) % 4]) for i in range(4)]
    for i in range(4):
        if set(s[i]) == set(r):
            return s[(i + 2) % 4]
    return None


def _strip_sides(quads, rungs):
    """(top, bottom) vertex rows of the strip whose cells are quads (cyclic
    corners) and whose rungs (k + 1 vertex pairs) separate them, or None
    where a cell's top and bottom are not sides of it."""
    top = [rungs[0][0]]
    bot = [rungs[0][1]]
    for j, q in enumerate(quads):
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
    return top, bot


def growing_from(grid, cells, T) -> Growing:
    """A Growing with its side bookkeeping derived from grid and cells."""
    m, n = len(cells), len(cells[0])

    def inner(i, j, p, q):
        for t in cells[i][j]:
            tv = T[3 * t:3 * t + 3]
            if p in tv and q in tv:
                return (t, edge_index(T, t, p, q))
        raise AssertionError("side edge not in its cell")

    top = [inner(0, j, grid[0][j], grid[0][j + 1]) for j in range(n)]
    bottom = [inner(m - 1, j, grid[m][j], grid[m][j + 1]) for j in range(n)]
    left = [inner(i, 0, grid[i][0], grid[i + 1][0]) for i in range(m)]
    right = [inner(i, n - 1, grid[i][n], grid[i + 1][n]) for i in range(m)]
    return Growing([list(r) for r in grid], [list(r) for r in cells], [False, False], [top, right, bottom, left])


def _free_triangles(used):
    return np.flatnonzero(np.frombuffer(bytes(used), dtype=np.uint8) == 0).tolist()


class _Strips:
    """Patches, triangle owners and strip sequences, changed and undone in
    place; state.used follows every change.

    owner: (M,) index in grown of the patch holding each triangle, or -1;
    seqs: patch index -> its strip_sequence, or False for no strip (made on
    first use).
    """

    def __init__(self, state: GrowthState, grown: List[Growing]):
        self.state = state
        self.grown = grown
        self.owner = [-1] * len(state.used)
        for i, p in enumerate(grown):
            for t in p.tris():
                self.owner[t] = i
        self.seqs = {}

    def seq(self, i):
        """Patch i's strip sequence, or None when it is no strip."""
        s = self.seqs.get(i)
        if s is None:
            s = strip_sequence(self.grown[i], self.state.nbr)
            self.seqs[i] = s if s is not None else False
        return s or None

    def free(self, t):
        return t >= 0 and not self.state.used[t]


class _Augmenter(_Strips):
    """The augmenting-path search of :func:`augment` over one set of patches."""

    def __init__(self, state: GrowthState, grown: List[Growing]):
        super().__init__(state, grown)
        self.budget = 0             # search nodes used from the current start

    def extend_with(self, x, y):
        """(index, strip, sequence) laying the free pair (x, y) at the end of a strip next to it, or None."""
        NB, owner = self.state.nbr, self.owner
        for u, v in ((x, y), (y, x)):
            for e in range(3):
                z = NB[3 * u + e]
                if z < 0 or z == v:
                    continue
                i = owner[z]
                if i < 0:
                    continue
                s = self.seq(i)
                if s is None:
                    continue
                if z == s[0]:
                    new = [v, u] + s
                elif z == s[-1]:
                    new = s + [u, v]
                else:
                    continue
                p = strip_from_sequence(self.state, new)
                if p is not None:
                    return i, p, new
        return None

    def commit(self, changes):
        """Apply an augmenting path's strip changes (index -1: a new patch)."""
        grown, owner, used = self.grown, self.owner, self.state.used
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
            self.seqs[i] = s
            for t in p.tris():
                owner[t] = i
                used[t] = 1

    def ending(self, x, path, allow):
        """path completed by a free partner of the free triangle x, or None."""
        NB, Q, base = self.state.nbr, self.state.quality, 3 * x
        for e in range(3):
            y = NB[base + e]
            if Q[base + e] == INF or not self.free(y):
                continue
            got = self.extend_with(x, y)
            if got is not None:
                return path + [got]
            if allow:
                p = strip_from_sequence(self.state, [x, y])
                if p is not None:
                    return path + [(-1, p, [x, y])]
        return None

    def search(self, x, depth, path, allow):
        """Augmenting path from the free triangle x; path holds the strip
        changes so far as (index, new strip, new sequence), already applied
        to owner and used (so a triangle a shift took is not free, and one it
        freed is)."""
        self.budget += 1
        if self.budget > NODES_PER_START:
            return None
        got = self.ending(x, path, allow)
        if got is not None or depth >= MAX_SHIFTS:
            return got
        NB, Q, owner, used, base = self.state.nbr, self.state.quality, self.owner, self.state.used, 3 * x
        for e in range(3):
            y = NB[base + e]
            if y < 0 or Q[base + e] == INF:
                continue
            i = owner[y]
            if i < 0 or any(c[0] == i for c in path):
                continue
            s = self.seq(i)
            if s is None:
                continue
            if y == s[0]:
                new, f = [x] + s[:-1], s[-1]
            elif y == s[-1]:
                new, f = s[1:] + [x], s[0]
            else:
                continue
            p = strip_from_sequence(self.state, new)
            if p is None:
                continue
            # tentatively apply: x taken by strip i, f freed
            old_seq = self.seqs[i]
            self.seqs[i] = new
            owner[x], used[x], owner[f], used[f] = i, 1, -1, 0
            got = self.search(f, depth + 1, path + [(i, p, new)], allow)
            owner[f], used[f], owner[x], used[x] = i, 1, -1, 0
            self.seqs[i] = old_seq
            if got is not None:
                return got
        return None

    def round(self, allow, counts):
        """One pass over the leftover triangles in index order; the number of paths found."""
        gained = 0
        counts["rounds"] += 1
        for a in _free_triangles(self.state.used):
            if not self.free(a):
                continue
            self.budget = 0
            got = self.search(a, 0, [], allow)
            if got is None:
                continue
            counts["shifts"] += len(got) - 1
            if got[-1][0] < 0:
                counts["new_1x1"] += 1
            else:
                counts["extended"] += 1
            self.commit(got)
            gained += 1
        return gained


def augment(state: GrowthState, grown: List[Growing], allow_new: bool = False, stats=None) -> List[Growing]:
    """Cover leftover triangles two at a time by augmenting paths (see above).

    allow_new: a path may end in a new 1x1 patch where no strip can take its
    last pair.  state.used is kept up to date; grown is changed in place
    and returned.
    """
    paths = _Augmenter(state, grown)
    counts = {"extended": 0, "new_1x1": 0, "shifts": 0, "rounds": 0}
    for allow in ((False, True) if allow_new else (False,)):
        for _ in range(ROUNDS):
            if not paths.round(allow, counts):
                break
    if stats is not None:
        stats.update(counts)
    return grown


class _Merger(_Strips):
    """The strip joins of :func:`merge_strips`; alive[i] is False once patch i is joined into another."""

    def __init__(self, state: GrowthState, grown: List[Growing]):
        super().__init__(state, grown)
        self.alive = [True] * len(grown)
        self.joins = 0

    def free_next(self, t, avoid):
        """The free triangles across t's edges, except those in avoid."""
        NB = self.state.nbr
        for e in range(3):
            x = NB[3 * t + e]
            if self.free(x) and x not in avoid:
                yield x

    def join(self, i, s, S):
        """Join strip i (sequence s, S = s or s reversed) at the end S[-1]
        with a strip touching it there; True if one was joined."""
        NB, owner, used = self.state.nbr, self.owner, self.state.used
        for e in range(3):
            z = NB[3 * S[-1] + e]
            j = owner[z] if z >= 0 else -1
            if j < 0 or j == i:
                continue
            t = self.seq(j)
            if t is None or (z != t[0] and z != t[-1]):
                continue
            Tq = t if z == t[0] else t[::-1]
            tries = [S + Tq]
            tries += [[x] + S + Tq[:-1] for x in self.free_next(S[0], ())]
            tries += [S[1:] + Tq + [y] for y in self.free_next(Tq[-1], ())]
            tries += [[x] + S + Tq + [y] for x in self.free_next(S[0], ()) for y in self.free_next(Tq[-1], (x,))]
            tries.sort(key=lambda q: -len(q))     # prefer the join covering most
            for new in tries:
                p = strip_from_sequence(self.state, new)
                if p is None:
                    continue
                for tt in s + t:
                    owner[tt] = -1
                    used[tt] = 0
                for tt in new:
                    owner[tt] = i
                    used[tt] = 1
                self.grown[i] = p
                self.seqs[i] = new
                self.alive[j] = False
                self.seqs[j] = False
                self.joins += 1
                return True
        return False


def merge_strips(state: GrowthState, grown: List[Growing], stats=None) -> List[Growing]:
    """Join strips end to end: S + T as one strip, or re-paired shifted by
    one with a free triangle taken at one end and one freed at the other,
    or with free triangles taken at both ends.  Each join saves a patch and
    never lowers coverage; state.used is kept up to date."""
    merger = _Merger(state, grown)
    alive = merger.alive
    for _ in range(ROUNDS):
        changed = False
        for i in range(len(grown)):
            if not alive[i]:
                continue
            for end in (-1, 0):
                s = merger.seq(i)
                if s is None:
                    break
                if merger.join(i, s, s if end == -1 else s[::-1]):
                    changed = True
                    break
        if not changed:
            break
    if stats is not None:
        stats["joins"] = merger.joins
    return [p for p, a in zip(grown, alive) if a]
