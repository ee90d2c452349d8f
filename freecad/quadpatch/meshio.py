"""Mesh files and FreeCAD Mesh objects -> plain numpy arrays for the core.

Reading goes through FreeCAD's Mesh module so that every format FreeCAD reads
(STL, OBJ, PLY, OFF, AMF, ...) works; the core itself never sees FreeCAD.

FreeCAD's meshes store single-precision points, which would move every vertex
of a text file by up to half a float32 step (on the bunny 1.5e-8 of its
diagonal, fifteen times the 1e-9 that the faces promise).  For OBJ and ASCII
STL files the coordinates are therefore read again from the text, in double
precision, and matched to FreeCAD's points by their float32 values: FreeCAD
still decides the topology (merged points, dropped unused ones, its errors),
only the digits come from the file.
"""
import os
import re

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


def _stl_text_tail(path):
    """The file's last 4 kB (right-stripped) if it is an ASCII STL, else None.

    "solid" opens ASCII files but also many binary headers, so an ASCII file
    must also say "facet" near its start or end (or be under 84 bytes).
    """
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(84)
        if head[:5].lower() != b"solid":
            return None
        f.seek(max(0, size - 4096))
        tail = f.read().rstrip()
    if b"facet" in head.lower() or b"facet" in tail.lower() or size < 84:
        return tail
    return None


def _check_stl(path):
    """Catch truncated STL files, which FreeCAD reads partially without a word."""
    size = os.path.getsize(path)
    tail = _stl_text_tail(path)
    if tail is not None:
        last = tail.splitlines()[-1].strip().lower() if tail else b""
        if not last.startswith(b"endsolid"):
            raise MeshError(f"{path}: the ASCII STL file is truncated (it does not end with 'endsolid')")
        return
    with open(path, "rb") as f:
        head = f.read(84)
        if len(head) < 84:
            raise MeshError(f"{path}: too short to be an STL file ({size} bytes)")
        count = int.from_bytes(head[80:84], "little")
        if size < 84 + 50 * count:
            raise MeshError(f"{path}: not a complete binary STL file: its header announces {count} triangles "
                            f"({84 + 50 * count} bytes) but the file has {size} bytes (truncated, or not an STL)")


#: Files with more coordinate triples than this keep FreeCAD's float32 points (re-reading would be slow).
EXACT_MAX_POINTS = 3_000_000

_TRIPLE = rb"[ \t]+(\S+)[ \t]+(\S+)[ \t]+(\S+)"
_PATTERNS = {".obj": re.compile(rb"^[ \t]*v" + _TRIPLE, re.M),
             ".stl": re.compile(rb"^[ \t]*vertex" + _TRIPLE, re.M)}


def _text_points(path):
    """(K, 3) float64 coordinate triples as written in an OBJ or ASCII STL file, or None."""
    ext = os.path.splitext(path)[1].lower()
    pattern = _PATTERNS.get(ext)
    if pattern is None or os.path.getsize(path) > 64 * EXACT_MAX_POINTS:
        return None
    if ext == ".stl" and _stl_text_tail(path) is None:
        return None  # binary STL: float32 is what the file holds
    with open(path, "rb") as fh:
        data = fh.read()
    found = pattern.findall(data)
    if not found or len(found) > EXACT_MAX_POINTS:
        return None
    try:
        return np.array(found, dtype=np.bytes_).astype(np.float64)
    except ValueError:
        return None


def exact_points(path, vertices):
    """``vertices`` (FreeCAD's float32 points) with the file's own double-precision digits where they are known.

    A point keeps its float32 value where the file has no triple rounding to
    it, or two different ones; all points keep it when a vertex line of the
    file does not hold three finite numbers (FreeCAD's reading of such a line
    is its own, so the triples cannot be matched up safely).
    """
    P = _text_points(path)
    if P is None or not np.all(np.isfinite(P)):
        return vertices
    V = np.asarray(vertices, dtype=np.float64)
    with np.errstate(over="ignore"):
        keys = np.vstack([P.astype(np.float32), V.astype(np.float32)]).view(np.uint32)
    _, first, group = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    group = group.ravel()
    n_file = len(P)
    from_file = first < n_file                     # groups that a file triple belongs to
    value = np.zeros((len(first), 3))
    value[from_file] = P[first[from_file]]
    # a float32 point two different file triples round to stays as FreeCAD has it
    clash = np.zeros(len(first), bool)
    clash[group[:n_file][np.any(P != value[group[:n_file]], axis=1)]] = True
    use = from_file & ~clash
    gv = group[n_file:]
    out = V.copy()
    ok = use[gv]       # a group is one float32 value, so the file's triple rounds to the point
    out[ok] = value[gv][ok]
    return out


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
        vertices, triangles = mesh_to_arrays(mesh)
    except MeshError as exc:
        raise MeshError(f"{path}: {exc}") from None
    return exact_points(path, vertices), triangles
