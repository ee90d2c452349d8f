"""The conversion report's measurements of a built shell, in numpy, from the BRep records the assembly wrote.

Why: measured by OpenCASCADE on the shape read back, the report's figures
(smoothness across edges, vertex distance, gaps, volume and area) cost more
than the conversion itself on big meshes, and OpenCASCADE's default mass
properties (``BRepGProp_Gauss``, what FreeCAD shows as ``Shape.Volume`` /
``Area``) take minutes on a many-face shell.  Everything here reads
``Assembly.brep`` -- the BrepText records: surfaces, 3D curves, pcurves,
edges, wires, faces and shells exactly as the BRep text and the STEP file hold
them, u and v already exchanged where the writer exchanged them -- so what is
measured is the file, not our intent, and no OpenCASCADE is needed.

* :func:`continuity`: the angle between the two faces' normals at 5 interior
  points of every BRep edge of two faces, as ``shared/tools/continuity.py``
  measures it, edges classed smooth or crease by the mesh (the crease rule).
* :func:`vertex_distance`: how far each original vertex is from its face,
  the face evaluated at the vertex's own parameters.
* :func:`edge_gap`: how far each edge's 3D curve is from the faces using it,
  each face evaluated through its pcurve at the same parameters.
* :func:`mass`: the exact volume and area (per Bezier cell quadrature) and
  the ones OpenCASCADE's default, non-adaptive rule gives (an emulation of
  ``BRepGProp_Gauss``, see :func:`_default_mass`).
* :func:`measure`: all of them from one reading of the records.

Every B-spline (surface, curve, pcurve) is turned into cubic Bezier pieces
once (:class:`_Pieces`, :class:`_Surfaces`); evaluation is then a lookup and a
Bernstein sum, vectorised over all points at once.

numpy + Python only: this module never imports FreeCAD.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict

import numpy as np

#: math::GaussPointsMax(): OpenCASCADE's Gauss rules have at most this many points.
GAUSS_POINTS_MAX = 61

#: An edge is a crease where the mesh bends by this much (degrees) across its nearest mesh edge.
CREASE_DEGREES = 30.0

#: Interior points per BRep edge at which continuity compares the normals (t = k / 6, k = 1 .. 5).
CONTINUITY_POINTS = 5

#: Gauss points per cell side for the exact volume and area: the volume's integrand is a
#: polynomial of degree 8 per parameter, exact from 5 points; the area's converges (see _cell_integrals).
AREA_ORDER = 8

#: Points evaluated at once (memory: about 400 bytes each).
CHUNK = 1 << 17

_S4 = np.arange(4) / 3.0


def _bernstein(s):
    """(N, 4) cubic Bernstein values and (N, 4) their derivatives at s (N,)."""
    s = np.asarray(s, dtype=np.float64)
    r = 1.0 - s
    b = np.stack([r * r * r, 3.0 * s * r * r, 3.0 * s * s * r, s * s * s], axis=-1)
    d = np.stack([-3.0 * r * r, 3.0 * r * (r - 2.0 * s), 3.0 * s * (2.0 * r - s), 3.0 * s * s], axis=-1)
    return b, d


#: Bezier poles of a cubic from its values at s = 0, 1/3, 2/3, 1.
_FROM_VALUES = np.linalg.inv(_bernstein(_S4)[0])


def _search(values, starts, ends, queries):
    """(N,) int: for each query, the last index j in [starts, ends) with values[j] <= query (starts if none).

    values: (K,) float, sorted within each range; starts, ends, queries: (N,).
    A vectorised binary search, exact (no offsets added to the values).
    """
    lo = np.asarray(starts, dtype=np.int64).copy()
    hi = np.asarray(ends, dtype=np.int64).copy()          # invariant: values[lo] <= q (or lo = start), q < values[hi]
    q = np.asarray(queries, dtype=np.float64)
    while True:
        active = hi - lo > 1
        if not active.any():
            return lo
        mid = (lo + hi) // 2
        le = values[np.minimum(mid, len(values) - 1)] <= q
        lo = np.where(active & le, mid, lo)
        hi = np.where(active & ~le, mid, hi)


def _basis(p, flat, r, t):
    """(N, p + 1) B-spline basis values of degree p at t (N,) in spans r (N,) of the knot vector flat (K,).

    The Cox-de Boor triangle (The NURBS Book, A2.2), run on all points at once;
    r is the global index in flat of the span's left knot.
    """
    N = np.ones((len(t), 1))
    for j in range(1, p + 1):
        left = t[:, None] - flat[r[:, None] + 1 - np.arange(1, j + 1)]       # left[k - 1] = t - U[r + 1 - k]
        right = flat[r[:, None] + np.arange(1, j + 1)] - t[:, None]          # right[k - 1] = U[r + k] - t
        nxt = np.zeros((len(t), j + 1))
        saved = np.zeros(len(t))
        for k in range(j):
            den = right[:, k] + left[:, j - k - 1]
            temp = np.divide(N[:, k], den, out=np.zeros(len(t)), where=den != 0)
            nxt[:, k] = saved + right[:, k] * temp
            saved = left[:, j - k - 1] * temp
        nxt[:, j] = saved
        N = nxt
    return N


@dataclass
class _Splines1D:
    """Many 1-D B-splines (one direction of a surface, or a curve), before conversion.

    degree : (n,) int; flat : (K,) float, every spline's full knot vector,
    spline c at flat[fstart[c]:fstart[c + 1]]; domain : (D,) float, its
    distinct knots from first to last (the spans converted), at
    domain[dstart[c]:dstart[c + 1]].
    """

    degree: np.ndarray
    flat: np.ndarray
    fstart: np.ndarray
    domain: np.ndarray
    dstart: np.ndarray


def _span_matrices(sp: _Splines1D):
    """Per span of every spline: (S, 4, 4) matrix M from its local poles to its cubic Bezier poles.

    Returns (M, first, owner): M[:, :, :p + 1] maps the span's p + 1 poles
    (local pole index first .. first + p) to the Bezier poles (rows), the rest
    is zero; owner (S,) the spline of each span.  The Bezier poles are those
    of the span's polynomial, found from its values at 4 points (exact for
    degree <= 3).
    """
    nd = np.diff(sp.dstart)
    owner = np.repeat(np.arange(len(nd)), np.maximum(nd - 1, 0))
    k = np.arange(len(owner)) + owner                                     # the span's left knot in domain
    left_knot = sp.domain[k]
    right_knot = sp.domain[k + 1]
    r = _search(sp.flat, sp.fstart[owner], sp.fstart[owner + 1], left_knot)
    p = sp.degree[owner]
    M = np.zeros((len(owner), 4, 4))
    for deg in np.unique(p).tolist():
        if deg > 3:
            raise ValueError(f"a B-spline of degree {deg}: only degrees up to 3 are measured")
        at = np.flatnonzero(p == deg)
        h = right_knot[at] - left_knot[at]
        t = left_knot[at, None] + h[:, None] * _S4[None, :]                 # (s, 4)
        N = _basis(deg, sp.flat, np.repeat(r[at], 4), t.ravel()).reshape(len(at), 4, deg + 1)
        M[at, :, :deg + 1] = np.einsum("ab,sbc->sac", _FROM_VALUES, N)
    first = r - sp.fstart[owner] - p
    return M, first, owner


@dataclass
class _Pieces:
    """Many B-spline curves as cubic Bezier pieces: curve c has spans dstart[c] - c .. dstart[c + 1] - c - 2.

    knots : (D,) float, every curve's distinct knots, curve c at knots[dstart[c]:dstart[c + 1]];
    poles : (S, 4, dim) float, the Bezier poles of every span.
    """

    knots: np.ndarray
    dstart: np.ndarray
    poles: np.ndarray

    def locate(self, ids, t):
        """(span (N,), local parameter s in [0, 1] (N,), span length (N,)) of curves ids (N,) at t (N,).

        A parameter on an interior knot belongs to the span after it (as in OpenCASCADE), the last knot to the last span.
        """
        ids = np.asarray(ids, dtype=np.int64)
        a, b = self.dstart[ids], self.dstart[ids + 1]
        j = np.minimum(_search(self.knots, a, b - 1, t), b - 2)
        h = self.knots[j + 1] - self.knots[j]
        return j - ids, (np.asarray(t, dtype=np.float64) - self.knots[j]) / h, h

    def value(self, ids, t):
        """(points (N, dim), derivatives (N, dim)) of curves ids (N,) at t (N,)."""
        span, s, h = self.locate(ids, t)
        b, d = _bernstein(s)
        P = self.poles[span]
        return np.einsum("na,nak->nk", b, P), np.einsum("na,nak->nk", d, P) / h[:, None]


def _pieces(degree, poles, pstart, sp: _Splines1D) -> _Pieces:
    """Curves of the given degrees (n,), poles (sum, dim) (curve c at poles[pstart[c]:pstart[c + 1]]) as pieces."""
    M, first, owner = _span_matrices(sp)
    idx = pstart[owner][:, None] + first[:, None] + np.arange(4)[None, :]
    local = poles[np.minimum(idx, len(poles) - 1)]                        # (S, 4, dim); M is 0 past degree + 1
    return _Pieces(knots=sp.domain, dstart=sp.dstart, poles=np.einsum("sab,sbk->sak", M, local))


def _knot_arrays(tails, counts):
    """(knots, mults) concatenated from BRep knot texts "k0 m0 k1 m1 ..." (one parse for all)."""
    if not tails:
        return np.zeros(0), np.zeros(0, np.int64)
    pairs = np.array(" ".join(tails).split(), dtype=np.float64).reshape(-1, 2)
    if len(pairs) != int(np.sum(counts)):
        raise ValueError("the BRep records' knot counts do not match their knot lists")
    return pairs[:, 0], pairs[:, 1].astype(np.int64)


def _offsets(counts) -> np.ndarray:
    """(n + 1,) int: where each of n consecutive runs of the given lengths (n,) starts, and the total last."""
    return np.concatenate([[0], np.cumsum(np.asarray(counts, dtype=np.int64))]).astype(np.int64)


def _periodic_flat(knots, mults, degree):
    """Flat knots of the unclamped form of a periodic B-spline, its poles then wrapping by degree.

    As OpenCASCADE lays them out (BSplCLib::KnotSequence): degree + 1 - m0 knots
    of the period before come first, so that pole 0 is the first pole of the first span.
    """
    period = knots[-1] - knots[0]
    core = np.repeat(knots[:-1], mults[:-1])
    n = len(core)
    lead = degree + 1 - int(mults[0])
    i = np.arange(-lead, n + 2 * degree + 1 - lead)
    return core[i % n] + period * (i // n)


def _splines(degrees, knots, mults, kstart, periodic=None) -> _Splines1D:
    """The _Splines1D of splines whose distinct knots and multiplicities are at knots[kstart[c]:kstart[c + 1]]."""
    degrees = np.asarray(degrees, dtype=np.int64)
    flat = np.repeat(knots, mults)
    fstart = _offsets(np.add.reduceat(mults, kstart[:-1]) if len(mults) else np.zeros(len(degrees), np.int64))
    if len(degrees) and len(kstart) > 1 and np.any(np.diff(kstart) == 0):
        raise ValueError("a B-spline record without knots")
    if periodic is not None and np.any(periodic):
        parts = []
        for c in range(len(degrees)):
            a, b = kstart[c], kstart[c + 1]
            if periodic[c]:
                parts.append(_periodic_flat(knots[a:b], mults[a:b], int(degrees[c])))
            else:
                parts.append(flat[fstart[c]:fstart[c + 1]])
        fstart = _offsets([len(q) for q in parts])
        flat = np.concatenate(parts)
    return _Splines1D(degree=degrees, flat=flat, fstart=fstart, domain=np.asarray(knots, dtype=np.float64),
                      dstart=np.asarray(kstart, dtype=np.int64))


@dataclass
class _Surfaces:
    """Every surface record: planes as they are, B-splines as cubic Bezier cells.

    plane : (ns,) bool; origin, normal, xdir, ydir : (ns, 3) float (planes only, else 0);
    bspline : (ns,) int, the B-spline number of each surface (-1 for a plane);
    per B-spline b: degree (nb, 2) int, periodic (nb, 2) bool, uknots / vknots its
    distinct knots (at uk[ukstart[b]:ukstart[b + 1]], likewise v), cstart (nb + 1,)
    and nsv (nb,): cell (i, j) of b is cells[cstart[b] + i * nsv[b] + j], cells (C, 4, 4, 3).
    """

    plane: np.ndarray
    origin: np.ndarray
    normal: np.ndarray
    xdir: np.ndarray
    ydir: np.ndarray
    bspline: np.ndarray
    degree: np.ndarray
    periodic: np.ndarray
    uk: np.ndarray
    ukstart: np.ndarray
    vk: np.ndarray
    vkstart: np.ndarray
    cstart: np.ndarray
    nsv: np.ndarray
    cells: np.ndarray

    def evaluate(self, sids, u, v):
        """(points, d/du, d/dv), each (N, 3), of surfaces sids (N,) at (u, v) (N,) each."""
        sids = np.asarray(sids, dtype=np.int64)
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        P, Su, Sv = (np.empty((len(sids), 3)) for _ in range(3))
        pl = self.plane[sids]
        if pl.any():
            s = sids[pl]
            Su[pl], Sv[pl] = self.xdir[s], self.ydir[s]
            P[pl] = self.origin[s] + u[pl, None] * self.xdir[s] + v[pl, None] * self.ydir[s]
        at = np.flatnonzero(~pl)
        for c0 in range(0, len(at), CHUNK):
            c = at[c0:c0 + CHUNK]
            P[c], Su[c], Sv[c] = self._bspline(self.bspline[sids[c]], u[c], v[c])
        return P, Su, Sv

    def _bspline(self, b, u, v):
        """(P, Su, Sv) (N, 3) of B-splines b (N,) at (u, v): their Bezier cell's Bernstein sums."""
        iu = np.minimum(_search(self.uk, self.ukstart[b], self.ukstart[b + 1] - 1, u), self.ukstart[b + 1] - 2)
        iv = np.minimum(_search(self.vk, self.vkstart[b], self.vkstart[b + 1] - 1, v), self.vkstart[b + 1] - 2)
        hu = self.uk[iu + 1] - self.uk[iu]
        hv = self.vk[iv + 1] - self.vk[iv]
        bu, du = _bernstein((u - self.uk[iu]) / hu)
        bv, dv = _bernstein((v - self.vk[iv]) / hv)
        C = self.cells[self.cstart[b] + (iu - self.ukstart[b]) * self.nsv[b] + (iv - self.vkstart[b])]
        Cv = np.einsum("na,nabk->nbk", bu, C)
        Cdu = np.einsum("na,nabk->nbk", du, C)
        P = np.einsum("nb,nbk->nk", bv, Cv)
        Su = np.einsum("nb,nbk->nk", bv, Cdu) / hu[:, None]
        Sv = np.einsum("nb,nbk->nk", dv, Cv) / hv[:, None]
        return P, Su, Sv


