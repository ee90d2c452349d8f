#!/usr/bin/python3
"""QuadPatch benchmark: the paper's Table 1 on our meshes, plus the targets of issues 2, 3 and 5.

    /usr/bin/python3 benchmarks/bench.py [--meshes DIR] [--method paper|improved|both]
                                         [--big] [--cad] [--freecad-route all|none|NAME,...]
                                         [--only NAME,...] [--repeat N] [--json OUT]

Runs the core on every mesh file in DIR (default ../shared/meshes beside the
repository) plus the generated 68 x 69 torus of the paper (also shuffled and
with triangles flipped, which must change nothing), each job in its
own process so that peak memory is per mesh.  Every decomposition is checked
(true grids of input vertices, cells made of input triangle pairs, every
triangle exactly once) before its numbers are shown.  ``--big`` adds
generated 1,000,000 and 5,000,000-triangle sheets; ``--cad`` adds the
end-to-end conversion to STEP beside FreeCAD's own route (Mesh ->
Part.Shape.makeShapeFromMesh -> exportStep), which is slow (~290 s on the
bunny) and so by default runs only on meshes of at most 20,000 triangles.
Tables are printed as aligned text, then again as markdown.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)

from tables import Table, megabytes, percent, ratio, sci, seconds  # noqa: E402

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".amf", ".smf", ".bms", ".ast")
TORUS = {"kind": "torus", "m": 68, "n": 69}
BIG = (1_000_000, 5_000_000)
FREECAD_ROUTE_DEFAULT_MAX = 20_000      # triangles; the route takes minutes above this

# The paper's Table 1, for the meshes we have (its fandisk is a different, 23,964-triangle mesh).
PAPER = {"bunny": (69_451, 1_932, 0.8998), "torus 68x69": (9_384, 1, 1.0)}
# FreeCAD's route on the bunny as measured in issue 3, used when the route is not run here.
ISSUE3_FREECAD_BUNNY = {"seconds": 290.0, "step_bytes": 178e6, "faces": 69_451}


# --------------------------------------------------------------------------- what to run

def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--meshes", default=os.path.join(REPO, "..", "shared", "meshes"),
                    help="folder of mesh files (default: ../shared/meshes beside the repository)")
    ap.add_argument("--method", choices=("paper", "improved", "both"), default="both")
    ap.add_argument("--big", action="store_true", help="add generated 1,000,000 and 5,000,000-triangle meshes")
    ap.add_argument("--cad", action="store_true", help="add the end-to-end STEP conversion beside FreeCAD's route")
    ap.add_argument("--freecad-route", default=None, metavar="all|none|NAME,...",
                    help=f"meshes on which to run FreeCAD's own route with --cad "
                         f"(default: those of at most {FREECAD_ROUTE_DEFAULT_MAX:,} triangles)")
    ap.add_argument("--only", default=None, metavar="NAME,...", help="run only meshes whose name contains one of these")
    ap.add_argument("--repeat", type=int, default=1,
                    help="time each decomposition N times and keep the best (the big meshes run once)")
    ap.add_argument("--no-real", dest="real", action="store_false",
                    help="leave out the real meshes from CGAL's data (benchmarks/realmeshes.py)")
    ap.add_argument("--strips", action="store_true",
                    help="add the strips-and-scans table: both methods on doubling strips (benchmarks/strips.py)")
    ap.add_argument("--batch", action="store_true",
                    help="add batch throughput on 1 and 2 processes and a 2-worker Dask cluster (benchmarks/batch.py)")
    ap.add_argument("--no-reading", dest="reading", action="store_false",
                    help="leave out the reading tables (fandisk far from the origin, 1M-triangle read times)")
    ap.add_argument("--write-readme", action="store_true",
                    help="also put this run's tables into benchmarks/README.md (its 'Latest run' section)")
    ap.add_argument("--timeout", type=float, default=1800, help="seconds allowed per job (default 1800)")
    ap.add_argument("--json", default=None, metavar="OUT", help="also write every measurement to this JSON file")
    ap.add_argument("--tables-from", default=None, metavar="JSON",
                    help="print the tables of an earlier --json file instead of measuring again")
    ap.add_argument("--decompose", default=None, metavar="MODULE:FUNCTION",
                    help="benchmark another decompose function (e.g. a stand-in while the core is unfinished)")
    return ap.parse_args(argv)


def mesh_sources(args):
    """[(name, source)] in table order: files sorted by name, then the torus, then the big sheets."""
    out = []
    folder = os.path.abspath(args.meshes)
    if os.path.isdir(folder):
        for entry in sorted(os.listdir(folder)):
            if entry.lower().endswith(MESH_SUFFIXES):
                out.append((os.path.splitext(entry)[0], {"kind": "file", "path": os.path.join(folder, entry)}))
    else:
        print(f"bench: no mesh folder at {folder}; running generated meshes only", file=sys.stderr)
    if args.real:
        import realmeshes
        try:
            for name, path in realmeshes.real_meshes():
                out.append((name, {"kind": "file", "path": path}))
        except realmeshes.Unavailable as exc:
            print(f"bench: no real meshes: {exc}", file=sys.stderr)
    out.append(("torus 68x69", dict(TORUS)))
    # Same torus, vertices and triangles reordered and half the triangles flipped: must give the same row.
    out.append(("torus 68x69 shuffled", dict(TORUS, shuffle=1)))
    if args.big:
        for n in BIG:
            out.append((f"grid {n // 1_000_000}M", {"kind": "big", "triangles": n}))
    if args.only:
        wanted = [w.strip().lower() for w in args.only.split(",") if w.strip()]
        out = [(name, src) for name, src in out if any(w in name.lower() for w in wanted)]
    return out


def methods(args):
    return ["paper", "improved"] if args.method == "both" else [args.method]


def wants_freecad_route(args, name, triangles):
    choice = args.freecad_route
    if choice is None:
        return triangles is not None and triangles <= FREECAD_ROUTE_DEFAULT_MAX
    choice = choice.strip().lower()
    if choice == "all":
        return True
    if choice == "none":
        return False
    return any(w.strip() and w.strip() in name.lower() for w in choice.split(","))


def run_job(job, timeout):
    """Run one job in a fresh worker process and return its result dict."""
    with tempfile.TemporaryDirectory(prefix="qp-bench-") as folder:
        job_path = os.path.join(folder, "job.json")
        result_path = os.path.join(folder, "result.json")
        with open(job_path, "w") as fh:
            json.dump(job, fh)
        label = f"{job['kind']} {job['name']}" + (f" ({job['method']})" if job.get("method") else "")
        print(f"bench: {label} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, os.path.join(HERE, "worker.py"), job_path, result_path],
                                  stdout=sys.stderr, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"name": job["name"], "error": f"no result within {timeout:.0f} s"}
        if not os.path.exists(result_path):
            return {"name": job["name"], "error": f"worker died (exit status {proc.returncode})"}
        with open(result_path) as fh:
            result = json.load(fh)
        print(f"bench: {label} done in {time.perf_counter() - t0:.1f} s"
              + (f" -- {result['error']}" if "error" in result else ""), file=sys.stderr, flush=True)
        return result


# --------------------------------------------------------------------------- tables

def paper_reference(name, triangles):
    for key, (tris, patches, coverage) in PAPER.items():
        if key in name.lower() and tris == triangles:
            return f"{patches:,} / {percent(coverage)}"
    return ""


def shape_text(shape):
    return f"{shape[0]}×{shape[1]}" if shape and shape[0] else "–"


def stage_names(rows):
    """Stages in order of first appearance; a "total" stage is left out (the total column is measured here)."""
    names = []
    for r in rows:
        for k in r.get("stages", {}):
            if k not in names and k != "total":
                names.append(k)
    return names


def core_table(results, method):
    rows = [r for r in results if r.get("method") == method]
    stages = stage_names(rows)
    table = Table(f"Core decomposition, method={method} (Table 1 of the paper, extended)",
                  ["mesh", "triangles", "patches", "≥2 quads", "1×1", "coverage", "leftover", "CAD faces",
                   "largest"] + [f"{s} s" for s in stages] + ["total s", "peak MB", "valid", "paper: patches / coverage"],
                  note="CAD faces = patches + leftover non-degenerate triangles; largest = quad rows × columns; "
                       "peak MB = resident memory of the process running the decomposition (mesh included).")
    for r in rows:
        if "error" in r:
            table.add(r["name"], r.get("triangles"), *(["–"] * (len(table.header) - 3)), short(r["error"]))
            continue
        table.add(r["name"], r["triangles"], r["patches"], r["patches_ge2"], r["patches_1x1"], percent(r["coverage"]),
                  r["leftover"], r["cad_faces"], shape_text(r["largest"]),
                  *[seconds(r["stages"].get(s)) for s in stages],
                  seconds(r["seconds"]), megabytes(r["peak_mb"]), r["valid"],
                  paper_reference(r["name"], r["triangles"]))
    return table


def time_ratio(name, pair, interleaved):
    """improved / paper seconds: from the interleaved timing where there is one."""
    both = interleaved.get(name)
    if both:
        return both["seconds"]["improved"] / max(both["seconds"]["paper"], 1e-9)
    return pair["improved"]["seconds"] / max(pair["paper"]["seconds"], 1e-9)


def comparison_table(results, interleaved=None):
    interleaved = interleaved or {}
    by = {}
    for r in results:
        if "method" in r:
            by.setdefault(r["name"], {})[r["method"]] = r
    table = Table("Paper method vs improved method (same run)",
                  ["mesh", "triangles",
                   "paper patches", "paper ≥2q", "paper cov.", "paper leftover", "paper faces", "paper s",
                   "impr. patches", "impr. ≥2q", "impr. cov.", "impr. leftover", "impr. faces", "impr. s",
                   "faces impr./paper", "time impr./paper" + (" (by turns)" if interleaved else "")])
    for name, pair in by.items():
        p, i = pair.get("paper", {}), pair.get("improved", {})
        cells = [name, p.get("triangles", i.get("triangles"))]
        for r in (p, i):
            if not r or "error" in r:
                cells += [short(r.get("error", "–")) if r else "–"] + ["–"] * 5
            else:
                cells += [r["patches"], r["patches_ge2"], percent(r["coverage"]), r["leftover"], r["cad_faces"],
                          seconds(r["seconds"])]
        ok = p and i and "error" not in p and "error" not in i
        cells += [ratio(i["cad_faces"], p["cad_faces"], 2) if ok else "–",
                  f"{time_ratio(name, pair, interleaved):.2f}×" if ok else "–"]
        table.add(*cells)
    return table


def cad_table(cad, route):
    stages = stage_names(cad.values())
    table = Table("End to end: QuadPatch STEP vs FreeCAD's own route (Mesh -> makeShapeFromMesh(0.05) -> exportStep)",
                  ["mesh", "triangles"] + [f"QP {s} s" for s in stages] +
                  ["QP total s", "QP faces", "of which triangles", "shells", "free BRep edges", "free mesh edges",
                   "mesh boundary edges",
                   "closed", "valid",
                   "max gap", "QP STEP MB", "QP peak MB",
                   "FC read s", "FC shape s", "FC export s", "FC total s", "FC faces", "FC STEP MB", "FC peak MB",
                   "speed-up", "STEP size ratio"],
                  note="QP = freecad.quadpatch.cad.convert.run_convert (QP total = wall time of the call); "
                       "FC = FreeCAD's route, run in the same session on the same file "
                       "('not run' where skipped: see --freecad-route).")
    for name, q in cad.items():
        f = route.get(name)
        cells = [name, q.get("triangles")]
        if "error" in q:
            cells += ["–"] * len(stages) + [short(q["error"])] + ["–"] * 11
        else:
            cells += [seconds(q["stages"].get(s)) for s in stages]
            cells += [seconds(q["seconds"]), q.get("faces"), q.get("triangle_faces"), q.get("shells"),
                      q.get("free_edges"), q.get("free_mesh_edges"), q.get("mesh_boundary_edges", "?"),
                      q.get("closed"), q.get("valid"),
                      sci(q.get("max_gap")),
                      mb(q.get("step_bytes")), megabytes(q.get("peak_mb"))]
        if f is None:
            cells += ["not run"] + ["–"] * 6
        elif "error" in f:
            cells += [short(f["error"])] + ["–"] * 6
        else:
            st = f["stages"]
            cells += [seconds(st["read"]), seconds(st["makeShapeFromMesh"]), seconds(st["exportStep"]),
                      seconds(f["seconds"]), f["faces"], mb(f["step_bytes"]), megabytes(f["peak_mb"])]
        both = f and "error" not in f and "error" not in q
        cells += [ratio(f["seconds"], q["seconds"], 1) if both else "–",
                  ratio(q.get("step_bytes"), f["step_bytes"], 3) if both else "–"]
        table.add(*cells)
    return table


def short(error, width=70):
    """An error fits in a cell; the full text is in the --json file and on stderr."""
    return error if len(error) <= width else error[: width - 1] + "…"


def mb(nbytes):
    return "–" if nbytes is None else f"{nbytes / 1e6:.2f}"


# --------------------------------------------------------------------------- targets of the issues

def find(results, name_part, method=None, triangles=None):
    for r in results:
        if name_part in r["name"].lower() and "error" not in r and (method is None or r.get("method") == method) \
                and (triangles is None or r.get("triangles") == triangles):
            return r
    return None


def targets_table(results, cad, route, interleaved=None, reading=None):
    interleaved = interleaved or {}
    table = Table("Targets (issues 2, 3, 5, 14), measured in this run", ["issue", "target", "measured", "result"])

    def check(issue, target, measured, passed):
        table.add("#" + issue.replace(", ", ", #"), target, measured, "–" if passed is None else ("pass" if passed else "FAIL"))

    bunny = find(results, "bunny", "paper", 69_451)
    if bunny:
        check("2", "bunny decomposed in ≤ 0.5 s (paper method)", f"{seconds(bunny['seconds'])} s", bunny["seconds"] <= 0.5)
    for method in ("paper", "improved"):
        big = find(results, "grid 1m", method)
        if big:
            check("2", f"1,000,000 triangles in ≤ 10 s, ≤ 2 GB ({method})",
                  f"{seconds(big['seconds'])} s, {megabytes(big['peak_mb'])} MB",
                  big["seconds"] <= 10 and big["peak_mb"] <= 2048)
        torus = find(results, "torus", method)
        if torus:
            check("2", f"torus 68×69: one periodic patch, 100 % ({method})",
                  f"{torus['patches']} patch(es), {percent(torus['coverage'])}, {torus['periodic_patches']} periodic",
                  torus["patches"] == 1 and torus["coverage"] == 1.0 and torus["periodic_patches"] == 1)
    failed = [f"{r['name']} ({r['method']})" for r in results if "error" in r]
    check("2, 6", "every mesh decomposed without an error", ", ".join(failed) or "no errors", not failed)
    invalid = [f"{r['name']} ({r['method']})" for r in results if "error" not in r and not r.get("valid", True)]
    check("2", "every decomposition valid", ", ".join(invalid) or "all valid", not invalid)

    far = (reading or {}).get("far") or []
    for fmt in sorted({r["format"] for r in far}):
        rows = [r for r in far if r["format"] == fmt]
        at = {r["offset"]: (r["patches"], r["leftover"]) for r in rows}
        check("14", f"fandisk ({fmt}, every digit) at 1e6 and 1e9 from the origin: the decomposition at 0",
              ", ".join(f"{o:g}: {p}/{n}" for o, (p, n) in sorted(at.items())),
              len(set(at.values())) == 1 and all(r["vertex_error"] <= r["double_step"] for r in rows))

    bunny_i = find(results, "bunny", "improved", 69_451)
    if bunny_i:
        check("5", "bunny ≥ 95 % with ≤ 1,000 patches (improved)",
              f"{percent(bunny_i['coverage'])}, {bunny_i['patches']:,} patches",
              bunny_i["coverage"] >= 0.95 and bunny_i["patches"] <= 1000)
    fandisk = find(results, "fandisk", "improved")
    if fandisk:
        check("5", "fandisk ≥ 99 % with ≤ 150 patches (improved)",
              f"{percent(fandisk['coverage'])}, {fandisk['patches']:,} patches",
              fandisk["coverage"] >= 0.99 and fandisk["patches"] <= 150)
    pairs = {}
    for r in results:
        if "error" not in r and "method" in r:
            pairs.setdefault(r["name"], {})[r["method"]] = r
    pairs = {n: p for n, p in pairs.items() if len(p) == 2}
    if pairs:
        worse = [n for n, p in pairs.items() if p["improved"]["cad_faces"] > p["paper"]["cad_faces"]
                 or p["improved"]["coverage"] < p["paper"]["coverage"]]
        check("5", "no mesh with more CAD faces or lower coverage than the paper method",
              ", ".join(worse) or "none worse", not worse)
        # The same with the paper method's coverage counted as the paper counts it (without its 1x1
        # patches), the reading issue 5's own "2,250 patches of ≥ 2 quads at 93 %" uses: for the owner to compare.
        if all("coverage_ge2" in p["paper"] for p in pairs.values()):
            worse = [n for n, p in pairs.items() if p["improved"]["cad_faces"] > p["paper"]["cad_faces"]
                     or p["improved"]["coverage"] < p["paper"]["coverage_ge2"]]
            check("5", "the same, the paper method's coverage counted without its 1×1 patches (as the paper counts)",
                  ", ".join(worse) or "none worse", not worse)
        slow = max(pairs.items(), key=lambda kv: time_ratio(kv[0], kv[1], interleaved))
        factor = time_ratio(slow[0], slow[1], interleaved)
        how = ", timed by turns" if slow[0] in interleaved else ""
        check("5", "improved at most 2× the paper method's time", f"worst {factor:.2f}× ({slow[0]}{how})", factor <= 2)

    for name, q in cad.items():
        if "bunny" not in name.lower() or "error" in q:
            continue
        f = route.get(name)
        measured_here = f is not None and "error" not in f
        ref = f if measured_here else ISSUE3_FREECAD_BUNNY
        source = "this run" if measured_here else "issue 3's figures"
        # The route's time swings with the machine's load, so also compare with issue 3's quiet-machine figure.
        for label, base in ((source, ref), ("issue 3's 290 s", ISSUE3_FREECAD_BUNNY))[: 2 if measured_here else 1]:
            check("3", f"bunny end to end ≥ 50× faster than FreeCAD's route ({label})",
                  f"{seconds(q['seconds'])} s vs {seconds(base['seconds'])} s = {base['seconds'] / q['seconds']:.0f}×",
                  base["seconds"] / q["seconds"] >= 50)
        if q.get("step_bytes"):
            check("3", f"bunny STEP ≤ 1/10 of FreeCAD's ({source})",
                  f"{mb(q['step_bytes'])} MB vs {mb(ref['step_bytes'])} MB", q["step_bytes"] * 10 <= ref["step_bytes"])
        # The bunny is open (holes in its base): watertight means one valid shell, closed only if the mesh is.
        boundary = q.get("mesh_boundary_edges")
        mesh_closed = boundary == 0
        check("3", "bunny: one valid shell, closed iff the mesh is closed, free edges = the mesh's boundary",
              f"shells={q.get('shells')}, valid={q.get('valid')}, closed={q.get('closed')}, "
              f"free mesh edges {q.get('free_mesh_edges')}, mesh boundary edges {boundary} "
              f"(in {q.get('free_edges')} BRep edges)",
              None if q.get("valid") is None or boundary is None else
              bool(q.get("valid")) and q.get("shells") == 1 and bool(q.get("closed")) == mesh_closed
              and q.get("free_mesh_edges") == boundary)
    failed = [name for name, q in cad.items() if "error" in q]
    if cad:
        check("3", "every mesh converted to STEP without an error", ", ".join(failed) or "no errors", not failed)
    return table


# --------------------------------------------------------------------------- main

def main(argv=None):
    args = parse_args(argv)
    args.command_line = "bash tools/run bench " + " ".join(a for a in (sys.argv[1:] if argv is None else argv)
                                                        if a != "--write-readme")
    if args.tables_from:
        with open(args.tables_from) as fh:
            saved = json.load(fh)
        got_methods = {r["method"] for r in saved["core"] if "method" in r}
        args.method = "both" if len(got_methods) == 2 else (got_methods.pop() if got_methods else "paper")
        print_tables(args, saved["header"] + f" (tables re-printed from {os.path.basename(args.tables_from)})",
                     saved["core"], saved["cad"], saved["freecad_route"], saved.get("interleaved", {}),
                     saved.get("reading", {}), saved.get("extra", {}))
        return 0
    sources = mesh_sources(args)
    if not sources:
        print("bench: no mesh matches --only", file=sys.stderr)
        return 2
    started = time.time()
    results = []
    triangles_of = {}
    for name, source in sources:
        for method in methods(args):
            job = {"kind": "core", "name": name, "source": source, "method": method, "decompose": args.decompose,
                   "repeat": 1 if source["kind"] == "big" else args.repeat}
            r = run_job(job, args.timeout)
            r["method"] = method
            results.append(r)
            if "triangles" in r:
                triangles_of[name] = r["triangles"]
    # The time ratio of the two methods, from both timed by turns in one worker.
    interleaved = {}
    if args.method == "both":
        for name, source in sources:
            if source["kind"] != "big":
                interleaved[name] = run_job({"kind": "pair", "name": name, "source": source,
                                             "decompose": args.decompose, "repeat": max(args.repeat, 3)},
                                            args.timeout)
    cad, route = {}, {}
    if args.cad:
        for name, source in sources:
            if source.get("shuffle") is not None:
                continue        # the same surface again
            cad[name] = run_job({"kind": "cad", "name": name, "source": source, "method": methods(args)[-1]},
                                args.timeout)
            cad[name].setdefault("triangles", triangles_of.get(name))
            # big sheets: far beyond FreeCAD's route (hours); their rows give time and peak memory
            if source["kind"] != "big" and wants_freecad_route(args, name, triangles_of.get(name)):
                route[name] = run_job({"kind": "freecad", "name": name, "source": source}, args.timeout)

    reading = run_job({"kind": "reading", "name": "reading"}, args.timeout) if args.reading else {}
    extra = {}
    if args.strips:
        import strips
        extra["strips"] = strips.strip_rows(repeat=max(args.repeat, 3))
    if args.batch:
        import batch as batch_bench
        extra["batch"] = batch_bench.batch_throughput_rows(args.meshes)

    header = (f"QuadPatch benchmark, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(started))}, "
              f"{os.cpu_count()} cores, Python {sys.version.split()[0]}"
              + (f", decompose={args.decompose}" if args.decompose else "")
              + (f", best of {args.repeat}" if args.repeat > 1 else ""))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"header": header, "core": results, "cad": cad, "freecad_route": route,
                       "interleaved": interleaved, "reading": reading, "extra": extra}, fh, indent=1)
    print_tables(args, header, results, cad, route, interleaved, reading, extra)
    return 0


def extra_tables(extra, repeat):
    """The tables of the optional benchmark modules that ran (strips, batch)."""
    out = []
    if extra.get("strips"):
        import strips
        out.append(strips.table(extra["strips"], max(repeat, 3)))
    if extra.get("batch"):
        import batch as batch_bench
        out.append(batch_bench.throughput_table(extra["batch"]))
    return out


def print_tables(args, header, results, cad, route, interleaved=None, reading=None, extra=None):
    from reading import reading_tables
    interleaved = {n: r for n, r in (interleaved or {}).items() if "error" not in r}
    tables = [core_table(results, m) for m in methods(args)]
    if args.method == "both":
        tables.append(comparison_table(results, interleaved))
    if cad:
        tables.append(cad_table(cad, route))
    if reading:
        if "error" in reading:
            print(f"bench: the reading tables failed: {reading['error']}", file=sys.stderr)
        tables.extend(reading_tables(reading))
    tables.extend(extra_tables(extra or {}, args.repeat))
    tables.append(targets_table(results, cad, route, interleaved, reading))
    print(header)
    print()
    for t in tables:
        print(t.text())
        print()
    print("---- markdown ----")
    print()
    markdown = header + "\n\n" + "\n\n".join(t.markdown() for t in tables) + "\n"
    print(markdown)
    if getattr(args, "write_readme", False):
        write_latest_run(markdown, args.command_line)


#: The section of benchmarks/README.md that --write-readme replaces (to the end of the file).
LATEST_RUN = "## Latest run"


def write_latest_run(markdown, command_line, path=os.path.join(HERE, "README.md")):
    """Replace the 'Latest run' section of benchmarks/README.md with this run's tables.

    Why: the figures in that file are always the last full run's, with the
    command that made them, never hand-copied (and never stale beside it).
    """
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    head = text.split(LATEST_RUN)[0].rstrip() + "\n\n" if LATEST_RUN in text else text.rstrip() + "\n\n"
    body = f"{LATEST_RUN}\n\n`{command_line}` ({os.cpu_count()} cores).\n\n{markdown}"
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(head + body)
    os.replace(tmp, path)
    print(f"bench: wrote the tables into {path}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
