"""The core engine (numpy only): the paper's method and the guarantees around it."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import meshgen
from invariants import check_decomposition
from freecad.quadpatch.core import MeshError, Params, decompose

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ----------------------------------------------------------------- known answers

METHODS = ["paper", "improved"]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("diagonals", ["random", "same", "alternate"])
def test_paper_torus_is_one_periodic_patch(diagonals, method):
    v, t = meshgen.torus(68, 69, diagonals=diagonals, seed=3)
    assert len(t) == 9384
    dec = decompose(v, t, method=method)
    assert check_decomposition(v, t, dec) == 1.0
    assert len(dec.patches) == 1
    patch = dec.patches[0]
    assert patch.periodic == (True, True)
    assert sorted(patch.shape) == [68, 69]


def test_torus_without_periodic_patches_is_cut_open():
    v, t = meshgen.torus(20, 24, seed=1)
    dec = decompose(v, t, periodic=False, method="paper")
    check_decomposition(v, t, dec)
    assert all(p.periodic == (False, False) for p in dec.patches)
    assert dec.stats["coverage"] < 1.0


@pytest.mark.parametrize("method", METHODS)
def test_open_tube_is_periodic_one_way(method):
    v, t = meshgen.cylinder(16, 10, seed=2)
    dec = decompose(v, t, method=method)
    assert check_decomposition(v, t, dec) == 1.0
    assert len(dec.patches) == 1
    assert sum(dec.patches[0].periodic) == 1


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("diagonals", ["random", "same", "alternate"])
def test_flat_grid_is_one_patch(diagonals, method):
    v, t = meshgen.grid(9, 13, diagonals=diagonals, seed=5)
    dec = decompose(v, t, method=method)
    assert check_decomposition(v, t, dec) == 1.0
    assert len(dec.patches) == 1
    assert sorted(dec.patches[0].shape) == [9, 13]
    assert dec.patches[0].periodic == (False, False)


def test_fig6_valence_3_and_5_split_the_area():
    v, t = meshgen.fig6()
    dec = decompose(v, t, method="paper")
    check_decomposition(v, t, dec)
    s = dec.stats
    # One area, but no single grid can hold a lattice dislocation.
    assert s["areas"] == 1
    assert s["rectilinear_polygons"] >= 2
    assert s["quads_formed"] == 15
    assert 2 <= s["patches"] < 15
    assert s["coverage"] < 1.0 or s["patches"] >= 3


def test_phi_min_refuses_folds():
    # Two triangles folded at 90 degrees: dihedral pi/2 < 5pi/6, so no quad.
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, 0, 1.0]])
    t = np.array([[0, 1, 2], [1, 0, 3]])
    assert decompose(v, t).stats["quads_formed"] == 0
    # Allowed once phi_min is below the fold angle (and q_max tolerates it).
    assert decompose(v, t, phi_min=math.pi / 3, q_max=math.pi, method="paper",
                     min_polygon_quads=1).stats["quads_formed"] == 1


def test_non_convex_pair_is_never_a_quad():
    # A dart: the interior angle at vertex 1 exceeds pi.
    v = np.array([[0, 0, 0], [1, 0.2, 0], [2, 0, 0], [1, 2, 0.0]])
    t = np.array([[0, 1, 3], [1, 2, 3]])
    dec = decompose(v, t, q_max=2 * math.pi, phi_min=0.0)
    assert dec.stats["quads_formed"] == 0
    assert list(dec.leftover_triangles) == [0, 1]


def test_quality_matches_equation_1():
    from freecad.quadpatch.core.quality import quad_quality
    # A unit square split on its diagonal has every angle pi/2: Q = 0.
    pts = np.array([[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0.0]])
    q, convex = quad_quality(pts, np.array([0]), np.array([1]), np.array([3]), np.array([2]), 5 * math.pi / 6)
    assert convex[0] and abs(q[0]) < 1e-12
    # A rhombus with angles 60/120: Q = mean |pi/2 - alpha| = pi/6.
    s = math.sqrt(3)
    pts = np.array([[0, 0, 0], [s, 0, 0], [s / 2, 0.5, 0], [s / 2, -0.5, 0.0]])
    q, _ = quad_quality(pts, np.array([0]), np.array([1]), np.array([2]), np.array([3]), 5 * math.pi / 6)
    assert abs(q[0] - math.pi / 6) < 1e-9


def test_q_max_zero_allows_only_perfect_rectangles():
    v, t = meshgen.grid(4, 5, diagonals="same")
    assert decompose(v, t, q_max=0.0).stats["quads_formed"] == 20
    v2 = meshgen.perturb(v, 0.05, seed=1)
    assert decompose(v2, t, q_max=0.0).stats["quads_formed"] == 0


# ----------------------------------------------------------------- input handling

def test_input_arrays_are_not_modified():
    v, t = meshgen.curved_grid(6, 7, seed=1)
    v0, t0 = v.copy(), t.copy()
    v.setflags(write=False)
    t.setflags(write=False)
    decompose(v, t)
    assert np.array_equal(v, v0) and np.array_equal(t, t0)


def test_deterministic():
    v, t = meshgen.curved_grid(12, 11, kind="wave", seed=4)
    a = decompose(v, t).to_dict()
    b = decompose(v.copy(), t.copy()).to_dict()
    a["stats"].pop("seconds"), b["stats"].pop("seconds")
    a["stats"].pop("seconds_total"), b["stats"].pop("seconds_total")
    assert a == b


def test_scale_and_translation_do_not_change_the_result():
    v, t = meshgen.perturb(*(meshgen.curved_grid(10, 9, seed=2)[:1]), 0.08, seed=3), meshgen.curved_grid(10, 9, seed=2)[1]
    ref = decompose(v, t)
    for scale, shift in ((1e-6, 0.0), (1e6, 5e6), (3.7, -12.0)):
        other = decompose(v * scale + shift, t)
        assert [p.grid.tolist() for p in other.patches] == [p.grid.tolist() for p in ref.patches]


def test_split_vertices_are_joined_for_adjacency_only():
    v, t = meshgen.grid(5, 6, diagonals="random", seed=9)
    # Every triangle gets its own copy of its vertices (a "triangle soup" STL).
    soup_v = v[t.reshape(-1)]
    soup_t = np.arange(len(soup_v)).reshape(-1, 3)
    dec = decompose(soup_v, soup_t)
    assert check_decomposition(soup_v, soup_t, dec) == 1.0
    assert len(dec.patches) == 1
    assert dec.stats["welded_vertices"] == len(v)
    assert dec.patches[0].grid.max() < len(soup_v)


def test_degenerate_triangles_are_left_out_and_counted():
    v, t = meshgen.grid(3, 3, diagonals="same")
    extra_v = np.vstack([v, [[10, 10, 0], [11, 11, 0], [12, 12, 0]]])      # collinear
    extra_t = np.vstack([t, [[0, 0, 1], [len(v), len(v) + 1, len(v) + 2]]])  # repeated index, zero area
    dec = decompose(extra_v, extra_t)
    check_decomposition(extra_v, extra_t, dec)
    assert dec.stats["degenerate_triangles"] == 2
    assert set(dec.degenerate_triangles.tolist()) == {len(t), len(t) + 1}
    assert set(dec.degenerate_triangles.tolist()) <= set(dec.leftover_triangles.tolist())
    assert dec.stats["cad_faces"] == dec.stats["patches"] + dec.stats["leftover_triangles"] - 2


def test_edges_shared_by_three_triangles_do_not_pair():
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1.0]])
    t = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    dec = decompose(v, t, q_max=2 * math.pi, phi_min=0.0)
    assert dec.stats["quads_formed"] == 0


@pytest.mark.parametrize("vertices, triangles, words", [
    (np.zeros((0, 3)), np.zeros((0, 3), dtype=int), "no vertices"),
    (np.zeros((3, 3)), np.zeros((0, 3), dtype=int), "no triangles"),
    (np.zeros((3, 2)), [[0, 1, 2]], "(N, 3)"),
    (np.zeros((3, 3)), [[0, 1]], "(M, 3)"),
    (np.zeros((3, 3)), [[0, 1, 3]], "refers to vertex 3"),
    (np.zeros((3, 3)), [[0, -1, 2]], "refers to vertex -1"),
    ([[0, 0, 0], [1, 0, float("nan")], [0, 1, 0]], [[0, 1, 2]], "NaN or infinite"),
    ([[0, 0, 0], [1, 0, float("inf")], [0, 1, 0]], [[0, 1, 2]], "NaN or infinite"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1.5, 2]], "whole-number"),
    ("not a mesh", [[0, 1, 2]], "vertices"),
])
def test_bad_input_raises_mesh_error(vertices, triangles, words):
    with pytest.raises(MeshError) as info:
        decompose(vertices, triangles)
    assert words in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("override, words", [
    ({"q_max": -1}, "q_max"), ({"phi_min": 7.0}, "phi_min"), ({"q_max": float("nan")}, "q_max"),
    ({"method": "magic"}, "method"), ({"min_polygon_quads": 0}, "min_polygon_quads"), ({"qmax": 1.0}, "unknown"),
])
def test_bad_parameters_raise_mesh_error(override, words):
    v, t = meshgen.grid(2, 2)
    with pytest.raises(MeshError) as info:
        decompose(v, t, **override)
    assert words in str(info.value)


def test_params_object_and_dict_are_accepted():
    v, t = meshgen.grid(3, 3)
    a = decompose(v, t, Params(q_max=1.0))
    b = decompose(v, t, {"q_max": 1.0})
    assert a.params == b.params and a.params.q_max == 1.0


def test_progress_is_reported_per_stage():
    v, t = meshgen.grid(3, 3)
    seen = []
    decompose(v, t, progress=lambda stage, fraction: seen.append((stage, fraction)))
    assert [s for s, _ in seen] == ["topology", "quality", "patches"]
    seen.clear()
    decompose(v, t, method="paper", progress=lambda stage, fraction: seen.append((stage, fraction)))
    assert [s for s, _ in seen] == ["topology", "quality", "areas", "labelling", "patches"]
    assert seen[-1][1] == 1.0 and all(a[1] < b[1] for a, b in zip(seen, seen[1:]))


# ----------------------------------------------------------------- properties

diag = st.sampled_from(["random", "same", "alternate"])


@SETTINGS
@given(method=st.sampled_from(METHODS), m=st.integers(1, 9), n=st.integers(1, 9), d=diag, seed=st.integers(0, 10_000),
       noise=st.floats(0, 0.3), shuffle=st.booleans())
def test_property_grids(m, n, d, seed, noise, shuffle, method):
    v, t = meshgen.grid(m, n, diagonals=d, seed=seed)
    v = meshgen.perturb(v, noise, seed=seed)
    if shuffle:
        v, t = meshgen.shuffle(v, t, seed=seed)
    check_decomposition(v, t, decompose(v, t, method=method))


@SETTINGS
@given(method=st.sampled_from(METHODS), kind=st.sampled_from(["saddle", "paraboloid", "wave"]), m=st.integers(2, 10), n=st.integers(2, 10),
       seed=st.integers(0, 10_000), q_max=st.floats(0.2, 2 * math.pi), phi_min=st.floats(0, math.pi))
def test_property_curved_with_any_thresholds(kind, m, n, seed, q_max, phi_min, method):
    v, t = meshgen.curved_grid(m, n, kind=kind, bend=1.0, seed=seed)
    check_decomposition(v, t, decompose(v, t, q_max=q_max, phi_min=phi_min, method=method))


@SETTINGS
@given(method=st.sampled_from(METHODS), m=st.integers(3, 14), n=st.integers(3, 14), seed=st.integers(0, 10_000), noise=st.floats(0, 0.15),
       drop=st.floats(0, 0.3), closed=st.sampled_from(["torus", "cylinder", "sphere"]))
def test_property_closed_and_holed(m, n, seed, noise, drop, closed, method):
    gen = {"torus": meshgen.torus, "cylinder": meshgen.cylinder, "sphere": meshgen.sphere_uv}[closed]
    v, t = gen(m, n, seed=seed)
    v = meshgen.perturb(v, noise, seed=seed)
    rng = np.random.default_rng(seed)
    t = t[rng.random(len(t)) >= drop] if len(t) > 4 else t
    v, t = meshgen.shuffle(v, t, seed=seed)
    check_decomposition(v, t, decompose(v, t, method=method))


@SETTINGS
@given(method=st.sampled_from(METHODS), n=st.integers(1, 40), seed=st.integers(0, 10_000))
def test_property_random_soup(n, seed, method):
    # Arbitrary triangles over few vertices: non-manifold edges, duplicates, folds.
    rng = np.random.default_rng(seed)
    v = rng.integers(0, 3, size=(8, 3)).astype(float)
    t = rng.integers(0, 8, size=(n, 3))
    check_decomposition(v, t, decompose(v, t, q_max=2 * math.pi, phi_min=0.0, method=method))


def test_fandisk_real_mesh():
    v, t = meshgen.fandisk()
    paper = decompose(v, t, method="paper")
    fewest_faces = decompose(v, t, leftover_price=1.0)
    default = decompose(v, t)
    assert default.params.method == "improved"
    assert check_decomposition(v, t, paper) > 0.95
    # Priced for fewest CAD faces: more coverage and far fewer faces than the paper.
    assert check_decomposition(v, t, fewest_faces) >= paper.stats["coverage"]
    assert fewest_faces.stats["cad_faces"] < paper.stats["cad_faces"] / 2
    # Default price: issue 5's patch target, still far fewer faces than the paper.
    assert check_decomposition(v, t, default) >= 0.99
    assert default.stats["patches"] <= 150
    assert default.stats["cad_faces"] < paper.stats["cad_faces"] / 2


def _rewound(t, seed):
    """t with about half the triangles flipped and every corner order rotated at random."""
    rng = np.random.default_rng(seed)
    w = np.array(t, dtype=np.int64)
    flip = rng.random(len(w)) < 0.5
    w[flip] = w[flip][:, ::-1]
    turn = rng.integers(0, 3, len(w))
    return np.take_along_axis(w, (np.arange(3)[None, :] + turn[:, None]) % 3, axis=1)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("mesh", ["fandisk", "wave"])
def test_winding_does_not_change_the_result(mesh, method):
    # STL exporters disagree about winding and do not always keep it consistent;
    # before corner order was made canonical, fandisk wound the other way got
    # 508 paper-method patches instead of 592.
    if mesh == "fandisk":
        v, t = meshgen.fandisk()
    else:
        v, t = meshgen.curved_grid(12, 15, kind="wave", bend=1.0, seed=4)
    t = np.asarray(t)
    w = _rewound(t, seed=5)
    a, b = decompose(v, t, method=method), decompose(v, w, method=method)
    check_decomposition(v, w, b)
    assert [p.grid.tolist() for p in a.patches] == [p.grid.tolist() for p in b.patches]
    assert [p.triangles.tolist() for p in a.patches] == [p.triangles.tolist() for p in b.patches]
    assert np.array_equal(a.leftover_triangles, b.leftover_triangles)
    # The report still gives every triangle in its own file's corner order.
    assert np.array_equal(a.triangles, t) and np.array_equal(b.triangles, w)


def test_mesh_too_large_for_memory_is_refused_up_front(monkeypatch):
    from freecad.quadpatch.core import pipeline
    v, t = meshgen.grid(10, 10)
    monkeypatch.setattr(pipeline, "available_memory", lambda: 100_000)
    with pytest.raises(MeshError) as info:
        decompose(v, t)
    # 200 triangles need 400,000 bytes: said in kB, not as "0.0 GiB"
    assert "200 triangles" in str(info.value) and "needs about 391 kB" in str(info.value)
    assert "only 98 kB is available" in str(info.value)
    monkeypatch.setattr(pipeline, "available_memory", lambda: None)
    assert decompose(v, t).stats["coverage"] == 1.0


@pytest.mark.parametrize("method", METHODS)
def test_min_patch_quads_dissolves_small_patches(method):
    v, t = meshgen.fandisk()
    allp = decompose(v, t, method=method)
    big = decompose(v, t, method=method, min_patch_quads=4)
    check_decomposition(v, t, big)
    assert all(p.quads >= 4 for p in big.patches)
    assert big.stats["patches"] == sum(1 for p in allp.patches if p.quads >= 4)
    assert big.stats["leftover_triangles"] == allp.stats["leftover_triangles"] + 2 * sum(
        p.quads for p in allp.patches if p.quads < 4)


def test_duplicate_points_on_a_seam_are_one_vertex_for_patches_and_triangles():
    # A tube whose seam vertices are duplicated (as OBJ/STL files often have).
    v, t = meshgen.cylinder(12, 6, seed=1)
    copies = len(v)
    v2 = np.vstack([v, v])
    t2 = t.copy()
    t2[::2] += copies        # half the triangles use the second copy of every point
    dec = decompose(v2, t2)
    assert check_decomposition(v2, t2, dec) == 1.0
    used = dec.triangles
    assert used.max() < copies        # representatives: the smallest index per position
    edges = {tuple(sorted(e)) for tri in used.tolist() for e in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0]))}
    for p in dec.patches:
        g = p.grid
        for i in range(g.shape[0]):
            for j in range(g.shape[1] - 1):
                assert tuple(sorted((g[i, j], g[i, j + 1]))) in edges
        for i in range(g.shape[0] - 1):
            for j in range(g.shape[1]):
                assert tuple(sorted((g[i, j], g[i + 1, j]))) in edges


# ----------------------------------------------------------------- the garbage collector

def test_decompose_pauses_the_garbage_collector_and_restores_it():
    import gc

    v, t = meshgen.grid(6, 7)
    seen = []
    assert gc.isenabled()
    decompose(v, t, method="improved", progress=lambda stage, f: seen.append(gc.isenabled()))
    assert seen and not any(seen)
    assert gc.isenabled()
    with pytest.raises(MeshError):          # restored on errors too
        decompose(v, t[:, :2])
    assert gc.isenabled()
    gc.disable()                             # and left off when the caller had it off
    try:
        decompose(v, t)
        assert not gc.isenabled()
    finally:
        gc.enable()


@pytest.mark.parametrize("method, overrides", [(m, {}) for m in METHODS]
                         + [("improved", {"leftover_price": 1.0})])     # with augmenting paths and strip joins
def test_decompose_leaves_no_reference_cycles(method, overrides):
    """With the collector paused, cycles would pile up until the call ends."""
    import gc

    v, t = meshgen.curved_grid(20, 24, seed=2)
    v = meshgen.perturb(v, 0.25, seed=2)
    gc.collect()
    gc.disable()
    try:
        dec = decompose(v, t, method=method, **overrides)
        assert gc.collect() == 0
    finally:
        gc.enable()
    assert dec.patches


# ----------------------------------------------------------------- twin paths

@pytest.mark.parametrize("small", [0, 10**9])
def test_paper_polygons_give_the_same_patches_on_the_python_and_numpy_paths(monkeypatch, small):
    """Small polygons take plain Python, large ones numpy (paper/patches.py): forcing either must not change a patch."""
    from freecad.quadpatch.core.paper import patches

    v, t = meshgen.fandisk()

    def shown(dec):
        return [(p.grid.tolist(), p.triangles.tolist(), p.periodic) for p in dec.patches]

    want = shown(decompose(v, t, method="paper"))
    monkeypatch.setattr(patches, "SMALL_POLYGON", small)
    assert shown(decompose(v, t, method="paper")) == want
