"""Control nets of the patch surfaces, in numpy.

A patch with an (m+1) x (n+1) vertex grid becomes one B-spline surface with
knots 0..m in u (grid rows) and 0..n in v (grid columns), through every grid
vertex.  Its four sides are made of the canonical curves of their mesh edges
(see :mod:`edgecurves`), so neighbouring faces share their boundaries.

Degree 3 (:func:`_spline_nets`): the surface is a tensor-product interpolating
spline, C2 across every knot line whose two ends are C2 on the patch's sides,
C1 or C0 where a side is; a knot of continuity c has multiplicity 3 - c, so a
smooth patch has about one pole per grid vertex (plus one ring), which is
what keeps the STEP file small.  The interior is free: it only has to pass
through the vertices, and its cross-derivatives follow the data.

Periodic patches (tubes, tori) keep the older cell-by-cell construction
(:func:`_cell_net`): each cell a bicubic Bezier whose sides are the canonical
curves, knots of multiplicity 2 where every vertex of a knot line is C1.  A
periodic axis drops its repeated last row of poles and is marked periodic, so
tubes and tori close without a crack.

Degree 1: the bilinear net of the grid itself.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List

import numpy as np

from .edgecurves import MeshEdges
from .splines import (C1, CACHE_PATTERNS, blossom_tables, groups, bezier_to_bspline, bezier_to_bspline_lines,
                      bspline_to_bezier, hermite_bezier_lines, mults_for)


@dataclass
class SurfaceNet:
    degree: int
    poles: np.ndarray          # (nu, nv, 3)
    umults: List[int]
    vmults: List[int]
    uknots: List[float]
    vknots: List[float]
    uperiodic: bool
    vperiodic: bool


def _side_beziers(seqs, V, edges: MeshEdges):
    """(P, 3L+1, 3) Bezier nets of the canonical curves along the vertex sequences seqs (P, L+1)."""
    ctrl = edges.controls(seqs[:, :-1], seqs[:, 1:])
    B = np.empty((seqs.shape[0], 3 * (seqs.shape[1] - 1) + 1, 3))
    B[:, 0::3] = V[seqs]
    B[:, 1::3] = ctrl[:, :, 0]
    B[:, 2::3] = ctrl[:, :, 1]
    return B


def _side_continuities(seqs, edges: MeshEdges):
    """(P, L-1) continuity at the inner vertices of the vertex sequences seqs (P, L+1)."""
    if seqs.shape[1] < 3:
        return np.zeros((seqs.shape[0], 0), np.int64)
    return edges.continuity(seqs[:, :-2], seqs[:, 1:-1], seqs[:, 2:])


def _estimates(X, cont, scale):
    """Derivative estimates leaving (d_out) and arriving at (d_in) each knot of the lines X (L, k+1, 3).

    Finite differences of the data in the uniform parametrisation: central at
    C1 knots (cont: (L, k-1)), one-sided (three points where there are) at
    the ends and at C0 knots.
    """
    k = X.shape[1] - 1
    fwd = np.zeros_like(X)
    bwd = np.zeros_like(X)
    fwd[:, :-1] = X[:, 1:] - X[:, :-1]
    bwd[:, 1:] = X[:, 1:] - X[:, :-1]
    if k >= 2:
        fwd[:, :-2] = (-3.0 * X[:, :-2] + 4.0 * X[:, 1:-1] - X[:, 2:]) / 2.0
        bwd[:, 2:] = (3.0 * X[:, 2:] - 4.0 * X[:, 1:-1] + X[:, :-2]) / 2.0
        c1 = (np.asarray(cont) == C1)[:, :, None]
        fwd[:, 1:-1] = np.where(c1, (X[:, 2:] - X[:, :-2]) / 2.0, fwd[:, 1:-1])   # central at C1 knots
    return fwd * scale, bwd * scale


def _bezier_derivatives(B):
    """(d_out, d_in) of Bezier-stitched cubics (P, 3k+1, 3) at their knots."""
    k = (B.shape[1] - 1) // 3
    d_out = np.zeros((B.shape[0], k + 1) + B.shape[2:])
    d_in = np.zeros_like(d_out)
    d_out[:, :-1] = 3.0 * (B[:, 1::3] - B[:, 0:-1:3])
    d_in[:, 1:] = 3.0 * (B[:, 3::3] - B[:, 2::3])
    return d_out, d_in


def _project_off(d, n):
    """d (..., 3) with its component along the unit normals n (..., 3) removed (n = 0: unchanged)."""
    return d - np.einsum("...k,...k->...", d, n)[..., None] * n


def _interpolate_lines(X, cont, first, last, counts, scale, end_normals=None, cross=None, end_values=None):
    """Bezier nets along axis 1 of the lines X (L, k+1, 3), in groups of counts[p] consecutive lines.

    Group p is one patch: its lines are its grid lines across one direction,
    in order, with continuity cont[p]; its first and last lines must become
    the exact curves first[p] and last[p] (P, 3k+1, 3).  The derivatives the
    spline does not solve for are the data's finite differences plus a
    correction blended linearly across the group so that at both ends they
    are the exact curves' own: the group's first and last lines are then
    those curves.
    end_normals (L, 2, 3): the end derivatives of each line are turned into
    the tangent plane of these normals at its two ends (0: none), so that
    the surface has the mesh's tangent plane at the boundary vertices.
    cross: (per group, (m+1, 2, 3) normals, (m-1,) continuity) or None per
    group: the lines are the Bezier rows of a patch whose boundary vertices
    sit on every third row; the derivatives at both ends, across the group,
    are a spline in the row direction, and it is corrected by the spline
    (of that continuity, flat at the ends) that turns it into the tangent
    planes at those vertices.
    end_values (L, 2, 3): the end derivatives of every line but the group's
    first and last are these instead (where they are finite).
    """
    counts = np.asarray(counts, dtype=np.int64)
    pat = np.repeat(np.arange(len(counts)), counts)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    stop = start + counts - 1
    w = ((np.arange(len(pat)) - start[pat]) / (counts[pat] - 1))[:, None, None]
    cont = np.asarray(cont, dtype=np.int64)[pat]
    d_out, d_in = _estimates(X, cont, scale)
    f_out, f_in = _bezier_derivatives(first)
    l_out, l_in = _bezier_derivatives(last)
    d_out = d_out + (1 - w) * (f_out - d_out[start])[pat] + w * (l_out - d_out[stop])[pat]
    d_in = d_in + (1 - w) * (f_in - d_in[start])[pat] + w * (l_in - d_in[stop])[pat]
    if end_normals is not None:
        d_out[:, 0] = _project_off(d_out[:, 0], end_normals[:, 0])
        d_in[:, -1] = _project_off(d_in[:, -1], end_normals[:, 1])
    if end_values is not None:
        inner = (np.arange(len(pat)) != start[pat]) & (np.arange(len(pat)) != stop[pat])
        given = inner & np.isfinite(end_values).all(axis=(1, 2))
        d_out[given, 0] = end_values[given, 0]
        d_in[given, -1] = end_values[given, 1]
    if cross is not None:
        _turn_cross_derivatives(d_out, d_in, cross, start, X, cont)
    B = hermite_bezier_lines(X, d_out, d_in, cont)
    B[start] = first
    B[stop] = last
    return B


#: Samples per span where the derivative across a side is fitted to the shared normal field.
FIT_SAMPLES = (1.0 / 3.0, 2.0 / 3.0)
#: Weight of the knot corrections (relative to the derivative's length) against the normal
#: mismatch (sine of the angle) at the samples: small, so that the fit is nearly exact.
FIT_DAMPING = 1e-4
#: A side whose fit would move a derivative by more than this times its length keeps its knot values.
FIT_LIMIT = 0.5


def bernstein3(s):
    """(4, q) cubic Bernstein values at s (q,)."""
    s = np.asarray(s, dtype=np.float64)
    r = 1.0 - s
    return np.stack([r ** 3, 3 * r * r * s, 3 * r * s * s, s ** 3])


def shared_normals(side, V, edges: MeshEdges, sa, sb, samples=FIT_SAMPLES):
    """(P, m, q, 3) the normal field along the sides (P, m+1) int at the samples (q,) of every span.

    sa, sb (P, m) int: the sectors (edgecurves) at each span's first and last
    vertex, on the face's side.  Both faces along a smooth mesh edge compute
    the same field: the cubic Hermite blend of the two ends' normals, leaving
    each with the derivative its sector's shape operator gives along the edge
    curve, made square to the curve's tangent.  A face fitted to it meets its
    neighbour's normal there, and the two sides of a corner ask the same twist.
    """
    a, b = side[:, :-1], side[:, 1:]
    ctrl = edges.controls(a, b)                                            # (P, m, 2, 3)
    c = np.stack([V[a], ctrl[..., 0, :], ctrl[..., 1, :], V[b]], axis=-2)  # (P, m, 4, 3)
    na = edges.sector_normal[sa]
    nb = edges.sector_normal[sb]
    flip = np.where(np.einsum("pmk,pmk->pm", na, nb) < 0, -1.0, 1.0)[..., None]
    da = -np.einsum("pmij,pmj->pmi", edges.sector_shape[sa], 3.0 * (c[..., 1, :] - c[..., 0, :]))
    db = -flip * np.einsum("pmij,pmj->pmi", edges.sector_shape[sb], 3.0 * (c[..., 3, :] - c[..., 2, :]))
    nb = flip * nb
    s = np.asarray(samples, dtype=np.float64)
    r = 1.0 - s
    dB = np.stack([-3 * r * r, 3 * r * r - 6 * r * s, 6 * r * s - 3 * s * s, 3 * s * s])   # (4, q)
    tan = np.einsum("iq,pmik->pmqk", dB, c)
    h = np.stack([(1 + 2 * s) * r * r, s * r * r, s * s * (3 - 2 * s), -s * s * r])          # Hermite (4, q)
    blend = np.einsum("q,pmk->pmqk", h[0], na) + np.einsum("q,pmk->pmqk", h[1], da) + \
        np.einsum("q,pmk->pmqk", h[2], nb) + np.einsum("q,pmk->pmqk", h[3], db)
    tu = tan / np.maximum(np.linalg.norm(tan, axis=-1, keepdims=True), 1e-300)
    n = blend - np.einsum("pmqk,pmqk->pmq", blend, tu)[..., None] * tu
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)


_CARDINALS: dict = {}


def _cached(key, make):
    """A small table made once per knot pattern (the caches start again above CACHE_PATTERNS)."""
    if len(_CARDINALS) > CACHE_PATTERNS:
        _CARDINALS.clear()
    if key not in _CARDINALS:
        _CARDINALS[key] = make()
    return _CARDINALS[key]


def _cardinals(G, m, cont):
    """(G, m+3, 3m+1) Bezier values of the correction splines' cardinal functions: the m+1 knot
    values first, then the derivatives at the two ends (the corner twists); cont (G, m-1)."""
    def make(pattern):
        k1 = m + 1
        eye = np.zeros((m + 3, k1, 3))
        eye[np.arange(k1), np.arange(k1), 0] = 1.0
        eye[k1, 0, 1] = 1.0
        eye[k1 + 1, -1, 2] = 1.0
        c = np.broadcast_to(np.asarray(pattern, dtype=np.int64), (m + 3, m - 1))
        return hermite_bezier_lines(eye[..., :1], eye[..., 1:2], eye[..., 2:3], c)[..., 0]
    cont = np.asarray(cont, dtype=np.int64).reshape(G, m - 1)
    return np.stack([_cached(("card", m) + tuple(c), lambda c=c: make(c)) for c in cont.tolist()])


def _end_cardinal(cont, end, samples):
    """(G, q) the cardinal function of a spline's end derivative (0: first knot, 1: last) of
    continuity cont (G, k-1) at the samples of its first (last) span."""
    def make(pattern):
        k = len(pattern) + 1
        X = np.zeros((1, k + 1, 1))
        d0, d1 = X.copy(), X.copy()
        (d1 if end else d0)[:, -1 if end else 0] = 1.0
        B = hermite_bezier_lines(X, d0, d1, np.asarray(pattern, dtype=np.int64).reshape(1, k - 1))[0, :, 0]
        span = B[-4:] if end else B[:4]
        return bernstein3(samples).T @ span
    cont = np.asarray(cont, dtype=np.int64)
    return np.stack([_cached(("end", end, tuple(samples)) + tuple(c), lambda c=c: make(c))
                     for c in cont.reshape(len(cont), -1).tolist()])


def _turn_cross_derivatives(d_out, d_in, cross, start, X, cont_lines):
    """Correct the end derivatives d_out[:, 0] and d_in[:, -1] of every group (see _interpolate_lines), in place.

    Each is a spline across the group (its Bezier values on the group's
    lines), with the patch's boundary vertices every third line.  A
    correction spline of the same continuity is added: at each inner knot it
    takes the derivative into the tangent plane there and then moves it
    inside that plane, and it changes the corner twists, least squares, so
    that between the knots it is square to the shared normal field
    (cross[g][2], see shared_normals) at FIT_SAMPLES.  A corner twist also
    turns the other side through that corner (the group's first and last
    lines, X and cont_lines as in _interpolate_lines), so the other side's
    span at that corner is fitted too.
    """
    jobs = [g for g, c in enumerate(cross) if c is not None]
    for m, idx in groups([len(cross[g][0]) - 1 for g in jobs]):
        sel = np.array([jobs[i] for i in idx])
        G = len(sel)
        fit = _SideFit(m=m, rows=start[sel][:, None] + 3 * np.arange(m + 1)[None],
                       allr=start[sel][:, None] + np.arange(3 * m + 1)[None],
                       data=[np.stack([cross[g][c] for g in sel]) for c in range(5)])
        fit.card = _cardinals(G, m, fit.data[1])
        spans = 3 * np.arange(m)[:, None] + np.arange(4)[None, :]                    # (m, 4)
        fit.phi = np.einsum("iq,gjmi->gjmq", bernstein3(FIT_SAMPLES), fit.card[:, :, spans])
        fit.spans = spans
        # the lines next to the u sides: 0, 1 and 3m-1, 3m of each group
        fit.near = np.stack([fit.allr[:, 0], fit.allr[:, 1], fit.allr[:, -2], fit.allr[:, -1]], axis=1)
        for side in (0, 1):
            _fit_side(fit, side, d_out, d_in, X, cont_lines)


@dataclass
class _SideFit:
    """What the fits of one group of patches (same m) share.

    m : spans along the fitted sides; rows (G, m+1), allr (G, 3m+1) : the lines
    at the knots and all lines of each patch; data : normals (G, m+1, 2, 3),
    continuity (G, m-1), shared normal fields (G, 2, m, q, 3), unit side
    tangents (G, 2, m+1, 3), the u sides' fields at their two end spans
    (G, 2, 2, q, 3); card (G, m+3, 3m+1) and phi (G, m+3, m, q) : the
    correction's cardinal functions and their values at the samples;
    spans (m, 4); near (G, 4) : lines 0, 1, 3m-1, 3m of each patch.
    """

    m: int
    rows: np.ndarray
    allr: np.ndarray
    data: list
    card: np.ndarray = None
    phi: np.ndarray = None
    spans: np.ndarray = None
    near: np.ndarray = None


def _damped_solve(A, rhs) -> np.ndarray:
    """(G, k) least-squares solutions of the systems A (G, r, k), rhs (G, r), damped by FIT_DAMPING; a
    system whose solution moves anything by FIT_LIMIT or more is solved again, damped a hundred times
    more (twice), and left at zero if it still does."""
    AtA = np.einsum("gri,grj->gij", A, A)
    Atb = np.einsum("gri,gr->gi", A, rhs)[..., None]
    x = np.zeros(Atb.shape[:2])
    todo = np.arange(len(A))
    for damping in (FIT_DAMPING, 100.0 * FIT_DAMPING, 1e4 * FIT_DAMPING):
        if not len(todo):
            break
        sol = np.linalg.solve(AtA[todo] + damping * np.eye(A.shape[2])[None], Atb[todo])[..., 0]
        ok = np.isfinite(sol).all(axis=1) & (np.abs(sol) < FIT_LIMIT).all(axis=1)
        x[todo[ok]] = sol[ok]
        todo = todo[~ok]
    return x


def _fit_side(fit: _SideFit, side, d_out, d_in, X, cont_lines) -> None:
    """One side's fit (0: v = 0, the d_out[:, 0] field; 1: v = n, the d_in[:, -1] field), in place."""
    m, rows, allr = fit.m, fit.rows, fit.allr
    normals, cont, field, tangent, ufield = fit.data
    d = d_out[:, 0] if side == 0 else d_in[:, -1]
    G = len(rows)
    k1 = m + 1
    free = np.r_[1:m, k1, k1 + 1]                                                # inner knots, both twists
    N = normals[:, :, side]
    D = d[rows]
    delta = -np.einsum("gik,gik->gi", D, N)[..., None] * N                      # into the tangent planes
    delta[:, 0] = 0.0
    delta[:, -1] = 0.0
    zero = np.zeros_like(delta)
    d[allr] += hermite_bezier_lines(delta, zero, zero, cont)
    Bq = bernstein3(FIT_SAMPLES)
    q = len(FIT_SAMPLES)
    F = field[:, side]
    Dq = np.einsum("iq,gmik->gmqk", Bq, d[allr][:, fit.spans])
    length = np.maximum(np.linalg.norm(Dq, axis=-1), 1e-300)                     # (G, m, q)
    resid = [(np.einsum("gmqk,gmqk->gmq", Dq, F) / length).reshape(G, -1)]
    e1 = tangent[:, side]
    e2 = np.cross(N, e1)
    L = np.linalg.norm(d[rows], axis=-1)                                        # (G, m+1)
    corner = np.broadcast_to(np.eye(3), (G, 2, 3, 3)) * np.stack([L[:, 0], L[:, -1]], 1)[:, :, None, None]
    dirs = np.concatenate([np.stack([e1[:, 1:m], e2[:, 1:m], np.zeros_like(e1[:, 1:m])], 2)
                           * L[:, 1:m, None, None], corner], axis=1)            # (G, nfree, 3, 3)
    A = [(np.einsum("gjmq,gjbk,gmqk->gmqjb", fit.phi[:, free], dirs, F)
          / length[..., None, None]).reshape(G, m * q, -1)]
    # the u sides' spans at this side's two corners: a change of line 1 (3m-1) by c at v's end
    # changes that side's cross derivative by 3 psi c (-3 psi c)
    lines = fit.near.ravel()
    B0 = hermite_bezier_lines(X[lines], d_out[lines], d_in[lines], cont_lines[lines]).reshape(G, 4, -1, 3)
    psi = _end_cardinal(cont_lines[fit.near[:, 0]], side, FIT_SAMPLES)          # (G, q)
    n_v = (B0.shape[2] - 1) // 3
    span = slice(0, 4) if side == 0 else slice(3 * n_v - 3, 3 * n_v + 1)
    for u, (r0, r1, sign, at) in enumerate(((0, 1, 1.0, 1), (3, 2, -1.0, 3 * m - 1))):
        Du = 3.0 * sign * (B0[:, r1, span] - B0[:, r0, span])                   # (G, 4, 3)
        Duq = np.einsum("iq,gik->gqk", Bq, Du)
        Fu = ufield[:, u, side]                                                 # (G, q, 3)
        lu = np.maximum(np.linalg.norm(Duq, axis=-1), 1e-300)
        resid.append(np.einsum("gqk,gqk->gq", Duq, Fu) / lu)
        # line `at` moves by card[.., at] (dirs x) at v's end, the side's cross derivative by sign 3 psi that
        coef = 3.0 * psi[:, :, None] * fit.card[:, free, at][:, None, :] / lu[..., None]      # (G, q, nfree)
        A.append((sign * np.einsum("gqj,gjbk,gqk->gqjb", coef, dirs, Fu)).reshape(G, q, -1))
    A = np.concatenate(A, axis=1)
    rhs = -np.concatenate(resid, axis=1)
    x = _damped_solve(A, rhs).reshape(G, len(free), 3)
    move = np.einsum("gjb,gjbk->gjk", x, dirs)
    knots = np.zeros_like(delta)
    knots[:, 1:m] = move[:, :m - 1]
    dstart = np.zeros_like(delta)
    dend = np.zeros_like(delta)
    dstart[:, 0] = move[:, m - 1]
    dend[:, -1] = move[:, m]
    d[allr] += hermite_bezier_lines(knots, dstart, dend, cont)


