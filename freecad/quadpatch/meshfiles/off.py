"""OFF (Object File Format, ASCII): a header, the counts, then one vertex and one face a line.

The header keyword may carry the usual prefixes, which add numbers to each
vertex line: ``ST`` (2 texture coordinates), ``C`` (a colour: 3 or 4 numbers),
``N`` (a normal: 3), e.g. ``COFF`` or ``NOFF``; 4-dimensional (``4OFF``,
``nOFF``) and binary OFF files are refused.  A face line is ``n i1 ... in``
(indices from 0), then optionally a colour (1, 3 or 4 numbers).  ``#`` starts a
comment; blank lines are passed over.  The header's vertex and face counts are
checked against the lines that follow.
"""
import re

import numpy as np

from ..core.model import MeshError
from .polygons import Parsed, Polygons, check_range
from .text import Lines, token_fault

KEYWORD = re.compile(r"(ST)?(C)?(N)?(4)?(n)?OFF$")
#: numbers a face line may hold after its n indices: none, a colour index, r g b, r g b a
FACE_EXTRA = (0, 1, 3, 4)


def header(words):
    """(extra numbers allowed per vertex line, words left on the line) from the first line's ``words``."""
    m = KEYWORD.match(words[0].decode("ascii", "replace")) if words else None
    if m is None:
        raise MeshError("not an OFF file (it does not start with 'OFF')")
    texture, colour, normal, four, dim = m.groups()
    if four or dim:
        raise MeshError(f"{words[0].decode()} (a mesh of more than 3 dimensions) is not supported")
    if words[1:2] == [b"BINARY"]:
        raise MeshError("binary OFF files are not supported; save the mesh as ASCII OFF, OBJ or PLY")
    extra = {0}
    for present, sizes in ((texture, (2,)), (normal, (3,)), (colour, (3, 4))):
        if present:
            extra = {e + s for e in extra for s in sizes}
    return sorted(3 + e for e in extra), words[1:]


def counts(words, lineno):
    """(vertices, faces) announced by the count line's ``words``."""
    if len(words) < 2:
        raise MeshError(f"line {lineno}: expected the vertex, face and edge counts")
    for w in words[:3]:
        reason = token_fault(w, integer=True)
        if reason or int(w) < 0:
            raise MeshError(f"line {lineno}: {reason or 'a count cannot be negative'}")
    return int(words[0]), int(words[1])


def read(data):
    """Parsed vertices and polygons of OFF bytes ``data``."""
    lines = Lines(data)
    lines.blank_comments()
    rows = np.flatnonzero(lines.first != lines.end)
    if len(rows) == 0:
        raise MeshError("not an OFF file (it holds no lines)")
    allowed, rest = header(_words(lines, rows[0]))
    at = 1 if rest else 2
    if not rest:
        if len(rows) < 2:
            raise MeshError("the OFF file ends before its vertex and face counts")
        rest = _words(lines, rows[1])
    nv, nf = counts(rest, lines.lineno(rows[at - 1]))
    if len(rows) < at + nv + nf:
        raise MeshError(f"the OFF header announces {nv} vertices and {nf} faces but the file holds "
                        f"{len(rows) - at} lines after it (truncated?)")
    if len(rows) > at + nv + nf:
        raise MeshError(f"line {lines.lineno(rows[at + nv + nf])}: more lines than the OFF header announces "
                        f"({nv} vertices, {nf} faces)")
    vertices = lines.coordinates(rows[at:at + nv], allowed, needs=" or ".join(map(str, allowed)) + " numbers")
    return Parsed(vertices, _faces(lines, rows[at + nv:], nv), "off")


def _words(lines, row):
    """The whitespace-separated words (bytes) of line index ``row``."""
    return bytes(lines.buf[lines.first[row]:lines.end[row]]).split()


def _faces(lines, rows, nverts):
    """Polygons of the face lines ``rows``: n, then n indices, then 0, 1, 3 or 4 colour numbers."""
    values, n = lines.numbers(rows)
    first = np.cumsum(n) - n
    sizes = values[first] if len(rows) else np.zeros(0)

    def where(face):
        return f"line {lines.lineno(rows[face])}"
    bad = np.flatnonzero((sizes < 3) | (sizes != np.round(sizes)) | ~np.isin(n - 1 - sizes, FACE_EXTRA))
    if len(bad):
        r = int(bad[0])
        raise MeshError(f"{where(r)}: a face line holds n >= 3, then n vertex indices and at most 4 colour "
                        f"numbers, not '{lines.text(rows[r])}'")
    sizes = sizes.astype(np.int64)
    item = np.arange(int(sizes.sum())) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    corners = values[np.repeat(first + 1, sizes) + item]
    whole = corners == np.round(corners)
    if not whole.all():
        face = int(np.searchsorted(np.cumsum(sizes), np.flatnonzero(~whole)[0], side="right"))
        raise MeshError(f"{where(face)}: a vertex index must be a whole number")
    corners = corners.astype(np.int64)
    check_range(corners, sizes, nverts, where)
    return Polygons(corners, sizes)
