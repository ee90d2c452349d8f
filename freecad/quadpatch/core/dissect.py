"""Cutting a rectilinear polygon of grid cells into rectangles (patches).

A polygon is a 2-D bool ``mask`` (True = a quad is there); it may have holes
and several 4-connected pieces.  Every function returns ``(r0, c0, h, w)``
tuples that partition the True cells exactly, largest first, and the same
mask always gives the same list.

``greedy_rectangles`` is the paper's method (section 3.3) and stays
bit-for-bit reproducible because ``method="paper"`` must reproduce the paper.
``min_rectangles`` gives the fewest rectangles (issue 5: every patch becomes a
CAD face), by the chord/matching argument of Ferrari, Sankar & Sklansky and
Soltan & Gorpinevich.

Bad input raises ``ValueError`` with a one-sentence message; the caller's
mask is never modified.
"""
from __future__ import annotations

import heapq
from typing import List, Optional, Tuple

import numpy as np

Rect = Tuple[int, int, int, int]

__all__ = ["greedy_rectangles", "min_rectangles", "PREFER"]

# Below this many cells plain Python beats numpy's per-call overhead.
_SMALL_CELLS = 24

PREFER = ("fewer-t", "short", None)


def _as_mask(mask) -> np.ndarray:
    """The mask as a read-only-use bool array, or ValueError saying what is wrong."""
    m = np.asarray(mask)
    if m.ndim != 2:
        raise ValueError(f"mask must be a 2-D array of booleans, got {m.ndim} dimension(s)")
    if m.dtype != np.bool_:
        if m.dtype.kind not in "biuf":
            raise ValueError(f"mask must hold booleans or 0/1, got dtype {m.dtype}")
        if m.size and not np.isin(m, (0, 1)).all():
            raise ValueError("mask must hold only booleans or the numbers 0 and 1")
        m = m.astype(bool)
    return m


def _runs_right(m: np.ndarray) -> np.ndarray:
    """R[r, c] = number of consecutive True cells from (r, c) going right."""
    w = m.shape[1]
    idx = np.arange(w)
    stop = np.where(m, w, idx)
    nxt = np.minimum.accumulate(stop[:, ::-1], axis=1)[:, ::-1]
    return nxt - idx


def _runs_down(m: np.ndarray) -> np.ndarray:
    return _runs_right(m.T).T


def _runs_left(m: np.ndarray) -> np.ndarray:
    return _runs_right(m[:, ::-1])[:, ::-1]


def _runs_up(m: np.ndarray) -> np.ndarray:
    return _runs_right(m.T[:, ::-1])[:, ::-1].T


# ---------------------------------------------------------------- greedy


def _maximal_rectangles(m: np.ndarray) -> np.ndarray:
    """All maximal rectangles of the mask as rows (r0, c0, h, w).

    The greedy's largest rectangle is always maximal, and every rectangle in
    the mask lies inside a maximal one, so these seed the lazy search below.
    A maximal rectangle starts at a cell whose row above is shorter
    (otherwise it extends up) and whose column to the left is shorter
    (otherwise it extends left); from each such cell we walk down keeping the
    running minimum of the row lengths, all candidates in lock step.
    """
    h, w = m.shape
    run = _runs_right(m)
    down = _runs_down(m)
    padded = np.zeros((h + 1, w), dtype=run.dtype)
    padded[:h] = run
    above = np.zeros_like(run)
    above[1:] = run[:-1]
    left = np.zeros_like(down)
    left[:, 1:] = down[:, :-1]
    rr, cc = np.nonzero((run > above) & (down > left))
    ub = above[rr, cc]
    lb = left[rr, cc]
    width = run[rr, cc]
    found = []
    i = 0
    while len(rr):
        nxt = padded[rr + i + 1, cc]
        emit = (nxt < width) & (lb <= i)
        if emit.any():
            n = int(emit.sum())
            found.append(np.stack([rr[emit], cc[emit], np.full(n, i + 1), width[emit]], axis=1))
        width = np.minimum(width, nxt)
        keep = width > ub
        if not keep.all():
            rr, cc, ub, lb, width = rr[keep], cc[keep], ub[keep], lb[keep], width[keep]
        i += 1
    if not found:
        return np.zeros((0, 4), dtype=np.int64)
    return np.concatenate(found)


