"""The mesh facts the segmentation needs: triangle normals, edge adjacency, vertex rings (numpy only).

Kept apart from the region growing so that both the core (segmentation) and
the CAD layer (boundary loops of the regions) read the same edges in the same
order.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MeshGraph:
    """Triangles and how they touch.

    normals (M, 3) unit triangle normals (zero for degenerate triangles);
    areas (M,); centroids (M, 3);
    edges (E, 2) int, the sorted vertex pairs of the unique undirected edges;
    edge_of (M, 3) int, the edge (T[i, k], T[i, k+1]) of each triangle side k;
    edge_faces (E, 2) int, the two triangles of a manifold edge, -1 where it has one (or 3+: then both -1
    and ``nonmanifold`` is True);
    neighbours (M, 3) int, the triangle across each side (-1: none or non-manifold);
    vt_start (N+1,), vt_list: the triangles around each vertex (CSR).
    """

    normals: np.ndarray
    areas: np.ndarray
    centroids: np.ndarray
    edges: np.ndarray
    edge_of: np.ndarray
    edge_faces: np.ndarray
    nonmanifold: np.ndarray
    neighbours: np.ndarray
    vt_start: np.ndarray
    vt_list: np.ndarray

    def smooth_sides(self, cos_angle: float) -> np.ndarray:
        """(M, 3) bool: the triangle across each side exists and its normal is within the angle."""
        nb = self.neighbours
        dots = np.einsum("mij,mj->mi", self.normals[np.maximum(nb, 0)], self.normals)
        return (nb >= 0) & (dots >= cos_angle)

    def smooth_components(self, cos_angle: float) -> np.ndarray:
        """(M,) int: the component of each triangle over smooth sides (labels: smallest triangle index)."""
        label = np.arange(len(self.normals))
        smooth = self.smooth_sides(cos_angle)
        a = np.repeat(np.arange(len(label)), 3)[smooth.ravel()]
        b = self.neighbours.ravel()[smooth.ravel()]
        while True:
            low = np.minimum(label[a], label[b])
            new = label.copy()
            np.minimum.at(new, a, low)
            np.minimum.at(new, b, low)
            new = new[new]
            if np.array_equal(new, label):
                return label
            label = new

    def triangles_at(self, v: int) -> np.ndarray:
        return self.vt_list[self.vt_start[v]:self.vt_start[v + 1]]


def mesh_graph(V, T) -> MeshGraph:
    """The :class:`MeshGraph` of vertices V (N, 3) float and triangles T (M, 3) int."""
    V = np.asarray(V, dtype=np.float64)
    T = np.asarray(T, dtype=np.int64)
    M = len(T)
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    cross = np.cross(b - a, c - a)
    length = np.linalg.norm(cross, axis=1)
    normals = cross / np.where(length > 0, length, 1.0)[:, None]
    sides = np.stack([T, np.roll(T, -1, axis=1)], axis=2).reshape(-1, 2)       # (3M, 2)
    key = np.sort(sides, axis=1)
    n = np.int64(max(len(V), 1))
    flat_key, inverse, counts = np.unique(key[:, 0] * n + key[:, 1], return_inverse=True, return_counts=True)
    edges = np.column_stack([flat_key // n, flat_key % n])
    inverse = inverse.ravel()
    edge_of = inverse.reshape(M, 3)
    order = np.argsort(inverse, kind="stable")
    start = np.concatenate([[0], np.cumsum(counts)])
    edge_faces = np.full((len(edges), 2), -1, dtype=np.int64)
    two = counts == 2
    first = order[start[:-1]] // 3
    second = order[np.minimum(start[:-1] + 1, len(order) - 1)] // 3
    edge_faces[two, 0] = first[two]
    edge_faces[two, 1] = second[two]
    edge_faces[counts == 1, 0] = first[counts == 1]
    tri = np.repeat(np.arange(M), 3)
    ef = edge_faces[inverse]
    neighbours = np.where(ef[:, 0] == tri, ef[:, 1], ef[:, 0]).reshape(M, 3)
    neighbours[~two[edge_of]] = -1
    flat = T.ravel()
    vorder = np.argsort(flat, kind="stable")
    vt_start = np.concatenate([[0], np.cumsum(np.bincount(flat, minlength=len(V)))])
    return MeshGraph(normals, length / 2, (a + b + c) / 3, edges, edge_of, edge_faces, counts > 2,
                     neighbours, vt_start, vorder // 3)
