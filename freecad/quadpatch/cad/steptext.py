"""STEP AP214 text written from the assembly's BRep records, in numpy: no OpenCASCADE round trip.

Why: the shell is decided in numpy (:mod:`topology`, :mod:`breptext`); having
OpenCASCADE read it back and write STEP costs most of a conversion on big
meshes (reading the BRep text, its STEP translator) and holds the whole model
in memory twice.  The STEP entities are a direct transcription of the same
records -- one CARTESIAN_POINT per pole and vertex, one B_SPLINE_* per curve
and surface, EDGE_CURVE / ORIENTED_EDGE / EDGE_LOOP / ADVANCED_FACE per edge and
face, CLOSED_SHELL / OPEN_SHELL, MANIFOLD_SOLID_BREP -- so the file is exact by
construction: the numbers are the shortest decimal text that reads back as the
same double (``repr``).  Like OpenCASCADE's writer with
``write.surfacecurve.mode`` 0, no pcurves are written (every reader rebuilds
the iso-line pcurves), and degenerated edges (a collapsed side) are left out
of their loop, as STEP has no such edge.

Periodic surfaces become the equivalent unclamped non-periodic B-spline (the
first ``degree`` poles repeated after the last, the knot sequence continued
by one period): STEP has no periodic B-spline surface, and this form needs no
knot insertion.

Closed components are MANIFOLD_SOLID_BREPs, open ones go in one
SHELL_BASED_SURFACE_MODEL; the representation is the one that may hold them
(advanced B-rep, manifold surface, or a plain shape representation for both).
"""
from __future__ import annotations

import datetime
from typing import List, Tuple

import numpy as np

from .breptext import BrepText

_HEADER = (
    "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('QuadPatch B-spline surfaces'),'2;1');\n"
    "FILE_NAME('{name}','{stamp}',(''),(''),'QuadPatch STEP writer','QuadPatch','');\n"
    "FILE_SCHEMA(('AUTOMOTIVE_DESIGN {{ 1 0 10303 214 1 1 1 1 }}'));\nENDSEC;\nDATA;\n")
_PRODUCT = (
    "#1=APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#2);\n"
    "#2=APPLICATION_CONTEXT('core data for automotive mechanical design processes');\n"
    "#3=SHAPE_DEFINITION_REPRESENTATION(#4,#10);\n#4=PRODUCT_DEFINITION_SHAPE('','',#5);\n"
    "#5=PRODUCT_DEFINITION('design','',#6,#9);\n#6=PRODUCT_DEFINITION_FORMATION('','',#7);\n"
    "#7=PRODUCT('{name}','{name}','',(#8));\n#8=PRODUCT_CONTEXT('',#2,'mechanical');\n"
    "#9=PRODUCT_DEFINITION_CONTEXT('part definition',#2,'design');\n"
    "#11=PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#7));\n"
    "#12=(GEOMETRIC_REPRESENTATION_CONTEXT(3)GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#16))"
    "GLOBAL_UNIT_ASSIGNED_CONTEXT((#13,#14,#15))REPRESENTATION_CONTEXT('Context #1',"
    "'3D Context with UNIT and UNCERTAINTY'));\n"
    "#13=(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT(.MILLI.,.METRE.));\n"
    "#14=(NAMED_UNIT(*)PLANE_ANGLE_UNIT()SI_UNIT($,.RADIAN.));\n"
    "#15=(NAMED_UNIT(*)SI_UNIT($,.STERADIAN.)SOLID_ANGLE_UNIT());\n"
    "#16=UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE({tol}),#13,'distance_accuracy_value',"
    "'confusion accuracy');\n"
    "#17=CARTESIAN_POINT('',(0.,0.,0.));\n#18=DIRECTION('',(0.,0.,1.));\n#19=DIRECTION('',(1.,0.,0.));\n"
    "#20=AXIS2_PLACEMENT_3D('',#17,#18,#19);\n")
