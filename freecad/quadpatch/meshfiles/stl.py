"""STL, binary and ASCII, read exactly as written or refused with the line or record.

Binary or ASCII is decided by the size first: a file of exactly 84 + 50 * count
bytes (count: the header's) is binary whatever its 80-byte header says, since
many binary exporters start the header with "solid".  Otherwise a file that
starts with "solid" and holds only text up to its first "endsolid" is ASCII.
An ASCII file must follow the grammar ``solid (facet outer vertex vertex
vertex endloop endfacet)* endsolid``, one or more times; text or NUL padding
after the last ``endsolid`` is passed over (an STL keyword there is refused: a
solid cut short).  Every triangle keeps its own three corners: the core welds
coincident points, and a reader that merged them here would decide for it.
"""
import re

import numpy as np

from ..core.model import MeshError
from .polygons import Parsed, Polygons
from .text import Lines

RECORD = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
HEADER = 84
WORDS = [b"solid", b"facet", b"outer", b"vertex", b"endloop", b"endfacet", b"endsolid"]
#: one letter per keyword (then "x" for any other line), so that the grammar is a regular expression
LETTERS = np.frombuffer(b"sfovledx", dtype=np.uint8)
FACET = b"fovvvle"
GRAMMAR = re.compile(rb"(?:s(?:fovvvle)*d)+")
VALID_PREFIX = re.compile(rb"(?:s(?:fovvvle)*d)*(?:s(?:fovvvle)*)?")
NAMES = {ord(k): w.decode() for k, w in zip("sfovled", WORDS)}
NAMES[ord("o")] = "outer loop"
_CONTROL = bytes(range(9)) + bytes(range(14, 32)) + b"\x7f"


def binary_count(head, size):
    """The triangle count of a binary STL's header if the file's ``size`` is exactly what it announces, else None."""
    if len(head) < HEADER:
        return None
    count = int.from_bytes(head[80:84], "little")
    return count if HEADER + 50 * count == size else None


def looks_ascii(head):
    """True if ``head`` (the file's first bytes) starts with "solid" and is text up to its first "endsolid"."""
    text = head.lstrip()
    if text[:5].lower() != b"solid":
        return False
    cut = text.lower().find(b"endsolid")
    text = text if cut < 0 else text[:cut]
    return not any(c in text for c in _CONTROL)


def read(data):
    """Parsed triangles of STL bytes ``data`` (binary or ASCII); MeshError if they are not a complete STL."""
    size = len(data)
    count = binary_count(data[:HEADER], size)
    if count is not None:
        return _binary(data, count)
    if looks_ascii(data[:4096]):
        return _ascii(data)
    if size < HEADER:
        raise MeshError(f"too short to be an STL file ({size} bytes)")
    count = int.from_bytes(data[80:84], "little")
    expected = HEADER + 50 * count
    if size < expected:
        raise MeshError(f"not a complete binary STL file: its header announces {count} triangles "
                        f"({expected} bytes) but the file has {size} bytes (truncated, or not an STL)")
    raise MeshError(f"not a binary STL file as written: its header announces {count} triangles ({expected} bytes) "
                    f"but the file has {size} bytes, {size - expected} more (not an STL, or a wrong count)")


def _binary(data, count):
    """Parsed float32 triangles of a binary STL of ``count`` records."""
    corners = np.frombuffer(data, dtype=RECORD, count=count, offset=HEADER)["corners"]
    vertices = corners.reshape(-1, 3).astype(np.float64)
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        raise MeshError(f"triangle record {bad[0] // 3 + 1} of {count}: a coordinate is NaN or infinite")
    return Parsed(vertices, Polygons.triangles(np.arange(3 * count).reshape(-1, 3)), "stl-binary", single=True)


def _ascii(data):
    """Parsed triangles of an ASCII STL, its coordinates exactly as written."""
    lines = Lines(data)
    kind = lines.keywords(WORDS, fold_case=True)
    closing = np.flatnonzero(kind == WORDS.index(b"endsolid"))
    if len(closing) == 0:
        raise MeshError("the ASCII STL file is truncated (it does not end with 'endsolid')")
    after = np.flatnonzero(kind[closing[-1] + 1:] >= 0)
    if len(after):
        line = closing[-1] + 1 + after[0]
        raise MeshError(f"line {lines.lineno(line)}: the ASCII STL file is truncated "
                        f"('{lines.text(line)}' after the last 'endsolid', which does not end a solid)")
    used = np.flatnonzero(kind[:closing[-1] + 1] != -2)
    code = LETTERS[kind[used]].tobytes()
    if not GRAMMAR.fullmatch(code):
        _refuse_grammar(lines, used, code)
    rows = used[np.frombuffer(code, dtype=np.uint8) == ord("v")]
    vertices = lines.coordinates(rows, (3,), skip=len(b"vertex"))
    return Parsed(vertices, Polygons.triangles(np.arange(len(rows)).reshape(-1, 3)), "stl-ascii")


def _refuse_grammar(lines, used, code):
    """MeshError naming the first line where ASCII STL ``code`` (one letter per non-blank line) leaves the grammar."""
    at = VALID_PREFIX.match(code).end()
    inside = code.rfind(b"s", 0, at) > code.rfind(b"d", 0, at)
    if not inside or code[at] != ord("f"):
        wanted = "'facet' or 'endsolid'" if inside else "'solid'"
        raise MeshError(f"line {lines.lineno(used[at])}: expected {wanted}, found '{lines.text(used[at])}'")
    run = len(code[at + 2:]) - len(code[at + 2:].lstrip(b"v"))
    if code[at + 1] == ord("o") and run != 3:
        raise MeshError(f"line {lines.lineno(used[at])}: the facet has {run} vertex lines; "
                        "an STL facet is a triangle (3)")
    k = next(k for k in range(1, len(FACET)) if code[at + k] != FACET[k])
    raise MeshError(f"line {lines.lineno(used[at + k])}: expected '{NAMES[FACET[k]]}', "
                    f"found '{lines.text(used[at + k])}'")