def _side_sectors(g_side, g_inner, edges: MeshEdges) -> np.ndarray:
    """(P, L) int the sectors of the patch at its side vertices g_side (P, L).

    Between the corners the sector of the grid edge towards g_inner (inside
    the patch); at the two corners the sector both sides leaving the corner share.
    """
    S = edges.tangent_sector(g_side, g_inner)
    for k, nxt in ((0, 1), (-1, -2)):
        S[:, k] = edges.corner_sector_of(g_side[:, k], g_side[:, nxt], g_inner[:, k])
    return S


def _side_normals(g_side, g_inner, edges: MeshEdges):
    """(P, L, 3) the tangent-plane normals at the side vertices in the patch's sector (_side_sectors),
    zero at the two corners (their side curves decide)."""
    N = edges.tangent_normal(g_side, g_inner)
    N[:, 0] = 0.0
    N[:, -1] = 0.0
    return N


def _cross_data(gs, V, edges: MeshEdges, conts) -> list:
    """What _turn_cross_derivatives needs of the v = 0 and v = n sides of each grid (m+1, n+1) of gs,
    conts its continuity along u (m-1,): per grid (tangent-plane normals (m+1, 2, 3), the
    continuity, shared normal field (2, m, q, 3), unit side tangents at the knots (2, m+1, 3),
    the u = 0 and u = m sides' shared fields at their first and last spans (2, 2, q, 3)).
    Grids of one shape are done together."""
    out = [None] * len(gs)
    q = len(FIT_SAMPLES)
    for _, idx in groups([g.shape[0] * 100003 + g.shape[1] for g in gs]):
        G = np.stack([gs[i] for i in idx])                                   # (K, m+1, n+1)
        K, m1 = G.shape[0], G.shape[1]
        sides = np.stack([G[:, :, 0], G[:, :, -1]], axis=1).reshape(2 * K, m1)
        inner = np.stack([G[:, :, 1], G[:, :, -2]], axis=1).reshape(2 * K, m1)
        normals = _side_normals(sides, inner, edges).reshape(K, 2, m1, 3)
        full = _side_sectors(sides, inner, edges)
        field = shared_normals(sides, V, edges, full[:, :-1], full[:, 1:]).reshape(K, 2, m1 - 1, q, 3)
        ctrl = edges.controls(sides[:, :-1], sides[:, 1:])                    # (2K, m, 2, 3)
        tan = np.empty((2 * K, m1, 3))
        tan[:, :-1] = ctrl[:, :, 0] - V[sides[:, :-1]]
        tan[:, -1] = V[sides[:, -1]] - ctrl[:, -1, 1]
        tan /= np.maximum(np.linalg.norm(tan, axis=-1, keepdims=True), 1e-300)
        tan = tan.reshape(K, 2, m1, 3)
        usides = np.stack([G[:, 0, :], G[:, -1, :]], axis=1).reshape(2 * K, -1)
        ufull = _side_sectors(usides, np.stack([G[:, 1, :], G[:, -2, :]], axis=1).reshape(2 * K, -1), edges)
        ufield = shared_normals(usides[:, np.r_[0, 1, -2, -1]].reshape(4 * K, 2), V, edges,
                                ufull[:, [0, -2]].reshape(4 * K, 1), ufull[:, [1, -1]].reshape(4 * K, 1))
        ufield = ufield.reshape(K, 2, 2, q, 3)
        for t, i in enumerate(idx):
            out[i] = (np.swapaxes(normals[t], 0, 1), conts[i], field[t], tan[t], ufield[t])
    return out


