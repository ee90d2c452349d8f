"""From a Decomposition to the BRep text of one watertight shell (or solid) per component.

Why this shape of algorithm: faces only join exactly if they share their edges
and vertices.  Every face boundary (patch side or leftover triangle side) is a
chain of whole mesh edges, so the boundary network is cut at every *break
vertex* -- a corner of any face, or a vertex where the network branches -- into
segments.  Each segment becomes one BRep edge with one 3D curve (the canonical
mesh-edge curves of :mod:`edgecurves` strung together) and, for every face
using it, one exact pcurve: an iso-line of the patch surface (the surface's
boundary is made of the very same Bezier pieces) or a line in a triangle's
plane.  A T-junction is just a break vertex in the middle of a long patch side.
A segment of three or more faces (a non-manifold mesh) is split among several
BRep edges on its one curve, so that every shell written is manifold
(:func:`_split_nonmanifold`).

numpy + Python only: this module never imports FreeCAD.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from ..core.model import Decomposition, MeshError
from .breptext import TOL, BrepText, pole_quantum, round_to
from .netround import coarse_quantum, round_net
from .netround import prepare as prepare_netround
from .edgecurves import MeshEdges, build_mesh_edges
from .patchsurface import SurfaceNet, net_flux_volume, patch_nets
from .trisurface import triangle_nets
from .splines import bezier_to_bspline_lines, blossom_tables, groups


@dataclass
class Assembly:
    """Everything :func:`assemble` decided, ready for OpenCASCADE's reader (:attr:`text`) or a STEP file.

    brep, root, marker_curve: the BrepText records, the root shape's handle and
    the curve of degenerated edges (0: none); :attr:`text` (the BRep text) is
    made from them when first asked for, and :func:`steptext.step_text` makes
    STEP from the same records without it.
    """

    brep: BrepText
    root: tuple
    marker_curve: int
    face_patch: List[int]
    face_triangle: List[int]          # leftover triangle index per face, -1 for patches
    nets: List[SurfaceNet]
    edges: MeshEdges
    components: List[Dict]
    segments: int
    free_segments: int
    free_mesh_edges: int
    nonmanifold_segments: int
    inconsistent_segments: int
    reoriented_faces: int
    mesh_volume: float
    bbox_diagonal: float
    skipped_triangles: List[int] = field(default_factory=list)
    volume: float = 0.0               # exact (quadrature) volume enclosed by the closed components' faces
    pole_quantum: float = 0.0         # 3D poles were rounded to multiples of this (0: exact)
    coarse_quantum: float = 0.0       # ... and the patch poles no vertex rests on to this (netround)
    nonmanifold_mesh_edges: int = 0   # mesh edges of three or more faces (where the shells are split)
    _text: Optional[str] = field(default=None, repr=False)

    @property
    def text(self) -> str:
        """OpenCASCADE's BRep text of the shape (made once, on first use)."""
        if self._text is None:
            text = self.brep.text(self.root)
            self._text = _degenerate_marked(text, self.brep, self.marker_curve) if self.marker_curve else text
        return self._text


class _UnionFind:
    def __init__(self, n):
        self.parent = list(range(n))

    def find(self, a):
        p = self.parent
        while p[a] != a:
            p[a] = p[p[a]]
            a = p[a]
        return a

    def union(self, a, b):
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)


#: Parts whose bounding-box diagonal is below this put their leftover triangles on
#: unit-parametrised flat B-splines instead of planes (see assemble).
TINY_PART = 1e-3


def brep_tolerance(V):
    """Vertex/edge/face tolerance: OpenCASCADE's default, or more far from the origin.

    Precision::Confusion (1e-7) is absolute; at coordinates of 1e9 double
    rounding alone exceeds it and the shape comes out invalid (measured on
    fandisk and a torus), so it grows to 1e-13 of the largest coordinate.
    Small parts need nothing here (what they need is in assemble, TINY_PART).
    """
    extent = float(np.abs(V).max()) if len(V) else 0.0
    return max(TOL, 1e-13 * extent)


def _check(dec: Decomposition, degree: int):
    if degree not in (1, 3):
        raise MeshError(f"degree must be 1 or 3, got {degree!r}")
    V = np.asarray(dec.vertices)
    T = np.asarray(dec.triangles)
    if V.ndim != 2 or V.shape[1] != 3 or not np.all(np.isfinite(V)):
        raise MeshError("the decomposition's vertices must be a finite (N, 3) array")
    if T.ndim != 2 or T.shape[1] != 3 or (T.size and (T.min() < 0 or T.max() >= len(V))):
        raise MeshError("the decomposition's triangles must be an (M, 3) array of valid vertex indices")
    for k, p in enumerate(dec.patches):
        g = np.asarray(p.grid)
        if g.ndim != 2 or g.shape[0] < 2 or g.shape[1] < 2:
            raise MeshError(f"patch {k} has a grid of shape {g.shape}, not at least 2 x 2")
        if g.min() < 0 or g.max() >= len(V):
            raise MeshError(f"patch {k} refers to a vertex that does not exist")
        if p.periodic[0] and not np.array_equal(g[0], g[-1]):
            raise MeshError(f"patch {k} is marked periodic in rows but its last row differs from its first")
        if p.periodic[1] and not np.array_equal(g[:, 0], g[:, -1]):
            raise MeshError(f"patch {k} is marked periodic in columns but its last column differs from its first")
    _check_cover(dec, T)


