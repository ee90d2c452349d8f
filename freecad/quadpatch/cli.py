"""Command line: ``python3 -m freecad.quadpatch decompose|convert|batch ...``.

Runs from a plain clone with Debian's python3 (FreeCAD's library is found by
:mod:`freecad.quadpatch.fcenv`) or inside ``freecadcmd``.  Bad input gives one
line on stderr and exit status 2 (a failure that is not the input's fault:
one line and status 1); no traceback reaches the user.  Outputs are checked
before any work (none may be the input or another output, each must be
writable) and written all or nothing (:class:`freecad.quadpatch.atomic.Outputs`),
also when the run is interrupted by Ctrl-C or SIGTERM.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import signal
import sys
import time

from .atomic import Terminated, check_outputs, signals_as_exceptions, write_text_atomic
from .core.model import MeshError, Params, without_timings
from .core.parameters import CAD as CAD_PARAMETERS, CORE as CORE_PARAMETERS, cli_help

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130              # 128 + SIGINT, as a shell reports Ctrl-C
EXIT_TERMINATED = 128 + signal.SIGTERM

_NUMBER = r"(?:\d+(?:\.\d*)?|\.\d+)(?:e[+-]?\d+)?"
#: The angles the options take: a number of radians, degrees ('150deg', '150°'),
#: or a multiple of pi ('pi/2', '5pi/6', '2*pi/3', '-pi/4').  A grammar, not
#: eval: '9**9**9' would otherwise compute for ever.
_ANGLE = re.compile(rf"(?P<sign>[+-]?)\s*(?:(?P<number>{_NUMBER})\s*(?P<deg>deg|°)?"
                    rf"|(?:(?P<k>{_NUMBER})\s*\*?\s*)?(?:pi|π)(?:\s*/\s*(?P<n>{_NUMBER}))?)")


def _pi_multiple(k, n):
    """k*pi/n of the pattern's groups (either may be absent)."""
    divisor = float(n) if n else 1.0
    if divisor == 0.0:
        raise ZeroDivisionError
    return (float(k) if k else 1.0) * math.pi / divisor


def _angle(text):
    """Radians from an option: a number (radians), 'Ndeg' or 'N°', or '[k[*]]pi[/n]' (see _ANGLE)."""
    m = _ANGLE.fullmatch(text.strip().lower())
    value = math.nan
    if m is not None and m["number"] is not None:
        value = float(m["number"])
        value = math.radians(value) if m["deg"] else value
    elif m is not None:
        with contextlib.suppress(ZeroDivisionError):
            value = _pi_multiple(m["k"], m["n"])
    if not math.isfinite(value):
        shown = text if len(text) <= 40 else text[:40] + "..."
        raise argparse.ArgumentTypeError(f"not an angle: {shown!r} (radians such as 1.2, degrees such as 150deg, "
                                         "or a multiple of pi such as pi/2, 5pi/6 or 2*pi/3)")
    return -value if m["sign"] == "-" else value


class _Parser(argparse.ArgumentParser):
    """argparse with the README's errors: one line ``quadpatch: error: ...`` and status 2, no usage block.

    The usage and options stay one ``--help`` away; subcommand parsers are
    made of this class too (argparse uses the parent's class).
    """

    def error(self, message):
        """Print the one line and exit with status 2 (argparse's own error() prints the usage first)."""
        message = " ".join(str(message).splitlines())
        self.exit(EXIT_BAD_INPUT, f"quadpatch: error: {message} (see --help)\n")


def _add_option(parser_, p):
    """One declared parameter as an option (freecad.quadpatch.core.parameters): same flag, default and meaning."""
    if p.inverted_flag:                  # a default-True switch: the flag turns it off
        parser_.add_argument(p.flag, dest=p.name, action="store_false", help=cli_help(p))
    elif p.kind == "bool":               # a default-False switch: the flag turns it on
        parser_.add_argument(p.flag, dest=p.name, action="store_true", help=cli_help(p))
    elif p.kind == "choice":
        parser_.add_argument(p.flag, dest=p.name, type=type(p.default), choices=p.choices, default=p.default,
                             help=cli_help(p))
    else:
        kind = {"angle": _angle, "float": float, "int": int}[p.kind]
        parser_.add_argument(p.flag, dest=p.name, type=kind, default=p.default, metavar=p.metavar,
                             help=cli_help(p))


