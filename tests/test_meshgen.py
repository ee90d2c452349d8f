"""The generators are the ground truth of the core's tests, so they are checked first.

Each property here is one the core's tests rely on: manifold, consistently
oriented, the quad convention (triangles 2k, 2k+1 form quad k), the claimed
counts, closedness and topology, and the valences of the Fig. 6 mesh.
"""
import math
import os
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import meshgen as g

BUNNY = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "meshes", "stanford-bunny.obj")


# --------------------------------------------------------------------------- independent mesh checks

def directed_edges(triangles):
    t = np.asarray(triangles)
    return np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])


def edge_use(triangles):
    """Counter of undirected edges -> number of triangles using them."""
    e = np.sort(directed_edges(triangles), axis=1)
    return Counter(map(tuple, e.tolist()))


def boundary_edges(triangles):
    return sorted(e for e, k in edge_use(triangles).items() if k == 1)


def check_surface(vertices, triangles):
    """Assert a clean, oriented 2-manifold (with or without boundary); returns its Euler characteristic."""
    v = np.asarray(vertices)
    t = np.asarray(triangles)
    assert v.dtype == np.float64 and v.ndim == 2 and v.shape[1] == 3
    assert t.dtype == np.int64 and t.ndim == 2 and t.shape[1] == 3
    assert np.isfinite(v).all()
    assert t.min() >= 0 and t.max() < len(v)
    assert len(np.unique(t)) == len(v), "every vertex is used"
    assert (t[:, 0] != t[:, 1]).all() and (t[:, 1] != t[:, 2]).all() and (t[:, 0] != t[:, 2]).all()
    area = 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
    assert area.min() > 1e-9 * area.max(), "no zero-area triangle"
    uses = edge_use(t)
    assert max(uses.values()) <= 2, "no edge shared by more than 2 triangles"
    directed = Counter(map(tuple, directed_edges(t).tolist()))
    assert max(directed.values()) == 1, "consistent orientation: each interior edge once each way"
    assert len(set(map(tuple, np.sort(t, axis=1).tolist()))) == len(t), "no duplicate triangle"
    # no bow-tie vertex: the triangles around each vertex form one edge-connected fan
    corners = {}
    for k, tri in enumerate(t.tolist()):
        for a in tri:
            corners.setdefault(a, []).append(k)
    for a, fan in corners.items():
        parent = {k: k for k in fan}

        def root(k):
            while parent[k] != k:
                k = parent[k]
            return k

        by_edge = {}
        for k in fan:
            for b in t[k]:
                if b != a:
                    by_edge.setdefault(b, []).append(k)
        for ks in by_edge.values():
            for k in ks[1:]:
                parent[root(k)] = root(ks[0])
        assert len({root(k) for k in fan}) == 1, f"vertex {a} is a bow-tie"
    return len(v) - len(uses) + len(t)


def check_quad_convention(triangles, quads=None):
    """Triangles 2k and 2k+1 share exactly one edge (the diagonal) and span 4 vertices."""
    t = np.asarray(triangles)[: 2 * (quads if quads is not None else len(triangles) // 2)]
    first, second = t[0::2], t[1::2]
    shared = (first[:, :, None] == second[:, None, :]).any(axis=2).sum(axis=1)
    assert (shared == 2).all()
    return first, second


def signed_volume(vertices, triangles):
    v = np.asarray(vertices)[np.asarray(triangles)]
    return np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0


def interior_angles(vertices, quad):
    p = vertices[list(quad)]
    angles = []
    for k in range(4):
        a, b = p[k - 1] - p[k], p[(k + 1) % 4] - p[k]
        angles.append(math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))
    return angles


def quad_corners(first, second):
    """The 4 corners of each quad in cyclic order, from its two triangles."""
    out = []
    for f, s in zip(first.tolist(), second.tolist()):
        apex = [x for x in s if x not in f][0]
        diag = [x for x in f if x in s]
        lone = [x for x in f if x not in s][0]
        out.append((lone, diag[0], apex, diag[1]))
    return out


# --------------------------------------------------------------------------- generators

@settings(max_examples=40, deadline=None)
@given(m=st.integers(1, 9), n=st.integers(1, 9), diagonals=st.sampled_from(g.DIAGONALS), seed=st.integers(0, 10**6))
def test_grid_is_a_disk_with_the_claimed_counts(m, n, diagonals, seed):
    v, t = g.grid(m, n, diagonals=diagonals, seed=seed)
    assert len(v) == (m + 1) * (n + 1) and len(t) == 2 * m * n
    assert check_surface(v, t) == 1
    assert len(boundary_edges(t)) == 2 * (m + n)
    first, second = check_quad_convention(t)
    # quad k is the unit square of row k // n, column k % n
    for k, corners in enumerate(quad_corners(first, second)):
        i, j = divmod(k, n)
        expected = {i * (n + 1) + j, i * (n + 1) + j + 1, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1}
        assert set(corners) == expected
    normal_z = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])[:, 2]
    assert (normal_z > 0).all(), "height fields face +z"