#: A patch with a grid line inside it whose two sides' tangent planes differ by more than this folds.
FOLD_COS = np.cos(np.radians(60.0))


def _folded(gs, edges: MeshEdges) -> List[bool]:
    """Per grid, True where a grid line inside it is a sharp crease (the tangent planes of its two
    sides more than 60 degrees apart): such a patch folds, no tangent plane serves it, and it keeps
    the plain estimates."""
    out = []
    for g in gs:
        a = np.concatenate([g[1:-1, :-1].ravel(), g[:-1, 1:-1].ravel()])
        b = np.concatenate([g[1:-1, 1:].ravel(), g[1:, 1:-1].ravel()])
        if not len(a):
            out.append(False)
            continue
        es = edges.end_sector[edges.lookup(a, b)]
        cos = np.abs(np.einsum("...k,...k->...", edges.sector_normal[es[:, :, 0]], edges.sector_normal[es[:, :, 1]]))
        out.append(bool(np.any(cos < FOLD_COS)))
    return out


def _bezier_nets(gs, V, edges: MeshEdges, scale=1.0, fit_both=True, fit=True):
    """The Bezier nets (3m+1, 3n+1, 3) float of grids gs (m+1, n+1) int, and the continuity at their knots.

    All patches at once: the splines along u are solved for every patch with
    as many rows (m) together, those along v for every patch with as many
    columns (n); each line sees the operations it would alone.  Returns
    (nets, continuity along u (m+1,) int per grid, along v (n+1,) int per grid).
    The derivatives across each side at its vertices lie in the mesh's
    tangent planes there (edges.tangent_normal), the sides' own curves too,
    so neighbouring faces share their normal at every boundary vertex.
    Between the vertices the derivatives across the v sides are fitted to the
    normal field shared with the neighbour (_turn_cross_derivatives); with
    fit_both, those across the u sides are too, taken from the same
    construction on the transposed grids (where they are v sides).
    """
    count = len(gs)
    folded = _folded(gs, edges) if fit else [True] * count     # fit=False: every patch keeps the estimates
    u_values = [None] * count
    if fit_both and fit:
        bez_t, _, _ = _bezier_nets([np.ascontiguousarray(g.T) for g in gs], V, edges, scale, fit_both=False)
        for i, bt in enumerate(bez_t):
            u_values[i] = np.stack([3.0 * (bt[::3, 1] - bt[::3, 0]), 3.0 * (bt[::3, -1] - bt[::3, -2])], axis=1)
            if folded[i]:
                u_values[i][:] = np.nan
    ms = [g.shape[0] - 1 for g in gs]
    ns = [g.shape[1] - 1 for g in gs]
    cu = [None] * count
    cv = [None] * count
    rows = [None] * count          # (3m+1, n+1, 3): the splines along u through every grid column
    for m, idx in groups(ms):
        G = [gs[i] for i in idx]
        s_v0 = np.stack([g[:, 0] for g in G])           # v = 0, along u
        s_vn = np.stack([g[:, -1] for g in G])
        c = np.minimum(_side_continuities(s_v0, edges), _side_continuities(s_vn, edges))
        lines = np.concatenate([g.T for g in G])        # (sum of n+1, m+1)
        counts = [g.shape[1] for g in G]
        # u = 0 and u = m sides: their vertices are the lines' ends
        n0 = np.concatenate([_side_normals(g[0:1, :], g[1:2, :], edges)[0] * (not folded[i]) for g, i in zip(G, idx)])
        nm = np.concatenate([_side_normals(g[-1:, :], g[-2:-1, :], edges)[0] * (not folded[i])
                             for g, i in zip(G, idx)])
        values = np.concatenate([u_values[i] for i in idx]) if fit_both else None
        B = _interpolate_lines(V[lines], c, _side_beziers(s_v0, V, edges), _side_beziers(s_vn, V, edges),
                               counts, scale, end_normals=np.stack([n0, nm], axis=1), end_values=values)
        o = 0
        for t, i in enumerate(idx):
            rows[i] = np.swapaxes(B[o:o + counts[t]], 0, 1)
            cu[i] = c[t]
            o += counts[t]
    bez = [None] * count           # (3m+1, 3n+1, 3): the full Bezier net
    for n, idx in groups(ns):
        G = [gs[i] for i in idx]
        s_u0 = np.stack([g[0, :] for g in G])           # u = 0, along v
        s_um = np.stack([g[-1, :] for g in G])
        c = np.minimum(_side_continuities(s_u0, edges), _side_continuities(s_um, edges))
        counts = [3 * ms[i] + 1 for i in idx]
        # v = 0 and v = n sides: the lines' ends along every Bezier row
        cross = _cross_data([gs[i] for i in idx], V, edges, [cu[i] for i in idx])
        cross = [None if folded[i] else c for i, c in zip(idx, cross)]
        B = _interpolate_lines(np.concatenate([rows[i] for i in idx]), c, _side_beziers(s_u0, V, edges),
                               _side_beziers(s_um, V, edges), counts, scale, cross=cross)
        o = 0
        for t, i in enumerate(idx):
            bez[i] = B[o:o + counts[t]]
            cv[i] = c[t]
            o += counts[t]
    return bez, cu, cv