def _surfaces(bt, numbers) -> _Surfaces:
    """The surface records of BrepText ``bt`` read into :class:`_Surfaces`."""
    ns = len(bt.surfaces)
    heads = [rec[0].split() for rec in bt.surfaces]
    plane = np.array([h[0] == "1" for h in heads], dtype=bool)
    bad = [h[0] for h in heads if h[0] not in ("1", "9")]
    if bad:
        raise ValueError(f"a surface kind the measurements do not know: {bad[0]!r}")
    frame = np.zeros((ns, 12))
    pi = np.flatnonzero(plane)
    if len(pi):
        st = np.array([bt.surfaces[i][1] for i in pi], dtype=np.int64)
        frame[pi] = numbers[st[:, None] + np.arange(12)]
    bi = np.flatnonzero(~plane)
    bspline = np.full(ns, -1, np.int64)
    bspline[bi] = np.arange(len(bi))
    f = np.array([[int(x) for x in heads[i][1:11]] for i in bi], dtype=np.int64).reshape(-1, 10)
    # fields: urational vrational uperiodic vperiodic udegree vdegree nu nv nuknots nvknots
    if len(f) and (f[:, 0].any() or f[:, 1].any()):
        raise ValueError("a rational B-spline surface: the measurements take polynomial ones only")
    tails = [bt.surfaces[i][3].strip().split("\n") for i in bi]
    uk, um = _knot_arrays([t[0] for t in tails], f[:, 8])
    vk, vm = _knot_arrays([t[1] for t in tails], f[:, 9])
    ukstart, vkstart = _offsets(f[:, 8]), _offsets(f[:, 9])
    usp = _splines(f[:, 4], uk, um, ukstart, f[:, 2].astype(bool))
    vsp = _splines(f[:, 5], vk, vm, vkstart, f[:, 3].astype(bool))
    Mu, fu, ou = _span_matrices(usp)
    Mv, fv, ov = _span_matrices(vsp)
    nsu, nsv = f[:, 8] - 1, f[:, 9] - 1
    cstart = _offsets(nsu * nsv)
    cb = np.repeat(np.arange(len(bi)), nsu * nsv)
    local = np.arange(len(cb)) - cstart[cb]
    us = (ukstart[cb] - cb) + local // np.maximum(nsv[cb], 1)
    vs = (vkstart[cb] - cb) + local % np.maximum(nsv[cb], 1)
    pstart = np.array([bt.surfaces[i][1] for i in bi], dtype=np.int64)
    nu, nv = f[:, 6], f[:, 7]
    rows = (fu[us][:, None] + np.arange(4)) % nu[cb][:, None]            # (C, 4); M is 0 past the degree
    cols = (fv[vs][:, None] + np.arange(4)) % nv[cb][:, None]
    at = (pstart[cb][:, None, None] + 3 * (rows[:, :, None] * nv[cb][:, None, None] + cols[:, None, :]))
    local_poles = numbers[at[..., None] + np.arange(3)]                  # (C, 4, 4, 3)
    n_c = len(cb)
    rows_u = np.matmul(Mu[us], local_poles.reshape(n_c, 4, 12)).reshape(n_c, 4, 4, 3)   # (C, a, d, k)
    cells = np.matmul(rows_u.transpose(0, 1, 3, 2), Mv[vs].transpose(0, 2, 1)[:, None]).transpose(0, 1, 3, 2)
    return _Surfaces(plane=plane, origin=frame[:, 0:3], normal=frame[:, 3:6], xdir=frame[:, 6:9],
                     ydir=frame[:, 9:12], bspline=bspline, degree=f[:, 4:6], periodic=f[:, 2:4].astype(bool),
                     uk=uk, ukstart=ukstart, vk=vk, vkstart=vkstart, cstart=cstart, nsv=nsv, cells=cells)