def _check_cover(dec: Decomposition, T: np.ndarray):
    """Refuse a decomposition whose faces would overlap or not be its mesh.

    A hand-made or edited Decomposition could cover a triangle twice (two
    patches, or a patch and the leftover list) or give a patch triangles that
    are not its cells; OpenCASCADE would take the overlapping faces without a
    word and the file would hold a doubled surface.  Checked as the core
    guarantees it: each cell (row-major, two triangles) is the two triangles
    of the quad of its four grid corners, and no triangle is used twice.
    """
    m = len(T)
    tris, corners = [], []
    for k, p in enumerate(dec.patches):
        g = np.asarray(p.grid, dtype=np.int64)
        t = np.asarray(p.triangles, dtype=np.int64).ravel()
        ncell = (g.shape[0] - 1) * (g.shape[1] - 1)
        if len(t) != 2 * ncell:
            raise MeshError(f"patch {k} has {len(t)} triangles; its {g.shape[0] - 1} x {g.shape[1] - 1} grid needs "
                            f"{2 * ncell}")
        if len(t) and (t.min() < 0 or t.max() >= m):
            raise MeshError(f"patch {k} refers to a triangle that does not exist")
        tris.append(t)
        corners.append(np.stack([g[:-1, :-1], g[:-1, 1:], g[1:, 1:], g[1:, :-1]], -1).reshape(-1, 4))
    leftover = np.asarray(dec.leftover_triangles, dtype=np.int64).ravel()
    if len(leftover) and (leftover.min() < 0 or leftover.max() >= m):
        raise MeshError("the leftover triangles refer to a triangle that does not exist")
    all_t = np.concatenate(tris + [leftover])
    if len(all_t):
        twice = np.flatnonzero(np.bincount(all_t, minlength=m) > 1)
        if len(twice):
            raise MeshError(f"{len(twice)} triangle(s) are used twice, the first triangle {int(twice[0])} (by two "
                            "patches, or by a patch and the leftover triangles): the faces would overlap")
    if not tris:
        return
    cell_t = np.concatenate(tris).reshape(-1, 2)
    C = np.concatenate(corners)                                  # (cells, 4)
    tv = T[cell_t].reshape(-1, 6)                                # the cell's two triangles' corners
    hit = tv[:, :, None] == C[:, None, :]                        # (cells, 6, 4)
    per_tri = hit.reshape(-1, 2, 3, 4)
    ok = (hit.any(2).all(1)                                      # every triangle corner is a cell corner
          & hit.any(1).all(1)                                    # every cell corner is used
          & (per_tri.any(2).sum(2) == 3).all(1))                 # each triangle has three of them
    # (the two triangles of a cell differ: no triangle is used twice, checked above)
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        sizes = np.cumsum([len(t) // 2 for t in tris])
        k = int(np.searchsorted(sizes, bad, side="right"))
        i = bad - (int(sizes[k - 1]) if k else 0)
        w = np.asarray(dec.patches[k].grid).shape[1] - 1
        raise MeshError(f"patch {k}, cell ({i // w}, {i % w}): its two triangles are not the quad of its four grid "
                        "corners (cells are listed row by row, two triangles each)")


def _signed_volumes(V, T):
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    return np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0


def _signed_volume(V, T):
    if len(T) == 0:
        return 0.0
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _pieces(flat_a, flat_b, flat_e, starts, is_break, n_edges):
    """The face sides cut at break vertices into pieces, and the pieces matched into segments, in numpy.

    Sides are runs of the flat arrays (side i: positions starts[i]..starts[i+1]-1,
    position j the mesh edge flat_e[j] from flat_a[j] to flat_b[j]).  A piece
    starts at a side's start and at every break vertex; pieces with the same
    edges are one segment, numbered in order of first appearance, its
    canonical direction that of its first piece (lower end vertex first;
    closed: lower second vertex).  Returns, per piece, (side, segment, same
    direction as the segment, first and end position in its side), and the
    segments' vertices and edges (concatenated, canonical order) and edge
    counts; None where pieces share edges without being the same segment
    (sides that do not meet along whole segments, which a checked
    decomposition cannot give: tests compare this with a piece-by-piece walk).
    """
    P = len(flat_e)
    if P == 0:
        return None
    sid = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    q = np.arange(P) - starts[sid]
    head = (q == 0) | is_break[flat_a]
    ps = np.flatnonzero(head)
    pe = np.append(ps[1:], P)
    pid = np.cumsum(head) - 1
    n_e = pe - ps
    key = np.minimum.reduceat(flat_e, ps)
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty(len(first), np.int64)
    rank[order] = np.arange(len(first))
    p_seg = rank[inv]
    canon = first[order]                   # first piece of every segment, in segment order
    is_canon = np.zeros(len(ps), bool)
    is_canon[canon] = True
    seg_of_edge = np.full(n_edges, -1, np.int64)
    at = is_canon[pid]
    seg_of_edge[flat_e[at]] = p_seg[pid[at]]
    if not (np.array_equal(seg_of_edge[flat_e], p_seg[pid]) and np.array_equal(n_e, n_e[canon][p_seg])):
        return None
    va, vb = flat_a[ps], flat_b[pe - 1]
    v1, vp = flat_b[ps], flat_a[pe - 1]
    closed = va == vb
    fwd = np.where(closed, v1 <= vp, va < vb)[canon]
    c0 = np.where(fwd, va[canon], vb[canon])
    c1 = np.where(fwd, v1[canon], vp[canon])
    same = np.where(closed, v1 == c1[p_seg], va == c0[p_seg])
    same[canon] = fwd
    k = n_e[canon]
    cps, cpe = ps[canon], pe[canon]
    # the segments' vertices and edges in canonical order
    sv = np.repeat(np.arange(len(k)), k + 1)
    j = np.arange(len(sv)) - np.concatenate([[0], np.cumsum(k + 1)[:-1]])[sv]
    last = flat_b[cpe[sv] - 1]
    f_at = flat_a[np.minimum(cps[sv] + j, P - 1)]
    r_at = flat_a[np.minimum(cps[sv] + k[sv] - j, P - 1)]
    all_v = np.where(fwd[sv], np.where(j < k[sv], f_at, last), np.where(j > 0, r_at, last))
    se = np.repeat(np.arange(len(k)), k)
    i = np.arange(len(se)) - np.concatenate([[0], np.cumsum(k)[:-1]])[se]
    all_e = flat_e[np.where(fwd[se], cps[se] + i, cps[se] + k[se] - 1 - i)]
    return sid[ps], p_seg, same, q[ps], q[pe - 1] + 1, all_v, all_e, k


#: Two loose faces at a non-manifold edge are joined across it only when they are each
#: other's flattest continuation by at least this much (radians) over any other face there.
FLATTEST_MARGIN = math.radians(15.0)


class _EdgeFan:
    """Which way each face leaves a segment: for pairing faces at a non-manifold segment.

    Measured on the segment's first mesh edge, from the triangle of the face
    that has it.  Its tables are made on the first question only, so a
    manifold mesh (no question) pays nothing.
    """

    def __init__(self, V, T, patch_triangles, tri_faces, seg_v, seg_k):
        self.V, self.T = V, T
        self._source = (patch_triangles, tri_faces, seg_v, seg_k)
        self.face_of_tri = None

    def _tables(self):
        patch_triangles, tri_faces, seg_v, seg_k = self._source
        self.face_of_tri = np.full(len(self.T), -1, np.int64)
        for f, t in enumerate(patch_triangles):
            self.face_of_tri[np.asarray(t, dtype=np.int64)] = f
        self.face_of_tri[tri_faces] = len(patch_triangles) + np.arange(len(tri_faces))
        first = np.concatenate([[0], np.cumsum(np.asarray(seg_k) + 1)[:-1]]).astype(np.int64)
        self.a, self.b = seg_v[first], seg_v[first + 1]
        flat = self.T.ravel()
        self.order = np.argsort(flat, kind="stable")
        self.starts = np.searchsorted(flat[self.order], np.arange(len(self.V) + 1))

    def directions(self, seg, faces):
        """Unit vectors (len(faces), 3) from the segment's first edge into each face, across the edge."""
        if self.face_of_tri is None:
            self._tables()
        a, b = int(self.a[seg]), int(self.b[seg])
        at_a = self.order[self.starts[a]:self.starts[a + 1]] // 3
        on_edge = at_a[(self.T[at_a] == b).any(1)]
        t = self.V[b] - self.V[a]
        t /= np.linalg.norm(t)
        out = np.zeros((len(faces), 3))
        for i, f in enumerate(faces):
            tri = on_edge[self.face_of_tri[on_edge] == f]
            if len(tri):
                c = self.T[tri[0]][(self.T[tri[0]] != a) & (self.T[tri[0]] != b)]
                w = self.V[c[0]] - self.V[a] if len(c) else np.zeros(3)
                w = w - (w @ t) * t
                out[i] = w / max(float(np.linalg.norm(w)), 1e-300)
        return out


def _flattest_pairs(dirs):
    """Pairs (i, j) of directions that are each other's clear flattest continuation.

    i and j pair when their directions are the most nearly opposite of all
    for both of them, by FLATTEST_MARGIN: a surface running on past a fin or
    a wall is joined again, while three sheets at 120 degrees (no clear
    continuation) stay apart.  A zero direction (no triangle found) pairs with nothing.
    """
    n = len(dirs)
    ang = np.arccos(np.clip(dirs @ dirs.T, -1.0, 1.0))
    ok = np.linalg.norm(dirs, axis=1) > 0.5
    np.fill_diagonal(ang, -1.0)
    pairs = []
    for i in range(n):
        j = int(np.argmax(ang[i]))
        if j <= i or not (ok[i] and ok[j]) or int(np.argmax(ang[j])) != i:
            continue
        rest = [ang[i, k] for k in range(n) if k not in (i, j)] + [ang[j, k] for k in range(n) if k not in (i, j)]
        if not rest or ang[i, j] >= max(rest) + FLATTEST_MARGIN:
            pairs.append((i, j))
    return pairs


def _split_nonmanifold(seg_uses, n_faces, fan):
    """How the uses of each segment run by three or more faces are shared out among BRep edges.

    Why: no shell may hold an edge of three or more faces.  OpenCASCADE takes
    such a shell in memory and calls it valid, but its STEP reader
    (ShapeFix_Shell) splits it into manifold shells of its own choosing on
    reading back: three sheets on one line came back as 3 shells, a cell
    complex of four cubes as 5, a fin on fandisk as one shell of 10 of its
    253 faces.  So the faces are first joined into manifold pieces over the
    segments used exactly twice; a non-manifold segment then gives every
    piece its own BRep edge on the same curve and vertices: a piece that runs
    it twice is joined along it (a seam if it is one face), and a piece that
    runs it three or more times gets a free edge per use (pairing those would
    need the faces' order around the edge; the piece is then reported open,
    which it is).  The pieces that run it once (loose) are joined in pairs
    that clearly continue each other (_flattest_pairs; ``fan`` an _EdgeFan):
    a closed body with a fin or an inner wall stays a closed body (a solid)
    and the fin or wall is a sheet of its own; the rest keep a free edge.
    Pairs are decided segment by segment from the manifold pieces alone, so
    the result does not depend on the order of the segments.

    Returns {segment: [[use index, ...] per BRep edge]} for the non-manifold
    segments only; every other segment is one BRep edge of all its uses.
    """
    uf = _UnionFind(n_faces)
    for uses in seg_uses:
        if len(uses) == 2:
            uf.union(uses[0][0], uses[1][0])
    split: Dict[int, list] = {}
    for seg, uses in enumerate(seg_uses):
        if len(uses) <= 2:
            continue
        by_piece: Dict[int, list] = {}
        for k, use in enumerate(uses):
            by_piece.setdefault(uf.find(use[0]), []).append(k)
        edges_of = []
        for ks in by_piece.values():
            if len(ks) == 2:
                edges_of.append(ks)
            elif len(ks) > 2:
                edges_of.extend([k] for k in ks)
        loose = [ks[0] for ks in by_piece.values() if len(ks) == 1]
        paired = set()
        if len(loose) >= 2:
            for i, j in _flattest_pairs(fan.directions(seg, [uses[k][0] for k in loose])):
                edges_of.append([loose[i], loose[j]])
                paired.update((i, j))
        edges_of.extend([k] for i, k in enumerate(loose) if i not in paired)
        split[seg] = edges_of
    return split


def _brep_edges(seg_uses, split):
    """(segment, its uses that share one BRep edge, their indices), every BRep edge in segment order.

    One place for the rule of :func:`_split_nonmanifold`, so that orientation,
    shells, the report's counts and the written edges all follow it.
    """
    for seg, uses in enumerate(seg_uses):
        groups = split.get(seg)
        if groups is None:
            yield seg, uses, range(len(uses))
        else:
            for ks in groups:
                yield seg, [uses[k] for k in ks], ks


def _propagate_orientation(face_fwd, seg_uses, split):
    """Turn faces so that every BRep edge of two faces is run in opposite directions by them.

    The triangles' winding is only a first guess (face_fwd, changed in
    place); this makes it agree across each shared edge whatever the input's
    winding, component by component from its first face.
    """
    n_faces = len(face_fwd)
    nbrs: List[list] = [[] for _ in range(n_faces)]
    for _, uses, _ in _brep_edges(seg_uses, split):
        if len(uses) == 2 and uses[0][0] != uses[1][0]:
            (fa, sa, _), (fb, sb, _) = uses
            nbrs[fa].append((fb, sa, sb))
            nbrs[fb].append((fa, sb, sa))
    seen = np.zeros(n_faces, bool)
    for start in range(n_faces):
        if seen[start]:
            continue
        seen[start] = True
        stack = [start]
        while stack:
            fa = stack.pop()
            for fb, sa, sb in nbrs[fa]:
                if not seen[fb]:
                    dir_a = sa if face_fwd[fa] else not sa
                    face_fwd[fb] = (sb != dir_a)
                    seen[fb] = True
                    stack.append(fb)


def _shells(seg_uses, split, seg_kl, face_fwd, n_faces):
    """Faces joined over their BRep edges into shells, and the report's edge counts.

    A shell is closed when each of its BRep edges has two uses.  Counts:
    free BRep edges and their mesh edges, non-manifold segments and their
    mesh edges (the mesh edges of three or more faces), and edges run the
    same way by both their faces (a non-orientable input).
    Returns (faces per shell, closed per shell, counts dict).
    """
    uf = _UnionFind(n_faces)
    counts = dict(free_segments=0, free_mesh_edges=0, nonmanifold=0, nonmanifold_mesh_edges=0, inconsistent=0)
    for seg in split:
        counts["nonmanifold"] += 1
        counts["nonmanifold_mesh_edges"] += seg_kl[seg]
    open_at = []
    for seg, uses, _ in _brep_edges(seg_uses, split):
        if len(uses) == 1:
            counts["free_segments"] += 1
            counts["free_mesh_edges"] += seg_kl[seg]
        elif len(uses) == 2:
            (fa, sa, _), (fb, sb, _) = uses
            if (sa == sb) == (face_fwd[fa] == face_fwd[fb]) and fa != fb:
                counts["inconsistent"] += 1
        if len(uses) != 2:
            open_at.append(uses[0][0])
        for u in uses[1:]:
            uf.union(uses[0][0], u[0])
    comp_of_root: Dict[int, int] = {}
    comp_faces: List[List[int]] = []
    for f in range(n_faces):
        r = uf.find(f)
        if r not in comp_of_root:
            comp_of_root[r] = len(comp_faces)
            comp_faces.append([])
        comp_faces[comp_of_root[r]].append(f)
    comp_closed = [True] * len(comp_faces)
    for f in open_at:
        comp_closed[comp_of_root[uf.find(f)]] = False
    return comp_faces, comp_closed, counts


@dataclass
class _Part:
    """The mesh of one :func:`assemble` call and what is measured of it once.

    vertices : (n, 3) float
    triangles : (m, 3) int
    normals : (m, 3) float, each triangle's normal times twice its area
    centre : (3,) float, the bounding box's centre
    centred : (n, 3) float, vertices - centre: volumes are summed about the
        centre, as about the origin a part far from it would lose all its
        digits to cancellation
    diagonal : float, the bounding box's diagonal
    """

    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    centre: np.ndarray
    centred: np.ndarray
    diagonal: float


def _part(dec: Decomposition) -> _Part:
    """The decomposition's mesh as float and int arrays, with its normals, centre and size."""
    V = np.ascontiguousarray(dec.vertices, dtype=np.float64)
    T = np.ascontiguousarray(dec.triangles, dtype=np.int64)
    diag = float(np.linalg.norm(V.max(0) - V.min(0))) if len(V) else 0.0
    centre = (V.max(0) + V.min(0)) / 2 if len(V) else np.zeros(3)
    fn = np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]) if len(T) else np.zeros((0, 3))
    return _Part(vertices=V, triangles=T, normals=fn, centre=centre, centred=V - centre, diagonal=diag)


