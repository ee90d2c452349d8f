"""Folds that are noise, not features: where the improved method relaxes phi_min.

A fold is a candidate pair whose dihedral angle is below phi_min.  Scanned
meshes (the bunny) are full of isolated folds from measurement noise, and each
one stops every patch that meets it; real creases (fandisk's) are long chains
of folds and must stay patch boundaries.  So folds are grouped into connected
sets through their shared-edge vertices, and a set counts as a crease when it
is large (FEATURE_FOLDS or more) and line-like (at most LINE_RATIO folds per
vertex it touches); every other fold is noise.  Relaxing noise folds changes
the quad criterion, so it is a parameter of its own (Params.phi_floor).
"""
from __future__ import annotations

import numpy as np

FEATURE_FOLDS = 50
LINE_RATIO = 1.1


def noise_folds(a, b, sharp, feature_folds=FEATURE_FOLDS):
    """Which of the folds (pairs with diagonal a-b, flagged by sharp) are noise:
    not part of a connected, line-like set of at least feature_folds folds.

    The sets are found by union-find over the folds' own vertices only (a few
    thousand on the meshes we know), which is far cheaper than array passes
    over every vertex of the mesh.
    """
    idx = np.flatnonzero(sharp)
    if len(idx) == 0:
        return idx
    k = len(idx)
    verts, local = np.unique(np.concatenate([a[idx], b[idx]]), return_inverse=True)
    par = list(range(len(verts)))
    for x, y in zip(local[:k].tolist(), local[k:].tolist()):
        while par[x] != x:
            par[x] = par[par[x]]
            x = par[x]
        while par[y] != y:
            par[y] = par[par[y]]
            y = par[y]
        if x < y:
            par[y] = x
        elif y < x:
            par[x] = y
    root = np.array(par, dtype=np.int64)
    while True:                      # every vertex straight to its set's root
        up = root[root]
        if np.array_equal(up, root):
            break
        root = up
    comp = root[local[:k]]
    size = np.bincount(comp, minlength=len(verts))[comp]          # folds per set
    touched = np.bincount(root, minlength=len(verts))[comp]       # vertices per set
    line = size <= LINE_RATIO * touched
    crease = (size >= feature_folds) & line
    return idx[~crease]
