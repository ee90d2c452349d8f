"""Short coordinates for surface poles that no original vertex needs to full precision.

Why: a STEP file is mostly the coordinates of poles, and most poles of an
interpolating patch surface carry shape, not data.  A patch with an
(m+1) x (n+1) grid has about (m+3)(n+3) poles plus two rows per C0 and one per
C1 knot line, but only (m-1)(n-1) interior vertices, and a side's vertices lie
on its side's poles alone (the knots are clamped).  So one *central* pole per
interior vertex -- the pole whose basis function peaks there -- is enough to
pin the vertices down.  All other interior poles (the clamped ring, the extra
rows at C0/C1 knot lines) are rounded to a coarse quantum first; the central
poles are then solved again so that the surface passes exactly through the
interior vertices with those rounded neighbours, and rounded to the fine
quantum like every other pole.  Side poles are left alone: they are the edge
curves' own, and must stay identical to what the neighbouring face sees.

The vertex error is then that of the fine rounding alone (the central basis
weights sum to at most one); the surface between vertices moves by a few
coarse quanta, a millionth of the part's size, which is far below what the
interpolation itself leaves open there.  Knots, multiplicities and therefore
continuity are untouched: they are structure, not values.

numpy only: this module never imports FreeCAD.
"""
from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from .splines import full_knots

#: Coarse poles are rounded to a power of ten at most this fraction of the bounding-box diagonal.
COARSE_FRACTION = 1e-6
#: A patch whose central-pole system is worse conditioned than this keeps every pole fine.
MAX_CONDITION = 1e3


def coarse_quantum(diagonal: float, fine: float) -> float:
    """The power of ten (>= fine) that non-central interior poles are rounded to (0: none)."""
    if not fine > 0:
        return 0.0
    bound = COARSE_FRACTION * float(diagonal)
    if not bound > 0 or not np.isfinite(bound):
        return 0.0
    return max(float(fine), float(10.0 ** np.floor(np.log10(bound))))


@lru_cache(maxsize=4096)
def _central(mults):
    """(N, central, Ainv) for clamped cubic knots 0..k with ``mults`` (a tuple).

    N: (k+1, n_poles) basis values at the knots; central: (k-1,) the pole that
    carries each interior knot; Ainv: inverse of N[1:-1, central].  None where
    no such system is safe to use.
    """
    k = len(mults) - 1
    n_poles = int(sum(mults)) - 4
    if k < 2:  # no interior knot: nothing to pin down
        return None, np.zeros(0, np.int64), None
    N = basis_at_knots(mults)
    central = np.argmax(N[1:-1], axis=1)
    if len(np.unique(central)) != len(central) or np.any(central == 0) or np.any(central == n_poles - 1):
        return None
    A = N[1:-1][:, central]
    if np.linalg.cond(A) > MAX_CONDITION:
        return None
    Ainv = np.linalg.inv(A)
    for a in (N, central, Ainv):
        a.setflags(write=False)
    return N, central, Ainv


def round_net(net, X, fine: float, coarse: float):
    """The net with its poles rounded: sides and central poles to ``fine``, the rest to ``coarse``.

    X: (m+1, n+1, 3) the grid's vertices, which the result still interpolates
    to within 0.87 fine.  Nets this does not apply to (periodic, degree 1, no
    interior vertex, an unsafe system) come back rounded to ``fine`` throughout.
    """
    P = np.asarray(net.poles, dtype=np.float64)
    fine_all = replace(net, poles=_round(P, fine), bezier=None) if fine > 0 else net
    if not (coarse > fine > 0) or net.degree != 3 or net.uperiodic or net.vperiodic:
        return fine_all
    su = _central(tuple(int(m) for m in net.umults))
    sv = _central(tuple(int(m) for m in net.vmults))
    if su is None or sv is None:
        return fine_all
    Nu, cu, Au = su
    Nv, cv, Av = sv
    Q = _round(P, fine)
    Q[1:-1, 1:-1] = _round(P[1:-1, 1:-1], coarse)
    Q[0], Q[-1], Q[:, 0], Q[:, -1] = (_round(P[0], fine), _round(P[-1], fine),
                                      _round(P[:, 0], fine), _round(P[:, -1], fine))
    if len(cu) and len(cv):
        Q[np.ix_(cu, cv)] = 0.0
        # what the other poles already put at the interior vertices; the central ones make up the rest
        rest = np.matmul(Nv[1:-1], np.tensordot(Nu[1:-1], Q, axes=(1, 0)))
        R = np.asarray(X, dtype=np.float64)[1:-1, 1:-1] - rest
        C = np.matmul(Av, np.tensordot(Au, R, axes=(1, 0)))
        Q[np.ix_(cu, cv)] = _round(C, fine)
    return replace(net, poles=Q, bezier=None)


def basis_at_knots(mults) -> np.ndarray:
    """(k+1, n_poles) values of the clamped cubic B-spline basis (knots 0..k with ``mults``) at 0..k.

    The NURBS Book's algorithm A2.2, run for every knot at once.
    """
    t = full_knots(mults)
    k = len(mults) - 1
    n_poles = len(t) - 4
    u = np.arange(k + 1, dtype=np.float64)
    # span r with t[r] <= u < t[r+1]; the last knot uses the last non-empty span
    r = np.minimum(np.searchsorted(t, u, side="right") - 1, n_poles - 1)
    Nloc = np.zeros((k + 1, 4))
    Nloc[:, 0] = 1.0
    left = np.zeros((k + 1, 4))
    right = np.zeros((k + 1, 4))
    for j in range(1, 4):
        left[:, j] = u - t[r + 1 - j]
        right[:, j] = t[r + j] - u
        saved = np.zeros(k + 1)
        for q in range(j):
            den = right[:, q + 1] + left[:, j - q]
            tmp = np.divide(Nloc[:, q], den, out=np.zeros(k + 1), where=den != 0)
            Nloc[:, q] = saved + right[:, q + 1] * tmp
            saved = left[:, j - q] * tmp
        Nloc[:, j] = saved
    N = np.zeros((k + 1, n_poles))
    cols = (r - 3)[:, None] + np.arange(4)[None, :]
    np.put_along_axis(N, cols, Nloc, axis=1)
    return N


def _round(P, q):
    return np.round(np.asarray(P) / q) * q
