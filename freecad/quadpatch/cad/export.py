"""STEP and IGES files written by OpenCASCADE, atomically.

Each writer goes to a temporary file in the target folder and is renamed over
the target only when complete, so a failure never leaves a partial file.
STEP is written without pcurves (``write.surfacecurve.mode`` 0): our pcurves
are exact iso-lines that any reader recomputes, and leaving them out makes the
file about a fifth smaller and faster to write.
"""
from __future__ import annotations

import os

from ..atomic import atomic_write
from ..fcenv import load_freecad, load_part


def occ_write(path, write, suffix):
    """Call ``write(tmp_path)`` (an OpenCASCADE writer) and rename tmp_path to ``path``.

    OpenCASCADE reports some failures only by writing nothing, so an empty
    result is an error.  See :func:`freecad.quadpatch.atomic.atomic_write`.
    """
    return atomic_write(path, write, suffix, empty_message=f"OpenCASCADE wrote nothing for {os.fspath(path)}")


def _set_static(name, value):
    Part = load_part()
    setter = getattr(Part, "setStaticValue", None)
    if setter is None:  # not in every FreeCAD build; the writer then keeps its default
        return False
    setter(name, value)
    return True


def export_step(shape, path, pcurves=False):
    """Write ``shape`` as a STEP AP214 file at ``path`` (atomically); returns the path."""
    FreeCAD = load_freecad()
    load_part()
    restore = FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Mod/Part/General").GetInt(
        "WriteSurfaceCurveMode", 1)
    changed = _set_static("write.surfacecurve.mode", 1 if pcurves else 0)
    try:
        return occ_write(path, shape.exportStep, ".step")
    finally:
        if changed:
            _set_static("write.surfacecurve.mode", 1 if restore else 0)


def export_iges(shape, path):
    """Write ``shape`` as an IGES file (BRep faces) at ``path`` (atomically); returns the path."""
    load_part()
    return occ_write(path, shape.exportIges, ".igs")
