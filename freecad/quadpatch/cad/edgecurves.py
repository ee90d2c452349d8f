"""One canonical cubic Bezier per mesh edge, computed once from global mesh data.

Why: two faces that meet must see bit-identical boundary curves.  Every patch
side and every leftover triangle side is a sequence of whole mesh edges, so if
each mesh edge owns exactly one curve (control points stored for the direction
lower vertex index -> higher vertex index and only ever reversed, never
recomputed) then every join, T-junctions included, is exact by construction.

numpy only: this module never imports FreeCAD.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .splines import thomas

#: Edges whose two triangles bend by more than this (radians) are creases and stay straight.
CREASE_ANGLE = math.radians(30.0)
#: An end tangent further than this from the chord is distrusted and the edge stays straight.
MAX_TANGENT_ANGLE = math.radians(60.0)


@dataclass
class MeshEdges:
    """Undirected edges of a triangle mesh with their canonical curves.

    keys:     sorted int64 ``lo * n_vertices + hi`` (lo < hi), one per edge.
    ends:     (E, 2) vertex indices (lo, hi).
    tri_count:(E,) number of triangles using the edge.
    straight: (E,) True where the edge's curve is the straight segment (its handles
              may be uneven where it continues a curved edge: see ``linear``).
    inner:    (E, 2, 3) the two inner Bezier control points, the first next to ``lo``.
    partner:  (E, 2) at each end (0: lo, 1: hi), the edge whose curve continues this one
              with a mirrored handle (C1 with uniform knots), or -1.
    c2:       (E, 2) True where that continuation is also C2: the two edges are
              consecutive pieces of one uniform cubic spline along a chain of edges.
    end_sector: (E, 2, 2) at each end, the sector (see _sectors) of the edge's first and
              second triangle there (the first again for an edge of one triangle).
    sector_normal: (S, 3) unit normal of each sector's tangent plane (turned to contain the
              tangent of a curve running through its vertex).
    sector_vertex: (S,) the vertex of each sector.
    corner_sector: (m, 3) the sector of each triangle corner.
    sector_shape: (S, 3, 3) each sector's shape operator (see _sector_shapes).
    """

    n_vertices: int
    keys: np.ndarray
    ends: np.ndarray
    tri_count: np.ndarray
    straight: np.ndarray
    inner: np.ndarray
    partner: np.ndarray
    c2: np.ndarray
    end_sector: np.ndarray = None
    sector_normal: np.ndarray = None
    sector_vertex: np.ndarray = None
    corner_sector: np.ndarray = None
    sector_shape: np.ndarray = None

    def corner_sector_of(self, v, w1, w2) -> np.ndarray:
        """(...,) int the sector at vertices v that edges (v, w1) and (v, w2) both border
        (a face's corner between those two sides)."""
        e1 = self.lookup(v, w1)
        e2 = self.lookup(v, w2)
        s1 = self.end_sector[e1, self.end_of(e1, v)]               # (..., 2)
        s2 = self.end_sector[e2, self.end_of(e2, v)]
        first = (s1[..., 0:1] == s2).any(-1)
        second = (s1[..., 1:2] == s2).any(-1) & ~first
        # no common one (a side on an edge of three or more triangles, which end_sector does not
        # all hold): the first sector of the side with fewer triangles
        fewer = np.where(self.tri_count[e2] < self.tri_count[e1], s2[..., 0], s1[..., 0])
        return np.where(first, s1[..., 0], np.where(second, s1[..., 1], fewer))

    def tangent_sector(self, v, w) -> np.ndarray:
        """(...,) int the sector at vertices v of the first triangle of edges (v, w)."""
        e = self.lookup(v, w)
        return self.end_sector[e, self.end_of(e, v), 0]

    def tangent_normal(self, v, w) -> np.ndarray:
        """(..., 3) unit normal of the tangent plane at vertices v of the sector of the first triangle of edges (v, w).

        The plane every curve leaving v in that sector starts in (see build_mesh_edges).
        """
        return self.sector_normal[self.tangent_sector(v, w)]

    @property
    def linear(self) -> np.ndarray:
        """(E,) True where the curve is the straight segment with evenly spaced handles (a degree-1 line)."""
        return self.straight & (self.partner < 0).all(axis=1)

    def end_of(self, e, v) -> np.ndarray:
        """0 where vertex v is the lo end of edge e, 1 where it is the hi end."""
        return (self.ends[e, 1] == v).astype(np.int64)

    def continuity(self, a, v, b) -> np.ndarray:
        """Continuity class (splines.C0, C1 or C2) of the curves of edges (a, v) and (v, b) at v.

        C1: mirrored handles (the partner relation); C2: also one spline (c2).
        """
        e1 = self.lookup(a, v)
        e2 = self.lookup(v, b)
        end = self.end_of(e1, v)
        joined = self.partner[e1, end] == e2
        return joined.astype(np.int64) + (joined & self.c2[e1, end]).astype(np.int64)

    def lookup(self, a, b) -> np.ndarray:
        """Edge indices of the vertex pairs (a, b) in either order; ValueError if one is no mesh edge."""
        a = np.asarray(a, dtype=np.int64)
        b = np.asarray(b, dtype=np.int64)
        key = np.minimum(a, b) * self.n_vertices + np.maximum(a, b)
        idx = np.searchsorted(self.keys, key)
        idx = np.minimum(idx, len(self.keys) - 1)
        bad = self.keys[idx] != key if len(self.keys) else np.ones(key.shape, bool)
        if np.any(bad):
            k = int(np.flatnonzero(np.ravel(bad))[0])
            raise ValueError(
                f"vertices {int(np.ravel(a)[k])} and {int(np.ravel(b)[k])} are joined in a patch grid "
                "but are no edge of the mesh"
            )
        return idx

    def controls(self, a, b) -> np.ndarray:
        """(..., 2, 3) inner control points of the edge curves running from a to b."""
        a = np.asarray(a, dtype=np.int64)
        idx = self.lookup(a, b)
        inner = self.inner[idx]
        flip = a > np.asarray(b, dtype=np.int64)
        return np.where(flip[..., None, None], inner[..., ::-1, :], inner)


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _grid_line_claims(grids):
    """(a, v, b) for every vertex v that a patch grid line passes straight through, a before, b after.

    In no particular order (the caller only ever takes np.unique of what it derives).
    """
    gs = [np.asarray(g, dtype=np.int64) for g, _ in grids]
    out = []
    if gs:
        R = np.array([g.shape[0] for g in gs], dtype=np.int64)
        C = np.array([g.shape[1] for g in gs], dtype=np.int64)
        flat = np.concatenate([g.ravel() for g in gs])
        size = R * C
        pat = np.repeat(np.arange(len(gs)), size)
        local = np.arange(len(flat)) - np.repeat(np.cumsum(size) - size, size)
        r, c = local // C[pat], local % C[pat]
        mid = np.flatnonzero((r >= 1) & (r <= R[pat] - 2))            # inner rows: along axis 0
        out.append(np.stack([flat[mid - C[pat[mid]]], flat[mid], flat[mid + C[pat[mid]]]], 1))
        mid = np.flatnonzero((c >= 1) & (c <= C[pat] - 2))            # inner columns: along axis 1
        out.append(np.stack([flat[mid - 1], flat[mid], flat[mid + 1]], 1))
    for g, (_, periodic) in zip(gs, grids):
        for axis in (0, 1):
            h = g if axis == 0 else g.T
            if periodic[axis] and h.shape[0] >= 3:
                out.append(np.stack([h[-2], h[0], h[1]], 1))
    if not out:
        return np.zeros((0, 3), np.int64)
    return np.concatenate(out)


@dataclass
class _HalfEdges:
    """The mesh's half-edges grouped by undirected edge (np.unique of their keys, from one stable sort).

    half : (3 m, 2) int, triangle t's half-edges are rows 3 t .. 3 t + 2
    edge_of_half : (3 m,) int, the edge of each half-edge
    by_edge : (3 m,) int, half-edge indices sorted by edge (stable: each edge's in triangle order)
    first : (E,) int, where each edge's half-edges start in by_edge
    keys : (E,) int, ``lo * n + hi``; ends : (E, 2) int, (lo, hi); counts : (E,) int, triangles per edge
    """

    half: np.ndarray
    edge_of_half: np.ndarray
    by_edge: np.ndarray
    first: np.ndarray
    keys: np.ndarray
    ends: np.ndarray
    counts: np.ndarray


def _half_edges(T, nv) -> _HalfEdges:
    """The undirected edges of triangles (m, 3) int on nv vertices, and their half-edges."""
    half = T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    hkey = np.minimum(half[:, 0], half[:, 1]) * nv + np.maximum(half[:, 0], half[:, 1])
    order = np.argsort(hkey, kind="stable")
    sk = hkey[order]
    head = np.ones(len(sk), bool)
    head[1:] = sk[1:] != sk[:-1]
    starts = np.flatnonzero(head)
    keys = sk[starts]
    inv = np.empty(len(hkey), np.int64)
    inv[order] = np.cumsum(head) - 1
    counts = np.diff(np.append(starts, len(sk)))
    return _HalfEdges(half=half, edge_of_half=inv, by_edge=order, first=starts, keys=keys,
                      ends=np.stack([keys // nv, keys % nv], axis=1), counts=counts)


def _smooth_edges(he: _HalfEdges, un, crease_angle):
    """(E,) bool: edges of exactly two triangles (unit normals un (m, 3)) bending by less than crease_angle.

    The second triangle's normal is turned to agree with the first where the
    two run the edge the same way, so the result does not depend on the winding.
    """
    smooth = np.zeros(len(he.keys), bool)
    has2 = np.flatnonzero(he.counts == 2)
    if len(has2):
        h1 = he.by_edge[he.first[has2]]
        h2 = he.by_edge[he.first[has2] + 1]
        sgn = np.where(he.half[h1, 0] != he.half[h2, 0], 1.0, -1.0)   # opposite directions: consistent
        cosang = np.einsum("ij,ij->i", un[h1 // 3], un[h2 // 3]) * sgn
        smooth[has2] = cosang >= math.cos(crease_angle)
    return smooth


def _sectors(T, fn, he: _HalfEdges, smooth_edge, nv):
    """The smooth sectors around every vertex: (corner_sector (m, 3) int, sector_normal (S, 3), sector_vertex (S,)).

    A sector is a maximal fan of a vertex's triangles joined across smooth
    edges (smooth_edge (E,) bool: two triangles bending by less than the
    crease angle); a vertex with no crease through it has one sector, a
    vertex on a crease one per side.  Its normal is the area-weighted sum of
    its triangles' normals fn (m, 3) (twice the area times the unit normal),
    each turned to agree with the sector's first triangle, so the result does
    not depend on the triangles' winding.  Corner c of triangle t is row 3 t + c.
    """
    m = len(T)
    n_corner = 3 * m
    corner_of = np.arange(n_corner)
    e2 = np.flatnonzero(smooth_edge & (he.counts == 2))
    t1 = he.by_edge[he.first[e2]] // 3
    t2 = he.by_edge[he.first[e2] + 1] // 3
    xs, ys = [], []
    for end in (0, 1):
        v = he.ends[e2, end]
        xs.append(3 * t1 + np.argmax(T[t1] == v[:, None], axis=1))
        ys.append(3 * t2 + np.argmax(T[t2] == v[:, None], axis=1))
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    label = corner_of.copy()
    while len(x):
        la, lb = label[x], label[y]
        if np.array_equal(la, lb):
            break
        low = np.minimum(la, lb)
        np.minimum.at(label, la, low)
        np.minimum.at(label, lb, low)
        while True:
            jumped = label[label]
            if np.array_equal(jumped, label):
                break
            label = jumped
    roots, sector = np.unique(label, return_inverse=True)
    tri = corner_of // 3
    sgn = np.where(np.einsum("ij,ij->i", fn[tri], fn[label // 3]) < 0, -1.0, 1.0)
    acc = np.stack([np.bincount(sector, weights=sgn * fn[tri, c], minlength=len(roots)) for c in range(3)], 1)
    return sector.reshape(m, 3), _unit(acc), T.ravel()[roots]


def _end_sectors(T, he: _HalfEdges, corner_sector):
    """(E, 2, 2) int: at each end of each edge (0: lo, 1: hi), the sector of its first and second
    triangle there (the first again where the edge has one triangle)."""
    E = len(he.keys)
    t1 = he.by_edge[he.first] // 3
    t2 = np.where(he.counts >= 2, he.by_edge[np.minimum(he.first + 1, len(he.by_edge) - 1)] // 3, t1)
    out = np.empty((E, 2, 2), np.int64)
    for end in (0, 1):
        v = he.ends[:, end]
        for k, t in enumerate((t1, t2)):
            out[:, end, k] = corner_sector[t, np.argmax(T[t] == v[:, None], axis=1)]
    return out


def _end_tangents(V, ends, idx, end_sector, sector_normal):
    """(k, 2, 3) unit tangents leaving each end of edges idx (k,) int into the edge (0: at lo, 1: at hi).

    In the tangent plane of the edge's sector there (the chord projected onto
    it); a crease edge (its two triangles in different sectors) runs along
    the line where its two sector planes meet, so that it lies in both.
    """
    out = np.zeros((len(idx), 2, 3))
    for k in (0, 1):
        chord = V[ends[idx, 1 - k]] - V[ends[idx, k]]
        n1 = sector_normal[end_sector[idx, k, 0]]
        n2 = sector_normal[end_sector[idx, k, 1]]
        t = chord - np.einsum("ij,ij->i", chord, n1)[:, None] * n1
        c = np.cross(n1, n2)
        along = np.linalg.norm(c, axis=1) > 0.05
        c = np.where((np.einsum("ij,ij->i", c, chord) < 0)[:, None], -c, c)
        t = np.where(along[:, None], c, t)
        out[:, k] = _unit(t)
    return out


def _tangent_handles(V, ends, curved, tangents, inner, straight, handle_scale, mark=True):
    """Each curved edge's handles along its end tangents (k, 2, 3) unit, curved (k,) int edge indices.

    Writes inner (E, 2, 3) of the edges whose tangents are trusted; the
    others (tangent too far from the chord, or both along it: flat regions)
    keep the straight thirds and, with ``mark``, are marked in straight (E,) bool.
    Returns the (k,) bool mask of the edges written.
    """
    d = V[ends[curved, 1]] - V[ends[curved, 0]]
    dl = np.linalg.norm(d, axis=1)
    du = _unit(d)
    cos0 = np.einsum("ij,ij->i", tangents[:, 0], du)
    cos1 = -np.einsum("ij,ij->i", tangents[:, 1], du)
    ok = (dl > 0) & (cos0 >= math.cos(MAX_TANGENT_ANGLE)) & (cos1 >= math.cos(MAX_TANGENT_ANGLE))
    ok &= ~((cos0 > 1.0 - 1e-13) & (cos1 > 1.0 - 1e-13))
    good = curved[ok]
    length = handle_scale * dl[ok][:, None] / 3.0
    inner[good, 0] = V[ends[good, 0]] + length * tangents[ok, 0]
    inner[good, 1] = V[ends[good, 1]] + length * tangents[ok, 1]
    if mark:
        straight[curved[~ok]] = True  # distrusted tangents and flat edges alike
    return ok


def _claimed_joins(edges: MeshEdges, claims, V):
    """(j, 2) int pairs of edge-end slots (2 e + end) that a grid line passes straight through.

    claims : (c, 3) int (a, v, b) from :func:`_grid_line_claims`.  Where two
    grid lines claim different continuations of one edge (two patch sides
    parting at a vertex), the straightest claim wins.
    """
    a, v, b = claims.T
    e1 = edges.lookup(a, v)
    e2 = edges.lookup(v, b)
    s1 = 2 * e1 + edges.end_of(e1, v)
    s2 = 2 * e2 + edges.end_of(e2, v)
    n_slots = 2 * len(edges.keys)
    pk = np.unique(np.concatenate([s1 * n_slots + s2, s2 * n_slots + s1]))
    pairs = np.stack([pk // n_slots, pk % n_slots], 1)
    slots, count = np.unique(pairs[:, 0], return_counts=True)
    unique_slot = np.zeros(n_slots, bool)
    unique_slot[slots[count == 1]] = True
    pairs = pairs[pairs[:, 0] < pairs[:, 1]]
    clear = unique_slot[pairs[:, 0]] & unique_slot[pairs[:, 1]]
    contested = pairs[~clear]
    if not len(contested):
        return pairs[clear]
    ends = edges.ends
    ce = contested // 2
    ck = contested % 2
    cv = ends[ce[:, 0], ck[:, 0]]
    da = _unit(V[cv] - V[ends[ce[:, 0], 1 - ck[:, 0]]])
    db = _unit(V[ends[ce[:, 1], 1 - ck[:, 1]]] - V[cv])
    order = np.argsort(-np.einsum("ij,ij->i", da, db), kind="stable")
    taken = set()
    won = []
    for i in order.tolist():
        x, y = int(contested[i, 0]), int(contested[i, 1])
        if x not in taken and y not in taken:
            taken.add(x)
            taken.add(y)
            won.append(i)
    return np.concatenate([pairs[clear], contested[np.sort(np.asarray(won, dtype=np.int64))]])


def _mirror_handles(edges: MeshEdges, pairs, V, end_normal, handle_scale) -> None:
    """Give each joined pair of edge ends (j, 2) int slots mirrored handles (C1), recorded in partner.

    The common tangent is the chord between the far ends projected off the
    mean end normal (end_normal (E, 2, 3) float).  A straight edge may
    continue a curved one (the curve leaves along the line, the line keeps
    its shape with a shorter handle); two straight ones may not (they would
    have to be collinear).  Joins whose tangent leaves an edge too steeply are dropped.
    """
    ends, straight, inner = edges.ends, edges.straight, edges.inner
    ea, ka = pairs[:, 0] // 2, pairs[:, 0] % 2
    eb, kb = pairs[:, 1] // 2, pairs[:, 1] % 2
    keep = ~(straight[ea] & straight[eb]) & (ea != eb)
    ea, ka, eb, kb = ea[keep], ka[keep], eb[keep], kb[keep]
    xa = V[ends[ea, 1 - ka]]
    xb = V[ends[eb, 1 - kb]]
    xv = V[ends[ea, ka]]
    na = end_normal[ea, ka]
    nb = end_normal[eb, kb]
    nb = np.where((np.einsum("ij,ij->i", na, nb) < 0)[:, None], -nb, nb)
    nn = _unit(na + nb)
    chord = xb - xa
    t = _unit(chord - np.einsum("ij,ij->i", chord, nn)[:, None] * nn)
    sa, sb = straight[ea], straight[eb]
    t[sa] = _unit(xv[sa] - xa[sa])
    t[sb] = _unit(xb[sb] - xv[sb])
    la = np.linalg.norm(xa - xv, axis=1)
    lb = np.linalg.norm(xb - xv, axis=1)
    lam = handle_scale * np.minimum(la, lb) / 3.0
    cb = np.einsum("ij,ij->i", t, xb - xv) / np.maximum(lb, 1e-300)
    ca = -np.einsum("ij,ij->i", t, xa - xv) / np.maximum(la, 1e-300)
    good = (cb >= math.cos(MAX_TANGENT_ANGLE)) & (ca >= math.cos(MAX_TANGENT_ANGLE)) & (lam > 0)
    ea, ka, eb, kb, xv, t, lam = ea[good], ka[good], eb[good], kb[good], xv[good], t[good], lam[good]
    h = lam[:, None] * t
    inner[eb, kb] = xv + h
    inner[ea, ka] = xv - h
    edges.partner[ea, ka] = eb
    edges.partner[eb, kb] = ea


def build_mesh_edges(vertices, triangles, straight_triangles=None, degree=3,
                     crease_angle=CREASE_ANGLE, grids=(), handle_scale=1.0, c2=True) -> MeshEdges:
    """Canonical curve of every mesh edge.

    Every curve leaves each of its ends in the tangent plane of the smooth
    sector it belongs to there (see _sectors; a crease edge along the line
    where its two sectors' planes meet), so that all faces meeting at a
    vertex can share one normal there (G1).
    straight_triangles: triangle indices whose edges must be straight (faces
    that must stay planar).  With degree 1 every edge is straight.
    grids: (grid, periodic) of every patch.  Where a grid line passes straight
    through a vertex and no other line claims a different continuation, the
    two edge curves get mirrored handles there (same direction, same length:
    C1, so surfaces and edge curves can drop that knot to multiplicity 2), and
    chains of such joins become C2 splines (multiplicity 1, see c2).  The
    tangent planes of the vertices such a chain runs through are then turned
    to contain its tangent, and the other curves leaving those vertices
    follow (twice, for chains ending on other chains).  The decision is
    global and made once, so every face still sees the same curve for the same edge.
    handle_scale: tangent handles are this times a third of the edge (1 follows
    a circular arc; smaller values pull the curves towards their chords).
    c2: with handle_scale 1, chains of C1 joins become C2 splines (see _smooth_chains).
    """
    V = np.asarray(vertices, dtype=np.float64)
    T = np.asarray(triangles, dtype=np.int64)
    nv = len(V)
    he = _half_edges(T, nv)
    ends, E = he.ends, len(he.keys)
    d = V[ends[:, 1]] - V[ends[:, 0]]
    straight = he.counts != 2          # the mesh's own boundary stays a polyline (and non-manifold edges)
    if degree == 1 or E == 0:
        straight = np.ones(E, bool)
    fn = np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]])  # 2 * area * unit normal
    un = _unit(fn)
    if straight_triangles is not None and len(straight_triangles):
        mark = np.zeros(len(T), bool)
        mark[np.asarray(straight_triangles, dtype=np.int64)] = True
        straight |= np.bincount(he.edge_of_half, weights=mark[np.arange(len(he.half)) // 3], minlength=E) > 0
    corner_sector, sector_normal, sector_vertex = _sectors(T, fn, he, _smooth_edges(he, un, crease_angle), nv)
    end_sector = _end_sectors(T, he, corner_sector) if E else np.zeros((0, 2, 2), np.int64)
    inner = np.empty((E, 2, 3))
    inner[:, 0] = V[ends[:, 0]] + d / 3.0
    inner[:, 1] = V[ends[:, 1]] - d / 3.0
    curved = np.flatnonzero(~straight)
    if len(curved):
        _tangent_handles(V, ends, curved, _end_tangents(V, ends, curved, end_sector, sector_normal), inner,
                         straight, handle_scale)
    edges = MeshEdges(nv, he.keys, ends, he.counts, straight, inner, np.full((E, 2), -1, np.int64),
                      np.zeros((E, 2), bool), end_sector=end_sector, sector_normal=sector_normal.copy(),
                      sector_vertex=sector_vertex, corner_sector=corner_sector)
    claims = _grid_line_claims(grids) if (degree == 3 and len(curved)) else np.zeros((0, 3), np.int64)
    if len(claims):
        slot_normal = sector_normal[end_sector[:, :, 0]]
        pairs = _claimed_joins(edges, claims, V)
        _mirror_handles(edges, pairs[~_corner_pairs(edges, grids, pairs)], V, slot_normal, handle_scale)
        smooth = c2 and handle_scale == 1.0
        if smooth:
            _smooth_chains(edges, V)
        for _ in range(2):
            edges.sector_normal = _turned_normals(edges, V, sector_normal)
            free = _free_slots_at_chains(edges)
            if not len(free):
                break
            fe = np.unique(free // 2)
            tangents = _end_tangents(V, ends, fe, end_sector, edges.sector_normal)
            keep = edges.inner[fe].copy()
            ok = _tangent_handles(V, ends, fe, tangents, edges.inner, straight, handle_scale, mark=False)
            # a slot that is part of a chain keeps its handle (only the free ends are turned)
            chained = edges.partner[fe] >= 0
            edges.inner[fe] = np.where(chained[:, :, None] | ~ok[:, None, None], keep, edges.inner[fe])
            if smooth:
                _smooth_chains(edges, V)
        edges.sector_normal = _turned_normals(edges, V, sector_normal)
    edges.sector_shape = _sector_shapes(edges, V)
    return edges


def _sector_shapes(edges: MeshEdges, V) -> np.ndarray:
    """(S, 3, 3) each sector's shape operator M, in its tangent plane: n(w) - n(v) ~ -M (x_w - x_v).

    Least squares over the sector's edges (the normals at both ends on the
    same triangle's side), as a symmetric 2 x 2 matrix in a basis of the
    tangent plane, each edge weighted by its inverse squared length.  Why:
    the normal field along every edge (patchsurface.shared_normals) leaves
    each end with the derivative -M C', and because M is symmetric the two
    sides of a face's corner then ask the same twist of it.
    """
    S = len(edges.sector_normal)
    n = edges.sector_normal
    ref = np.where((np.abs(n[:, 0]) < 0.9)[:, None], np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    e1 = _unit(np.cross(n, ref))
    e2 = np.cross(n, e1)
    AtA = np.zeros((S, 3, 3))
    Atb = np.zeros((S, 3))
    for k in (0, 1):
        for t in (0, 1):
            s = edges.end_sector[:, k, t]
            o = edges.end_sector[:, 1 - k, t]
            dx = V[edges.ends[:, 1 - k]] - V[edges.ends[:, k]]
            w = 1.0 / np.maximum(np.einsum("ij,ij->i", dx, dx), 1e-300)
            no = np.where((np.einsum("ij,ij->i", n[o], n[s]) < 0)[:, None], -n[o], n[o])
            dn = no - n[s]
            x1, x2 = np.einsum("ij,ij->i", dx, e1[s]), np.einsum("ij,ij->i", dx, e2[s])
            y1, y2 = np.einsum("ij,ij->i", dn, e1[s]), np.einsum("ij,ij->i", dn, e2[s])
            zero = np.zeros_like(x1)
            for row, rhs in ((np.stack([x1, x2, zero], 1), -y1), (np.stack([zero, x1, x2], 1), -y2)):
                for a in range(3):
                    Atb[:, a] += np.bincount(s, weights=w * row[:, a] * rhs, minlength=S)
                    for b in range(3):
                        AtA[:, a, b] += np.bincount(s, weights=w * row[:, a] * row[:, b], minlength=S)
    scale = np.trace(AtA, axis1=1, axis2=2)[:, None, None]
    abc = np.linalg.solve(AtA + 1e-6 * np.maximum(scale, 1e-300) * np.eye(3)[None], Atb[..., None])[..., 0]
    E = np.stack([e1, e2], axis=2)                                      # (S, 3, 2)
    M2 = np.stack([abc[:, [0, 1]], abc[:, [1, 2]]], axis=1)            # (S, 2, 2)
    M = np.einsum("sij,sjk,slk->sil", E, M2, E)
    return np.where(np.isfinite(M), M, 0.0)


def _corner_pairs(edges: MeshEdges, grids, pairs) -> np.ndarray:
    """(j,) bool: the joins pairs (j, 2) int (edge-end slots) that would join two sides of one patch at its corner.

    A curve running smoothly through a patch's corner along both its sides
    leaves the face two parallel tangents there: no normal, a fold.  (It is
    claimed by a neighbour whose grid line runs straight through that vertex.)
    """
    slots = []
    for g, periodic in grids:
        g = np.asarray(g, dtype=np.int64)
        if periodic[0] or periodic[1]:
            continue
        for v, a, b in ((g[0, 0], g[1, 0], g[0, 1]), (g[-1, 0], g[-2, 0], g[-1, 1]),
                        (g[-1, -1], g[-2, -1], g[-1, -2]), (g[0, -1], g[1, -1], g[0, -2])):
            slots.append((v, a, b))
    if not slots or not len(pairs):
        return np.zeros(len(pairs), bool)
    v, a, b = np.asarray(slots, dtype=np.int64).T
    e1 = edges.lookup(v, a)
    e2 = edges.lookup(v, b)
    s1 = 2 * e1 + edges.end_of(e1, v)
    s2 = 2 * e2 + edges.end_of(e2, v)
    n = 2 * len(edges.keys)
    bad = np.concatenate([np.minimum(s1, s2) * n + np.maximum(s1, s2)])
    key = np.minimum(pairs[:, 0], pairs[:, 1]) * n + np.maximum(pairs[:, 0], pairs[:, 1])
    return np.isin(key, bad)


def _chain_directions(edges: MeshEdges, V):
    """(vertices (q,) int, unit tangents (q, 3)) where a curve runs through a vertex with mirrored
    handles (a C1 or C2 join), one per such vertex (the first slot found)."""
    slots = np.flatnonzero((edges.partner >= 0).ravel() & ~edges.straight.repeat(2))
    if not len(slots):
        return np.zeros(0, np.int64), np.zeros((0, 3))
    e, k = slots // 2, slots % 2
    v = edges.ends[e, k]
    t = _unit(edges.inner[e, k] - V[v])
    _, first = np.unique(v, return_index=True)
    return v[first], t[first]


def _turned_normals(edges: MeshEdges, V, sector_normal):
    """The sector normals (S, 3), those at vertices a curve runs through turned square to its tangent."""
    out = sector_normal.copy()
    cv, ct = _chain_directions(edges, V)
    if not len(cv):
        return out
    at = np.full(edges.n_vertices, -1, np.int64)
    at[cv] = np.arange(len(cv))
    idx = at[edges.sector_vertex]
    sel = np.flatnonzero(idx >= 0)
    n = sector_normal[sel]
    t = ct[idx[sel]]
    turned = _unit(n - np.einsum("ij,ij->i", n, t)[:, None] * t)
    out[sel] = np.where((np.linalg.norm(turned, axis=1) > 0)[:, None], turned, n)
    return out


def _free_slots_at_chains(edges: MeshEdges):
    """(q,) int edge-end slots (2 e + end) of curved edges without a partner, at vertices a chain runs through."""
    through = np.zeros(edges.n_vertices, bool)
    slots = (edges.partner >= 0).ravel() & ~edges.straight.repeat(2)
    through[edges.ends.ravel()[slots]] = True
    free = np.flatnonzero((edges.partner < 0).ravel() & ~edges.straight.repeat(2) & through[edges.ends.ravel()])
    return free


def _smooth_chains(edges: MeshEdges, V) -> None:
    """Turn every chain of C1-joined curved edges into one C2 uniform cubic spline.

    Why: a C2 join lets patch surfaces and edge curves keep a knot of
    multiplicity 1 there (one pole per vertex instead of two or three), which
    is what keeps the STEP file small.  The chain keeps its end tangents (the
    estimates above, or the handle of the straight edge it continues), so its
    neighbours' curves do not change.  A chain whose spline would turn back on
    its chords (uneven edge lengths can make a uniform spline overshoot) keeps
    its C1 handles.
    """
    E = len(edges.keys)
    ends = edges.ends
    curved = ~edges.straight
    partner = edges.partner
    c2 = np.zeros((E, 2), bool)
    edges.c2 = c2
    linked = (partner >= 0) & curved[:, None] & curved[np.maximum(partner, 0)]
    if not linked.any():
        return
    inner = edges.inner
    for es, ks, closed in _chains(ends, partner, linked):
        k = es.shape[1]
        vin = ends[es, ks]                                           # entry vertex of each edge
        vout = ends[es, 1 - ks]
        X = np.concatenate([V[vin], V[vout[:, -1:]]], axis=1)        # (C, k+1, 3)
        if closed:
            rhs = 3.0 * (np.roll(X[:, :-1], -1, axis=1) - np.roll(X[:, :-1], 1, axis=1))
            lam = 4.0 + 2.0 * np.cos(2 * np.pi * np.arange(k) / k)
            D = np.real(np.fft.ifft(np.fft.fft(rhs, axis=1) / lam[None, :, None], axis=1))
            D = np.concatenate([D, D[:, :1]], axis=1)
        else:
            D0 = 3.0 * (inner[es[:, 0], ks[:, 0]] - X[:, 0])
            Dk = 3.0 * (X[:, -1] - inner[es[:, -1], 1 - ks[:, -1]])
            rhs = 3.0 * (X[:, 2:] - X[:, :-2])                      # (C, k-1, 3)
            rhs[:, 0] -= D0
            rhs[:, -1] -= Dk
            sol = thomas(np.ones(k - 1), np.full(k - 1, 4.0), np.ones(k - 1), np.moveaxis(rhs, 1, 0))
            D = np.concatenate([D0[:, None], np.moveaxis(sol, 0, 1), Dk[:, None]], axis=1)
        chord = X[:, 1:] - X[:, :-1]                                 # (C, k, 3)
        # both handles of every edge must point along its chord, or the chain keeps C1
        ok = (np.einsum("cij,cij->ci", D[:, :-1], chord) > 0) & (np.einsum("cij,cij->ci", D[:, 1:], chord) > 0)
        span = np.linalg.norm(chord, axis=2)
        ok &= np.linalg.norm(D[:, :-1], axis=2) <= 3.0 * span
        ok &= np.linalg.norm(D[:, 1:], axis=2) <= 3.0 * span
        good = ok.all(axis=1)
        if not good.any():
            continue
        es, ks, X, D = es[good], ks[good], X[good], D[good]
        inner[es, ks] = X[:, :-1] + D[:, :-1] / 3.0
        inner[es, 1 - ks] = X[:, 1:] - D[:, 1:] / 3.0
        # every join inside the chain (and a cycle's closing join) is C2
        leave, enter = (slice(None), slice(1, None)) if closed else (slice(None, -1), slice(1, None))
        c2[es[:, leave], 1 - ks[:, leave]] = True
        c2[es[:, enter], ks[:, enter]] = True
        if closed:
            c2[es[:, 0], ks[:, 0]] = True


def _chains(ends, partner, linked):
    """The chains of linked edges, grouped by length: (edges (C, L), entry ends (C, L), closed).

    Why pointer jumping instead of walking each chain: a million-triangle
    patch has a million-edge chain network, and a Python walk over it took
    seconds.  Each edge has two travelling states s = 2 e + k ("entered at end
    k"), one per direction; a chain is two lists of states.  log2(length)
    rounds of jumping give every state its distance to the chain's end and
    the smallest state index in its direction (even for exactly one of the
    two directions, which is the one kept).  Cycles are then cut at that
    smallest state and ranked the same way.  Paths of one edge and cycles of
    fewer than three are left out (nothing to smooth).
    """
    E = len(ends)
    st = np.arange(2 * E)
    e_of, k_of = st // 2, st % 2
    nxt = partner[e_of, 1 - k_of]
    ok = linked[e_of, 1 - k_of]
    v_out = ends[e_of, 1 - k_of]
    succ = np.where(ok, 2 * np.maximum(nxt, 0) + (ends[np.maximum(nxt, 0), 1] == v_out), -1)
    active = linked.any(axis=1)[e_of]
    dist, low, reach = _jump(succ, [st, st ^ 1])
    copy_min = np.minimum(low[0], low[1][st ^ 1])
    keep = active & (copy_min % 2 == 0)
    cyclic = reach >= 0                       # never reached an end
    # cut each kept cycle just before its smallest state and rank it as a path
    cut = succ.copy()
    starts = np.flatnonzero(keep & cyclic & (copy_min == st))
    before = succ[starts ^ 1] ^ 1             # the state preceding a start in its direction
    cut[before] = -1
    cut[~(keep & cyclic)] = -1
    dist_c, _, _ = _jump(cut, [])
    pos = np.where(cyclic, dist_c[copy_min] - dist_c, dist[st ^ 1])
    length = np.where(cyclic, dist_c[copy_min] + 1, dist[st ^ 1] + dist + 1)
    sel = np.flatnonzero(keep & np.where(cyclic, length >= 3, length >= 2))
    order = sel[np.lexsort((pos[sel], copy_min[sel], length[sel], cyclic[sel]))]
    if not len(order):
        return
    L = length[order]
    cyc = cyclic[order]
    bounds = np.flatnonzero((np.diff(L) != 0) | (np.diff(cyc) != 0)) + 1
    for grp in np.split(order, bounds):
        n = int(length[grp[0]])
        yield e_of[grp].reshape(-1, n), k_of[grp].reshape(-1, n), bool(cyclic[grp[0]])


def _jump(succ, values):
    """Pointer jumping along succ (-1 ends a list).

    Returns (steps to the end, for every value array its minimum over the
    state and all states after it, the pointers after the last round: -1
    where the list ended, a state of the cycle on a cycle).  A round in which
    no list ends and no minimum changes is the last: on a path some state
    ends in every round until all have, and on a cycle the minima stop
    changing once the jump covers the whole cycle.
    """
    J = succ.copy()
    dist = (succ >= 0).astype(np.int64)
    mins = [np.array(v, copy=True) for v in values]
    live = np.flatnonzero(J >= 0)
    while len(live):
        tgt = J[live]
        changed = False
        for m in mins:
            new = np.minimum(m[live], m[tgt])
            changed = changed or bool(np.any(new != m[live]))
            m[live] = new
        dist[live] += dist[tgt]
        J[live] = J[tgt]
        still = live[J[live] >= 0]
        if len(still) == len(live) and not changed:
            break
        live = still
    return dist, mins, J
