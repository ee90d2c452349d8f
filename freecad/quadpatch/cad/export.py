"""STEP and IGES files written by OpenCASCADE, atomically.

``export_step``/``export_iges`` write one file all or nothing (a temporary
in the target folder, renamed over the target only when complete; see
:mod:`freecad.quadpatch.atomic`).  ``write_step``/``write_iges`` are the bare
writers, for a caller that stages several outputs in one
:class:`~freecad.quadpatch.atomic.Outputs` transaction (run_convert).
STEP is written without pcurves (``write.surfacecurve.mode`` 0): our pcurves
are exact iso-lines that any reader recomputes, and leaving them out makes the
file about a fifth smaller and faster to write.
"""
from __future__ import annotations

import os

from ..atomic import atomic_write
from ..fcenv import load_freecad, load_part


def nothing_written(path):
    """The error for an empty result: OpenCASCADE reports some failures only by writing nothing."""
    return f"OpenCASCADE wrote nothing for {os.fspath(path)}"


def _set_static(name, value):
    Part = load_part()
    setter = getattr(Part, "setStaticValue", None)
    if setter is None:  # not in every FreeCAD build; the writer then keeps its default
        return False
    setter(name, value)
    return True


def write_step(shape, path, pcurves=False):
    """Write ``shape`` as STEP AP214 straight to ``path`` (no temporary; see export_step)."""
    FreeCAD = load_freecad()
    load_part()
    restore = FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Mod/Part/General").GetInt(
        "WriteSurfaceCurveMode", 1)
    changed = _set_static("write.surfacecurve.mode", 1 if pcurves else 0)
    try:
        shape.exportStep(os.fspath(path))
    finally:
        if changed:
            _set_static("write.surfacecurve.mode", 1 if restore else 0)


def write_iges(shape, path):
    """Write ``shape`` as IGES (BRep faces) straight to ``path`` (no temporary; see export_iges)."""
    load_part()
    shape.exportIges(os.fspath(path))


def export_step(shape, path, pcurves=False):
    """Write ``shape`` as a STEP AP214 file at ``path`` (atomically); returns the path."""
    return atomic_write(path, lambda p: write_step(shape, p, pcurves), ".step", nothing_written(path))


def export_iges(shape, path):
    """Write ``shape`` as an IGES file (BRep faces) at ``path`` (atomically); returns the path."""
    return atomic_write(path, lambda p: write_iges(shape, p), ".igs", nothing_written(path))
