#!/usr/bin/python3
"""Scaling of the two methods on long strips and on noisy scan-like meshes.

    /usr/bin/python3 benchmarks/strips.py [--repeat N] [--strips N,...] [--scans N,...] [--no-irregular]

A 1 x N strip of quads (``tests/meshgen.py: grid(1, N)``, random diagonals)
is the mesh where a method whose cost grows with a patch's length, not with
its number of cells, shows at once: the whole strip is one patch, grown one
cell at a time.  A scan is the opposite: many small patches and the narrow
zones between them.  Two kinds of scan are timed:

* *grid scan*: ``big_grid`` with every vertex moved by uniform noise of 0.3
  (numpy only; a scanner's range grid);
* *irregular scan*: the Delaunay triangulation of random points on a waved
  height field with normal noise (needs scipy; left out without it), whose
  vertex valences vary like a real scan's.

Both methods run in this process by turns, best of ``repeat`` each (after
one untimed run of each on a small strip, so that imports are not timed).
Times are the process's CPU seconds (``time.process_time``): the work is
single-threaded, so on a quiet machine they equal the wall time, and on a
shared one other jobs do not inflate them.  :func:`strip_rows` returns the rows; :func:`main` prints them as a
Markdown table.  *doubling* is the improved method's time over its time on
the strip of half the length (2.0 = linear).
"""
import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
for _path in (REPO, os.path.join(REPO, "tests"), HERE):
    if _path not in sys.path:
        sys.path.insert(0, _path)

import numpy as np  # noqa: E402

from meshgen import big_grid, grid, perturb  # noqa: E402
from tables import Table  # noqa: E402

# Quads along the strips, each twice the one before.
STRIP_QUADS = (25_000, 50_000, 100_000, 200_000, 400_000)
# Triangles of the scan-like meshes.
SCAN_TRIANGLES = (100_000, 1_000_000)
# Vertex noise of the grid scans, in edge lengths.
GRID_SCAN_NOISE = 0.3


def irregular_scan(n_triangles, seed=0):
    """(vertices (N, 3), triangles (M, 3)) of about n_triangles: Delaunay
    triangles of random points on a waved height field with normal noise,
    or None without scipy."""
    try:
        from scipy.spatial import Delaunay
    except ImportError:
        return None
    rng = np.random.default_rng(seed)
    points = n_triangles // 2
    side = np.sqrt(points)
    xy = rng.random((points, 2)) * side
    z = 0.05 * side * np.sin(6 * xy[:, 0] / side) * np.cos(5 * xy[:, 1] / side) + rng.normal(0.0, 0.05, points)
    return np.column_stack([xy, z]), Delaunay(xy).simplices.astype(np.int64)


def meshes(strips=STRIP_QUADS, scans=SCAN_TRIANGLES, irregular=True):
    """(name, kind, make) per mesh: kind "strip" or "scan"; make() gives (vertices, triangles) or None."""
    out = [(f"strip 1x{n:,}", "strip", lambda n=n: grid(1, n)) for n in strips]
    for n in scans:
        def grid_scan(n=n):
            v, t = big_grid(n)
            return perturb(v, GRID_SCAN_NOISE, seed=1), t
        out.append((f"grid scan {n:,}", "scan", grid_scan))
        if irregular:
            out.append((f"irregular scan {n:,}", "scan", lambda n=n: irregular_scan(n)))
    return out


def best_times(decompose, vertices, triangles, repeat):
    """{method: least CPU seconds of repeat decompose() calls}, the methods by turns."""
    best = {"paper": float("inf"), "improved": float("inf")}
    for _ in range(repeat):
        for method in best:
            start = time.process_time()
            decompose(vertices, triangles, method=method)
            best[method] = min(best[method], time.process_time() - start)
    return best


def strip_rows(strips=STRIP_QUADS, scans=SCAN_TRIANGLES, repeat=3, irregular=True, decompose=None):
    """Rows (dicts) of mesh, triangles, paper s, improved s, ratio (improved /
    paper) and doubling (improved s / improved s on the strip of half the
    length, None where there is none) for every mesh of :func:`meshes`."""
    if decompose is None:
        from freecad.quadpatch.core.pipeline import decompose
    warm = grid(1, 100)
    best_times(decompose, *warm, 1)
    rows, previous = [], {}
    for name, kind, make in meshes(strips, scans, irregular):
        made = make()
        if made is None:
            continue
        v, t = made
        best = best_times(decompose, v, t, repeat)
        half = previous.get(len(t) // 2) if kind == "strip" else None
        rows.append({"mesh": name, "triangles": int(len(t)), "paper_s": best["paper"],
                     "improved_s": best["improved"], "ratio": best["improved"] / best["paper"],
                     "doubling": None if half is None else best["improved"] / half})
        if kind == "strip":
            previous[len(t)] = best["improved"]
    return rows


def table(rows, repeat):
    """The rows as a :class:`tables.Table`."""
    out = Table(f"Strips and scans: paper vs improved, CPU s, best of {repeat} by turns in one process",
                ["mesh", "triangles", "paper s", "improved s", "improved / paper", "doubling"],
                note="doubling = improved s / improved s on the strip of half the length (2.00 = linear).")
    for r in rows:
        out.add(r["mesh"], f"{r['triangles']:,}", f"{r['paper_s']:.3f}", f"{r['improved_s']:.3f}",
                f"{r['ratio']:.2f}×", "–" if r["doubling"] is None else f"{r['doubling']:.2f}")
    return out


def _counts(text):
    return tuple(int(x.replace("_", "").replace(",", "")) for x in text.split(",") if x.strip())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--strips", type=_counts, default=STRIP_QUADS, help="quads along each strip")
    ap.add_argument("--scans", type=_counts, default=SCAN_TRIANGLES, help="triangles of each scan")
    ap.add_argument("--no-irregular", action="store_true", help="leave out the Delaunay scans (scipy)")
    args = ap.parse_args(argv)
    rows = strip_rows(args.strips, args.scans, args.repeat, not args.no_irregular)
    print(table(rows, args.repeat).markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
