"""Quadrangulated areas, grown greedily best-Q-first (paper, section 3.2).

An area starts from the best quad not yet used and repeatedly takes the best
candidate quad that touches its outline.  Candidates are ranked once (rank =
position in the sorted candidate list, ties broken by input order), so the
priority queue holds plain ints and the result is fully deterministic.

Each candidate enters the queue at most once over the whole run: once popped
it is either taken or has a used triangle, and triangles never become free
again.  That keeps the Python loop to O(candidates) heap operations.
"""
from __future__ import annotations

from dataclasses import dataclass
from heapq import heappop, heappush

import numpy as np

from ..quality import Candidates, edge_ranks


@dataclass
class Areas:
    quads: np.ndarray        # (Q,) candidate ranks taken, in growth order
    area_start: np.ndarray   # (A+1,) quads[area_start[i]:area_start[i+1]] is area i


def grow_areas(cand: Candidates, nbr: np.ndarray) -> Areas:
    ntri = len(nbr)
    c = len(cand.q)
    if c == 0:
        return Areas(np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64))
    R = edge_ranks(cand, ntri).tolist()
    T0 = cand.t[:, 0].tolist()
    T1 = cand.t[:, 1].tolist()
    NB = nbr.ravel().tolist()       # flat: NB[3*t + k], the partner of R[3*t + k]
    used = bytearray(ntri)
    pushed = bytearray(c)
    taken = []
    take = taken.append
    area_start = [0]
    seed = 0
    while True:
        while seed < c and (used[T0[seed]] or used[T1[seed]]):
            seed += 1
        if seed == c:
            break
        heap = [seed]
        pushed[seed] = 1
        while heap:
            r = heappop(heap)
            a = T0[r]
            b = T1[r]
            if used[a] or used[b]:
                continue
            used[a] = 1
            used[b] = 1
            take(r)
            for n in (NB[3 * a], NB[3 * a + 1], NB[3 * a + 2], NB[3 * b], NB[3 * b + 1], NB[3 * b + 2]):
                if n < 0 or used[n]:
                    continue
                for i in range(3 * n, 3 * n + 3):
                    r2 = R[i]
                    if r2 >= 0 and not pushed[r2] and not used[NB[i]]:
                        pushed[r2] = 1
                        heappush(heap, r2)
        area_start.append(len(taken))
    return Areas(np.array(taken, dtype=np.int64), np.array(area_start, dtype=np.int64))