def _spline_nets(gs, V, edges: MeshEdges, scale=1.0, fit=True) -> List[SurfaceNet]:
    """Degree-3 tensor-product splines through the grids gs with the canonical sides (module docstring).

    The Bezier nets of :func:`_bezier_nets`, their knots dropped to the
    multiplicity their continuity allows: along u for every patch with as
    many rows together, then along v.
    """
    bez, cu, cv = _bezier_nets(gs, V, edges, scale, fit=fit)
    count = len(gs)
    ms = [g.shape[0] - 1 for g in gs]
    ns = [g.shape[1] - 1 for g in gs]
    umults = [mults_for(c) for c in cu]
    vmults = [mults_for(c) for c in cv]
    blossom_tables(umults + vmults)     # every conversion table in one pass
    half = [None] * count          # (poles along u, 3n+1, 3)
    for m, idx in groups(ms):
        counts = [3 * ns[i] + 1 for i in idx]
        P = bezier_to_bspline_lines(np.concatenate([np.swapaxes(bez[i], 0, 1) for i in idx]),
                                    [umults[i] for i in idx], counts)
        o = 0
        for t, i in enumerate(idx):
            half[i] = np.swapaxes(P[o:o + counts[t], :sum(umults[i]) - 4], 0, 1)
            o += counts[t]
    nets = [None] * count
    for n, idx in groups(ns):
        counts = [half[i].shape[0] for i in idx]
        P = bezier_to_bspline_lines(np.concatenate([half[i] for i in idx]), [vmults[i] for i in idx], counts)
        o = 0
        for t, i in enumerate(idx):
            nets[i] = SurfaceNet(
                degree=3, poles=np.ascontiguousarray(P[o:o + counts[t], :sum(vmults[i]) - 4]),
                umults=umults[i], vmults=vmults[i],
                uknots=[float(j) for j in range(ms[i] + 1)], vknots=[float(j) for j in range(ns[i] + 1)],
                uperiodic=False, vperiodic=False,
            )
            o += counts[t]
    return nets


