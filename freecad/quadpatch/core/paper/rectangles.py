"""Cutting a rectilinear polygon of grid cells into rectangles: the paper's
largest-first greedy (section 3.3).

A polygon is a 2-D bool ``mask`` (True = a quad is there); it may have holes
and several 4-connected pieces.  ``greedy_rectangles`` returns ``(r0, c0, h,
w)`` tuples that partition the True cells exactly, largest first, and the
same mask always gives the same list: ``method="paper"`` must reproduce the
paper bit for bit.  It is not minimal (the paper's Fig. 9 gives 3 where 2
suffice); fewest rectangles is not what the paper method does.

The greedy has two front ends over one search (``_largest_first``): numpy
for large masks and plain Python for small ones, where numpy's per-call
overhead dominates; ``_SMALL_GREEDY`` is the crossover measured on the
polygons of the sample meshes and on random blobs, and a test checks that
both give the same rectangles.

Bad input raises ``ValueError`` with a one-sentence message; the caller's
mask is never modified.
"""
from __future__ import annotations

import heapq
from typing import List, Optional, Tuple

import numpy as np

Rect = Tuple[int, int, int, int]

__all__ = ["greedy_rectangles"]

# Masks whose bounding box of True cells has at most this many cells run in
# plain Python, where numpy's per-call overhead would dominate (the crossover
# measured on the polygons of the sample meshes and on random blobs).  Both
# front ends are needed: numpy alone made the paper method a third slower on
# the cow and a tenth on the bunny, plain Python alone a few percent slower on
# the bunny, more on larger polygons.
_SMALL_GREEDY = 2000


def _as_mask(mask) -> np.ndarray:
    """The mask as a bool array (never written to), or ValueError saying what is wrong."""
    try:
        m = np.asarray(mask)
    except (ValueError, TypeError):
        raise ValueError("mask must be a 2-D array of booleans, got a ragged or unreadable sequence") from None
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


def _largest_first(seeds: List[Rect], h: int, w: int, todo: int,
                   owner: Optional[np.ndarray] = None) -> List[Rect]:
    """Largest-first by a lazy best-first search over candidate rectangles.

    seeds: every maximal rectangle of the mask.  Heap entries are rectangles
    of the mask ordered by the greedy's key (-area, r0, c0, -w).  Invariant:
    every rectangle still free lies in some entry, and an entry's key is
    never worse than that of a free rectangle inside it.  So the first
    popped entry that is itself free is exactly what a full rescan would
    pick.  An entry hit by a taken rectangle Q is replaced by its parts
    above, below, left and right of Q, which together hold every free
    rectangle it held.  A full rescan per rectangle costs cells x rectangles.

    Which rectangle owns a cell is kept in lists (fast for short rectangles)
    and, if ``owner`` (an (h, w) int array of -1) is given, also there for
    checking tall rectangles in one numpy call.
    """
    heap = [(-rh * rw, r, c, -rw, rh) for r, c, rh, rw in seeds]
    heapq.heapify(heap)
    seen = set(seeds)
    rows = [[-1] * w for _ in range(h)]
    out: List[Rect] = []
    pop, push = heapq.heappop, heapq.heappush
    while todo:
        neg_area, r, c, neg_w, rh = pop(heap)
        rw = -neg_w
        c1 = c + rw
        if owner is not None and rh > 4:
            k = int(owner[r:r + rh, c:c1].max())
        else:
            k = -1
            for i in range(r, r + rh):
                k = max(rows[i][c:c1])
                if k >= 0:
                    break
        if k < 0:
            n = len(out)
            fill = [n] * rw
            for i in range(r, r + rh):
                rows[i][c:c1] = fill
            if owner is not None:
                owner[r:r + rh, c:c1] = n
            out.append((r, c, rh, rw))
            todo += neg_area
            continue
        qr, qc, qh, qw = out[k]
        qr1, qc1, r1 = qr + qh, qc + qw, r + rh
        if qr > r:
            part = (r, c, qr - r, rw)
            if part not in seen:
                seen.add(part)
                push(heap, (-part[2] * rw, r, c, neg_w, part[2]))
        if qr1 < r1:
            part = (qr1, c, r1 - qr1, rw)
            if part not in seen:
                seen.add(part)
                push(heap, (-part[2] * rw, qr1, c, neg_w, part[2]))
        if qc > c:
            part = (r, c, rh, qc - c)
            if part not in seen:
                seen.add(part)
                push(heap, (-rh * part[3], r, c, -part[3], rh))
        if qc1 < c1:
            part = (r, qc1, rh, c1 - qc1)
            if part not in seen:
                seen.add(part)
                push(heap, (-rh * part[3], r, qc1, -part[3], rh))
    return out