_FIRST_FREE = 21
#: The representation that may hold the items: solids, open shells, or both (a plain SHAPE_REPRESENTATION).
_REPRESENTATION = {"solids": "ADVANCED_BREP_SHAPE_REPRESENTATION", "shells": "MANIFOLD_SURFACE_SHAPE_REPRESENTATION",
                   "mixed": "SHAPE_REPRESENTATION"}


def _real(x: float) -> str:
    """A STEP REAL: Python's shortest round-trip text, with the point STEP requires."""
    t = repr(float(x))
    if "e" in t:
        mantissa, exponent = t.split("e")
        return (mantissa if "." in mantissa else mantissa + ".") + "E" + exponent
    return t if "." in t else t + "."


def _reals(values: np.ndarray) -> List[str]:
    """STEP REAL text of every value (1-D float64), one ``repr`` pass as BrepText does."""
    if len(values) == 0:
        return []
    out = str(values.tolist())[1:-1].split(", ")
    return [t if ("." in t and "e" not in t) else _real(float(t)) for t in out]


class _Ids:
    """Entity numbers handed out in order, and the lines that define them.

    Every distinct point is one CARTESIAN_POINT, shared by all that use it: an
    edge curve's poles are its faces' side poles (bit for bit, see
    breptext.round_to) and a vertex is a corner pole, so sharing them makes the
    file about a fifth shorter.  ``point_id`` maps a point's position in the
    number stream (the index of its x) to its entity.
    """

    def __init__(self, numbers: np.ndarray, starts: np.ndarray):
        """numbers: (N,) the BrepText number stream; starts: (P,) int, where every point used begins."""
        self.next = _FIRST_FREE
        self.lines: List[str] = []
        starts = np.unique(np.asarray(starts, dtype=np.int64))
        xyz = numbers[starts[:, None] + np.arange(3)] if len(starts) else np.zeros((0, 3))
        unique, inverse = np.unique(xyz, axis=0, return_inverse=True)
        reals = _reals(unique.ravel())
        self.lines.extend(f"#{_FIRST_FREE + k}=CARTESIAN_POINT('',({reals[3 * k]},{reals[3 * k + 1]},"
                          f"{reals[3 * k + 2]}));\n" for k in range(len(unique)))
        self.next += len(unique)
        self._starts = starts
        self._ids = _FIRST_FREE + np.asarray(inverse).ravel()

    def add(self, body: str) -> int:
        i = self.next
        self.next += 1
        self.lines.append(f"#{i}={body};\n")
        return i

    def points(self, start: int, count: int) -> List[int]:
        """Entity ids of ``count`` consecutive points whose first x is at ``start`` in the stream."""
        at = np.searchsorted(self._starts, start + 3 * np.arange(count))
        return self._ids[at].tolist()


def _point_starts(bt: BrepText) -> np.ndarray:
    """(P,) int: where, in the number stream, each point of every record begins."""
    out = [np.array([i for i, _ in bt.shapes["Ve"]], dtype=np.int64)]
    for head, start, end, _tail in bt.curves3d + bt.surfaces:
        kind = head.split()[0]
        if kind in ("7", "9"):
            out.append(np.arange(start, end, 3))
        elif kind == "1":                       # a plane: its origin
            out.append(np.array([start]))
    return np.concatenate(out)


def _knot_lists(text: str) -> Tuple[List[float], List[int]]:
    """(knots, mults) of a BRep knot line "k0 m0 k1 m1 ..."."""
    parts = text.split()
    return [float(k) for k in parts[0::2]], [int(m) for m in parts[1::2]]


def _flat(knots, mults) -> List[float]:
    return [k for k, m in zip(knots, mults) for _ in range(m)]