def _mults(cells, degree, periodic):
    if periodic:
        return [degree] * (cells + 1)
    return [degree + 1] + [degree] * (cells - 1) + [degree + 1]


def patch_nets(grids, vertices, edges: MeshEdges, degree=3, periodic=None, scale=1.0,
               fit=True) -> List[SurfaceNet]:
    """The control nets of many patches (see the module docstring), computed together.

    periodic: one (u, v) pair per grid (default: none periodic).
    scale: multiplies the interior derivative estimates (the volume fit's
    handle_scale, so that the interior follows the shortened side handles).
    fit: fit the derivatives across the sides to the normal fields shared
    with the neighbours (tangent seams); False keeps the vertex tangent
    planes but not the fit between them, several times faster.
    Each net is the same, bit for bit, whichever patches it is computed with.
    """
    gs = [np.asarray(g, dtype=np.int64) for g in grids]
    periodic = [(False, False)] * len(gs) if periodic is None else list(periodic)
    V = np.asarray(vertices, dtype=np.float64)
    nets = [None] * len(gs)
    spline = []
    for i, (g, per) in enumerate(zip(gs, periodic)):
        if degree == 3 and not (per[0] or per[1]):
            spline.append(i)
        else:
            nets[i] = _cell_net(g, V, edges, degree, per)
    if spline:
        for i, net in zip(spline, _spline_nets([gs[i] for i in spline], V, edges, scale, fit)):
            nets[i] = net
    return nets


