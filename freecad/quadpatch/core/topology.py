"""Input checking, vertex welding, degenerate triangles and edge adjacency.

All array work: adjacency comes from sorting edge keys (as trimesh does), never
from per-face Python loops, so a million triangles take well under a second.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import MeshError

# A triangle whose doubled area is below this fraction of its longest edge
# squared is treated as degenerate (collinear up to rounding).
DEGENERATE_RELATIVE_AREA = 1e-10


@dataclass
class Topology:
    """Welded, cleaned view of the input used by every later stage.

    tri:        (M, 3) welded vertex ids per input triangle (all triangles kept,
                so input triangle indices stay valid everywhere), each row in
                increasing order: a winding of our own, see build_topology.
    given:      (M, 3) the same ids in the input's own corner order (for output).
    valid:      (M,) bool, False for degenerate triangles.
    points:     (W, 3) welded positions, normalised to the unit box so that
                angles (and their ties) do not depend on the mesh's scale.
    rep:        (W,) the input vertex index standing for each welded vertex.
    nbr:        (M, 3) triangle across edge k = (tri[k], tri[k+1]), or -1 when
                that edge is a boundary, non-manifold, or borders a degenerate
                or duplicate triangle.
    """

    tri: np.ndarray
    given: np.ndarray
    valid: np.ndarray
    points: np.ndarray
    rep: np.ndarray
    nbr: np.ndarray
    edge_tri: np.ndarray   # (E, 2) the two triangles of each pairable edge
    edge_local: np.ndarray  # (E, 2) local edge index k in each of them


def check_input(vertices, triangles):
    """Validated float64 / int64 copies of the caller's arrays (never views)."""
    try:
        v = np.array(vertices, dtype=np.float64, copy=True)
    except (TypeError, ValueError):
        raise MeshError("vertices must be an (N, 3) array of numbers") from None
    try:
        t_raw = np.array(triangles, copy=True)
    except (TypeError, ValueError):
        raise MeshError("triangles must be an (M, 3) array of vertex indices") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise MeshError(f"vertices must be an (N, 3) array, got shape {v.shape}")
    if t_raw.ndim != 2 or t_raw.shape[1] != 3:
        raise MeshError(f"triangles must be an (M, 3) array, got shape {t_raw.shape}")
    if len(v) == 0:
        raise MeshError("the mesh has no vertices")
    if len(t_raw) == 0:
        raise MeshError("the mesh has no triangles")
    if t_raw.dtype.kind not in "iu":
        if t_raw.dtype.kind == "f" and np.all(np.isfinite(t_raw)) and np.all(t_raw == np.round(t_raw)):
            pass
        else:
            raise MeshError("triangles must hold whole-number vertex indices")
    t = t_raw.astype(np.int64)
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MeshError(f"vertex {i} has a coordinate that is NaN or infinite ({bad.sum()} such vertices)")
    lo, hi = t.min(), t.max()
    if lo < 0 or hi >= len(v):
        row = int(np.flatnonzero(((t < 0) | (t >= len(v))).any(axis=1))[0])
        raise MeshError(
            f"triangle {row} refers to vertex {int(t[row][(t[row] < 0) | (t[row] >= len(v))][0])}, "
            f"but vertex indices must be between 0 and {len(v) - 1}")
    return v, t


def weld(v):
    """Group vertices at exactly equal positions.

    Returns (inverse (N,), rep (W,)) where inverse maps input vertex -> welded
    id and rep is the smallest input index of each welded vertex.
    """
    order = np.lexsort((v[:, 2], v[:, 1], v[:, 0]))
    sv = v[order]
    new = np.ones(len(v), dtype=bool)
    new[1:] = np.any(sv[1:] != sv[:-1], axis=1)
    group = np.cumsum(new) - 1
    inverse = np.empty(len(v), dtype=np.int64)
    inverse[order] = group
    rep = np.full(group[-1] + 1, len(v), dtype=np.int64)
    np.minimum.at(rep, group, order)
    # Renumber welded ids in order of their representative, so the numbering
    # depends only on the input order (not on coordinates' sort order).
    rank = np.argsort(rep, kind="stable")
    renum = np.empty_like(rank)
    renum[rank] = np.arange(len(rank))
    return renum[inverse], rep[rank]