@dataclass
class _Shape:
    """The BRep records of one assembly, read once for every measurement.

    vertices : (nv, 3) float; surfaces : :class:`_Surfaces`; curves : the 3D curves
    (0-based record order) as :class:`_Pieces`; line : (n2,) bool, the 2D curves that
    are lines, with line_o / line_d (n2, 2) their origin and direction, the others in
    pcurves (their number among the B-spline ones: pc_index (n2,), -1 for lines), pc_order (n2,)
    the Gauss order OpenCASCADE's default mass properties give each;
    edge arrays (E,): curve, first, last, v0, v1 (vertex numbers), degenerated, n_uses;
    use_surf, use_pc (E, 2): the surface and 2D curve of each of its (at most two) uses,
    -1 past n_uses (a seam: its surface twice, the forward use first); faces in shell
    order, as Assembly.face_patch lists them: face_surface, face_forward, face_closed
    (in a closed shell) (F,); their wires: face f's edge uses are wire_start[f] ..
    wire_start[f + 1] - 1 of wire_edge, wire_fwd (W,) and wire_pc (W,), the use's
    pcurve on that face.
    """

    vertices: np.ndarray
    surfaces: _Surfaces
    curves: _Pieces
    line: np.ndarray
    line_o: np.ndarray
    line_d: np.ndarray
    pcurves: _Pieces
    pc_index: np.ndarray
    pc_order: np.ndarray
    curve: np.ndarray
    first: np.ndarray
    last: np.ndarray
    v0: np.ndarray
    v1: np.ndarray
    degenerated: np.ndarray
    use_surf: np.ndarray
    use_pc: np.ndarray
    n_uses: np.ndarray
    face_surface: np.ndarray
    face_forward: np.ndarray
    face_closed: np.ndarray
    wire_start: np.ndarray
    wire_edge: np.ndarray
    wire_fwd: np.ndarray
    wire_pc: np.ndarray

    def pcurve(self, ids, t):
        """(uv (N, 2), d uv / dt (N, 2)) of 2D curves ids (N,) (0-based) at t (N,)."""
        ids = np.asarray(ids, dtype=np.int64)
        t = np.asarray(t, dtype=np.float64)
        uv = np.empty((len(ids), 2))
        duv = np.empty((len(ids), 2))
        ln = self.line[ids]
        o, d = self.line_o[ids[ln]], self.line_d[ids[ln]]
        uv[ln, 0] = o[:, 0] + t[ln] * d[:, 0]              # gp_Lin2d::Value, term for term
        uv[ln, 1] = o[:, 1] + t[ln] * d[:, 1]
        duv[ln] = d
        if (~ln).any():
            uv[~ln], duv[~ln] = self.pcurves.value(self.pc_index[ids[~ln]], t[~ln])
        return uv, duv


def _curve_records(records, numbers, dim):
    """Degrees (n,), poles ((sum, dim)), pole offsets and :class:`_Splines1D` of B-spline curve records."""
    heads = [rec[0].split() for rec in records]
    for h in heads:
        if h[0] != "7" or h[1] != "0" or h[2] != "0":
            raise ValueError(f"a curve kind the measurements do not know: {' '.join(h[:3])!r}")
    deg = np.array([int(h[3]) for h in heads], dtype=np.int64)
    npoles = np.array([int(h[4]) for h in heads], dtype=np.int64)
    nk = np.array([int(h[5]) for h in heads], dtype=np.int64)
    knots, mults = _knot_arrays([rec[3] for rec in records], nk)
    starts = np.array([rec[1] for rec in records], dtype=np.int64)
    rows = np.repeat(starts, npoles) + dim * (np.arange(int(npoles.sum())) - np.repeat(_offsets(npoles)[:-1], npoles))
    poles = numbers[rows[:, None] + np.arange(dim)] if len(rows) else np.zeros((0, dim))
    return deg, poles, _offsets(npoles), _splines(deg, knots, mults, _offsets(nk))


def _curves_2d(bt, numbers):
    """(line (n2,), origins (n2, 2), directions (n2, 2), B-spline pieces, pc_index (n2,)) of the 2D curves."""
    n2 = len(bt.curves2d)
    line = np.array([rec[0].startswith("1 ") for rec in bt.curves2d], dtype=bool)
    od = np.zeros((n2, 4))
    li = np.flatnonzero(line)
    if len(li):
        od[li] = np.array(" ".join(bt.curves2d[i][0][2:] for i in li.tolist()).split(), dtype=np.float64).reshape(-1, 4)
    others = np.flatnonzero(~line).tolist()
    pc_index = np.full(n2, -1, np.int64)
    pc_index[others] = np.arange(len(others))
    deg, poles, pstart, sp = _curve_records([bt.curves2d[i] for i in others], numbers, 2)
    # BRepGProp_Face::IntegrationOrder: 2 N points, N = 2 for a line, (degree + 1) * spans for a B-spline
    order = np.full(n2, 4, np.int64)
    order[others] = np.maximum(4, 2 * (deg + 1) * (np.diff(sp.dstart) - 1))
    return line, od[:, :2], od[:, 2:], _pieces(deg, poles, pstart, sp), pc_index, order


def _faces_in_order(bt, root):
    """[(face record, forward, shell record)] of every face under root, in the order the shells list them."""
    kind, index = root
    if kind == "Co":
        out = []
        for child in bt.shapes["Co"][index]:
            out.extend(_faces_in_order(bt, child))
        return out
    if kind == "So":
        return _faces_in_order(bt, bt.shapes["So"][index])
    if kind == "Sh":
        return [(f[1], bool(fwd), index) for f, fwd in bt.shapes["Sh"][index][0]]
    if kind == "Fa":
        return [(index, True, -1)]
    raise ValueError(f"a root shape of kind {kind!r}: the measurements take faces, shells, solids or compounds")


def read_shape(asm) -> _Shape:
    """The BRep records of an :class:`~freecad.quadpatch.cad.topology.Assembly` (``asm.brep``, ``asm.root``) read once."""
    bt = asm.brep
    numbers = bt.numbers()
    ve = np.array([s for s, _ in bt.shapes["Ve"]], dtype=np.int64)
    vertices = numbers[ve[:, None] + np.arange(3)] if len(ve) else np.zeros((0, 3))
    deg, poles, pstart, sp = _curve_records(bt.curves3d, numbers, 3)
    curves = _pieces(deg, poles, pstart, sp)
    line, lo, ld, pcs, pc_index, pc_order = _curves_2d(bt, numbers)
    marker = int(getattr(asm, "marker_curve", 0) or 0)
    E = bt.shapes["Ed"]
    curve = np.array([e[0] for e in E], dtype=np.int64) - 1
    use_surf = np.full((len(E), 2), -1, np.int64)
    use_pc = np.full((len(E), 2), -1, np.int64)
    n_uses = np.zeros(len(E), np.int64)
    for i, e in enumerate(E):
        u = [(surf, pc) for pc, surf in e[5]] + [x for pcf, pcr, surf in e[6] for x in ((surf, pcf), (surf, pcr))]
        if len(u) > 2:
            raise ValueError(f"BRep edge {i} has {len(u)} pcurves: the measurements take at most two")
        n_uses[i] = len(u)
        for k, (surf, pc) in enumerate(u):
            use_surf[i, k], use_pc[i, k] = surf - 1, pc - 1
    order = _faces_in_order(bt, asm.root)
    if len(order) != len(asm.face_patch):
        raise ValueError(f"the records hold {len(order)} faces, the assembly lists {len(asm.face_patch)}")
    faces = bt.shapes["Fa"]
    face_surface = np.array([faces[i][0] - 1 for i, _, _ in order], dtype=np.int64)
    wires = [bt.shapes["Wi"][faces[i][1][1]][0] for i, _, _ in order]
    wire_start = _offsets([len(w) for w in wires])
    wire_edge = np.array([e[1] for w in wires for e, _ in w], dtype=np.int64)
    wire_fwd = np.array([bool(fwd) for w in wires for _, fwd in w], dtype=bool)
    s = np.repeat(face_surface, np.diff(wire_start))
    on0, on1 = use_surf[wire_edge, 0] == s, use_surf[wire_edge, 1] == s
    wire_pc = np.where(on0 & on1, np.where(wire_fwd, use_pc[wire_edge, 0], use_pc[wire_edge, 1]),
                       np.where(on0, use_pc[wire_edge, 0], use_pc[wire_edge, 1]))
    return _Shape(
        vertices=vertices, surfaces=_surfaces(bt, numbers), curves=curves, line=line, line_o=lo, line_d=ld,
        pcurves=pcs, pc_index=pc_index, pc_order=pc_order, curve=curve,
        first=np.array([e[1] for e in E], dtype=np.float64), last=np.array([e[2] for e in E], dtype=np.float64),
        v0=np.array([e[3][1] for e in E], dtype=np.int64), v1=np.array([e[4][1] for e in E], dtype=np.int64),
        degenerated=curve == marker - 1 if marker else np.zeros(len(E), bool), use_surf=use_surf, use_pc=use_pc,
        n_uses=n_uses, face_surface=face_surface, face_forward=np.array([fwd for _, fwd, _ in order], dtype=bool),
        face_closed=np.array([sh >= 0 and bool(bt.shapes["Sh"][sh][1]) for _, _, sh in order], dtype=bool),
        wire_start=wire_start, wire_edge=wire_edge, wire_fwd=wire_fwd, wire_pc=wire_pc)


