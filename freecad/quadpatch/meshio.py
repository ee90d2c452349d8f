"""Mesh files and FreeCAD Mesh objects -> plain numpy arrays for the core.

OBJ, STL, PLY and OFF files are read by our own readers (freecad/quadpatch/
meshfiles): FreeCAD's Mesh module holds float32 points, merges the points that
are equal in float32 and guesses on bad input, and a mesh must be read exactly
as written or refused.  Every other format FreeCAD reads (AMF, ...) still goes
through its Mesh module; the core itself never sees FreeCAD.
"""
import os

import numpy as np

from .core.model import MeshError
from .fcenv import load_mesh
from .meshfiles import READERS, MeshFile, announced_triangles, estimated_triangles, finish, load

__all__ = ["read_mesh", "read_mesh_file", "announced_triangles", "estimated_triangles", "MeshFile", "mesh_to_arrays"]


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


def _check_path(path):
    """MeshError unless ``path`` is a readable, non-empty file."""
    if not os.path.exists(path):
        raise MeshError(f"{path}: no such file")
    if os.path.isdir(path):
        raise MeshError(f"{path}: is a folder, not a mesh file")
    if not os.access(path, os.R_OK):
        raise MeshError(f"{path}: no permission to read this file")
    if os.path.getsize(path) == 0:
        raise MeshError(f"{path}: the file is empty")


def _read_with_freecad(path):
    """MeshFile of a format our readers do not know, read by FreeCAD's Mesh module (float32 points)."""
    Mesh = load_mesh()
    try:
        mesh = Mesh.Mesh()
        mesh.read(path)
    except Exception as exc:
        raise MeshError(f"FreeCAD cannot read this file as a mesh ({_freecad_message(exc)})") from None
    if mesh.CountFacets == 0:
        raise MeshError("no triangles could be read from this file (not a mesh, or corrupt)")
    vertices, triangles = mesh_to_arrays(mesh)
    return finish(vertices, triangles, "freecad", single=True)


def read_mesh_file(path) -> MeshFile:
    """The mesh in the file at ``path`` as a MeshFile (vertices, triangles, warnings, ...).

    OBJ, STL, PLY and OFF by our readers, anything else by FreeCAD's Mesh
    module.  MeshError "<path>: ..." (one sentence, with the line or record
    where there is one) when the file cannot be read exactly as written.
    """
    path = os.fspath(path)
    _check_path(path)
    try:
        if os.path.splitext(path)[1].lower() not in READERS:
            return _read_with_freecad(path)
        with open(path, "rb") as fh:
            data = fh.read()
        return load(path, data)
    except MeshError as exc:
        raise MeshError(f"{path}: {exc}") from None


def read_mesh(path):
    """(vertices (N, 3) float64, triangles (M, 3) int64) of the mesh file at ``path``; MeshError if it cannot be read.

    The arrays of read_mesh_file: the file's used vertices in file order, none merged.
    """
    mesh = read_mesh_file(path)
    return mesh.vertices, mesh.triangles
