"""Our own readers of OBJ, STL, PLY and OFF: every file read exactly as written, or refused.

Why not FreeCAD's Mesh module for these: it holds float32 points and merges
the points that are equal in float32 (a part far from the origin loses its
small triangles), and on bad input it guesses instead of refusing (a ``nan``
coordinate or a facet of four vertices shifts every later triangle, an
indented OBJ line or an n-gon is dropped).  These readers keep every
coordinate as the file writes it (float64 from text, float32 values from
binary files, which are then said to be so), triangulate every polygon, check
the file's own counts, and name the line or record of the first fault.
FreeCAD's module still reads the other formats (meshio.read_mesh_file).
"""
import os
from dataclasses import dataclass, field
from typing import List

import numpy as np

from ..core.model import MeshError
from . import obj, off, ply, stl
from .polygons import triangulate

READERS = {".obj": obj.read, ".stl": stl.read, ".ast": stl.read, ".ply": ply.read, ".off": off.read}
#: a float32 step larger than this fraction of the shortest edge is worth a warning
FLOAT32_EDGE_FRACTION = 1e-3
#: bytes per triangle assumed by estimated_triangles for files without a count (see there)
OBJ_BYTES_PER_TRIANGLE = 30
ASCII_STL_BYTES_PER_TRIANGLE = 200


@dataclass
class MeshFile:
    """A mesh file as the core should get it.

    vertices:   (N, 3) float64, the file's used vertices in file order, coordinates as written
    triangles:  (M, 3) int64 indices into ``vertices``, in the file's face order
    file_vertex: (N,) int64, each vertex's 0-based number in the file (unused ones are left out)
    format:     "obj", "stl-ascii", "stl-binary", "ply-ascii", "ply-binary_little_endian",
                "ply-binary_big_endian", "off", or "freecad" (another format, read by FreeCAD)
    polygons_triangulated: faces of more than 3 corners that were split into triangles
    unused_vertices: vertices of the file no triangle uses (left out)
    single_precision: True when the file stores float32 coordinates
    warnings:   one-sentence remarks for the user, worth showing
    """

    vertices: np.ndarray
    triangles: np.ndarray
    file_vertex: np.ndarray
    format: str
    polygons_triangulated: int = 0
    unused_vertices: int = 0
    single_precision: bool = False
    warnings: List[str] = field(default_factory=list)


def load(path, data):
    """MeshFile of the bytes ``data`` of ``path`` (its extension picks the reader); MeshError if refused."""
    parsed = READERS[os.path.splitext(path)[1].lower()](data)
    triangles, split, fanned = triangulate(parsed.vertices, parsed.polygons)
    notes = []
    if split:
        notes.append(f"{_count(split, 'face')} with more than 3 corners {'was' if split == 1 else 'were'} "
                     "split into triangles")
    if fanned:
        notes.append(f"{fanned} of them are not simple polygons (they cross or fold onto themselves) "
                     "and were split as fans from their first corner")
    return finish(parsed.vertices, triangles, parsed.format, parsed.single, split, notes)


def _count(n, one, many=None):
    """'1 face', '2 faces': a count with its noun."""
    return f"{n} {one if n == 1 else (many or one + 's')}"


def finish(vertices, triangles, fmt, single, split=0, notes=()):
    """MeshFile of (N, 3) ``vertices`` and (M, 3) ``triangles``: unused vertices left out, warnings added."""
    if len(triangles) == 0:
        raise MeshError(f"no triangles could be read from this file (it holds {len(vertices)} vertices "
                        "and no faces)")
    used = np.zeros(len(vertices), dtype=bool)
    used[triangles.ravel()] = True
    file_vertex = np.flatnonzero(used)
    unused = len(vertices) - len(file_vertex)
    notes = list(notes)
    if unused:
        number = np.cumsum(used) - 1
        vertices, triangles = vertices[used], number[triangles]
        notes.append(f"{_count(unused, 'vertex', 'vertices')} that no face uses "
                     f"{'was' if unused == 1 else 'were'} left out")
    if single:
        notes.extend(filter(None, [float32_warning(vertices, triangles)]))
    return MeshFile(vertices, triangles, file_vertex, fmt, split, unused, single, notes)


