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


def noise_folds(nverts: int, a, b, sharp, feature_folds=FEATURE_FOLDS):
    """Which of the folds (pairs with diagonal a-b, flagged by sharp) are noise:
    not part of a connected, line-like set of at least feature_folds folds."""
    idx = np.flatnonzero(sharp)
    if len(idx) == 0:
        return idx
    sa, sb = a[idx], b[idx]
    nv = nverts
    label = np.arange(nv)
    while True:                      # connected sets by min-label propagation
        low = np.minimum(label[sa], label[sb])
        new = label.copy()
        np.minimum.at(new, sa, low)
        np.minimum.at(new, sb, low)
        new = new[new]
        if np.array_equal(new, label):
            break
        label = new
    comp = label[sa]
    size = np.bincount(comp, minlength=nv)[comp]
    ends = np.unique(np.concatenate([np.stack([comp, sa], 1), np.stack([comp, sb], 1)]), axis=0)
    nverts = np.bincount(ends[:, 0], minlength=nv)[comp]
    line = size <= LINE_RATIO * nverts
    crease = (size >= feature_folds) & line
    return idx[~crease]
