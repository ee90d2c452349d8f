"""Coplanar regions of a mesh in a few vectorised passes (numpy only).

Why: a CAD part's planar faces are fanned into long thin triangles whose own
normals are poor (a float32 vertex is off by 1e-7 of its magnitude, and a
sliver amplifies that into its normal), so triangles are not compared with
each other by normal.  Instead each interior edge asks whether the four
vertices of its two triangles lie on one plane, with the plane taken through
the quad's two diagonals (well conditioned unless the quad is degenerate) and
the allowance widened by exactly what rounding can do to that plane.  Edges
that pass link their triangles; each linked component is then checked as a
whole against its least-squares plane (which the rounding cannot tilt), so a
slow drift along a finely tessellated curved face never makes a plane.
"""
from __future__ import annotations

from typing import List, Tuple

import numpy as np

from .fitting import fit_plane
from .meshgraph import MeshGraph
from .surfaces import Primitive

#: Largest conditioning (how much rounding of the vertices can tilt the quad's plane) an edge test
#: is trusted at; worse-shaped quads link nothing (their triangles join through better neighbours).
MAX_CONDITIONING = 1e3


def coplanar_edges(V, T, g: MeshGraph, tol: float) -> np.ndarray:
    """(E,) bool: the edge's two triangles lie on one plane within tol (with the rounding allowance)
    and face the same way."""
    f0, f1 = g.edge_faces[:, 0], g.edge_faces[:, 1]
    two = (f0 >= 0) & (f1 >= 0)
    out = np.zeros(len(g.edges), dtype=bool)
    e = np.flatnonzero(two)
    if not len(e):
        return out
    a, b = g.edges[e, 0], g.edges[e, 1]
    c = T[f0[e]].sum(axis=1) - a - b
    d = T[f1[e]].sum(axis=1) - a - b
    pa, pb, pc, pd = V[a], V[b], V[c], V[d]
    d1, d2 = pb - pa, pd - pc
    n = np.cross(d1, d2)
    area = np.linalg.norm(n, axis=1)
    l1, l2 = np.linalg.norm(d1, axis=1), np.linalg.norm(d2, axis=1)
    cond = (l1 + l2) * np.maximum(l1, l2) / np.maximum(area, 1e-300)
    nu = n / np.maximum(area, 1e-300)[:, None]
    off = np.stack([np.einsum("ij,ij->i", p, nu) for p in (pa, pb, pc, pd)], axis=1)
    spread = off.max(axis=1) - off.min(axis=1)
    same_side = np.einsum("ij,ij->i", g.normals[f0[e]], g.normals[f1[e]]) > 0
    out[e] = (area > 0) & (cond <= MAX_CONDITIONING) & (spread <= tol * (1 + cond)) & same_side
    return out


def linked_components(n: int, pairs) -> np.ndarray:
    """(n,) int: connected component label (smallest member) of each of n items linked by pairs (k, 2).

    Min-label propagation with pointer jumping; the per-item minimum over its links is one
    ``minimum.reduceat`` over the links sorted once (``ufunc.at`` is far slower).
    """
    label = np.arange(n)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    if not len(pairs):
        return label
    src = np.concatenate([pairs[:, 0], pairs[:, 1]])
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.argsort(src, kind="stable")
    src, dst = src[order], dst[order]
    starts = np.flatnonzero(np.concatenate([[True], src[1:] != src[:-1]]))
    heads = src[starts]
    while True:
        low = np.minimum.reduceat(label[dst], starts)
        new = label.copy()
        new[heads] = np.minimum(new[heads], low)
        roots = new[heads]
        new[label[heads]] = np.minimum(new[label[heads]], roots)
        while True:
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, label):
            return label
        label = new