def _cell_net(g, V, edges: MeshEdges, degree, periodic) -> SurfaceNet:
    """Cell-by-cell net: each cell a Bezier whose sides are the canonical curves (module docstring)."""
    m, n = g.shape[0] - 1, g.shape[1] - 1
    if degree == 1:
        P = V[g]
    else:
        P = np.empty((3 * m + 1, 3 * n + 1, 3))
        P[::3, ::3] = V[g]
        cu = edges.controls(g[:-1, :], g[1:, :])          # (m, n+1, 2, 3) along u
        P[1::3, ::3] = cu[:, :, 0]
        P[2::3, ::3] = cu[:, :, 1]
        cv = edges.controls(g[:, :-1], g[:, 1:])          # (m+1, n, 2, 3) along v
        P[::3, 1::3] = cv[:, :, 0]
        P[::3, 2::3] = cv[:, :, 1]
        # Interior (twist) points: the parallelogram rule at each cell corner,
        # i.e. zero twist, which keeps every cell inside its boundary's hull.
        c00 = P[0:-1:3, 0:-1:3]
        c10 = P[3::3, 0:-1:3]
        c01 = P[0:-1:3, 3::3]
        c11 = P[3::3, 3::3]
        P[1::3, 1::3] = P[1::3, 0:-1:3] + P[0:-1:3, 1::3] - c00
        P[2::3, 1::3] = P[2::3, 0:-1:3] + P[3::3, 1::3] - c10
        P[1::3, 2::3] = P[1::3, 3::3] + P[0:-1:3, 2::3] - c01
        P[2::3, 2::3] = P[2::3, 3::3] + P[3::3, 2::3] - c11
    pu, pv = bool(periodic[0]), bool(periodic[1])
    umults = _mults(m, degree, pu)
    vmults = _mults(n, degree, pv)
    if degree == 3:
        # A knot line whose every vertex joins its two edge curves C1 (mirrored
        # handles) drops to multiplicity 2 (exact knot removal).
        for i in np.flatnonzero(_smooth_knots(g, edges)) + 1:
            umults[i] = 2
        for j in np.flatnonzero(_smooth_knots(g.T, edges)) + 1:
            vmults[j] = 2
        P = bezier_to_bspline(P, [4] + umults[1:-1] + [4], axis=0)
        P = bezier_to_bspline(P, [4] + vmults[1:-1] + [4], axis=1)
    # a periodic axis: its last row repeats the first (the seam has multiplicity 3)
    if pu:
        P = P[:-1]
    if pv:
        P = P[:, :-1]
    return SurfaceNet(
        degree=degree,
        poles=P,
        umults=umults,
        vmults=vmults,
        uknots=[float(i) for i in range(m + 1)],
        vknots=[float(j) for j in range(n + 1)],
        uperiodic=pu,
        vperiodic=pv,
    )