@dataclass
class _Faces:
    """The faces of the result: patch f is face f, leftover triangle i is face n_patches + i.

    patches : the decomposition's patches
    tri_faces : (k,) int, the mesh triangle of each triangle face
    tri_corners : (k, 3) int, its corners
    skipped : leftover triangles left out because they are degenerate
    """

    patches: list
    tri_faces: np.ndarray
    tri_corners: np.ndarray
    skipped: List[int]

    @property
    def n_patches(self) -> int:
        return len(self.patches)

    @property
    def count(self) -> int:
        return len(self.patches) + len(self.tri_faces)


def _faces(dec: Decomposition, part: _Part, leftover: np.ndarray, keep_triangles: bool) -> _Faces:
    """The patches and the leftover triangles worth a face (not degenerate); MeshError if there is none."""
    T = part.triangles
    skipped: List[int] = []
    tri_faces = np.zeros(0, np.int64)
    if keep_triangles and len(leftover):
        degen = np.zeros(len(T), bool)
        if len(dec.degenerate_triangles):
            degen[np.asarray(dec.degenerate_triangles, dtype=np.int64)] = True
        area2 = np.linalg.norm(part.normals[leftover], axis=1)
        tl = T[leftover]
        distinct = (tl[:, 0] != tl[:, 1]) & (tl[:, 1] != tl[:, 2]) & (tl[:, 0] != tl[:, 2])
        ok = ~degen[leftover] & distinct & (area2 > (1e-12 * part.diagonal) ** 2)
        tri_faces = leftover[ok]
        skipped = [int(t) for t in leftover[~ok]]
    faces = _Faces(patches=list(dec.patches), tri_faces=tri_faces, tri_corners=T[tri_faces], skipped=skipped)
    if faces.count == 0:
        if len(skipped) and len(skipped) == len(T):
            raise MeshError(f"all {len(T)} triangles of the mesh are degenerate (a repeated corner or no area), "
                            "so there is no surface to build")
        if not keep_triangles and len(leftover):
            raise MeshError("no triangle pair forms a patch, and leftover triangles were left out: nothing to build")
        raise MeshError("the decomposition has no patches and no leftover triangles to build faces from")
    return faces


