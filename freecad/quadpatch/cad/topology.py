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

numpy + Python only: this module never imports FreeCAD.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np

from ..core.model import Decomposition, MeshError
from .breptext import TOL, BrepText, pole_quantum
from .edgecurves import MeshEdges, build_mesh_edges
from .patchsurface import SurfaceNet, net_flux_volume, patch_nets
from .splines import bezier_to_bspline, mults_for


@dataclass
class Assembly:
    """Everything :func:`assemble` decided, ready for OpenCASCADE's reader."""

    text: str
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


def _signed_volumes(V, T):
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    return np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0


def _signed_volume(V, T):
    if len(T) == 0:
        return 0.0
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def assemble(dec: Decomposition, degree: int = 3, keep_triangles: bool = True,
             handle_scale: float = 1.0) -> Assembly:
    """Decide the faces, edges and vertices of the result and write them as BRep text."""
    _check(dec, degree)
    V = np.ascontiguousarray(dec.vertices, dtype=np.float64)
    T = np.ascontiguousarray(dec.triangles, dtype=np.int64)
    nv = len(V)
    diag = float(np.linalg.norm(V.max(0) - V.min(0))) if nv else 0.0
    # volumes are summed about the part's centre: about the origin, a part far
    # from it would lose all its digits to cancellation
    centre = (V.max(0) + V.min(0)) / 2 if nv else np.zeros(3)
    Vc = V - centre
    leftover = np.asarray(dec.leftover_triangles, dtype=np.int64).ravel()
    edges = build_mesh_edges(V, T, straight_triangles=leftover, degree=degree,
                             grids=[(p.grid, p.periodic) for p in dec.patches], handle_scale=handle_scale)
    fn = np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]) if len(T) else np.zeros((0, 3))

    patches = list(dec.patches)
    nets = patch_nets([p.grid for p in patches], V, edges, degree, [p.periodic for p in patches], scale=handle_scale)

    skipped: List[int] = []
    tri_faces = np.zeros(0, np.int64)
    if keep_triangles and len(leftover):
        degen = np.zeros(len(T), bool)
        if len(dec.degenerate_triangles):
            degen[np.asarray(dec.degenerate_triangles, dtype=np.int64)] = True
        area2 = np.linalg.norm(fn[leftover], axis=1)
        tl = T[leftover]
        distinct = (tl[:, 0] != tl[:, 1]) & (tl[:, 1] != tl[:, 2]) & (tl[:, 0] != tl[:, 2])
        ok = ~degen[leftover] & distinct & (area2 > (1e-12 * diag) ** 2)
        tri_faces = leftover[ok]
        skipped = [int(t) for t in leftover[~ok]]
    n_p = len(patches)
    n_faces = n_p + len(tri_faces)
    if n_faces == 0:
        if len(skipped) and len(skipped) == len(T):
            raise MeshError(f"all {len(T)} triangles of the mesh are degenerate (a repeated corner or no area), "
                            "so there is no surface to build")
        if not keep_triangles and len(leftover):
            raise MeshError("no triangle pair forms a patch, and leftover triangles were left out: nothing to build")
        raise MeshError("the decomposition has no patches and no leftover triangles to build faces from")

    # ---- face sides -----------------------------------------------------
    sides = []  # (face, vertex sequence, uv origin, uv direction) ; triangles: uv None
    corners = []
    for f, p in enumerate(patches):
        g = np.asarray(p.grid, dtype=np.int64)
        m, n = g.shape[0] - 1, g.shape[1] - 1
        sides.append((f, g[:, 0], (0, 0), (1, 0)))
        sides.append((f, g[m, :], (m, 0), (0, 1)))
        sides.append((f, g[::-1, n], (m, n), (-1, 0)))
        sides.append((f, g[0, ::-1], (0, n), (0, -1)))
        corners.extend((g[0, 0], g[m, 0], g[m, n], g[0, n]))
    tri_v = T[tri_faces]
    for k in range(len(tri_faces)):
        a, b, c = tri_v[k]
        f = n_p + k
        sides.append((f, np.array([a, b]), None, 0))
        sides.append((f, np.array([b, c]), None, 1))
        sides.append((f, np.array([c, a]), None, 2))

    if sides:
        lens = np.array([len(sd[1]) - 1 for sd in sides])
        starts_ = np.concatenate([[0], np.cumsum(lens)])
        flat_a = np.concatenate([sd[1][:-1] for sd in sides])
        flat_b = np.concatenate([sd[1][1:] for sd in sides])
        flat_e = edges.lookup(flat_a, flat_b)
        side_eids = [flat_e[starts_[i]:starts_[i + 1]] for i in range(len(sides))]
    else:
        side_eids = []
    used = np.unique(np.concatenate(side_eids)) if side_eids else np.zeros(0, np.int64)
    deg = np.bincount(edges.ends[used].ravel(), minlength=nv)
    is_break = deg != 2
    is_break[np.asarray(corners, dtype=np.int64)] = True
    is_break[tri_v.ravel()] = True

    # ---- segments and their uses ---------------------------------------
    seg_of_edge = np.full(len(edges.keys), -1, np.int64)
    seg_verts: List[np.ndarray] = []
    seg_eids: List[np.ndarray] = []
    seg_uses: List[list] = []
    face_uses: List[list] = [[] for _ in range(n_faces)]
    for (f, seq, uv0, direction), eids in zip(sides, side_eids):
        L = len(seq) - 1
        cuts = [0] + (np.flatnonzero(is_break[seq[1:-1]]) + 1).tolist() + [L]
        for s0, s1 in zip(cuts[:-1], cuts[1:]):
            verts = seq[s0:s1 + 1]
            pe = eids[s0:s1]
            closed = verts[0] == verts[-1]
            seg = int(seg_of_edge[pe[0]])
            if seg < 0:
                forward = bool(verts[1] <= verts[-2]) if closed else bool(verts[0] < verts[-1])
                seg = len(seg_verts)
                seg_of_edge[pe] = seg
                seg_verts.append(verts if forward else verts[::-1].copy())
                seg_eids.append(pe if forward else pe[::-1].copy())
                seg_uses.append([])
                same = forward
            else:
                canon = seg_verts[seg]
                if len(canon) != len(verts) or np.any(seg_of_edge[pe] != seg):
                    raise MeshError("the patches' sides do not meet along whole segments; the decomposition is inconsistent")
                same = bool(verts[1] == canon[1]) if closed else bool(verts[0] == canon[0])
            if uv0 is None:
                pc = ("tri", direction, same)
            else:
                o = np.add(uv0, np.multiply(s0 if same else s1, direction))
                d = direction if same else (-direction[0], -direction[1])
                pc = ("uv", (float(o[0]), float(o[1])), (float(d[0]), float(d[1])))
            use = (f, same, pc)
            seg_uses[seg].append(use)
            face_uses[f].append((seg, same))

    # ---- patch face orientation from the mesh's own triangles -------------
    face_fwd = np.ones(n_faces, bool)
    # volume of each face's triangles wound the way the face's surface is (for the mesh volume)
    face_tri_volume = np.zeros(n_faces)
    for f, p in enumerate(patches):
        g = np.asarray(p.grid, dtype=np.int64)
        m, n = g.shape[0] - 1, g.shape[1] - 1
        d1 = V[g[1:, 1:]] - V[g[:-1, :-1]]
        d2 = V[g[:-1, 1:]] - V[g[1:, :-1]]
        tris = np.asarray(p.triangles, dtype=np.int64)
        if len(tris) == 2 * m * n:
            cell_n = np.cross(d1, d2)
            nrm = fn[tris.reshape(m, n, 2)]
            agree = np.einsum("ijk,ijtk->ijt", cell_n, nrm)
            face_fwd[f] = float(agree.sum()) >= 0.0
            tv = _signed_volumes(Vc, T[tris]).reshape(m, n, 2)
            face_tri_volume[f] = float((np.where(agree >= 0, 1.0, -1.0) * tv).sum())
    if len(tri_faces):
        face_tri_volume[n_p:] = _signed_volumes(Vc, T[tri_faces])

    # ---- orientation propagated across shared edges ------------------------
    # The triangles' orientation is only a first guess: each face is turned so
    # that every shared edge is run in opposite directions by its two faces,
    # whatever the input's winding; a closed component is finally turned
    # outwards by the sign of the volume it encloses.
    tri_guess = face_fwd.copy()
    nbrs: List[list] = [[] for _ in range(n_faces)]
    for uses in seg_uses:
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
    reoriented = int(np.count_nonzero(face_fwd != tri_guess))

    # ---- components -----------------------------------------------------
    uf = _UnionFind(n_faces)
    free_segments = free_mesh_edges = nonmanifold = inconsistent = 0
    for seg, uses in enumerate(seg_uses):
        if len(uses) == 1:
            free_segments += 1
            free_mesh_edges += len(seg_eids[seg])
        elif len(uses) > 2:
            nonmanifold += 1
        else:
            (fa, sa, _), (fb, sb, _) = uses
            if (sa == sb) == (face_fwd[fa] == face_fwd[fb]) and fa != fb:
                inconsistent += 1
        for u in uses[1:]:
            uf.union(uses[0][0], u[0])
    roots = [uf.find(f) for f in range(n_faces)]
    comp_of_root: Dict[int, int] = {}
    comp_faces: List[List[int]] = []
    for f, r in enumerate(roots):
        if r not in comp_of_root:
            comp_of_root[r] = len(comp_faces)
            comp_faces.append([])
        comp_faces[comp_of_root[r]].append(f)
    comp_closed = [True] * len(comp_faces)
    for seg, uses in enumerate(seg_uses):
        if len(uses) != 2:
            comp_closed[comp_of_root[roots[uses[0][0]]]] = False

    # ---- write the BRep text ------------------------------------------
    tol = brep_tolerance(V)
    bt = BrepText(tol=tol, quantum=pole_quantum(diag, tol) if degree == 3 else 0.0)
    surf_of_face = [0] * n_faces
    for f, net in enumerate(nets):
        surf_of_face[f] = bt.bspline_surface(net)
    tri_X = tri_Y = None
    if len(tri_faces):
        # plane of each leftover triangle: origin at its first corner, x along its first side
        a, b, c = V[tri_v[:, 0]], V[tri_v[:, 1]], V[tri_v[:, 2]]
        X = b - a
        X /= np.linalg.norm(X, axis=1)[:, None]
        N = np.cross(b - a, c - a)
        N /= np.linalg.norm(N, axis=1)[:, None]
        Y = np.cross(N, X)
        if diag < TINY_PART:
            # A plane is parametrised in model units, so on a tiny part its
            # triangles are ~1e-9 across in (u, v) and OpenCASCADE's 2D checks
            # (absolute, Precision::PConfusion) misjudge their wires.  There each
            # triangle lies on the flat degree-1 B-spline a + u (b - a) + v (c - a),
            # whose (u, v) triangle is (0,0) (1,0) (0,1) at any scale.
            for k in range(len(tri_faces)):
                P = np.array([[a[k], c[k]], [b[k], b[k] + c[k] - a[k]]])
                surf_of_face[n_p + k] = bt.bspline_surface(SurfaceNet(
                    degree=1, poles=P, umults=[2, 2], vmults=[2, 2], uknots=[0.0, 1.0], vknots=[0.0, 1.0],
                    uperiodic=False, vperiodic=False))
            # (u, v) of a point in the triangle's plane: the rows of M's pseudo-inverse
            inv = np.linalg.pinv(np.stack([b - a, c - a], axis=2))     # (K, 2, 3)
            tri_X, tri_Y = inv[:, 0, :], inv[:, 1, :]
        else:
            for k in range(len(tri_faces)):
                surf_of_face[n_p + k] = bt.plane(a[k], N[k], X[k], Y[k])
            tri_X, tri_Y = X, Y

    vert_handle: Dict[int, tuple] = {}

    def vhandle(vid):
        h = vert_handle.get(vid)
        if h is None:
            h = bt.vertex(V[vid])
            vert_handle[vid] = h
        return h

    # every segment's curve data at once: inner control points and C1 joins
    seg_k = np.array([len(e) for e in seg_eids], dtype=np.int64)
    all_v = np.concatenate(seg_verts) if seg_verts else np.zeros(0, np.int64)
    v_off = np.concatenate([[0], np.cumsum(seg_k + 1)])
    e_off = np.concatenate([[0], np.cumsum(seg_k)])
    not_last = np.ones(len(all_v), bool)
    not_last[v_off[1:] - 1] = False
    pa = all_v[not_last]
    pb = all_v[np.flatnonzero(not_last) + 1]
    all_ctrl = edges.controls(pa, pb) if len(pa) else np.zeros((0, 2, 3))
    all_straight = edges.linear[np.concatenate(seg_eids)] if seg_eids else np.zeros(0, bool)
    interior = not_last.copy()
    interior[v_off[:-1]] = False
    ii = np.flatnonzero(interior)
    all_cont = np.zeros(len(all_v), np.int64)
    if degree == 3 and len(ii):
        all_cont[ii] = edges.continuity(all_v[ii - 1], all_v[ii], all_v[ii + 1])

    edge_handle = []
    for seg, verts in enumerate(seg_verts):
        k = int(seg_k[seg])
        if degree == 1 or bool(all_straight[e_off[seg]:e_off[seg + 1]].all()):
            poles = V[verts]
            cdeg, cmults = 1, [2] + [1] * (k - 1) + [2]
            curve = bt.bspline_curve(1, poles, range(k + 1), cmults)
        else:
            ctrl = all_ctrl[e_off[seg]:e_off[seg + 1]]
            poles = np.empty((3 * k + 1, 3))
            poles[0:-1:3] = V[verts[:-1]]
            poles[1::3] = ctrl[:, 0]
            poles[2::3] = ctrl[:, 1]
            poles[-1] = V[verts[-1]]
            # C1 joins drop to multiplicity 2 and C2 joins to 1, as in the surfaces
            mults = mults_for(all_cont[v_off[seg] + 1:v_off[seg + 1] - 1])
            if min(mults) < 3:
                poles = bezier_to_bspline(poles, mults)
            cdeg, cmults = 3, mults
            curve = bt.bspline_curve(3, poles, range(k + 1), mults)
        pcs, seams = [], []
        by_face: Dict[int, list] = {}
        for use in seg_uses[seg]:
            by_face.setdefault(use[0], []).append(use)
        for f, uses in by_face.items():
            ids = []
            for (_, same, pc) in sorted(uses, key=lambda u: not u[1]):
                if pc[0] == "uv":
                    ids.append(bt.line2d(pc[1], pc[2]))
                else:
                    # the 3D curve's own poles in the triangle's plane: the same
                    # curve, parameter for parameter
                    t = f - n_p
                    o = V[tri_v[t, 0]]
                    rel = poles - o
                    uv = np.stack([rel @ tri_X[t], rel @ tri_Y[t]], axis=1)
                    ids.append(bt.bspline_curve2d(cdeg, uv, [float(i) for i in range(k + 1)], cmults))
            if len(ids) == 2:
                seams.append((ids[0], ids[1], surf_of_face[f]))
            else:
                pcs.extend((i, surf_of_face[f]) for i in ids)
        edge_handle.append(bt.edge(curve, 0.0, float(k), vhandle(int(verts[0])), vhandle(int(verts[-1])), pcs, seams))

    face_handle = []
    for f in range(n_faces):
        w = bt.wire([(edge_handle[seg], same) for seg, same in face_uses[f]])
        face_handle.append(bt.face(surf_of_face[f], w))

    tri_mesh = [np.asarray(p.triangles, dtype=np.int64) for p in patches]
    comps = []
    tops = []
    total_volume = 0.0
    for ci, faces in enumerate(comp_faces):
        vol = float(sum(face_tri_volume[f] * (1.0 if face_fwd[f] else -1.0) for f in faces))
        flip = False
        if comp_closed[ci]:
            enclosed = 0.0
            for f in faces:
                sign = 1.0 if face_fwd[f] else -1.0
                if f < n_p:
                    enclosed += sign * net_flux_volume(nets[f], origin=centre)
                else:
                    t = tri_faces[f - n_p]
                    enclosed += sign * _signed_volume(Vc, T[t][None, :])
            flip = enclosed < 0
            total_volume += abs(enclosed)
        sh = bt.shell([(face_handle[f], bool(face_fwd[f]) != flip) for f in faces], comp_closed[ci])
        top = bt.solid(sh) if comp_closed[ci] else sh
        tops.append(top)
        comps.append({"faces": len(faces), "closed": comp_closed[ci], "mesh_volume": abs(vol)})
    root = tops[0] if len(tops) == 1 else bt.compound(tops)
    text = bt.text(root)

    order = [f for faces in comp_faces for f in faces]
    face_patch = [f if f < n_p else -1 for f in order]
    face_triangle = [-1 if f < n_p else int(tri_faces[f - n_p]) for f in order]
    mesh_volume = float(sum(c["mesh_volume"] for c in comps if c["closed"]))
    return Assembly(
        text=text, face_patch=face_patch, face_triangle=face_triangle, nets=nets, edges=edges,
        components=comps, segments=len(seg_verts), free_segments=free_segments,
        free_mesh_edges=free_mesh_edges, nonmanifold_segments=nonmanifold,
        inconsistent_segments=inconsistent, reoriented_faces=reoriented, mesh_volume=mesh_volume, bbox_diagonal=diag,
        skipped_triangles=skipped, volume=total_volume, pole_quantum=bt.quantum,
    )