def _smooth_knots(g, edges: MeshEdges) -> np.ndarray:
    """(m-1,) True where interior knot line i of the grid's first axis is C1 at every vertex."""
    if g.shape[0] < 3:
        return np.zeros(0, bool)
    return np.all(edges.continuity(g[:-2], g[1:-1], g[2:]) >= C1, axis=1)


def bezier_poles(net: SurfaceNet) -> np.ndarray:
    """The full Bezier net ((p*m+1) x (p*n+1)) of a net, with removed knots put back and the seam repeated.

    A periodic axis (seam of multiplicity p, as this module and OpenCASCADE's
    reader make them) is the clamped spline through its poles and the first again.
    """
    P = net.poles
    for axis, mults, periodic in ((0, net.umults, net.uperiodic), (1, net.vmults, net.vperiodic)):
        Q = np.moveaxis(P, axis, 0)
        if periodic:
            Q = np.concatenate([Q, Q[:1]], axis=0)
        if net.degree == 3:
            Q = bspline_to_bezier(Q, [4] + list(mults[1:-1]) + [4])
        P = np.moveaxis(Q, 0, axis)
    return P


def _bernstein(p, s):
    from math import comb
    return [comb(p, k) * s ** k * (1 - s) ** (p - k) for k in range(p + 1)]


