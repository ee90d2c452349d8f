"""decompose(): the paper's three stages, timed, with the checks it omits."""
from __future__ import annotations

import gc
import time
from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from . import dissect
from .areas import grow_areas
from .direct import to_patches
from .floor import meet_paper_coverage
from .repack import improved_growing
from .labelling import area_polygons
from .model import Decomposition, MeshError, Params
from .patches import polygon_patches
from .quality import candidate_quads
from .topology import build_topology, check_input

Progress = Optional[Callable[[str, float], None]]


def make_params(params=None, **overrides) -> Params:
    if params is None:
        params = Params()
    elif isinstance(params, dict):
        params = Params(**params)
    elif not isinstance(params, Params):
        raise MeshError(f"params must be a Params or a dict, got {type(params).__name__}")
    if overrides:
        try:
            params = replace(params, **overrides)
        except TypeError as exc:
            raise MeshError(f"unknown parameter: {exc}") from None
    return params.validated()


# Peak memory of the core per input triangle, measured by the benchmark
# (1,000,000 triangles: 1.3 GB), with a margin.
BYTES_PER_TRIANGLE = 1600


def available_memory():
    """Bytes the system can still give us (Linux MemAvailable), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _size(nbytes):
    if nbytes >= 2**30:
        return f"{nbytes / 2**30:.1f} GiB"
    if nbytes >= 2**20:
        return f"{nbytes / 2**20:.0f} MB"
    return f"{nbytes / 2**10:.0f} kB"


def check_memory(ntri, bytes_per_triangle=BYTES_PER_TRIANGLE, what="decomposing it"):
    """Refuse up front a mesh that would exhaust the machine."""
    free = available_memory()
    need = ntri * bytes_per_triangle
    if free is not None and need > 0.8 * free:
        raise MeshError(f"the mesh has {ntri:,} triangles; {what} needs about {_size(need)} of memory "
                        f"but only {_size(free)} is available")


def decompose(vertices, triangles, params=None, progress: Progress = None, **overrides) -> Decomposition:
    """Decompose a triangle mesh into quadrangulated patches.

    vertices: (N, 3) numbers; triangles: (M, 3) vertex indices.  ``params``
    (a :class:`Params` or a dict) and keyword overrides such as ``q_max=...``
    select the method; no parameters means the paper's defaults.  The
    caller's arrays are never modified; the result's indices refer to them.
    ``progress(stage, fraction)`` is called as stages finish.

    Raises :class:`MeshError` (a ``ValueError``) for input it cannot use.

    Python's cyclic garbage collector is paused meanwhile, for the whole
    process (the GUI's other threads too, for the second or so this takes):
    the core makes millions of small lists and tuples but no reference
    cycles (a test checks), and the collector's passes over them cost the
    improved method about 15 % of its time on the bunny.
    """
    was_on = gc.isenabled()
    if was_on:
        gc.disable()
    try:
        return _decompose(vertices, triangles, params, progress, overrides)
    finally:
        if was_on:
            gc.enable()


def _decompose(vertices, triangles, params, progress, overrides):
    p = make_params(params, **overrides)
    seconds = {}
    clock = time.perf_counter()

    def lap(stage, fraction):
        nonlocal clock
        now = time.perf_counter()
        seconds[stage] = round(now - clock, 6)
        clock = now
        if progress is not None:
            progress(stage, fraction)

    v, t = check_input(vertices, triangles)
    check_memory(len(t))
    topo = build_topology(v, t)
    lap("topology", 0.15)

    improved = p.method == "improved"
    cand = candidate_quads(topo, p.q_max, p.phi_min, p.phi_floor if improved else None)
    lap("quality", 0.25)

    if improved:
        g, grown = improved_growing(topo, cand, price=p.leftover_price)
        grown, extra = meet_paper_coverage(g, topo, cand, grown, p)
        patches = to_patches(grown, topo.rep)
        lap("patches", 1.0)
    else:
        patches, extra = _paper_patches(topo, cand, p, lap)
    if p.min_patch_quads > 1:
        patches = [q for q in patches if q.quads >= p.min_patch_quads]
    return _result(v, t, p, topo, cand, patches, extra, seconds)


def _paper_patches(topo, cand, p, lap):
    """The paper's pipeline: areas -> rectilinear polygons -> greedy rectangles."""
    areas = grow_areas(cand, topo.nbr)
    nquads = len(areas.quads)
    lap("areas", 0.5)
    quad_t, polys = area_polygons(topo, cand, areas, p.periodic)
    lap("labelling", 0.75)

    cut = dissect.greedy_rectangles
    patches = []
    kept_polys = 0
    ones_from_larger = 0
    for poly in polys:
        if len(poly.cells) < p.min_polygon_quads:
            continue
        kept_polys += 1
        got = polygon_patches(poly, cut, quad_t, topo.rep)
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


def _result(v, t, p, topo, cand, patches, extra, seconds):
    # Largest first, then by first covered triangle: a stable, documented order.
    patches.sort(key=lambda q: (-q.quads, int(q.triangles.min())))
    m = len(t)
    covered = np.zeros(m, dtype=bool)
    for q in patches:
        covered[q.triangles] = True
    leftover = np.flatnonzero(~covered)
    degenerate = np.flatnonzero(~topo.valid)
    ncov = int(covered.sum())
    stats = {
        "triangles": int(m),
        "vertices": int(len(v)),
        "welded_vertices": int(len(topo.rep)),
        "degenerate_triangles": int(len(degenerate)),
        "candidate_pairs": int(cand.considered),
        "candidate_quads": int(len(cand.q)),
        "quads_formed": int(sum(q.quads for q in patches)),
        "patches": int(len(patches)),
        "patches_ge2_quads": int(sum(1 for q in patches if q.quads >= 2)),
        "patches_1x1": int(sum(1 for q in patches if q.quads == 1)),
        "periodic_patches": int(sum(1 for q in patches if any(q.periodic))),
        "covered_triangles": ncov,
        "leftover_triangles": int(len(leftover)),
        "coverage": ncov / m,
        "largest_patch": [int(x) for x in max((q.shape for q in patches), key=lambda s: s[0] * s[1], default=(0, 0))],
        "cad_faces": int(len(patches) + len(leftover) - len(degenerate)),
        **extra,
        "seconds": seconds,
        "seconds_total": round(sum(seconds.values()), 6),
    }
    # Triangles as used: each corner is the representative input vertex of its
    # position, so that patch grids and triangles speak of the same vertices
    # even where the input has duplicate points (seams of OBJ/STL files).
    used = topo.rep[topo.given]
    return Decomposition(vertices=v, triangles=used, params=p, patches=patches,
                         leftover_triangles=leftover, degenerate_triangles=degenerate, stats=stats)
