"""Candidate quads (pairs of adjacent triangles) and their quality Q, Eq. (1).

Q is the mean |pi/2 - alpha| over the quad's four corners; the corners at the
ends of the shared diagonal get the sum of both triangles' angles there.  The
dihedral angle is measured between the two opposite vertices around the shared
edge, so it does not depend on how the triangles are oriented (coplanar = pi).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .topology import Topology

# Q is rounded to this many decimals before ranking, so that quads that are
# equal up to rounding (the common case on CAD meshes) tie exactly, and the
# tie-break by input order decides -- whatever the mesh's scale or position.
Q_DECIMALS = 9


@dataclass
class Candidates:
    """Allowed candidate quads, sorted best first (index = rank).

    t:       (C, 2) triangles (t[:,0] holds the diagonal as its edge k[:,0]).
    corners: (C, 4) welded vertex ids in cyclic order a, d, b, c, where a-b is
             the shared diagonal, c is opposite in t[:,0] and d in t[:,1].
    q:       (C,) quality (smaller is better).
    """

    t: np.ndarray
    corners: np.ndarray
    q: np.ndarray
    k: np.ndarray       # (C, 2) local index of the diagonal edge in each triangle
    considered: int   # pairable triangle pairs looked at
    refused: int      # of those, refused (non-convex, or Q > q_max)


def _angle(u, v):
    cross = np.linalg.norm(np.cross(u, v), axis=1)
    dot = np.einsum("ij,ij->i", u, v)
    return np.arctan2(cross, dot)


def quad_quality(points, a, b, c, d, phi_min):
    """(Q, convex) for quads a-d-b-c with diagonal a-b (arrays of vertex ids)."""
    pa, pb, pc, pd = points[a], points[b], points[c], points[d]
    ab = pb - pa
    alpha_c = _angle(pa - pc, pb - pc)
    alpha_d = _angle(pa - pd, pb - pd)
    alpha_a = _angle(pc - pa, ab) + _angle(pd - pa, ab)
    alpha_b = _angle(pc - pb, -ab) + _angle(pd - pb, -ab)
    half = math.pi / 2
    q = (np.abs(half - alpha_a) + np.abs(half - alpha_b) + np.abs(half - alpha_c) + np.abs(half - alpha_d)) / 4
    # Dihedral angle: between the parts of (c - a) and (d - a) normal to ab.
    e = ab / np.linalg.norm(ab, axis=1)[:, None]
    uc = pc - pa
    ud = pd - pa
    uc = uc - np.einsum("ij,ij->i", uc, e)[:, None] * e
    ud = ud - np.einsum("ij,ij->i", ud, e)[:, None] * e
    phi = _angle(uc, ud)
    q = np.where(phi < phi_min, 2 * math.pi, q)
    convex = (alpha_a < math.pi) & (alpha_b < math.pi)
    return q, convex


def candidate_quads(topo: Topology, q_max: float, phi_min: float) -> Candidates:
    et, ek = topo.edge_tri, topo.edge_local
    tri = topo.tri
    t0, t1 = et[:, 0], et[:, 1]
    k0, k1 = ek[:, 0], ek[:, 1]
    a = tri[t0, k0]
    b = tri[t0, (k0 + 1) % 3]
    c = tri[t0, (k0 + 2) % 3]
    d = tri[t1, (k1 + 2) % 3]
    q, convex = quad_quality(topo.points, a, b, c, d, phi_min)
    q = np.round(q, Q_DECIMALS)
    ok = convex & (q <= q_max)
    idx = np.flatnonzero(ok)
    order = idx[np.argsort(q[idx], kind="stable")]
    return Candidates(
        t=np.stack([t0[order], t1[order]], axis=1),
        corners=np.stack([a[order], d[order], b[order], c[order]], axis=1),
        q=q[order],
        k=np.stack([k0[order], k1[order]], axis=1),
        considered=len(q),
        refused=len(q) - len(idx),
    )
