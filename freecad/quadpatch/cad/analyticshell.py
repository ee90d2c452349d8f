"""One closed solid with one exact face per analytic region: the all-analytic shell (BRep text).

Why: a mesh exported from a CAD part is, after the primitive segmentation
(core/primitives), nothing but planes, cylinders, cones, spheres and tori; its
B-rep is then one face per region, bounded by the curves where neighbouring
regions meet.  This module builds that B-rep directly, with the topology
decided here (one vertex per region corner, one edge per boundary chain
shared by its two faces, seams where a face goes all the way round), so the
shell is watertight by construction, and writes it as BRep text through
:class:`~freecad.quadpatch.cad.analytic.AnalyticBrepText`.

Geometry of an edge (a chain of mesh edges between regions a and b):

* a line or circle lying on both surfaces (``chain_curve``) where there is one,
  with exact pcurves (2D lines on every surface where the curve is an iso line,
  2D circles on planes);
* otherwise a degree-1 B-spline through the chain's vertices refined by
  projecting midpoints onto both surfaces (:data:`REFINE` times), with
  sampled 2D B-spline pcurves; the edge tolerance then is the largest
  measured gap between the 3D curve and either surface, and is reported.

Faces whose boundary winds once around their surface's axis (a cylinder band,
a cone frustum, a torus ring, a sphere zone) get a seam at u = 0 from a vertex
of one winding loop to the point of the other at the same u (a closed circle's
vertex is moved there).  A sphere region is given an axis perpendicular to its
mean direction, so that its poles stay outside it; a whole sphere is one face
with a seam meridian and a degenerate edge at each pole, a whole torus one
face with two seam circles, as OpenCASCADE makes them.  Faces with holes get
one wire per boundary loop.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..core.primitives.surfaces import Primitive, unit
from .analytic import AnalyticBrepText, Curve, Frame, boundary_loops, chain_curve, surface_frame

#: Midpoint refinements of a chain that is no line or circle (each halves the segments).
REFINE = 6
#: Samples of an edge that tell whether its pcurve is an iso line; a curve that is not one gets a
#: degree-1 pcurve through the finer sampling.
PCURVE_SAMPLES = 65
FINE_PCURVE_SAMPLES = 513
TWO_PI = 2 * np.pi


class AnalyticShellError(ValueError):
    """The regions cannot be written as one analytic shell (the message says why, in one line)."""


@dataclass
class EdgeGeom:
    """One B-rep edge: a 3D curve (analytic Curve, or polyline points (n, 3) with parameters (n,))
    from parameter t0 to t1, between vertex ids v0 and v1."""

    curve: Optional[Curve]
    points: Optional[np.ndarray]
    params: Optional[np.ndarray]
    t0: float
    t1: float
    v0: int
    v1: int
    regions: Tuple[int, int]
    gap: float = 0.0

    def point(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if self.curve is not None:
            return self.curve.point(t)
        return np.stack([np.interp(t, self.params, self.points[:, k]) for k in range(3)], axis=1)


@dataclass
class FaceGeom:
    """One face: region id, frame, orientation sign (+1: surface normal outward), its loops as lists
    of (edge id, forward) and its seam edge id (-1: none)."""

    region: int
    frame: Frame
    sign: float
    loops: List[List[Tuple[int, bool]]] = field(default_factory=list)
    seam: int = -1
    whole: bool = False


@dataclass
class ShellGeom:
    vertices: List[np.ndarray]
    edges: List[EdgeGeom]
    faces: List[FaceGeom]


# ---- chains -> edges ---------------------------------------------------------------------------------
def _loops_as_chains(T, region):
    """Per region, its loops as lists of (chain key, forward), and the chains {key: (a, b, verts)}.

    A chain runs between two vertices where the region across changes (a closed chain when it never
    does); its key is the vertex tuple as region min(a, b) runs it.
    """
    loops = boundary_loops(T, region)
    half = np.stack([T, np.roll(T, -1, axis=1)], axis=2).reshape(-1, 2)
    owner = np.repeat(np.asarray(region), 3)
    side = {(int(a), int(b)): int(o) for (a, b), o in zip(half, owner)}
    chains: Dict[tuple, tuple] = {}
    per_region: Dict[int, List[List[Tuple[tuple, bool]]]] = {}
    for r, loop_list in sorted(loops.items()):
        out = []
        for loop in loop_list:
            n = len(loop)
            other = [side.get((int(loop[(i + 1) % n]), int(loop[i])), -1) for i in range(n)]
            if min(other) < 0:
                raise AnalyticShellError("a region borders triangles of no region: not an all-analytic mesh")
            pieces = _split(loop, other)
            seq = []
            for b, verts in pieces:
                key = tuple(int(v) for v in verts)
                if r < b:
                    chains[key] = (r, b, np.array(key))
                    seq.append((key, True))
                else:
                    seq.append((key[::-1], False))
            out.append(seq)
        per_region[r] = out
    return per_region, chains


def _split(loop, other):
    """Runs of a closed loop (k,) whose edges face one region: [(region, vertices)] (a closed run when
    the region across never changes, starting at the loop's smallest vertex)."""
    n = len(loop)
    changes = [i for i in range(n) if other[i] != other[i - 1]]
    if not changes:
        s = int(np.argmin(loop))
        ordered = list(np.roll(loop, -s))
        return [(other[0], ordered + ordered[:1])]
    out = []
    for j, s in enumerate(changes):
        e = changes[(j + 1) % len(changes)]
        idx = [(s + k) % n for k in range(((e - s) % n) or n)]
        out.append((other[s], [loop[i] for i in idx] + [loop[(idx[-1] + 1) % n]]))
    return out


def _refined_polyline(P, surfaces: List[Primitive], rounds: int = REFINE):
    """Points (m, 3) through the chain's points P (k, 3), midpoints projected onto both surfaces."""
    for _ in range(rounds):
        mid = (P[:-1] + P[1:]) / 2
        for _ in range(30):
            for s in surfaces:
                mid = mid - s.distance(mid)[:, None] * s.normal(mid)
        Q = np.empty((2 * len(P) - 1, 3))
        Q[0::2], Q[1::2] = P, mid
        P = Q
    return P


def _edge(V, verts, a, b, prims, tol, vids) -> EdgeGeom:
    P = V[verts]
    closed = verts[0] == verts[-1]
    curve = chain_curve(V, verts, [prims[a], prims[b]], 10 * tol)
    v0, v1 = vids[int(verts[0])], vids[int(verts[-1])]
    if curve is not None:
        if curve.kind == "circle":
            t = np.unwrap(curve.parameter(P))
            if t[-1] < t[0] or (closed and t[1] < t[0]):
                curve = Curve("circle", curve.origin, -curve.z, curve.x, curve.radius)
                t = np.unwrap(curve.parameter(P))
            t0 = float(t[0])
            t1 = t0 + TWO_PI if closed else float(t[-1])
            return EdgeGeom(curve, None, None, t0, t1, v0, v1, (a, b))
        t = curve.parameter(P)
        return EdgeGeom(curve, None, None, float(t[0]), float(t[-1]), v0, v1, (a, b))
    Q = _refined_polyline(P, [prims[a], prims[b]])
    params = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
    return EdgeGeom(None, Q, params, 0.0, float(params[-1]), v0, v1, (a, b))


# ---- faces ---------------------------------------------------------------------------------------------
def _face_sign(frame: Frame, prim: Primitive, V, T, tris) -> float:
    """+1 where the surface's own normal (du x dv) points the way the region's triangles face."""
    c = V[T[tris]].mean(axis=1)
    n = np.cross(V[T[tris, 1]] - V[T[tris, 0]], V[T[tris, 2]] - V[T[tris, 0]])
    uv = frame.uv(c)
    h = 1e-6
    du = (frame.point(uv[:, 0] + h, uv[:, 1]) - frame.point(uv[:, 0] - h, uv[:, 1]))
    dv = (frame.point(uv[:, 0], uv[:, 1] + h) - frame.point(uv[:, 0], uv[:, 1] - h))
    return 1.0 if float(np.einsum("ij,ij->", np.cross(du, dv), n)) > 0 else -1.0


def _winding(frame: Frame, P) -> float:
    """Net turns of the closed polygon P (k, 3) around the frame's axis (u only)."""
    u = frame.uv(np.vstack([P, P[:1]]))[:, 0]
    return float(np.round(np.sum(np.angle(np.exp(1j * np.diff(u)))) / TWO_PI))


def assemble_shell(V, T, seg) -> ShellGeom:
    """The topology and geometry of the all-analytic shell of the segmented mesh (every triangle in a
    region), or AnalyticShellError."""
    V = np.asarray(V, dtype=np.float64)
    T = np.asarray(T, dtype=np.int64)
    region = np.asarray(seg.region)
    if (region < 0).any():
        raise AnalyticShellError(f"{int((region < 0).sum())} triangles are in no analytic region")
    prims = seg.primitives
    per_region, chains = _loops_as_chains(T, region)
    corner = sorted({int(c[2][0]) for c in chains.values()} | {int(c[2][-1]) for c in chains.values()})
    vids = {v: i for i, v in enumerate(corner)}
    vertices = [V[v] for v in corner]
    edges: List[EdgeGeom] = []
    key_edge = {}
    for key in sorted(chains):
        a, b, verts = chains[key]
        key_edge[key] = len(edges)
        edges.append(_edge(V, verts, a, b, prims, seg.tol, vids))
    shell = ShellGeom(vertices, edges, [])
    for r in range(len(prims)):
        tris = np.flatnonzero(region == r)
        loops = [[(key_edge[k], fwd) for k, fwd in seq] for seq in per_region.get(r, [])]
        shell.faces.extend(_faces_of_region(shell, V, T, tris, prims[r], r, loops))
    return shell


def _faces_of_region(shell: ShellGeom, V, T, tris, prim: Primitive, r: int, loops) -> List[FaceGeom]:
    verts = np.unique(T[tris])
    if not loops:
        if prim.kind not in ("sphere", "torus"):
            raise AnalyticShellError(f"a closed {prim.kind} region without boundary")
        face = _whole_sphere(shell, prim, r)[0] if prim.kind == "sphere" else _whole_torus(shell, prim, r, V[verts])
        face.sign = _face_sign(face.frame, prim, V, T, tris)
        return [face]
    frame = surface_frame(prim, V[verts])
    if prim.kind == "sphere":
        frame = _sphere_frame(prim, V[verts])
    winding = [(_winding(frame, _loop_points(shell, lp)) if frame.kind != "plane" else 0.0) for lp in loops]
    face = FaceGeom(r, frame, 0.0, loops)
    if any(w != 0 for w in winding):
        wound = [i for i, w in enumerate(winding) if w != 0]
        if len(wound) != 2:
            raise AnalyticShellError(f"a {prim.kind} face winds around its axis with {len(wound)} loops")
        # the seam starts at a fixed vertex where a loop has one (a closed circle's vertex can move)
        wound.sort(key=lambda i: (len(loops[i]) == 1, i))
        face = _with_seam(shell, face, prim, wound, V, T, tris)
    face.sign = _face_sign(face.frame, prim, V, T, tris)
    return [face]


def _loop_points(shell: ShellGeom, loop) -> np.ndarray:
    pts = []
    for e, fwd in loop:
        g = shell.edges[e]
        t = np.linspace(g.t0, g.t1, 9)[:-1]
        P = g.point(t)
        pts.append(P if fwd else g.point(np.linspace(g.t1, g.t0, 9)[:-1]))
    return np.vstack(pts)


def _sphere_frame(prim: Primitive, P) -> Frame:
    """A sphere frame whose poles are as far as they can be from the region's points P (n, 3): the axis
    perpendicular to their mean direction (the region sits on the equator)."""
    d = unit(P - prim.origin)
    m = unit(d.mean(axis=0))
    e = np.eye(3)[int(np.argmin(np.abs(m)))]
    z = unit(np.cross(m, e))
    # of the directions perpendicular to m, the one the points spread least along
    x0 = np.cross(z, m)
    a, c = d @ z, d @ x0
    cov = np.array([[a @ a, a @ c], [a @ c, c @ c]])
    _, vec = np.linalg.eigh(cov)
    z = unit(vec[0, 0] * z + vec[1, 0] * x0)
    return Frame("sphere", prim.origin, z, unit(m - (m @ z) * z), radius=prim.radius)


def _with_seam(shell: ShellGeom, face: FaceGeom, prim: Primitive, wound, V, T, tris) -> FaceGeom:
    """face with a seam at u = 0 joining its two winding loops (a loop vertex is moved or an edge split
    so that both loops have a vertex at u = 0)."""
    first, second = wound
    anchor = shell.vertices[shell.edges[face.loops[first][0][0]].v0 if face.loops[first][0][1]
                            else shell.edges[face.loops[first][0][0]].v1]
    frame = surface_frame(prim, V[np.unique(T[tris])], x_hint=anchor)
    if prim.kind == "sphere":
        f0 = _sphere_frame(prim, V[np.unique(T[tris])])
        h = anchor - prim.origin
        frame = Frame("sphere", prim.origin, f0.z, unit(h - (h @ f0.z) * f0.z), radius=prim.radius)
    face.frame = frame
    target = _vertex_at_u0(shell, face.loops, second, frame)
    a = _loop_start_vertex(shell, face.loops[first])
    seam_curve, t0, t1 = _seam_curve(frame, shell.vertices[a], shell.vertices[target])
    face.seam = len(shell.edges)
    shell.edges.append(EdgeGeom(seam_curve, None, None, t0, t1, a, target, (face.region, face.region)))
    return face


def _loop_start_vertex(shell, loop) -> int:
    e, fwd = loop[0]
    return shell.edges[e].v0 if fwd else shell.edges[e].v1


def _vertex_at_u0(shell: ShellGeom, loops, i: int, frame: Frame) -> int:
    """A vertex of loop i at u = 0: an existing one, a closed edge's vertex moved there, or an edge split
    there (both faces of the edge see the two halves: the loops are lists shared by reference)."""
    loop = loops[i]
    for e, fwd in loop:
        for v in (shell.edges[e].v0, shell.edges[e].v1):
            if abs(np.angle(np.exp(1j * frame.uv(shell.vertices[v][None])[0, 0]))) < 1e-9:
                _rotate_loop(shell, loop, v)
                return v
    for e, fwd in loop:
        g = shell.edges[e]
        t = np.linspace(g.t0, g.t1, 4001)
        u = np.angle(np.exp(1j * frame.uv(g.point(t))[:, 0]))
        cross = np.flatnonzero((np.sign(u[:-1]) != np.sign(u[1:])) & (np.abs(u[:-1]) < 1) & (np.abs(u[1:]) < 1))
        if not len(cross):
            continue
        k = int(cross[0])
        lo, hi = t[k], t[k + 1]
        for _ in range(60):
            mid = (lo + hi) / 2
            um = np.angle(np.exp(1j * frame.uv(g.point(mid))[0, 0]))
            if np.sign(um) == np.sign(u[k]):
                lo = mid
            else:
                hi = mid
        ts = (lo + hi) / 2
        p = g.point(ts)[0]
        if g.v0 == g.v1 and g.curve is not None:          # a closed circle: move its vertex there
            shell.vertices[g.v0] = p
            span = g.t1 - g.t0
            g.t0, g.t1 = ts, ts + span
            _rotate_loop(shell, loop, g.v0)
            return g.v0
        raise AnalyticShellError("splitting an open edge for a seam is not supported")
    raise AnalyticShellError("no point of a winding loop at the seam")


def _rotate_loop(shell, loop, v: int):
    """Rotate the loop list in place so that it starts at vertex v."""
    for k, (e, fwd) in enumerate(loop):
        start = shell.edges[e].v0 if fwd else shell.edges[e].v1
        if start == v:
            loop[:] = loop[k:] + loop[:k]
            return


def _seam_curve(frame: Frame, pa, pb):
    """The iso-u (u = 0) curve from pa to pb: (Curve, t0, t1) -- a line on a cylinder or cone, a circle
    (meridian) on a sphere or torus."""
    if frame.kind in ("cylinder", "cone"):
        d = unit(pb - pa)
        c = Curve("line", pa, d)
        return c, 0.0, float(np.linalg.norm(pb - pa))
    if frame.kind == "sphere":
        centre, radius = frame.origin, frame.radius
    else:
        centre, radius = frame.origin + frame.radius * frame.x, frame.minor
    z = -frame.y                      # the meridian at u = 0 runs in the (x, z) plane; v grows towards z
    x = frame.x
    c = Curve("circle", centre, unit(np.cross(x, frame.z)) * 0 + z, x, radius)
    t = np.unwrap(c.parameter(np.array([pa, pb])))
    return c, float(t[0]), float(t[1])


def _whole_torus(shell: ShellGeom, prim: Primitive, r: int, P) -> FaceGeom:
    z = unit(prim.axis)
    frame = Frame("torus", prim.origin, z, _any_perpendicular(z), radius=prim.radius, minor=prim.minor)
    return FaceGeom(r, frame, 1.0, [], -1, whole=True)


def _whole_sphere(shell: ShellGeom, prim: Primitive, r: int) -> List[FaceGeom]:
    frame = Frame("sphere", prim.origin, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), radius=prim.radius)
    return [FaceGeom(r, frame, 1.0, [], -1, whole=True)]