def _surface_knots(surfaces: _Surfaces, s: int):
    """(u knots, v knots) of B-spline surface s: its grid lines' parameters."""
    b = int(surfaces.bspline[s])
    return (surfaces.uk[surfaces.ukstart[b]:surfaces.ukstart[b + 1]],
            surfaces.vk[surfaces.vkstart[b]:surfaces.vkstart[b + 1]])


def vertex_distance(asm, dec, shape=None) -> float:
    """Largest distance of an original vertex from the face it belongs to (model units).

    A patch's grid vertex (i, j) is where its surface has the i-th u knot and
    the j-th v knot (the other way round on a surface the writer exchanged);
    a triangle face's corner is on its plane, or at a corner of its net.
    ``shape``: the records already read (:func:`read_shape`), else read from asm.
    """
    sh = shape if shape is not None else read_shape(asm)
    V = np.asarray(dec.vertices, dtype=np.float64)
    transposed = asm.brep.transposed
    sids, us, vs, want = [], [], [], []
    for fi, p in enumerate(asm.face_patch):
        if p < 0:
            continue
        s = int(sh.face_surface[fi])
        g = np.asarray(dec.patches[p].grid, dtype=np.int64)
        uk, vk = _surface_knots(sh.surfaces, s)
        if (s + 1) in transposed:
            g = g.T
        if g.shape != (len(uk), len(vk)):
            raise ValueError(f"patch {p}: its grid {g.shape} is not its surface's knot grid ({len(uk)}, {len(vk)})")
        sids.append(np.full(g.size, s))
        us.append(np.repeat(uk, len(vk)))
        vs.append(np.tile(vk, len(uk)))
        want.append(g.ravel())
    worst = 0.0
    if sids:
        P, _, _ = sh.surfaces.evaluate(np.concatenate(sids), np.concatenate(us), np.concatenate(vs))
        worst = float(np.linalg.norm(P - V[np.concatenate(want)], axis=1).max())
    tri = np.array([(fi, t) for fi, t in enumerate(asm.face_triangle) if t >= 0], dtype=np.int64).reshape(-1, 2)
    if len(tri):
        s = sh.face_surface[tri[:, 0]]
        X = V[np.asarray(dec.triangles, dtype=np.int64)[tri[:, 1]]]                     # (k, 3, 3)
        pl = sh.surfaces.plane[s]
        if pl.any():
            sp = s[pl]
            off = np.einsum("kcd,kd->kc", X[pl] - sh.surfaces.origin[sp][:, None], sh.surfaces.normal[sp])
            worst = max(worst, float(np.abs(off).max()))
        if (~pl).any():
            sb = s[~pl]
            cu = np.array([0.0, 1.0, 1.0, 0.0])
            cv = np.array([0.0, 0.0, 1.0, 1.0])
            # (0, 1) and (1, 1) are both C on a net with a collapsed side; each vertex is at one of the 4 corners
            lo_u = np.array([_surface_knots(sh.surfaces, int(x))[0][[0, -1]] for x in sb])
            lo_v = np.array([_surface_knots(sh.surfaces, int(x))[1][[0, -1]] for x in sb])
            U = lo_u[:, 0, None] + cu * (lo_u[:, 1] - lo_u[:, 0])[:, None]
            W = lo_v[:, 0, None] + cv * (lo_v[:, 1] - lo_v[:, 0])[:, None]
            P, _, _ = sh.surfaces.evaluate(np.repeat(sb, 4), U.ravel(), W.ravel())
            d = np.linalg.norm(X[~pl][:, :, None, :] - P.reshape(-1, 4, 3)[:, None, :, :], axis=3)
            worst = max(worst, float(d.min(axis=2).max()))
    return worst


def _span_samples(pieces: _Pieces, curves, per_span: int):
    """(curve (N,), t (N,), which (N,)): per_span points inside every span of the given curves (n,)
    (at (k + 1) / (per_span + 1) of it), which: the position in curves of each point's curve."""
    curves = np.asarray(curves, dtype=np.int64)
    nsp = pieces.dstart[curves + 1] - pieces.dstart[curves] - 1
    c = np.repeat(curves, nsp)
    j = pieces.dstart[c] + np.arange(len(c)) - np.repeat(_offsets(nsp)[:-1], nsp)      # the span's left knot
    frac = (np.arange(per_span) + 1.0) / (per_span + 1.0)
    t = pieces.knots[j][:, None] + (pieces.knots[j + 1] - pieces.knots[j])[:, None] * frac
    return np.repeat(c, per_span), t.ravel(), np.repeat(np.repeat(np.arange(len(curves)), nsp), per_span)


def edge_gap(asm, samples: int = 2, shape=None) -> float:
    """Largest distance between an edge's 3D curve and a face using it, or between two faces along it.

    At ``samples`` points inside every span of every edge (degenerated ones
    aside), each face is evaluated at the edge's pcurve point of the same
    parameter; faces that share their edges exactly give rounding only.
    """
    sh = shape if shape is not None else read_shape(asm)
    edges = np.flatnonzero(~sh.degenerated & (sh.curve >= 0))
    if not len(edges):
        return 0.0
    curve, t, which = _span_samples(sh.curves, sh.curve[edges], samples)
    C, _ = sh.curves.value(curve, t)
    worst = 0.0
    face_pts = []
    for k in range(2):
        at = (sh.n_uses[edges] > k)[which]
        pts = np.full((len(t), 3), np.nan)
        if at.any():
            uv, _ = sh.pcurve(sh.use_pc[edges, k][which[at]], t[at])
            pts[at], _, _ = sh.surfaces.evaluate(sh.use_surf[edges, k][which[at]], uv[:, 0], uv[:, 1])
            worst = max(worst, float(np.linalg.norm(pts[at] - C[at], axis=1).max()))
        face_pts.append(pts)
    both = ~np.isnan(face_pts[1][:, 0])
    if both.any():
        worst = max(worst, float(np.linalg.norm(face_pts[0][both] - face_pts[1][both], axis=1).max()))
    return worst


@dataclass
class _MeshCreases:
    """The mesh's edges and how much it bends across each, for the crease rule.

    ends : (e, 2) int, every mesh edge (lower vertex first); mid : (e, 3) float their midpoints;
    bend : (e,) float, degrees between the normals of its two triangles (180 unless it has two);
    inc_start (nv + 1,), inc : the edges at each vertex (vertex v: inc[inc_start[v]:inc_start[v + 1]]).
    """

    ends: np.ndarray
    mid: np.ndarray
    bend: np.ndarray
    inc_start: np.ndarray
    inc: np.ndarray