def _add_core_options(p):
    for parameter in CORE_PARAMETERS:
        _add_option(p, parameter)
    p.add_argument("--timings", action="store_true",
                   help="put seconds per stage into the JSON report too (without it, the same input always "
                        "gives a byte-identical report)")


def _params(args) -> Params:
    """The core's parameters from the options, checked now: a bad value is refused before the mesh is read."""
    return Params(**{p.name: getattr(args, p.name) for p in CORE_PARAMETERS}).validated()


def parser():
    """The command line's parser (errors: one line, see _Parser)."""
    p = _Parser(prog="python3 -m freecad.quadpatch",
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
    c.add_argument("--png", metavar="PICTURE.png", help="draw the decomposition (each patch its own colour)")
    c.add_argument("--full-check", action="store_true",
                   help="have OpenCASCADE read the shape and check it (validity, vertex distances, gaps); without "
                        "it the STEP is written straight from the shell's records and checked from them")
    c.add_argument("--zebra", metavar="PICTURE.png",
                   help="draw the surfaces in grey with zebra stripes (they run on smoothly across smooth seams)")
    for parameter in CAD_PARAMETERS:        # --degree, --no-triangles
        _add_option(c, parameter)
    _add_core_options(c)
    # batch: many files into one folder, locally or on a Dask cluster (freecad/quadpatch/batch.py)
    from .batch import add_arguments as add_batch_arguments
    b = sub.add_parser("batch", help="convert many meshes (files or folders) into one folder, in parallel")
    add_batch_arguments(b)
    _add_core_options(b)
    return p


def _progress(stage, fraction):
    """One stderr line per stage event: 0 = starting, else done up to fraction."""
    if fraction <= 0:
        print(f"quadpatch: {stage} ...", file=sys.stderr, flush=True)
    else:
        print(f"quadpatch: {stage} done ({fraction:.0%})", file=sys.stderr, flush=True)


def _silence_stdout():
    """Point stdout at /dev/null, so that Python's own flush at exit does not fail again (with a traceback)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):    # stdout is not a file (captured by a test)
        pass


def _print_summary(line):
    """Print the summary now, so that a full disk or closed pipe on stdout is an error (exit 1), not lost at exit."""
    try:
        print(line, flush=True)
    except OSError as exc:
        _silence_stdout()
        raise OSError(exc.errno, f"cannot write the summary ({exc.strerror or exc})", "standard output") from None


def _decompose_summary(mesh, dec, seconds):
    """decompose's one stdout line."""
    s = dec.stats
    return (f"{os.path.basename(mesh)}: {s['triangles']} triangles -> {s['patches']} patches "
            f"({s['patches_ge2_quads']} of >= 2 quads), coverage {100 * s['coverage']:.2f} %, "
            f"{s['leftover_triangles']} triangles left over, largest patch {s['largest_patch'][0]}x{s['largest_patch'][1]}, "
            f"{s['seconds_total']:.2f} s (+ {seconds - s['seconds_total']:.2f} s reading)")


def _print_warnings(warnings):
    """Each warning as one stderr line (what the reader or the build wants the user to know)."""
    for w in warnings:
        print(f"quadpatch: warning: {w}", file=sys.stderr)


def cmd_decompose(args):
    """decompose: the report to --json (if asked for), all or nothing, and one line to stdout."""
    from .cad.convert import check_announced_memory, naming_file
    from .core import decompose
    from .core.pipeline import check_memory
    from .meshio import read_mesh_file
    check_outputs([("the input mesh", args.mesh)], [("--json", args.json)])
    params = _params(args)
    check_announced_memory(args.mesh, check_memory)
    t0 = time.perf_counter()
    _progress("read", 0.0)
    mesh = read_mesh_file(args.mesh)
    with naming_file(args.mesh):
        dec = decompose(mesh.vertices, mesh.triangles, params, progress=_progress)
    _print_warnings(mesh.warnings)
    if args.json:
        report = dec.to_dict()
        report["source"] = os.path.abspath(args.mesh)
        report["warnings"] = list(mesh.warnings)
        if not args.timings:
            report = without_timings(report)
        write_text_atomic(args.json, json.dumps(report, separators=(",", ":"), sort_keys=True))
    _print_summary(_decompose_summary(args.mesh, dec, time.perf_counter() - t0))
    return 0


def cmd_convert(args):
    """convert: STEP (+ IGES, JSON, PNG) written all or nothing, warnings to stderr, one line to stdout."""
    from .cad.convert import run_convert
    check_outputs([("the input mesh", args.mesh)],
                  [("-o", args.output), ("--iges", args.iges), ("--json", args.json), ("--png", args.png),
                   ("--zebra", args.zebra)])
    report = run_convert(args.mesh, args.output, iges_path=args.iges, json_path=args.json, png_path=args.png,
                         zebra_path=args.zebra, full_check=args.full_check,
                         params=_params(args), **{p.name: getattr(args, p.name) for p in CAD_PARAMETERS},
                         progress=_progress, timings=args.timings)
    _print_warnings(report.get("warnings", []))
    _print_summary(summary_line(args.mesh, report))
    return 0


def _file_size(nbytes):
    """A file's size for the summary: MB (10**6) with one decimal, kB below a megabyte."""
    return f"{nbytes / 1e6:.1f} MB" if nbytes >= 1e6 else f"{nbytes / 1e3:.0f} kB"


def summary_line(mesh, r):
    """The report's headline numbers on one line (what the README's main command shows).

    Each file's size is its own (the report takes it from the file written).
    """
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
    for key, name in (("step_bytes", "STEP"), ("iges_bytes", "IGES")):
        if isinstance(r.get(key), int):
            line += f"; {name} {_file_size(r[key])}"
    return line + f"; {g('seconds_total')} s"


def _one_line(text):
    """``text`` on one line: the README promises one line per error."""
    return " ".join(str(text).splitlines()) or "unknown error"


def _fail(message, status=EXIT_FAILED):
    """Print ``quadpatch: error: message`` (one line) on stderr; returns ``status``."""
    print(f"quadpatch: error: {_one_line(message)}", file=sys.stderr)
    return status


def _os_message(exc):
    """An OSError as one line naming its file: 'out.step: cannot write this file (No space left on device)'."""
    text = exc.strerror or str(exc)
    return f"{exc.filename}: {text}" if exc.filename else text


def _run(args):
    """The command, every failure turned into one line on stderr and its exit status."""
    try:
        if args.command == "decompose":
            return cmd_decompose(args)
        if args.command == "batch":
            from .batch import run_command
            return run_command(args, _params(args))
        return cmd_convert(args)
    except (MeshError, ImportError) as exc:     # bad input, or FreeCAD missing
        return _fail(exc, EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        print("quadpatch: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        print("quadpatch: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except MemoryError:
        return _fail("out of memory; the mesh is too large for this machine")
    except OSError as exc:                      # a write failed (disk full, /dev/full, permissions)
        return _fail(_os_message(exc))
    except Exception as exc:  # a fault of ours or of OpenCASCADE: one line, details on request
        if os.environ.get("QUADPATCH_DEBUG"):
            raise
        return _fail(f"{type(exc).__name__}: {exc} (this is a bug or an OpenCASCADE failure; "
                     "QUADPATCH_DEBUG=1 shows the traceback)")


def main(argv=None):
    """Run one command line; returns its exit status (0; 1 failed; 2 bad input; 130 Ctrl-C; 143 SIGTERM).

    SIGINT and SIGTERM become exceptions while the command runs, so that an
    interrupted run removes its temporary files and leaves existing ones as
    they were.
    """
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:           # --help (0), or a bad argument (2, its one line printed)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    if not args.command:
        return _fail("no command given: decompose, convert or batch (see --help)", EXIT_BAD_INPUT)
    with signals_as_exceptions():
        return _run(args)