@dataclass
class _Sides:
    """Every face side as a run of mesh edges: 4 per patch first, then 3 per triangle face.

    flat_a, flat_b, flat_e : (p,) int, position j runs mesh edge flat_e[j] from
        vertex flat_a[j] to vertex flat_b[j]
    starts : (s + 1,) int, side i holds positions starts[i] .. starts[i + 1] - 1
    face : (s,) int, the face of each side
    origin, step : (s, 2) int, a patch side's (u, v) start and direction (0 for triangles)
    n_patch_sides : int, the sides before the triangles'
    uv_triangles : (k,) bool per triangle face, or None: those are curved nets whose sides are (u, v) lines too
    is_break : (n,) bool, the vertices where the boundary network is cut
        (face corners and vertices where it branches)
    """

    flat_a: np.ndarray
    flat_b: np.ndarray
    flat_e: np.ndarray
    starts: np.ndarray
    face: np.ndarray
    origin: np.ndarray
    step: np.ndarray
    n_patch_sides: int
    is_break: np.ndarray
    uv_triangles: Optional[np.ndarray] = None


#: (u, v) start and direction of a curved triangle face's sides A -> B, B -> C, C -> A on its
#: net (trisurface: v = 0 is A to B, u = 1 is B to C, u = 0 is A to C, v = 1 collapsed onto C).
TRIANGLE_SIDES = (((0, 0), (1, 0)), ((1, 0), (0, 1)), ((0, 1), (0, -1)))


def _sides(faces: _Faces, edges: MeshEdges, nv: int, curved_triangles=None) -> _Sides:
    """The face sides in flat arrays, and the break vertices they are cut at.

    curved_triangles: (k,) bool or None, the triangle faces whose sides get
    their (u, v) start and direction on their curved nets (TRIANGLE_SIDES), like patch sides.
    """
    side_seqs, side_o, side_d, corners = [], [], [], []
    for p in faces.patches:
        g = np.asarray(p.grid, dtype=np.int64)
        m, n = g.shape[0] - 1, g.shape[1] - 1
        side_seqs.extend((g[:, 0], g[m, :], g[::-1, n], g[0, ::-1]))
        side_o.extend(((0, 0), (m, 0), (m, n), (0, n)))
        side_d.extend(((1, 0), (0, 1), (-1, 0), (0, -1)))
        corners.extend((g[0, 0], g[m, 0], g[m, n], g[0, n]))
    tri_v = faces.tri_corners
    n_p, k = faces.n_patches, len(faces.tri_faces)
    side_face = np.concatenate([np.repeat(np.arange(n_p), 4), np.repeat(np.arange(n_p, faces.count), 3)]).astype(np.int64)
    pad = np.zeros((3 * k, 2), np.int64)
    pad_o, pad_d = pad, pad
    if curved_triangles is not None:
        pad_o = np.tile(np.array([o for o, _ in TRIANGLE_SIDES], dtype=np.int64), (k, 1))
        pad_d = np.tile(np.array([d for _, d in TRIANGLE_SIDES], dtype=np.int64), (k, 1))
    lens = np.array([len(q) - 1 for q in side_seqs] + [1] * (3 * k), dtype=np.int64)
    flat_a = np.concatenate([q[:-1] for q in side_seqs] + [tri_v.ravel()]).astype(np.int64)
    flat_b = np.concatenate([q[1:] for q in side_seqs] + [tri_v[:, [1, 2, 0]].ravel()]).astype(np.int64)
    flat_e = edges.lookup(flat_a, flat_b)
    deg = np.bincount(edges.ends[np.unique(flat_e)].ravel(), minlength=nv)
    is_break = deg != 2
    is_break[np.asarray(corners, dtype=np.int64)] = True
    is_break[tri_v.ravel()] = True
    return _Sides(flat_a=flat_a, flat_b=flat_b, flat_e=flat_e,
                  starts=np.concatenate([[0], np.cumsum(lens)]).astype(np.int64), face=side_face,
                  origin=np.concatenate([np.asarray(side_o, dtype=np.int64).reshape(-1, 2), pad_o]),
                  step=np.concatenate([np.asarray(side_d, dtype=np.int64).reshape(-1, 2), pad_d]),
                  n_patch_sides=len(side_seqs), is_break=is_break, uv_triangles=curved_triangles)


