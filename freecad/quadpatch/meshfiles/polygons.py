"""Faces of any size -> triangles, none dropped.

Mesh files hold polygons: OBJ, PLY and OFF faces of any number of corners, PLY
triangle strips.  The core takes triangles only, so every polygon is split
here, deterministically, and the triangles of face i come before those of face
i+1 (file order is kept):

* a quad a b c d is split along a-c, the diagonal from its first corner (as
  FreeCAD and most readers do: a quad mesh split the same way everywhere keeps
  the regular rows the patch growing looks for, where a choice per quad,
  e.g. the flatter pair or the shorter diagonal, leaves fewer of them), unless
  that split folds one triangle back over the other (their normals more than
  ``QUAD_FOLD`` apart, as in a concave quad) and b-d folds less;
* a larger polygon is fanned from its first corner when it is convex in the
  plane of its Newell normal (every turn the same way, one turn in all);
  otherwise it is cut by ear clipping in that plane, and a polygon that has no
  ear (it crosses itself) is fanned and counted, so that the caller can say so.
"""
from dataclasses import dataclass

import numpy as np

from ..core.model import MeshError

#: a quad split whose two triangles' normals are further apart than this (radians) folds back
QUAD_FOLD = np.pi / 2


@dataclass
class Polygons:
    """Faces as one flat index array.

    corners: (K,) int64 vertex indices (0-based), face after face
    sizes:   (F,) int64 corners per face, each at least 3
    """

    corners: np.ndarray
    sizes: np.ndarray

    @staticmethod
    def triangles(tri):
        """Polygons holding the (M, 3) triangles ``tri``."""
        tri = np.asarray(tri, dtype=np.int64).reshape(-1, 3)
        return Polygons(tri.ravel(), np.full(len(tri), 3, dtype=np.int64))

    @staticmethod
    def join(parts):
        """One Polygons holding ``parts`` in order."""
        return Polygons(np.concatenate([p.corners for p in parts] + [np.zeros(0, np.int64)]),
                        np.concatenate([p.sizes for p in parts] + [np.zeros(0, np.int64)]))


@dataclass
class Parsed:
    """What a format reader found in a file, before triangulation.

    vertices:  (N, 3) float64, every vertex of the file in file order
    polygons:  its faces (0-based indices, checked against N)
    format:    short name, e.g. "obj", "stl-binary", "ply-ascii"
    single:    True when the file stores coordinates as float32
    """

    vertices: np.ndarray
    polygons: Polygons
    format: str
    single: bool = False


def check_range(corners, sizes, nverts, where, base=0):
    """MeshError "<where(face)>: ..." unless every index is in [0, nverts).

    corners: (K,) int64; sizes: (F,) corners per face; where(i) names face i
    ("line 12", "face record 3"); ``base`` is added to an index when it is shown
    (1 for OBJ, whose indices count from 1).
    """
    bad = (corners < 0) | (corners >= nverts)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        face = int(np.searchsorted(np.cumsum(sizes), k, side="right"))
        raise MeshError(f"{where(face)}: vertex index {int(corners[k]) + base} is out of range "
                        f"(the file has {nverts} vertices, {base} to {nverts - 1 + base})")


def _normal(a, b, c):
    """(F, 3) (b - a) x (c - a) of (F, 3) corner arrays."""
    return np.cross(b - a, c - a)


def _fold(n1, n2):
    """(F,) angle between normals n1 and n2 ((F, 3) each), pi where either is zero (a degenerate half)."""
    dot = np.einsum("ij,ij->i", n1, n2)
    cross = np.linalg.norm(np.cross(n1, n2), axis=1)
    zero = (np.linalg.norm(n1, axis=1) == 0) | (np.linalg.norm(n2, axis=1) == 0)
    return np.where(zero, np.pi, np.arctan2(cross, dot))


def split_quads(V, q):
    """(2F, 3) triangles of the (F, 4) quads ``q`` (vertex indices into (N, 3) ``V``), two per quad in order."""
    a, b, c, d = (V[q[:, k]] for k in range(4))
    fold_ac = _fold(_normal(a, b, c), _normal(a, c, d))
    fold_bd = _fold(_normal(a, b, d), _normal(b, c, d))
    use_bd = (fold_ac > QUAD_FOLD) & (fold_bd < fold_ac)
    ac = np.stack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]], axis=1)
    bd = np.stack([q[:, [0, 1, 3]], q[:, [1, 2, 3]]], axis=1)
    return np.where(use_bd[:, None, None], bd, ac).reshape(-1, 3)