def _greedy_large(m: np.ndarray) -> List[Rect]:
    """The greedy with numpy finding the maximal rectangles and checking tall ones."""
    h, w = m.shape
    seeds = [tuple(x) for x in _maximal_rectangles(m).tolist()]
    owner = np.full((h, w), -1, dtype=np.int32)
    return _largest_first(seeds, h, w, int(np.count_nonzero(m)), owner)


def _row_runs(row: List[bool], w: int) -> List[int]:
    lens = [0] * (w + 1)
    for c in range(w - 1, -1, -1):
        if row[c]:
            lens[c] = lens[c + 1] + 1
    return lens


def _maximal_rectangles_py(rows: List[List[bool]]) -> Tuple[List[Rect], int]:
    """_maximal_rectangles in plain Python, and the number of True cells."""
    h, w = len(rows), len(rows[0])
    run = [_row_runs(row, w) for row in rows]
    run.append([0] * (w + 1))
    # down[r][c + 1]: True cells from (r, c) going down; down[r][0] = 0.
    down = [[0] * (w + 1) for _ in range(h + 1)]
    for r in range(h - 1, -1, -1):
        row, cur, nxt = rows[r], down[r], down[r + 1]
        for c in range(w):
            if row[c]:
                cur[c + 1] = nxt[c + 1] + 1
    seeds: List[Rect] = []
    todo = 0
    zero = run[h]
    for r in range(h):
        lens = run[r]
        above = run[r - 1] if r else zero
        dn = down[r]
        for c in range(w):
            width = lens[c]
            if not width:
                continue
            todo += 1
            ub = above[c]
            lb = dn[c]
            if width <= ub or dn[c + 1] <= lb:
                continue  # extends up or left: no maximal rectangle starts here
            i = r
            while True:
                nxt = run[i + 1][c]
                if nxt < width:
                    if i - r + 1 > lb:
                        seeds.append((r, c, i - r + 1, width))
                    if nxt <= ub:
                        break
                    width = nxt
                i += 1
    return seeds, todo


def _greedy_small(rows: List[List[bool]]) -> List[Rect]:
    """The greedy in plain Python, for masks where numpy's call overhead dominates."""
    seeds, todo = _maximal_rectangles_py(rows)
    return _largest_first(seeds, len(rows), len(rows[0]), todo)


def _prepared(mask, small: int):
    """The validated mask cropped to its True cells: (cells, top, left) or None if none.

    cells is a list of row lists when the crop has at most ``small`` cells,
    else an array; a full crop comes back as its (h, w) shape, which the greedy
    answers with one rectangle.
    """
    m = _as_mask(mask)
    if m.size <= small:
        rows = m.tolist()
        if not any(map(any, rows)):
            return None
        if all(map(all, rows)):
            return (len(rows), len(rows[0])), 0, 0
        return rows, 0, 0
    rows_any = m.any(axis=1)
    if not rows_any.any():
        return None
    cols_any = m.any(axis=0)
    top = int(rows_any.argmax())
    bottom = len(rows_any) - int(rows_any[::-1].argmax())
    left = int(cols_any.argmax())
    right = len(cols_any) - int(cols_any[::-1].argmax())
    sub = m[top:bottom, left:right]
    if sub.all():
        return sub.shape, top, left
    if sub.size <= small:
        return sub.tolist(), top, left
    return sub, top, left


def _shifted(rects: List[Rect], top: int, left: int) -> List[Rect]:
    if top or left:
        return [(r + top, c + left, h, w) for r, c, h, w in rects]
    return rects


def greedy_rectangles(mask) -> List[Rect]:
    """The paper's dissection: repeatedly take the largest rectangle left.

    Among all rectangles inside the remaining cells the one with most cells
    is taken; ties go to the smallest r0, then c0, then the wider one.  It is
    not minimal (the paper's Fig. 9 gives 3 where 2 suffice) but it is what
    ``method="paper"`` must reproduce.  Returns ``(r0, c0, h, w)`` tuples,
    largest first, that partition the True cells.  Raises ``ValueError`` for
    a mask that is not 2-D booleans (or 0/1).
    """
    prep = _prepared(mask, _SMALL_GREEDY)
    if prep is None:
        return []
    m, top, left = prep
    if isinstance(m, tuple):
        return [(top, left) + m]
    if isinstance(m, list):
        return _shifted(_greedy_small(m), top, left)
    return _shifted(_greedy_large(m), top, left)