def _any_perpendicular(z) -> np.ndarray:
    e = np.eye(3)[int(np.argmin(np.abs(z)))]
    return unit(np.cross(z, e))


def _write_whole(b: AnalyticBrepText, f: FaceGeom, surf: int):
    """The face of a whole sphere (seam meridian, degenerate poles) or torus (two seam circles)."""
    F = f.frame
    line = lambda p, q, t0, t1: b.bspline_curve2d(1, np.array([p, q]), [t0, t1], [2, 2])  # noqa: E731
    if F.kind == "sphere":
        north, south = F.origin + F.radius * F.z, F.origin - F.radius * F.z
        vs, vn = b.vertices_many(np.array([south, north]))
        half = np.pi / 2
        meridian = b.curve3d(Curve("circle", F.origin, -F.y, F.x, F.radius))
        seam = b.edge(meridian, -half, half, vs, vn, seams=[(line((TWO_PI, -half), (TWO_PI, half), -half, half),
                                                             line((0.0, -half), (0.0, half), -half, half), surf)])
        bottom = b.degenerate_edge(vs, line((0.0, -half), (TWO_PI, -half), 0.0, TWO_PI), surf, 0.0, TWO_PI)
        top = b.degenerate_edge(vn, line((0.0, half), (TWO_PI, half), 0.0, TWO_PI), surf, 0.0, TWO_PI)
        return b.wire([(bottom, True), (seam, True), (top, False), (seam, False)])
    start = F.origin + (F.radius + F.minor) * F.x
    (v,) = b.vertices_many(start[None])
    parallel = b.curve3d(Curve("circle", F.origin, F.z, F.x, F.radius + F.minor))
    meridian = b.curve3d(Curve("circle", F.origin + F.radius * F.x, -F.y, F.x, F.minor))
    pv = b.edge(parallel, 0.0, TWO_PI, v, v, seams=[(line((0.0, 0.0), (TWO_PI, 0.0), 0.0, TWO_PI),
                                                    line((0.0, TWO_PI), (TWO_PI, TWO_PI), 0.0, TWO_PI), surf)])
    pu = b.edge(meridian, 0.0, TWO_PI, v, v, seams=[(line((TWO_PI, 0.0), (TWO_PI, TWO_PI), 0.0, TWO_PI),
                                                    line((0.0, 0.0), (0.0, TWO_PI), 0.0, TWO_PI), surf)])
    return b.wire([(pv, True), (pu, True), (pv, False), (pu, False)])


