"""Uniform cubic splines in Hermite and Bezier form, and their B-spline poles, in numpy.

Why this module: every curve and surface QuadPatch writes has its knots at the
integers (one knot per mesh vertex along a grid line), and its continuity at
each knot is decided by topology (C2 along a smooth chain of patch sides, C1
where a curved side meets a straight one, C0 at a corner).  Working in Hermite
form (value and derivative at each knot) makes interpolation a tridiagonal
solve; the Bezier form is what the rest of the package evaluates; the
B-spline form with the fewest knots (multiplicity 3 - continuity) is what goes
into the file, because its poles are what make a STEP file large.

Conversions are exact: Bezier -> B-spline reads each pole off the blossom of
one polynomial piece (the dual functional property), B-spline -> Bezier
inserts knots.  Everything works along one axis of an array, so surfaces are
converted with the same code as curves.

numpy only: this module never imports FreeCAD.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

#: continuity classes of an interior knot, and the multiplicity each needs
C0, C1, C2 = 0, 1, 2


def mults_for(cont: Sequence[int]) -> list:
    """Clamped cubic multiplicities for interior knots of the given continuity (3 - continuity)."""
    return [4] + [3 - int(c) for c in cont] + [4]


def full_knots(mults: Sequence[int]) -> np.ndarray:
    """The knot vector with each integer knot i repeated mults[i] times."""
    return np.repeat(np.arange(len(mults), dtype=np.float64), np.asarray(mults, dtype=np.int64))


def thomas(a, b, c, d):
    """Solve tridiagonal systems a[i] x[i-1] + b[i] x[i] + c[i] x[i+1] = d[i] along axis 0.

    a, b, c broadcast against d[i] (so one matrix may serve many right-hand
    sides, or many independent systems run side by side); a[0] and c[-1] are
    ignored.  A Python loop over the K unknowns, vectorised across the rest.
    """
    d = np.array(d, dtype=np.float64, copy=True)
    K = d.shape[0]
    if K == 0:
        return d
    # coefficients get trailing unit axes once, so that every row broadcasts against d[i]
    a, b, c = (_expand(np.broadcast_to(x, (K,) + np.shape(x)[1:]), d) for x in (a, b, c))
    cp = [None] * K
    denom = b[0]
    cp[0] = c[0] / denom
    d[0] = d[0] / denom
    for i in range(1, K):
        denom = b[i] - a[i] * cp[i - 1]
        cp[i] = c[i] / denom
        d[i] = (d[i] - a[i] * d[i - 1]) / denom
    for i in range(K - 2, -1, -1):
        d[i] = d[i] - cp[i] * d[i + 1]
    return d


def _expand(coef, like):
    coef = np.asarray(coef)
    return coef.reshape(coef.shape + (1,) * (np.ndim(like) - coef.ndim))


def hermite_bezier(X, d_out, d_in, cont, axis=0) -> np.ndarray:
    """Bezier net of the uniform cubic spline through X with the given continuity.

    X: values at the knots 0..k along ``axis`` (k+1 entries).
    cont: (k-1,) continuity of each interior knot.  At a C2 knot the
    derivative is solved for (the spline's second derivative is continuous);
    elsewhere it is given: d_out[i] is the derivative leaving knot i (used for
    i = 0 and at interior C0/C1 knots), d_in[i] the derivative arriving at knot
    i (used for i = k and at interior C0 knots; a C1 knot uses d_out for both).
    Returns the (3k+1)-long Bezier net along ``axis``.
    """
    X = np.moveaxis(np.asarray(X, dtype=np.float64), axis, 0)[None]
    d_out = np.moveaxis(np.asarray(d_out, dtype=np.float64), axis, 0)[None]
    d_in = np.moveaxis(np.asarray(d_in, dtype=np.float64), axis, 0)[None]
    cont = np.asarray(cont, dtype=np.int64).reshape(1, -1)
    return np.moveaxis(hermite_bezier_lines(X, d_out, d_in, cont)[0], 0, axis)


def bezier_to_bspline(B, mults: Sequence[int], axis=0) -> np.ndarray:
    """B-spline poles (knots 0..k with ``mults``) of a Bezier-stitched cubic along ``axis``.

    The spline must have the continuity the multiplicities claim; each pole is
    then the blossom of one of the polynomial pieces under it, taken at the
    pole's three inner knots (the piece chosen so that they lie within one
    span of it, which keeps rounding at the level of the input's).
    """
    B = np.moveaxis(np.asarray(B, dtype=np.float64), axis, 0)
    P = bezier_to_bspline_lines(B[None], [tuple(int(m) for m in mults)], [1])[0]
    return np.moveaxis(P, 0, axis)


_BLOSSOM = {}
#: The knot-pattern caches (here and netround's) start again above this many patterns.
CACHE_PATTERNS = 200_000


def groups(sizes):
    """(size, indices) for every distinct value in sizes, indices in increasing order."""
    sizes = np.asarray(sizes)
    return [(int(s), np.flatnonzero(sizes == s)) for s in np.unique(sizes)]


def blossom_tables(mults_list):
    """Bezier rows (n_poles, 4) and blossom weights (n_poles, 4) giving each B-spline pole, for many
    multiplicity patterns; the missing ones are computed in one numpy pass.

    The weights are products of small integers (the knots are integers), so
    they are exact however they are computed.
    """
    keys = [tuple(ms) for ms in mults_list]     # (numpy integers hash and compare as ints do)
    if len(_BLOSSOM) > CACHE_PATTERNS:
        _BLOSSOM.clear()
    todo = list(dict.fromkeys(k for k in keys if k not in _BLOSSOM))
    if todo:
        nk = np.array([len(m) for m in todo], dtype=np.int64)            # knots 0..k per pattern
        flat_m = np.fromiter((int(m) for ms in todo for m in ms), dtype=np.int64, count=int(nk.sum()))
        local = np.arange(len(flat_m)) - np.repeat(np.cumsum(nk) - nk, nk)
        t = np.repeat(local.astype(np.float64), flat_m)                  # every pattern's full knot vector
        nt = np.add.reduceat(flat_m, np.cumsum(nk) - nk)                 # knot vector lengths
        t_off = np.cumsum(nt) - nt
        n_poles = nt - 4
        g = np.repeat(np.arange(len(todo)), n_poles)
        a = np.arange(len(g)) - np.repeat(np.cumsum(n_poles) - n_poles, n_poles)
        lt, base, k = nt[g], t_off[g], nk[g] - 1
        # a span [t_j, t_j+1] under pole a: j in a..a+3, preferring a+2, a+1, a+3, a
        span = np.full(len(g), -1, np.int64)
        for off in (2, 1, 3, 0):
            j = a + off
            ok = (span < 0) & (j < lt - 1)
            jj = np.minimum(j, lt - 2)
            ok &= t[base + jj + 1] > t[base + jj]
            span[ok] = jj[ok]
        span = np.where(span < 0, lt - 1, span)
        s = np.minimum(t[base + span].astype(np.int64), k - 1)           # integer start of the chosen span
        x = t[base + a + 1] - s
        y = t[base + a + 2] - s
        z = t[base + a + 3] - s
        W = np.stack([
            (1 - x) * (1 - y) * (1 - z),
            x * (1 - y) * (1 - z) + (1 - x) * y * (1 - z) + (1 - x) * (1 - y) * z,
            x * y * (1 - z) + x * (1 - y) * z + (1 - x) * y * z,
            x * y * z,
        ], axis=1)
        rows = 3 * s[:, None] + np.arange(4)[None, :]
        o = 0
        for key, n in zip(todo, n_poles.tolist()):
            r, w = rows[o:o + n].copy(), W[o:o + n].copy()
            r.setflags(write=False)
            w.setflags(write=False)
            _BLOSSOM[key] = (r, w)
            o += n
    return [_BLOSSOM[k] for k in keys]


def bspline_to_bezier(P, mults: Sequence[int], axis=0) -> np.ndarray:
    """The Bezier net ((3k+1) long) of a clamped uniform-knot cubic B-spline along ``axis``."""
    P = np.moveaxis(np.asarray(P, dtype=np.float64), axis, 0)
    mults = [int(m) for m in mults]
    k = len(mults) - 1
    t = list(full_knots(mults))
    Q = P.copy()
    for i in range(1, k):
        for _ in range(3 - mults[i]):
            Q, t = _insert(Q, t, float(i))
    return np.moveaxis(Q, 0, axis)


def _insert(Q, t, u):
    """Boehm's insertion of knot u (cubic) into poles Q (along axis 0) with knot vector t."""
    t = np.asarray(t, dtype=np.float64)
    r = int(np.searchsorted(t, u, side="right")) - 1   # t[r] <= u < t[r+1]
    n = Q.shape[0]
    new = np.empty((n + 1,) + Q.shape[1:])
    new[: r - 2] = Q[: r - 2]
    for i in range(r - 2, r + 1):
        alpha = (u - t[i]) / (t[i + 3] - t[i])
        new[i] = alpha * Q[i] + (1 - alpha) * Q[i - 1]
    new[r + 1:] = Q[r:]
    t2 = np.insert(t, r + 1, u)
    return new, list(t2)


def hermite_bezier_lines(X, d_out, d_in, cont) -> np.ndarray:
    """:func:`hermite_bezier` of many splines at once, each with its own continuity (hermite_bezier is this for one).

    X, d_out, d_in: (L, k+1, ...) -- L splines of k spans along axis 1;
    cont: (L, k-1).  Returns (L, 3k+1, ...).

    Why a spline gets the same bits batched with others as alone (L = 1):
    its C2 knots are packed to the front of the tridiagonal system; shorter
    systems are padded at the end with rows 4 x = 0 coupled to nothing, which
    the forward sweep reaches only after the real rows and the backward sweep
    leaves with x = 0.0, so the real rows get ``d - 0.0 * 0.0 = d`` there.
    """
    X = np.asarray(X, dtype=np.float64)
    d_out = np.array(d_out, dtype=np.float64, copy=True)
    d_in = np.array(d_in, dtype=np.float64, copy=True)
    L = X.shape[0]
    k = X.shape[1] - 1
    tail = (None,) * (X.ndim - 2)
    if k >= 2:
        cont = np.asarray(cont, dtype=np.int64).reshape(L, k - 1)
        c1 = (cont == C1)[(slice(None), slice(None)) + tail]
        d_in[:, 1:-1] = np.where(c1, d_out[:, 1:-1], d_in[:, 1:-1])
        is_c2 = np.zeros((L, k + 1), bool)
        is_c2[:, 1:-1] = cont == C2
        n_unk = is_c2.sum(axis=1)
        U = int(n_unk.max()) if L else 0
        if U:
            real = np.arange(U)[None, :] < n_unk[:, None]
            unk = np.where(real, np.argsort(~is_c2, axis=1, kind="stable")[:, :U], 1)
            li = np.arange(L)[:, None]
            left_c2 = is_c2[li, unk - 1] & real
            right_c2 = is_c2[li, unk + 1] & real
            rhs = 3.0 * (X[li, unk + 1] - X[li, unk - 1])
            rhs -= np.where(left_c2[(slice(None), slice(None)) + tail], 0.0, d_out[li, unk - 1])
            rhs -= np.where(right_c2[(slice(None), slice(None)) + tail], 0.0, d_in[li, unk + 1])
            rhs[~real] = 0.0
            sol = thomas(left_c2.T.astype(np.float64), np.full((U, L), 4.0), right_c2.T.astype(np.float64),
                         np.swapaxes(rhs, 0, 1))
            sol = np.swapaxes(sol, 0, 1)[real]
            rl, ru = np.nonzero(real)
            d_out[rl, unk[rl, ru]] = sol
            d_in[rl, unk[rl, ru]] = sol
    B = np.empty((L, 3 * k + 1) + X.shape[2:])
    B[:, 0::3] = X
    B[:, 1::3] = X[:, :-1] + d_out[:, :-1] / 3.0
    B[:, 2::3] = X[:, 1:] - d_in[:, 1:] / 3.0
    return B


def bezier_to_bspline_lines(B, mults, counts):
    """:func:`bezier_to_bspline` of many curves at once (bezier_to_bspline is this for one).

    B: (L, 3k+1, ...) Bezier nets along axis 1, in groups of consecutive lines:
    group g has counts[g] lines, all with multiplicities mults[g].  Returns
    (L, N, ...) poles, N the largest pole count; group g's lines have
    sum(mults[g]) - 4 poles, the rest of their row is padding (zeros).
    """
    B = np.asarray(B, dtype=np.float64)
    L = B.shape[0]
    tables = blossom_tables(mults)
    N = max((len(r) for r, _ in tables), default=0)
    rows = np.zeros((L, N, 4), np.int64)
    W = np.zeros((L, N, 4))
    o = 0
    for (r, w), c in zip(tables, counts):
        rows[o:o + c, :len(r)] = r
        W[o:o + c, :len(r)] = w
        o += c
    li = np.arange(L)[:, None]
    ex = (slice(None), slice(None)) + (None,) * (B.ndim - 2)
    P = W[:, :, 0][ex] * B[li, rows[:, :, 0]]
    for c in range(1, 4):
        P = P + W[:, :, c][ex] * B[li, rows[:, :, c]]
    return P