def _greedy_large(m: np.ndarray) -> List[Rect]:
    """Largest-first by a lazy best-first search over candidate rectangles.

    Heap entries are rectangles of the original mask ordered by the greedy's
    key (-area, r0, c0, -w).  Invariant: every rectangle still free lies in
    some entry, and an entry's key is never worse than any free rectangle it
    contains.  So the first popped entry that is itself free is exactly what
    a full rescan would pick.  An entry hit by a taken rectangle Q is
    replaced by its parts above, below, left and right of Q, which together
    contain every free rectangle it contained.
    """
    h, w = m.shape
    heap = [(-int(rh * rw), int(r), int(c), -int(rw), int(rh))
            for r, c, rh, rw in _maximal_rectangles(m).tolist()]
    heapq.heapify(heap)
    seen = {(e[1], e[2], e[4], -e[3]) for e in heap}
    owner = np.full((h, w), -1, dtype=np.int32)
    todo = int(m.sum())
    out: List[Rect] = []
    pop, push = heapq.heappop, heapq.heappush
    while todo:
        neg_area, r, c, neg_w, rh = pop(heap)
        rw = -neg_w
        sub = owner[r:r + rh, c:c + rw]
        k = int(sub.max())
        if k < 0:
            sub[...] = len(out)
            out.append((r, c, rh, rw))
            todo += neg_area
            continue
        qr, qc, qh, qw = out[k]
        qr1, qc1, r1, c1 = qr + qh, qc + qw, r + rh, c + rw
        parts = []
        if qr > r:
            parts.append((r, c, qr - r, rw))
        if qr1 < r1:
            parts.append((qr1, c, r1 - qr1, rw))
        if qc > c:
            parts.append((r, c, rh, qc - c))
        if qc1 < c1:
            parts.append((r, qc1, rh, c1 - qc1))
        for part in parts:
            if part not in seen:
                seen.add(part)
                push(heap, (-part[2] * part[3], part[0], part[1], -part[3], part[2]))
    return out


def _greedy_small(rows: List[List[bool]], todo: int) -> List[Rect]:
    """The same greedy as a direct rescan, for masks too small for numpy to pay."""
    h, w = len(rows), len(rows[0])
    rows = [list(row) for row in rows]
    out: List[Rect] = []
    while todo:
        run = []
        for row in rows:
            lens = [0] * (w + 1)
            for c in range(w - 1, -1, -1):
                if row[c]:
                    lens[c] = lens[c + 1] + 1
            run.append(lens)
        best_area, best = 0, None
        for r in range(h):
            lens = run[r]
            for c in range(w):
                width = lens[c]
                if not width or width * (h - r) <= best_area:
                    continue
                i = r
                while True:
                    # strict '>' keeps the smallest (r0, c0) and, at equal
                    # area, the wider rectangle that was seen first.
                    area = width * (i - r + 1)
                    if area > best_area:
                        best_area, best = area, (r, c, i - r + 1, width)
                    i += 1
                    if i == h or width * (h - r) <= best_area:
                        break
                    nxt = run[i][c]
                    if not nxt:
                        break
                    if nxt < width:
                        width = nxt
        r, c, bh, bw = best
        for i in range(r, r + bh):
            rows[i][c:c + bw] = [False] * bw
        out.append(best)
        todo -= best_area
    return out


def greedy_rectangles(mask) -> List[Rect]:
    """The paper's dissection: repeatedly take the largest rectangle left.

    Among all rectangles inside the remaining cells the one with most cells
    is taken; ties go to the smallest r0, then c0, then the wider one.  It is
    not minimal (the paper's Fig. 9 gives 3 where 2 suffice) but it is what
    ``method="paper"`` must reproduce.  Returns ``(r0, c0, h, w)`` tuples,
    largest first, that partition the True cells.  Raises ``ValueError`` for
    a mask that is not 2-D booleans (or 0/1).
    """
    m = _as_mask(mask)
    if not m.size:
        return []
    if m.size <= _SMALL_CELLS * 2:
        rows = m.tolist()
        todo = sum(map(sum, rows))
        return _greedy_small(rows, todo) if todo else []
    todo = int(np.count_nonzero(m))
    if not todo:
        return []
    if todo <= _SMALL_CELLS:
        r0, c0 = np.nonzero(m)
        top, lft = int(r0.min()), int(c0.min())
        sub = m[top:int(r0.max()) + 1, lft:int(c0.max()) + 1].tolist()
        return [(r + top, c + lft, h, w) for r, c, h, w in _greedy_small(sub, todo)]
    return _greedy_large(m)
