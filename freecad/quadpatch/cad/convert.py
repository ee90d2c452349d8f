"""run_convert(): mesh file -> decomposition -> shape -> STEP (+ IGES, JSON report, PNG), end to end.

The outputs are one :class:`~freecad.quadpatch.atomic.Outputs` transaction:
each is written to a temporary file beside its target, and all are renamed
into place only when every one has been written.  A failed or interrupted run
leaves no new file and every existing file as it was.  Before any work, an
output that is the input (or another output) or that cannot be written is
refused, and so is a mesh whose file header announces more triangles than
the memory allows.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import time

from ..atomic import Outputs, check_outputs
from ..core import MeshError, Params, decompose
from ..core.model import without_timings
from .export import nothing_written, write_iges, write_step


#: Below this bounding-box diagonal (in the file's units) a STEP file no longer
#: reads back as one valid shape (measured: fandisk valid at 7.6e-5, not at 7.6e-6),
#: so the report warns.  The shape itself stays valid at any scale.
STEP_SMALLEST_DIAGONAL = 1e-4

#: No mesh format stores a triangle in fewer bytes (binary PLY with one-byte
#: indices: a count and three indices), so a header announcing more triangles
#: than its file's size allows is lying, and is left to the reader to report.
MIN_FILE_BYTES_PER_TRIANGLE = 4


def _json_safe(x):
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


@contextlib.contextmanager
def naming_file(path):
    """MeshErrors raised in the block start with the file's name, as the reader's own messages do."""
    try:
        yield
    except MeshError as exc:
        raise MeshError(f"{os.fspath(path)}: {exc}") from None


def check_announced_memory(mesh_path, check):
    """Before reading it, refuse (via ``check(ntri)``) a file whose header announces too many triangles.

    Reading a 50-million-triangle file takes FreeCAD minutes and most of the
    memory before the true count is known; the header's count
    (``meshio.announced_triangles``: binary STL, PLY, OFF) is known at once.
    The count is capped at what the file's size can hold, so that a
    truncated file or a lying header gets the reader's truer message.
    Without a count (OBJ, ASCII STL) only the check after reading applies.
    """
    from .. import meshio
    try:
        count = meshio.announced_triangles(os.fspath(mesh_path))
        size = os.path.getsize(mesh_path)
    except (OSError, MeshError):      # the reader says what is wrong with the file
        return
    if count:
        with naming_file(mesh_path):
            check(min(int(count), size // MIN_FILE_BYTES_PER_TRIANGLE), counted="the file's header announces")


def _read(mesh_path, tell, seconds):
    """The mesh file read (meshio.MeshFile), refused for memory from its header before reading and from
    its true count after."""
    from ..meshio import read_mesh_file
    from .build import check_cad_memory
    check_announced_memory(mesh_path, check_cad_memory)
    t0 = time.perf_counter()
    tell("read", 0.0)
    mesh = read_mesh_file(mesh_path)
    # Before the decomposition, so that a mesh too big for the CAD stage is
    # refused in seconds rather than after minutes of work.
    with naming_file(mesh_path):
        check_cad_memory(len(mesh.triangles))
    seconds["read"] = time.perf_counter() - t0
    tell("read", 1.0)
    return mesh


def _decompose_and_build(mesh_path, params, degree, keep_triangles, tell, seconds, opencascade,
                         tangent_seams=True, analytic=False):
    """(Decomposition, BuildResult) of the mesh file; the seconds of each stage go into ``seconds``.

    opencascade: have OpenCASCADE read the shape and check it (needed for IGES
    and the pictures, and for --full-check); else the records only.
    """
    from .build import build_shape
    mesh = _read(mesh_path, tell, seconds)
    with naming_file(mesh_path):
        t0 = time.perf_counter()
        dec = decompose(mesh.vertices, mesh.triangles, params=params, progress=lambda s, f: tell("decompose " + s, f))
        seconds["decompose"] = time.perf_counter() - t0
        result = build_shape(dec, degree=degree, keep_triangles=keep_triangles, memory_guard=False,
                             progress=lambda s, f: tell("build " + s, f), opencascade=opencascade,
                             tangent_seams=tangent_seams, analytic=analytic)
    for k, v in result.report["seconds"].items():
        seconds["build_" + k] = v
    result.report["warnings"] = list(mesh.warnings) + list(result.report.get("warnings", []))
    return dec, result


def _staged(out, tell, seconds, stage, path, write, suffix, empty_message=None):
    """Stage one output in ``out``, timed and announced as ``stage``; returns its size (None: a device)."""
    t0 = time.perf_counter()
    tell(stage, 0.0)
    size = out.write(path, write, suffix, empty_message)
    seconds[stage] = time.perf_counter() - t0
    tell(stage, 1.0)
    return size


def _write_step_records(result, mesh_path, path):
    """The STEP file of the build's records (cad/steptext.py), named after the mesh; OpenCASCADE's
    writer for a shape that has none (the analytic solid)."""
    asm = result.assembly
    if asm is None:
        return write_step(result.shape, path)
    from .steptext import step_text
    name = os.path.splitext(os.path.basename(os.fspath(mesh_path)))[0]
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write(step_text(asm.brep, asm.root, name=name, marker_curve=asm.marker_curve))


def _stage_cad_files(out, result, mesh_path, paths, tell, seconds, colour_of_patch=None):
    """Stage the STEP, IGES and PNG outputs (those asked for); returns {"step": bytes, "iges": bytes}."""
    shape = result.shape
    sizes = {"step": _staged(out, tell, seconds, "step", paths["step"],
                             lambda p: _write_step_records(result, mesh_path, p), ".step",
                             nothing_written(paths["step"]))}
    if paths["iges"]:
        sizes["iges"] = _staged(out, tell, seconds, "iges", paths["iges"], lambda p: write_iges(shape, p), ".igs",
                                nothing_written(paths["iges"]))
    # OBJ files are y-up by convention (bunny, teapot, spot, cow); others z-up
    up = (0.0, 1.0, 0.0) if os.fspath(mesh_path).lower().endswith(".obj") else (0.0, 0.0, 1.0)
    view = (0.35, 0.45, 1.0) if up[1] else (1.0, -1.6, 0.9)
    for stage, style in (("png", "patches"), ("zebra", "zebra")):
        if paths.get(stage):
            from .render import render_png
            _staged(out, tell, seconds, stage, paths[stage],
                    lambda p, style=style: render_png(shape, result.face_patch, p, view=view, up=up, style=style,
                                                      colour_of_patch=colour_of_patch), ".png")
    return sizes


def _warnings(result):
    """What the user should know about a conversion that succeeded (the reader's and build_shape's first)."""
    warnings = list(result.report.get("warnings", []))
    diag = result.report.get("bbox_diagonal") or 0.0
    if 0.0 < diag < STEP_SMALLEST_DIAGONAL:
        warnings.append(f"the part is only {diag:.3g} units across (STEP takes them as millimetres); STEP readers "
                "work to about 1e-7, so the file may not read back as one valid shape: scale the mesh up "
                "before converting")
    return warnings


def _report(dec, result, mesh_path, paths, sizes, keep_triangles):
    """The conversion's report (before the seconds): each file's path with its own size."""
    report = dict(result.report)
    report.update({
        "format": "quadpatch-convert/1",
        "mesh": os.path.abspath(os.fspath(mesh_path)),
        "triangles": int(len(dec.triangles)),
        "vertices": int(len(dec.vertices)),
        "coverage": dec.stats.get("coverage"),
        "leftover_triangles": int(len(dec.leftover_triangles)),
        "params": dec.params.to_dict(),
        "decomposition": dict(dec.stats),
        "keep_triangles": bool(keep_triangles),
        "step": os.path.abspath(os.fspath(paths["step"])),
        "step_bytes": sizes["step"],
        "warnings": _warnings(result),
    })
    if paths["iges"]:
        report["iges"] = os.path.abspath(os.fspath(paths["iges"]))
        report["iges_bytes"] = sizes["iges"]
    for picture in ("png", "zebra"):
        if paths.get(picture):
            report[picture] = os.path.abspath(os.fspath(paths[picture]))
    return report


def run_convert(mesh_path, step_path, iges_path=None, json_path=None, png_path=None,
                params=None, degree=3, keep_triangles=True, progress=None, timings=False, zebra_path=None,
                full_check=False, tangent_seams=True, analytic=False) -> dict:
    """Convert one mesh file; returns the JSON-safe report (also written to ``json_path``).

    png_path: a picture of the patches (each its own colour); zebra_path: the
    same view in grey with zebra stripes, to judge smoothness.  full_check:
    have OpenCASCADE read the shape and check it (validity, vertex distances,
    gaps), as it must for IGES and the pictures anyway; without it the STEP
    file is written straight from the records and the report's figures come
    from them.

    The JSON file leaves out the seconds per stage unless ``timings`` is true,
    so that the same input gives a byte-identical file; the returned report
    always has them.

    Raises MeshError (one sentence) for a bad mesh, bad parameters, a mesh
    too big for the available memory (checked before any work), or an output
    that would overwrite the mesh or another output or cannot be written.
    OSError (naming the file) for a write that fails; no file is changed then.
    """
    paths = {"step": step_path, "iges": iges_path, "json": json_path, "png": png_path, "zebra": zebra_path}
    check_outputs([("the mesh", mesh_path)], [("the STEP file", step_path), ("the IGES file", iges_path),
                                              ("the JSON report", json_path), ("the picture", png_path),
                                              ("the zebra picture", zebra_path)])
    if params is not None and not isinstance(params, Params):
        raise MeshError("params must be a freecad.quadpatch.core.Params")
    t_all = time.perf_counter()
    seconds = {}

    def tell(stage, frac):
        if progress is not None:
            progress(stage, frac)

    opencascade = bool(full_check or iges_path or png_path or zebra_path)
    dec, result = _decompose_and_build(mesh_path, params, degree, keep_triangles, tell, seconds, opencascade,
                                       tangent_seams, analytic)
    with Outputs() as out:
        from ..colours import colour_indices, patch_neighbours   # the 3D view's colours, in the PNG too
        sizes = _stage_cad_files(out, result, mesh_path, paths, tell, seconds,
                                 colour_indices(patch_neighbours(dec.patches)))
        report = _report(dec, result, mesh_path, paths, sizes, keep_triangles)
        seconds["total"] = time.perf_counter() - t_all
        report["seconds"] = seconds
        report["seconds_total"] = round(seconds["total"], 3)
        report = _json_safe(report)
        if json_path:
            text = json.dumps(report if timings else without_timings(report), indent=2, sort_keys=True) + "\n"
            out.write_text(json_path, text, ".json")
    return report
