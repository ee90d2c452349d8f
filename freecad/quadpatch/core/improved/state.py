"""The improved method's shared data: the mesh as flat lists, and a patch
under construction.

Growth, re-packing, augmenting paths and the coverage floor all read the
same per-edge tables and flip the same "used" flags, millions of times on a
big mesh.  Python lists indexed ``3*t + k`` (edge k of triangle t runs from
vertex ``k`` to vertex ``k+1`` of t, as in :class:`Topology`) are far faster
to index than numpy arrays and cheaper to build than nested lists, so the
tables are made once here and passed around as one :class:`GrowthState`.
Every stage that changes ``used`` keeps it equal to "some patch holds this
triangle, or the triangle is degenerate".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import chain
from typing import List, Optional

import numpy as np

from ..quality import Candidates, edge_ranks
from ..topology import Topology

INF = math.inf


@dataclass(eq=False)
class GrowthState:
    """The mesh and candidates as flat lists, with the triangles in use.

    With M triangles and C candidate quads (ranked best first):

    tri:         (3M,) ``tri[3*t + k]`` vertex k of triangle t (welded ids).
    nbr:         (3M,) the triangle across edge k of t, or -1.
    quality:     (3M,) Q of the candidate quad across edge k of t, or inf
                 where that pair is no candidate.
    opposite:    (3M,) the vertex of the triangle across edge k of t that is
                 not on that edge (-1 where there is none).
    used:        (M,) 1 where a patch holds the triangle (or it is
                 degenerate); changed in place by every stage.
    first:       (C,) the first triangle of candidate r (it holds the
                 diagonal as its edge ``cand.k[r, 0]``).
    second:      (C,) the second triangle of candidate r.
    corners:     (4C,) ``corners[4*r:4*r + 4]`` the corners a, d, b, c of
                 candidate r (see :class:`Candidates`).
    cand:        the candidates themselves.
    rank:        (3M,) rank of the candidate across edge k of t, or -1; made
                 on first use by :meth:`ranks` (only the re-packing needs it).
    """

    tri: List[int]
    nbr: List[int]
    quality: List[float]
    opposite: List[int]
    used: bytearray
    first: List[int]
    second: List[int]
    corners: List[int]
    cand: Candidates
    rank: Optional[List[int]] = None

    @classmethod
    def of(cls, topo: Topology, cand: Candidates) -> "GrowthState":
        """The state of a mesh with no patch yet: only degenerate triangles used."""
        m = len(topo.tri)
        qual = np.full(3 * m, INF)
        qual[3 * cand.t[:, 0] + cand.k[:, 0]] = cand.q
        qual[3 * cand.t[:, 1] + cand.k[:, 1]] = cand.q
        # The paired edges are exactly topology's edge_tri / edge_local.
        tri = topo.tri
        (t0, t1), (k0, k1) = topo.edge_tri.T, topo.edge_local.T
        opp = np.full(3 * m, -1, dtype=np.int64)
        opp[3 * t0 + k0] = tri[t1, (k1 + 2) % 3]
        opp[3 * t1 + k1] = tri[t0, (k0 + 2) % 3]
        return cls(tri=tri.ravel().tolist(), nbr=topo.nbr.ravel().tolist(), quality=qual.tolist(),
                   opposite=opp.tolist(), used=bytearray((~topo.valid).astype(np.uint8).tobytes()),
                   first=cand.t[:, 0].tolist(), second=cand.t[:, 1].tolist(),
                   corners=cand.corners.ravel().tolist(), cand=cand)

    def ranks(self) -> List[int]:
        """The ``rank`` table, made on first use."""
        if self.rank is None:
            self.rank = edge_ranks(self.cand, len(self.quality) // 3).tolist()
        return self.rank


class Growing:
    """A patch under construction.

    grid: (rows + 1) lists of (columns + 1) vertex ids; cells: rows lists
    of columns (t, t2) triangle pairs; periodic: [along rows, along
    columns] (a periodic grid repeats its first row or column as its last);
    sides[s]: (triangle, local edge) inside the patch for each edge of side
    s (TOP, RIGHT, BOTTOM, LEFT), in the order of the side's vertices (top
    and bottom left to right, left and right top to bottom).
    """

    __slots__ = ("grid", "cells", "periodic", "sides")

    def __init__(self, grid, cells, periodic, sides):
        self.grid = grid
        self.cells = cells
        self.periodic = periodic
        self.sides = sides

    @property
    def quads(self):
        return len(self.cells) * len(self.cells[0])

    def tris(self):
        """The patch's triangles, cell by cell in row-major order (two per cell)."""
        return list(chain.from_iterable(chain.from_iterable(self.cells)))

    def copy(self) -> "Growing":
        """A copy sharing nothing mutable with this one (of a patch held in lists)."""
        return Growing(list(map(list.copy, self.grid)), list(map(list.copy, self.cells)), self.periodic[:],
                       list(map(list.copy, self.sides)))

    def hold_in_lists(self) -> None:
        """The grid, the cells and the sides (and each of their rows) in lists
        again where growth made them deques (growth.add_row's cheap_front):
        every other stage reads lists."""
        self.grid = [r if type(r) is list else list(r) for r in self.grid]
        self.cells = [r if type(r) is list else list(r) for r in self.cells]
        self.sides = [s if type(s) is list else list(s) for s in self.sides]


def edge_index(tri, t, p, q):
    """Local index k of edge {p, q} in triangle t of the flat list tri (no checks)."""
    b = 3 * t
    x = tri[b]
    if x != p and x != q:
        return 1
    x = tri[b + 1]
    if x != p and x != q:
        return 2
    return 0
