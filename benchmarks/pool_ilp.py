#!/usr/bin/env python3
"""How far is the improved method from the best packing of its own kind of patches?

    pip install numpy scipy highspy          # not needed by QuadPatch itself
    python3 benchmarks/pool_ilp.py ../shared/meshes/fandisk.obj --runs 10 --trim 3 --price 0.45
    python3 benchmarks/pool_ilp.py ../shared/meshes/fandisk.obj --runs 10 --trim 3 --max-leftover 84
    python3 benchmarks/pool_ilp.py ../shared/meshes/cow.obj --runs 1 --extend 3 --trim 2 --price 0.4

A research tool behind issue 5's fandisk numbers, not part of the product or
of CI.  It gathers a pool of valid patches -- those of the improved method
run with --runs seed orders (the default order, then quality perturbed by
10 %) at leftover prices 0.4 and 1; with --extend K each of those grown by up
to K rows on each side into whatever lies there (a neighbour's rows, so that
with trims a row can move from one patch to the next); every sub-rectangle
of all these trimmed by up to --trim rows or columns per side; and every
single candidate quad -- and lets an exact MIP solver (HiGHS) choose disjoint
patches from it:

* with --price P: the fewest patches + P x leftover triangles (the improved
  method's own objective, see repack.py);
* with --max-leftover L: the fewest patches leaving at most L triangles.

Every pool patch is a true grid of input vertices whose cells are input
triangle pairs (sub-grids of such grids are too), so the optimum is a
decomposition the improved method could have returned; the pool is not every
possible patch, so it bounds nothing from below.  Prints the greedy runs and
the solver's choice.
"""
import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path[:0] = [REPO, os.path.join(REPO, "tests")]

from freecad.quadpatch.core.model import Params  # noqa: E402
from freecad.quadpatch.core.quality import candidate_quads  # noqa: E402
from freecad.quadpatch.core.improved.growth import lay_row, side_row  # noqa: E402
from freecad.quadpatch.core.improved.repack import improved_growing  # noqa: E402
from freecad.quadpatch.core.improved.state import GrowthState  # noqa: E402
from freecad.quadpatch.core.topology import build_topology, check_input  # noqa: E402
from meshgen import read_obj  # noqa: E402


def _trims(cells, trim, add):
    """Every sub-rectangle of a (h, w, 2) array of cell triangles trimmed by up to trim per side."""
    h, w = cells.shape[:2]
    for r0 in range(min(trim, h - 1) + 1):
        for r1 in range(h, max(h - trim, r0 + 1) - 1, -1):
            for c0 in range(min(trim, w - 1) + 1):
                for c1 in range(w, max(w - trim, c0 + 1) - 1, -1):
                    add(cells[r0:r1, c0:c1].ravel().tolist())


def _extensions(g: GrowthState, p, rows):
    """p grown by 1..rows rows on each side in turn, every other triangle
    taken as free (g.used holds only p's own), as cell arrays."""
    out = []
    base = bytes(g.used)
    for side in range(4):
        q = p.copy()
        verts = set().union(*q.grid)
        for t in q.tris():
            g.used[t] = 1
        for _ in range(rows):
            got = side_row(g, q, side, verts, [None] * 4)
            if got is None:
                break
            _, w, chosen, wraps = got
            lay_row(g, q, side, w, chosen, wraps, verts)
            if any(q.periodic):
                break
            out.append(np.array(q.cells).reshape(len(q.cells), len(q.cells[0]), 2))
        g.used[:] = base
    return out


