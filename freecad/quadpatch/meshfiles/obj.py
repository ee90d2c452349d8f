"""Wavefront OBJ: ``v`` and ``f`` statements, read exactly as written or refused with the line.

Read: a UTF-8 byte-order mark, indentation, CRLF line ends, ``\\`` line
continuation, ``#`` comments (whole lines or the rest of a line); ``v x y z``
with an optional ``w`` or ``r g b`` (or ``w r g b`` / ``r g b a``) after it;
``f`` corners written ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``, counted from 1
or, when negative, back from the last vertex before the line.  Every other
statement (``vt``, ``vn``, ``g``, ``usemtl``, ``l``, ...) adds no triangle and is
passed over.  Refused, naming the line: a coordinate that is not a finite
number, a vertex without three, an index 0 or out of range, a face of fewer
than three corners.
"""
import numpy as np

from ..core.model import MeshError
from .polygons import Parsed, Polygons, check_range
from .text import IS_SPACE, Lines, blank_from, row_at

BOM = b"\xef\xbb\xbf"
#: numbers a vertex line may hold: x y z, x y z w, x y z r g b, x y z w r g b (or r g b a)
VERTEX_COUNTS = (3, 4, 6, 7)
VERTEX_NEEDS = "3 coordinates (x y z, then optionally w or r g b)"


def read(data):
    """Parsed vertices and polygons of OBJ bytes ``data``; MeshError "line N: ..." if they are not an OBJ mesh."""
    if data.startswith(BOM):
        data = b"   " + data[len(BOM):]          # keeps every offset, so line 1 stays line 1
    lines = Lines(data)
    lines.join_continued()
    lines.blank_comments()
    kind = lines.keywords([b"v", b"f"])
    vrows, frows = np.flatnonzero(kind == 0), np.flatnonzero(kind == 1)
    vertices = lines.coordinates(vrows, VERTEX_COUNTS, skip=1, needs=VERTEX_NEEDS)
    corners, sizes = _faces(lines, frows, vrows, len(vertices))
    return Parsed(vertices, Polygons(corners, sizes), "obj")


def _faces(lines, frows, vrows, nverts):
    """(corners (K,) 0-based int64, sizes (F,)) of the ``f`` lines ``frows``; vrows: the ``v`` lines."""
    p = lines.payload(frows, skip=1)
    ws = IS_SPACE[p]
    slash = p == ord("/")
    lead = slash & np.concatenate([[True], ws[:-1]])
    if lead.any():
        line = frows[row_at(p, int(np.flatnonzero(lead)[0]))]
        raise MeshError(f"line {lines.lineno(line)}: a face corner starts with '/', without its vertex index")
    blank_from(p, slash, np.flatnonzero(ws))            # v/vt/vn -> v
    index, sizes = lines.numbers(frows, integer=True, payload=p)

    def where(face):
        return f"line {lines.lineno(frows[face])}"
    few = np.flatnonzero(sizes < 3)
    if len(few):
        raise MeshError(f"{where(few[0])}: a face needs at least 3 vertices, found {sizes[few[0]]}")
    zero = np.flatnonzero(index == 0)
    if len(zero):
        face = int(np.searchsorted(np.cumsum(sizes), zero[0], side="right"))
        raise MeshError(f"{where(face)}: vertex index 0 (OBJ counts vertices from 1)")
    corners = index - 1
    back = np.flatnonzero(index < 0)
    if len(back):
        face = np.repeat(np.arange(len(sizes)), sizes)[back]
        before = np.searchsorted(vrows, frows[face])    # vertices defined before the face's line
        corners[back] = before + index[back]
        early = np.flatnonzero(corners[back] < 0)
        if len(early):
            k = int(early[0])
            raise MeshError(f"{where(face[k])}: relative vertex index {index[back][k]} reaches before the first "
                            f"vertex (only {before[k]} vertices come before this line)")
    check_range(corners, sizes, nverts, where, base=1)
    return corners, sizes
