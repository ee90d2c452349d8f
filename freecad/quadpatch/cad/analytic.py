"""Geometry for exact analytic faces: surface frames, (u, v) maps, region boundaries, BRep records.

Why: the segmentation (core/primitives) says which triangles sample a plane,
cylinder, cone, sphere or torus; the shell writer needs, for each such
region, the OpenCASCADE surface it becomes, the region's boundary loops as
chains of mesh edges, and for the edges between two analytic regions the
exact curve (line or circle) with its pcurve on each surface.  This module
computes those with numpy and writes them as BRep text records, extending
:class:`~freecad.quadpatch.cad.breptext.BrepText` (it does not import
FreeCAD, so it is cheap to test).

Parametrisations are OpenCASCADE's (gp_Pln, gp_Cylinder, gp_Cone, gp_Sphere,
gp_Torus), with a right-handed frame (origin O, axis Z, X, Y = Z x X):

* plane     P = O + u X + v Y
* cylinder  P = O + R (cos u X + sin u Y) + v Z
* cone      P = O + (R + v sin a)(cos u X + sin u Y) + v cos a Z    (O on the axis where the radius is R)
* sphere    P = O + R cos v (cos u X + sin u Y) + R sin v Z
* torus     P = O + (R + r cos v)(cos u X + sin u Y) + r sin v Z

BRep text records (GeomTools_SurfaceSet / GeomTools_CurveSet / GeomTools_Curve2dSet):
surfaces ``1 O Z X Y`` plane, ``2 O Z X Y R`` cylinder, ``3 O Z X Y R a`` cone,
``4 O Z X Y R`` sphere, ``5 O Z X Y R r`` torus; 3D curves ``1 P D`` line,
``2 O Z X Y R`` circle; 2D curves ``1 P D`` line, ``2 O X Y R`` circle.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..core.primitives.surfaces import Primitive, unit
from .breptext import BrepText

SURFACE_CODE = {"plane": 1, "cylinder": 2, "cone": 3, "sphere": 4, "torus": 5}


@dataclass(frozen=True)
class Frame:
    """An OpenCASCADE surface: kind, right-handed frame (origin, z, x; y = z x x) and radii.

    For a cone, origin is the point of the axis at the reference radius ``radius`` (0 at the apex is
    allowed by the format, but a face through the apex needs a degenerate edge).
    """

    kind: str
    origin: np.ndarray
    z: np.ndarray
    x: np.ndarray
    radius: float = 0.0
    minor: float = 0.0
    half_angle: float = 0.0

    @property
    def y(self) -> np.ndarray:
        return np.cross(self.z, self.x)

    def point(self, u, v) -> np.ndarray:
        """Points (n, 3) at parameters u, v (n,)."""
        u = np.asarray(u, dtype=np.float64)[:, None]
        v = np.asarray(v, dtype=np.float64)[:, None]
        O, X, Y, Z = self.origin, self.x, self.y, self.z
        if self.kind == "plane":
            return O + u * X + v * Y
        ring = np.cos(u) * X + np.sin(u) * Y
        if self.kind == "cylinder":
            return O + self.radius * ring + v * Z
        if self.kind == "cone":
            s, c = np.sin(self.half_angle), np.cos(self.half_angle)
            return O + (self.radius + v * s) * ring + v * c * Z
        if self.kind == "sphere":
            return O + self.radius * (np.cos(v) * ring + np.sin(v) * Z)
        return O + (self.radius + self.minor * np.cos(v)) * ring + self.minor * np.sin(v) * Z

    def uv(self, P) -> np.ndarray:
        """Parameters (n, 2) of the points of the surface nearest P (n, 3); angles in (-pi, pi]."""
        w = np.asarray(P, dtype=np.float64) - self.origin
        x, y, z = w @ self.x, w @ self.y, w @ self.z
        if self.kind == "plane":
            return np.column_stack([x, y])
        u = np.arctan2(y, x)
        rho = np.hypot(x, y)
        if self.kind == "cylinder":
            return np.column_stack([u, z])
        if self.kind == "cone":
            s, c = np.sin(self.half_angle), np.cos(self.half_angle)
            return np.column_stack([u, (rho - self.radius) * s + z * c])
        if self.kind == "sphere":
            return np.column_stack([u, np.arctan2(z, rho)])
        return np.column_stack([u, np.arctan2(z, rho - self.radius)])

    def record(self) -> Tuple[str, np.ndarray]:
        """(record code text, its numbers) of the surface for BRep text."""
        nums = [self.origin, self.z, self.x, self.y]
        extra = {"plane": [], "cylinder": [self.radius], "cone": [self.radius, self.half_angle],
                 "sphere": [self.radius], "torus": [self.radius, self.minor]}[self.kind]
        return f"{SURFACE_CODE[self.kind]} ", np.concatenate([np.ravel(n) for n in nums] + [np.array(extra)])


def _perpendicular(z) -> np.ndarray:
    e = np.eye(3)[int(np.argmin(np.abs(z)))]
    return unit(np.cross(z, e))


def surface_frame(prim: Primitive, points, x_hint=None) -> Frame:
    """The OpenCASCADE frame of prim for a region with vertices points (n, 3).

    u = 0 (the seam of a periodic surface) is put at x_hint's direction when given (a boundary vertex,
    for a full revolution), else in the middle of the widest angular gap of the points, so that a
    region that does not go all the way round never straddles the seam.  A cone's origin is moved to
    the points' nearest axis point (its apex cannot carry a face).
    """
    P = np.asarray(points, dtype=np.float64)
    z = unit(prim.axis) if prim.kind != "sphere" else _sphere_axis(prim, P)
    x0 = _perpendicular(z)
    if prim.kind == "plane":
        return Frame("plane", prim.origin, z, x0)
    y0 = np.cross(z, x0)
    w = P - prim.origin
    if x_hint is not None:
        h = np.asarray(x_hint, dtype=np.float64) - prim.origin
        x = unit(h - (h @ z) * z)
    else:
        ang = np.sort(np.arctan2(w @ y0, w @ x0))
        gaps = np.diff(np.concatenate([ang, [ang[0] + 2 * np.pi]]))
        i = int(np.argmax(gaps))
        mid = ang[i] + gaps[i] / 2
        x = np.cos(mid) * x0 + np.sin(mid) * y0
    if prim.kind == "cone":
        h = w @ z
        ref = float(h.min())
        origin = prim.origin + ref * z
        radius = ref * np.tan(prim.half_angle)
        return Frame("cone", origin, z, x, radius=float(radius), half_angle=prim.half_angle)
    return Frame(prim.kind, prim.origin, z, x, radius=prim.radius, minor=prim.minor)


def _sphere_axis(prim: Primitive, P) -> np.ndarray:
    """A sphere's axis that keeps both poles as far as it can from the region's points (n, 3)."""
    d = unit(P - prim.origin)
    m = d.mean(axis=0)
    if np.linalg.norm(m) < 1e-9:          # the whole sphere: any axis
        return np.array([0.0, 0.0, 1.0])
    _, _, vt = np.linalg.svd(d, full_matrices=False)
    return unit(vt[-1])                  # the direction the points spread least along


# ---- region boundaries ----------------------------------------------------------
def boundary_loops(T, region) -> Dict[int, List[np.ndarray]]:
    """Per region id, its boundary loops as vertex chains (k,) int, each oriented as the region's
    triangles are (the region on the left when the mesh is seen from outside), in a fixed order.

    A loop is closed (its last vertex connects back to its first).  A vertex where a loop touches
    itself is left as it comes; loops are split there by the order of the half-edges.
    """
    T = np.asarray(T, dtype=np.int64)
    region = np.asarray(region)
    half = np.stack([T, np.roll(T, -1, axis=1)], axis=2).reshape(-1, 2)
    owner = np.repeat(region, 3)
    out: Dict[int, List[np.ndarray]] = {}
    for r in np.unique(region[region >= 0]):
        hr = half[owner == r]
        key = {(int(a), int(b)) for a, b in hr}
        border = sorted((a, b) for a, b in key if (b, a) not in key)
        nxt: Dict[int, List[int]] = {}
        for a, b in border:
            nxt.setdefault(a, []).append(b)
        loops = []
        used = set()
        for a, b in border:
            if (a, b) in used:
                continue
            loop = [a]
            cur = (a, b)
            while cur not in used:
                used.add(cur)
                loop.append(cur[1])
                options = [c for c in nxt.get(cur[1], []) if (cur[1], c) not in used]
                if not options:
                    break
                cur = (cur[1], options[0])
            if loop[-1] == loop[0]:
                loop.pop()
            loops.append(np.array(loop, dtype=np.int64))
        out[int(r)] = loops
    return out


def shared_chains(T, region) -> List[Tuple[int, int, np.ndarray]]:
    """The boundary between regions cut into chains: (region a, region b, vertices (k,)), a < b.

    A chain runs along mesh edges with region a on one side and region b on the other (b is -1 for
    triangles in no region), from one vertex where three or more regions meet to the next; a closed
    chain (a whole circle) starts at its smallest vertex.  Oriented as region a's triangles are.
    """
    loops = boundary_loops(T, region)
    T = np.asarray(T, dtype=np.int64)
    half = np.stack([T, np.roll(T, -1, axis=1)], axis=2).reshape(-1, 2)
    owner = np.repeat(np.asarray(region), 3)
    side = {(int(a), int(b)): int(o) for (a, b), o in zip(half, owner)}
    chains = []
    for a, loop_list in sorted(loops.items()):
        for loop in loop_list:
            other = np.array([side.get((int(loop[(i + 1) % len(loop)]), int(loop[i])), -1)
                              for i in range(len(loop))])
            for b, verts in _split_by_neighbour(loop, other):
                if b > a or b < 0:
                    chains.append((a, b, verts))
    return chains


def _split_by_neighbour(loop, other):
    """Runs of a closed loop (k,) whose edges (i, i+1) face one region other[i]: [(region, vertices)]."""
    n = len(loop)
    changes = [i for i in range(n) if other[i] != other[i - 1]]
    if not changes:
        start = int(np.argmin(loop))
        ordered = np.roll(loop, -start)
        return [(int(other[0]), np.concatenate([ordered, ordered[:1]]))]
    out = []
    for j, s in enumerate(changes):
        e = changes[(j + 1) % len(changes)]
        idx = [(s + k) % n for k in range(((e - s) % n) or n)]
        verts = np.array([loop[i] for i in idx] + [loop[(idx[-1] + 1) % n]])
        out.append((int(other[s]), verts))
    return out


# ---- exact curves -------------------------------------------------------------------
@dataclass(frozen=True)
class Curve:
    """A line (origin, direction unit) or circle (origin = centre, z = normal, x, radius) in 3D."""

    kind: str
    origin: np.ndarray
    z: np.ndarray
    x: np.ndarray = None
    radius: float = 0.0

    def parameter(self, P) -> np.ndarray:
        """Parameters (n,) of points P (n, 3) on the curve (angles in (-pi, pi] for a circle)."""
        w = np.asarray(P, dtype=np.float64) - self.origin
        if self.kind == "line":
            return w @ self.z
        return np.arctan2(w @ np.cross(self.z, self.x), w @ self.x)

    def point(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)[:, None]
        if self.kind == "line":
            return self.origin + t * self.z
        return self.origin + self.radius * (np.cos(t) * self.x + np.sin(t) * np.cross(self.z, self.x))

    def distance(self, P) -> np.ndarray:
        return np.linalg.norm(self.point(self.parameter(P)) - P, axis=1)


def chain_curve(V, verts, surfaces: List[Primitive], tol: float) -> Optional[Curve]:
    """The line or circle through the chain's vertices verts (k,) that lies on every one of the
    surfaces (checked at the vertices and at the middles of the chain's segments, within tol), or None.
    """
    P = np.asarray(V, dtype=np.float64)[verts]
    candidates = []
    if not np.array_equal(P[0], P[-1]):
        candidates.append(Curve("line", P[0], unit(P[-1] - P[0])))
    for s in surfaces:
        if s.kind in ("cylinder", "cone", "torus", "sphere") or s.kind == "plane":
            c = _circle_through(P, s)
            if c is not None:
                candidates.append(c)
    for c in candidates:
        if c.distance(P).max() > tol:
            continue
        t = _unwrapped(c, P)
        mid = c.point((t[:-1] + t[1:]) / 2)
        if all(np.abs(s.distance(mid)).max() <= tol for s in surfaces):
            return c
    return None


def _unwrapped(c: Curve, P) -> np.ndarray:
    t = c.parameter(P)
    return np.unwrap(t) if c.kind == "circle" else t


def _circle_through(P, s: Primitive) -> Optional[Curve]:
    """The circle around the surface's axis (or, for a plane or sphere, the circle through the points)."""
    if s.kind in ("cylinder", "cone", "torus"):
        z = unit(s.axis)
        centre = s.origin + ((P[0] - s.origin) @ z) * z
        r = float(np.linalg.norm(P[0] - centre))
    else:
        if len(P) < 3:
            return None
        centre_p = P.mean(axis=0)
        _, _, vt = np.linalg.svd(P - centre_p, full_matrices=False)
        z = unit(vt[-1])
        x0 = _perpendicular(z)
        y0 = np.cross(z, x0)
        Q = np.column_stack([(P - centre_p) @ x0, (P - centre_p) @ y0])
        A = np.column_stack([2 * Q, np.ones(len(Q))])
        sol, *_ = np.linalg.lstsq(A, (Q * Q).sum(axis=1), rcond=None)
        centre = centre_p + sol[0] * x0 + sol[1] * y0
        r = float(np.linalg.norm(P[0] - centre))
    if not r > 0:
        return None
    return Curve("circle", centre, z, unit(P[0] - centre), r)


# ---- BRep text --------------------------------------------------------------------------
class AnalyticBrepText(BrepText):
    """BrepText with analytic surfaces, 3D lines and circles, 2D circles, 3D B-splines on given knots,
    and faces of several wires (a plane with holes)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.extra_wires: Dict[int, list] = {}
        self.degenerate: set = set()

    def degenerate_edge(self, vertex, pcurve: int, surface: int, first: float, last: float):
        """An edge with no 3D curve (a sphere's pole): one vertex, one pcurve from first to last."""
        handle = self.edge(0, first, last, vertex, vertex, [(pcurve, surface)])
        self.degenerate.add(handle[1])
        return handle

    def bspline_curve3d(self, degree: int, poles, knots, mults) -> int:
        """A non-rational 3D B-spline on the given knots (k,) and multiplicities (k,)."""
        poles = np.asarray(poles, dtype=np.float64)
        knot_text = " ".join(f"{float(k)!r} {int(m)}" for k, m in zip(knots, mults))
        self.curves3d.append((f"7 0 0  {degree} {len(poles)} {len(knots)}  ", *self._num(poles),
                              f"\n {knot_text}\n"))
        return len(self.curves3d)

    def face_with_wires(self, surface: int, wires):
        """A face bounded by wires (outer first, then holes)."""
        handle = self.face(surface, wires[0])
        if len(wires) > 1:
            self.extra_wires[handle[1]] = list(wires[1:])
        return handle

    def text(self, root) -> str:
        out = super().text(root)
        if self.degenerate:
            parts = out.split("\nEd\n")
            for e in self.degenerate:
                head, curve, rest = parts[e + 1].split("\n", 2)
                parts[e + 1] = head[:-1] + "1\n" + rest            # degenerated flag, no 3D curve line
            out = "\nEd\n".join(parts)
        if not self.extra_wires:
            return out
        counts = {k: len(v) for k, v in self.shapes.items()}
        total = sum(counts.values())
        first_wire = counts["Ve"] + counts["Ed"]
        parts = out.split("\nFa\n")
        for face, wires in self.extra_wires.items():
            refs = " ".join(f"+{total - first_wire - w[1]} 0" for w in wires)
            body = parts[face + 1]
            cut = body.index(" *")
            parts[face + 1] = body[:cut] + " " + refs + body[cut:]
        return "\nFa\n".join(parts)

    def analytic_surface(self, frame: Frame) -> int:
        code, nums = frame.record()
        self.surfaces.append((code, *self._num(nums), "\n"))
        return len(self.surfaces)

    def curve3d(self, curve: Curve) -> int:
        if curve.kind == "line":
            nums = np.concatenate([curve.origin, curve.z])
            self.curves3d.append(("1 ", *self._num(nums), "\n"))
        else:
            nums = np.concatenate([curve.origin, curve.z, curve.x, np.cross(curve.z, curve.x), [curve.radius]])
            self.curves3d.append(("2 ", *self._num(nums), "\n"))
        return len(self.curves3d)

    def circle2d(self, centre, xdir, ydir, radius: float) -> int:
        """A 2D circle C(t) = centre + radius (cos t xdir + sin t ydir); ydir = -perp(xdir) runs clockwise."""
        nums = np.concatenate([np.ravel(centre), np.ravel(xdir), np.ravel(ydir), [radius]])
        self.curves2d.append(("2 ", *self._num(nums), "\n"))
        return len(self.curves2d)