def build_topology(v, t) -> Topology:
    inverse, rep = weld(v)
    given = inverse[t]
    # Corners in increasing order, whatever order the file gave them in: the
    # input's winding then cannot change the result.  It used to (ties between
    # equal quads were broken by corner order): fandisk wound the other way got
    # 508 patches instead of 592 from the paper method, and STL exporters do
    # not agree on winding, or keep it consistent.  Nothing here needs
    # consistent winding: dihedral angles do not depend on it, and the quad
    # corners, labelling and rows read orientation one triangle at a time.
    tri = np.sort(given, axis=1)
    pts = v[rep]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    if diag == 0.0:
        diag = 1.0
    points = (pts - (lo + hi) / 2) / diag

    a, b, c = points[tri[:, 0]], points[tri[:, 1]], points[tri[:, 2]]
    u, w = b - a, c - a
    # the cross product by components: np.cross is several times slower on (M, 3) arrays
    cx = u[:, 1] * w[:, 2] - u[:, 2] * w[:, 1]
    cy = u[:, 2] * w[:, 0] - u[:, 0] * w[:, 2]
    cz = u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]
    area2 = np.sqrt(cx * cx + cy * cy + cz * cz)
    longest2 = np.maximum.reduce([((b - a) ** 2).sum(1), ((c - b) ** 2).sum(1), ((a - c) ** 2).sum(1)])
    valid = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])
    valid &= area2 > DEGENERATE_RELATIVE_AREA * longest2

    nbr, edge_tri, edge_local = _adjacency(tri, valid, len(points))
    return Topology(tri=tri, given=given, valid=valid, points=points, rep=rep, nbr=nbr,
                    edge_tri=edge_tri, edge_local=edge_local)


def _adjacency(tri, valid, nverts):
    """Pair triangles across edges used by exactly two valid triangles.

    Two triangles on the same three vertices (duplicates, or a reversed copy)
    are never paired: their "quad" would have no area.
    """
    m = len(tri)
    nbr = np.full((m, 3), -1, dtype=np.int64)
    vt = np.flatnonzero(valid)
    if len(vt) == 0:
        empty = np.zeros((0, 2), dtype=np.int64)
        return nbr, empty, empty
    tv = tri[vt]
    e0 = tv.reshape(-1)                              # edge k starts at vertex k
    e1 = np.roll(tv, -1, axis=1).reshape(-1)         # and ends at vertex k+1
    lo = np.minimum(e0, e1)
    hi = np.maximum(e0, e1)
    key = lo * np.int64(nverts) + hi
    order = np.argsort(key, kind="stable")
    sk = key[order]
    start = np.ones(len(sk), dtype=bool)
    start[1:] = sk[1:] != sk[:-1]
    starts = np.flatnonzero(start)
    counts = np.diff(np.append(starts, len(sk)))
    pair = starts[counts == 2]
    h0, h1 = order[pair], order[pair + 1]            # half-edge ids (3*local tri + k)
    t0, t1 = vt[h0 // 3], vt[h1 // 3]
    k0, k1 = h0 % 3, h1 % 3
    # Refuse pairs whose opposite vertices coincide (duplicate triangles).
    opp0 = tri[t0, (k0 + 2) % 3]
    opp1 = tri[t1, (k1 + 2) % 3]
    keep = opp0 != opp1
    t0, t1, k0, k1 = t0[keep], t1[keep], k0[keep], k1[keep]
    nbr[t0, k0] = t1
    nbr[t1, k1] = t0
    return nbr, np.stack([t0, t1], axis=1), np.stack([k0, k1], axis=1)
