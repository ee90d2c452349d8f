"""Curved faces for the leftover triangles: one bicubic Bezier patch per triangle, one side collapsed.

Why: a planar triangle among curved patches is a flat facet, and its straight
sides cannot meet its curved neighbours tangentially.  Each leftover triangle
(A, B, C) becomes the 4 x 4 Bezier net P (u along axis 0, v along axis 1)
whose sides are the canonical curves of its three mesh edges -- v = 0 is A to B,
u = 1 is B to C, u = 0 is A to C -- and whose side v = 1 is collapsed onto C.
So its three sides are iso-lines (exact pcurves, shared curves) and its three
corners are its own vertices; nothing new becomes a corner.

The four inner poles start as the discrete Coons patch of the sides (a flat
triangle stays flat) and are then moved, least squares, so that the derivative
across each side is square to the normal field the neighbour across that side
fits too (patchsurface.shared_normals), and so that the two poles next to C lie
in C's tangent plane (the collapsed corner then has a tangent plane, and it is
the mesh's).

numpy only: this module never imports FreeCAD.
"""
from __future__ import annotations

import numpy as np

from .edgecurves import MeshEdges
from .patchsurface import bernstein3, shared_normals

#: Where along each side the normal mismatch is measured (fractions of the side).
TRI_SAMPLES = (0.25, 0.5, 0.75)
#: Weight of the inner poles' moves (relative to the triangle's size) against the mismatch.
TRI_DAMPING = 1e-4
#: Weight of the condition that the poles next to the collapsed corner lie in its tangent plane.
CORNER_WEIGHT = 10.0


def _coons(P):
    """Fill the inner poles P[:, 1:3, 1:3] (K, 4, 4, 3) from the boundary poles, in place.

    Row 1 is the discrete Coons patch of the sides; row 2 (next to the
    collapsed side) sweeps linearly from the handle of A C at C to that of
    B C at C: it stays in C's tangent plane and turns one way only, so the
    surface does not fold at its collapsed corner.
    """
    s = np.arange(4) / 3.0
    P[:, 1, 2] = (2.0 * P[:, 0, 2] + P[:, 3, 2]) / 3.0
    P[:, 2, 2] = (P[:, 0, 2] + 2.0 * P[:, 3, 2]) / 3.0
    for i in (1, 2):
        for j in (1,):
            P[:, i, j] = ((1 - s[j]) * P[:, i, 0] + s[j] * P[:, i, 3] + (1 - s[i]) * P[:, 0, j] + s[i] * P[:, 3, j]
                          - (1 - s[i]) * (1 - s[j]) * P[:, 0, 0] - s[i] * (1 - s[j]) * P[:, 3, 0]
                          - (1 - s[i]) * s[j] * P[:, 0, 3] - s[i] * s[j] * P[:, 3, 3])


def _nets(corners, corner_sectors, V, edges: MeshEdges, fit: bool) -> np.ndarray:
    """(K, 4, 4, 3) the nets with corners (K, 3) in that order (C = corners[:, 2] collapsed)."""
    K = len(corners)
    A, B, C = corners[:, 0], corners[:, 1], corners[:, 2]
    P = np.empty((K, 4, 4, 3))
    ab = edges.controls(A, B)
    bc = edges.controls(B, C)
    ac = edges.controls(A, C)
    P[:, :, 0] = np.stack([V[A], ab[:, 0], ab[:, 1], V[B]], axis=1)
    P[:, 3, :] = np.stack([V[B], bc[:, 0], bc[:, 1], V[C]], axis=1)
    P[:, 0, :] = np.stack([V[A], ac[:, 0], ac[:, 1], V[C]], axis=1)
    P[:, :, 3] = V[C][:, None, :]
    _coons(P)
    if K and fit:
        _fit(P, corner_sectors, V, corners, edges)
    return P


def _worst_turn(P, normal) -> np.ndarray:
    """(K,) the smallest cosine between the nets' (K, 4, 4, 3) normals on a grid and the unit normals (K, 3)."""
    u = np.linspace(0.0, 1.0, 7)
    v = np.linspace(0.0, 0.97, 7)
    bu, du = bernstein3(u), _dbernstein3(u)
    bv, dv = bernstein3(v), _dbernstein3(v)
    Su = np.einsum("iu,jv,kijd->kuvd", du, bv, P)
    Sv = np.einsum("iu,jv,kijd->kuvd", bu, dv, P)
    n = np.cross(Su, Sv)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)
    return np.einsum("kuvd,kd->kuv", n, normal).min(axis=(1, 2))


def _dbernstein3(s):
    """(4, q) derivatives of the cubic Bernstein polynomials at s (q,)."""
    r = 1.0 - np.asarray(s, dtype=np.float64)
    s = 1.0 - r
    return np.stack([-3 * r * r, 3 * r * r - 6 * r * s, 6 * r * s - 3 * s * s, 3 * s * s])