@dataclass
class _Segments:
    """The boundary network cut into segments (one 3D curve each), and their uses by the faces.

    verts : (sum(k + 1),) int, every segment's vertices in canonical order, concatenated
    mesh_edges : (sum(k),) int, every segment's mesh edges, concatenated
    k : (n_seg,) int, mesh edges per segment
    uses : per segment, [(face, same direction as the segment, pcurve)]; pcurve
        ("uv", (u, v) origin, (du, dv)) on a patch, ("tri", side, same) on a triangle
    face_uses : per face, [(segment, same direction, index in uses[segment])] in wire order
    split : {segment: [[use index, ...] per BRep edge]} for the non-manifold
        segments (see :func:`_split_nonmanifold`)
    """

    verts: np.ndarray
    mesh_edges: np.ndarray
    k: np.ndarray
    uses: List[list]
    face_uses: List[list]
    split: Dict[int, list]

    @property
    def count(self) -> int:
        return len(self.k)

    @property
    def vert_offsets(self) -> np.ndarray:
        """(n_seg + 1,) int: segment s's vertices are verts[vert_offsets[s]:vert_offsets[s + 1]]."""
        return np.concatenate([[0], np.cumsum(self.k + 1)]).astype(np.int64)

    @property
    def edge_offsets(self) -> np.ndarray:
        """(n_seg + 1,) int: segment s's mesh edges are mesh_edges[edge_offsets[s]:edge_offsets[s + 1]]."""
        return np.concatenate([[0], np.cumsum(self.k)]).astype(np.int64)


def _segments(sides: _Sides, faces: _Faces, part: _Part, n_edges: int) -> _Segments:
    """The sides cut into pieces, matched into segments, each piece one use of its segment by a face."""
    pieces = _pieces(sides.flat_a, sides.flat_b, sides.flat_e, sides.starts, sides.is_break, n_edges)
    if pieces is None:
        raise MeshError("the patches' sides do not meet along whole segments; the decomposition is inconsistent")
    p_side, p_seg, p_same, p_s0, p_s1, all_v, all_e, seg_k = pieces
    n_ps = sides.n_patch_sides
    p_face = sides.face[p_side]
    p_tri = p_side >= n_ps
    if sides.uv_triangles is not None and len(sides.uv_triangles):
        p_tri &= ~np.repeat(sides.uv_triangles, 3)[np.maximum(p_side - n_ps, 0)]
    sel = np.where(p_same, p_s0, p_s1)
    p_o = sides.origin[p_side] + sel[:, None] * sides.step[p_side]
    p_d = np.where(p_same[:, None], 1, -1) * sides.step[p_side]
    seg_uses: List[list] = [[] for _ in range(len(seg_k))]
    face_uses: List[list] = [[] for _ in range(faces.count)]
    for f, seg, same, tri, side, ox, oy, dx, dy in zip(
            p_face.tolist(), p_seg.tolist(), p_same.tolist(), p_tri.tolist(), p_side.tolist(),
            p_o[:, 0].tolist(), p_o[:, 1].tolist(), p_d[:, 0].tolist(), p_d[:, 1].tolist()):
        if tri:
            pc = ("tri", (side - n_ps) % 3, same)
        else:
            pc = ("uv", (float(ox), float(oy)), (float(dx), float(dy)))
        face_uses[f].append((seg, same, len(seg_uses[seg])))
        seg_uses[seg].append((f, same, pc))
    fan = _EdgeFan(part.vertices, part.triangles, [p.triangles for p in faces.patches], faces.tri_faces, all_v, seg_k)
    split = _split_nonmanifold(seg_uses, faces.count, fan)
    return _Segments(verts=all_v, mesh_edges=all_e, k=seg_k, uses=seg_uses, face_uses=face_uses, split=split)


def _triangle_orientation(faces: _Faces, part: _Part):
    """Each face's first guess of orientation from the mesh's own triangles, and their volume.

    Returns face_fwd : (faces,) bool, True where a patch's surface normal
    agrees with most of its triangles' (triangle faces: always); and
    face_tri_volume : (faces,) float, the signed volume (about the centre)
    of each face's triangles wound the way its surface is.  All patches at
    once, each patch's sums taken over its own slice as alone
    (_check_cover made sure every patch has its 2 m n triangles, cell by cell).
    """
    V, T, Vc = part.vertices, part.triangles, part.centred
    face_fwd = np.ones(faces.count, bool)
    face_tri_volume = np.zeros(faces.count)
    whole = [(f, np.asarray(p.grid, dtype=np.int64), np.asarray(p.triangles, dtype=np.int64).ravel())
             for f, p in enumerate(faces.patches)]
    if whole:
        cells = [(g.shape[0] - 1) * (g.shape[1] - 1) for _, g, _ in whole]
        c00 = np.concatenate([g[:-1, :-1].ravel() for _, g, _ in whole])
        c11 = np.concatenate([g[1:, 1:].ravel() for _, g, _ in whole])
        c01 = np.concatenate([g[:-1, 1:].ravel() for _, g, _ in whole])
        c10 = np.concatenate([g[1:, :-1].ravel() for _, g, _ in whole])
        tris = np.concatenate([t for _, _, t in whole])
        cell_n = np.cross(V[c11] - V[c00], V[c01] - V[c10])
        agree = np.einsum("ik,itk->it", cell_n, part.normals[tris.reshape(-1, 2)])
        tv = np.where(agree >= 0, 1.0, -1.0) * _signed_volumes(Vc, T[tris]).reshape(-1, 2)
        o = 0
        for (f, _, _), c in zip(whole, cells):
            face_fwd[f] = float(agree[o:o + c].sum()) >= 0.0
            face_tri_volume[f] = float(tv[o:o + c].sum())
            o += c
    if len(faces.tri_faces):
        face_tri_volume[faces.n_patches:] = _signed_volumes(Vc, T[faces.tri_faces])
    return face_fwd, face_tri_volume


@dataclass
class _TrianglePlanes:
    """Where each triangle face's (u, v) parameters come from: uv = ((p - origin) @ x, (p - origin) @ y).

    origin, x, y : (k, 3) float, one row per triangle face
    """

    origin: np.ndarray
    x: np.ndarray
    y: np.ndarray


def _write_patch_surfaces(bt: BrepText, nets: List[SurfaceNet], faces: _Faces, V, coarse: float) -> List[int]:
    """Each patch net rounded (to bt.quantum at its sides and central poles, else coarse) and written.

    ``nets`` is changed in place to the rounded nets; returns the surface handle of each patch.
    """
    if coarse > 0:
        prepare_netround([m for net in nets for m in (net.umults, net.vmults)])
    surfaces = []
    for f, net in enumerate(nets):
        nets[f] = net = round_net(net, V[np.asarray(faces.patches[f].grid, dtype=np.int64)], bt.quantum, coarse)
        surfaces.append(bt.bspline_surface(net))
    return surfaces


def _flat_triangles(faces: _Faces, edges: MeshEdges, part: _Part) -> np.ndarray:
    """(k,) bool: the triangle faces that stay planar faces: straight sides, and the tangent plane
    at each corner their own plane (a flat region, where a plane is G1 to its neighbours)."""
    t = faces.tri_faces
    c = faces.tri_corners
    straight = edges.linear[edges.lookup(c, c[:, [1, 2, 0]])].all(axis=1)
    n = part.normals[t] / np.maximum(np.linalg.norm(part.normals[t], axis=1, keepdims=True), 1e-300)
    corner_n = edges.sector_normal[edges.corner_sector[t]]                     # (k, 3, 3)
    return straight & (np.linalg.norm(np.cross(corner_n, n[:, None]), axis=2) < 1e-9).all(axis=1)


