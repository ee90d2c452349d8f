"""PLY (ascii, binary_little_endian, binary_big_endian), any element and property layout.

The header is read line by line (it is short); the body element by element in
the header's order, every element read (so that the ones after it are found)
and only three used: ``vertex`` (its ``x``, ``y``, ``z``), ``face`` (its
``vertex_indices`` or ``vertex_index`` list: polygons of any size) and
``tristrips`` (its ``vertex_indices`` list: triangle strips, -1 starting a new
strip, every second triangle wound the other way, the zero-area triangles that
join strips left out).  An ASCII body holds one record a line; binary records
are cut out with numpy, with one Python step per record only where list
lengths vary.  The header's counts are checked against what the body holds:
a record that does not match its layout, a body that ends early or goes on
after the last record is refused, naming the line (ASCII) or record (binary).
"""
import re
import struct
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from ..core.model import MeshError
from .polygons import Parsed, Polygons, check_range
from .text import Lines

TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
         "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
         "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
END_HEADER = re.compile(rb"^end_header[ \t]*\r?$\n?", re.M)
INDEX_LISTS = ("vertex_indices", "vertex_index")


@dataclass
class Prop:
    """One property: ``dtype`` of its value (of each item for a list), ``count`` the list length's type or None."""

    name: str
    dtype: np.dtype
    count: Optional[np.dtype] = None


@dataclass
class Element:
    name: str
    size: int
    props: List[Prop]


@dataclass
class Header:
    """format: "ascii", "binary_little_endian" or "binary_big_endian"; body: offset of the body; lines: header lines."""

    format: str
    elements: List[Element]
    body: int
    lines: int


def _type(word, endian, lineno):
    """The numpy dtype of PLY type name ``word`` in byte order ``endian`` ("<", ">" or None for ascii)."""
    if word not in TYPES:
        raise MeshError(f"line {lineno}: unknown PLY property type '{word}'")
    return np.dtype((endian or "<") + TYPES[word])


def _declaration(words, lineno, endian, elements):
    """Add the header line ``words`` (an element or property declaration) to ``elements``."""
    if words[0] == "element" and len(words) == 3 and words[2].isdigit():
        elements.append(Element(words[1], int(words[2]), []))
    elif words[0] == "property" and elements and len(words) == 3:
        elements[-1].props.append(Prop(words[2], _type(words[1], endian, lineno)))
    elif words[0] == "property" and elements and len(words) == 5 and words[1] == "list":
        count = _type(words[2], endian, lineno)
        if count.kind not in "iu":
            raise MeshError(f"line {lineno}: a PLY list length must have an integer type, not '{words[2]}'")
        elements[-1].props.append(Prop(words[4], _type(words[3], endian, lineno), count))
    else:
        raise MeshError(f"line {lineno}: not a PLY header line: '{' '.join(words)[:60]}'")


def read_header(data):
    """The Header of PLY bytes ``data`` (only its first bytes are needed); MeshError if it is not one."""
    if not re.match(rb"ply[ \t]*\r?\n", data):
        raise MeshError("not a PLY file (it does not start with a 'ply' line)")
    end = END_HEADER.search(data)
    if end is None:
        raise MeshError("the PLY header has no 'end_header' line (truncated, or not a PLY file)")
    text = data[:end.start()].decode("ascii", "replace").splitlines()
    fmt, elements = None, []
    for lineno, line in enumerate(text[1:], 2):
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format":
            if len(words) != 3 or words[1] not in FORMATS or fmt is not None:
                raise MeshError(f"line {lineno}: unknown PLY format line '{line.strip()[:60]}'")
            fmt = words[1]
        else:
            _declaration(words, lineno, FORMATS.get(fmt), elements)
    if fmt is None:
        raise MeshError("the PLY header has no 'format' line")
    return Header(fmt, elements, end.end(), len(text) + 1)


