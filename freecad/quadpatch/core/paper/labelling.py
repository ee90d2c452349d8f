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

from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

# Cell corners in cyclic order: top-left, top-right, bottom-right, bottom-left.
# Side i runs from corner i to corner i+1 and faces direction i.
CORNER = ((0, 0), (0, 1), (1, 1), (1, 0))
STEP = ((-1, 0), (0, 1), (1, 0), (0, -1))   # up, right, down, left
MIN_PERIOD = 3
# A polygon stops trying to close after this many failed periods (each try
# costs O(polygon); around irregular vertices small false "wraps" abound).
MAX_PERIOD_TRIES = 8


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


# Grid positions are packed into one int, (r + BIAS) * WIDTH + (c + BIAS):
# cheaper to hash and to shift than (r, c) tuples in the hot loop.
WIDTH = 1 << 31
BIAS = 1 << 30


def position_key(r, c):
    """The packed key of grid position (r, c)."""
    return (r + BIAS) * WIDTH + (c + BIAS)


def key_positions(keys: np.ndarray) -> np.ndarray:
    """(K,) packed keys -> (K, 2) int rows and columns."""
    keys = np.asarray(keys, dtype=np.int64)
    return np.stack([keys // WIDTH - BIAS, keys % WIDTH - BIAS], axis=1)


@dataclass
class Polygon:
    """A rectilinear polygon: quads at grid cells, mesh vertices at grid points.

    Keys are packed positions (see :func:`position_key`); along a periodic axis they
    are kept modulo its period.
    """

    cells: Dict[int, int] = field(default_factory=dict)
    points: Dict[int, int] = field(default_factory=dict)
    period: List[Optional[int]] = field(default_factory=lambda: [None, None])


def _frame_tables():
    """Lookup tables over frames f = 2*rot + flip (8 ways to lay a quad on a cell).

    OFFS[f][i]: packed offset of the quad's corner i from its cell.
    MOVE[f*32 + 8*s + 2*j + rev]: (neighbour's frame, packed step) for the quad
    across side s, entered by its side j, running the shared edge the other
    way (rev) or the same way.
    """
    offs = []
    for f in range(8):
        rot, flip = divmod(f, 2)
        offs.append(tuple(position_key(*CORNER[(rot - i + 1) % 4 if flip else (rot + i) % 4]) - position_key(0, 0)
                          for i in range(4)))
    move = []
    for f in range(8):
        rot, flip = divmod(f, 2)
        for s in range(4):
            d = (rot - s) % 4 if flip else (rot + s) % 4
            d2 = (d + 2) % 4
            for j in range(4):
                for rev in (0, 1):
                    nflip = flip if rev else 1 - flip
                    nrot = (d2 + j) % 4 if nflip else (d2 - j) % 4
                    move.append((2 * nrot + nflip, position_key(*STEP[d]) - position_key(0, 0)))
    return tuple(offs), tuple(move)


OFFS, MOVE = _frame_tables()


class _Builder:
    def __init__(self, sides: QuadSides, nverts: int):
        # Flat lists (4 entries per quad): far cheaper to build than nested ones.
        self.C = sides.corners.ravel().tolist()
        # Per quad and side: neighbour (or -1) and the MOVE code 8*s + 2*j + rev.
        self.N = sides.nbr.ravel().tolist()
        self.K = (8 * np.arange(4)[None, :] + 2 * sides.nside + sides.rev).ravel().tolist()
        # Where each vertex sits in the polygon being grown (valid if wpoly == pid).
        self.wpoly = [-1] * nverts
        self.wkey = [0] * nverts
        self.pid = 0

    def label_area(self, quads: List[int], placed: bytearray, periodic: bool) -> List[Polygon]:
        """Split one area (quad ids, best first) into polygons."""
        polys = []
        for seed in quads:
            if placed[seed]:
                continue
            polys.append(self._grow(seed, placed, periodic))
        return polys

    def _grow(self, seed, placed, periodic) -> Polygon:
        C, N, K = self.C, self.N, self.K
        wpoly, wkey = self.wpoly, self.wkey
        self.pid += 1
        pid = self.pid
        poly = Polygon()
        cells = poly.cells
        points = poly.points
        pget = points.get
        failed = set()
        queue = [(seed, position_key(0, 0), 0)]      # breadth-first: read at head, append at tail
        push = queue.append
        head = 0
        plain = True        # no period yet: positions need no reduction
        while head < len(queue):
            q, key, f = queue[head]
            head += 1
            if placed[q]:
                continue
            cq = C[4 * q:4 * q + 4]
            if plain:
                if key in cells:
                    continue
                o0, o1, o2, o3 = OFFS[f]
                spots = (key + o0, key + o1, key + o2, key + o3)
                clash = None
                fits = True
                for g, v in zip(spots, cq):
                    have = pget(g)
                    if have is not None and have != v:
                        fits = False
                        break
                    if clash is None and wpoly[v] == pid and wkey[v] != g:
                        clash = (wkey[v], g)
                if not fits:
                    continue
                if clash is not None:
                    if not periodic or not self._try_period(clash, poly, failed):
                        continue
                    plain = False
            if not plain:
                spots = self._place_periodic(q, key, f, poly, failed, periodic)
                if spots is None:
                    continue
                cells, points = poly.cells, poly.points
                pget = points.get
                key = self._norm(key, poly.period)
            placed[q] = 1
            cells[key] = q
            for g, v in zip(spots, cq):
                points[g] = v
                wpoly[v] = pid
                wkey[v] = g
            base = 32 * f
            for i in range(4 * q, 4 * q + 4):
                n = N[i]
                if n >= 0 and not placed[n]:
                    nf, step = MOVE[base + K[i]]
                    push((n, key + step, nf))
        return poly

    @staticmethod
    def _norm(key, period):
        pr, pc = period
        if not pr and not pc:
            return key
        r, c = divmod(key, WIDTH)
        r -= BIAS
        c -= BIAS
        if pr:
            r %= pr
        if pc:
            c %= pc
        return position_key(r, c)

    def _place_periodic(self, q, key, f, poly, failed, periodic):
        """Grid points for quad q on a periodic polygon, or None if it does not fit.

        May make the polygon periodic along its other axis as well.
        """
        cq = self.C[4 * q:4 * q + 4]
        wpoly, wkey, pid = self.wpoly, self.wkey, self.pid
        while True:
            if self._norm(key, poly.period) in poly.cells:
                return None
            spots = [self._norm(key + o, poly.period) for o in OFFS[f]]
            clash = None
            for i in range(4):
                g = spots[i]
                v = cq[i]
                have = poly.points.get(g)
                if have is not None and have != v:
                    return None
                if wpoly[v] == pid and wkey[v] != g and clash is None:
                    clash = (wkey[v], g)
            if clash is None:
                return spots
            if not periodic or not self._try_period(clash, poly, failed):
                return None

    def _try_period(self, clash, poly: Polygon, failed) -> bool:
        """Make poly periodic along one axis if the clash is a clean wrap-around."""
        (r0, c0), (r1, c1) = (divmod(k, WIDTH) for k in clash)
        dr, dc = r1 - r0, c1 - c0
        if dr == 0 and dc != 0 and poly.period[1] is None:
            axis, p = 1, abs(dc)
        elif dc == 0 and dr != 0 and poly.period[0] is None:
            axis, p = 0, abs(dr)
        else:
            return False
        if p < MIN_PERIOD or (axis, p) in failed or len(failed) >= MAX_PERIOD_TRIES:
            return False
        period = list(poly.period)
        period[axis] = p
        new = []
        for d in (poly.points, poly.cells):
            keys = np.fromiter(d.keys(), dtype=np.int64, count=len(d))
            rc = key_positions(keys)
            rc[:, axis] %= p
            red = ((rc[:, 0] + BIAS) * WIDTH + (rc[:, 1] + BIAS)).tolist()
            if len(set(red)) != len(red):
                failed.add((axis, p))
                return False
            new.append(dict(zip(red, d.values())))
        poly.points, poly.cells = new
        poly.period[axis] = p
        wkey = self.wkey
        for g, v in poly.points.items():
            wkey[v] = g
        return True


def label_areas(sides: QuadSides, area_quads: List[List[int]], periodic: bool, nverts: int) -> List[Polygon]:
    builder = _Builder(sides, nverts)
    placed = bytearray(len(sides.corners))
    polys = []
    for quads in area_quads:
        polys.extend(builder.label_area(quads, placed, periodic))
    return polys


def area_polygons(topo, cand, areas, periodic: bool):
    """(quad triangles, rectilinear polygons) of grown areas (see areas.py):
    each area labelled from its best quad (quad ids follow growth order)."""
    quad_rank = areas.quads
    quad_t = cand.t[quad_rank]
    quad_area = np.repeat(np.arange(len(areas.area_start) - 1), np.diff(areas.area_start))
    sides = quad_sides(topo.tri, topo.nbr, quad_t, cand.k[quad_rank], cand.corners[quad_rank], quad_area)
    area_quads = []
    for i in range(len(areas.area_start) - 1):
        lo, hi = int(areas.area_start[i]), int(areas.area_start[i + 1])
        ids = np.arange(lo, hi)
        area_quads.append(ids[np.argsort(quad_rank[lo:hi], kind="stable")].tolist())
    return quad_t, label_areas(sides, area_quads, periodic, len(topo.points))
