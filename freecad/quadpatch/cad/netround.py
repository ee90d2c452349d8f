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
quantum like every other pole.  Side poles keep the fine quantum: they come
from the edge curves (a knot-refined copy where the side has more knots than
its curve), so they stay within tolerance of what the neighbouring face sees.

The vertex error is then that of the fine rounding alone (the central basis
weights sum to at most one); the surface between vertices moves by a few
coarse quanta, a millionth of the part's size, which is far below what the
interpolation itself leaves open there.  Knots, multiplicities and therefore
continuity are untouched: they are structure, not values.

numpy only: this module never imports FreeCAD.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .breptext import power_of_ten_at_most, round_to
from .splines import CACHE_PATTERNS, full_knots, groups, thomas

#: Coarse poles are rounded to a power of ten at most this fraction of the bounding-box diagonal.
COARSE_FRACTION = 1e-6
#: The central systems must be diagonally dominant by this margin (so ||A^-1|| <= 1 / margin),
#: which bounds how far the re-solved central poles can move: see round_net.  A guard: every
#: clamped cubic pattern has at least 1/6 (tested), so only other knot sequences are refused.
MIN_MARGIN = 0.125
#: Up to this many knots a system is also kept as dense matrices (faster for small patches).
DENSE_KNOTS = 64


def coarse_quantum(diagonal: float, fine: float) -> float:
    """The power of ten (>= fine) that non-central interior poles are rounded to (0: none)."""
    if not fine > 0:
        return 0.0
    q = power_of_ten_at_most(COARSE_FRACTION * float(diagonal))
    return max(float(fine), q) if q > 0 else 0.0


