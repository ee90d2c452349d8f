"""The improved method: patches grown on the triangle mesh itself, then the
small-patch zones packed exactly, with the paper method's coverage as a floor.

``improved_patches`` is its one entry.  Where the paper fixes a pairing first
and then looks for grids in it, here each patch grows row by row and the
pairing of each row is chosen for the grid (growth.py); the narrow zones of
small patches and leftover triangles it leaves between big patches are then
re-packed exactly (repack.py, with augmenting paths through 1xk strips above
a price of 1/2: augment.py), and 1x1 patches are added where the result
would cover less than the paper method does (floor.py).  Its candidates
count isolated folds as noise (quality.py with phi_floor, folds.py).  The
stages share one :class:`~.state.GrowthState`: the mesh as flat lists and
the triangles in use.
"""
from __future__ import annotations

from .floor import meet_paper_coverage
from .growth import to_patches
from .repack import improved_growing

__all__ = ["improved_patches"]


def improved_patches(topo, cand, p, lap):
    """(patches, stats) of the improved method.

    topo: the mesh's Topology; cand: its Candidates (with relaxed folds,
    p.phi_floor); p: the Params (leftover_price, min_patch_quads, ...);
    lap(stage, fraction) is called when the patches are done.  The stats
    say what the coverage floor found: paper_leftover (None when not
    needed) and floor_patches.
    """
    state, grown = improved_growing(topo, cand, price=p.leftover_price)
    grown, extra = meet_paper_coverage(state, topo, cand, grown, p)
    patches = to_patches(grown, topo.rep)
    lap("patches", 1.0)
    return patches, extra