def _fan(p):
    """((F * (n - 2)), 3) fan triangles from the first corner of the (F, n) polygons ``p``."""
    n = p.shape[1]
    k = np.arange(1, n - 1)
    return np.stack([np.repeat(p[:, :1], n - 2, axis=1), p[:, k], p[:, k + 1]], axis=2).reshape(-1, 3)


def _in_plane(V, p):
    """(F, n, 2) corners of the (F, n) polygons ``p`` in the plane of each one's Newell normal."""
    P = V[p]
    normal = np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1)
    axis = np.argmax(np.abs(normal), axis=1)             # drop the normal's largest component
    keep = np.array([[1, 2], [2, 0], [0, 1]])[axis]
    flat = np.take_along_axis(P, keep[:, None, :], axis=2)
    flip = np.take_along_axis(normal, axis[:, None], axis=1)[:, 0] < 0
    flat[flip] = flat[flip][:, :, ::-1]                   # counter-clockwise seen from the normal
    return flat


def _convex(flat):
    """(F,) True where the (F, n, 2) polygons turn left (or straight) at every corner and once in all."""
    e = np.roll(flat, -1, axis=1) - flat
    turn = e[:, :, 0] * np.roll(e, -1, axis=1)[:, :, 1] - e[:, :, 1] * np.roll(e, -1, axis=1)[:, :, 0]
    angle = np.arctan2(e[:, :, 1], e[:, :, 0])
    step = np.roll(angle, -1, axis=1) - angle
    total = np.mod(step + np.pi, 2 * np.pi) - np.pi
    return np.all(turn >= 0, axis=1) & (np.abs(total.sum(axis=1) - 2 * np.pi) < 1e-6)


def _left(a, b, c):
    """Twice the signed area of 2-D triangle abc (positive: counter-clockwise)."""
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _ear_clip(pts, ids):
    """Triangles (list of index triples) of one simple polygon, or None if it has no ear.

    pts: (n, 2) counter-clockwise corners; ids: their n vertex indices.  Only
    a reflex corner can lie inside an ear, and clipping never makes a corner
    reflex, so only the corners reflex at the start are tested.
    """
    order = list(range(len(ids)))
    reflex = {k for k in order if _left(pts[k - 1], pts[k], pts[(k + 1) % len(ids)]) <= 0}
    out = []
    while len(order) > 3:
        for j in range(len(order)):
            i, k, m = order[j - 1], order[j], order[(j + 1) % len(order)]
            a, b, c = pts[i], pts[k], pts[m]
            if _left(a, b, c) <= 0:
                continue                                   # a reflex or flat corner is no ear
            if not any(_inside(pts[o], a, b, c) for o in reflex if o not in (i, k, m)):
                out.append((ids[i], ids[k], ids[m]))
                del order[j]
                reflex.discard(k)
                break
        else:
            return None
    out.append(tuple(ids[o] for o in order))
    return out


def _inside(p, a, b, c):
    """True if 2-D point p is inside or on triangle abc (counter-clockwise)."""
    return _left(a, b, p) >= 0 and _left(b, c, p) >= 0 and _left(c, a, p) >= 0


def split_polygons(V, p):
    """((F * (n - 2), 3) triangles, fanned count) of the (F, n) polygons ``p``, n >= 5, in order."""
    n = p.shape[1]
    flat = _in_plane(V, p)
    tri = _fan(p).reshape(len(p), n - 2, 3)
    fanned = 0
    for f in np.flatnonzero(~_convex(flat)):
        ears = _ear_clip(flat[f], p[f].tolist())
        if ears is None:
            fanned += 1
        else:
            tri[f] = ears
    return tri.reshape(-1, 3), fanned


def triangulate(V, polys):
    """((M, 3) int64 triangles, polygons split, polygons fanned although not simple) of ``polys``.

    V: (N, 3) float64 vertices; polys: Polygons with indices already checked.
    Face i's sizes[i] - 2 triangles come in file order.
    """
    sizes = polys.sizes
    if np.all(sizes == 3):
        return polys.corners.reshape(-1, 3), 0, 0
    out = np.empty((int((sizes - 2).sum()), 3), dtype=np.int64)
    first_tri = np.cumsum(sizes - 2) - (sizes - 2)
    first_corner = np.cumsum(sizes) - sizes
    fanned = 0
    for n in np.unique(sizes):
        faces = np.flatnonzero(sizes == n)
        p = polys.corners[first_corner[faces][:, None] + np.arange(n)]
        if n == 3:
            tri = p
        elif n == 4:
            tri = split_quads(V, p)
        else:
            tri, bad = split_polygons(V, p)
            fanned += bad
        out[(first_tri[faces][:, None] + np.arange(n - 2)).ravel()] = tri
    return out, int((sizes > 3).sum()), fanned