def _curved_triangle_nets(faces: _Faces, edges: MeshEdges, V, curved) -> List[Optional[SurfaceNet]]:
    """The Bezier net (trisurface) of every triangle face marked in curved (k,) bool, None for the others.

    faces.tri_corners of those is turned (same orientation) to the corner order each net uses.
    """
    out: List[Optional[SurfaceNet]] = [None] * len(faces.tri_faces)
    idx = np.flatnonzero(curved)
    if not len(idx):
        return out
    P, faces.tri_corners[idx] = triangle_nets(faces.tri_corners[idx], edges.corner_sector[faces.tri_faces[idx]], V,
                                              edges)
    for k, p in zip(idx.tolist(), P):
        out[k] = SurfaceNet(degree=3, poles=p, umults=[4, 4], vmults=[4, 4], uknots=[0.0, 1.0], vknots=[0.0, 1.0],
                            uperiodic=False, vperiodic=False)
    return out


def _write_curved_triangle_surfaces(bt: BrepText, tri_nets: List[Optional[SurfaceNet]], coarse: float) -> dict:
    """Each triangle net rounded (sides to bt.quantum, as the edge curves are; the four inner poles,
    which no vertex rests on, to coarse) and written; ``tri_nets`` is changed in place.

    Returns {triangle face: surface handle} of those with a net.
    """
    surfaces = {}
    for k, net in enumerate(tri_nets):
        if net is None:
            continue
        P = bt.rounded(net.poles)
        if coarse > 0:
            P[1:3, 1:3] = round_to(net.poles[1:3, 1:3], coarse)
        tri_nets[k] = net = SurfaceNet(net.degree, P, net.umults, net.vmults, net.uknots, net.vknots, False, False)
        surfaces[k] = bt.bspline_surface(net)
    return surfaces


def _write_triangle_surfaces(bt: BrepText, faces: _Faces, V, diag: float, which=None):
    """The surface of each triangle face, and its (u, v) parametrisation (None without triangles).

    A plane with its origin at the first corner and x along the first side.
    A plane is parametrised in model units, so on a tiny part (diagonal below
    TINY_PART) its triangles are ~1e-9 across in (u, v) and OpenCASCADE's 2D
    checks (absolute, Precision::PConfusion) misjudge their wires.  There each
    triangle lies on the flat degree-1 B-spline a + u (b - a) + v (c - a),
    whose (u, v) triangle is (0,0) (1,0) (0,1) at any scale.
    which: (k,) bool, the triangle faces to write (default all); the surfaces
    list holds None for the others, the parametrisation covers all.
    """
    tri_v = faces.tri_corners
    if not len(tri_v):
        return [], None
    which = np.ones(len(tri_v), bool) if which is None else np.asarray(which, bool)
    a, b, c = V[tri_v[:, 0]], V[tri_v[:, 1]], V[tri_v[:, 2]]
    X = b - a
    X /= np.linalg.norm(X, axis=1)[:, None]
    N = np.cross(b - a, c - a)
    N /= np.linalg.norm(N, axis=1)[:, None]
    Y = np.cross(N, X)
    surfaces: List[Optional[int]] = [None] * len(tri_v)
    if diag >= TINY_PART:
        idx = np.flatnonzero(which)
        if len(idx):
            first = bt.planes_many(a[idx], N[idx], X[idx], Y[idx])
            for i, k in enumerate(idx.tolist()):
                surfaces[k] = first + i
        return surfaces, _TrianglePlanes(a, X, Y)
    for k in np.flatnonzero(which).tolist():
        P = bt.rounded(np.array([[a[k], c[k]], [b[k], b[k] + c[k] - a[k]]]))
        surfaces[k] = bt.bspline_surface(SurfaceNet(
            degree=1, poles=P, umults=[2, 2], vmults=[2, 2], uknots=[0.0, 1.0], vknots=[0.0, 1.0],
            uperiodic=False, vperiodic=False))
    # (u, v) of a point in the triangle's plane: the rows of M's pseudo-inverse
    inv = np.linalg.pinv(np.stack([b - a, c - a], axis=2))     # (K, 2, 3)
    return surfaces, _TrianglePlanes(a, inv[:, 0, :], inv[:, 1, :])


@dataclass
class _Curves:
    """Every segment's 3D curve: a B-spline with knots 0, 1, ..., k (one span per mesh edge).

    poles : per segment, (p, 3) float
    degrees : per segment, 1 (polyline) or 3
    mults : per segment, the k + 1 knot multiplicities
    first : the handle of segment 0's curve (segment s's is first + s)
    """

    poles: List[np.ndarray]
    degrees: List[int]
    mults: List[list]
    first: int = 0


def _segment_beziers(segs: _Segments, edges: MeshEdges, V, degree: int):
    """Every segment's mesh-edge Bezier pieces strung together, and how its joins meet.

    Returns (curved, bezier, bezier_offsets, mults, continuity):
    curved : (n_seg,) bool, False where all the segment's edges are straight (or degree 1);
    bezier : (sum(3 k + 1), 3) float, the Bezier poles, segment s at
    bezier[bezier_offsets[s]:bezier_offsets[s + 1]]; mults : (sum(k + 1),)
    int as a list, the knot multiplicities (4 at the ends, 3 - continuity at
    the joins: C1 joins at multiplicity 2, C2 at 1, as in the surfaces);
    continuity : (sum(k + 1),) int, splines.C0/C1/C2 at each vertex (0 at the ends).
    """
    all_v, seg_k, n_seg = segs.verts, segs.k, segs.count
    v_off, e_off = segs.vert_offsets, segs.edge_offsets
    not_last = np.ones(len(all_v), bool)
    not_last[v_off[1:] - 1] = False
    pa = all_v[not_last]
    pb = all_v[np.flatnonzero(not_last) + 1]
    all_ctrl = edges.controls(pa, pb) if len(pa) else np.zeros((0, 2, 3))
    interior = not_last.copy()
    interior[v_off[:-1]] = False
    ii = np.flatnonzero(interior)
    all_cont = np.zeros(len(all_v), np.int64)
    if degree == 3 and len(ii):
        all_cont[ii] = edges.continuity(all_v[ii - 1], all_v[ii], all_v[ii + 1])
    if degree == 1 or n_seg == 0:
        curved = np.zeros(n_seg, bool)
    else:
        curved = ~np.logical_and.reduceat(edges.linear[segs.mesh_edges], e_off[:-1])
    cmult = 3 - all_cont
    cmult[v_off[:-1]] = 4
    cmult[v_off[1:] - 1] = 4
    b_off = np.concatenate([[0], np.cumsum(3 * seg_k + 1)]).astype(np.int64)
    BZ = np.empty((int(b_off[-1]), 3))
    sv = np.repeat(np.arange(n_seg), seg_k + 1)
    BZ[b_off[sv] + 3 * (np.arange(len(all_v)) - v_off[sv])] = V[all_v]
    se = np.repeat(np.arange(n_seg), seg_k)
    at = b_off[se] + 3 * (np.arange(len(segs.mesh_edges)) - e_off[se])
    BZ[at + 1] = all_ctrl[:, 0]
    BZ[at + 2] = all_ctrl[:, 1]
    return curved, BZ, b_off, cmult.tolist(), all_cont