def float32_warning(V, T):
    """A sentence if float32 cannot hold this part's detail, else None.

    The rule: the float32 step at the largest |coordinate| is more than
    FLOAT32_EDGE_FRACTION of the shortest edge of non-zero length.  V: (N, 3),
    T: (M, 3).
    """
    big = float(np.abs(V).max())
    step = float(np.spacing(np.float32(big)))
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    length = np.stack([np.einsum("ij,ij->i", u - w, u - w) for u, w in ((a, b), (b, c), (c, a))]) ** 0.5
    collapsed = int(np.any(length == 0, axis=0).sum())
    length = length[length > 0]
    if len(length) == 0 or step <= FLOAT32_EDGE_FRACTION * length.min():
        return None
    also = f", and {collapsed} triangles have two corners at one point" if collapsed else ""
    return (f"this file stores single-precision (float32) coordinates, whose step at the part's largest "
            f"coordinate {big:.6g} is {step:.2g}, more than {FLOAT32_EDGE_FRACTION:g} times its shortest edge "
            f"({length.min():.2g}){also}: vertices may have moved or merged; export the mesh in double precision "
            "(OBJ or ASCII STL with all digits, PLY with double properties) or move the part near the origin")


def announced_triangles(path):
    """The triangle count the header of the file at ``path`` announces, read from its first bytes only;
    None for a file without one (OBJ, ASCII STL, formats FreeCAD reads).

    Binary STL: the header's count, capped by what the file's size can hold.
    PLY and OFF: the header's face count (a polygon counted as one triangle,
    so a lower bound for polygon meshes) and, for PLY triangle strips, one
    triangle per index the body could hold; capped likewise.
    """
    ext = os.path.splitext(os.fspath(path))[1].lower()
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    if ext in (".stl", ".ast"):
        return _stl_announced(head, size)
    if ext == ".ply":
        return _ply_announced(head, size)
    if ext == ".off":
        return _off_announced(head, size)
    return None


def estimated_triangles(path):
    """announced_triangles, or for OBJ and ASCII STL (which announce nothing) an estimate from the file size.

    The estimate takes OBJ_BYTES_PER_TRIANGLE and ASCII_STL_BYTES_PER_TRIANGLE
    bytes a triangle, about the fewest that common exporters write, so that
    it is rather too high than too low.  None for other formats.
    """
    count = announced_triangles(path)
    if count is not None:
        return count
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext == ".obj":
        return os.path.getsize(path) // OBJ_BYTES_PER_TRIANGLE
    if ext in (".stl", ".ast"):
        return os.path.getsize(path) // ASCII_STL_BYTES_PER_TRIANGLE
    return None


def _stl_announced(head, size):
    """The binary STL header's count (capped by the size), None for an ASCII STL."""
    count = stl.binary_count(head, size)
    if count is not None:
        return count
    if stl.looks_ascii(head[:4096]) or size < stl.HEADER:
        return None
    return min(int.from_bytes(head[80:84], "little"), (size - stl.HEADER) // 50)


def _ply_announced(head, size):
    """Triangles a PLY header (in ``head``) announces, capped by what a body of the file's ``size`` can hold."""
    try:
        header = ply.read_header(head)
    except MeshError:
        return None
    body = size - header.body
    total = 0
    for el in header.elements:
        if el.name == "face":
            total += min(el.size, body // _smallest_face(el, header.format))
        elif el.name == "tristrips":
            items = [p.dtype.itemsize for p in el.props if p.count is not None][:1]
            total += body // (2 if header.format == "ascii" or not items else items[0])
    return total


def _smallest_face(el, fmt):
    """Bytes the smallest record (a triangle) of the face element ``el`` takes in a body of format ``fmt``."""
    if fmt == "ascii":
        return len(b"3 0 0 0\n")
    return sum(p.dtype.itemsize if p.count is None
               else p.count.itemsize + (3 * p.dtype.itemsize if p.name in ply.INDEX_LISTS else 0)
               for p in el.props) or 1


def _off_announced(head, size):
    """Faces an OFF header (in ``head``) announces, capped by what the file's ``size`` can hold."""
    try:
        rows = [ln.split(b"#")[0].split() for ln in head.splitlines()]
        rows = [r for r in rows if r]
        _, rest = off.header(rows[0])
        _, faces = off.counts(rest or rows[1], 0)
    except (MeshError, IndexError):
        return None
    return min(faces, size // len(b"3 0 0 0\n"))
