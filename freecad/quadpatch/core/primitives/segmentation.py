"""Which triangles of a mesh sample one plane, cylinder, cone, sphere or torus (numpy only).

Why: meshes exported from CAD (STL of a machined part) are made of such
surfaces, each fanned into long thin triangles; one exact face per surface is
what the part was, where patches would give hundreds of faces.  A CAD
tessellation puts every vertex on its face's surface (to the file's rounding,
see tolerance.py), so a surface is accepted only where all its vertices are
within ``tol`` of it: nothing is "roughly" planar or cylindrical.

How, in passes over the triangles (each deterministic):

0. scan screen: a spread sample of vertices is tested for its two-ring lying on
   a cyclide or a plane (screen.py); a scan fails nearly everywhere and gets
   no region at all, at the cost of one small batched eigenproblem;
1. planes: edges whose two triangles are coplanar link them; each linked
   component that fits one plane is a candidate (planes.py).  Big ones (that
   cannot be one quad strip of a curved surface) are accepted now;
2. curved, whole: each smooth component of what is left (cut at creases) is
   fitted as a whole by each kind -- a cylinder bounded by planes, a sphere,
   a torus are one fit each;
3. curved, grown: seeds are vertices whose two-ring lies on one cyclide
   (cleanest first), then triangles next to regions found (narrow fillets);
   each seed grows a region for every kind (fit, take the frontier triangles
   within tol, refit).  Of the kinds that grow from one seed, the one covering
   most triangles wins, then the one whose triangles' centroids lie clearly
   nearer it (a tessellation's chords are short on the true surface: this
   tells a fillet's cylinder from a sphere through the same vertices), then
   the simplest; the seeds' regions are then accepted biggest first, so a
   small wrong region never cuts a big right one (fewest faces);
4. the small plane candidates left, then greedy planes in what remains, on
   meshes that are mostly covered already (a CAD part);
5. clean-up: planes meeting other planes at shallow angles are facets of one
   smooth surface (an extruded freeform profile), not faces, and small regions
   must be bounded mostly by creases or by regions kept: both are dropped.

A region is accepted only if every one of its vertices is within ``tol`` of
its least-squares surface, every triangle's normal is within
``normal_angle`` of the surface's and on the same side, and it is big enough
to pay off (see :data:`MIN_TRIANGLES`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

from .fitting import FITS, fit_plane, refit
from .meshgraph import MeshGraph, mesh_graph
from .planes import linked_components, plane_candidates
from .screen import cyclide_test, looks_scanned, rings, vertex_adjacency
from .surfaces import FREEDOM, KINDS, Primitive
from .tolerance import RELATIVE_TOLERANCE, tolerance

#: Largest angle between a triangle's normal and its surface's normal at the triangle's centroid (a
#: coarse CAD tessellation spans up to ~0.5 rad per triangle, so its normal is off by ~0.25 rad).
NORMAL_ANGLE = 0.7
#: Largest angle between the normals of two neighbouring triangles of one curved region: a sharper edge
#: is a crease between faces (a box's vertices lie on a sphere, its faces do not).
SMOOTH_ANGLE = 0.7
#: Smallest region, in triangles, per kind: a plane of 2 triangles is already one face instead of two.
MIN_TRIANGLES = {"plane": 2, "cylinder": 4, "cone": 4, "sphere": 4, "torus": 6}
CURVED = ("cylinder", "cone", "sphere", "torus")   # the order ties are broken in (simplest first)
#: A vertex seeds a region when its two-ring is this close (in tol) to one cyclide (the screen's 8 tol
#: lets through rings over two tangent surfaces, which no single kind then fits).
RING_SEED = 1.0
#: A two-ring this far (in tol) from every cyclide refutes its vertex as part of any primitive.
REFUTED = 30.0
#: A fit whose rms distance is still this many tol after a few descent steps is given up.
GIVE_UP = 30.0
#: Two plane regions meeting at a smaller angle are facets of one smooth surface, not two faces.
FACET_ANGLE = 0.1
#: Regions smaller than this (in triangles) must be bounded mostly by creases or other regions.
STRAY_TRIANGLES = 24

__all__ = ["segment", "tolerance", "Segmentation", "RELATIVE_TOLERANCE", "NORMAL_ANGLE"]


@dataclass
class Segmentation:
    """Regions of a mesh that sample one primitive each.

    region (M,) int: the region of each triangle, -1 for none;
    primitives: one :class:`~.surfaces.Primitive` per region (region ids index it);
    tol: the distance tolerance used (mesh units);
    kinds (R,) int: index into :data:`~.surfaces.KINDS` per region;
    origins (R, 3), axes (R, 3), radii (R,), minors (R,), half_angles (R,): the parameters as arrays;
    max_distance (R,): the largest distance of a region vertex from its surface.
    """

    region: np.ndarray
    primitives: List[Primitive]
    tol: float
    max_distance: np.ndarray
    kinds: np.ndarray = field(init=False)
    origins: np.ndarray = field(init=False)
    axes: np.ndarray = field(init=False)
    radii: np.ndarray = field(init=False)
    minors: np.ndarray = field(init=False)
    half_angles: np.ndarray = field(init=False)

    def __post_init__(self):
        p = self.primitives
        self.kinds = np.array([KINDS.index(q.kind) for q in p], dtype=np.int64)
        self.origins = np.array([q.origin for q in p], dtype=np.float64).reshape(-1, 3)
        self.axes = np.array([q.axis for q in p], dtype=np.float64).reshape(-1, 3)
        self.radii = np.array([q.radius for q in p], dtype=np.float64)
        self.minors = np.array([q.minor for q in p], dtype=np.float64)
        self.half_angles = np.array([q.half_angle for q in p], dtype=np.float64)

    @property
    def count(self) -> int:
        return len(self.primitives)

    def triangles(self, r: int) -> np.ndarray:
        """The triangle indices (k,) of region r, ascending."""
        return np.flatnonzero(self.region == r)

    def kind_counts(self) -> dict:
        out = {k: 0 for k in KINDS}
        for q in self.primitives:
            out[q.kind] += 1
        return out


def segment(V, T, tol: Optional[float] = None, normal_angle: float = NORMAL_ANGLE) -> Segmentation:
    """The primitive regions of the mesh V (N, 3) float, T (M, 3) int.

    tol: distance tolerance (default :func:`tolerance` of V).  Deterministic: the same arrays give
    the same regions, numbered by the order they were found (big planes first, larger first).
    """
    V = np.asarray(V, dtype=np.float64)
    T = np.asarray(T, dtype=np.int64)
    tol = tolerance(V) if tol is None else float(tol)
    valid = np.linalg.norm(np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]), axis=1) > 0
    used = np.unique(T[valid])
    start, nbr = vertex_adjacency(T[valid], len(V))
    if not len(used) or looks_scanned(V, start, nbr, used, tol):
        # a scan: no surface of it is exact
        return Segmentation(np.full(len(T), -1, dtype=np.int64), [], tol, np.zeros(0))
    g = mesh_graph(V, T)
    grower = _Grower(V, T, g, tol, float(np.cos(normal_angle)))
    candidates, unsure = plane_candidates(V, T, g, tol, grower.cos_normal, grower.valid)
    small = []
    for prim, tris, worst in candidates:
        if _big_plane(V, T, tris, g, tol):
            grower.accept(prim, tris, worst)
        else:
            small.append((prim, tris, worst))
    grower.greedy_planes(np.flatnonzero(unsure), big_only=True)
    grower.curved()
    # four vertices of a noisy scan fall on one plane by chance now and then: small planes count only
    # where they and the regions found make up most of the mesh (a CAD part)
    held = sum(len(tris) for _, tris, _ in small if np.all(grower.region[tris] == -1))
    if 2 * (np.count_nonzero(grower.region >= 0) + held) >= np.count_nonzero(grower.valid):
        for prim, tris, worst in small:
            if np.all(grower.region[tris] == -1):
                grower.accept(prim, tris, worst)
        grower.greedy_planes(np.flatnonzero((grower.region == -1) & grower.valid), big_only=False)
    grower.drop_facets()
    grower.drop_stray_regions()
    return grower.result()


class _Grower:
    """The state of one segmentation: which triangles are taken, and the regions so far."""

    def __init__(self, V, T, g: MeshGraph, tol: float, cos_normal: float):
        self.V, self.T, self.g, self.tol, self.cos_normal = V, T, g, tol, cos_normal
        self.region = np.full(len(T), -1, dtype=np.int64)
        self.primitives: List[Primitive] = []
        self.max_distance: List[float] = []
        self.valid = g.areas > 0
        self.smooth = g.smooth_sides(float(np.cos(SMOOTH_ANGLE)))
        self.tried = np.zeros(len(T), dtype=bool)
        self._vt = None

    def result(self) -> Segmentation:
        return Segmentation(self.region, self.primitives, self.tol, np.array(self.max_distance))

    def drop_facets(self):
        """Drop plane regions most of whose boundary is a shallow edge (under :data:`FACET_ANGLE`) to
        another plane region: those are facets of one smooth surface (an extruded freeform profile's
        planar strips), not faces -- a B-rep's planar faces meet at real creases."""
        nb = self.g.neighbours
        plane = np.array([p.kind == "plane" for p in self.primitives] + [False])
        reg = self.region
        shallow_edge = self.g.smooth_sides(float(np.cos(FACET_ANGLE)))
        drop = []
        for r in np.flatnonzero(plane[:-1]):
            tris = np.flatnonzero(reg == r)
            across = np.where(nb[tris] >= 0, reg[np.maximum(nb[tris], 0)], -1)
            boundary = across != r
            facet = boundary & shallow_edge[tris] & (across >= 0) & plane[across]
            if 2 * np.count_nonzero(facet) > np.count_nonzero(boundary):
                drop.append(r)
        for r in drop:
            self.region[self.region == r] = -1

    def drop_stray_regions(self):
        """Keep regions of fewer than :data:`STRAY_TRIANGLES` triangles only where most of their boundary
        is firm -- a crease, or a region kept -- and renumber.

        Regions that big are kept; then, until nothing changes, a small region is kept when firm edges
        make up most of its boundary.  A CAD face that small is bounded by creases or by other faces; a
        flat or round spot of a freeform surface (found because its few vertices happen to lie on a
        primitive) runs smoothly into the triangles around it, or into other such spots.
        """
        nb = self.g.neighbours
        counts = np.bincount(self.region[self.region >= 0], minlength=len(self.primitives))
        kept = counts >= STRAY_TRIANGLES
        while True:
            changed = False
            for r in np.flatnonzero(~kept & (counts > 0)):
                tris = np.flatnonzero(self.region == r)
                other = nb[tris]
                across = np.where(other >= 0, self.region[np.maximum(other, 0)], -1)
                boundary = across != r
                firm = boundary & (~self.smooth[tris] | ((across >= 0) & kept[np.maximum(across, 0)]))
                if 2 * np.count_nonzero(firm) > np.count_nonzero(boundary):
                    kept[r] = changed = True
            if not changed:
                break
        keep = np.flatnonzero(kept)
        remap = np.full(len(self.primitives) + 1, -1, dtype=np.int64)
        remap[keep] = np.arange(len(keep))
        self.region = remap[self.region]
        self.primitives = [self.primitives[i] for i in keep]
        self.max_distance = [self.max_distance[i] for i in keep]

    # ---- checks ---------------------------------------------------------------
    def fits(self, prim: Primitive, tris) -> Tuple[bool, float, float]:
        """(ok, largest vertex distance, largest centroid distance) of triangles tris (k,) against prim."""
        tris = np.asarray(tris)
        verts = np.unique(self.T[tris])
        d = np.abs(prim.distance(self.V[verts]))
        worst = float(d.max()) if len(d) else 0.0
        centres = self.g.centroids[tris]
        dots = np.einsum("ij,ij->i", prim.normal(centres), self.g.normals[tris])
        same_side = bool(np.all(dots > 0) or np.all(dots < 0))
        ok = worst <= self.tol and same_side and bool(np.all(np.abs(dots) >= self.cos_normal))
        return ok, worst, float(np.abs(prim.distance(centres)).max())

    def triangle_ok(self, prim: Primitive, tris, sign: float) -> np.ndarray:
        """Per triangle of tris (k,): all three vertices within tol and the normal consistent (bool (k,))."""
        P = self.V[self.T[tris]].reshape(-1, 3)
        close = (np.abs(prim.distance(P)) <= self.tol).reshape(-1, 3).all(axis=1)
        dots = np.einsum("ij,ij->i", prim.normal(self.g.centroids[tris]), self.g.normals[tris]) * sign
        return close & (dots >= self.cos_normal)

    def frontier(self, members: np.ndarray, inside: np.ndarray) -> np.ndarray:
        """Free valid triangles edge-adjacent over smooth sides to the region marked in ``inside``."""
        nb = np.unique(self.g.neighbours[members].ravel()[self.smooth[members].ravel()])
        return nb[(self.region[nb] == -1) & ~inside[nb] & self.valid[nb]]

    def accept(self, prim: Primitive, tris, worst: float):
        self.region[tris] = len(self.primitives)
        self.primitives.append(prim)
        self.max_distance.append(worst)

    def grow(self, prim: Primitive, seed: np.ndarray, refit_members, max_rounds: int = 6) -> np.ndarray:
        """The region grown from seed (k,) over free neighbours that fit prim (refit as it doubles)."""
        inside = np.zeros(len(self.T), dtype=bool)
        inside[seed] = True
        members = seed
        sign = 1.0 if np.sum(prim.normal(self.g.centroids[seed]) * self.g.normals[seed]) >= 0 else -1.0
        last_fit = len(members)
        for _ in range(max_rounds):
            while True:
                cand = self.frontier(members, inside)
                good = cand[self.triangle_ok(prim, cand, sign)] if len(cand) else cand
                if not len(good):
                    break
                inside[good] = True
                members = np.flatnonzero(inside)
            if len(members) < 2 * last_fit or refit_members is None:
                break
            new = refit_members(members)
            if new is None or not self.fits(new, members)[0]:
                break
            prim, last_fit = new, len(members)
        return members

    # ---- planes ---------------------------------------------------------------
    def greedy_planes(self, allowed: np.ndarray, big_only: bool):
        """Planes grown one by one from the largest triangles of allowed (k,) (where linking failed)."""
        if not len(allowed):
            return
        mask = np.zeros(len(self.T), dtype=bool)
        mask[allowed] = True
        saved = self.valid
        self.valid = saved & mask
        try:
            for t in allowed[np.lexsort((allowed, -self.g.areas[allowed]))]:
                if self.region[t] != -1 or not self.valid[t]:
                    continue
                prim = Primitive("plane", self.g.centroids[t], self.g.normals[t])
                tris = self.grow(prim, np.array([t]), lambda tr: fit_plane(self.V[np.unique(self.T[tr])]))
                if len(tris) < MIN_TRIANGLES["plane"]:
                    continue
                prim = _oriented(fit_plane(self.V[np.unique(self.T[tris])]), self.g.normals[tris])
                ok, worst, _ = self.fits(prim, tris)
                if ok and (not big_only or _big_plane(self.V, self.T, tris, self.g, self.tol)):
                    self.accept(prim, tris, worst)
        finally:
            self.valid = saved

    # ---- curved -----------------------------------------------------------------
    def curved(self):
        """Curved regions: whole smooth components first, then (unless the mesh is a scan) seeds."""
        free = (self.region == -1) & self.valid
        if not free.any():
            return
        for tris in self.free_components(free):
            if len(tris) >= MIN_TRIANGLES["cylinder"]:
                found = self.whole(tris)
                if found is not None:
                    self.accept(*found)
        free = (self.region == -1) & self.valid
        if not free.any():
            return
        split, Ts = self.split_vertices(free)
        start, nbr = vertex_adjacency(Ts[free], len(split))
        candidates = np.unique(Ts[free])
        if looks_scanned(self.V[split], start, nbr, candidates, self.tol):
            return
        R = rings(start, nbr, candidates)
        verdict, far = cyclide_test(self.V[split], R, self.tol, distances=True)
        # a triangle all of whose vertices have rings on no cyclide lies on no primitive but a narrow one
        # (a fillet a few triangles wide has rings of too few points, or rings onto its neighbours)
        refuted = np.zeros(len(self.T), dtype=bool)
        bad = np.zeros(len(split), dtype=bool)
        bad[candidates] = (verdict == 0) & (far > REFUTED * self.tol)
        refuted = bad[Ts].all(axis=1)
        passing = np.flatnonzero((verdict == 1) & (far <= RING_SEED * self.tol))
        passing = passing[np.lexsort((passing, far[passing]))]      # the cleanest rings first
        self.settle(self.ring_hypotheses(Ts, free, candidates[passing], R[passing]))
        for _ in range(8):        # narrow regions wedged between found ones
            before = len(self.primitives)
            near = self.next_to_regions()
            self.settle(self.seed_hypotheses(near[~refuted[near]]))
            if len(self.primitives) == before:
                break

    def settle(self, hypotheses):
        """Accept hypotheses (primitive, triangles, worst, centroid distance, rank), most triangles first;
        one that lost triangles to a bigger one keeps its largest connected free part if that still
        fits (fewest faces: a big region is never cut by a small one found earlier)."""
        for prim, tris, *_ in sorted(hypotheses, key=lambda h: (-len(h[1]), h[4], int(h[1][0]))):
            tris = tris[self.region[tris] == -1]
            if len(tris) < MIN_TRIANGLES[prim.kind]:
                continue
            tris = self.largest_part(tris)
            ok, worst, _ = self.fits(prim, tris)
            if ok and len(tris) >= MIN_TRIANGLES[prim.kind] and not self.planar(tris):
                self.accept(prim, tris, worst)

    def largest_part(self, tris) -> np.ndarray:
        """The largest edge-connected part of the triangles tris (k,) (ties: the one with the lowest index)."""
        inside = np.zeros(len(self.T), dtype=bool)
        inside[tris] = True
        nb = self.g.neighbours[tris]
        ok = (nb >= 0) & inside[np.maximum(nb, 0)]
        local = np.full(len(self.T), -1, dtype=np.int64)
        local[tris] = np.arange(len(tris))
        pairs = np.column_stack([np.repeat(np.arange(len(tris)), 3)[ok.ravel()], local[nb[ok]]])
        label = linked_components(len(tris), pairs)
        labs, counts = np.unique(label, return_counts=True)
        return tris[label == labs[int(np.argmax(counts))]]

    def free_components(self, free) -> List[np.ndarray]:
        """The smooth components of the free triangles (free (M,) bool), biggest first."""
        nb = self.g.neighbours
        tri = np.repeat(np.arange(len(self.T)), 3)
        ok = self.smooth.ravel() & free[tri] & free[np.maximum(nb.ravel(), 0)]
        label = linked_components(len(self.T), np.column_stack([tri[ok], nb.ravel()[ok]]))
        label = np.where(free, label, -1)
        labs, counts = np.unique(label[label >= 0], return_counts=True)
        order = np.lexsort((labs, -counts))
        return [np.flatnonzero(label == lab) for lab in labs[order]]

    def split_vertices(self, free):
        """(vertex of each split vertex (N',), T' (M, 3)): vertices split by smooth component, so
        that rings do not cross creases."""
        comp = np.full(len(self.T), -1, dtype=np.int64)
        for i, tris in enumerate(self.free_components(free)):
            comp[tris] = i
        keys = np.stack([np.repeat(comp, 3), self.T.ravel()], axis=1)
        split, inverse = np.unique(keys, axis=0, return_inverse=True)
        return split[:, 1], inverse.ravel().reshape(self.T.shape)

    def whole(self, tris):
        """(primitive, triangles, worst) of the best kind fitting all of tris (k,), or None."""
        if self.planar(tris):
            return None
        verts = np.unique(self.T[tris])
        P, N, C = self.V[verts], self.g.normals[tris], self.g.centroids[tris]
        found = []
        for rank, kind in enumerate(CURVED):
            if len(verts) < FREEDOM[kind] + 2:
                continue
            try:
                prim = FITS[kind](P, N, C, give_up=GIVE_UP * self.tol)
            except (np.linalg.LinAlgError, ValueError, FloatingPointError):
                prim = None
            if prim is None:
                continue
            ok, worst, sag = self.fits(prim, tris)
            if ok:
                found.append((prim, tris, worst, sag, rank))
        best = _choose(found, self.tol)
        return None if best is None else best[:3]

    def next_to_regions(self) -> np.ndarray:
        nb = self.g.neighbours
        taken = self.region >= 0
        touch = ((nb >= 0) & taken[np.maximum(nb, 0)]).any(axis=1)
        return np.flatnonzero(touch & (self.region < 0) & self.valid)

    def seed_hypotheses(self, seeds) -> list:
        """Regions grown from each free seed (k,) not tried before and in no region grown before,
        biggest triangles first."""
        seeds = np.asarray(seeds)
        out = []
        claimed = np.zeros(len(self.T), dtype=bool)
        for t in seeds[np.lexsort((seeds, -self.g.areas[seeds]))]:
            if self.region[t] >= 0 or self.tried[t] or claimed[t]:
                continue
            self.tried[t] = True
            best = _choose([f for f in (self.grow_curved(kind, int(t), rank)
                                        for rank, kind in enumerate(CURVED)) if f is not None], self.tol)
            if best is not None:
                out.append(best)
                claimed[best[1]] = True
                self.tried[best[1]] = False
        return out

    def grow_curved(self, kind: str, t: int, rank: int):
        """(primitive, triangles, worst, centroid distance, rank) of the kind grown from t, or None."""
        members = _seed_set(self, kind, t)
        if len(np.unique(self.T[members])) < FREEDOM[kind] + 3:
            return None
        prim = _trimmed_fit(self, kind, members, t)
        if prim is None:
            return None
        return self.grow_from(kind, prim, members, rank, t)

    def grow_from(self, kind: str, prim: Primitive, members, rank: int, t: int = -1):
        """The region of members (k,) (fitted by prim) grown as far as the kind goes, as grow_curved."""
        members = members[self.triangle_ok(prim, members, 1.0) | self.triangle_ok(prim, members, -1.0)]
        if (t >= 0 and t not in members) or not len(members) or not self.fits(prim, members)[0]:
            return None
        for _ in range(12):
            members = self.grow(prim, members, lambda tr: _fit_region(self, kind, tr, prim))
            new = _fit_region(self, kind, members, prim)
            if new is not None and self.fits(new, members)[0]:
                prim = new
            inside = np.zeros(len(self.T), dtype=bool)
            inside[members] = True
            cand = self.frontier(members, inside)
            if not len(cand):
                break
            far = np.abs(prim.distance(self.V[self.T[cand]].reshape(-1, 3))).reshape(-1, 3).max(axis=1)
            if far.min() > 1e3 * self.tol:
                break
            trial = np.union1d(members, [cand[int(np.argmin(far))]])
            new = _fit_region(self, kind, trial, prim)
            if new is None or not self.fits(new, trial)[0]:
                break
            prim, members = new, trial
        if len(members) < MIN_TRIANGLES[kind] or self.planar(members):
            return None
        ok, worst, sag = self.fits(prim, members)
        return (prim, members, worst, sag, rank) if ok else None

    def planar(self, tris) -> bool:
        """Whether the vertices of tris (k,) lie on one plane within tol (then it is a plane's region)."""
        P = self.V[np.unique(self.T[tris])]
        return bool(np.abs(fit_plane(P).distance(P)).max() <= self.tol)

    def ring_hypotheses(self, Ts, free, passing, R) -> list:
        """Regions grown from the free triangles inside the ring R[i] (K,) of each passing split vertex
        (k,) whose triangles are in no region grown before."""
        n_split = int(Ts.max()) + 1
        out = []
        claimed = np.zeros(len(self.T), dtype=bool)
        inring = np.zeros(n_split, dtype=bool)
        failed = np.zeros(len(self.T), dtype=bool)
        for v, ring in zip(passing, R):
            around = self.vertex_triangles(Ts, v)
            if 2 * np.count_nonzero(claimed[around] | ~free[around]) >= len(around) or failed[around].all():
                continue
            ring = ring[ring >= 0]
            near = np.unique(np.concatenate([self.vertex_triangles(Ts, w) for w in ring]))
            inring[ring] = True
            members = near[inring[Ts[near]].all(axis=1) & free[near] & ~claimed[near]]
            inring[ring] = False
            if not len(members):
                continue
            found = []
            for rank, kind in enumerate(CURVED):
                prim = _fit_region(self, kind, members)
                if prim is not None and self.fits(prim, members)[0]:
                    f = self.grow_from(kind, prim, members, rank)
                    if f is not None:
                        found.append(f)
                        break           # a ring of two dozen exact points is one kind's, the simplest
            best = _choose(found, self.tol)
            if best is not None:
                out.append(best)
                claimed[best[1]] = True
            else:
                failed[around] = True       # the rings of its neighbours overlap it: try them once more only
        return out

    def vertex_triangles(self, Ts, v: int) -> np.ndarray:
        if getattr(self, "_vt", None) is None or self._vt[0] is not Ts:
            flat = Ts.ravel()
            order = np.argsort(flat, kind="stable")
            start = np.concatenate([[0], np.cumsum(np.bincount(flat, minlength=int(flat.max()) + 1))])
            self._vt = (Ts, order // 3, start)
        _, tri, start = self._vt
        return tri[start[v]:start[v + 1]]


def _choose(found, tol: float):
    """Of (primitive, triangles, worst, centroid distance, rank) hypotheses, the one covering most
    triangles; among equals, the one whose centroids are clearly nearer its surface, else the
    simplest kind.  None for none."""
    if not found:
        return None
    most = max(len(f[1]) for f in found)
    best = None
    for f in sorted((f for f in found if len(f[1]) == most), key=lambda f: f[4]):
        if best is None or f[3] < 0.8 * best[3] - tol:
            best = f
    return best


def _on_line(P, a, b, tol) -> np.ndarray:
    """(n,) bool: the points P (n, 3) within tol of the line through a and b."""
    d = b - a
    length = np.linalg.norm(d)
    if length == 0:
        return np.zeros(len(P), dtype=bool)
    return np.linalg.norm(np.cross(P - a, d / length), axis=1) <= tol


def _big_plane(V, T, tris, g: MeshGraph, tol) -> bool:
    """Whether a planar region cannot be a strip of a cylinder, cone, sphere or torus.

    Such strips are one row of planar quads: 4 vertices, or all vertices on two lines (a cylinder's or
    a cone's generators).  A strip's largest triangle has an edge on one of the two lines.
    """
    verts = np.unique(T[tris])
    if len(tris) < 3 or len(verts) <= 4:
        return False
    P = V[verts]
    t = tris[int(np.argmax(g.areas[tris]))]
    for k in range(3):
        a, b = V[T[t, k]], V[T[t, (k + 1) % 3]]
        rest = P[~_on_line(P, a, b, tol)]
        if len(rest) < 2:
            return False
        far = rest[int(np.argmax(np.linalg.norm(rest - rest[0], axis=1)))]
        if _on_line(rest, rest[0], far, tol).all():
            return False
    return True


def _oriented(prim: Primitive, normals) -> Primitive:
    """A plane whose normal points the way most of its triangles' normals (k, 3) do."""
    if prim.kind == "plane" and float(np.sum(normals @ prim.axis)) < 0:
        return Primitive("plane", prim.origin, -prim.axis)
    return prim


def _fit_region(grower: _Grower, kind: str, tris, start: Optional[Primitive] = None) -> Optional[Primitive]:
    """The kind's least-squares surface of the triangles tris (k,) (points, normals, centroids);
    from ``start`` (a few polishing steps) when given."""
    verts = np.unique(grower.T[tris])
    try:
        give_up = GIVE_UP * grower.tol
        if start is not None:
            return refit(start, grower.V[verts], give_up=give_up)
        return FITS[kind](grower.V[verts], grower.g.normals[tris], grower.g.centroids[tris], give_up=give_up)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        return None


def _seed_set(grower: _Grower, kind: str, t: int) -> np.ndarray:
    """Seed triangle t and free edge-neighbours of the set, the one whose normal is nearest t's first,
    until the kind is over-determined (a best-first flood: across a crease between two surfaces
    normals turn faster than within one, so the set stays on t's surface as long as it can)."""
    need = FREEDOM[kind] + 3
    inside = np.zeros(len(grower.T), dtype=bool)
    inside[t] = True
    members = [t]
    verts = set(int(v) for v in grower.T[t])
    n0 = grower.g.normals[t]
    for _ in range(24):
        if len(verts) >= need:
            break
        cand = grower.frontier(np.array(members), inside)
        if not len(cand):
            break
        pick = int(cand[int(np.argmax(grower.g.normals[cand] @ n0))])
        inside[pick] = True
        members.append(pick)
        verts.update(int(v) for v in grower.T[pick])
    return np.sort(np.array(members))


def _trimmed_fit(grower: _Grower, kind: str, members, t: int, drops: int = 8) -> Optional[Primitive]:
    """The kind fitted to the seed set members (k,), dropping the worst-fitting triangle (never the seed
    t) while it does not fit: a seed next to another surface starts with a few of its triangles."""
    need = FREEDOM[kind] + 3
    for _ in range(drops):
        prim = _fit_region(grower, kind, members)
        if prim is None:
            return None
        if grower.fits(prim, members)[0]:
            return prim
        far = np.abs(prim.distance(grower.V[grower.T[members]].reshape(-1, 3))).reshape(-1, 3).max(axis=1)
        far[members == t] = -1.0
        members = np.delete(members, int(np.argmax(far)))
        if len(np.unique(grower.T[members])) < need:
            return None
    return None