def _mesh_creases(V, T) -> _MeshCreases:
    """The crease data of a mesh, as continuity.py computes it (unit normals, +1e-300, no winding fix)."""
    T = np.asarray(T, dtype=np.int64)
    N = np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]])
    N /= np.linalg.norm(N, axis=1)[:, None] + 1e-300
    a = T[:, [0, 1, 2]].ravel()
    b = T[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * len(V) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    uniq, first, count = np.unique(key[order], return_index=True, return_counts=True)
    tri = order // 3
    bend = np.full(len(uniq), 180.0)
    two = count == 2
    n1, n2 = N[tri[first[two]]], N[tri[first[two] + 1]]
    bend[two] = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n1, n2), -1.0, 1.0)))
    ends = np.stack([uniq // len(V), uniq % len(V)], axis=1)
    inc_v = ends.ravel()
    inc_order = np.argsort(inc_v, kind="stable")
    inc_start = np.searchsorted(inc_v[inc_order], np.arange(len(V) + 1))
    return _MeshCreases(ends=ends, mid=(V[ends[:, 0]] + V[ends[:, 1]]) / 2, bend=bend, inc_start=inc_start,
                        inc=inc_order // 2)


def _nearest_bend(mc: _MeshCreases, a, b, points):
    """(N,) float: the bend at the mesh edge whose midpoint is nearest to each point (N, 3) on mesh edge (a, b).

    continuity.py takes the nearest midpoint of all; the candidates here are
    the edges at either end of the edge the point lies on, which hold it.
    """
    na = mc.inc_start[a + 1] - mc.inc_start[a]
    nb = mc.inc_start[b + 1] - mc.inc_start[b]
    cnt = na + nb
    grp = np.repeat(np.arange(len(a)), cnt)
    k = np.arange(len(grp)) - np.repeat(_offsets(cnt)[:-1], cnt)
    from_a = k < na[grp]
    pos = np.where(from_a, mc.inc_start[a][grp] + k, mc.inc_start[b][grp] + k - na[grp])
    cand = mc.inc[pos]
    diff = mc.mid[cand] - points[grp]
    d = np.einsum("ij,ij->i", diff, diff)
    starts = _offsets(cnt)[:-1]
    low = np.minimum.reduceat(d, starts)
    hit = np.flatnonzero(d == low[grp])
    _, first = np.unique(grp[hit], return_index=True)                   # the first candidate at the least distance
    return mc.bend[cand[hit[first]]]


KINDS = ("patch-patch", "patch-triangle", "triangle-triangle")


@dataclass
class EdgeBreaks:
    """The normal break along every BRep edge of two faces (one row per such edge).

    edge : (n,) int, the BRep edge record; kind : (n,) int, index into KINDS;
    t : (n, 5) float, the edge parameters sampled; points : (n, 5, 3) the edge's 3D points there;
    normals : (n, 5, 2, 3) float, the two faces' unit normals (face orientation applied; NaN where
    a normal is not defined); angle : (n, 5) degrees between them (NaN where undefined);
    worst : (n,) the largest angle of each edge (0 if none is defined); crease : (n,) bool.
    """

    edge: np.ndarray
    kind: np.ndarray
    t: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    angle: np.ndarray
    worst: np.ndarray
    crease: np.ndarray


def _nearest_knot(knots, starts, ends, x):
    """(N,) int: the index (within its range) of the knot of knots[starts:ends] nearest to each x (N,)."""
    j = _search(knots, starts, ends, x)
    k = np.minimum(j + 1, ends - 1)
    return np.where(np.abs(knots[k] - x) < np.abs(knots[j] - x), k, j) - starts


def _grid_edge(sh: _Shape, asm, dec, fi: np.ndarray, pc: np.ndarray, t: np.ndarray):
    """(a, b) (N,) int: the mesh edge (grid vertices) that patch faces fi (N,) run along at t on pcurves pc (N,).

    The pcurve is an iso-line of the face's surface: its constant parameter
    is a knot (the grid line), the other one lies in the span of the edge.
    """
    s = sh.surfaces
    patch = np.asarray(asm.face_patch, dtype=np.int64)[fi]
    grids = [np.asarray(q.grid, dtype=np.int64) for q in dec.patches]
    gstart = _offsets([g.size for g in grids])
    ncol = np.array([g.shape[1] for g in grids], dtype=np.int64)
    flat = np.concatenate([g.ravel() for g in grids]) if grids else np.zeros(0, np.int64)
    surf = sh.face_surface[fi]
    bsp = s.bspline[surf]
    transposed = np.isin(surf + 1, np.fromiter(asm.brep.transposed, dtype=np.int64, count=len(asm.brep.transposed)))
    uv, duv = sh.pcurve(pc, t)
    along_v = np.abs(duv[:, 1]) > np.abs(duv[:, 0])                        # runs along v: u is constant
    iso_x = np.where(along_v, uv[:, 0], uv[:, 1])
    run_x = np.where(along_v, uv[:, 1], uv[:, 0])
    i = np.empty(len(fi), np.int64)
    j = np.empty(len(fi), np.int64)
    for flag, (ik, ist), (rk, rst) in ((True, (s.uk, s.ukstart), (s.vk, s.vkstart)),
                                       (False, (s.vk, s.vkstart), (s.uk, s.ukstart))):
        at = along_v == flag
        bb = bsp[at]
        i[at] = _nearest_knot(ik, ist[bb], ist[bb + 1], iso_x[at])
        j[at] = np.minimum(_search(rk, rst[bb], rst[bb + 1] - 1, run_x[at]), rst[bb + 1] - 2) - rst[bb]
    r0, c0 = np.where(along_v, i, j), np.where(along_v, j, i)                # written (u, v) grid indices
    r1, c1 = np.where(along_v, i, j + 1), np.where(along_v, j + 1, i)
    r0, c0 = np.where(transposed, c0, r0), np.where(transposed, r0, c0)
    r1, c1 = np.where(transposed, c1, r1), np.where(transposed, r1, c1)
    base = gstart[patch]
    return flat[base + r0 * ncol[patch] + c0], flat[base + r1 * ncol[patch] + c1]


def _corner_vertex(V, corners, X):
    """(N,) int: which of each row's corners (N, 3) (mesh vertex numbers) is nearest to the point X (N, 3)."""
    d = np.linalg.norm(V[corners] - X[:, None, :], axis=2)
    return corners[np.arange(len(corners)), np.argmin(d, axis=1)]


def edge_breaks(asm, dec, shape=None) -> EdgeBreaks:
    """The normals of both faces at t = k / 6 (k = 1 .. 5) of every BRep edge of two faces (see EdgeBreaks).

    Each face is evaluated at its own pcurve's point of that parameter, as
    continuity.py does through OpenCASCADE's curve on surface; a seam (a face
    meeting itself) counts with both of its sides.  Crease: the mesh bends by
    CREASE_DEGREES or more across the mesh edge whose midpoint is nearest to
    one of the points.
    """
    sh = shape if shape is not None else read_shape(asm)
    V = np.asarray(dec.vertices, dtype=np.float64)
    pair = (sh.n_uses == 2) & ~sh.degenerated
    edges = np.flatnonzero(pair)
    n = len(edges)
    K = CONTINUITY_POINTS
    t = sh.first[edges, None] + (sh.last[edges] - sh.first[edges])[:, None] * (np.arange(1, K + 1) / (K + 1))
    X, _ = sh.curves.value(np.repeat(sh.curve[edges], K), t.ravel()) if n else (np.zeros((0, 3)), None)
    surf, pcs = sh.use_surf[edges], sh.use_pc[edges]
    face_of = np.full(len(sh.surfaces.plane), -1, np.int64)
    face_of[sh.face_surface] = np.arange(len(sh.face_surface))
    sign = np.where(sh.face_forward, 1.0, -1.0)
    normals = np.full((n, K, 2, 3), np.nan)
    for k in range(2):
        s = np.repeat(surf[:, k], K)
        uv, _ = sh.pcurve(np.repeat(pcs[:, k], K), t.ravel())
        _, Su, Sv = sh.surfaces.evaluate(s, uv[:, 0], uv[:, 1])
        nrm = np.cross(Su, Sv)
        length = np.linalg.norm(nrm, axis=1)
        ok = length > 1e-14 * np.linalg.norm(Su, axis=1) * np.linalg.norm(Sv, axis=1)
        nrm = nrm / np.where(ok, length, 1.0)[:, None] * sign[face_of[s]][:, None]
        nrm[~ok] = np.nan
        normals[:, :, k] = nrm.reshape(n, K, 3)
    cross = np.linalg.norm(np.cross(normals[:, :, 0], normals[:, :, 1]), axis=2)
    angle = np.degrees(np.arctan2(cross, np.einsum("nkd,nkd->nk", normals[:, :, 0], normals[:, :, 1])))
    worst = np.where(np.isnan(angle), 0.0, angle).max(axis=1) if n else np.zeros(0)
    fp = np.asarray(asm.face_patch, dtype=np.int64)
    faces = face_of[surf]
    is_patch = fp[faces] >= 0 if n else np.zeros((0, 2), bool)
    kind = 2 - is_patch.sum(axis=1)
    # the mesh edge each point lies on: from a patch's grid, else the edge's own ends (a triangle side)
    a = np.empty(n * K, np.int64)
    b = np.empty(n * K, np.int64)
    use_k = np.where(is_patch[:, 0], 0, 1)
    on_patch = np.repeat(is_patch.any(axis=1), K)
    if on_patch.any():
        fi = np.repeat(faces[np.arange(n), use_k], K)[on_patch]
        pc = np.repeat(pcs[np.arange(n), use_k], K)[on_patch]
        a[on_patch], b[on_patch] = _grid_edge(sh, asm, dec, fi, pc, t.ravel()[on_patch])
    if (~on_patch).any():
        tri_edges = edges[~is_patch.any(axis=1)]
        ft = np.asarray(asm.face_triangle, dtype=np.int64)[faces[~is_patch.any(axis=1), 0]]
        corners = np.asarray(dec.triangles, dtype=np.int64)[ft]
        va = _corner_vertex(V, corners, sh.vertices[sh.v0[tri_edges]])
        vb = _corner_vertex(V, corners, sh.vertices[sh.v1[tri_edges]])
        a[~on_patch], b[~on_patch] = np.repeat(va, K), np.repeat(vb, K)
    mc = _mesh_creases(V, dec.triangles)
    bend = _nearest_bend(mc, a, b, X) if n else np.zeros(0)
    crease = (bend.reshape(n, K) >= CREASE_DEGREES).any(axis=1)
    return EdgeBreaks(edge=edges, kind=kind, t=t, points=X.reshape(n, K, 3), normals=normals, angle=angle,
                      worst=worst, crease=crease)


def _summary(worst: np.ndarray, crease: np.ndarray) -> Dict:
    """The continuity figures of edges with these worst angles (n,) and crease flags (n,) (0 where none is smooth)."""
    s = worst[~crease]
    q = (lambda f: float(f(s))) if len(s) else (lambda f: 0.0)
    return {"smooth_edges": int(len(s)), "median_deg": q(np.median), "p99_deg": q(lambda x: np.quantile(x, 0.99)),
            "max_deg": q(np.max), "crease_edges": int(np.count_nonzero(crease))}


def continuity(asm, dec, shape=None) -> Dict:
    """The normal break across the smooth BRep edges: as shared/tools/continuity.py measures it.

    Per BRep edge of two faces its largest angle (degrees) at 5 interior
    points (:func:`edge_breaks`); over the smooth edges (the crease rule)
    their count, median, 99th percentile and largest, the number of crease
    edges, and the same per kind of edge (``by_kind``: patch-patch,
    patch-triangle, triangle-triangle).
    """
    eb = edge_breaks(asm, dec, shape)
    out = _summary(eb.worst, eb.crease)
    out["by_kind"] = {name: _summary(eb.worst[eb.kind == k], eb.crease[eb.kind == k]) for k, name in enumerate(KINDS)}
    return out


def _flat_triangle_faces(sh: _Shape, asm) -> np.ndarray:
    """(F,) bool: the triangle faces on a plane or on a flat degree-1 net (their face is a triangle of it)."""
    tri = np.asarray(asm.face_triangle, dtype=np.int64) >= 0
    s = sh.surfaces
    b = s.bspline[sh.face_surface]
    linear = np.zeros(len(b), bool)
    linear[b >= 0] = (s.degree[b[b >= 0]] == 1).all(axis=1)
    return tri & (s.plane[sh.face_surface] | linear)


#: de Casteljau at 1/2: the Bezier poles of a cubic's first and second halves from its own.
_HALVES = np.array([[[8, 0, 0, 0], [4, 4, 0, 0], [2, 4, 2, 0], [1, 3, 3, 1]],
                    [[1, 3, 3, 1], [0, 2, 4, 2], [0, 0, 4, 4], [0, 0, 0, 8]]], dtype=np.float64) / 8.0


def _gauss_cells(cells, order: int, origin):
    """(flux (C,), area (C,)): Gauss-Legendre with order points per side over every Bezier cell (C, 4, 4, 3).

    Every cell is evaluated with the same tables, so P, Su, Sv are matrix
    products: over the first index (4 x 12 C), then over the second.
    """
    x, w = np.polynomial.legendre.leggauss(order)
    b, d = _bernstein((x + 1.0) / 2.0)
    ww = np.outer(w, w) / 4.0                                               # (j, i)
    n = len(cells)
    flux = np.empty(n)
    area = np.empty(n)
    step = max(1, 4 * CHUNK // (order * order))
    for c0 in range(0, n, step):
        C = np.ascontiguousarray(cells[c0:c0 + step].transpose(1, 2, 3, 0))     # (a, b, 3, k)
        k = C.shape[3]
        Ca = C.reshape(4, -1)
        Bc = (b @ Ca).reshape(order, 4, 3 * k).transpose(1, 0, 2).reshape(4, -1)   # (b, i 3 k): summed over a
        Dc = (d @ Ca).reshape(order, 4, 3 * k).transpose(1, 0, 2).reshape(4, -1)
        P, Su, Sv = ((t @ X).reshape(order * order, 3, k) for t, X in ((b, Bc), (b, Dc), (d, Bc)))  # (j i, 3, k)
        fv, fa = _grid_integrands([P[:, c] for c in range(3)], [Su[:, c] for c in range(3)],
                                  [Sv[:, c] for c in range(3)], 1.0, origin)
        flux[c0:c0 + k] = ww.ravel() @ fv
        area[c0:c0 + k] = ww.ravel() @ fa
    return flux, area


def _cell_integrals(cells, origin, tol: float = 1e-10, depth: int = 1):
    """(flux (C,), area (C,), area error bound (C,)) per Bezier cell (C, 4, 4, 3): flux = the integral of
    (P - origin) . (Su x Sv) / 3, area = that of |Su x Sv|.

    The flux integrand is a polynomial of degree 8 per parameter, exact with
    AREA_ORDER points; the area's is not.  The bound of a piece is the
    difference of its AREA_ORDER and AREA_ORDER - 3 point results; the pieces
    of the largest bounds, beyond tol of the total area, are split in four (de
    Casteljau), up to depth times.  Smooth cells converge at once; where a
    surface folds over itself |Su x Sv| vanishes along a curve and the bound
    halves per split only, so what is left is returned.
    """
    flux, hi = _gauss_cells(cells, AREA_ORDER, origin)
    _, lo = _gauss_cells(cells, AREA_ORDER - 3, origin)
    area, bound = np.zeros(len(cells)), np.zeros(len(cells))
    owner, pieces = np.arange(len(cells)), cells
    budget = tol * float(np.abs(hi).sum())
    for level in range(depth + 1):
        err = np.abs(hi - lo)
        done = np.ones(len(err), bool)
        if level < depth:
            order = np.argsort(err, kind="stable")
            done[order] = np.cumsum(err[order]) <= budget          # the smallest bounds, while they fit the budget
            if 4 * np.count_nonzero(~done) > 4 * CHUNK:
                done[:] = True
        np.add.at(area, owner[done], hi[done])
        np.add.at(bound, owner[done], err[done])
        owner, pieces = owner[~done], pieces[~done]
        if not len(owner):
            break
        budget = max(0.0, budget - float(err[done].sum()))
        pieces = np.einsum("xab,nbdk,yed->nxyaek", _HALVES, pieces, _HALVES, optimize=True).reshape(-1, 4, 4, 3)
        owner = np.repeat(owner, 4)
        _, hi = _gauss_cells(pieces, AREA_ORDER, origin)
        _, lo = _gauss_cells(pieces, AREA_ORDER - 3, origin)
    return flux, area, bound


def _exact_mass(sh: _Shape, asm, centre, flat_only: bool = False, depth: int = 1):
    """(volume (F,), area (F,), area bound (F,)) of every face, exact: per Bezier cell, or the flat triangle itself.

    volume is the face's share of an enclosed volume, (1/3) of the flux of
    (P - centre) through it along its outward side (a closed shell's total
    does not depend on centre, only its rounding does).  flat_only: the flat
    triangle faces only (the others 0); depth: how often a cell whose area does not
    converge is split (_cell_integrals).
    """
    F = len(sh.face_surface)
    vol = np.zeros(F)
    area = np.zeros(F)
    bound = np.zeros(F)
    sign = np.where(sh.face_forward, 1.0, -1.0)
    flat = _flat_triangle_faces(sh, asm)
    s = sh.surfaces
    if flat.any():
        fi = np.flatnonzero(flat)
        if np.any(sh.wire_start[fi + 1] - sh.wire_start[fi] != 3):
            raise ValueError("a flat triangle face whose wire is not three edges")
        w = sh.wire_start[fi][:, None] + np.arange(3)                      # its corners: where its edges start
        e = sh.wire_edge[w]
        X = sh.vertices[np.where(sh.wire_fwd[w], sh.v0[e], sh.v1[e])]      # (k, 3, 3)
        _, Su, Sv = s.evaluate(sh.face_surface[fi], np.zeros(len(fi)), np.zeros(len(fi)))
        n = np.cross(Su, Sv)
        n /= np.linalg.norm(n, axis=1)[:, None]
        a = np.linalg.norm(np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]), axis=1) / 2.0
        area[fi] = a
        vol[fi] = sign[fi] * np.einsum("ij,ij->i", X[:, 0] - centre, n) * a / 3.0
    rest = np.flatnonzero(~flat)
    if len(rest) and not flat_only:
        b = s.bspline[sh.face_surface[rest]]
        if (b < 0).any():
            raise ValueError("a planar face that is not a triangle: the measurements do not know its outline")
        cnt = s.cstart[b + 1] - s.cstart[b]
        cell = np.repeat(s.cstart[b], cnt) + np.arange(int(cnt.sum())) - np.repeat(_offsets(cnt)[:-1], cnt)
        flux, ar, err = _cell_integrals(s.cells[cell], centre, depth=depth)
        owner = np.repeat(np.arange(len(rest)), cnt)
        vol[rest] = sign[rest] * np.bincount(owner, flux, minlength=len(rest))
        area[rest] = np.bincount(owner, ar, minlength=len(rest))
        bound[rest] = np.bincount(owner, err, minlength=len(rest))
    return vol, area, bound


def _surface_orders(s: _Surfaces, sids):
    """(U, V) (N,) int: BRepGProp_Face::UIntegrationOrder / VIntegrationOrder of surfaces sids (N,).

    max(8, 2 max(4, (degree + 1) spans)) per direction of a B-spline, 8 for a plane.
    """
    sids = np.asarray(sids, dtype=np.int64)
    U = np.full(len(sids), 8, np.int64)
    W = np.full(len(sids), 8, np.int64)
    b = s.bspline[sids]
    at = b >= 0
    bb = b[at]
    U[at] = np.maximum(8, 2 * np.maximum(4, (s.degree[bb, 0] + 1) * (s.ukstart[bb + 1] - s.ukstart[bb] - 1)))
    W[at] = np.maximum(8, 2 * np.maximum(4, (s.degree[bb, 1] + 1) * (s.vkstart[bb + 1] - s.vkstart[bb] - 1)))
    return U, W


def _rough_barycentre(sh: _Shape) -> np.ndarray:
    """(3,) what BRepGProp's roughBaryCenter gives: the mean of every edge use's two vertices, face by face."""
    e = sh.wire_edge
    if not len(e):
        return np.zeros(3)
    return np.concatenate([sh.vertices[sh.v0[e]], sh.vertices[sh.v1[e]]]).mean(axis=0)


@dataclass
class _Jobs:
    """Gauss rules of the default mass properties: one along an edge use of a face, one across u at each of its points.

    face, pcurve (J,) int; forward (J,) bool, the use runs its pcurve forward; first, last (J,)
    the edge's range; bounds (J, 4) the face's (u1, u2, v1, v2); n_edge, n_across (J,) the
    rules' points; volume, area (J,) bool, which of the two default rules the job stands for.
    """

    face: np.ndarray
    pcurve: np.ndarray
    forward: np.ndarray
    first: np.ndarray
    last: np.ndarray
    bounds: np.ndarray
    n_edge: np.ndarray
    n_across: np.ndarray
    volume: np.ndarray
    area: np.ndarray


def _default_jobs(sh: _Shape, faces) -> _Jobs:
    """The Gauss rules of BRepGProp_Gauss's non-adaptive Compute for the given faces (n,), those that add anything.

    Per wire edge of a face (its pcurve on it; a seam: the one of that use),
    volume (Vinert): min(max(IntegrationOrder, VIntegrationOrder), 61) points
    along the edge and as many across; area (Sinert): max(min(U, 61), min(V, 61))
    across and at least that along.  The face's bounds are its pcurves' ends
    (BRepTools::UVBounds of iso-lines).  A line along u (no dv) or at the
    face's first u (nothing across) adds exactly 0 and is left out.
    """
    faces = np.asarray(faces, dtype=np.int64)
    cnt = sh.wire_start[faces + 1] - sh.wire_start[faces]
    w = np.repeat(sh.wire_start[faces], cnt) + np.arange(int(cnt.sum())) - np.repeat(_offsets(cnt)[:-1], cnt)
    wf = np.repeat(faces, cnt)
    e, pc, fwd = sh.wire_edge[w], sh.wire_pc[w], sh.wire_fwd[w]
    uv0, _ = sh.pcurve(pc, sh.first[e])
    uv1, _ = sh.pcurve(pc, sh.last[e])
    ends = np.minimum(uv0, uv1), np.maximum(uv0, uv1)
    starts = _offsets(cnt)[:-1]
    ok = cnt > 0
    lo = np.zeros((len(faces), 2))
    hi = np.zeros((len(faces), 2))
    lo[ok] = np.minimum.reduceat(ends[0], starts[ok], axis=0)
    hi[ok] = np.maximum.reduceat(ends[1], starts[ok], axis=0)
    bounds = np.repeat(np.concatenate([lo[:, :1], hi[:, :1], lo[:, 1:], hi[:, 1:]], axis=1), cnt, axis=0)
    ln = sh.line[pc]
    d, o = sh.line_d[pc], sh.line_o[pc]
    keep = ~(ln & ((d[:, 1] == 0.0) | ((d[:, 0] == 0.0) & (o[:, 0] <= bounds[:, 0]))))
    U, W = _surface_orders(sh.surfaces, sh.face_surface[wf])
    io = sh.pc_order[pc]
    n_v = np.minimum(np.maximum(io, W), GAUSS_POINTS_MAX)
    n_s = np.maximum(np.minimum(U, GAUSS_POINTS_MAX), np.minimum(W, GAUSS_POINTS_MAX))
    n_c = np.maximum(np.minimum(io, GAUSS_POINTS_MAX), n_s)
    same = (n_c == n_v) & (n_s == n_v)
    k1 = np.flatnonzero(keep)
    k2 = np.flatnonzero(keep & ~same)
    take = np.concatenate([k1, k2])
    return _Jobs(face=wf[take], pcurve=pc[take], forward=fwd[take], first=sh.first[e][take], last=sh.last[e][take],
                 bounds=bounds[take], n_edge=np.concatenate([n_v[k1], n_c[k2]]),
                 n_across=np.concatenate([n_v[k1], n_s[k2]]),
                 volume=np.concatenate([np.ones(len(k1), bool), np.zeros(len(k2), bool)]),
                 area=np.concatenate([same[k1], np.ones(len(k2), bool)]))


def _edge_points(sh: _Shape, jobs: _Jobs, J, xc, wc):
    """Along the edges of jobs J (j,): (u2 (j, c), v (j, c), weights Dul = dv/dl w (j, c)), clamped as OCC104 does."""
    n_c = len(xc)
    lm = 0.5 * (jobs.last[J] + jobs.first[J])
    lr = 0.5 * (jobs.last[J] - jobs.first[J])
    way = np.where(jobs.forward[J], 1.0, -1.0)
    t = lm[:, None] + (way * lr)[:, None] * xc[None, :]                    # a reversed use runs its curve back
    uv, duv = sh.pcurve(np.repeat(jobs.pcurve[J], n_c), t.ravel())
    b = jobs.bounds[J]
    u2 = np.minimum(np.maximum(b[:, :1], uv[:, 0].reshape(-1, n_c)), b[:, 1:2])
    v = np.minimum(np.maximum(uv[:, 1].reshape(-1, n_c), b[:, 2:3]), b[:, 3:4])
    return u2, v, duv[:, 1].reshape(-1, n_c) * way[:, None] * wc[None, :], lr


def _integrands(P, Su, Sv, sign, loc):
    """((P - loc) . n / 3, |n|) with n = (Su x Sv) sign: the volume and area integrands (arrays ... x 3)."""
    n = np.cross(Su, Sv) * sign
    return np.einsum("...k,...k->...", P - loc, n) / 3.0, np.sqrt(np.einsum("...k,...k->...", n, n))


def _grid_integrands(P, Su, Sv, sign, loc):
    """:func:`_integrands` from the components: P, Su, Sv are each three arrays (x, y, z) of one shape.

    Written out with in-place products: on millions of points the temporaries cost more than the arithmetic.
    """
    n = []
    for a, b in ((1, 2), (2, 0), (0, 1)):
        c = np.multiply(Su[a], Sv[b])
        c -= np.multiply(Su[b], Sv[a])
        n.append(c)
    fv = np.multiply(np.subtract(P[0], loc[0]), n[0])
    fa = np.multiply(n[0], n[0])
    for k in (1, 2):
        t = np.subtract(P[k], loc[k])
        t *= n[k]
        fv += t
        n[k] *= n[k]
        fa += n[k]
    fv *= sign / 3.0
    return fv, np.sqrt(fa, out=fa)


def _run_general(sh: _Shape, jobs: _Jobs, J, xc, wc, xg, wg, loc):
    """(volume (j,), area (j,)) of jobs J, every point evaluated on its own."""
    u2, v, dul, lr = _edge_points(sh, jobs, J, xc, wc)
    u1 = jobs.bounds[J, :1]
    um, ur = 0.5 * (u2 + u1), 0.5 * (u2 - u1)
    n_c, n_g = len(xc), len(xg)
    u = um[:, :, None] + ur[:, :, None] * xg[None, None, :]
    faces = np.repeat(jobs.face[J], n_c * n_g)
    P, Su, Sv = sh.surfaces.evaluate(sh.face_surface[faces], u.ravel(), np.repeat(v.ravel(), n_g))
    sign = np.where(sh.face_forward, 1.0, -1.0)[faces][:, None]
    fv, fa = _integrands(P, Su, Sv, sign, loc)
    scale = ur * dul
    return (lr * np.einsum("jcg,g,jc->j", fv.reshape(-1, n_c, n_g), wg, scale),
            lr * np.einsum("jcg,g,jc->j", fa.reshape(-1, n_c, n_g), wg, scale))


def _run_tensor(sh: _Shape, jobs: _Jobs, J, xc, wc, xg, wg, loc):
    """(volume (j,), area (j,)) of jobs J on lines along v: the points are a grid (u across) x (v along).

    At each edge point the surface's cells in its v-row are summed against
    v's Bernstein values once; each point across u is then one small matrix
    product (all points of a job in one matmul).
    """
    s = sh.surfaces
    u2, v, dul, lr = _edge_points(sh, jobs, J, xc, wc)
    u1 = jobs.bounds[J, 0]
    um, ur = 0.5 * (u2[:, 0] + u1), 0.5 * (u2[:, 0] - u1)                  # u2 is the line's u at every point
    u = um[:, None] + ur[:, None] * xg[None, :]                             # (j, g)
    bsp = s.bspline[sh.face_surface[jobs.face[J]]]
    nj, n_c, n_g = len(J), len(xc), len(xg)
    bj = np.repeat(bsp, n_g)
    iu = np.minimum(_search(s.uk, s.ukstart[bj], s.ukstart[bj + 1] - 1, u.ravel()), s.ukstart[bj + 1] - 2)
    hu = s.uk[iu + 1] - s.uk[iu]
    bu, du = _bernstein((u.ravel() - s.uk[iu]) / hu)
    du = du / hu[:, None]
    cu = (iu - s.ukstart[bj]).reshape(nj, n_g)
    bc = np.repeat(bsp, n_c)
    iv = np.minimum(_search(s.vk, s.vkstart[bc], s.vkstart[bc + 1] - 1, v.ravel()), s.vkstart[bc + 1] - 2)
    hv = s.vk[iv + 1] - s.vk[iv]
    bv, dv = _bernstein((v.ravel() - s.vk[iv]) / hv)
    bv, dv = bv.reshape(nj, n_c, 4), (dv / hv[:, None]).reshape(nj, n_c, 4)
    cv = (iv - s.vkstart[bc]).reshape(nj, n_c)
    nsu = s.ukstart[bsp + 1] - s.ukstart[bsp] - 1
    sign = np.where(sh.face_forward, 1.0, -1.0)[jobs.face[J]]
    vol, area = np.zeros(nj), np.zeros(nj)
    for m in np.unique(nsu).tolist():
        grp = np.flatnonzero(nsu == m)
        step = max(1, CHUNK // (n_c * max(n_g, m * 16)))
        for g0 in range(0, len(grp), step):
            q = grp[g0:g0 + step]
            cell = (s.cstart[bsp[q]][:, None, None] + np.arange(m)[None, None, :] * s.nsv[bsp[q]][:, None, None]
                    + cv[q][:, :, None])                                    # (q, c, m)
            C = s.cells[cell].reshape(len(q) * n_c, m, 4, 4, 3)              # (q c, m, a, b, k)
            T = np.einsum("nmabk,nb->nmak", C, bv[q].reshape(-1, 4))
            Tv = np.einsum("nmabk,nb->nmak", C, dv[q].reshape(-1, 4))
            T = np.ascontiguousarray(T.reshape(len(q), n_c, 4 * m, 3).transpose(0, 3, 2, 1))   # (q, 3, 4 m, c)
            Tv = np.ascontiguousarray(Tv.reshape(len(q), n_c, 4 * m, 3).transpose(0, 3, 2, 1))
            bq, dq = bu.reshape(nj, n_g, 4)[q], du.reshape(nj, n_g, 4)[q]
            onehot = (cu[q][:, :, None] == np.arange(m)[None, None, :])     # (q, g, m)
            BU = (onehot[:, :, :, None] * bq[:, :, None, :]).reshape(len(q), 1, n_g, 4 * m)
            DU = (onehot[:, :, :, None] * dq[:, :, None, :]).reshape(len(q), 1, n_g, 4 * m)
            P, Su, Sv = np.matmul(BU, T), np.matmul(DU, T), np.matmul(BU, Tv)     # (q, 3, g, c)
            fv, fa = _grid_integrands([P[:, c] for c in range(3)], [Su[:, c] for c in range(3)],
                                      [Sv[:, c] for c in range(3)], sign[q][:, None, None], loc)   # (q, g, c)
            scale = ur[q][:, None] * dul[q]                                 # (q, c)
            vol[q] = lr[q] * (np.matmul(wg, fv) * scale).sum(axis=1)
            area[q] = lr[q] * (np.matmul(wg, fa) * scale).sum(axis=1)
    return vol, area


def _run_jobs(sh: _Shape, jobs: _Jobs, loc):
    """(volume (J,), area (J,)): each job's sum, as BRepGProp_Gauss adds it up (the Green formula along the edge)."""
    vol = np.zeros(len(jobs.face))
    area = np.zeros(len(jobs.face))
    if not len(jobs.face):
        return vol, area
    ln = sh.line[jobs.pcurve]
    grid = ln & (sh.line_d[jobs.pcurve, 0] == 0.0) & (sh.surfaces.bspline[sh.face_surface[jobs.face]] >= 0)
    for n_c, n_g in np.unique(np.stack([jobs.n_edge, jobs.n_across], axis=1), axis=0).tolist():
        xc, wc = np.polynomial.legendre.leggauss(n_c)
        xg, wg = np.polynomial.legendre.leggauss(n_g)
        at = (jobs.n_edge == n_c) & (jobs.n_across == n_g)
        for J, run in ((np.flatnonzero(at & grid), _run_tensor), (np.flatnonzero(at & ~grid), _run_general)):
            if len(J):
                vol[J], area[J] = run(sh, jobs, J, xc, wc, xg, wg, loc)
    return vol, area


def _default_mass(sh: _Shape, asm):
    """(volume (F,), area (F,)) of every face by OpenCASCADE's default rule (BRepGProp_Gauss, non-adaptive).

    What FreeCAD's ``Shape.Volume`` / ``Shape.Area`` give (BRepGProp::VolumeProperties
    / SurfaceProperties without eps): per face, Green's formula along each
    wire edge with one Gauss rule over the whole edge and one across u from
    the face's first u to the edge point, never split at knots; the volume
    about the shape's rough barycentre.  A flat triangle face's integrands
    are polynomials those rules (8 points at least) integrate exactly, so it
    gets its exact value.  The volume rule's u clamp is applied to the area
    too (it moves nothing inside the face's bounds).
    """
    flat = _flat_triangle_faces(sh, asm)
    loc = _rough_barycentre(sh)
    vol, area, _ = _exact_mass(sh, asm, loc, flat_only=True)
    jobs = _default_jobs(sh, np.flatnonzero(~flat))
    jv, ja = _run_jobs(sh, jobs, loc)
    vol += np.bincount(jobs.face[jobs.volume], jv[jobs.volume], minlength=len(vol))
    area += np.bincount(jobs.face[jobs.area], ja[jobs.area], minlength=len(area))
    return vol, area


def _relative(a, b):
    """|a - b| / |b|, None where b is 0."""
    return abs(a - b) / abs(b) if b else None


def mass(asm, shape=None, refine: int = 1) -> Dict:
    """The exact volume and area of the shell, and what OpenCASCADE's default integration gives.

    volume_true: the closed components' enclosed volume (per Bezier cell
    quadrature, exact); area_true: every face's area (Gauss per cell, refined
    where it does not converge; area_true_bound: a bound of its relative
    error, about 1e-12 on smooth faces, more where a face folds over itself);
    volume_default / area_default: FreeCAD's ``Shape.Volume`` /
    ``Shape.Area`` of the whole shape (every face: an open shell's flux
    counts there too), emulated (:func:`_default_mass`); volume_error /
    area_error: the default's relative error (volume: None unless every
    component is closed).  refine: how many times a cell whose area does not
    converge is split in four (each time about twice the cost on a folded
    surface; area_true_bound halves).
    """
    sh = shape if shape is not None else read_shape(asm)
    centre = (sh.vertices.max(0) + sh.vertices.min(0)) / 2 if len(sh.vertices) else np.zeros(3)
    ev, ea, eb = _exact_mass(sh, asm, centre, depth=refine)
    dv, da = _default_mass(sh, asm)
    closed = sh.face_closed
    v_true = float(ev[closed].sum()) if closed.any() else None
    a_true = float(ea.sum())
    v_def, a_def = float(dv.sum()), float(da.sum())
    return {"volume_default": v_def, "volume_true": v_true, "area_default": a_def, "area_true": a_true,
            "volume_error": _relative(v_def, v_true) if (v_true is not None and closed.all()) else None,
            "area_error": _relative(a_def, a_true), "area_true_bound": float(eb.sum()) / a_true if a_true else 0.0}


def measure(asm, dec, samples: int = 2, refine: int = 0) -> Dict:
    """Every measurement of this module from one reading of the records, as the conversion report holds them.

    {continuity: :func:`continuity`, max_vertex_distance: :func:`vertex_distance`,
    max_gap: :func:`edge_gap` (samples per span), mass_error: :func:`mass`
    (refine: its area refinement; 0, the report's, leaves folded cells at
    their first estimate, which area_true_bound covers)}.
    """
    sh = read_shape(asm)
    return {"continuity": continuity(asm, dec, sh), "max_vertex_distance": vertex_distance(asm, dec, sh),
            "max_gap": edge_gap(asm, samples, sh), "mass_error": mass(asm, sh, refine)}