def _local_bases(mults_list):
    """For each clamped cubic knot sequence 0..k with multiplicities ``mults``: (values (k+1, 4), first (k+1,)).

    Row i holds the basis functions first[i] .. first[i]+3, the only ones that
    can be non-zero at knot i.  The NURBS Book's algorithm A2.2, run for every
    knot of every sequence at once (patches differ in where their C0/C1 knots
    are, so there are about as many sequences as patch sides).
    """
    mults_list = [np.asarray(m, dtype=np.int64) for m in mults_list]
    if not mults_list:
        return []
    t = np.concatenate([full_knots(m) for m in mults_list])
    sizes = np.array([len(m) for m in mults_list])
    t_off = np.concatenate([[0], np.cumsum([int(m.sum()) for m in mults_list])[:-1]])
    u = np.concatenate([np.arange(len(m), dtype=np.float64) for m in mults_list])
    # span r with t[r] <= u < t[r+1]: the last copy of knot i; the last knot uses the span before it
    r = np.concatenate([np.append(np.cumsum(m)[:-1], np.cumsum(m)[-2]) - 1 for m in mults_list])
    r_glob = r + np.repeat(t_off, sizes)
    K = len(u)
    N = np.zeros((K, 4))
    N[:, 0] = 1.0
    left = np.zeros((K, 4))
    right = np.zeros((K, 4))
    for j in range(1, 4):
        left[:, j] = u - t[r_glob + 1 - j]
        right[:, j] = t[r_glob + j] - u
        saved = np.zeros(K)
        for q in range(j):
            den = right[:, q + 1] + left[:, j - q]
            tmp = np.divide(N[:, q], den, out=np.zeros(K), where=den != 0)
            N[:, q] = saved + right[:, q + 1] * tmp
            saved = left[:, j - q] * tmp
        N[:, j] = saved
    first = r - 3
    bounds = np.concatenate([[0], np.cumsum(sizes)])
    return [(N[a:b], first[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]


def _dense(N, first, n_poles):
    out = np.zeros((len(first), n_poles))
    np.put_along_axis(out, first[:, None] + np.arange(4)[None, :], N, axis=1)
    return out


_SYSTEMS: dict = {}


def prepare(mults_list) -> None:
    """Set up the central systems of these knot sequences in one batch (see _system)."""
    if len(_SYSTEMS) > CACHE_PATTERNS:
        _SYSTEMS.clear()
    todo = sorted({tuple(int(x) for x in m) for m in mults_list} - _SYSTEMS.keys())
    # only clamped cubic knot sequences (periodic nets and other degrees are rounded fine throughout)
    made = {mults: None for mults in todo if not _clamped_cubic(mults)}
    todo = [mults for mults in todo if mults not in made]
    made.update({mults: _system(mults, N, first) for mults, (N, first) in zip(todo, _local_bases(todo))})
    # The small systems' inverses, by one batched tridiagonal solve per size: LAPACK's inv costs
    # more per call than the work here, and its threads stall on a busy machine.
    dense = [mults for mults, sysm in made.items() if sysm is not None and sysm[4] is not None]
    for size, idx in groups([len(made[mults][2]) for mults in dense]):
        group = [dense[i] for i in idx]
        sub, diag, sup = (np.stack([made[mults][3][c] for mults in group], axis=1) for c in range(3))
        eye = np.broadcast_to(np.eye(size)[:, None, :], (size, len(group), size))
        inv = np.moveaxis(thomas(sub, diag, sup, eye), 1, 0)   # (systems, size, size): A^-1
        for mults, Ainv in zip(group, inv):
            N, first, central, banded, (Nd, _) = made[mults]
            Ainv.setflags(write=False)
            made[mults] = (N, first, central, banded, (Nd, Ainv))
    _SYSTEMS.update(made)


def _clamped_cubic(mults) -> bool:
    return len(mults) >= 2 and mults[0] == 4 and mults[-1] == 4 and all(1 <= m <= 3 for m in mults[1:-1])


def _central(mults):
    """The central system of one knot sequence (a tuple of multiplicities), or None (see _system)."""
    mults = tuple(int(x) for x in mults)
    if mults not in _SYSTEMS:
        prepare([mults])
    return _SYSTEMS[mults]


def _system(mults, N, first):
    """(N, first, central, banded, dense) for clamped cubic knots 0..k with ``mults``, or None.

    central: (k-1,) for each interior knot the pole whose basis function peaks
    there.  The system N[1:-1, central] pins the interior knots; it is
    tridiagonal (at most three basis functions are non-zero at a knot) and
    comes as banded = (sub, diag, super), and for up to DENSE_KNOTS knots also
    as dense = (N[1:-1], inverse of the system).  None where it is not safely
    diagonally dominant.  Without interior knots central is empty.
    """
    k = len(mults) - 1
    if k < 2:  # no interior knot: nothing to pin down
        return N, first, np.zeros(0, np.int64), None, None
    n_poles = int(sum(mults)) - 4
    central = first[1:-1] + np.argmax(N[1:-1], axis=1)
    if np.any(np.diff(central) <= 0) or central[0] <= 0 or central[-1] >= n_poles - 1:
        return None

    if k <= DENSE_KNOTS:
        # small systems (most patches): read off the dense basis, and later use two matrix products
        Nd = _dense(N, first, n_poles)[1:-1]
        A = Nd[:, central]
        diag = A.diagonal().copy()
        sub = np.concatenate([[0.0], A.diagonal(-1)])
        sup = np.concatenate([A.diagonal(1), [0.0]])
        wide = np.any(np.triu(A, 2)) or np.any(np.tril(A, -2))
        dense = (Nd, None)  # the inverse of A is filled in by prepare()
    else:
        def at(rows, cols):
            """N[rows, cols] read off the local form (0 outside a row's four functions)."""
            off = cols - first[rows]
            ok = (off >= 0) & (off < 4)
            return np.where(ok, N[rows, np.clip(off, 0, 3)], 0.0)

        rows = np.arange(1, k)
        diag = at(rows, central)
        sub = np.zeros(k - 1)
        sup = np.zeros(k - 1)
        sub[1:] = at(rows[1:], central[:-1])
        sup[:-1] = at(rows[:-1], central[1:])
        wide = any(np.any(at(rows[d:], central[:-d]) != 0) or np.any(at(rows[:-d], central[d:]) != 0)
                   for d in (2, 3) if k - 1 > d)
        dense = None
    # another central pole under a knot would make the system wider than tridiagonal
    if wide or np.any(diag - np.abs(sub) - np.abs(sup) < MIN_MARGIN):
        return None
    banded = (sub, diag, sup)
    for a in (N, first, central) + banded + ((dense[0],) if dense else ()):
        a.setflags(write=False)
    return N, first, central, banded, dense


def round_net(net, X, fine: float, coarse: float):
    """The net with its poles rounded: sides and central poles to ``fine``, the rest to ``coarse``.

    X: (m+1, n+1, 3) the grid's vertices, which the result still interpolates
    to within 0.87 fine.  Every clamped cubic system is diagonally dominant by
    at least 1/6 (a test enumerates the patterns), so each 1D inverse has norm
    at most 6 (Varah's bound) and between vertices the surface moves by at
    most 0.87 coarse (1 + 36).
    Nets this does not apply to (periodic, degree 1, an unsafe system) come
    back rounded to ``fine`` throughout.
    """
    if not fine > 0:
        return net
    P = np.asarray(net.poles, dtype=np.float64)
    F = round_to(P, fine)
    fine_all = replace(net, poles=F)
    if not coarse > fine or net.degree != 3 or net.uperiodic or net.vperiodic:
        return fine_all
    su = _central(tuple(int(m) for m in net.umults))
    sv = _central(tuple(int(m) for m in net.vmults))
    if su is None or sv is None:
        return fine_all
    Nu, fu, cu, Tu, Du = su
    Nv, fv, cv, Tv, Dv = sv
    Q = F.copy()
    Q[1:-1, 1:-1] = round_to(P[1:-1, 1:-1], coarse)
    if len(cu) and len(cv):
        Q[np.ix_(cu, cv)] = 0.0
        # what the other poles already put at the interior vertices; the central ones make up the rest
        X = np.asarray(X, dtype=np.float64)[1:-1, 1:-1]
        if Du is not None and Dv is not None:
            R = X - np.matmul(Dv[0], np.tensordot(Du[0], Q, axes=(1, 0)))
            C = np.matmul(Dv[1], np.tensordot(Du[1], R, axes=(1, 0)))
        else:
            rest = np.zeros(X.shape)
            for a in range(4):
                for b in range(4):
                    w = Nu[1:-1, a][:, None] * Nv[1:-1, b][None, :]
                    rest += w[..., None] * Q[np.ix_(fu[1:-1] + a, fv[1:-1] + b)]
            C = thomas(*Tu, X - rest)                                       # along u
            C = np.swapaxes(thomas(*Tv, np.swapaxes(C, 0, 1)), 0, 1)        # along v
        Q[np.ix_(cu, cv)] = round_to(C, fine)
    return replace(net, poles=Q)
