"""The data the core hands to every layer above it.

Everything here is plain numpy and Python so that the CAD layer, the FreeCAD
feature, the CLI and the JSON report can all consume one result type without
knowing how it was computed.
"""
from __future__ import annotations

import math
import numbers
import reprlib
from dataclasses import dataclass, field, fields, asdict
from typing import Dict, List, Optional, Tuple

import numpy as np

from . import parameters
from .parameters import BY_NAME, CORE as CORE_PARAMETERS

METHODS = parameters.METHODS


class MeshError(ValueError):
    """The input mesh cannot be processed; the message says why in one sentence.

    A subclass of ``ValueError`` so that callers who only know the standard
    exception still catch it.
    """




def shown(value) -> str:
    """A short, one-line repr of a caller's value for an error message.

    Why: a message must stay one sentence even when the bad value is a big
    array or a long string.
    """
    return " ".join(reprlib.repr(value).split())


def plain_number(value, whole=False):
    """``value`` as a Python float (an int if ``whole``), or None if it is not a finite real number.

    numpy scalars (np.float32, np.int64, ...) are numbers; bools are not,
    although Python counts them as ints, because a flag given where a number
    is expected is a mistake, not a 0 or 1.  The result is a plain Python
    value so that reports (JSON, repr) do not depend on where it came from.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    if whole and isinstance(value, numbers.Integral):
        return int(value)
    try:
        number = float(value)
    except (ArithmeticError, TypeError, ValueError):    # e.g. an int too big for a float
        return None
    if not math.isfinite(number):
        return None
    if whole:
        return int(number) if number == int(number) else None
    return number


def plain_flag(value) -> Optional[bool]:
    """``value`` as a Python bool if it is a bool (numpy's np.bool_ too), else None.

    Why strict: 0, 1 or the string "false" given for a yes/no option is more
    likely a mistake than a choice, and "false" would read as True.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    return None


def _declared_fields(cls):
    """Give ``cls`` one annotated field per core parameter of the declaration, in its order, with its default.

    Why: the declaration (core/parameters.py) is the one place a parameter's
    name, type and default are written.
    """
    cls.__annotations__ = {p.name: p.python_type for p in CORE_PARAMETERS}
    for p in CORE_PARAMETERS:
        setattr(cls, p.name, p.default)
    return cls


@dataclass(frozen=True)
@_declared_fields
class Params:
    """Parameters of the decomposition (angles in radians).

    One field per core parameter of :data:`freecad.quadpatch.core.parameters.PARAMETERS`
    (q_max, phi_min, min_polygon_quads, min_patch_quads, leftover_price,
    phi_floor, periodic, method), where each one's meaning, default and valid
    range are declared; "paper" reproduces the paper, "improved" is
    QuadPatch's own method.
    """

    def validated(self) -> "Params":
        """A copy holding plain Python values, each checked; MeshError naming the first bad one.

        Why a copy in plain types: np.float32(1.5) and 1.5 must give the same
        decomposition and a byte-identical JSON report.
        """
        clean = {name: _checked(name, getattr(self, name)) for name in PARAM_NAMES}
        return Params(**clean)

    def to_dict(self) -> Dict:
        return asdict(self)


PARAM_NAMES = tuple(f.name for f in fields(Params))


def _checked(name, value):
    """One Params field as a plain Python value, or MeshError saying what it must be (see the declaration)."""
    p = BY_NAME[name]
    if p.kind == "bool":
        flag = plain_flag(value)
        if flag is None:
            raise MeshError(f"parameter {name} must be True or False, got {shown(value)}")
        return flag
    if p.kind == "choice":
        if not isinstance(value, p.python_type) or value not in p.choices:
            raise MeshError(f"parameter {name} must be {p.range_words()}, got {shown(value)}")
        return p.python_type(value)
    if p.kind == "int":
        count = plain_number(value, whole=True)
        if count is None or not p.in_range(count):
            raise MeshError(f"parameter {name} must be a whole number {p.range_words()}, got {shown(value)}")
        return count
    number = plain_number(value)
    if number is None:
        raise MeshError(f"parameter {name} must be a finite number, got {shown(value)}")
    if not p.in_range(number):
        raise MeshError(f"parameter {name} must be {p.range_words()}, got {number!r}")
    return number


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
