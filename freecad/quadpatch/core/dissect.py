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

# Masks whose bounding box of True cells has at most this many cells run in
# plain Python, where numpy's per-call overhead would dominate (crossovers
# measured on the polygons of the five sample meshes and on random blobs).
_SMALL_GREEDY = 2000
_SMALL_MIN = 400

PREFER = ("fewer-t", "short", None)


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
    else an array; a full crop comes back as its (h, w) shape, which both
    dissections answer with one rectangle.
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


# ---------------------------------------------------------------- minimum


def _independent_chords(nh: int, nv: int, adj: List[List[int]]) -> Tuple[List[bool], List[bool]]:
    """Which chords to keep: a largest set of pairwise non-touching chords.

    A horizontal and a vertical chord conflict when they cross or share an
    end (two chords of one direction never touch), so the conflict graph is
    bipartite and the largest conflict-free set is the complement of a
    minimum vertex cover, read off a maximum matching (Konig).  adj[a] lists
    the vertical chords that horizontal chord a touches, ascending.
    """
    match_h = [-1] * nh
    match_v = [-1] * nv
    # Greedy start, then one augmenting-path search per free vertex (Kuhn);
    # iterative so deep paths cannot hit the recursion limit.
    for a in range(nh):
        for b in adj[a]:
            if match_v[b] < 0:
                match_h[a], match_v[b] = b, a
                break
    for root in range(nh):
        if match_h[root] >= 0 or not adj[root]:
            continue
        visited = [False] * nv
        stack = [(root, 0)]
        via: List[int] = []  # via[k]: the vertical chord taken out of stack[k]
        while stack:
            a, pos = stack[-1]
            edges = adj[a]
            while pos < len(edges) and visited[edges[pos]]:
                pos += 1
            if pos == len(edges):
                stack.pop()
                if via:
                    via.pop()
                continue
            stack[-1] = (a, pos + 1)
            b = edges[pos]
            visited[b] = True
            via.append(b)
            if match_v[b] < 0:
                for (u, _), x in zip(stack, via):
                    match_h[u], match_v[x] = x, u
                break
            stack.append((match_v[b], 0))
    # Konig: Z = reachable from free horizontal chords by alternating paths;
    # keep horizontal chords in Z and vertical chords outside it.
    in_h = [False] * nh
    in_v = [False] * nv
    todo = [a for a in range(nh) if match_h[a] < 0]
    for a in todo:
        in_h[a] = True
    while todo:
        a = todo.pop()
        for b in adj[a]:
            if not in_v[b]:
                in_v[b] = True
                u = match_v[b]
                if u >= 0 and not in_h[u]:
                    in_h[u] = True
                    todo.append(u)
    return in_h, [not x for x in in_v]