def pool_of_patches(topo, cand, runs, trim, extend=0, seed=0):
    rng = np.random.default_rng(seed)
    pool = set()
    greedy = []
    m = len(topo.tri)
    fresh = GrowthState.of(topo, cand) if extend else None

    def add(tris):
        pool.add(tuple(sorted(tris)))

    for run in range(runs):
        q = cand.q if run == 0 else cand.q * (1 + 0.1 * rng.standard_normal(len(cand.q)))
        order = np.argsort(q, kind="stable")
        c = cand.take(order)
        for price in (0.4, 1.0):
            _, grown = improved_growing(topo, c, price=price)
            greedy.append((run, price, len(grown), m - sum(2 * p.quads for p in grown)))
            for p in grown:
                add(p.tris())
                if any(p.periodic):
                    continue
                shapes = [np.array(p.cells).reshape(len(p.cells), len(p.cells[0]), 2)]
                if extend:
                    shapes += _extensions(fresh, p, extend)
                for cells in shapes:
                    _trims(cells, trim, add)
    for a, b in cand.t.tolist():
        pool.add((min(a, b), max(a, b)))
    return sorted(pool), greedy


def solve(columns, m, price=None, max_leftover=None, seconds=600.0, chosen=None):
    """(patches, leftover, solver status) of the best choice; chosen, a list,
    gets the chosen columns' indices."""
    import highspy
    import scipy.sparse as sp
    n = len(columns)
    sizes = np.array([len(c) for c in columns], dtype=float)
    rows = np.concatenate([np.asarray(c, dtype=np.int64) for c in columns])
    cols = np.repeat(np.arange(n), sizes.astype(np.int64))
    A = sp.csc_matrix((np.ones(len(rows)), (rows, cols)), shape=(m, n))
    lower, upper = np.zeros(m), np.ones(m)
    if max_leftover is not None:
        A = sp.vstack([A, sp.csr_matrix(sizes)]).tocsc()
        lower, upper = np.r_[lower, m - max_leftover], np.r_[upper, highspy.kHighsInf]
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, A.shape[0]
    lp.col_cost_ = 1.0 - (price or 0.0) * sizes
    lp.col_lower_, lp.col_upper_ = np.zeros(n), np.ones(n)
    lp.row_lower_, lp.row_upper_ = lower, upper
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = A.indptr, A.indices, A.data
    lp.integrality_ = [highspy.HighsVarType.kInteger] * n
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("time_limit", float(seconds))
    h.passModel(lp)
    h.run()
    x = np.asarray(h.getSolution().col_value) > 0.5
    if chosen is not None:
        chosen.extend(np.flatnonzero(x).tolist())
    return int(x.sum()), int(m - sizes[x].sum()), h.modelStatusToString(h.getModelStatus())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mesh", help="an OBJ file")
    ap.add_argument("--runs", type=int, default=10, help="seed orders of the improved method in the pool")
    ap.add_argument("--trim", type=int, default=3, help="rows/columns trimmed per side for sub-rectangles")
    ap.add_argument("--extend", type=int, default=0, help="rows each patch is also grown by on each side")
    ap.add_argument("--price", type=float, default=None, help="minimise patches + PRICE x leftover triangles")
    ap.add_argument("--max-leftover", type=int, default=None, help="minimise patches with at most this many leftover")
    ap.add_argument("--seconds", type=float, default=600.0, help="solver time limit")
    a = ap.parse_args(argv)
    if (a.price is None) == (a.max_leftover is None):
        ap.error("give one of --price and --max-leftover")
    v, t = check_input(*read_obj(a.mesh))
    topo = build_topology(v, t)
    p = Params()
    cand = candidate_quads(topo, p.q_max, p.phi_min, p.phi_floor)
    t0 = time.perf_counter()
    columns, greedy = pool_of_patches(topo, cand, a.runs, a.trim, a.extend)
    for run, price, n_p, n_l in greedy[:6]:
        print(f"greedy run {run} at price {price}: {n_p} patches, {n_l} leftover")
    print(f"pool: {len(columns):,} patches ({time.perf_counter() - t0:.1f} s)")
    t0 = time.perf_counter()
    n_p, n_l, status = solve(columns, len(t), a.price, a.max_leftover, a.seconds)
    print(f"solver ({status}, {time.perf_counter() - t0:.1f} s): {n_p} patches, {n_l} leftover triangles")


if __name__ == "__main__":
    main()
