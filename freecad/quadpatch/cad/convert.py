"""run_convert(): mesh file -> decomposition -> shape -> STEP (+ IGES, JSON report, PNG), end to end.

Every output is written to a temporary file beside its target and renamed
only when complete; if any stage fails, outputs already renamed by this call
are removed again, so a failed run leaves no files behind.
"""
from __future__ import annotations

import json
import math
import os
import time

from ..atomic import write_text_atomic
from ..core import MeshError, Params, decompose
from ..core.model import without_timings
from .export import export_iges, export_step


#: Below this bounding-box diagonal (in the file's units) a STEP file no longer
#: reads back as one valid shape (measured: fandisk valid at 7.6e-5, not at 7.6e-6),
#: so the report warns.  The shape itself stays valid at any scale.
STEP_SMALLEST_DIAGONAL = 1e-4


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


def run_convert(mesh_path, step_path, iges_path=None, json_path=None, png_path=None,
                params=None, degree=3, keep_triangles=True, progress=None, timings=False) -> dict:
    """Convert one mesh file; returns the JSON-safe report (also written to ``json_path``).

    The JSON file leaves out the seconds per stage unless ``timings`` is true,
    so that the same input gives a byte-identical file; the returned report
    always has them.

    Raises MeshError (one sentence) for a bad mesh, bad parameters, a mesh
    too big for the available memory (checked before any work) or an output
    folder that does not exist.
    """
    from ..meshio import read_mesh
    from .build import build_shape, check_cad_memory

    def tell(stage, frac):
        if progress is not None:
            progress(stage, frac)

    for p in (step_path, iges_path, json_path, png_path):
        if p is not None and not os.path.isdir(os.path.dirname(os.path.abspath(os.fspath(p)))):
            raise MeshError(f"the output folder of {p} does not exist")
    if params is not None and not isinstance(params, Params):
        raise MeshError("params must be a freecad.quadpatch.core.Params")
    t_all = time.perf_counter()
    seconds = {}

    t0 = time.perf_counter()
    tell("read", 0.0)
    vertices, triangles = read_mesh(mesh_path)
    # Before the decomposition, so that a mesh too big for the CAD stage is
    # refused in seconds rather than after minutes of work.
    check_cad_memory(len(triangles))
    seconds["read"] = time.perf_counter() - t0
    tell("read", 1.0)

    try:
        t0 = time.perf_counter()
        dec = decompose(vertices, triangles, params=params,
                        progress=(lambda s, f: tell("decompose " + s, f)) if progress else None)
        seconds["decompose"] = time.perf_counter() - t0

        result = build_shape(dec, degree=degree, keep_triangles=keep_triangles, memory_guard=False,
                             progress=(lambda s, f: tell("build " + s, f)) if progress else None)
    except MeshError as exc:   # say which file, as the reader's messages do
        raise MeshError(f"{os.fspath(mesh_path)}: {exc}") from None
    for k, v in result.report["seconds"].items():
        seconds["build_" + k] = v
    warnings = []
    diag = result.report.get("bbox_diagonal") or 0.0
    if 0.0 < diag < STEP_SMALLEST_DIAGONAL:
        warnings.append(f"the part is only {diag:.3g} units across (STEP takes them as millimetres); STEP readers "
                        "work to about 1e-7, so the file may not read back as one valid shape: scale the mesh up "
                        "before converting")

    written = []
    try:
        t0 = time.perf_counter()
        tell("step", 0.0)
        written.append(export_step(result.shape, step_path))
        seconds["step"] = time.perf_counter() - t0
        tell("step", 1.0)
        if iges_path:
            t0 = time.perf_counter()
            tell("iges", 0.0)
            written.append(export_iges(result.shape, iges_path))
            seconds["iges"] = time.perf_counter() - t0
            tell("iges", 1.0)
        if png_path:
            from .render import render_png
            t0 = time.perf_counter()
            tell("png", 0.0)
            # OBJ files are y-up by convention (bunny, teapot, spot, cow); others z-up
            up = (0.0, 1.0, 0.0) if os.fspath(mesh_path).lower().endswith(".obj") else (0.0, 0.0, 1.0)
            view = (0.35, 0.45, 1.0) if up[1] else (1.0, -1.6, 0.9)
            written.append(render_png(result.shape, result.face_patch, png_path, view=view, up=up))
            seconds["png"] = time.perf_counter() - t0
            tell("png", 1.0)
        stats = dict(dec.stats)
        report = dict(result.report)
        report.update({
            "format": "quadpatch-convert/1",
            "mesh": os.path.abspath(os.fspath(mesh_path)),
            "triangles": int(len(dec.triangles)),
            "vertices": int(len(dec.vertices)),
            "coverage": stats.get("coverage"),
            "leftover_triangles": int(len(dec.leftover_triangles)),
            "params": dec.params.to_dict(),
            "decomposition": stats,
            "keep_triangles": bool(keep_triangles),
            "step": os.path.abspath(os.fspath(step_path)),
            "step_bytes": os.path.getsize(step_path),
            "warnings": warnings,
        })
        if iges_path:
            report["iges"] = os.path.abspath(os.fspath(iges_path))
            report["iges_bytes"] = os.path.getsize(iges_path)
        if png_path:
            report["png"] = os.path.abspath(os.fspath(png_path))
        seconds["total"] = time.perf_counter() - t_all
        report["seconds"] = seconds
        report["seconds_total"] = round(seconds["total"], 3)
        report = _json_safe(report)
        if json_path:
            text = json.dumps(report if timings else without_timings(report), indent=2, sort_keys=True) + "\n"
            written.append(write_text_atomic(json_path, text, ".json"))
    except BaseException:
        for p in written:
            try:
                os.unlink(p)
            except OSError:
                pass
        raise
    return report
