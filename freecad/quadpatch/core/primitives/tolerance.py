"""How far off its surface a vertex may be and still count as on it: the file's coordinate precision.

Why: a CAD tessellation puts its vertices exactly on the part's surfaces, and
the file then rounds them -- float32 (binary STL) to 2**-24 of their
magnitude, a printed file to its number of digits.  The tolerance is what the
rounding allows, never less than 1e-6 of the largest coordinate magnitude,
so that any mesh written from an exact tessellation passes and a scan (whose
noise is many times that) does not.
"""
from __future__ import annotations

import numpy as np

#: Relative tolerance floor: float32 coordinates are rounded to 2**-24 (6e-8) of their magnitude.
RELATIVE_TOLERANCE = 1e-6
SAMPLE_COORDINATES = 30000     # coordinates looked at to tell how the file rounded them


def coordinate_rounding(V) -> float:
    """The rounding error of a coordinate of V (N, 3), judged from how the coordinates are written.

    0 when they are float32 values (the relative floor covers those).  Else each coordinate's
    written precision is half a unit of its last decimal digit; the file's is the 75th percentile
    of those (a coordinate that happens to end in zeros says less than it seems; files mix "%g" and
    fixed decimals).  0 when most coordinates have more than 12 decimals (full doubles).
    """
    x = np.abs(np.asarray(V, dtype=np.float64).ravel())
    x = x[x > 0]
    if not len(x):
        return 0.0
    x = x[::max(1, len(x) // SAMPLE_COORDINATES)]
    if np.array_equal(x.astype(np.float32).astype(np.float64), x):
        return 0.0
    unit = np.full(len(x), np.inf)
    for decimals in range(12, -1, -1):          # coarsest decimal that still writes the value exactly
        scaled = x * 10.0 ** decimals
        exact = (np.abs(scaled - np.round(scaled)) <= 1e-6) & (scaled < 1e10)
        unit[exact] = 0.5 * 10.0 ** -decimals
    if np.count_nonzero(np.isfinite(unit)) < 0.9 * len(x):
        return 0.0
    return float(np.quantile(unit, 0.75))


def tolerance(V, relative: float = RELATIVE_TOLERANCE) -> float:
    """The distance within which a vertex of V (N, 3) counts as on a surface.

    The larger of ``relative`` of the largest |coordinate| and four times the file's coordinate
    rounding (:func:`coordinate_rounding`: a point is off by up to sqrt(3) of it, a fitted surface
    by as much again).  Relative to the magnitude rather than the size because that is what a
    float32 or a printed coordinate is rounded to.  A floor of 1e-12 of the size keeps a part at the
    origin from asking for more than doubles hold.
    """
    V = np.asarray(V, dtype=np.float64)
    if len(V) == 0:
        return 0.0
    size = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    return max(relative * float(np.abs(V).max()), 4 * coordinate_rounding(V), 1e-12 * size)
