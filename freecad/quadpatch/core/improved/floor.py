"""The improved method never covers fewer triangles than the paper's would.

The re-packing's price (repack.py) trades coverage for fewer patches, and on
a mesh where the paper's pairing happens to be very good (CAD meshes with
regular triangulations, like fandisk) that trade can end below the paper
method's own coverage.  Where it does, 1x1 patches -- the cheapest way to
cover two more triangles, and each one CAD face fewer -- are laid on free
candidate quads, best first, until the improved method leaves no more
triangles than the paper method.

Knowing the paper method's leftover means running its areas (cheap) and,
only where the areas alone cannot settle it, its labelling:
  * the paper leaves at least the triangles its areas do not pair, so if
    the improved method leaves no more than that, nothing is to be done;
  * otherwise it leaves those plus the triangles of its one-quad polygons,
    which the labelling finds.  Every cell of a kept polygon ends up in one
    of its rectangles, so the rectangles themselves are not needed.
The paper's candidates are the improved ones without relaxed folds, in the
same order (quality.Candidates.unrelaxed), so they cost nothing to make.

With min_patch_quads > 1 the 1x1 patches would be dissolved again, so the
floor is not applied there.
"""
from __future__ import annotations

import math
from typing import List, Optional, Tuple

import numpy as np

from ..model import Params
from ..paper.areas import grow_areas
from ..paper.labelling import area_polygons
from ..quality import Candidates, candidate_quads
from ..topology import Topology
from .growth import seed_patch
from .state import GrowthState, Growing


def paper_leftover(topo: Topology, cand: Candidates, p: Params, at_most: int) -> Optional[int]:
    """Triangles the paper method leaves with these parameters, or None when
    it is sure to leave at least at_most (then it was not worth finding out).

    cand: the improved method's candidates (with p.phi_floor)."""
    paper = cand.unrelaxed() if p.q_max < 2 * math.pi else candidate_quads(topo, p.q_max, p.phi_min)
    areas = grow_areas(paper, topo.nbr)
    m = len(topo.tri)
    unpaired = m - 2 * len(areas.quads)
    if at_most <= unpaired:
        return None
    _, polys = area_polygons(topo, paper, areas, p.periodic)
    return m - 2 * sum(len(poly.cells) for poly in polys if len(poly.cells) >= p.min_polygon_quads)


def meet_paper_coverage(state: GrowthState, topo: Topology, cand: Candidates, grown: List[Growing],
                        p: Params) -> Tuple[List[Growing], dict]:
    """grown plus the 1x1 patches that bring the leftover down to the paper
    method's (as far as free candidate quads allow); state.used is kept up to date.
    Returns (patches, what was found: paper_leftover, floor_patches)."""
    info = {"paper_leftover": None, "floor_patches": 0}
    if p.min_patch_quads > 1:
        return grown, info
    m = len(topo.tri)
    leftover = m - sum(2 * q.quads for q in grown)
    if leftover == 0:
        return grown, info
    target = paper_leftover(topo, cand, p, leftover)
    info["paper_leftover"] = target
    if target is None or leftover <= target:
        return grown, info
    used = state.used
    free = np.frombuffer(used, dtype=np.uint8) == 0
    T0, T1, corners = state.first, state.second, state.corners
    grown = list(grown)
    # Best first over the quads free now; the loop only skips those an earlier pick took a triangle of.
    for r in np.flatnonzero(free[cand.t[:, 0]] & free[cand.t[:, 1]]).tolist():
        if leftover <= target:
            break
        a, b = T0[r], T1[r]
        if not used[a] and not used[b]:
            grown.append(seed_patch(state, a, b, corners[4 * r:4 * r + 4]))
            leftover -= 2
            info["floor_patches"] += 1
    return grown, info
