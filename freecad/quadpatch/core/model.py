"""The data the core hands to every layer above it.

Everything here is plain numpy and Python so that the CAD layer, the FreeCAD
feature, the CLI and the JSON report can all consume one result type without
knowing how it was computed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, asdict
from typing import Dict, List, Tuple

import numpy as np


class MeshError(ValueError):
    """The input mesh cannot be processed; the message says why in one sentence.

    A subclass of ``ValueError`` so that callers who only know the standard
    exception still catch it.
    """


METHODS = ("paper", "improved")


@dataclass(frozen=True)
class Params:
    """Parameters of the decomposition (angles in radians).

    q_max:    quads whose quality Q (Eq. 1 of the paper) exceeds this are never
              formed.  The paper uses pi/2.
    phi_min:  a quad whose dihedral angle is below this gets Q = 2*pi, i.e. it
              is refused unless q_max >= 2*pi.  The paper uses 5*pi/6.
    min_polygon_quads: rectilinear polygons with fewer quads are dropped and
              their triangles left over (the paper drops single-quad ones).
    leftover_price: (improved) what one leftover triangle costs, in patches,
              when small-patch zones are re-packed exactly.  1 gives the
              fewest CAD faces (patches + leftover triangles); below 1/2 a 1x1
              patch is not worth its face and is dissolved, which gives the
              fewest patches.  Default 0.4.
    phi_floor: (improved) folds that are noise -- not part of a long,
              line-like crease -- are refused only below this dihedral angle
              instead of phi_min (the paper's own suggestion to relax phi_min
              where the surface is rough).  phi_floor >= phi_min turns it off.
    min_patch_quads: patches with fewer quads are dissolved and their
              triangles left over (1 keeps every patch: a 1x1 patch is still
              one CAD face instead of two triangles).
    periodic: allow patches that close on themselves (tubes, tori).
    method:   "paper" reproduces the paper; "improved" is QuadPatch's own.
    """

    q_max: float = math.pi / 2
    phi_min: float = 5 * math.pi / 6
    min_polygon_quads: int = 2
    min_patch_quads: int = 1
    leftover_price: float = 0.4
    phi_floor: float = 2 * math.pi / 3
    periodic: bool = True
    method: str = "improved"

    def validated(self) -> "Params":
        for name in ("q_max", "phi_min", "leftover_price", "phi_floor"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise MeshError(f"parameter {name} must be a finite number, got {value!r}")
        if self.q_max < 0:
            raise MeshError(f"parameter q_max must be >= 0, got {self.q_max}")
        for name in ("phi_min", "phi_floor"):
            if not 0 <= getattr(self, name) <= 2 * math.pi:
                raise MeshError(f"parameter {name} must be between 0 and 2*pi, got {getattr(self, name)}")
        if self.leftover_price <= 0:
            raise MeshError(f"parameter leftover_price must be > 0, got {self.leftover_price}")
        for name in ("min_polygon_quads", "min_patch_quads"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value or value < 1:
                raise MeshError(f"parameter {name} must be a whole number >= 1, got {value!r}")
        if self.method not in METHODS:
            raise MeshError(f"parameter method must be one of {', '.join(METHODS)}, got {self.method!r}")
        return self

    def to_dict(self) -> Dict:
        return asdict(self)


@dataclass
class Patch:
    """A rectangular grid of original vertices.

    grid:      (m+1, n+1) int array of *input* vertex indices; cell (i, j) is
               the quad grid[i, j], grid[i, j+1], grid[i+1, j+1], grid[i+1, j],
               made of two input triangles sharing one of its diagonals.
    triangles: the 2*m*n input triangle indices the patch covers, cell by cell
               in row-major order (two per cell).
    periodic:  (rows, columns).  periodic[0] means the grid closes along its
               first axis, so grid[-1] repeats grid[0]; periodic[1] means
               grid[:, -1] repeats grid[:, 0].
    """

    grid: np.ndarray
    triangles: np.ndarray
    periodic: Tuple[bool, bool] = (False, False)

    @property
    def shape(self) -> Tuple[int, int]:
        """(m, n): number of quad rows and columns."""
        return self.grid.shape[0] - 1, self.grid.shape[1] - 1

    @property
    def quads(self) -> int:
        return len(self.triangles) // 2


@dataclass
class Decomposition:
    """Result of :func:`freecad.quadpatch.core.decompose`.

    vertices is a float64 copy of the caller's vertices.  triangles are the
    caller's triangles as used (an int64 copy in which every corner is the
    smallest input index at that corner's position, so duplicate points along
    a seam are one vertex for patches and triangles alike).  leftover_triangles holds every
    input triangle not covered by a patch, including degenerate ones, so that
    covered + leftover is exactly all triangles.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    params: Params
    patches: List[Patch]
    leftover_triangles: np.ndarray
    degenerate_triangles: np.ndarray
    stats: Dict = field(default_factory=dict)

    @property
    def covered_triangles(self) -> np.ndarray:
        if not self.patches:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([p.triangles for p in self.patches])

    def to_dict(self) -> Dict:
        """JSON-safe report (see README, "JSON report")."""
        return {
            "format": "quadpatch-decomposition/1",
            "params": self.params.to_dict(),
            "stats": self.stats,
            "vertices": self.vertices.tolist(),
            "triangles": self.triangles.tolist(),
            "patches": [
                {
                    "grid": p.grid.tolist(),
                    "periodic": [bool(p.periodic[0]), bool(p.periodic[1])],
                    "triangles": p.triangles.tolist(),
                }
                for p in self.patches
            ],
            "leftover_triangles": self.leftover_triangles.tolist(),
            "degenerate_triangles": self.degenerate_triangles.tolist(),
        }


#: Report keys holding wall-clock figures: the only part of a report that differs between runs.
TIMING_KEYS = ("seconds", "seconds_total")


def without_timings(report: dict) -> dict:
    """A copy of a JSON report (decomposition or conversion) without its wall-clock figures.

    Why: users diff reports and keep them under version control; the same
    input must give a byte-identical file unless timings are asked for.
    """
    return {k: without_timings(v) if isinstance(v, dict) else v
            for k, v in report.items() if k not in TIMING_KEYS}
