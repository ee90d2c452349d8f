"""The paper's method (sections 3.2-3.3): areas -> labelling -> rectangles.

``paper_patches`` is its one entry: candidate quads are grown into areas
best Q first (areas.py), each area's quads get (row, column) positions and
fall into rectilinear polygons (labelling.py), and each polygon is cut into
rectangles largest first (rectangles.py), which become patches of original
vertices (patches.py).  ``method="paper"`` must reproduce the paper, so
nothing here is tuned beyond it; the improved method lives in
``core/improved``.
"""
from __future__ import annotations

from .areas import grow_areas
from .labelling import area_polygons
from .patches import polygon_patches
from .rectangles import greedy_rectangles

__all__ = ["paper_patches"]


def paper_patches(topo, cand, p, lap):
    """(patches, stats) of the paper's method.

    topo: the mesh's Topology; cand: its Candidates (without relaxed
    folds); p: the Params (min_polygon_quads, periodic); lap(stage,
    fraction) is called as each stage ends.  The stats are the counts the
    paper reports: quads formed, areas, rectilinear polygons, polygons kept
    and 1x1 patches cut from larger polygons.
    """
    areas = grow_areas(cand, topo.nbr)
    nquads = len(areas.quads)
    lap("areas", 0.5)
    quad_t, polys = area_polygons(topo, cand, areas, p.periodic)
    lap("labelling", 0.75)

    patches = []
    kept_polys = 0
    ones_from_larger = 0
    for poly in polys:
        if len(poly.cells) < p.min_polygon_quads:
            continue
        kept_polys += 1
        got = polygon_patches(poly, greedy_rectangles, quad_t, topo.rep)
        if len(poly.cells) > 1:
            ones_from_larger += sum(1 for q in got if q.quads == 1)
        patches.extend(got)
    lap("patches", 1.0)
    extra = {
        "quads_formed": int(nquads),
        "areas": int(len(areas.area_start) - 1),
        "rectilinear_polygons": int(len(polys)),
        "polygons_kept": int(kept_polys),
        "patches_1x1": int(ones_from_larger),
    }
    return patches, extra
