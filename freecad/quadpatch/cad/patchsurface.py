"""Control nets of the patch surfaces, in numpy.

A patch with an (m+1) x (n+1) vertex grid becomes one B-spline surface with
knots 0..m in u (grid rows) and 0..n in v (grid columns).  Degree 3: every knot
has multiplicity 3, so each grid cell is its own bicubic Bezier, each grid
vertex is a pole (the surface passes through it exactly), and each cell side is
the canonical curve of its mesh edge (see :mod:`edgecurves`): neighbouring
faces share their boundaries bit for bit.  Degree 1: the bilinear net of the
grid itself.

A periodic axis drops its repeated last row of poles and is marked periodic,
so tubes and tori close without a crack.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List

import numpy as np

from .edgecurves import MeshEdges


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


def _mults(cells, degree, periodic):
    if periodic:
        return [degree] * (cells + 1)
    return [degree + 1] + [degree] * (cells - 1) + [degree + 1]


def patch_net(grid, vertices, edges: MeshEdges, degree=3, periodic=(False, False)) -> SurfaceNet:
    """The control net of one patch (see the module docstring)."""
    g = np.asarray(grid, dtype=np.int64)
    m, n = g.shape[0] - 1, g.shape[1] - 1
    V = vertices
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
        # handles) drops to multiplicity 2: the vertex row of poles is then the
        # midpoint of its neighbours and is left out (exact knot removal).
        su = _smooth_knots(g, edges)
        sv = _smooth_knots(g.T, edges)
        keep_u = np.ones(P.shape[0], bool)
        keep_v = np.ones(P.shape[1], bool)
        for i in np.flatnonzero(su) + 1:
            keep_u[3 * i] = False
            umults[i] = 2
        for j in np.flatnonzero(sv) + 1:
            keep_v[3 * j] = False
            vmults[j] = 2
        P = P[keep_u][:, keep_v]
        if pu:
            P = P[:-1]
        if pv:
            P = P[:, :-1]
    else:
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
    return np.all(edges.continues(g[:-2], g[1:-1], g[2:]), axis=1)


def bezier_poles(net: SurfaceNet) -> np.ndarray:
    """The full Bezier net ((p*m+1) x (p*n+1)) of a net, with removed knot rows put back and the seam repeated."""
    P = net.poles
    p = net.degree
    for axis, mults, periodic in ((0, net.umults, net.uperiodic), (1, net.vmults, net.vperiodic)):
        Q = np.moveaxis(P, axis, 0)
        if periodic:
            Q = np.concatenate([Q, Q[:1]], axis=0)
        if p == 3 and any(m == 2 for m in mults):
            rows = []
            r = 0
            rows.append(Q[0])
            r = 1
            for k in range(1, len(mults)):
                rows.append(Q[r])
                rows.append(Q[r + 1])
                if k == len(mults) - 1 or mults[k] >= 3:
                    rows.append(Q[r + 2])
                    r += 3
                else:
                    rows.append((Q[r + 1] + Q[r + 2]) / 2.0)
                    r += 2
            Q = np.stack(rows)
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
