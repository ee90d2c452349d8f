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


def read_mesh(path):
    """Read any mesh file FreeCAD's Mesh module reads; MeshError if it cannot."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise MeshError(f"{path}: no such file")
    if os.path.isdir(path):
        raise MeshError(f"{path}: is a folder, not a mesh file")
    if os.path.getsize(path) == 0:
        raise MeshError(f"{path}: the file is empty")
    Mesh = load_mesh()
    try:
        mesh = Mesh.Mesh()
        mesh.read(path)
    except Exception as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MeshError(f"{path}: FreeCAD cannot read this file as a mesh ({msg})") from None
    if mesh.CountFacets == 0:
        raise MeshError(f"{path}: no triangles could be read from this file (not a mesh, or corrupt)")
    try:
        return mesh_to_arrays(mesh)
    except MeshError as exc:
        raise MeshError(f"{path}: {exc}") from None
