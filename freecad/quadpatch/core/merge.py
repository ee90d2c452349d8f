"""Patch merging: two patches that share one whole side become one.

Growth stops at the same irregular vertices on both sides of a boundary, so
neighbours often meet along a full side; joining them lowers the patch count
without moving a vertex or changing a cell.  A join is refused when the
union would hold a vertex twice (patches that also touch elsewhere).
"""
from __future__ import annotations

from typing import List

import numpy as np

from .model import Patch


def _to_right(g: np.ndarray, c: np.ndarray, side: int):
    """Reorient so that side (0 top, 1 right, 2 bottom, 3 left) is the last column."""
    if side == 1:
        return g, c
    if side == 3:
        return g[:, ::-1], c[:, ::-1]
    if side == 0:
        return g.T[:, ::-1], c.transpose(1, 0, 2)[:, ::-1]
    return g.T, c.transpose(1, 0, 2)


def _sides(g: np.ndarray):
    return (g[0, :], g[:, -1], g[-1, :], g[:, 0])


def _key(line: np.ndarray):
    t = tuple(line.tolist())
    return t if t[0] <= t[-1] else t[::-1]


def merge_patches(patches: List[Patch]) -> List[Patch]:
    items = []
    for p in patches:
        m, n = p.shape
        items.append((p.grid, p.triangles.reshape(m, n, 2), p.periodic))
    alive = [True] * len(items)
    while True:
        index = {}
        for i, (g, _, per) in enumerate(items):
            if not alive[i] or any(per):
                continue
            for s, line in enumerate(_sides(g)):
                index.setdefault(_key(line), []).append((i, s))
        pairs = []
        for hits in index.values():
            if len(hits) == 2 and hits[0][0] != hits[1][0]:
                (i, si), (j, sj) = hits
                size = items[i][1].shape[0] * items[i][1].shape[1] + items[j][1].shape[0] * items[j][1].shape[1]
                pairs.append((-size, i, si, j, sj))
        pairs.sort()
        merged_any = False
        busy = set()
        for _, i, si, j, sj in pairs:
            if i in busy or j in busy:
                continue
            ga, ca = _to_right(items[i][0], items[i][1], si)
            gb, cb = _to_right(items[j][0], items[j][1], sj)
            gb, cb = gb[:, ::-1], cb[:, ::-1]           # shared side now first column
            if not np.array_equal(ga[:, -1], gb[:, 0]):
                gb, cb = gb[::-1], cb[::-1]
            g = np.hstack([ga, gb[:, 1:]])
            if len(np.unique(g)) != g.size:
                continue
            c = np.concatenate([ca, cb], axis=1)
            busy.update((i, j))
            alive[i] = alive[j] = False
            items.append((np.ascontiguousarray(g), np.ascontiguousarray(c), (False, False)))
            alive.append(True)
            merged_any = True
        if not merged_any:
            break
    return [Patch(grid=g, triangles=c.reshape(-1), periodic=per)
            for (g, c, per), a in zip(items, alive) if a]
