"""Candidate quads (pairs of adjacent triangles) and their quality Q, Eq. (1).

Q is the mean |pi/2 - alpha| over the quad's four corners; the corners at the
ends of the shared diagonal get the sum of both triangles' angles there.  The
dihedral angle is measured between the two opposite vertices around the shared
edge, so it does not depend on how the triangles are oriented (coplanar = pi).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .topology import Topology

# Q is rounded to this many decimals before ranking, so that quads that are
# equal up to rounding (the common case on CAD meshes) tie exactly, and the
# tie-break by input order decides -- whatever the mesh's scale or position.
Q_DECIMALS = 9
# Added to the rank of a quad allowed only because its fold was relaxed.
RELAXED_PENALTY = math.pi / 4


@dataclass
class Candidates:
    """Allowed candidate quads, sorted best first (index = rank).

    t:       (C, 2) triangles (t[:,0] holds the diagonal as its edge k[:,0]).
    corners: (C, 4) welded vertex ids in cyclic order a, d, b, c, where a-b is
             the shared diagonal, c is opposite in t[:,0] and d in t[:,1].
    q:       (C,) quality used for ranking (smaller is better): Eq. (1), plus
             RELAXED_PENALTY for quads allowed only by a relaxed fold test.
    """

    t: np.ndarray
    corners: np.ndarray
    q: np.ndarray
    k: np.ndarray       # (C, 2) local index of the diagonal edge in each triangle
    considered: int   # pairable triangle pairs looked at
    refused: int      # of those, refused (non-convex, or Q > q_max)
    relaxed: Optional[np.ndarray] = None   # (C,) True where only a relaxed fold test allows the quad

    def take(self, index) -> "Candidates":
        """These candidates at index (a mask, or ranks in a new order), ranked in that order."""
        return Candidates(t=self.t[index], corners=self.corners[index], q=self.q[index], k=self.k[index],
                          considered=self.considered, refused=self.refused,
                          relaxed=None if self.relaxed is None else self.relaxed[index])

    def unrelaxed(self) -> "Candidates":
        """The candidates without relaxed folds, in the same order: exactly the
        paper's candidate list (its Q ties are broken by the same edge order)
        while q_max < 2*pi (at 2*pi or more the paper also takes folds, at Q = 2*pi)."""
        if self.relaxed is None or not self.relaxed.any():
            return self
        return self.take(~self.relaxed)


def _dot(u, v):
    return u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1] + u[:, 2] * v[:, 2]


def _angle(u, v, nu, nv):
    """Angle between rows of u and v given their norms (arccos is accurate
    enough for a quality measure and far cheaper than atan2 of a cross)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = _dot(u, v) / (nu * nv)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def quad_quality(points, a, b, c, d, phi_min):
    """(Q, convex) for quads a-d-b-c with diagonal a-b (arrays of vertex ids)."""
    pa, pb, pc, pd = points[a], points[b], points[c], points[d]
    ab, ac, ad = pb - pa, pc - pa, pd - pa
    bc, bd = pc - pb, pd - pb
    lab, lac, lad = np.sqrt(_dot(ab, ab)), np.sqrt(_dot(ac, ac)), np.sqrt(_dot(ad, ad))
    lbc, lbd = np.sqrt(_dot(bc, bc)), np.sqrt(_dot(bd, bd))
    alpha_c = _angle(ac, bc, lac, lbc)
    alpha_d = _angle(ad, bd, lad, lbd)
    alpha_a = _angle(ac, ab, lac, lab) + _angle(ad, ab, lad, lab)
    alpha_b = _angle(bc, -ab, lbc, lab) + _angle(bd, -ab, lbd, lab)
    half = math.pi / 2
    q = (np.abs(half - alpha_a) + np.abs(half - alpha_b) + np.abs(half - alpha_c) + np.abs(half - alpha_d)) / 4
    # Dihedral angle: between the parts of ac and ad normal to ab.
    e = ab / lab[:, None]
    uc = ac - _dot(ac, e)[:, None] * e
    ud = ad - _dot(ad, e)[:, None] * e
    phi = _angle(uc, ud, np.sqrt(_dot(uc, uc)), np.sqrt(_dot(ud, ud)))
    q = np.where(phi < phi_min, 2 * math.pi, q)
    convex = (alpha_a < math.pi) & (alpha_b < math.pi)
    return q, convex


def candidate_quads(topo: Topology, q_max: float, phi_min: float, phi_floor=None) -> Candidates:
    """Allowed quads, best first.  With phi_floor below phi_min, a fold that is
    noise (see folds.noise_folds) is refused only below phi_floor."""
    et, ek = topo.edge_tri, topo.edge_local
    tri = topo.tri
    t0, t1 = et[:, 0], et[:, 1]
    k0, k1 = ek[:, 0], ek[:, 1]
    a = tri[t0, k0]
    b = tri[t0, (k0 + 1) % 3]
    c = tri[t0, (k0 + 2) % 3]
    d = tri[t1, (k1 + 2) % 3]
    q, convex = quad_quality(topo.points, a, b, c, d, phi_min)
    rank = q
    if phi_floor is not None and phi_floor < phi_min:
        from .folds import noise_folds
        noise = noise_folds(a, b, q == 2 * math.pi)
        if len(noise):
            q = q.copy()
            q[noise] = quad_quality(topo.points, a[noise], b[noise], c[noise], d[noise], phi_floor)[0]
            # A relaxed quad is allowed by its own Q but ranks (and costs, in
            # the improved method's row choice) as if RELAXED_PENALTY worse, so
            # it is only used where no unrelaxed pairing fits.
            rank = q.copy()
            rank[noise] += RELAXED_PENALTY
    relaxed = rank != q
    q = np.round(q, Q_DECIMALS)
    rank = np.round(rank, Q_DECIMALS)
    ok = convex & (q <= q_max)
    idx = np.flatnonzero(ok)
    order = idx[np.argsort(rank[idx], kind="stable")]
    return Candidates(
        t=np.stack([t0[order], t1[order]], axis=1),
        corners=np.stack([a[order], d[order], b[order], c[order]], axis=1),
        q=rank[order],
        k=np.stack([k0[order], k1[order]], axis=1),
        considered=len(q),
        refused=len(q) - len(idx),
        relaxed=relaxed[order],
    )


def edge_ranks(cand: Candidates, ntri: int) -> np.ndarray:
    """(3 * ntri,) the rank of the candidate quad across edge k of triangle t
    at 3*t + k, or -1: a triangle's candidates without sorting anything (the
    partner across edge k is nbr[t, k])."""
    rank = np.full(3 * ntri, -1, dtype=np.int64)
    r = np.arange(len(cand.q), dtype=np.int64)
    rank[3 * cand.t[:, 0] + cand.k[:, 0]] = r
    rank[3 * cand.t[:, 1] + cand.k[:, 1]] = r
    return rank
