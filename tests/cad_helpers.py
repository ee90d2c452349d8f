"""Hand-built Decompositions for the CAD tests (so they do not depend on the core's choices).

Each helper returns a Decomposition whose patches are rectangles of an
explicit quad grid, with T-junctions, leftover triangles, periodic patches and
closed surfaces where the test needs them.
"""
from __future__ import annotations

import math
import os

import numpy as np

from freecad.quadpatch.core.model import Decomposition, Params, Patch


def _cells_to_triangles(index):
    """Two triangles per cell (a, b, c), (a, c, d) with a=index[i,j], b=index[i,j+1], c=index[i+1,j+1], d=index[i+1,j]."""
    a, b = index[:-1, :-1], index[:-1, 1:]
    c, d = index[1:, 1:], index[1:, :-1]
    tri = np.stack([np.stack([a, b, c], -1), np.stack([a, c, d], -1)], axis=2)
    return tri.reshape(-1, 3)


def _decomposition(vertices, triangles, patches, used):
    leftover = np.flatnonzero(~used)
    return Decomposition(
        vertices=np.asarray(vertices, dtype=np.float64),
        triangles=np.asarray(triangles, dtype=np.int64),
        params=Params(),
        patches=patches,
        leftover_triangles=leftover.astype(np.int64),
        degenerate_triangles=np.zeros(0, np.int64),
    )


def sheet(m=6, n=8, blocks=((0, 3, 0, 8), (3, 6, 0, 4), (3, 6, 4, 6)), height=None):
    """Open height field of m x n quads; ``blocks`` (r0, r1, c0, c1) become patches, the rest is left over.

    The default has T-junctions (the top patch's side meets two patches and
    leftover triangles) and 2 x 2 quads of leftover triangles.
    """
    index = np.arange((m + 1) * (n + 1)).reshape(m + 1, n + 1)
    x, y = np.meshgrid(np.arange(n + 1, dtype=float), np.arange(m + 1, dtype=float))
    if height is None:
        def height(x, y):
            return 0.6 * np.sin(0.5 * x) * np.cos(0.4 * y)
    V = np.stack([x.ravel(), y.ravel(), height(x.ravel(), y.ravel())], axis=1)
    T = _cells_to_triangles(index)
    used = np.zeros(len(T), bool)
    patches = []
    for r0, r1, c0, c1 in blocks:
        cells = (np.arange(r0, r1)[:, None] * n + np.arange(c0, c1)[None, :]).ravel()
        tris = np.stack([2 * cells, 2 * cells + 1], 1).ravel()
        used[tris] = True
        patches.append(Patch(grid=index[r0:r1 + 1, c0:c1 + 1].copy(), triangles=tris))
    return _decomposition(V, T, patches, used)


def cube(k=4, sphere=False, split=True, radius=1.0):
    """Closed surface of a cube with k x k quads per side (optionally pushed onto a sphere).

    Each side is one patch, except (``split``) that the +z side is cut into two
    patches and one leftover cell, giving T-junctions on a closed surface.
    Triangles are oriented outwards.
    """
    keys = {}
    verts = []

    def vid(p):
        key = tuple(int(c) for c in p)
        if key not in keys:
            keys[key] = len(verts)
            verts.append(key)
        return keys[key]

    patches_spec = []
    for axis in range(3):
        for side in (0, k):
            a1, a2 = [a for a in range(3) if a != axis]
            idx = np.empty((k + 1, k + 1), np.int64)
            for i in range(k + 1):
                for j in range(k + 1):
                    p = [0, 0, 0]
                    p[axis] = side
                    p[a1] = i
                    p[a2] = j
                    idx[i, j] = vid(p)
            # triangle normal ~ dv x du; flip the grid if that points inwards
            du = np.zeros(3); du[a1] = 1
            dv = np.zeros(3); dv[a2] = 1
            outward = np.zeros(3); outward[axis] = 1 if side == k else -1
            if np.dot(np.cross(dv, du), outward) < 0:
                idx = idx.T.copy()
            patches_spec.append((axis, side, idx))
    V = np.asarray(verts, dtype=np.float64) - k / 2.0
    if sphere:
        V = V / np.linalg.norm(V, axis=1)[:, None] * radius
    else:
        V = V * (2.0 * radius / k)
    T_list = []
    patches = []
    used_list = []
    base = 0
    for axis, side, idx in patches_spec:
        t = _cells_to_triangles(idx)
        T_list.append(t)
        if split and axis == 2 and side == k and k >= 3:
            h = k // 2
            blocks = [(0, h, 0, k), (h, k, 0, k - 1)]
            used = np.zeros(len(t), bool)
            for r0, r1, c0, c1 in blocks:
                cells = (np.arange(r0, r1)[:, None] * k + np.arange(c0, c1)[None, :]).ravel()
                tri = np.stack([2 * cells, 2 * cells + 1], 1).ravel()
                used[tri] = True
                patches.append(Patch(grid=idx[r0:r1 + 1, c0:c1 + 1].copy(), triangles=base + tri))
        else:
            used = np.ones(len(t), bool)
            patches.append(Patch(grid=idx.copy(), triangles=base + np.arange(len(t))))
        used_list.append(used)
        base += len(t)
    return _decomposition(V, np.concatenate(T_list), patches, np.concatenate(used_list))


