"""Control nets of the patch surfaces, in numpy.

A patch with an (m+1) x (n+1) vertex grid becomes one B-spline surface with
knots 0..m in u (grid rows) and 0..n in v (grid columns), through every grid
vertex.  Its four sides are made of the canonical curves of their mesh edges
(see :mod:`edgecurves`), so neighbouring faces share their boundaries.

Degree 3 (:func:`_spline_net`): the surface is a tensor-product interpolating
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
from .splines import C1, bezier_to_bspline, bspline_to_bezier, hermite_bezier, mults_for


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
    bezier: np.ndarray = None  # the full (3m+1) x (3n+1) Bezier net where it was built that way


def _side_bezier(seq, V, edges: MeshEdges):
    """(3L+1, 3) Bezier net of the canonical curves along the vertex sequence seq."""
    ctrl = edges.controls(seq[:-1], seq[1:])
    B = np.empty((3 * (len(seq) - 1) + 1, 3))
    B[0::3] = V[seq]
    B[1::3] = ctrl[:, 0]
    B[2::3] = ctrl[:, 1]
    return B


def _side_continuity(seq, edges: MeshEdges):
    if len(seq) < 3:
        return np.zeros(0, np.int64)
    return edges.continuity(seq[:-2], seq[1:-1], seq[2:])


def _estimates(X, cont, scale):
    """Derivative estimates leaving (d_out) and arriving at (d_in) each knot of X (axis 0).

    Finite differences of the data in the uniform parametrisation: central at
    C1 knots, one-sided (three points where there are) at the ends and at C0
    knots.
    """
    k = X.shape[0] - 1
    fwd = np.zeros_like(X)
    bwd = np.zeros_like(X)
    fwd[:-1] = X[1:] - X[:-1]
    bwd[1:] = X[1:] - X[:-1]
    if k >= 2:
        fwd[:-2] = (-3.0 * X[:-2] + 4.0 * X[1:-1] - X[2:]) / 2.0
        bwd[2:] = (3.0 * X[2:] - 4.0 * X[1:-1] + X[:-2]) / 2.0
    if k >= 2:
        c1 = np.flatnonzero(np.asarray(cont) == C1)
        fwd[c1 + 1] = (X[c1 + 2] - X[c1]) / 2.0          # central differences at C1 knots
    return fwd * scale, bwd * scale


def _bezier_derivatives(B):
    """(d_out, d_in) of a Bezier-stitched cubic (axis 0) at its knots."""
    k = (B.shape[0] - 1) // 3
    d_out = np.zeros((k + 1,) + B.shape[1:])
    d_in = np.zeros_like(d_out)
    d_out[:-1] = 3.0 * (B[1::3] - B[0:-1:3])
    d_in[1:] = 3.0 * (B[3::3] - B[2::3])
    return d_out, d_in


def _interpolate_axis(X, cont, first, last, scale):
    """Bezier net along axis 0 through X, matching the exact curves first (X[:, 0]) and last (X[:, -1]).

    The derivatives the spline does not solve for are the data's finite
    differences plus a correction blended linearly across axis 1 so that at
    both ends they are the exact curves' own: the result's first and last
    columns are then those curves.
    """
    d_out, d_in = _estimates(X, cont, scale)
    f_out, f_in = _bezier_derivatives(first)
    l_out, l_in = _bezier_derivatives(last)
    cols = X.shape[1]
    w = (np.arange(cols) / (cols - 1))[None, :, None]
    d_out = d_out + (1 - w) * (f_out - d_out[:, 0])[:, None] + w * (l_out - d_out[:, -1])[:, None]
    d_in = d_in + (1 - w) * (f_in - d_in[:, 0])[:, None] + w * (l_in - d_in[:, -1])[:, None]
    B = hermite_bezier(X, d_out, d_in, cont, axis=0)
    B[:, 0] = first
    B[:, -1] = last
    return B


def _spline_net(g, V, edges: MeshEdges, scale=1.0) -> SurfaceNet:
    """Degree-3 tensor-product spline through the grid with the canonical sides (module docstring)."""
    m, n = g.shape[0] - 1, g.shape[1] - 1
    s_v0 = _side_bezier(g[:, 0], V, edges)      # v = 0, along u
    s_vn = _side_bezier(g[:, n], V, edges)
    s_u0 = _side_bezier(g[0, :], V, edges)      # u = 0, along v
    s_um = _side_bezier(g[m, :], V, edges)
    cu = np.minimum(_side_continuity(g[:, 0], edges), _side_continuity(g[:, n], edges))
    cv = np.minimum(_side_continuity(g[0, :], edges), _side_continuity(g[m, :], edges))
    D = V[g]
    rows = _interpolate_axis(D, cu, s_v0, s_vn, scale)                                # (3m+1, n+1, 3)
    B = _interpolate_axis(np.swapaxes(rows, 0, 1), cv, s_u0, s_um, scale)             # (3n+1, 3m+1, 3)
    B = np.ascontiguousarray(np.swapaxes(B, 0, 1))
    umults = mults_for(cu)
    vmults = mults_for(cv)
    P = bezier_to_bspline(bezier_to_bspline(B, umults, axis=0), vmults, axis=1)
    return SurfaceNet(
        degree=3, poles=P, umults=umults, vmults=vmults,
        uknots=[float(i) for i in range(m + 1)], vknots=[float(j) for j in range(n + 1)],
        uperiodic=False, vperiodic=False, bezier=B,
    )


def _mults(cells, degree, periodic):
    if periodic:
        return [degree] * (cells + 1)
    return [degree + 1] + [degree] * (cells - 1) + [degree + 1]


def patch_net(grid, vertices, edges: MeshEdges, degree=3, periodic=(False, False), scale=1.0) -> SurfaceNet:
    """The control net of one patch (see the module docstring).

    scale: multiplies the interior derivative estimates (the volume fit's
    handle_scale, so that the interior follows the shortened side handles).
    """
    g = np.asarray(grid, dtype=np.int64)
    if degree == 3 and not (periodic[0] or periodic[1]):
        return _spline_net(g, vertices, edges, scale)
    return _cell_net(g, vertices, edges, degree, periodic)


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
    bezier = None
    if degree == 3:
        # A knot line whose every vertex joins its two edge curves C1 (mirrored
        # handles) drops to multiplicity 2 (exact knot removal).
        bezier = P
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
        bezier=bezier,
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
    if net.bezier is not None:
        return net.bezier
    P = net.poles
    for axis, mults, periodic in ((0, net.umults, net.uperiodic), (1, net.vmults, net.vperiodic)):
        Q = np.moveaxis(P, axis, 0)
        if periodic:
            Q = np.concatenate([Q, Q[:1]], axis=0)
        if net.degree == 3:
            Q = bspline_to_bezier(Q, [4] + list(mults[1:-1]) + [4])
        P = np.moveaxis(Q, 0, axis)
    return P


def evaluate_net(net: SurfaceNet, u, v) -> np.ndarray:
    """Points of the surface at integer-or-not (u, v) in numpy (for reports and tests).

    Only for non-rational Bezier-stitched nets (multiplicity == degree), which is
    all this module makes.
    """
    p = net.degree
    P = bezier_poles(net)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    m = (P.shape[0] - 1) // p
    n = (P.shape[1] - 1) // p
    iu = np.clip(np.floor(u).astype(np.int64), 0, m - 1)
    iv = np.clip(np.floor(v).astype(np.int64), 0, n - 1)
    s = u - iu
    t = v - iv
    bs = _bernstein(p, s)
    bt = _bernstein(p, t)
    out = np.zeros(u.shape + (3,))
    for a in range(p + 1):
        for b in range(p + 1):
            out += (bs[a] * bt[b])[..., None] * P[iu * p + a, iv * p + b]
    return out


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