def _segment_curves(segs: _Segments, edges: MeshEdges, V, degree: int) -> _Curves:
    """Every segment's 3D curve: the polyline where all its edges are straight, else its Bezier pieces.

    A curved segment with a C1 or C2 join is converted to the B-spline of
    those knot multiplicities (fewer poles); one without stays Bezier.
    """
    curved, BZ, b_off, cmult, all_cont = _segment_beziers(segs, edges, V, degree)
    v_off = segs.vert_offsets
    n_seg = segs.count
    convert = curved & (np.maximum.reduceat(all_cont, v_off[:-1]) >= 1) if n_seg else curved
    converted = {}
    to_convert = np.flatnonzero(convert)
    blossom_tables([cmult[v_off[s]:v_off[s + 1]] for s in to_convert])    # every table in one pass
    for k, pos in groups(np.asarray(segs.k)[to_convert]):
        idx = to_convert[pos].tolist()
        ms = [cmult[v_off[s]:v_off[s + 1]] for s in idx]
        P = bezier_to_bspline_lines(np.stack([BZ[b_off[s]:b_off[s + 1]] for s in idx]), ms, [1] * len(idx))
        for t, s in enumerate(idx):
            converted[s] = P[t, :sum(ms[t]) - 4]
    curves = _Curves([], [], [])
    VA = V[segs.verts]
    vo, bo, kl, cl = v_off.tolist(), b_off.tolist(), segs.k.tolist(), curved.tolist()
    for s in range(n_seg):
        k = kl[s]
        if not cl[s]:
            curves.poles.append(VA[vo[s]:vo[s + 1]])
            curves.degrees.append(1)
            curves.mults.append([2] + [1] * (k - 1) + [2])
        else:
            curves.poles.append(converted[s] if s in converted else BZ[bo[s]:bo[s + 1]])
            curves.degrees.append(3)
            curves.mults.append(cmult[vo[s]:vo[s + 1]])
    return curves


def _write_vertices(bt: BrepText, segs: _Segments, V) -> list:
    """One BRep vertex per segment end, written in order of first use; (2 n_seg,) handles, both ends of each."""
    v_off = segs.vert_offsets
    ends2 = np.stack([segs.verts[v_off[:-1]], segs.verts[v_off[1:] - 1]], axis=1).ravel()
    uniq, first_use, which = np.unique(ends2, return_index=True, return_inverse=True)
    by_use = np.argsort(first_use, kind="stable")
    handles = bt.vertices_many(V[uniq[by_use]])
    rank = np.empty(len(uniq), np.int64)
    rank[by_use] = np.arange(len(uniq))
    return [handles[i] for i in rank[which].tolist()]


@dataclass
class _Writer:
    """What the BRep edges are written from.

    bt : the BRep text being written; segs, curves : the segments and their 3D curves;
    surfaces : (faces,) surface handle per face; planes : the triangle faces' (u, v)
    (None without triangle faces); n_patches : faces below it are patches.
    """

    bt: BrepText
    segs: _Segments
    curves: _Curves
    surfaces: List[int]
    planes: Optional[_TrianglePlanes]
    n_patches: int

    def pcurve(self, seg: int, f: int, pc) -> int:
        """The 2D curve of a segment on face f: an iso-line of a patch, or on a triangle
        the 3D curve's own poles in its plane (the same curve, parameter for parameter)."""
        if pc[0] == "uv":
            return self.bt.line2d(pc[1], pc[2])
        c, t = self.curves, f - self.n_patches
        rel = c.poles[seg] - self.planes.origin[t]
        uv = np.empty((len(rel), 2))
        uv[:, 0] = rel @ self.planes.x[t]
        uv[:, 1] = rel @ self.planes.y[t]
        return self.bt.bspline_curve2d(c.degrees[seg], uv, range(int(self.segs.k[seg]) + 1), c.mults[seg])

    def edge_pcurves(self, seg: int, uses: list):
        """(pcurves, seams) of one BRep edge: [(pcurve, surface)] and [(pcurve, pcurve, surface)]
        for a face that runs it twice (both ways: its forward use first)."""
        if len(uses) == 2 and uses[0][0] != uses[1][0]:      # the usual case: two faces
            (fa, _, pa_), (fb, _, pb_) = uses
            return [(self.pcurve(seg, fa, pa_), self.surfaces[fa]), (self.pcurve(seg, fb, pb_), self.surfaces[fb])], []
        pcs, seams = [], []
        by_face: Dict[int, list] = {}
        for use in uses:
            by_face.setdefault(use[0], []).append(use)
        for f, fuses in by_face.items():
            ids = [self.pcurve(seg, f, pc) for (_, same, pc) in sorted(fuses, key=lambda u: not u[1])]
            if len(ids) == 2:
                seams.append((ids[0], ids[1], self.surfaces[f]))
            else:
                pcs.extend((i, self.surfaces[f]) for i in ids)
        return pcs, seams

    def edges(self, vertex_handles: list) -> List[list]:
        """Every BRep edge written; returns the BRep edge of each use of each segment."""
        use_edge = [[None] * len(uses) for uses in self.segs.uses]
        kl = self.segs.k.tolist()
        for seg, uses, ks in _brep_edges(self.segs.uses, self.segs.split):
            pcs, seams = self.edge_pcurves(seg, uses)
            handle = self.bt.edge(self.curves.first + seg, 0.0, float(kl[seg]), vertex_handles[2 * seg],
                                  vertex_handles[2 * seg + 1], pcs, seams)
            for k in ks:
                use_edge[seg][k] = handle
        return use_edge

    def faces(self, use_edge: List[list], collapsed=None) -> list:
        """Every face written with its wire; returns the face handles.

        collapsed: {face: BRep edge} for the curved triangle faces, whose
        collapsed side (a degenerated edge) follows their second side.
        """
        out = []
        for f, fuses in enumerate(self.segs.face_uses):
            items = [(use_edge[seg][k], same) for seg, same, k in fuses]
            if collapsed and f in collapsed:
                items.insert(2, (collapsed[f], True))
            out.append(self.bt.face(self.surfaces[f], self.bt.wire(items)))
        return out

    def collapsed_edges(self, vertex_handles: list, marker_curve: int, curved_faces) -> Dict[int, tuple]:
        """The degenerated edge of every curved triangle face at its corner C: (u, v) from (1, 1) to (0, 1).

        Written as edges on ``marker_curve`` (a curve no other edge uses), which
        :func:`_degenerate_marked` turns into degenerated edges (no 3D curve).
        """
        out = {}
        for f in np.asarray(curved_faces).tolist():
            seg, same, _ = self.segs.face_uses[f][1]          # side B -> C: its end at C
            vc = vertex_handles[2 * seg + (1 if same else 0)]
            pc = self.bt.line2d((1.0, 1.0), (-1.0, 0.0))
            out[f] = self.bt.edge(marker_curve, 0.0, 1.0, vc, vc, [(pc, self.surfaces[f])])
        return out


def _degenerate_marked(text: str, bt: BrepText, marker_curve: int) -> str:
    """The BRep text with every edge on marker_curve made a degenerated edge (flag set, 3D curve dropped).

    BrepText writes every edge with a 3D curve; a collapsed side has none in
    OpenCASCADE's model (BRep_Tool::Degenerated), and a face without it is
    refused by BRepCheck as an open wire.
    """
    plain = f"Ed\n {bt.tol!r} 1 1 0\n1  {marker_curve} 0 0.0 1.0\n"
    return text.replace(plain, f"Ed\n {bt.tol!r} 1 1 1\n")


