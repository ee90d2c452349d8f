"""Writer of OpenCASCADE's native BRep text format ("CASCADE Topology V1").

Why a text writer instead of Part.Face / Part.Shell calls: FreeCAD's Python API
cannot make two edges share one vertex, nor attach a known pcurve to an edge,
so faces built one by one never share their edges and need tolerance sewing.
Here the topology is written exactly as intended -- one vertex per corner, one
edge per boundary segment with one exact pcurve per face that uses it -- and
OpenCASCADE's own reader (``Part.Shape.importBrepFromString``) turns it into a
shape in one C++ call.  The V1 format is read by every OpenCASCADE version that
FreeCAD 0.20, 0.21 and 1.0 ship with.

Shapes are numbered the way the format wants: sub-shapes are written before
the shapes that use them and referenced as ``N - position + 1``.

A B-spline surface with more spans along u than along v is written with u and v
exchanged (:meth:`BrepText.bspline_surface`), and so, as they are added, are the
pcurves on it, the wire of its face (reversed) and the face's orientation in its
shell: the same face, parametrised the other way, in the BRep text and in
everything read from these records (the STEP writer).  Why: OpenCASCADE's
default mass properties (``BRepGProp_Gauss``: FreeCAD's ``Shape.Volume``,
``Area`` and ``CenterOfMass``) integrate a face by Green's theorem along its
boundary, with one Gauss rule of at most 61 points (``math::GaussPointsMax``)
along each edge and one across the face in u (from its first u to the boundary
point), never split at knots.  Across a face of many u spans that is about one
point per span, tens of percents off on a long patch; with u the direction of
fewer spans, the rule across covers few spans.
"""
from __future__ import annotations

from functools import lru_cache
from typing import List, Sequence, Tuple

import numpy as np

TOL = 1e-7  # Precision::Confusion(), OpenCASCADE's default vertex/edge/face tolerance

_KINDS = ("Ve", "Ed", "Wi", "Fa", "Sh", "So", "Co")


def pole_quantum(diagonal: float, tol: float = TOL) -> float:
    """The power of ten that 3D poles are rounded to: short numbers in STEP, every promise kept.

    Why: a STEP file is mostly coordinates, and OpenCASCADE prints each with 13
    significant digits unless trailing zeros let it stop early.  Rounding a
    pole by at most q/2 per coordinate moves the surface by at most 0.87 q
    (the basis functions sum to one), so q <= 5e-10 of the bounding-box
    diagonal keeps every original vertex within 1e-9 of it, and q <= tol/100
    keeps each edge curve within tolerance of the faces beside it.  Vertices
    themselves are never rounded.
    """
    return power_of_ten_at_most(min(5e-10 * float(diagonal), float(tol) / 100.0))


def power_of_ten_at_most(bound: float) -> float:
    """The largest power of ten <= bound (0 for a bound that is not a positive number)."""
    if not bound > 0 or not np.isfinite(bound):
        return 0.0
    return float(10.0 ** np.floor(np.log10(bound)))


def round_to(P, q: float) -> np.ndarray:
    """P rounded to multiples of q: the one formula, so that equal poles rounded in different
    places (a face's side row and its edge curve's poles, where their knots agree) stay equal."""
    return np.round(np.asarray(P, dtype=np.float64) / q) * q


@lru_cache(maxsize=65536)
def _knots_text(knots: tuple, mults: tuple) -> str:
    return " ".join(f"{float(k)!r} {int(m)}" for k, m in zip(knots, mults))


def _knots(knots, mults) -> str:
    return _knots_text(tuple(knots), tuple(mults))


