"""One measurement in a fresh process: ``python3 worker.py JOB.json RESULT.json``.

bench.py starts one of these per mesh and job so that peak memory is that
job's alone (a long-lived process only ever reports its all-time high).
Kinds of job: "core" (decompose, then check the result), "cad" (QuadPatch's
end-to-end conversion) and "freecad" (FreeCAD's own mesh -> STEP route).
Any failure is written to the result as "error" instead of a traceback, so
one bad mesh never costs the whole table.
"""
import importlib
import importlib.util
import json
import os
import resource
import sys
import tempfile
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
for path in (REPO, os.path.join(REPO, "tests")):
    if path not in sys.path:
        sys.path.insert(0, path)

import numpy as np  # noqa: E402

import meshgen  # noqa: E402


# --------------------------------------------------------------------------- memory

def reset_peak():
    """Restart the kernel's peak-RSS counter (Linux); False where that is impossible."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _status_mb(field):
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def rss_mb():
    return _status_mb("VmRSS")


def peak_mb():
    """Peak resident memory since the last reset_peak() (else since the process started)."""
    hwm = _status_mb("VmHWM")
    if hwm is not None:
        return hwm
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# --------------------------------------------------------------------------- meshes

def load_mesh(source):
    """(vertices, triangles) of a mesh source dict made by bench.py."""
    kind = source["kind"]
    if kind == "file":
        path = source["path"]
        if path.lower().endswith(".obj"):
            return meshgen.read_obj(path)
        from freecad.quadpatch.meshio import read_mesh  # other formats need FreeCAD's reader
        return read_mesh(path)
    if kind == "torus":
        v, t = meshgen.torus(source["m"], source["n"], diagonals=source.get("diagonals", "random"))
        if source.get("shuffle") is not None:
            v, t = meshgen.shuffle(v, t, seed=source["shuffle"])
        return v, t
    if kind == "big":
        return meshgen.big_grid(source["triangles"])
    raise ValueError(f"unknown mesh source {kind!r}")


def mesh_file(source, folder):
    """A file FreeCAD can read holding the mesh (generated meshes are written as OBJ)."""
    if source["kind"] == "file":
        return source["path"]
    v, t = load_mesh(source)
    path = os.path.join(folder, "mesh.obj")
    meshgen.write_obj(path, v, t)
    return path


# --------------------------------------------------------------------------- checking a decomposition

def check_decomposition(dec, vertices, triangles):
    """Problems found in a Decomposition (empty list = valid).

    The benchmark refuses to report numbers for wrong output, so this checks
    what the core promises: each patch a grid of input vertices (coincident
    copies count as one) with no vertex twice except a periodic wrap, every
    cell two input triangles sharing that cell's diagonal, no triangle in two
    patches, and covered + leftover = all triangles exactly once.
    """
    problems = []
    m = len(triangles)
    tri = np.asarray(triangles)
    _, rep = np.unique(np.asarray(vertices), axis=0, return_inverse=True)
    rep = rep.reshape(-1)
    use = np.zeros(m, dtype=np.int64)
    for number, patch in enumerate(dec.patches):
        grid = np.asarray(patch.grid)
        cells = np.asarray(patch.triangles, dtype=np.int64)
        where = f"patch {number}"
        if grid.ndim != 2 or min(grid.shape) < 2:
            problems.append(f"{where}: grid shape {grid.shape}")
            continue
        rows, cols = grid.shape[0] - 1, grid.shape[1] - 1
        if len(cells) != 2 * rows * cols:
            problems.append(f"{where}: {len(cells)} triangles for {rows}x{cols} cells")
            continue
        if grid.min() < 0 or grid.max() >= len(vertices) or cells.min() < 0 or cells.max() >= m:
            problems.append(f"{where}: index out of range")
            continue
        np.add.at(use, cells, 1)
        g = rep[grid]
        inner = g
        for axis, periodic in enumerate(patch.periodic):
            if periodic:
                first, last = np.take(g, 0, axis=axis), np.take(g, -1, axis=axis)
                if not (first == last).all():
                    problems.append(f"{where}: periodic axis {axis} does not repeat its first line")
                inner = np.take(inner, range(inner.shape[axis] - 1), axis=axis)
        if len(np.unique(inner)) != inner.size:
            problems.append(f"{where}: a vertex appears twice in the grid")
        corners = np.stack([g[:-1, :-1], g[:-1, 1:], g[1:, 1:], g[1:, :-1]], axis=-1).reshape(-1, 4)
        pair = rep[tri[cells]].reshape(-1, 2, 3)
        present = pair[:, :, :, None] == corners[:, None, None, :]          # (cells, 2, 3, 4)
        if not present.any(axis=3).all():
            problems.append(f"{where}: a cell's triangle is not on that cell's corners")
            continue
        held = present.any(axis=2)                                          # (cells, 2, 4)
        if not (held.sum(axis=2) == 3).all():
            problems.append(f"{where}: a cell's triangle is degenerate")
            continue
        missing = np.argmin(held, axis=2)                                   # the corner each triangle lacks
        if not ((missing[:, 0] - missing[:, 1]) % 4 == 2).all():
            problems.append(f"{where}: a cell's two triangles do not share its diagonal")
    leftover = np.asarray(dec.leftover_triangles, dtype=np.int64)
    np.add.at(use, leftover, 1)
    if (use > 1).any():
        problems.append(f"{int((use > 1).sum())} triangles are used twice")
    if (use == 0).any():
        problems.append(f"{int((use == 0).sum())} triangles are neither covered nor left over")
    return problems[:5]


def summarise(dec, vertices, triangles):
    """The Table 1 numbers, computed from the patches themselves (stats are cross-checked, not trusted)."""
    m = len(triangles)
    quads = [p.quads for p in dec.patches]
    covered = 2 * sum(quads)
    degenerate = set(np.asarray(dec.degenerate_triangles).tolist())
    leftover = np.asarray(dec.leftover_triangles).tolist()
    largest = max(dec.patches, key=lambda p: p.quads, default=None)
    row = {
        "triangles": m,
        "vertices": len(vertices),
        "patches": len(quads),
        "patches_ge2": sum(1 for q in quads if q >= 2),
        "patches_1x1": sum(1 for q in quads if q == 1),
        "periodic_patches": sum(1 for p in dec.patches if any(p.periodic)),
        "coverage": covered / m if m else 0.0,
        # as the paper counts (its conclusion: single-quad patches are not part of the decomposition)
        "coverage_ge2": (covered - 2 * sum(1 for q in quads if q == 1)) / m if m else 0.0,
        "leftover": len(leftover),
        "degenerate": len(degenerate),
        "cad_faces": len(quads) + sum(1 for k in leftover if k not in degenerate),
        "largest": list(largest.shape) if largest is not None else [0, 0],
        "stages": {k: float(v) for k, v in dict(dec.stats.get("seconds", {})).items()},
    }
    return row


def stats_disagreements(dec, row):
    """Where dec.stats (what the CLI and JSON report show) disagrees with the patches themselves."""
    out = []
    for key in ("patches", "coverage", "cad_faces"):
        theirs = dec.stats.get(key)
        if theirs is not None and abs(float(theirs) - row[key]) > 1e-9:
            out.append(f"stats[{key!r}]={theirs} but the patches give {row[key]}")
    return out


# --------------------------------------------------------------------------- jobs

def resolve_decompose(spec):
    """The decompose function: the core's, or MODULE:FUNCTION / FILE.py:FUNCTION to benchmark a stand-in."""
    if not spec:
        from freecad.quadpatch.core import decompose
        return decompose
    target, _, name = spec.rpartition(":")
    if target.endswith(".py"):
        module_spec = importlib.util.spec_from_file_location("bench_decompose", target)
        module = importlib.util.module_from_spec(module_spec)
        module_spec.loader.exec_module(module)
    else:
        module = importlib.import_module(target)
    return getattr(module, name)


