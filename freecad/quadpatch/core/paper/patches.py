"""Rectilinear polygons -> rectangular patches of original vertices.

A polygon periodic along an axis is cut open along the grid line that breaks
the fewest cell adjacencies, dissected like any other polygon, and a rectangle
spanning the whole period is marked periodic there (its grid then repeats the
first row or column as its last).
"""
from __future__ import annotations

from typing import Callable, List, Tuple

import numpy as np

from .labelling import WIDTH, Polygon, key_positions
from ..model import Patch

Rect = Tuple[int, int, int, int]


# Polygons of at most this many quads take a plain-Python path: most polygons
# are small, and numpy's per-call overhead would dominate them.  Both paths
# are needed: numpy alone made the paper method a quarter slower on the cow,
# plain Python alone a tenth slower on the bunny.
SMALL_POLYGON = 64


def _small_polygon_patches(poly: Polygon, dissect, quad_tris, rep) -> List[Patch]:
    rc = [(divmod(k, WIDTH), q) for k, q in poly.cells.items()]
    r0 = min(r for (r, _), _ in rc)
    c0 = min(c for (_, c), _ in rc)
    h = max(r for (r, _), _ in rc) - r0 + 1
    w = max(c for (_, c), _ in rc) - c0 + 1
    mask = [[False] * w for _ in range(h)]
    qgrid = [[-1] * w for _ in range(h)]
    for (r, c), q in rc:
        mask[r - r0][c - c0] = True
        qgrid[r - r0][c - c0] = q
    points = poly.points
    base = r0 * WIDTH + c0
    patches = []
    for pr, pc, ph, pw in dissect(mask):
        grid = [[points[base + (pr + i) * WIDTH + pc + j] for j in range(pw + 1)] for i in range(ph + 1)]
        cells = [qgrid[pr + i][pc + j] for i in range(ph) for j in range(pw)]
        patches.append(Patch(grid=rep[np.array(grid, dtype=np.int64)],
                             triangles=quad_tris[cells].reshape(-1), periodic=(False, False)))
    return patches


def _seam(mask: np.ndarray, axis: int) -> int:
    """Grid line index s along axis (0..p-1) whose cut breaks fewest adjacencies."""
    m = np.moveaxis(mask, axis, 0)
    both = (m & np.roll(m, 1, axis=0)).sum(axis=1)  # both[s]: pairs across line s
    return int(np.argmin(both))


def polygon_patches(poly: Polygon, dissect: Callable[[np.ndarray], List[Rect]],
                    quad_tris: np.ndarray, rep: np.ndarray) -> List[Patch]:
    """Dissect one polygon into patches.

    quad_tris: (Q, 2) input triangles of each quad; rep: welded vertex -> input
    vertex index.
    """
    if not poly.period[0] and not poly.period[1] and len(poly.cells) <= SMALL_POLYGON:
        return _small_polygon_patches(poly, dissect, quad_tris, rep)
    keys = key_positions(np.fromiter(poly.cells.keys(), dtype=np.int64, count=len(poly.cells)))
    qids = np.fromiter(poly.cells.values(), dtype=np.int64, count=len(keys))
    origin = [0, 0]
    size = [0, 0]
    for axis in (0, 1):
        p = poly.period[axis]
        if p:
            origin[axis] = 0
            size[axis] = p
        else:
            origin[axis] = int(keys[:, axis].min())
            size[axis] = int(keys[:, axis].max()) - origin[axis] + 1
    mask = np.zeros(size, dtype=bool)
    local = keys - np.array(origin)
    mask[local[:, 0], local[:, 1]] = True
    shift = [0, 0]
    for axis in (0, 1):
        if poly.period[axis]:
            shift[axis] = _seam(mask, axis)
            mask = np.roll(mask, -shift[axis], axis=axis)
    qgrid = np.full(size, -1, dtype=np.int64)
    ul = (local - np.array(shift)) % np.array(size)
    qgrid[ul[:, 0], ul[:, 1]] = qids

    # Dense grid of vertex ids in the same (shifted, unrolled) frame as mask.
    pkeys = key_positions(np.fromiter(poly.points.keys(), dtype=np.int64, count=len(poly.points)))
    pvals = np.fromiter(poly.points.values(), dtype=np.int64, count=len(pkeys))
    psize = [size[a] if poly.period[a] else size[a] + 1 for a in (0, 1)]
    plocal = pkeys - np.array(origin)
    inside = np.all((plocal >= 0) & (plocal < np.array(psize)), axis=1)
    pgrid = np.full(psize, -1, dtype=np.int64)
    pl = (plocal[inside] - np.array(shift)) % np.array(psize)
    pgrid[pl[:, 0], pl[:, 1]] = pvals[inside]
    if poly.period[0]:
        pgrid = np.concatenate([pgrid, pgrid[:1]], axis=0)
    if poly.period[1]:
        pgrid = np.concatenate([pgrid, pgrid[:, :1]], axis=1)

    patches = []
    for r0, c0, h, w in dissect(mask):
        grid = pgrid[r0:r0 + h + 1, c0:c0 + w + 1]
        periodic = (bool(poly.period[0]) and h == poly.period[0],
                    bool(poly.period[1]) and w == poly.period[1])
        cells = qgrid[r0:r0 + h, c0:c0 + w].reshape(-1)
        patches.append(Patch(grid=rep[grid], triangles=quad_tris[cells].reshape(-1), periodic=periodic))
    return patches