def triangle_nets(corners, corner_sectors, V, edges: MeshEdges):
    """The Bezier nets (K, 4, 4, 3) of the triangles with corners (K, 3) int, and the corners (K, 3)
    in the order each net uses them (a rotation of the given order: the same orientation).

    corner_sectors (K, 3) int: the sector (edgecurves) of each corner, the triangle's own.
    Of the three corners the one collapsed is the one whose fitted net turns
    least from the triangle's own normal (a collapsed corner can fold the net
    near it); where every fitted net folds (turns past 90 degrees somewhere),
    the least folded unfitted one is taken.
    """
    corners = np.asarray(corners, dtype=np.int64)
    K = len(corners)
    if not K:
        return np.zeros((0, 4, 4, 3)), corners
    a, b, c = V[corners[:, 0]], V[corners[:, 1]], V[corners[:, 2]]
    normal = np.cross(b - a, c - a)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    cands, scores, orders = [], [], []
    for fit in (True, False):
        for r in range(3):
            order = np.roll(np.arange(3), -r)
            P = _nets(corners[:, order], corner_sectors[:, order], V, edges, fit)
            cands.append(P)
            orders.append(order)
            # an unfitted net only wins where every fitted one folds
            scores.append(_worst_turn(P, normal) - (0.0 if fit else 2.0))
    scores = np.stack(scores)
    fitted_ok = scores[:3].max(axis=0) > 0
    scores[3:] = np.where(fitted_ok[None], scores[3:], scores[3:] + 4.0)
    best = np.argmax(scores, axis=0)
    P = np.stack(cands)[best, np.arange(K)]
    rot = np.stack(orders)[best]
    return P, np.take_along_axis(corners, rot, axis=1)


# the inner poles, in the order of the unknowns
_INNER = ((1, 1), (2, 1), (1, 2), (2, 2))


def _fit(P, corner_sectors, V, corners, edges: MeshEdges) -> None:
    """Move the inner poles of the nets P (K, 4, 4, 3) as the module docstring says, in place."""
    K = len(P)
    s = np.asarray(TRI_SAMPLES)
    Bs = bernstein3(s)                                                      # (4, q)
    size = np.linalg.norm(V[corners[:, 1]] - V[corners[:, 0]], axis=1) + np.linalg.norm(
        V[corners[:, 2]] - V[corners[:, 0]], axis=1)
    size = np.maximum(size / 6.0, 1e-300)
    rows, rhs = [], []
    sA, sB, sC = corner_sectors[:, 0], corner_sectors[:, 1], corner_sectors[:, 2]
    nC = edges.sector_normal[sC]
    # (side vertices, end sectors, cross derivative controls D_k = sign * 3 (P[row k] - P[side k]),
    #  which inner poles sit in which D_k)
    sides = (
        (corners[:, [0, 1]], (sA, sB), lambda Q: 3.0 * (Q[:, :, 1] - Q[:, :, 0]),
         {(1, 1): (1, 1.0), (2, 1): (2, 1.0)}),
        (corners[:, [1, 2]], (sB, sC), lambda Q: 3.0 * (Q[:, 3, :] - Q[:, 2, :]),
         {(2, 1): (1, -1.0), (2, 2): (2, -1.0)}),
        (corners[:, [0, 2]], (sA, sC), lambda Q: 3.0 * (Q[:, 1, :] - Q[:, 0, :]),
         {(1, 1): (1, 1.0), (1, 2): (2, 1.0)}),
    )
    for side, (na, nb), cross, where in sides:
        F = shared_normals(side, V, edges, na[:, None], nb[:, None], TRI_SAMPLES)[:, 0]   # (K, q, 3)
        D = cross(P)                                                           # (K, 4, 3)
        Dq = np.einsum("iq,kid->kqd", Bs, D)
        length = np.maximum(np.linalg.norm(Dq, axis=-1), 1e-300)               # (K, q)
        A = np.zeros((K, len(s), 12))
        for u, (i, j) in enumerate(_INNER):
            if (i, j) in where:
                k, sign = where[(i, j)]
                A[:, :, 3 * u:3 * u + 3] = (3.0 * sign * Bs[k][None, :, None] * F) * (size[:, None, None]
                                                                                    / length[..., None])
        rows.append(A)
        rhs.append(-np.einsum("kqd,kqd->kq", Dq, F) / length)
    for u, (i, j) in enumerate(_INNER):
        if j == 2:
            A = np.zeros((K, 1, 12))
            A[:, 0, 3 * u:3 * u + 3] = CORNER_WEIGHT * nC
            rows.append(A)
            rhs.append(-CORNER_WEIGHT * np.einsum("kd,kd->k", P[:, i, j] - P[:, 3, 3], nC)[:, None] / size[:, None])
    A = np.concatenate(rows, axis=1)
    b = np.concatenate(rhs, axis=1)
    AtA = np.einsum("kri,krj->kij", A, A) + TRI_DAMPING * np.eye(12)[None]
    x = np.linalg.solve(AtA, np.einsum("kri,kr->ki", A, b)[..., None])[..., 0]
    x = np.where(np.isfinite(x).all(axis=1, keepdims=True), x, 0.0)
    for u, (i, j) in enumerate(_INNER):
        P[:, i, j] += size[:, None] * x[:, 3 * u:3 * u + 3]