def test_diagonal_choices():
    def uses_main_diagonal(t, m, n):
        first = t[0::2]
        k = np.arange(m * n)
        a = (k // n) * (n + 1) + k % n
        return (first == (a + n + 2)[:, None]).any(axis=1)   # corner (i+1, j+1) in the first triangle

    m, n = 6, 7
    assert uses_main_diagonal(g.grid(m, n, diagonals="same")[1], m, n).all()
    alt = uses_main_diagonal(g.grid(m, n, diagonals="alternate")[1], m, n).reshape(m, n)
    assert (alt == ((np.add.outer(np.arange(m), np.arange(n)) % 2) == 0)).all()
    r0 = uses_main_diagonal(g.grid(m, n, diagonals="random", seed=0)[1], m, n)
    r1 = uses_main_diagonal(g.grid(m, n, diagonals="random", seed=1)[1], m, n)
    assert 0 < r0.sum() < m * n and (r0 != r1).any()
    assert (g.grid(m, n, seed=3)[1] == g.grid(m, n, seed=3)[1]).all(), "same seed, same mesh"


def test_grid_height_and_spacing():
    v, _ = g.grid(2, 3, height=lambda x, y: x + 10 * y, spacing=(0.5, 2.0))
    assert np.allclose(v[:, 0], np.tile(np.arange(4) * 0.5, 3))
    assert np.allclose(v[:, 1], np.repeat(np.arange(3) * 2.0, 4))
    assert np.allclose(v[:, 2], v[:, 0] + 10 * v[:, 1])


@pytest.mark.parametrize("kind", g.CURVED_KINDS)
@pytest.mark.parametrize("bend", [0.3, 1.0])
def test_curved_grids_are_curved_but_nearly_rectangular(kind, bend):
    v, t = g.curved_grid(20, 14, kind=kind, bend=bend, seed=2)
    assert check_surface(v, t) == 1
    assert np.ptp(v[:, 2]) > 1.0, "really curved"
    edges = np.array(list(edge_use(t)))
    d = v[edges[:, 0]] - v[edges[:, 1]]
    axis = np.abs(d[:, :2]).sum(axis=1) == 1.0                  # the grid lines, not the diagonals
    steepest = (np.abs(d[axis, 2]) / np.linalg.norm(d[axis, :2], axis=1)).max()
    assert 0.8 * bend <= steepest <= bend, "bend is the steepest slope"
    first, second = check_quad_convention(t)
    worst = max(max(abs(a - math.pi / 2) for a in interior_angles(v, q)) for q in quad_corners(first, second))
    assert worst <= math.atan(bend), "quads stay close to rectangles"
    n1 = np.cross(v[first[:, 1]] - v[first[:, 0]], v[first[:, 2]] - v[first[:, 0]])
    n2 = np.cross(v[second[:, 1]] - v[second[:, 0]], v[second[:, 2]] - v[second[:, 0]])
    cos = np.einsum("ij,ij->i", n1, n2) / np.linalg.norm(n1, axis=1) / np.linalg.norm(n2, axis=1)
    assert np.arccos(np.clip(cos, -1, 1)).max() < math.pi / 6, "dihedral stays above the paper's 5*pi/6"


@settings(max_examples=20, deadline=None)
@given(m=st.integers(3, 12), n=st.integers(1, 8), seed=st.integers(0, 10**6))
def test_cylinder_is_an_open_tube(m, n, seed):
    v, t = g.cylinder(m, n, radius=2.0, seed=seed)
    assert len(v) == m * (n + 1) and len(t) == 2 * m * n
    assert check_surface(v, t) == 0
    check_quad_convention(t)
    assert np.allclose(np.hypot(v[:, 0], v[:, 1]), 2.0)
    rims = np.array(boundary_edges(t))
    assert len(rims) == 2 * m
    z = v[rims, 2]
    assert ((z[:, 0] == z[:, 1]) & np.isin(z[:, 0], [0.0, v[:, 2].max()])).all(), "boundary = the two rims"
    assert signed_volume(np.c_[v[:, :2], np.zeros(len(v))], t) == pytest.approx(0.0, abs=1e-9)
    centre = v[t].mean(axis=1)
    normal = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    assert (np.einsum("ij,ij->i", normal[:, :2], centre[:, :2]) > 0).all(), "normals point outward"


def test_paper_torus_has_9384_triangles_and_is_closed():
    v, t = g.torus(68, 69)
    assert len(t) == 9384 and len(v) == 68 * 69
    assert check_surface(v, t) == 0, "genus 1"
    assert boundary_edges(t) == []
    check_quad_convention(t)
    ring = np.hypot(v[:, 0], v[:, 1])
    assert np.allclose(np.hypot(ring - 3.0, v[:, 2]), 1.0)
    exact = 2 * math.pi ** 2 * 3.0 * 1.0 ** 2
    assert signed_volume(v, t) == pytest.approx(exact, rel=0.01), "outward orientation, right shape"


@settings(max_examples=15, deadline=None)
@given(m=st.integers(3, 10), n=st.integers(3, 10), diagonals=st.sampled_from(g.DIAGONALS), seed=st.integers(0, 99))
def test_any_torus_is_closed(m, n, diagonals, seed):
    v, t = g.torus(m, n, diagonals=diagonals, seed=seed)
    assert len(t) == 2 * m * n
    assert check_surface(v, t) == 0 and boundary_edges(t) == []
    assert signed_volume(v, t) > 0


@pytest.mark.parametrize("m,n", [(3, 2), (8, 5), (24, 12)])
def test_uv_sphere_is_closed(m, n):
    v, t = g.sphere_uv(m, n, radius=1.5)
    assert len(v) == 2 + m * (n - 1) and len(t) == 2 * m * (n - 2) + 2 * m
    assert check_surface(v, t) == 2
    assert boundary_edges(t) == []
    assert np.allclose(np.linalg.norm(v, axis=1), 1.5)
    check_quad_convention(t, quads=m * (n - 2))
    fans = t[2 * m * (n - 2):]
    assert ((fans == 0).any(axis=1) | (fans == len(v) - 1).any(axis=1)).all(), "the last 2m triangles are the pole fans"
    assert 0 < signed_volume(v, t) < 4 / 3 * math.pi * 1.5 ** 3


def test_fig6_has_one_valence3_and_one_valence5_vertex():
    v, t = g.fig6()
    assert len(t) == 30
    assert check_surface(v, t) == 1
    assert np.all(v[:, 2] == 0)
    first, second = check_quad_convention(t)
    quads = quad_corners(first, second)
    quad_edges = set()
    for q in quads:
        for k in range(4):
            quad_edges.add(tuple(sorted((q[k], q[(k + 1) % 4]))))
    diagonals = {tuple(sorted(x for x in f if x in s)) for f, s in zip(first.tolist(), second.tolist())}
    assert not quad_edges & diagonals
    boundary = {a for e in boundary_edges(t) for a in e}
    valence = Counter(a for e in quad_edges for a in e)
    interior = {a: valence[a] for a in range(len(v)) if a not in boundary}
    assert interior[g.FIG6_VALENCE3] == 3 and interior[g.FIG6_VALENCE5] == 5
    others = [k for a, k in interior.items() if a not in (g.FIG6_VALENCE3, g.FIG6_VALENCE5)]
    assert len(others) >= 4 and set(others) == {4}
    for q in quads:
        angles = interior_angles(v, q)
        assert sum(angles) == pytest.approx(2 * math.pi), "convex quad"
        q_eq1 = sum(abs(math.pi / 2 - a) for a in angles) / 4
        assert q_eq1 < math.pi / 2, "every quad passes the paper's q_max"


def test_shuffle_keeps_the_surface_and_scrambles_the_order():
    v, t = g.torus(7, 5, seed=1)
    v0, t0 = v.copy(), t.copy()
    sv, st_, vmap, tmap = g.shuffle(v, t, seed=4, return_maps=True)
    assert (v == v0).all() and (t == t0).all(), "inputs untouched"
    assert (sv == v[vmap]).all()
    assert (np.sort(vmap[st_], axis=1) == np.sort(t[tmap], axis=1)).all(), "same triangles"
    assert (vmap != np.arange(len(v))).any() and (tmap != np.arange(len(t))).any()
    directed = Counter(map(tuple, directed_edges(st_).tolist()))
    assert max(directed.values()) == 2, "some orientations flipped"
    same = g.shuffle(v, t, seed=4)
    assert (same[0] == sv).all() and (same[1] == st_).all(), "deterministic"
    kept = g.shuffle(v, t, seed=4, flip=False)
    assert check_surface(*kept) == 0, "flip=False keeps a consistent orientation"


def test_perturb():
    v, _ = g.grid(5, 5)
    v0 = v.copy()
    p = g.perturb(v, 0.03, seed=9)
    assert (v == v0).all()
    assert 0 < np.abs(p - v).max() <= 0.03
    assert (g.perturb(v, 0.03, seed=9) == p).all() and (g.perturb(v, 0.03, seed=8) != p).any()


def test_big_grid_counts():
    v, t = g.big_grid(20_000)
    assert len(t) == 20_000 and len(v) == 101 * 101
    assert check_surface(v, t) == 1
    v, t = g.big_grid(2 * 7 * 11 * 13 * 17)                 # no factorisation with aspect <= 4 is needed
    assert len(t) == 2 * 7 * 11 * 13 * 17
    v, t = g.big_grid(2 * 10007)                            # prime number of quads: nearly square instead
    assert 2 * 10007 <= len(t) <= 2 * 10007 + 2 * 101
    side = np.ptp(v[:, :2], axis=0)
    assert side.max() <= 1.1 * side.min()


def test_bad_arguments_are_refused():
    for call in (lambda: g.grid(0, 3), lambda: g.grid(2, 2, diagonals="zigzag"), lambda: g.torus(2, 5),
                 lambda: g.torus(5, 5, R=1, r=2), lambda: g.cylinder(2, 3), lambda: g.sphere_uv(3, 1),
                 lambda: g.curved_grid(3, 3, kind="cone")):
        with pytest.raises(ValueError):
            call()


# --------------------------------------------------------------------------- OBJ

def test_read_obj_tokens_polygons_and_negative_indices(tmp_path):
    path = tmp_path / "m.obj"
    path.write_text(
        "# comment\nmtllib x.mtl\no thing\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0.5 0\n"
        "vt 0 0\nvn 0 0 1\ng part\nusemtl m\ns off\n"
        "f 1/1/1 2/1/1 3/1/1 4/1/1\n"      # quad -> 2 triangles
        "f 2//1 5//1 3//1\n"                # v//vn
        "f -3/1 -4/1 -1/1\n"                # negative: vertices 3, 2, 5
    )
    v, t = g.read_obj(path)
    assert v.shape == (5, 3) and v.dtype == np.float64
    assert t.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 2], [2, 1, 4]]
    assert t.dtype == np.int64


@pytest.mark.parametrize("text,where", [
    ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", ":3:"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
    ("v 0 0 x\nf 1 2 3\n", ":1:"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", ":4:"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", ":4:"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", ":4:"),
])
def test_read_obj_refuses_broken_files_with_the_line(tmp_path, text, where):
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(ValueError, match=where):
        g.read_obj(path)


def test_obj_round_trip(tmp_path):
    v, t = g.perturb(g.torus(6, 4)[0], 0.01, seed=1), g.torus(6, 4)[1]
    g.write_obj(tmp_path / "t.obj", v, t)
    v2, t2 = g.read_obj(tmp_path / "t.obj")
    assert (v2 == v).all() and (t2 == t).all()


@pytest.mark.skipif(not os.path.exists(BUNNY), reason="shared meshes not present")
def test_read_obj_reads_the_bunny():
    v, t = g.read_obj(BUNNY)
    assert len(v) == 35947 and len(t) == 69451
    assert t.min() == 0 and t.max() == len(v) - 1