def read(data):
    """Parsed vertices and polygons of PLY bytes ``data``."""
    head = read_header(data)
    body = _AsciiBody(data, head) if head.format == "ascii" else _BinaryBody(data, head)
    found = {}
    for el in head.elements:
        found[el.name] = body.element(el)
    body.finish()
    if "vertex" not in found:
        raise MeshError("the PLY file has no 'vertex' element")
    vertices = _coordinates(found["vertex"], body)
    parts = []
    if "face" in found:
        parts.append(_faces(found["face"], body, len(vertices)))
    if "tristrips" in found:
        parts.append(_strips(found["tristrips"], body, len(vertices)))
    xyz = [p.dtype for e in head.elements if e.name == "vertex" for p in e.props if p.name in ("x", "y", "z")]
    single = head.format != "ascii" and any(d.kind == "f" and d.itemsize == 4 for d in xyz)
    return Parsed(vertices, Polygons.join(parts), "ply-" + head.format, single=single)


def _coordinates(values, body):
    """(N, 3) float64 x, y, z of the vertex element's ``values`` ({name: array})."""
    if not all(k in values and not isinstance(values[k], tuple) for k in "xyz"):
        raise MeshError("the PLY file's vertex element has no scalar x, y and z properties")
    V = np.stack([values[k].astype(np.float64) for k in "xyz"], axis=1)
    bad = np.flatnonzero(~np.isfinite(V).all(axis=1))
    if len(bad):
        raise MeshError(f"{body.where('vertex', int(bad[0]))}: a coordinate is NaN or infinite")
    return V


def _index_list(values, name, body):
    """(flat (K,) int64, lengths (R,)) of element ``name``'s vertex index list in ``values``."""
    key = next((k for k in INDEX_LISTS if isinstance(values.get(k), tuple)), None)
    if key is None:
        raise MeshError(f"the PLY file's {name} element has no vertex_indices list")
    flat, lengths = values[key]
    whole = flat == np.round(flat)
    if not whole.all():
        k = int(np.flatnonzero(~whole)[0])
        raise MeshError(f"{body.where(name, _record_of(lengths, k))}: vertex index {flat[k]} is not a whole number")
    return flat.astype(np.int64), lengths


def _record_of(lengths, k):
    """The record holding item ``k`` of a flat list whose records have ``lengths`` items."""
    return int(np.searchsorted(np.cumsum(lengths), k, side="right"))


def _faces(values, body, nverts):
    """Polygons of the face element's ``values``, checked against ``nverts`` vertices."""
    flat, sizes = _index_list(values, "face", body)
    few = np.flatnonzero(sizes < 3)
    if len(few):
        raise MeshError(f"{body.where('face', int(few[0]))}: a face needs at least 3 vertices, found {sizes[few[0]]}")
    check_range(flat, sizes, nverts, lambda r: body.where("face", r))
    return Polygons(flat, sizes)


def _strips(values, body, nverts):
    """Polygons (all triangles) of the tristrips element: -1 restarts a strip, winding alternates."""
    flat, lengths = _index_list(values, "tristrips", body)
    keep = flat != -1
    check_range(flat[keep], np.ones(int(keep.sum()), np.int64), nverts,
                lambda k: body.where("tristrips", _record_of(lengths, int(np.flatnonzero(keep)[k]))))
    n = len(flat)
    record_start = np.zeros(n, dtype=bool)
    record_start[(np.cumsum(lengths) - lengths)[lengths > 0]] = True
    begins = np.where(record_start | np.concatenate([[False], ~keep[:-1]]), np.arange(n), 0)
    run_start = np.maximum.accumulate(begins) if n else begins
    i = np.arange(max(n - 2, 0))
    i = i[(run_start[i + 2] == run_start[i]) & keep[i] & keep[i + 1] & keep[i + 2]]
    odd = (i - run_start[i]) % 2 == 1
    tri = np.stack([np.where(odd, flat[i + 1], flat[i]), np.where(odd, flat[i], flat[i + 1]), flat[i + 2]], axis=1)
    joins = (tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 0] == tri[:, 2])
    return Polygons.triangles(tri[~joins])


