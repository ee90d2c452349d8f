"""The batched screen for curved seeds: does a vertex's neighbourhood lie on a Darboux cyclide? (numpy only)

Why: fitting four kinds of surface at every triangle of a 100k-triangle scan
would take minutes, and would find nothing.  Every kind the segmentation
knows (plane, sphere, cylinder, cone, torus) satisfies an equation

    a |p|^4 + |p|^2 (b . p) + Q(p) = 0     (Q any quadric: 10 coefficients)

that is linear in its 14 coefficients, so whether the points near a vertex
can lie on any of them is one small eigenproblem, done for many vertices at
once: the null vector gives the best such surface, and |f| / |grad f| its
distances.  A neighbourhood with too few points to decide is "undecided".

The screen is first run on a spread sample of the vertices: a scan (whose
points are off any such surface by its noise) fails it nearly everywhere,
and the segmentation then tries no curved seed at all.
"""
from __future__ import annotations

import numpy as np

RING_POINTS = 24      # neighbourhood size: the nearest (by ring) vertices, at most this many
MIN_POINTS = 17       # fewer points cannot refute a 13-parameter family: such a vertex is undecided
SAMPLE = 600          # vertices tested to tell a scan from a CAD tessellation


def vertex_adjacency(T, n_vertices: int):
    """(start (N+1,), neighbours) CSR of the edge graph of triangles T (M, 3), neighbours ascending."""
    pairs = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    pairs = np.concatenate([pairs, pairs[:, ::-1]])
    key = np.unique(pairs[:, 0] * np.int64(n_vertices) + pairs[:, 1])
    src, dst = key // n_vertices, key % n_vertices
    start = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n_vertices))])
    return start, dst


def _expand(start, nbr, rows, verts):
    """(rows', neighbours): every neighbour of every verts[i] (k,), tagged with rows[i]."""
    counts = start[verts + 1] - start[verts]
    total = int(counts.sum())
    offsets = np.repeat(start[verts] - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    return np.repeat(rows, counts), nbr[np.arange(total) + offsets]


def rings(start, nbr, S, size: int = RING_POINTS) -> np.ndarray:
    """(len(S), size) int: each vertex of S, then its one-ring, then its two-ring, ascending within a
    ring, cut at size; -1 padded."""
    rows0 = np.arange(len(S))
    rows1, one = _expand(start, nbr, rows0, S)
    rows2, two = _expand(start, nbr, rows1, one)
    rows = np.concatenate([rows0, rows1, rows2])
    level = np.concatenate([np.zeros(len(S), np.int64), np.ones(len(one), np.int64), np.full(len(two), 2)])
    verts = np.concatenate([S, one, two])
    order = np.lexsort((level, verts, rows))
    rows, level, verts = rows[order], level[order], verts[order]
    first = np.ones(len(rows), dtype=bool)
    first[1:] = (rows[1:] != rows[:-1]) | (verts[1:] != verts[:-1])
    rows, level, verts = rows[first], level[first], verts[first]
    order = np.lexsort((verts, level, rows))
    rows, verts = rows[order], verts[order]
    row_start = np.searchsorted(rows, np.arange(len(S)))
    rank = np.arange(len(rows)) - row_start[rows]
    keep = rank < size
    out = np.full((len(S), size), -1, dtype=np.int64)
    out[rows[keep], rank[keep]] = verts[keep]
    return out


def _design(Q):
    """Rows (..., 14) of the cyclide monomials at points Q (..., 3)."""
    x, y, z = Q[..., 0], Q[..., 1], Q[..., 2]
    s = x * x + y * y + z * z
    one = np.ones_like(x)
    return np.stack([s * s, s * x, s * y, s * z, x * x, y * y, z * z, x * y, y * z, z * x, x, y, z, one], axis=-1)


def _gradient(Q, c):
    """grad f (..., K, 3) of the cyclide with coefficients c (..., 14) at Q (..., K, 3)."""
    x, y, z = Q[..., 0], Q[..., 1], Q[..., 2]
    s = x * x + y * y + z * z
    c = c[..., None, :]
    lin = c[..., 1] * x + c[..., 2] * y + c[..., 3] * z
    gx = 4 * c[..., 0] * s * x + 2 * x * lin + s * c[..., 1] + 2 * c[..., 4] * x + c[..., 7] * y + c[..., 9] * z + c[..., 10]
    gy = 4 * c[..., 0] * s * y + 2 * y * lin + s * c[..., 2] + 2 * c[..., 5] * y + c[..., 7] * x + c[..., 8] * z + c[..., 11]
    gz = 4 * c[..., 0] * s * z + 2 * z * lin + s * c[..., 3] + 2 * c[..., 6] * z + c[..., 8] * y + c[..., 9] * x + c[..., 12]
    return np.stack([gx, gy, gz], axis=-1)


def cyclide_test(V, R, tol, flat_passes: bool = False, distances: bool = False):
    """Per row of R (k, K) int (-1 padded rings): 1 if the points lie on one cyclide within 8 tol and not
    on one plane (on a plane too, with flat_passes), 0 if they do not, -1 if there are too few points
    to tell ((k,) int); with distances, also the largest distance from the cyclide ((k,), inf where
    undecided)."""
    out = np.full(len(R), -1, dtype=np.int64)
    far = np.full(len(R), np.inf)
    idx = np.flatnonzero((R >= 0).sum(axis=1) >= MIN_POINTS)
    if not len(idx):
        return (out, far) if distances else out
    R = R[idx]
    R = np.where(R >= 0, R, R[:, :1])                      # pad with the vertex itself
    P = V[R]                                               # (k, K, 3)
    centre = P.mean(axis=1, keepdims=True)
    scale = np.abs(P - centre).max(axis=(1, 2))
    scale = np.where(scale > 0, scale, 1.0)
    Q = (P - centre) / scale[:, None, None]
    A = _design(Q)
    _, vecs = np.linalg.eigh(np.matmul(A.transpose(0, 2, 1), A))
    c = vecs[:, :, 0]
    f = np.einsum("kij,kj->ki", A, c)
    grad = np.linalg.norm(_gradient(Q, c), axis=-1)
    dist = np.abs(f) / np.maximum(grad, 1e-300) * scale[:, None]
    Qc = Q - Q.mean(axis=1, keepdims=True)
    flat = np.sqrt(np.maximum(np.linalg.eigvalsh(np.matmul(Qc.transpose(0, 2, 1), Qc))[:, 0], 0)) * scale
    on = dist.max(axis=1) <= 8 * tol
    out[idx] = ((on | (flat <= 8 * tol)) if flat_passes else (on & (flat > 8 * tol))).astype(np.int64)
    far[idx] = dist.max(axis=1)
    return (out, far) if distances else out


def spread_sample(n: int, size: int = SAMPLE) -> np.ndarray:
    """About size vertex indices spread evenly over 0..n-1 (all of them when n is small)."""
    if n <= size:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, size).round().astype(np.int64))


def looks_scanned(V, start, nbr, candidates, tol) -> bool:
    """Whether the vertices candidates (k,) look like a scan: enough of a sample of them can be
    decided, and almost none has its two-ring on a cyclide or a plane."""
    S = candidates[spread_sample(len(candidates))]
    verdict = cyclide_test(V, rings(start, nbr, S), tol, flat_passes=True)
    decided = np.count_nonzero(verdict >= 0)
    return decided >= 20 and np.count_nonzero(verdict == 1) < 0.05 * decided