def _enclosed_volume(faces_of_comp, face_fwd, nets, faces: _Faces, part: _Part) -> float:
    """Signed volume enclosed by a closed component's faces (about the part's centre), exact per cell.

    nets: the surface net of every face (the patches, then the triangle
    faces), None for a planar triangle.
    """
    enclosed = 0.0
    for f in faces_of_comp:
        sign = 1.0 if face_fwd[f] else -1.0
        if nets[f] is not None:
            enclosed += sign * net_flux_volume(nets[f], origin=part.centre)
        else:
            t = faces.tri_faces[f - faces.n_patches]
            enclosed += sign * _signed_volume(part.centred, part.triangles[t][None, :])
    return enclosed


def _write_components(bt: BrepText, comp_faces, comp_closed, face_handle, face_fwd, face_tri_volume,
                      nets, faces: _Faces, part: _Part):
    """Every component written as a solid (closed, turned outwards) or a shell; then the root.

    Returns (root handle, per component {faces, closed, mesh_volume}, the
    closed components' total enclosed volume).
    """
    comps, tops = [], []
    total_volume = 0.0
    for ci, fs in enumerate(comp_faces):
        vol = float(sum(face_tri_volume[f] * (1.0 if face_fwd[f] else -1.0) for f in fs))
        flip = False
        if comp_closed[ci]:
            enclosed = _enclosed_volume(fs, face_fwd, nets, faces, part)
            flip = enclosed < 0
            total_volume += abs(enclosed)
        sh = bt.shell([(face_handle[f], bool(face_fwd[f]) != flip) for f in fs], comp_closed[ci])
        tops.append(bt.solid(sh) if comp_closed[ci] else sh)
        comps.append({"faces": len(fs), "closed": comp_closed[ci], "mesh_volume": abs(vol)})
    root = tops[0] if len(tops) == 1 else bt.compound(tops)
    return root, comps, total_volume


def assemble(dec: Decomposition, degree: int = 3, keep_triangles: bool = True,
             handle_scale: float = 1.0, curved_triangles: bool = True, tangent_seams: bool = True) -> Assembly:
    """Decide the faces, edges and vertices of the result and write them as BRep text.

    The steps: the faces (patches, non-degenerate leftover triangles), their
    sides cut into segments, the faces oriented (first from the triangles,
    then agreeing across every shared edge) and joined into components, and
    the BRep text written: surfaces, curves, vertices, edges, faces, shells.
    curved_triangles (degree 3): the leftover triangles are curved faces
    (trisurface) joined tangentially to their neighbours; else planar faces.
    tangent_seams: fit each patch's cross-boundary derivatives to the normal
    fields it shares with its neighbours, and curve the leftover triangles;
    False is several times faster, with seams tangent at the vertices only.
    """
    _check(dec, degree)
    part = _part(dec)
    V = part.vertices
    leftover = np.asarray(dec.leftover_triangles, dtype=np.int64).ravel()
    curved = degree == 3 and curved_triangles and tangent_seams
    edges = build_mesh_edges(V, part.triangles, straight_triangles=None if curved else leftover, degree=degree,
                             grids=[(p.grid, p.periodic) for p in dec.patches], handle_scale=handle_scale)
    nets = patch_nets([p.grid for p in dec.patches], V, edges, degree, [p.periodic for p in dec.patches],
                      scale=handle_scale, fit=tangent_seams)
    faces = _faces(dec, part, leftover, keep_triangles)
    bent = ~_flat_triangles(faces, edges, part) if curved else np.zeros(len(faces.tri_faces), bool)
    tri_nets = _curved_triangle_nets(faces, edges, V, bent)
    segs = _segments(_sides(faces, edges, len(V), bent if curved else None), faces, part, len(edges.keys))
    face_fwd, face_tri_volume = _triangle_orientation(faces, part)
    tri_guess = face_fwd.copy()
    _propagate_orientation(face_fwd, segs.uses, segs.split)
    comp_faces, comp_closed, counts = _shells(segs.uses, segs.split, segs.k.tolist(), face_fwd, faces.count)

    tol = brep_tolerance(V)
    bt = BrepText(tol=tol, quantum=pole_quantum(part.diagonal, tol) if degree == 3 else 0.0)
    coarse = coarse_quantum(part.diagonal, bt.quantum)
    surfaces = _write_patch_surfaces(bt, nets, faces, V, coarse)
    tri_surfaces, planes = _write_triangle_surfaces(bt, faces, V, part.diagonal, ~bent)
    for k, handle in _write_curved_triangle_surfaces(bt, tri_nets, coarse).items():
        tri_surfaces[k] = handle
    curves = _segment_curves(segs, edges, V, degree)
    curves.first = bt.bspline_curves_many(
        curves.degrees, np.concatenate(curves.poles) if segs.count else np.zeros((0, 3)),
        [len(p) for p in curves.poles], curves.mults)
    writer = _Writer(bt, segs, curves, surfaces + tri_surfaces, planes, faces.n_patches)
    vertex_handles = _write_vertices(bt, segs, V)
    use_edge = writer.edges(vertex_handles)
    marker = 0
    collapsed = None
    if bent.any():
        marker = bt.bspline_curves_many([1], np.zeros((2, 3)), [2], [[2, 2]])
        collapsed = writer.collapsed_edges(vertex_handles, marker, faces.n_patches + np.flatnonzero(bent))
    face_handle = writer.faces(use_edge, collapsed)
    root, comps, total_volume = _write_components(bt, comp_faces, comp_closed, face_handle, face_fwd,
                                                  face_tri_volume, list(nets) + tri_nets, faces, part)
    return _assembly((bt, root, marker), faces, comp_faces, comps, counts, nets, edges, segs.count,
                     reoriented=int(np.count_nonzero(face_fwd != tri_guess)), diag=part.diagonal,
                     volume=total_volume, quantum=bt.quantum, coarse=coarse)


def _assembly(records, faces: _Faces, comp_faces, comps, counts, nets, edges, n_seg, reoriented, diag, volume,
              quantum, coarse) -> Assembly:
    """The Assembly record: faces listed component by component, as the BRep text has them.

    records: (BrepText, root handle, marker curve of degenerated edges or 0).
    """
    n_p = faces.n_patches
    order = [f for fs in comp_faces for f in fs]
    bt, root, marker = records
    return Assembly(
        brep=bt, root=root, marker_curve=marker, face_patch=[f if f < n_p else -1 for f in order],
        face_triangle=[-1 if f < n_p else int(faces.tri_faces[f - n_p]) for f in order], nets=nets, edges=edges,
        components=comps, segments=n_seg, free_segments=counts["free_segments"],
        free_mesh_edges=counts["free_mesh_edges"], nonmanifold_segments=counts["nonmanifold"],
        nonmanifold_mesh_edges=counts["nonmanifold_mesh_edges"], inconsistent_segments=counts["inconsistent"],
        reoriented_faces=reoriented, mesh_volume=float(sum(c["mesh_volume"] for c in comps if c["closed"])),
        bbox_diagonal=diag, skipped_triangles=faces.skipped, volume=volume, pole_quantum=quantum,
        coarse_quantum=coarse,
    )