def run_core(job, row):
    t0 = time.perf_counter()
    v, t = load_mesh(job["source"])
    load_s = time.perf_counter() - t0
    row["triangles"] = len(t)
    decompose = resolve_decompose(job.get("decompose"))
    base = rss_mb()
    exact_peak = reset_peak()
    best = None
    for _ in range(max(1, job.get("repeat", 1))):
        t0 = time.perf_counter()
        dec = decompose(v, t, method=job["method"])
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, dec)
        peak = peak_mb()
    wall, dec = best
    row.update(summarise(dec, v, t))
    row.update(seconds=wall, load_seconds=load_s, peak_mb=peak, base_mb=base, peak_exact=exact_peak)
    row["problems"] = check_decomposition(dec, v, t) + stats_disagreements(dec, row)
    row["valid"] = not row["problems"]
    return row


def run_freecad_route(job, row):
    """FreeCAD's own route: one planar face per triangle, sewn by makeShapeFromMesh, then STEP."""
    from freecad.quadpatch import fcenv
    fcenv.load_freecad()
    Mesh = fcenv.load_mesh()
    Part = fcenv.load_part()
    with tempfile.TemporaryDirectory(prefix="qp-bench-") as folder:
        path = mesh_file(job["source"], folder)
        out = os.path.join(folder, "freecad.step")
        reset_peak()
        stages = {}
        t0 = time.perf_counter()
        mesh = Mesh.Mesh(path)
        stages["read"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        shape = Part.Shape()
        shape.makeShapeFromMesh(mesh.Topology, job.get("tolerance", 0.05))
        stages["makeShapeFromMesh"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        shape.exportStep(out)
        stages["exportStep"] = time.perf_counter() - t0
        row.update(triangles=int(mesh.CountFacets), faces=len(shape.Faces), step_bytes=os.path.getsize(out),
                   stages=stages, seconds=sum(stages.values()), peak_mb=peak_mb())
        return row


def run_cad(job, row):
    """QuadPatch end to end through freecad.quadpatch.cad.convert.run_convert."""
    from freecad.quadpatch.cad import convert
    from freecad.quadpatch.core import Params
    with tempfile.TemporaryDirectory(prefix="qp-bench-") as folder:
        path = mesh_file(job["source"], folder)
        out = os.path.join(folder, "quadpatch.step")
        reset_peak()
        t0 = time.perf_counter()
        report = convert.run_convert(path, out, params=Params(method=job["method"]))
        wall = time.perf_counter() - t0
        report = dict(report or {})
        row.update(seconds=wall, step_bytes=os.path.getsize(out) if os.path.exists(out) else None,
                   peak_mb=peak_mb(),
                   report={k: v for k, v in report.items() if isinstance(v, (bool, int, float, str, type(None)))})
        row.update(cad_fields(report))
        row["mesh_boundary_edges"] = mesh_boundary_edges(path)
        return row


def mesh_boundary_edges(path):
    """Edges of the input mesh used by exactly one triangle (points at equal positions joined), counted
    independently of QuadPatch's report, to check that the shell's free edges are the mesh's boundary."""
    import numpy as np
    from freecad.quadpatch.meshio import read_mesh
    v, t = read_mesh(path)
    _, ident = np.unique(np.asarray(v), axis=0, return_inverse=True)
    t = np.asarray(ident).ravel()[np.asarray(t)]
    t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])]
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return int(np.count_nonzero(counts == 1))