def _chord_points(ch: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every grid point on the chords: (chord index, line, position along the line)."""
    length = ch[:, 2] - ch[:, 1] + 1
    which = np.repeat(np.arange(len(ch)), length)
    start = np.repeat(np.cumsum(length) - length, length)
    along = ch[which, 1] + np.arange(len(which)) - start
    return which, ch[which, 0], along


def _max_independent_chords(hch: np.ndarray, vch: np.ndarray, shape) -> Tuple[np.ndarray, np.ndarray]:
    """_independent_chords for chord arrays with rows (line, first point, last point).

    Vertical chords never share a point, so painting their ids on the grid
    and reading it along the horizontal chords finds every touching pair in
    time linear in the chords' length (all pairs would be quadratic).
    """
    nh, nv = len(hch), len(vch)
    if not nh or not nv:
        return np.ones(nh, dtype=bool), np.ones(nv, dtype=bool)
    paint = np.full(shape, -1, dtype=np.int64)
    which, col, row = _chord_points(vch)
    paint[row, col] = which
    which, row, col = _chord_points(hch)
    hit = paint[row, col]
    sel = hit >= 0
    hi, vi = which[sel], hit[sel]
    order = np.lexsort((vi, hi))
    adj: List[List[int]] = [[] for _ in range(nh)]
    for a, b in zip(hi[order].tolist(), vi[order].tolist()):
        adj[a].append(b)
    keep_h, keep_v = _independent_chords(nh, nv, adj)
    return np.array(keep_h, dtype=bool), np.array(keep_v, dtype=bool)


def _chords(edges: np.ndarray, concave: np.ndarray) -> np.ndarray:
    """Runs of interior edges along rows of ``edges`` that join two concave points.

    edges[line, k] says the unit edge k..k+1 on that grid line is interior;
    concave[line, k] says grid point k on that line is concave.  A run of
    interior edges passes only through points with all four cells present,
    so a concave point sees along the line exactly as far as its run goes.
    Returns rows (line, first point, last point).
    """
    lines, n = edges.shape
    pad = np.zeros((lines, n + 2), dtype=np.int8)
    pad[:, 1:-1] = edges
    step = np.diff(pad, axis=1)
    sl, sp = np.nonzero(step == 1)
    el, ep = np.nonzero(step == -1)  # both in row-major order: pairs line up
    ok = concave[sl, sp] & concave[el, ep]
    return np.stack([sl[ok], sp[ok], ep[ok]], axis=1)


def _rectangles_from_cuts(m: np.ndarray, hcut: np.ndarray, vcut: np.ndarray) -> List[Rect]:
    """Read the pieces off the cuts; each must be a rectangle.

    hcut[i, c]: the edge on horizontal grid line i above cell (i, c) is cut;
    vcut[r, j]: the edge on vertical grid line j left of cell (r, j) is cut.
    A piece's top-left cell is closed on its top and left, its width is the
    distance to the first closed right side, its height likewise downwards.
    """
    h, w = m.shape
    open_right = np.zeros_like(m)
    open_right[:, :-1] = m[:, :-1] & m[:, 1:] & ~vcut[:, 1:-1]
    open_down = np.zeros_like(m)
    open_down[:-1] = m[:-1] & m[1:] & ~hcut[1:-1]
    open_left = np.zeros_like(m)
    open_left[:, 1:] = open_right[:, :-1]
    open_up = np.zeros_like(m)
    open_up[1:] = open_down[:-1]
    rr, cc = np.nonzero(m & ~open_left & ~open_up)
    width = _runs_right(open_right)[rr, cc] + 1
    height = _runs_down(open_down)[rr, cc] + 1
    order = np.lexsort((cc, rr, -(width * height)))
    return [tuple(x) for x in np.stack([rr, cc, height, width], axis=1)[order].tolist()]


def min_rectangles(mask, prefer: Optional[str] = "fewer-t") -> List[Rect]:
    """A partition of the True cells into the fewest rectangles.

    Per 4-connected piece the optimum is R - L + 1 - H (R concave corners,
    H holes, L the largest set of pairwise non-touching chords joining two
    concave corners through the inside).  We cut along such a set of chords,
    then give every concave corner still unresolved one cut that runs until
    it meets the boundary or an earlier cut.  Grid points where two cells
    meet only at a corner have no inside edge at all and need no cut.

    ``prefer`` picks the direction of those single cuts, which does not
    change the count: ``"fewer-t"`` (default) prefers a cut ending on the
    boundary over one ending on another cut (that would make a T-junction
    between two patches), then the shorter; ``"short"`` takes the shorter;
    ``None`` always cuts vertically.  Returns ``(r0, c0, h, w)`` tuples,
    largest first, ties by (r0, c0).  Raises ``ValueError`` for a mask that
    is not 2-D booleans (or 0/1) or an unknown ``prefer``.
    """
    if prefer not in PREFER:
        raise ValueError(f"prefer must be one of {PREFER}, got {prefer!r}")
    prep = _prepared(mask, _SMALL_MIN)
    if prep is None:
        return []
    m, top, left = prep
    if isinstance(m, tuple):
        return [(top, left) + m]
    if isinstance(m, list):
        return _shifted(_min_small(m, prefer), top, left)
    return _shifted(_min_large(m, prefer), top, left)


def _min_large(m: np.ndarray, prefer: Optional[str]) -> List[Rect]:
    """min_rectangles for a validated, non-empty mask, vectorised where it pays."""
    h, w = m.shape
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = m
    # Grid point (i, j) has cells nw=(i-1, j-1), ne, sw, se around it.
    nw, ne, sw, se = pad[:-1, :-1], pad[:-1, 1:], pad[1:, :-1], pad[1:, 1:]
    count = nw.astype(np.int8) + ne + sw + se
    concave = count == 3
    hcut = np.zeros((h + 1, w), dtype=bool)
    vcut = np.zeros((h, w + 1), dtype=bool)
    if not concave.any():
        return _rectangles_from_cuts(m, hcut, vcut)

    # Interior edges: hedge[i, c] on horizontal line i between cells (i-1, c)
    # and (i, c); vedge[r, j] on vertical line j between (r, j-1) and (r, j).
    hedge = np.zeros((h + 1, w), dtype=bool)
    hedge[1:-1] = m[:-1] & m[1:]
    vedge = np.zeros((h, w + 1), dtype=bool)
    vedge[:, 1:-1] = m[:, :-1] & m[:, 1:]
    hch = _chords(hedge, concave)
    vch = _chords(vedge.T, concave.T)
    keep_h, keep_v = _max_independent_chords(hch, vch, (h + 1, w + 1))
    touched = np.zeros((h + 1, w + 1), dtype=bool)
    for i, a, b in hch[keep_h].tolist():
        hcut[i, a:b] = True
        touched[i, a:b + 1] = True
    for j, a, b in vch[keep_v].tolist():
        vcut[a:b, j] = True
        touched[a:b + 1, j] = True

    left_over = concave & ~touched
    if left_over.any():
        east = _runs_right(hedge)
        west = _runs_left(hedge)
        south = _runs_down(vedge)
        north = _runs_up(vedge)
        full = count == 4
        pi, pj = np.nonzero(left_over)
        missing_west = (~nw | ~sw)[pi, pj]
        missing_north = (~nw | ~ne)[pi, pj]
        for i, j, mw, mn in zip(pi.tolist(), pj.tolist(), missing_west.tolist(), missing_north.tolist()):
            if touched[i, j]:
                continue  # an earlier cut ended here and resolved it
            # Each option runs away from the missing cell until the first
            # point an earlier cut touches, else to the end of its run of
            # inside edges (never empty at a concave corner).
            if mw:
                seg = touched[i, j + 1:j + int(east[i, j]) + 1]
            else:
                seg = touched[i, j - int(west[i, j - 1]):j][::-1]
            h_len = int(seg.argmax()) + 1 if seg.any() else len(seg)
            h_t = bool(seg[h_len - 1] and full[i, j + h_len if mw else j - h_len])
            if mn:
                seg = touched[i + 1:i + int(south[i, j]) + 1, j]
            else:
                seg = touched[i - int(north[i - 1, j]):i, j][::-1]
            v_len = int(seg.argmax()) + 1 if seg.any() else len(seg)
            v_t = bool(seg[v_len - 1] and full[i + v_len if mn else i - v_len, j])
            if _choose_vertical(prefer, h_len, h_t, v_len, v_t):
                a, b = (i, i + v_len) if mn else (i - v_len, i)
                vcut[a:b, j] = True
                touched[a:b + 1, j] = True
            else:
                a, b = (j, j + h_len) if mw else (j - h_len, j)
                hcut[i, a:b] = True
                touched[i, a:b + 1] = True
    return _rectangles_from_cuts(m, hcut, vcut)


def _choose_vertical(prefer, h_len, h_t, v_len, v_t) -> bool:
    """Direction of the one cut at an unresolved concave corner (see min_rectangles)."""
    if prefer is None:
        return True
    if prefer == "short":
        return v_len <= h_len
    return (v_t, v_len) <= (h_t, h_len)


def _min_small(rows: List[List[bool]], prefer: Optional[str]) -> List[Rect]:
    """min_rectangles in plain Python, step for step the same as the numpy path.

    Polygons of a few quads are by far the most common and numpy's per-call
    cost would dominate them.
    """
    h, w = len(rows), len(rows[0])
    blank = [False] * (w + 2)
    pad = [blank] + [[False] + list(row) + [False] for row in rows] + [blank]
    # count[i][j]: cells around grid point (i, j); cell (r, c) is pad[r+1][c+1].
    count = [[pad[i][j] + pad[i][j + 1] + pad[i + 1][j] + pad[i + 1][j + 1] for j in range(w + 1)]
             for i in range(h + 1)]
    corners = []  # (i, j, dj, di): concave point, directions into the inside
    for i in range(h + 1):
        ci = count[i]
        for j in range(w + 1):
            if ci[j] == 3:
                dj = 1 if not (pad[i][j] and pad[i + 1][j]) else -1
                di = 1 if not (pad[i][j] and pad[i][j + 1]) else -1
                corners.append((i, j, dj, di))
    hcut = set()  # (i, c): edge on horizontal line i above cell (i, c)
    vcut = set()  # (r, j): edge on vertical line j left of cell (r, j)
    if corners:
        # How far each concave point sees inside along its two directions.
        reach = {}
        hch, vch = [], []
        for i, j, dj, di in corners:
            k = j
            while True:
                e = k if dj > 0 else k - 1
                if not (pad[i][e + 1] and pad[i + 1][e + 1]):
                    break
                k += dj
                if count[i][k] != 4:
                    break
            k2 = i
            while True:
                e = k2 if di > 0 else k2 - 1
                if not (pad[e + 1][j] and pad[e + 1][j + 1]):
                    break
                k2 += di
                if count[k2][j] != 4:
                    break
            reach[i, j] = (abs(k - j), abs(k2 - i))
            if dj > 0 and count[i][k] == 3:
                hch.append((i, j, k))
            if di > 0 and count[k2][j] == 3:
                vch.append((j, i, k2))
        vch.sort()
        adj = [[b for b, (j, c, d) in enumerate(vch) if a0 <= j <= a1 and c <= i <= d]
               for i, a0, a1 in hch]
        keep_h, keep_v = _independent_chords(len(hch), len(vch), adj)
        touched = set()
        for (i, a, b), keep in zip(hch, keep_h):
            if keep:
                hcut.update((i, c) for c in range(a, b))
                touched.update((i, c) for c in range(a, b + 1))
        for (j, a, b), keep in zip(vch, keep_v):
            if keep:
                vcut.update((r, j) for r in range(a, b))
                touched.update((r, j) for r in range(a, b + 1))
        for i, j, dj, di in corners:
            if (i, j) in touched:
                continue
            far_h, far_v = reach[i, j]
            h_len = far_h
            for k in range(1, far_h + 1):
                if (i, j + k * dj) in touched:
                    h_len = k
                    break
            end = j + h_len * dj
            h_t = (i, end) in touched and count[i][end] == 4
            v_len = far_v
            for k in range(1, far_v + 1):
                if (i + k * di, j) in touched:
                    v_len = k
                    break
            end = i + v_len * di
            v_t = (end, j) in touched and count[end][j] == 4
            if _choose_vertical(prefer, h_len, h_t, v_len, v_t):
                a = i if di > 0 else i - v_len
                vcut.update((r, j) for r in range(a, a + v_len))
                touched.update((r, j) for r in range(a, a + v_len + 1))
            else:
                a = j if dj > 0 else j - h_len
                hcut.update((i, c) for c in range(a, a + h_len))
                touched.update((i, c) for c in range(a, a + h_len + 1))
    out = []
    for r in range(h):
        row = pad[r + 1]
        above = pad[r]
        for c in range(w):
            if not row[c + 1]:
                continue
            if above[c + 1] and (r, c) not in hcut:
                continue
            if row[c] and (r, c) not in vcut:
                continue
            bw = 1
            while row[c + bw + 1] and (r, c + bw) not in vcut:
                bw += 1
            bh = 1
            while pad[r + bh + 1][c + 1] and (r + bh, c) not in hcut:
                bh += 1
            out.append((r, c, bh, bw))
    out.sort(key=lambda x: (-x[2] * x[3], x[0], x[1]))
    return out
