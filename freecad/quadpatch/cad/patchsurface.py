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
from .splines import (C1, blossom_tables, groups, bezier_to_bspline, bezier_to_bspline_lines, bspline_to_bezier,
                      hermite_bezier_lines, mults_for)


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


def _interpolate_lines(X, cont, first, last, counts, scale):
    """Bezier nets along axis 1 of the lines X (L, k+1, 3), in groups of counts[p] consecutive lines.

    Group p is one patch: its lines are its grid lines across one direction,
    in order, with continuity cont[p]; its first and last lines must become
    the exact curves first[p] and last[p] (P, 3k+1, 3).  The derivatives the
    spline does not solve for are the data's finite differences plus a
    correction blended linearly across the group so that at both ends they
    are the exact curves' own: the group's first and last lines are then
    those curves.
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
    B = hermite_bezier_lines(X, d_out, d_in, cont)
    B[start] = first
    B[stop] = last
    return B


def _bezier_nets(gs, V, edges: MeshEdges, scale=1.0):
    """The Bezier nets (3m+1, 3n+1, 3) float of grids gs (m+1, n+1) int, and the continuity at their knots.

    All patches at once: the splines along u are solved for every patch with
    as many rows (m) together, those along v for every patch with as many
    columns (n); each line sees the operations it would alone.  Returns
    (nets, continuity along u (m+1,) int per grid, along v (n+1,) int per grid).
    """
    count = len(gs)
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
        B = _interpolate_lines(V[lines], c, _side_beziers(s_v0, V, edges), _side_beziers(s_vn, V, edges),
                               counts, scale)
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
        B = _interpolate_lines(np.concatenate([rows[i] for i in idx]), c, _side_beziers(s_u0, V, edges),
                               _side_beziers(s_um, V, edges), counts, scale)
        o = 0
        for t, i in enumerate(idx):
            bez[i] = B[o:o + counts[t]]
            cv[i] = c[t]
            o += counts[t]
    return bez, cu, cv


def _spline_nets(gs, V, edges: MeshEdges, scale=1.0) -> List[SurfaceNet]:
    """Degree-3 tensor-product splines through the grids gs with the canonical sides (module docstring).

    The Bezier nets of :func:`_bezier_nets`, their knots dropped to the
    multiplicity their continuity allows: along u for every patch with as
    many rows together, then along v.
    """
    bez, cu, cv = _bezier_nets(gs, V, edges, scale)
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


def patch_nets(grids, vertices, edges: MeshEdges, degree=3, periodic=None, scale=1.0) -> List[SurfaceNet]:
    """The control nets of many patches (see the module docstring), computed together.

    periodic: one (u, v) pair per grid (default: none periodic).
    scale: multiplies the interior derivative estimates (the volume fit's
    handle_scale, so that the interior follows the shortened side handles).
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
        for i, net in zip(spline, _spline_nets([gs[i] for i in spline], V, edges, scale)):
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
