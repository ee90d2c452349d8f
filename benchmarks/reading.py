"""Benchmark tables for reading files: far from the origin, and reading speed.

Run by bench.py (``--reading``, on by default) in a worker of its own:

- *Far from the origin*: tests/data/fandisk.obj written with every digit
  (repr) as OBJ and ASCII STL, moved by 0, 1e6 and 1e9, read by QuadPatch's
  reader and decomposed.  The decomposition must be the one at the origin.
- *Reading speed*: a generated 1,000,000-triangle mesh as binary STL and as
  OBJ, read by QuadPatch's reader and by FreeCAD's Mesh module.
"""
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, REPO)
sys.path.insert(0, os.path.join(REPO, "tests"))

OFFSETS = (0.0, 1e6, 1e9)
SPEED_TRIANGLES = 1_000_000


def _write(folder, kind, vertices, triangles, offset):
    """The mesh moved by ``offset`` along every axis, as an OBJ or ASCII STL file with every digit."""
    import meshgen
    path = os.path.join(folder, f"fandisk-{offset:g}.{kind}")
    moved = np.asarray(vertices, dtype=np.float64) + offset
    if kind == "obj":
        meshgen.write_obj(path, moved, triangles)
    else:
        with open(path, "wb") as f:
            f.write(meshgen.stl_ascii(moved, triangles))
    return path


def far_from_origin_rows():
    """[{format, offset, patches, leftover, degenerate, vertex_error}] for fandisk at each offset.

    vertex_error: the largest distance of a read vertex from the file's own
    value (offset removed), relative to the part's bounding-box diagonal;
    double_step: two float64 steps at that magnitude, on the same scale (the
    closest any reader can hold the file's digits).
    """
    import meshgen
    from freecad.quadpatch.core import decompose
    from freecad.quadpatch.meshio import read_mesh
    V, T = meshgen.fandisk()
    V = np.asarray(V, dtype=np.float64)
    diag = float(np.linalg.norm(V.max(0) - V.min(0)))
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for kind in ("obj", "stl"):
            for offset in OFFSETS:
                vertices, triangles = read_mesh(_write(folder, kind, V, T, offset))
                dec = decompose(vertices, triangles)
                s = dec.stats
                # the reader may renumber (STL numbers vertices by first use): compare corner by corner
                err = np.abs(vertices[triangles] - offset - V[np.asarray(T)]).max() / diag
                # what double precision can hold at that magnitude (the file's digits and our subtraction)
                ulp = 2 * np.spacing(offset + np.abs(V).max()) / diag
                rows.append({"format": kind, "offset": offset, "patches": s["patches"],
                             "leftover": s["leftover_triangles"], "degenerate": s["degenerate_triangles"],
                             "vertex_error": float(err), "double_step": float(ulp)})
    return rows


def _timed(read, path):
    t0 = time.perf_counter()
    n = read(path)
    return time.perf_counter() - t0, n


def reading_speed_rows():
    """[{format, triangles, ours_s, freecad_s, freecad_triangles}] for a generated 1M-triangle sheet."""
    import meshgen
    from freecad.quadpatch.fcenv import load_mesh
    from freecad.quadpatch.meshio import read_mesh
    V, T = meshgen.big_grid(SPEED_TRIANGLES)
    Mesh = load_mesh()

    def ours(path):
        return len(read_mesh(path)[1])

    def freecad(path):
        m = Mesh.Mesh()
        m.read(path)
        return m.CountFacets

    rows = []
    with tempfile.TemporaryDirectory() as folder:
        stl = os.path.join(folder, "sheet.stl")
        with open(stl, "wb") as f:
            f.write(meshgen.stl_binary(V, T))
        obj = os.path.join(folder, "sheet.obj")
        meshgen.write_obj(obj, V, T)
        for fmt, path in (("binary STL", stl), ("OBJ", obj)):
            ours_s, n = _timed(ours, path)
            fc_s, fc_n = _timed(freecad, path)
            rows.append({"format": fmt, "triangles": n, "bytes": os.path.getsize(path),
                         "ours_s": ours_s, "freecad_s": fc_s, "freecad_triangles": fc_n})
    return rows


def run_reading(job, row):
    """Worker entry: both tables' rows into ``row``."""
    row["far"] = far_from_origin_rows()
    row["speed"] = reading_speed_rows()


def reading_tables(result):
    """The two Tables of a reading job's result."""
    from tables import Table, seconds
    far = Table("Far from the origin: fandisk with every digit, moved (QuadPatch's reader)",
                ["format", "offset", "patches", "leftover", "degenerate", "vertex error / diagonal",
                 "2 float64 steps / diagonal"],
                note="The same patches and leftover at every offset is the target; the vertex error is the "
                     "largest distance of a read vertex from the file's value, offset removed.")
    for r in result.get("far", []):
        far.add(r["format"], f"{r['offset']:g}", r["patches"], r["leftover"], r["degenerate"],
                f"{r['vertex_error']:.1e}", f"{r['double_step']:.1e}")
    speed = Table("Reading a 1,000,000-triangle mesh",
                  ["format", "MB", "triangles", "QuadPatch s", "FreeCAD Mesh s", "FreeCAD triangles"])
    for r in result.get("speed", []):
        speed.add(r["format"], f"{r['bytes'] / 1e6:.1f}", r["triangles"], seconds(r["ours_s"]),
                  seconds(r["freecad_s"]), r["freecad_triangles"])
    return [far, speed]