def _bernstein_d(p, s):
    """Bernstein values and first derivatives of degree p at s."""
    b = _bernstein(p, s)
    lower = _bernstein(p - 1, s)
    d = []
    for k in range(p + 1):
        left = lower[k - 1] if k >= 1 else 0.0
        right = lower[k] if k <= p - 1 else 0.0
        d.append(p * (left - right))
    return b, d


def net_flux_volume(net: SurfaceNet, order: int = 6, origin=None) -> float:
    """(1/3) * integral of x . (S_u x S_v) over the surface: its share of an enclosed volume.

    Gauss-Legendre per Bezier cell, exact up to the quadrature order; used to
    check OpenCASCADE's own volume and to report one that does not depend on
    its integration settings.  ``origin``: the point volumes are measured
    from (a closed surface's total does not depend on it, but its rounding does).
    """
    p = net.degree
    P = bezier_poles(net)
    m = (P.shape[0] - 1) // p
    n = (P.shape[1] - 1) // p
    x, w = np.polynomial.legendre.leggauss(order)
    s = (x + 1) / 2
    w = w / 2
    bs, ds = _bernstein_d(p, s)
    B = np.array(bs)   # (p+1, q)
    D = np.array(ds)
    # cells: (m, n, p+1, p+1, 3)
    iu = (np.arange(m)[:, None] * p + np.arange(p + 1)[None, :])
    iv = (np.arange(n)[:, None] * p + np.arange(p + 1)[None, :])
    C = P[iu[:, None, :, None], iv[None, :, None, :]]
    S = np.einsum("aq,br,mnabk->mnqrk", B, B, C)
    if origin is not None:
        S = S - np.asarray(origin, dtype=np.float64)
    Su = np.einsum("aq,br,mnabk->mnqrk", D, B, C)
    Sv = np.einsum("aq,br,mnabk->mnqrk", B, D, C)
    f = np.einsum("mnqrk,mnqrk->mnqr", S, np.cross(Su, Sv))
    return float(np.einsum("mnqr,q,r->", f, w, w) / 3.0)