def torus(m=24, n=12, R=3.0, r=1.0, halves=False):
    """Closed torus as one patch periodic both ways, or (``halves``) two tube patches periodic around the tube."""
    u = 2 * math.pi * np.arange(m) / m
    v = 2 * math.pi * np.arange(n) / n
    ring = R + r * np.cos(v)
    V = np.empty((n * m, 3))
    V[:, 0] = (ring[:, None] * np.cos(u)[None, :]).ravel()
    V[:, 1] = (ring[:, None] * np.sin(u)[None, :]).ravel()
    V[:, 2] = np.repeat(r * np.sin(v), m)
    # grid axis 0 runs around the big circle (j), axis 1 around the tube (i)
    index = (np.arange(m + 1) % m)[:, None] + (np.arange(n + 1) % n)[None, :] * m
    T = _cells_to_triangles(index)
    # orient outwards: flip if the first triangle's normal points to the tube centre
    a, b, c = V[T[0]]
    centre = np.array([R * math.cos(0), 0, 0])
    if np.dot(np.cross(b - a, c - a), a - centre) < 0:
        T = T[:, ::-1].copy()
    used = np.ones(len(T), bool)
    if not halves:
        patches = [Patch(grid=index.copy(), triangles=np.arange(len(T)), periodic=(True, True))]
    else:
        h = m // 2
        patches = []
        for r0, r1 in ((0, h), (h, m)):
            cells = (np.arange(r0, r1)[:, None] * n + np.arange(n)[None, :]).ravel()
            tri = np.stack([2 * cells, 2 * cells + 1], 1).ravel()
            patches.append(Patch(grid=index[r0:r1 + 1].copy(), triangles=tri, periodic=(False, True)))
    return _decomposition(V, T, patches, used)


def two_components():
    """Two disjoint closed cubes side by side."""
    a = cube(k=3, split=False)
    b = cube(k=3, split=False)
    off = len(a.vertices)
    V = np.concatenate([a.vertices, b.vertices + [5.0, 0, 0]])
    T = np.concatenate([a.triangles, b.triangles + off])
    patches = list(a.patches) + [
        Patch(grid=p.grid + off, triangles=p.triangles + len(a.triangles), periodic=p.periodic) for p in b.patches
    ]
    used = np.ones(len(T), bool)
    return _decomposition(V, T, patches, used)


def mesh_volume(dec):
    V, T = dec.vertices, dec.triangles
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    return abs(float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0))


def coarse_poles(umults, vmults):
    """(rows, cols) bool mask of the interior poles that no vertex's central pole is (netround):
    the ones round_net puts on the coarse grid."""
    from freecad.quadpatch.cad.netround import _central
    su, sv = _central(tuple(int(m) for m in umults)), _central(tuple(int(m) for m in vmults))
    assert su is not None and sv is not None
    free = np.zeros((sum(umults) - 4, sum(vmults) - 4), bool)
    free[1:-1, 1:-1] = True
    free[np.ix_(su[2], sv[2])] = False
    return free


def ocp_python():
    """The second OpenCASCADE's python (QUADPATCH_OCP_PYTHON, or the .venv-ocp tools/run test makes), or None."""
    here = os.path.dirname(os.path.abspath(__file__))
    for p in (os.environ.get("QUADPATCH_OCP_PYTHON"), os.path.join(os.path.dirname(here), ".venv-ocp", "bin", "python")):
        if p and os.path.isfile(p):
            return str(p)
    return None
