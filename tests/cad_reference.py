"""Reference evaluations the CAD tests check the numpy layer against (numpy only, no FreeCAD).

Why here and not in freecad/quadpatch/cad: nothing in the workbench needs
them; they exist so that a test can read a net or a basis back the plain
way and compare.
"""
from math import comb

import numpy as np

from freecad.quadpatch.cad import netround
from freecad.quadpatch.cad.patchsurface import bezier_poles, patch_nets


def patch_net(grid, vertices, edges, degree=3, periodic=(False, False), scale=1.0):
    """The control net of one patch (patchsurface.patch_nets of one grid)."""
    return patch_nets([grid], vertices, edges, degree, [periodic], scale)[0]


def evaluate_net(net, u, v) -> np.ndarray:
    """Points (..., 3) float of the surface at integer-or-not (u, v), each of shape (...).

    Any clamped non-rational net patchsurface makes (multiplicities 1 to 3
    inside): it is evaluated through its Bezier pieces (bezier_poles).
    """
    p = net.degree
    P = bezier_poles(net)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    m = (P.shape[0] - 1) // p
    n = (P.shape[1] - 1) // p
    iu = np.clip(np.floor(u).astype(np.int64), 0, m - 1)
    iv = np.clip(np.floor(v).astype(np.int64), 0, n - 1)
    bs = _bernstein(p, u - iu)
    bt = _bernstein(p, v - iv)
    out = np.zeros(u.shape + (3,))
    for a in range(p + 1):
        for b in range(p + 1):
            out += (bs[a] * bt[b])[..., None] * P[iu * p + a, iv * p + b]
    return out


def _bernstein(p, s):
    return [comb(p, k) * s ** k * (1 - s) ** (p - k) for k in range(p + 1)]


def basis_at_knots(mults) -> np.ndarray:
    """(k+1, n_poles) values of the clamped cubic B-spline basis (knots 0..k with ``mults``) at 0..k."""
    (N, first), = netround._local_bases([mults])
    return netround._dense(N, first, int(sum(mults)) - 4)