def _props(el, fetch, width, starts, limit, where):
    """({name: values, or (items, lengths) for a list}, positions after each record).

    starts: (R,) position of each record; fetch(pos, dtype) -> values at
    positions ``pos``; width(dtype) -> positions one value takes; limit: (R,)
    where each record ends, or None when ``starts`` were found from the layout.
    """
    cur = starts.copy()
    out = {}
    for prop in el.props:
        if prop.count is None:
            out[prop.name] = fetch(cur, prop.dtype)
            cur = cur + width(prop.dtype)
            continue
        lengths = fetch(cur, prop.count)
        bad = np.flatnonzero((lengths < 0) | (lengths != np.round(lengths)))
        if len(bad):
            raise MeshError(f"{where(int(bad[0]))}: list length {lengths[bad[0]]} of '{prop.name}'")
        lengths = lengths.astype(np.int64)
        cur = cur + width(prop.count)
        step = width(prop.dtype)
        if limit is not None and np.any(cur + lengths * step > limit):
            raise MeshError(f"{where(int(np.flatnonzero(cur + lengths * step > limit)[0]))}: "
                            f"the list '{prop.name}' is longer than the record")
        item = np.arange(int(lengths.sum())) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        out[prop.name] = (fetch(np.repeat(cur, lengths) + item * step, prop.dtype), lengths)
        cur = cur + lengths * step
    return out, cur


class _AsciiBody:
    """The records of an ASCII body: one a line, every value parsed as float64."""

    def __init__(self, data, head):
        self.lines = Lines(data[head.body:], first_line=head.lines + 1)
        self.rows = np.flatnonzero(self.lines.first != self.lines.end)
        self.values, self.counts = self.lines.numbers(self.rows)
        self.offsets = np.cumsum(self.counts) - self.counts
        self.next = 0
        self.first_row = {}

    def where(self, name, record):
        """How a message names record ``record`` (0-based) of element ``name``: its line."""
        return f"line {self.lines.lineno(self.rows[self.first_row[name] + record])}"

    def element(self, el):
        """{property: values} of element ``el``, whose records are the next el.size lines."""
        rows = np.arange(self.next, self.next + el.size)
        if self.next + el.size > len(self.rows):
            raise MeshError(f"the PLY header announces {el.size} '{el.name}' records but the file holds "
                            f"{len(self.rows) - self.next} (truncated?)")
        self.first_row[el.name], self.next = self.next, self.next + el.size
        starts, ends = self.offsets[rows], self.offsets[rows] + self.counts[rows]
        last = len(self.values) - 1          # a short record is refused below; until then no position runs off
        out, cur = _props(el, lambda pos, dtype: self.values[np.minimum(pos, last)], lambda dtype: 1, starts, ends,
                          lambda r: self.where(el.name, r))
        bad = np.flatnonzero(cur != ends)
        if len(bad):
            r = int(bad[0])
            raise MeshError(f"{self.where(el.name, r)}: the '{el.name}' record holds {self.counts[rows[r]]} numbers "
                            f"but the header's layout takes {cur[r] - starts[r]}")
        return out

    def finish(self):
        """MeshError if lines are left after the last element."""
        if self.next < len(self.rows):
            line = self.lines.lineno(self.rows[self.next])
            raise MeshError(f"line {line}: more records than the PLY header announces")


def record_name(name, record):
    """How a message names record ``record`` (0-based) of element ``name`` of a binary body."""
    return f"{name} record {record + 1}"