# ---- writing -------------------------------------------------------------------------------------------
def _wrapped(face: FaceGeom) -> bool:
    return face.seam >= 0


def _oriented_loops(face: FaceGeom):
    if face.sign > 0:
        return [list(lp) for lp in face.loops]
    return [[(e, not fwd) for e, fwd in reversed(lp)] for lp in face.loops]


def _shift_angles(a, wrapped: bool, ref: float = 0.0):
    """Unwrapped angles a (n,) shifted by whole turns: into [0, 2 pi] (wrapped faces) or so that their
    middle is within pi of ref."""
    a = np.unwrap(a)
    mid = a[len(a) // 2]
    if wrapped:
        k = np.floor(mid / TWO_PI)
    else:
        k = np.round((mid - ref) / TWO_PI)
    return a - k * TWO_PI


def _edge_samples(g: EdgeGeom, n: int = 65):
    if g.curve is None:
        return g.params, g.points
    t = np.linspace(g.t0, g.t1, n)
    return t, g.point(t)


def _edge_uv(frame: Frame, g: EdgeGeom, wrapped: bool, ref, u_force, n: int):
    """(t (n,), uv (n, 2)): the edge sampled, in the face's (u, v) with its angles on the face's branch."""
    t, P = _edge_samples(g, n)
    uv = frame.uv(P)
    uv[:, 0] = _shift_angles(uv[:, 0], wrapped, ref[0])
    if u_force is not None:
        uv[:, 0] += TWO_PI * np.round((u_force - uv[:, 0].mean()) / TWO_PI)
    if frame.kind == "torus":
        uv[:, 1] = _shift_angles(uv[:, 1], False, ref[1])
    return t, uv


def _pcurve(b: AnalyticBrepText, frame: Frame, g: EdgeGeom, wrapped: bool, ref: Tuple[float, float],
            u_force: Optional[float] = None) -> Tuple[int, float]:
    """(2D curve index, largest gap between the 3D curve and the surface along the pcurve)."""
    if frame.kind == "plane":
        X, Y, O = frame.x, frame.y, frame.origin
        if g.curve is not None and g.curve.kind == "line":
            o = g.curve.origin - O
            d = np.array([g.curve.z @ X, g.curve.z @ Y])
            return b.line2d((o @ X, o @ Y), tuple(d / np.linalg.norm(d))), 0.0
        if g.curve is not None:
            c, x, y = g.curve.origin - O, g.curve.x, np.cross(g.curve.z, g.curve.x)
            return b.circle2d([c @ X, c @ Y], [x @ X, x @ Y], [y @ X, y @ Y], g.curve.radius), 0.0
        uv = frame.uv(g.points)
        return b.bspline_curve2d(1, uv, list(g.params), [2] + [1] * (len(g.params) - 2) + [2]), 0.0
    t, uv = _edge_uv(frame, g, wrapped, ref, u_force, PCURVE_SAMPLES)
    A = np.column_stack([np.ones_like(t), t])
    coef, *_ = np.linalg.lstsq(A, uv, rcond=None)
    if np.abs(A @ coef - uv).max() <= 1e-10 * (1 + np.abs(uv).max()):
        ends = np.array([coef[0] + coef[1] * g.t0, coef[0] + coef[1] * g.t1])
        return b.bspline_curve2d(1, ends, [g.t0, g.t1], [2, 2]), 0.0
    if g.curve is not None:                 # no iso line: a fine polyline in (u, v)
        t, uv = _edge_uv(frame, g, wrapped, ref, u_force, FINE_PCURVE_SAMPLES)
    index = b.bspline_curve2d(1, uv, list(t), [2] + [1] * (len(t) - 2) + [2])
    tm = (t[:-1] + t[1:]) / 2
    uvm = (uv[:-1] + uv[1:]) / 2
    gap = float(np.linalg.norm(frame.point(uvm[:, 0], uvm[:, 1]) - g.point(tm), axis=1).max())
    return index, gap


def write_shell(shell: ShellGeom, tol: float) -> Tuple[str, dict]:
    """BRep text of the shell's solid, and a report (faces by kind, edges by curve, largest gap)."""
    b = AnalyticBrepText(tol=tol)
    surf = [b.analytic_surface(f.frame) for f in shell.faces]
    by_region = {f.region: i for i, f in enumerate(shell.faces)}
    ref_v = []          # per face, the (u, v) its angles are taken around (circular means of its boundary)
    for f in shell.faces:
        if f.whole:
            ref_v.append((0.0, 0.0))
            continue
        uv = f.frame.uv(np.vstack([_loop_points(shell, lp) for lp in f.loops]))
        ref_v.append((float(np.angle(np.exp(1j * uv[:, 0]).mean())), float(np.angle(np.exp(1j * uv[:, 1]).mean()))))
    vh = b.vertices_many(np.array(shell.vertices))
    gap = 0.0
    edge_h = []
    loops_of = [_oriented_loops(f) for f in shell.faces]
    for ei, g in enumerate(shell.edges):
        curve = b.curve3d(g.curve) if g.curve is not None else _polyline3d(b, g)
        pcs, seams = [], []
        if g.regions[0] == g.regions[1]:
            fi = by_region[g.regions[0]]
            f = shell.faces[fi]
            w1 = _winding(f.frame, _loop_points(shell, loops_of[fi][_first_wound(shell, f)]))
            hi, lo = (TWO_PI, 0.0) if w1 > 0 else (0.0, TWO_PI)
            pf, g1 = _pcurve(b, f.frame, g, True, ref_v[fi], u_force=hi)
            pr, g2 = _pcurve(b, f.frame, g, True, ref_v[fi], u_force=lo)
            seams.append((pf, pr, surf[fi]))
            gap = max(gap, g1, g2)
        else:
            for r in g.regions:
                fi = by_region[r]
                pc, gp = _pcurve(b, shell.faces[fi].frame, g, _wrapped(shell.faces[fi]), ref_v[fi])
                pcs.append((pc, surf[fi]))
                gap = max(gap, gp)
        edge_h.append(b.edge(curve, g.t0, g.t1, vh[g.v0], vh[g.v1], pcs, seams))
    faces = []
    for fi, f in enumerate(shell.faces):
        loops = loops_of[fi]
        wires = []
        if f.whole:
            faces.append((b.face(surf[fi], _write_whole(b, f, surf[fi])), f.sign > 0))
            continue
        if f.seam >= 0:
            first = _first_wound(shell, f)
            second = [i for i, lp in enumerate(loops) if i != first and _winding(f.frame, _loop_points(shell, lp))]
            main = loops[first] + [(f.seam, True)] + loops[second[0]] + [(f.seam, False)]
            wires.append(main)
            wires.extend(lp for i, lp in enumerate(loops) if i not in (first, second[0]))
        else:
            areas = [_uv_area(f.frame, _loop_points(shell, lp)) for lp in loops]
            order = np.argsort(-np.abs(np.array(areas)), kind="stable")
            wires = [loops[i] for i in order]
        handles = [b.wire([(edge_h[e], fwd) for e, fwd in w]) for w in wires]
        faces.append((b.face_with_wires(surf[fi], handles), f.sign > 0))
    root = b.solid(b.shell(faces, True))
    kinds = {}
    for f in shell.faces:
        kinds[f.frame.kind] = kinds.get(f.frame.kind, 0) + 1
    curves = {"line": 0, "circle": 0, "bspline": 0, "seam": 0}
    for g in shell.edges:
        key = "seam" if g.regions[0] == g.regions[1] else (g.curve.kind if g.curve is not None else "bspline")
        curves[key] += 1
    report = {"faces": len(shell.faces), "face_kinds": kinds, "edges": len(shell.edges), "edge_curves": curves,
              "vertices": len(shell.vertices), "largest_gap": gap}
    return b.text(root), report


def _first_wound(shell: ShellGeom, f: FaceGeom) -> int:
    """The index of the loop the seam starts on (the first winding loop, as assemble_shell chose)."""
    seam = shell.edges[f.seam]
    for i, lp in enumerate(_oriented_loops(f)):
        starts = {shell.edges[e].v0 if fwd else shell.edges[e].v1 for e, fwd in lp}
        if seam.v0 in starts and _winding(f.frame, _loop_points(shell, lp)):
            return i
    raise AnalyticShellError("the seam does not start on a winding loop")


def _uv_area(frame: Frame, P) -> float:
    uv = frame.uv(P)
    if frame.kind != "plane":
        uv[:, 0] = np.unwrap(uv[:, 0])
        if frame.kind == "torus":
            uv[:, 1] = np.unwrap(uv[:, 1])
    x, y = uv[:, 0], uv[:, 1]
    return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _polyline3d(b: AnalyticBrepText, g: EdgeGeom) -> int:
    n = len(g.points)
    return b.bspline_curve3d(1, g.points, list(g.params), [2] + [1] * (n - 2) + [2])


def build_analytic_solid(V, T, seg, tol: Optional[float] = None):
    """(FreeCAD shape, report) of the all-analytic solid of the segmented mesh (AnalyticShellError when
    some triangle is in no region or a face is of an unsupported layout)."""
    from .build import shape_from_brep_text
    shell = assemble_shell(V, T, seg)
    text, report = write_shell(shell, tol if tol is not None else max(1e-7, 20 * seg.tol))
    shape = shape_from_brep_text(text)
    report["text"] = text
    return shape, report