class BrepText:
    """Accumulates geometry and topology; :meth:`text` returns the file content.

    The numbers are written by :meth:`text`, all at once: each record keeps
    the text around its numbers and where they are in one stream of doubles,
    and the whole stream (~700k doubles for the bunny) goes through one
    ``repr`` pass (the shortest text that reads back as the same double)
    instead of one call per record.  The ``*_many`` methods add many records
    of one kind from one array.
    """

    def __init__(self, tol: float = TOL, quantum: float = 0.0):
        """quantum: 3D poles are rounded to multiples of it (0: written exactly), see pole_quantum."""
        self.tol = float(tol)
        self.quantum = float(quantum)
        # records: (text before, first number, end of numbers, text after)
        self.curves3d: List[tuple] = []
        self.curves2d: List[tuple] = []
        self.surfaces: List[tuple] = []
        self.shapes = {k: [] for k in _KINDS}
        self._arrays: List[np.ndarray] = []
        self._size = 0
        self.transposed = set()     # surfaces written with u and v exchanged (1-based, as referenced)
        self._lines = {}            # 2D line index -> (ox, oy, dx, dy)
        self._poles2d = {}          # 2D B-spline index -> its (2 p,) numbers in the stream
        self._exchanged2d = set()   # 2D curves whose u and v were exchanged (on an exchanged surface)

    def _num(self, a) -> Tuple[int, int]:
        """Queue the numbers of ``a`` (any shape, C order); returns their (start, end) in the stream."""
        a = np.asarray(a, dtype=np.float64).ravel()
        self._arrays.append(a)
        start = self._size
        self._size += len(a)
        return start, self._size

    # ---- geometry (indices are 1-based, as in the format) -------------------
    def rounded(self, P):
        """P rounded to the pole quantum (as it is when there is none)."""
        P = np.asarray(P, dtype=np.float64)
        return round_to(P, self.quantum) if self.quantum > 0 else P

    def bspline_curves_many(self, degrees, poles, counts, mults) -> int:
        """Curves whose poles are consecutive rows of ``poles`` (counts[i] rows each), knots 0, 1, ...

        Returns the index of the first; the others follow.
        """
        start, _ = self._num(self.rounded(poles))
        first = len(self.curves3d) + 1
        add = self.curves3d.append
        for d, c, m in zip(degrees, counts, mults):
            add((f"7 0 0  {d} {c} {len(m)}  ", start, start + 3 * c, f"\n {_knots(range(len(m)), m)}\n"))
            start += 3 * c
        return first

    def line2d(self, origin, direction) -> int:
        """A 2D line; ``direction`` must already be a unit vector (OCC normalises it)."""
        (ox, oy), (dx, dy) = origin, direction
        self.curves2d.append((f"1 {float(ox)!r} {float(oy)!r} {float(dx)!r} {float(dy)!r}\n", 0, 0, ""))
        self._lines[len(self.curves2d)] = (float(ox), float(oy), float(dx), float(dy))
        return len(self.curves2d)

    def bspline_curve2d(self, degree: int, poles, knots, mults) -> int:
        poles = np.array(poles, dtype=np.float64)          # a copy: exchanged in place if need be
        self.curves2d.append((f"7 0 0  {degree} {len(poles)} {len(knots)}  ", *self._num(poles),
                              f"\n {_knots(knots, mults)}\n"))
        self._poles2d[len(self.curves2d)] = self._arrays[-1]
        return len(self.curves2d)

    def _exchange_curve2d(self, index: int) -> None:
        """Exchange u and v of a 2D curve (once): it lies on an exchanged surface."""
        if index in self._exchanged2d:
            return
        self._exchanged2d.add(index)
        if index in self._lines:
            ox, oy, dx, dy = self._lines[index]
            self.curves2d[index - 1] = (f"1 {oy!r} {ox!r} {dy!r} {dx!r}\n", 0, 0, "")
        else:
            xy = self._poles2d[index].reshape(-1, 2)
            xy[:] = xy[:, ::-1].copy()

    def bspline_surface(self, net) -> int:
        """The net's poles are written as they are: the caller rounds them (netround.round_net for
        patches; rounding k * coarse again to the fine quantum would change last bits and lengthen
        the numbers).

        A net of more u spans than v spans is written with u and v exchanged
        (module docstring); the caller goes on in the net's own (u, v): the
        pcurves, wire and shell orientation given for it are exchanged here.
        """
        P = np.asarray(net.poles, dtype=np.float64)
        uk, um, vk, vm, up, vp = net.uknots, net.umults, net.vknots, net.vmults, net.uperiodic, net.vperiodic
        exchange = len(uk) > len(vk)
        if exchange:
            P = P.transpose(1, 0, 2)
            uk, um, vk, vm, up, vp = vk, vm, uk, um, vp, up
        self.surfaces.append((
            f"9 0 0 {int(up)} {int(vp)} {net.degree} {net.degree} "
            f"{P.shape[0]} {P.shape[1]} {len(uk)} {len(vk)}  ", *self._num(P),
            f"\n{_knots(uk, um)}\n{_knots(vk, vm)}\n"))
        if exchange:
            self.transposed.add(len(self.surfaces))
        return len(self.surfaces)

    def planes_many(self, origins, normals, xdirs, ydirs) -> int:
        """One plane per row of the (K, 3) arrays; returns the index of the first."""
        start, _ = self._num(np.concatenate([origins, normals, xdirs, ydirs], axis=1))
        first = len(self.surfaces) + 1
        self.surfaces.extend(("1 ", start + 12 * i, start + 12 * i + 12, "\n") for i in range(len(origins)))
        return first

    # ---- topology (handles are (kind, 0-based index)) -----------------------
    def _add(self, kind, data) -> Tuple[str, int]:
        self.shapes[kind].append(data)
        return kind, len(self.shapes[kind]) - 1

    def vertices_many(self, xyz) -> List[Tuple[str, int]]:
        """One vertex per row of the (K, 3) array; returns their handles."""
        start, _ = self._num(xyz)
        first = len(self.shapes["Ve"])
        self.shapes["Ve"].extend((start + 3 * i, start + 3 * i + 3) for i in range(len(xyz)))
        return [("Ve", first + i) for i in range(len(xyz))]

    def edge(self, curve: int, first: float, last: float, v_first, v_last,
             pcurves: Sequence[Tuple[int, int]] = (), seams: Sequence[Tuple[int, int, int]] = ()):
        """pcurves: (curve2d, surface) pairs; seams: (curve2d used FORWARD, curve2d used REVERSED, surface)."""
        if self.transposed:
            for pc, surf in pcurves:
                if surf in self.transposed:
                    self._exchange_curve2d(pc)
            swapped = []
            for pcf, pcr, surf in seams:
                if surf in self.transposed:     # its face's wire is reversed: the uses swap pcurves
                    self._exchange_curve2d(pcf)
                    self._exchange_curve2d(pcr)
                    pcf, pcr = pcr, pcf
                swapped.append((pcf, pcr, surf))
            seams = swapped
        return self._add("Ed", (curve, first, last, v_first, v_last, tuple(pcurves), tuple(seams)))

    def wire(self, edges: Sequence[Tuple[Tuple[str, int], bool]], closed=True):
        return self._add("Wi", (tuple(edges), closed))

    def face(self, surface: int, wire):
        """On an exchanged surface the wire runs the other way round in (u, v): it is reversed."""
        if surface in self.transposed:
            edges, closed = self.shapes["Wi"][wire[1]]
            self.shapes["Wi"][wire[1]] = (tuple((e, not fwd) for e, fwd in reversed(edges)), closed)
        return self._add("Fa", (surface, wire))

    def shell(self, faces: Sequence[Tuple[Tuple[str, int], bool]], closed: bool):
        """A face on an exchanged surface (its normal turned) is used the other way."""
        if self.transposed:
            faces = [(f, fwd != (self.shapes["Fa"][f[1]][0] in self.transposed)) for f, fwd in faces]
        return self._add("Sh", (tuple(faces), closed))

    def solid(self, shell):
        return self._add("So", shell)

    def compound(self, children):
        return self._add("Co", tuple(children))

    # ---- output -------------------------------------------------------------
    def numbers(self) -> np.ndarray:
        """(N,) float64: every queued number, in the order the records index them."""
        return np.concatenate(self._arrays) if self._size else np.zeros(0)

    def text(self, root) -> str:
        counts = [len(self.shapes[k]) for k in _KINDS]
        total = sum(counts)
        offset = {}
        pos = 0
        for k, c in zip(_KINDS, counts):
            offset[k] = pos
            pos += c

        def ref(handle, forward=True):
            kind, i = handle
            return f"{'+' if forward else '-'}{total - offset[kind] - i} 0"

        # str() of a list of floats is repr() of each, in one C loop
        reprs = str(np.concatenate(self._arrays).tolist())[1:-1].split(", ") if self._size else []
        join = " ".join

        out = ["\nCASCADE Topology V1, (c) Matra-Datavision\nLocations 0\n"]
        out.append(f"Curve2ds {len(self.curves2d)}\n")
        out.extend(a + join(reprs[i:j]) + b for a, i, j, b in self.curves2d)
        out.append(f"Curves {len(self.curves3d)}\n")
        out.extend(a + join(reprs[i:j]) + b for a, i, j, b in self.curves3d)
        out.append("Polygon3D 0\nPolygonOnTriangulations 0\n")
        out.append(f"Surfaces {len(self.surfaces)}\n")
        out.extend(a + join(reprs[i:j]) + b for a, i, j, b in self.surfaces)
        out.append("Triangulations 0\n\n")
        out.append(f"TShapes {total}\n")
        t = f"{self.tol!r}"
        for i, j in self.shapes["Ve"]:
            out.append(f"Ve\n{t}\n{join(reprs[i:j])}\n0 0\n\n0101101\n*\n")
        for curve, first, last, v0, v1, pcs, seams in self.shapes["Ed"]:
            rng = f"{first!r} {last!r}"
            lines = [f"Ed\n {t} 1 1 0\n1  {curve} 0 {rng}\n"]
            for pc, surf in pcs:
                lines.append(f"2  {pc} {surf} 0 {rng}\n")
            for pcf, pcr, surf in seams:
                lines.append(f"3  {pcf} {pcr}C0 {surf} 0 {rng}\n")
            lines.append(f"0\n\n0101000\n{ref(v0, True)} {ref(v1, False)} *\n")
            out.append("".join(lines))
        for edges, closed in self.shapes["Wi"]:
            body = " ".join(ref(e, fwd) for e, fwd in edges)
            out.append(f"Wi\n\n0101{int(closed)}00\n{body} *\n")
        for surf, wire in self.shapes["Fa"]:
            out.append(f"Fa\n0  {t} {surf} 0\n\n0101000\n{ref(wire)} *\n")
        for faces, closed in self.shapes["Sh"]:
            body = " ".join(ref(f, fwd) for f, fwd in faces)
            out.append(f"Sh\n\n0101{int(closed)}00\n{body} *\n")
        for shell in self.shapes["So"]:
            out.append(f"So\n\n0100000\n{ref(shell)} *\n")
        for children in self.shapes["Co"]:
            body = " ".join(ref(c) for c in children)
            out.append(f"Co\n\n0100000\n{body} *\n")
        out.append(f"\n{ref(root)} \n")
        return "".join(out)