class _BinaryBody:
    """The records of a binary body, cut out of the bytes with numpy."""

    def __init__(self, data, head):
        self.buf = np.frombuffer(data, dtype=np.uint8)
        self.data = data
        self.pos = head.body

    where = staticmethod(record_name)

    def fetch(self, pos, dtype):
        """Values of ``dtype`` at byte offsets ``pos`` ((R,) int64)."""
        raw = self.buf[pos[:, None] + np.arange(dtype.itemsize)]
        return np.ascontiguousarray(raw).view(dtype).ravel()

    def element(self, el):
        """{property: values} of element ``el``, whose records start where the previous element's end."""
        rec = _uniform_records(self.data, self.pos, el)
        if rec is not None:
            self.pos += rec.nbytes
            return {p.name: rec[f"v{i}"] if p.count is None else (rec[f"v{i}"].ravel(), rec[f"n{i}"].astype(np.int64))
                    for i, p in enumerate(el.props)}
        starts = np.array(_walk(self.data, self.pos, el), dtype=np.int64)
        out, cur = _props(el, self.fetch, lambda dtype: dtype.itemsize, starts, None, lambda r: self.where(el.name, r))
        self.pos = int(cur[-1])
        return out

    def finish(self):
        """MeshError if anything but whitespace is left after the last element."""
        rest = self.data[self.pos:]
        if rest.strip():
            raise MeshError(f"{len(rest)} bytes after the last record the PLY header announces "
                            "(the header does not describe the data)")


def _record_dtype(el, lengths):
    """The numpy dtype of el's records when its lists have ``lengths`` items (one per list, in order)."""
    fields, lengths = [], iter(lengths)
    for i, prop in enumerate(el.props):
        if prop.count is None:
            fields.append((f"v{i}", prop.dtype))
        else:
            fields += [(f"n{i}", prop.count), (f"v{i}", prop.dtype, (next(lengths),))]
    return np.dtype(fields)


def _uniform_records(data, pos, el):
    """(R,) structured records of ``el`` from ``pos`` if all have the first one's list lengths, else None.

    MeshError if an element without lists does not fit in the file.
    """
    n = el.size
    if not any(p.count is not None for p in el.props):
        size = _record_dtype(el, []).itemsize
        if pos + n * size > len(data):
            raise MeshError(f"the PLY header announces {n} '{el.name}' records but the file holds "
                            f"{(len(data) - pos) // size if size else 0} (truncated?)")
        return np.frombuffer(data, dtype=_record_dtype(el, []), count=n, offset=pos)
    if n == 0:
        return None
    first = _walk(data, pos, el, lengths=True)
    dtype = _record_dtype(el, first)
    if pos + n * dtype.itemsize > len(data):
        return None
    rec = np.frombuffer(data, dtype=dtype, count=n, offset=pos)
    lists = [i for i, p in enumerate(el.props) if p.count is not None]
    same = all(np.all(rec[f"n{i}"] == length) for i, length in zip(lists, first))
    return rec if same else None


def _struct(dtype):
    """The struct.Struct reading one integer of numpy ``dtype``."""
    code = {1: "b", 2: "h", 4: "i", 8: "q"}[dtype.itemsize]
    return struct.Struct((">" if dtype.str[0] == ">" else "<") + (code.upper() if dtype.kind == "u" else code))


def _ends_early(el, record):
    """The MeshError for a binary body that ends inside record ``record`` (0-based) of ``el``."""
    return MeshError(f"the PLY header announces {el.size} '{el.name}' records but the file ends in record {record + 1}")


def _walk(data, pos, el, lengths=False):
    """The byte offset of each of el's binary records from ``pos`` (or, with ``lengths``, the list lengths of
    the first record).  The one Python loop of the readers, for lists whose lengths vary from record to record."""
    steps = [p.dtype.itemsize if p.count is None else (_struct(p.count), p.dtype.itemsize) for p in el.props]
    offsets = []
    for r in range(1 if lengths else el.size):
        offsets.append(pos)
        found = []
        for step in steps:
            if isinstance(step, int):
                pos += step
                continue
            code, item = step
            if pos + code.size > len(data):
                raise _ends_early(el, r)
            found.append(code.unpack_from(data, pos)[0])
            if found[-1] < 0:
                raise MeshError(f"{record_name(el.name, r)}: list length {found[-1]}")
            pos += code.size + found[-1] * item
        if pos > len(data):
            raise _ends_early(el, r)
    return found if lengths else offsets