def _pair_planes(V, T, g: MeshGraph, tol: float, cos_normal: float, label, pair_labels, unsure) -> List:
    """The plane candidates of the two-triangle components (labels pair_labels), in one vectorised pass:
    the plane through the quad's centroid normal to its diagonals (the pair test's plane)."""
    if not len(pair_labels):
        return []
    is_pair = np.zeros(len(T), dtype=bool)
    is_pair[pair_labels] = True
    members = np.flatnonzero(is_pair[label])
    members = members[np.argsort(label[members], kind="stable")].reshape(-1, 2)
    t0, t1 = members[:, 0], members[:, 1]
    A, B = T[t0], T[t1]
    in_a = (B[:, :, None] == A[:, None, :]).any(axis=2)                 # (k, 3): B's vertices shared with A
    d = np.where(in_a, 0, B).sum(axis=1)                                # B's other vertex
    P = np.concatenate([V[A], V[d][:, None, :]], axis=1)                 # (k, 4, 3)
    c = P.mean(axis=1)
    n = _quad_normal(P, A, B)
    n = n * np.sign(np.einsum("ij,ij->i", n, g.normals[t0] + g.normals[t1]))[:, None]
    worst = np.abs(np.einsum("kij,kj->ki", P - c[:, None, :], n)).max(axis=1)
    ok = (worst <= tol) & (np.einsum("ij,ij->i", g.normals[t0], n) >= cos_normal) \
        & (np.einsum("ij,ij->i", g.normals[t1], n) >= cos_normal)
    unsure[members[~ok].ravel()] = True
    return [(Primitive("plane", c[i], n[i]), np.sort(members[i]), float(worst[i])) for i in np.flatnonzero(ok)]


def _quad_normal(P, A, B) -> np.ndarray:
    """Unit normals (k, 3) of the quads (triangle A's three vertices P[:, :3] and B's other vertex P[:, 3])
    from their diagonals: the shared edge and the line between the two opposite vertices."""
    shared = (A[:, :, None] == B[:, None, :]).any(axis=2)               # (k, 3): A's vertices on the edge
    first = np.argmax(shared, axis=1)
    second = 2 - np.argmax(shared[:, ::-1], axis=1)
    opposite = 3 - first - second
    k = np.arange(len(A))
    d1 = P[k, second] - P[k, first]
    d2 = P[:, 3] - P[k, opposite]
    n = np.cross(d1, d2)
    return n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]


def plane_candidates(V, T, g: MeshGraph, tol: float, cos_normal: float, valid) -> Tuple[List, np.ndarray]:
    """([(plane, triangles (k,), worst distance)], unsure (M,) bool).

    One entry per linked component of two or more valid triangles that fits its least-squares plane
    within tol, every triangle facing the plane's side within the normal angle; ``unsure`` marks the
    triangles of components that did not fit as a whole (the caller grows planes there one by one).
    """
    link = coplanar_edges(V, T, g, tol)
    pairs = g.edge_faces[link]
    pairs = pairs[valid[pairs].all(axis=1)]
    label = linked_components(len(T), pairs)
    order = np.argsort(label, kind="stable")
    sizes = np.bincount(label, minlength=len(T))
    out, unsure = [], np.zeros(len(T), dtype=bool)
    pair_labels = np.flatnonzero(sizes == 2)
    out.extend(_pair_planes(V, T, g, tol, cos_normal, label, pair_labels, unsure))
    start = 0
    for lab in np.flatnonzero(sizes):
        tris = np.sort(order[start:start + sizes[lab]])
        start += sizes[lab]
        if len(tris) < 3:
            continue
        verts = np.unique(T[tris])
        prim = fit_plane(V[verts])
        if float(np.sum(g.normals[tris] @ prim.axis)) < 0:
            prim = Primitive("plane", prim.origin, -prim.axis)
        worst = float(np.abs(prim.distance(V[verts])).max())
        if worst <= tol and bool(np.all(g.normals[tris] @ prim.axis >= cos_normal)):
            out.append((prim, tris, worst))
        else:
            unsure[tris] = True
    out.sort(key=lambda item: (-len(item[1]), int(item[1][0])))
    return out, unsure
