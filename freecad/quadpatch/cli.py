"""Command line: ``python3 -m freecad.quadpatch decompose|convert ...``.

Runs from a plain clone with Debian's python3 (FreeCAD's library is found by
:mod:`freecad.quadpatch.fcenv`) or inside ``freecadcmd``.  Bad input gives one
line on stderr and exit status 2; no traceback reaches the user, and no
partial output file is left behind.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

from .atomic import write_text_atomic
from .core.model import METHODS, MeshError, Params, without_timings

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


def _angle(text):
    """Radians, or an expression like 'pi/2' or '150deg'."""
    t = text.strip().lower()
    try:
        if t.endswith("deg"):
            return math.radians(float(t[:-3]))
        expr = t.replace("pi", repr(math.pi))
        if set(expr) <= set("0123456789.+-*/() e"):
            return float(eval(expr, {"__builtins__": {}}, {}))  # noqa: S307 - digits and operators only
        return float(t)
    except Exception:
        raise argparse.ArgumentTypeError(f"not an angle: {text!r} (radians, 'pi/2' or '150deg')") from None


def _add_core_options(p):
    d = Params()
    p.add_argument("--q-max", type=_angle, default=d.q_max, metavar="RAD",
                   help="largest quad quality Q allowed (radians; default pi/2)")
    p.add_argument("--phi-min", type=_angle, default=d.phi_min, metavar="RAD",
                   help="smallest dihedral angle inside a quad (radians; default 5pi/6)")
    p.add_argument("--method", choices=METHODS, default=d.method,
                   help=f"decomposition method (default {d.method})")
    p.add_argument("--min-polygon-quads", type=int, default=d.min_polygon_quads, metavar="N",
                   help="drop rectilinear polygons of fewer quads (default 2, as the paper)")
    p.add_argument("--min-patch-quads", type=int, default=d.min_patch_quads, metavar="N",
                   help="dissolve patches of fewer quads into triangles (default 1: keep all)")
    p.add_argument("--leftover-price", type=float, default=d.leftover_price, metavar="P",
                   help="improved method: cost of a leftover triangle in patches (default 0.4: fewest patches; "
                        "1: fewest CAD faces)")
    p.add_argument("--phi-floor", type=_angle, default=d.phi_floor, metavar="RAD",
                   help="improved method: dihedral angle down to which isolated (noise) folds are allowed "
                        "(default 2pi/3; set to phi-min to turn off)")
    p.add_argument("--no-periodic", action="store_true", help="never make closed (tube/torus) patches")
    p.add_argument("--timings", action="store_true",
                   help="put seconds per stage into the JSON report too (without it, the same input always "
                        "gives a byte-identical report)")


def _params(args) -> Params:
    return Params(q_max=args.q_max, phi_min=args.phi_min, method=args.method,
                  min_polygon_quads=args.min_polygon_quads, min_patch_quads=args.min_patch_quads,
                  leftover_price=args.leftover_price, phi_floor=args.phi_floor, periodic=not args.no_periodic)


def parser():
    p = argparse.ArgumentParser(prog="python3 -m freecad.quadpatch",
                                description="Triangle mesh -> quadrangulated patches -> B-spline CAD surfaces.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    d = sub.add_parser("decompose", help="decompose a mesh into patches and write a JSON report")
    d.add_argument("mesh", help="mesh file (any format FreeCAD's Mesh module reads: STL, OBJ, PLY, OFF, ...)")
    d.add_argument("--json", metavar="OUT.json", help="write the report here")
    _add_core_options(d)
    c = sub.add_parser("convert", help="convert a mesh to B-spline faces and write STEP (and IGES, JSON, PNG)")
    c.add_argument("mesh", help="mesh file")
    c.add_argument("-o", "--output", required=True, metavar="OUT.step", help="STEP file to write")
    c.add_argument("--iges", metavar="OUT.igs", help="also write IGES")
    c.add_argument("--json", metavar="REPORT.json", help="write the report as JSON")
    c.add_argument("--png", metavar="PICTURE.png", help="draw the decomposition")
    c.add_argument("--degree", type=int, choices=(1, 3), default=3, help="surface degree (default 3)")
    c.add_argument("--no-triangles", action="store_true", help="leave the leftover triangles out")
    _add_core_options(c)
    return p


def _progress(stage, fraction):
    """One stderr line per stage event: 0 = starting, else done up to fraction."""
    if fraction <= 0:
        print(f"quadpatch: {stage} ...", file=sys.stderr, flush=True)
    else:
        print(f"quadpatch: {stage} done ({fraction:.0%})", file=sys.stderr, flush=True)


def _check_output_path(path, what):
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise MeshError(f"{what} {path}: folder {folder} does not exist")
    if os.path.isdir(path):
        raise MeshError(f"{what} {path}: is a folder")


def cmd_decompose(args):
    from .core import decompose
    from .meshio import read_mesh
    if args.json:
        _check_output_path(args.json, "--json")
    params = _params(args)
    t0 = time.perf_counter()
    _progress("read", 0.0)
    vertices, triangles = read_mesh(args.mesh)
    dec = decompose(vertices, triangles, params, progress=_progress)
    report = dec.to_dict()
    report["source"] = os.path.abspath(args.mesh)
    if args.json:
        if not args.timings:
            report = without_timings(report)
        write_text_atomic(args.json, json.dumps(report, separators=(",", ":"), sort_keys=True))
    s = dec.stats
    print(f"{os.path.basename(args.mesh)}: {s['triangles']} triangles -> {s['patches']} patches "
          f"({s['patches_ge2_quads']} of >= 2 quads), coverage {100 * s['coverage']:.2f} %, "
          f"{s['leftover_triangles']} triangles left over, largest patch {s['largest_patch'][0]}x{s['largest_patch'][1]}, "
          f"{s['seconds_total']:.2f} s (+ {time.perf_counter() - t0 - s['seconds_total']:.2f} s reading)")
    return 0


def cmd_convert(args):
    from .cad.convert import run_convert
    for path, what in ((args.output, "-o"), (args.iges, "--iges"), (args.json, "--json"), (args.png, "--png")):
        if path:
            _check_output_path(path, what)
    report = run_convert(args.mesh, args.output, iges_path=args.iges, json_path=args.json, png_path=args.png,
                         params=_params(args), degree=args.degree, keep_triangles=not args.no_triangles,
                         progress=_progress, timings=args.timings)
    for w in report.get("warnings", []):
        print(f"quadpatch: warning: {w}", file=sys.stderr)
    print(summary_line(args.mesh, report))
    return 0


def summary_line(mesh, r):
    """The report's headline numbers on one line (what the README's main command shows)."""
    def g(k, default="?"):
        v = r.get(k, default)
        return default if v is None else v

    def num(k):
        v = r.get(k)
        return f"{v:.2g}" if isinstance(v, float) else "?"
    cov = g("coverage", None)
    cov = f"{100 * cov:.2f} %" if isinstance(cov, float) else "?"
    line = (f"{os.path.basename(mesh)}: {g('triangles')} triangles -> {g('patches')} patches, coverage {cov}; "
            f"{g('faces')} faces ({g('triangle_faces')} triangles), {g('shells')} shell(s), "
            f"closed={g('closed')}, valid={g('valid')}, free edges {g('free_edges')}; "
            f"max vertex distance {num('max_vertex_distance')}, max gap {num('max_gap')} "
            f"(bounding-box diagonal {num('bbox_diagonal')})")
    if isinstance(r.get("volume_error"), float):
        line += f"; volume within {100 * r['volume_error']:.2f} % of the mesh's"
    if isinstance(r.get("step_bytes"), int):
        line += f"; STEP {r['step_bytes'] / 1e6:.1f} MB"
    return line + f"; {g('seconds_total')} s"


def main(argv=None):
    p = parser()
    args = p.parse_args(argv)
    if not args.command:
        p.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    try:
        if args.command == "decompose":
            return cmd_decompose(args)
        return cmd_convert(args)
    except MeshError as exc:
        print(f"quadpatch: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ImportError as exc:  # FreeCAD missing
        print(f"quadpatch: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("quadpatch: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("quadpatch: error: out of memory; the mesh is too large for this machine", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        print(f"quadpatch: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a fault of ours or of OpenCASCADE: one line, details on request
        if os.environ.get("QUADPATCH_DEBUG"):
            raise
        print(f"quadpatch: error: {type(exc).__name__}: {exc} (this is a bug or an OpenCASCADE failure; "
              "QUADPATCH_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_FAILED
