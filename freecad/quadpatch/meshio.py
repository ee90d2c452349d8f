"""Mesh files and FreeCAD Mesh objects -> plain numpy arrays for the core.

Reading goes through FreeCAD's Mesh module so that every format FreeCAD reads
(STL, OBJ, PLY, OFF, AMF, ...) works; the core itself never sees FreeCAD.
"""
import os

import numpy as np

from .core.model import MeshError
from .fcenv import load_mesh


def mesh_to_arrays(mesh):
    """(vertices (N,3) float64, triangles (M,3) int64) of a ``Mesh.Mesh``.

    Uses ``Mesh.Topology`` which keeps FreeCAD's own (already merged) points.
    """
    try:
        points, facets = mesh.Topology
    except Exception as exc:  # not a Mesh.Mesh, or FreeCAD refused
        raise MeshError(f"not a FreeCAD mesh: {exc}") from None
    if len(facets) == 0:
        raise MeshError("the mesh has no triangles")
    vertices = np.array([(p.x, p.y, p.z) for p in points], dtype=np.float64).reshape(-1, 3)
    triangles = np.array(facets, dtype=np.int64).reshape(-1, 3)
    return vertices, triangles


def _freecad_message(exc):
    """FreeCAD 0.20+ exceptions carry a dict; keep only its sentence."""
    arg = exc.args[0] if exc.args else None
    if isinstance(arg, dict):
        arg = arg.get("sErrMsg") or arg.get("sclassname")
    text = str(arg if arg is not None else exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _check_stl(path):
    """Catch truncated STL files, which FreeCAD reads partially without a word."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(84)
        if head[:5].lower() == b"solid":
            f.seek(max(0, size - 4096))
            tail = f.read().rstrip()
            if b"facet" in head.lower() or b"facet" in tail.lower() or size < 84:
                last = tail.splitlines()[-1].strip().lower() if tail else b""
                if not last.startswith(b"endsolid"):
                    raise MeshError(f"{path}: the ASCII STL file is truncated (it does not end with 'endsolid')")
                return
        if len(head) < 84:
            raise MeshError(f"{path}: too short to be an STL file ({size} bytes)")
        count = int.from_bytes(head[80:84], "little")
        if size < 84 + 50 * count:
            raise MeshError(f"{path}: not a complete binary STL file: its header announces {count} triangles "
                            f"({84 + 50 * count} bytes) but the file has {size} bytes (truncated, or not an STL)")


def read_mesh(path):
    """Read any mesh file FreeCAD's Mesh module reads; MeshError if it cannot."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise MeshError(f"{path}: no such file")
    if os.path.isdir(path):
        raise MeshError(f"{path}: is a folder, not a mesh file")
    if not os.access(path, os.R_OK):
        raise MeshError(f"{path}: no permission to read this file")
    if os.path.getsize(path) == 0:
        raise MeshError(f"{path}: the file is empty")
    if path.lower().endswith(".stl"):
        _check_stl(path)
    Mesh = load_mesh()
    try:
        mesh = Mesh.Mesh()
        mesh.read(path)
    except Exception as exc:
        raise MeshError(f"{path}: FreeCAD cannot read this file as a mesh ({_freecad_message(exc)})") from None
    if mesh.CountFacets == 0:
        raise MeshError(f"{path}: no triangles could be read from this file (not a mesh, or corrupt)")
    try:
        return mesh_to_arrays(mesh)
    except MeshError as exc:
        raise MeshError(f"{path}: {exc}") from None
