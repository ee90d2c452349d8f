"""(row, column) positions for quads: areas -> rectilinear polygons (paper 3.3).

Positions spread breadth-first from the best quad of an area.  A quad is only
placed where it keeps the polygon a true grid of mesh vertices: its cell is
free, and each of its corners lands on a grid point that is empty or already
holds that very vertex, while the vertex sits nowhere else.  That one check
covers the paper's two (two quads on one position, two positions for one quad)
and the ones it omits (a vertex twice in a patch, grid neighbours that are not
mesh neighbours).  Quads that fail wait for a later polygon of the same area.

Tubes and tori: when a corner's vertex is already on the grid exactly k
columns (or rows) away and the whole polygon stays consistent with positions
taken modulo k, the polygon becomes periodic along that axis instead of being
cut open.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

# Cell corners in cyclic order: top-left, top-right, bottom-right, bottom-left.
# Side i runs from corner i to corner i+1 and faces direction i.
CORNER = ((0, 0), (0, 1), (1, 1), (1, 0))
STEP = ((-1, 0), (0, 1), (1, 0), (0, -1))   # up, right, down, left
MIN_PERIOD = 3


@dataclass
class QuadSides:
    """Per taken quad: its four sides' neighbouring quads (same area only).

    corners[q] are welded vertex ids in cyclic order; side s joins corners s
    and s+1.  nbr[q, s] is the quad across side s or -1; nside[q, s] is that
    side's index in the neighbour; rev[q, s] is True when the neighbour runs
    along the shared edge the other way (both quads oriented alike).
    """

    corners: np.ndarray
    nbr: np.ndarray
    nside: np.ndarray
    rev: np.ndarray


def quad_sides(tri, tri_nbr, cand_t, cand_k, corners, quad_area) -> QuadSides:
    nq = len(corners)
    quad_of_tri = np.full(len(tri), -1, dtype=np.int64)
    qi = np.arange(nq)
    quad_of_tri[cand_t[:, 0]] = qi
    quad_of_tri[cand_t[:, 1]] = qi
    t0, t1 = cand_t[:, 0], cand_t[:, 1]
    k0, k1 = cand_k[:, 0], cand_k[:, 1]
    a, d, b, c = corners.T
    # t0 = (a, b, c) from its edge k0; sides b-c and c-a are its next edges.
    e2 = (k0 + 1) % 3
    e3 = (k0 + 2) % 3
    # t1 holds the diagonal as edge k1, running b->a (alike) or a->b (flipped).
    alike = tri[t1, k1] == b
    e0 = np.where(alike, (k1 + 1) % 3, (k1 + 2) % 3)   # side a-d
    e1 = np.where(alike, (k1 + 2) % 3, (k1 + 1) % 3)   # side d-b
    across = np.stack([tri_nbr[t1, e0], tri_nbr[t1, e1], tri_nbr[t0, e2], tri_nbr[t0, e3]], axis=1)
    nbr = np.where(across >= 0, quad_of_tri[np.maximum(across, 0)], -1)
    same = nbr >= 0
    same[same] = quad_area[nbr[same]] == np.repeat(quad_area[:, None], 4, axis=1)[same]
    nbr = np.where(same, nbr, -1)
    nside = np.full((nq, 4), -1, dtype=np.int64)
    rev = np.zeros((nq, 4), dtype=bool)
    for s in range(4):
        x = corners[:, s]
        y = corners[:, (s + 1) % 4]
        has = nbr[:, s] >= 0
        nc = corners[np.maximum(nbr[:, s], 0)]
        for j in range(4):
            p = nc[:, j]
            q = nc[:, (j + 1) % 4]
            fwd = has & (p == x) & (q == y)
            bwd = has & (p == y) & (q == x)
            nside[fwd | bwd, s] = j
            rev[bwd, s] = True
    nbr = np.where(nside >= 0, nbr, -1)
    return QuadSides(corners=corners, nbr=nbr, nside=nside, rev=rev)


@dataclass
class Polygon:
    """A rectilinear polygon: quads at grid cells, mesh vertices at grid points.

    Coordinates along a periodic axis are kept modulo its period.
    """

    cells: Dict[Tuple[int, int], int] = field(default_factory=dict)
    points: Dict[Tuple[int, int], int] = field(default_factory=dict)
    period: List[Optional[int]] = field(default_factory=lambda: [None, None])


class _Builder:
    def __init__(self, sides: QuadSides):
        self.C = sides.corners.tolist()
        self.N = sides.nbr.tolist()
        self.J = sides.nside.tolist()
        self.R = sides.rev.tolist()

    def label_area(self, quads: List[int], placed: bytearray, periodic: bool) -> List[Polygon]:
        """Split one area (quad ids, best first) into polygons."""
        polys = []
        for seed in quads:
            if placed[seed]:
                continue
            polys.append(self._grow(seed, placed, periodic))
        return polys

    def _grow(self, seed, placed, periodic) -> Polygon:
        C, N, J, R = self.C, self.N, self.J, self.R
        poly = Polygon()
        cells = poly.cells
        points = poly.points
        where = {}          # vertex -> grid point
        period = poly.period
        failed = set()
        queue = deque([(seed, 0, 0, 0, False)])
        while queue:
            q, r, c, rot, flip = queue.popleft()
            if placed[q]:
                continue
            while True:
                spots = self._spots(q, r, c, rot, flip, period)
                ok, clash = self._fits(q, spots, r, c, cells, points, where, period)
                if ok or not periodic or clash is None:
                    break
                if not self._try_period(clash, poly, where, failed):
                    ok = False
                    break
                cells, points = poly.cells, poly.points
                r, c = self._norm(r, c, period)
            if not ok:
                continue
            r, c = self._norm(r, c, period)
            placed[q] = 1
            cells[(r, c)] = q
            cq = C[q]
            for i in range(4):
                points[spots[i]] = cq[i]
                where[cq[i]] = spots[i]
            nq, jq, rq = N[q], J[q], R[q]
            for s in range(4):
                n = nq[s]
                if n < 0 or placed[n]:
                    continue
                d = (rot - s) % 4 if flip else (rot + s) % 4
                d2 = (d + 2) % 4
                j = jq[s]
                nflip = flip if rq[s] else not flip
                nrot = (d2 + j) % 4 if nflip else (d2 - j) % 4
                dr, dc = STEP[d]
                queue.append((n, r + dr, c + dc, nrot, nflip))
        return poly

    @staticmethod
    def _norm(r, c, period):
        pr, pc = period
        if pr:
            r %= pr
        if pc:
            c %= pc
        return r, c

    def _spots(self, q, r, c, rot, flip, period):
        out = []
        for i in range(4):
            k = (rot - i + 1) % 4 if flip else (rot + i) % 4
            dr, dc = CORNER[k]
            out.append(self._norm(r + dr, c + dc, period))
        return out

    def _fits(self, q, spots, r, c, cells, points, where, period):
        """(fits, clash): clash = (vertex's grid point, wanted grid point) for
        the first vertex already elsewhere, which may reveal a period."""
        if self._norm(r, c, period) in cells:
            return False, None
        clash = None
        cq = self.C[q]
        for i in range(4):
            v = cq[i]
            g = spots[i]
            have = points.get(g)
            at = where.get(v)
            if have is not None and have != v:
                return False, None
            if at is not None and at != g:
                if clash is None:
                    clash = (at, g)
                continue
        if clash is not None:
            return False, clash
        return True, None

    @staticmethod
    def _try_period(clash, poly: Polygon, where, failed) -> bool:
        (r0, c0), (r1, c1) = clash
        dr, dc = r1 - r0, c1 - c0
        if dr == 0 and dc != 0 and poly.period[1] is None:
            axis, p = 1, abs(dc)
        elif dc == 0 and dr != 0 and poly.period[0] is None:
            axis, p = 0, abs(dr)
        else:
            return False
        if p < MIN_PERIOD or (axis, p) in failed:
            return False

        def red(key):
            key = list(key)
            key[axis] %= p
            return tuple(key)

        new_points = {}
        for g, v in poly.points.items():
            g2 = red(g)
            if g2 in new_points:
                failed.add((axis, p))
                return False
            new_points[g2] = v
        new_cells = {}
        for g, q in poly.cells.items():
            g2 = red(g)
            if g2 in new_cells:
                failed.add((axis, p))
                return False
            new_cells[g2] = q
        poly.points = new_points
        poly.cells = new_cells
        poly.period[axis] = p
        for v, g in list(where.items()):
            where[v] = red(g)
        return True


def label_areas(sides: QuadSides, area_quads: List[List[int]], periodic: bool) -> List[Polygon]:
    builder = _Builder(sides)
    placed = bytearray(len(sides.corners))
    polys = []
    for quads in area_quads:
        polys.extend(builder.label_area(quads, placed, periodic))
    return polys