def _unperiodic(knots, mults, degree) -> List[float]:
    """Flat knots of the unclamped non-periodic form of a periodic B-spline (its poles then
    wrap by ``degree``): the periodic flat sequence continued by one period on each side."""
    period = knots[-1] - knots[0]
    core = _flat(knots[:-1], mults[:-1])            # one period: as many knots as poles
    n = len(core)
    ext = [core[i % n] + period * (i // n) for i in range(-degree, n + degree + 1)]
    # the first pole's basis function starts at the first knot of the period
    return ext


def _mult_text(flat: List[float]) -> Tuple[str, str]:
    """('(m0,m1,...)', '(k0,k1,...)') of a flat knot sequence."""
    knots, mults = [], []
    for k in flat:
        if knots and k == knots[-1]:
            mults[-1] += 1
        else:
            knots.append(k)
            mults.append(1)
    return "(" + ",".join(map(str, mults)) + ")", "(" + ",".join(_real(k) for k in knots) + ")"


def _curve(ids: _Ids, reals, record) -> int:
    """B_SPLINE_CURVE_WITH_KNOTS of a BRep curve record ("7 rational periodic degree poles knots")."""
    head, start, _end, tail = record
    fields = head.split()
    if fields[0] != "7" or fields[1] != "0" or fields[2] != "0":
        raise ValueError(f"a 3D curve kind the STEP writer does not know: {head.strip()!r}")
    degree, count = int(fields[3]), int(fields[4])
    knots, mults = _knot_lists(tail)
    poles = ids.points(start, count)
    m, k = _mult_text(_flat(knots, mults))
    return ids.add(f"B_SPLINE_CURVE_WITH_KNOTS('',{degree},({','.join(f'#{p}' for p in poles)}),"
                   f".UNSPECIFIED.,.F.,.F.,{m},{k},.UNSPECIFIED.)")


def _bspline_surface(ids: _Ids, reals, head, start, tail) -> int:
    """B_SPLINE_SURFACE_WITH_KNOTS of a BRep record "9 urat vrat uper vper udeg vdeg nu nv nuk nvk"."""
    f = [int(x) for x in head.split()[1:10]]
    _, _, uper, vper, udeg, vdeg, nu, nv, _ = f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]
    lines = tail.strip().split("\n")
    uk, um = _knot_lists(lines[0])
    vk, vm = _knot_lists(lines[1])
    grid = np.arange(nu * nv).reshape(nu, nv)
    if uper:
        grid = np.concatenate([grid, grid[:udeg]], axis=0)
    if vper:
        grid = np.concatenate([grid, grid[:, :vdeg]], axis=1)
    point_ids = ids.points(start, nu * nv)
    rows = ",".join("(" + ",".join(f"#{point_ids[j]}" for j in row) + ")" for row in grid.tolist())
    ufl = _unperiodic(uk, um, udeg) if uper else _flat(uk, um)
    vfl = _unperiodic(vk, vm, vdeg) if vper else _flat(vk, vm)
    umt, ukt = _mult_text(ufl)
    vmt, vkt = _mult_text(vfl)
    return ids.add(f"B_SPLINE_SURFACE_WITH_KNOTS('',{udeg},{vdeg},({rows}),.UNSPECIFIED.,"
                   f"{'.T.' if uper else '.F.'},{'.T.' if vper else '.F.'},.F.,{umt},{vmt},{ukt},{vkt},"
                   ".UNSPECIFIED.)")


def _plane(ids: _Ids, reals, start) -> int:
    o = ids.points(start, 1)[0]
    z = ids.add(f"DIRECTION('',({reals[start + 3]},{reals[start + 4]},{reals[start + 5]}))")
    x = ids.add(f"DIRECTION('',({reals[start + 6]},{reals[start + 7]},{reals[start + 8]}))")
    return ids.add(f"PLANE('',#{ids.add(f'AXIS2_PLACEMENT_3D({chr(39) * 2},#{o},#{z},#{x})')})")


def _surface(ids: _Ids, reals, record) -> int:
    head, start, _end, tail = record
    kind = head.split()[0]
    if kind == "9":
        return _bspline_surface(ids, reals, head, start, tail)
    if kind == "1":
        return _plane(ids, reals, start)
    raise ValueError(f"a surface kind the STEP writer does not know: {head.strip()!r}")


def _topology(ids: _Ids, bt: BrepText, reals, curve_ids, surface_ids, root, marker) -> Tuple[List[int], str]:
    """The shells' entities; returns (top-level item ids, "solids" | "shells" | "mixed")."""
    vertex = [ids.add(f"VERTEX_POINT('',#{ids.points(i, 1)[0]})") for i, _ in bt.shapes["Ve"]]
    edge = []
    for curve, _first, _last, v0, v1, _pcs, _seams in bt.shapes["Ed"]:
        if curve == marker:
            edge.append(None)
            continue
        edge.append(ids.add(f"EDGE_CURVE('',#{vertex[v0[1]]},#{vertex[v1[1]]},#{curve_ids[curve]},.T.)"))
    loops = []
    for edges, _closed in bt.shapes["Wi"]:
        oriented = [ids.add(f"ORIENTED_EDGE('',*,*,#{edge[e[1]]},{'.T.' if fwd else '.F.'})")
                    for e, fwd in edges if edge[e[1]] is not None]
        loops.append(ids.add(f"EDGE_LOOP('',({','.join(f'#{o}' for o in oriented)}))"))
    faces = bt.shapes["Fa"]

    def face(index, forward):
        surf, wire = faces[index]
        bound = ids.add(f"FACE_OUTER_BOUND('',#{loops[wire[1]]},.T.)")
        return ids.add(f"ADVANCED_FACE('',(#{bound}),#{surface_ids[surf]},{'.T.' if forward else '.F.'})")

    shells = []
    for members, closed in bt.shapes["Sh"]:
        fs = [face(f[1], fwd) for f, fwd in members]
        shells.append(ids.add(f"{'CLOSED_SHELL' if closed else 'OPEN_SHELL'}('',({','.join(f'#{x}' for x in fs)}))"))
    kind, index = root
    tops = [root] if kind != "Co" else list(bt.shapes["Co"][index])
    items = [ids.add(f"MANIFOLD_SOLID_BREP('',#{shells[bt.shapes['So'][i][1]]})") for k, i in tops if k == "So"]
    open_shells = [shells[i] for k, i in tops if k != "So"]
    if open_shells:
        items.append(ids.add(f"SHELL_BASED_SURFACE_MODEL('',({','.join(f'#{s}' for s in open_shells)}))"))
    return items, ("solids" if not open_shells else "shells" if len(items) == 1 else "mixed")


def step_text(bt: BrepText, root, name: str = "QuadPatch", marker_curve: int = 0,
              stamp: str = None) -> str:
    """The STEP AP214 file of the shape ``root`` of ``bt`` (a BrepText handle: solid, shell or compound).

    marker_curve: the 3D curve index (1-based) of degenerated edges, which are
    left out of their loops (0: none).  stamp: the FILE_NAME time stamp
    (default: now, UTC, to the second).
    """
    numbers = bt.numbers()
    reals = _reals(numbers)
    ids = _Ids(numbers, _point_starts(bt))
    curve_ids = {i + 1: _curve(ids, reals, rec) for i, rec in enumerate(bt.curves3d) if i + 1 != marker_curve}
    surface_ids = {i + 1: _surface(ids, reals, rec) for i, rec in enumerate(bt.surfaces)}
    items, content = _topology(ids, bt, reals, curve_ids, surface_ids, root, marker_curve)
    representation = _REPRESENTATION[content]
    safe = name.replace("'", "")
    stamp = stamp or datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    return "".join([_HEADER.format(name=safe, stamp=stamp),
                    _PRODUCT.format(name=safe, tol=_real(bt.tol)),
                    f"#10={representation}('',(#20,{','.join(f'#{i}' for i in items)}),#12);\n",
                    *ids.lines, "ENDSEC;\nEND-ISO-10303-21;\n"])