def cad_fields(report):
    """The numbers the CAD table shows, as run_convert's report names them."""
    stages = report.get("seconds")
    row = {k: report.get(k) for k in ("faces", "patches", "triangle_faces", "shells", "free_edges", "free_mesh_edges",
                                      "closed", "valid", "max_vertex_distance", "max_gap")}
    row["stages"] = {k: float(v) for k, v in stages.items()} if isinstance(stages, dict) else {}
    return row


PAIR_SECONDS = 2.0     # per method, for the by-turns timing (see run_pair)
PAIR_MAX_RUNS = 40


def run_pair(job, row):
    """Both methods timed by turns in one process, best of the turns for each:
    a load that comes and goes then slows both alike, which two separate
    workers, minutes apart, do not share (their ratio swung 1.3x-2.3x on the
    cow on one busy afternoon)."""
    v, t = load_mesh(job["source"])
    row["triangles"] = len(t)
    decompose = resolve_decompose(job.get("decompose"))
    methods = ("paper", "improved")
    best = dict.fromkeys(methods, float("inf"))
    for m in methods:              # warm-up: first-call costs (imports, caches) count for neither
        decompose(v, t, method=m)
    # At least `repeat` turns, and on small meshes more, up to PAIR_SECONDS of
    # each method: a cow pair takes 0.1 s, and on a busy afternoon three turns
    # read 2.04x where two seconds of turns read 1.84-1.85x.
    runs, spent = 0, 0.0
    while runs < max(1, job.get("repeat", 1)) or (spent < PAIR_SECONDS and runs < PAIR_MAX_RUNS):
        for m in methods:
            t0 = time.perf_counter()
            decompose(v, t, method=m)
            took = time.perf_counter() - t0
            best[m] = min(best[m], took)
            spent += took / len(methods)
        runs += 1
    row.update(seconds=best, repeat=runs)
    return row


def run_reading_job(job, row):
    from reading import run_reading
    run_reading(job, row)


JOBS = {"core": run_core, "pair": run_pair, "freecad": run_freecad_route, "cad": run_cad,
        "reading": run_reading_job}


def main(job_path, result_path):
    with open(job_path) as fh:
        job = json.load(fh)
    result = {}     # filled as the job goes, so a failure still reports what was known (e.g. triangles)
    try:
        JOBS[job["kind"]](job, result)
    except Exception as exc:  # reported in the table; the traceback goes to stderr for whoever debugs it
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        result["error"] = f"{type(exc).__name__}: {message}"[:300]
        traceback.print_exc(file=sys.stderr)
    result["name"] = job["name"]
    with open(result_path, "w") as fh:
        json.dump(result, fh)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
