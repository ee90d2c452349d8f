"""The improved method's second stage (core/improved/repack.py, core/folds.py): zone re-packing and noise folds.

Every decomposition is checked from first principles (tests/invariants.py);
the packer is checked against brute force, and the re-packing against the
greedy result it must never make worse.
"""
import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import meshgen
from invariants import check_decomposition
from freecad.quadpatch.core.improved import growth, repack
from freecad.quadpatch.core.model import Params

PHI_FLOOR = Params().phi_floor
from freecad.quadpatch.core.pipeline import _result, make_params
from freecad.quadpatch.core.quality import candidate_quads
from freecad.quadpatch.core.topology import build_topology, check_input

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
Q_MAX, PHI_MIN = math.pi / 2, 5 * math.pi / 6


def decompose_next(v, t, price=repack.LEFTOVER_PRICE, adaptive=True, zone_quads=repack.ZONE_PATCH_QUADS,
                   q_max=Q_MAX, phi_min=PHI_MIN):
    vv, tt = check_input(v, t)
    topo = build_topology(vv, tt)
    if adaptive:
        cand = candidate_quads(topo, q_max, phi_min, PHI_FLOOR)
    else:
        cand = candidate_quads(topo, q_max, phi_min)
    patches = growth.to_patches(repack.improved_growing(topo, cand, price, zone_quads)[1], topo.rep)
    return _result(vv, tt, make_params(q_max=q_max, phi_min=phi_min), topo, cand, patches, {}, {})


def cost(dec, price):
    """Patches + price * leftover triangles, counting the patches the price
    dissolves (price * triangles <= 1) as leftover."""
    kept = [p for p in dec.patches if price * len(p.triangles) > 1]
    covered = sum(len(p.triangles) for p in kept)
    return len(kept) + price * (dec.stats["triangles"] - covered)


# ----------------------------------------------------------------- the packer

@SETTINGS
@given(n=st.integers(1, 10), k=st.integers(0, 10), price=st.sampled_from([0.3, 0.4, 1.0]),
       seed=st.integers(0, 10_000))
def test_pack_is_optimal(n, k, price, seed):
    rng = np.random.default_rng(seed)
    rects = sorted({int(x) for x in rng.integers(1, 1 << n, size=k)})
    values = [price * r.bit_count() - 1 for r in rects]
    best = 0.0
    for size in range(1, len(rects) + 1):
        for combo in itertools.combinations(range(len(rects)), size):
            union = 0
            ok = True
            for i in combo:
                if union & rects[i]:
                    ok = False
                    break
                union |= rects[i]
            if ok:
                best = max(best, sum(values[i] for i in combo))
    val, chosen, _ = repack.best_packing(rects, values, (0.0, []), node_cap=10**9)
    assert val == pytest.approx(best)
    assert sum(values[i] for i in chosen) == pytest.approx(val)
    union = 0
    for i in chosen:
        assert not union & rects[i]
        union |= rects[i]


def test_pack_keeps_the_incumbent_when_capped():
    rects = [0b11, 0b110, 0b1100]
    values = [1.0, 1.0, 1.0]
    val, chosen, nodes = repack.best_packing(rects, values, (2.0, [0, 2]), node_cap=0)
    assert (val, chosen, nodes) == (2.0, [0, 2], 0)


# ----------------------------------------------------------------- invariants

@SETTINGS
@given(m=st.integers(1, 14), n=st.integers(1, 14), d=st.sampled_from(meshgen.DIAGONALS), seed=st.integers(0, 999),
       noise=st.sampled_from([0.0, 0.05, 0.2, 0.35]), price=st.sampled_from([0.4, 1.0]), adaptive=st.booleans())
def test_property_noisy_grids(m, n, d, seed, noise, price, adaptive):
    v, t = meshgen.grid(m, n, diagonals=d, seed=seed)
    v = meshgen.perturb(v, noise, seed=seed)
    v, t = meshgen.shuffle(v, t, seed=seed)
    check_decomposition(v, t, decompose_next(v, t, price=price, adaptive=adaptive))


@SETTINGS
@given(kind=st.sampled_from(["cylinder", "torus", "sphere_uv"]), m=st.integers(3, 12), n=st.integers(3, 12),
       seed=st.integers(0, 999), noise=st.sampled_from([0.0, 0.02, 0.08]), price=st.sampled_from([0.4, 1.0]))
def test_property_closed_surfaces(kind, m, n, seed, noise, price):
    v, t = getattr(meshgen, kind)(m, n, seed=seed)
    v = meshgen.perturb(v, noise, seed=seed)
    check_decomposition(v, t, decompose_next(v, t, price=price))


@SETTINGS
@given(n=st.integers(1, 40), seed=st.integers(0, 10_000))
def test_property_random_soup(n, seed):
    rng = np.random.default_rng(seed)
    v = rng.integers(0, 3, size=(8, 3)).astype(float)
    t = rng.integers(0, 8, size=(n, 3))
    check_decomposition(v, t, decompose_next(v, t, q_max=2 * math.pi, phi_min=0.0))


@pytest.mark.parametrize("diagonals", meshgen.DIAGONALS)
def test_paper_torus_is_still_one_periodic_patch(diagonals):
    v, t = meshgen.torus(68, 69, diagonals=diagonals, seed=3)
    dec = decompose_next(v, t)
    assert check_decomposition(v, t, dec) == 1.0
    assert len(dec.patches) == 1 and dec.patches[0].periodic == (True, True)


def test_deterministic_and_input_untouched():
    v, t = meshgen.grid(20, 20, seed=4)
    v = meshgen.perturb(v, 0.3, seed=4)
    v0, t0 = v.copy(), t.copy()
    a, b = decompose_next(v, t), decompose_next(v, t)
    assert np.array_equal(v, v0) and np.array_equal(t, t0)
    assert len(a.patches) == len(b.patches)
    for p, q in zip(a.patches, b.patches):
        assert np.array_equal(p.grid, q.grid) and np.array_equal(p.triangles, q.triangles)


# ----------------------------------------------------------------- re-packing never loses

@pytest.mark.parametrize("price", [0.4, 1.0])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_repacking_never_costs_more_than_greedy(price, seed):
    v, t = meshgen.grid(30, 30, seed=seed)
    v = meshgen.perturb(v, 0.3, seed=seed)
    greedy = decompose_next(v, t, price=price, adaptive=False, zone_quads=0)
    packed = decompose_next(v, t, price=price, adaptive=False)
    check_decomposition(v, t, packed)
    assert cost(packed, price) <= cost(greedy, price) + 1e-9
    if price < 0.5:
        assert all(p.quads >= 2 for p in packed.patches)


def greedy_patches(topo, cand):
    """The greedy growth alone (growth.py), as Patch objects."""
    return growth.to_patches(growth.grow_all(topo, cand)[1], topo.rep)


def test_greedy_stage_is_growth_py():
    v, t = meshgen.grid(25, 25, seed=7)
    v = meshgen.perturb(v, 0.3, seed=7)
    topo = build_topology(*check_input(v, t))
    cand = candidate_quads(topo, Q_MAX, PHI_MIN)
    mine = growth.to_patches(repack.improved_growing(topo, cand, zone_quads=0)[1], topo.rep)
    theirs = greedy_patches(topo, cand)
    assert [p.triangles.tolist() for p in mine] == [p.triangles.tolist() for p in theirs]


def test_fandisk():
    v, t = meshgen.fandisk()
    topo = build_topology(*check_input(v, t))
    base = greedy_patches(topo, candidate_quads(topo, Q_MAX, PHI_MIN))
    base_faces = len(base) + len(t) - sum(len(p.triangles) for p in base)
    faces = decompose_next(v, t, price=1.0)
    check_decomposition(v, t, faces)
    assert faces.stats["cad_faces"] < base_faces
    dec = decompose_next(v, t)
    assert check_decomposition(v, t, dec) >= 0.99          # the issue-5 target
    assert dec.stats["patches"] <= 150
    assert all(p.quads >= 2 for p in dec.patches)


# ----------------------------------------------------------------- noise folds

def _candidate_pairs(cand):
    return {tuple(sorted(x)) for x in cand.t.tolist()}


def test_isolated_fold_is_relaxed_down_to_the_floor_only():
    def bump(h):
        return meshgen.grid(10, 10, diagonals="same", height=lambda x, y: np.where((x == 5) & (y == 5), h, 0.0))

    for h in (0.8, 3.0):      # folds of about 140 degrees; and some below 120
        v, t = bump(h)
        topo = build_topology(*check_input(v, t))
        strict = _candidate_pairs(candidate_quads(topo, Q_MAX, PHI_MIN))
        floor = _candidate_pairs(candidate_quads(topo, Q_MAX, PHI_FLOOR))
        anything = _candidate_pairs(candidate_quads(topo, Q_MAX, 0.0))
        loose = _candidate_pairs(candidate_quads(topo, Q_MAX, PHI_MIN, PHI_FLOOR))
        assert loose == floor            # a lone bump is all noise
        if h == 0.8:
            assert loose != strict
        else:
            assert loose != anything     # folds steeper than the floor stay refused
    check_decomposition(*bump(0.8), decompose_next(*bump(0.8)))


def test_crease_line_stays_a_boundary():
    # A sheet folded by 40 degrees along a 60-edge grid line: a crease, not noise.
    slope = math.tan(math.radians(40))
    v, t = meshgen.grid(60, 12, diagonals="random", seed=2, height=lambda x, y: np.maximum(x - 6, 0) * slope)
    topo = build_topology(*check_input(v, t))
    strict = candidate_quads(topo, Q_MAX, PHI_MIN)
    loose = candidate_quads(topo, Q_MAX, PHI_MIN, PHI_FLOOR)
    folds = _candidate_pairs(candidate_quads(topo, Q_MAX, 0.0)) - _candidate_pairs(strict)
    assert len(folds) >= 20                      # the convex pairs across the crease line
    assert _candidate_pairs(strict) == _candidate_pairs(loose)
    assert np.array_equal(strict.q, loose.q)
    check_decomposition(v, t, decompose_next(v, t))


def test_fandisk_creases_are_features():
    # fandisk's folds are one long crease network: nothing is relaxed.
    v, t = meshgen.fandisk()
    topo = build_topology(*check_input(v, t))
    strict = candidate_quads(topo, Q_MAX, PHI_MIN)
    loose = candidate_quads(topo, Q_MAX, PHI_MIN, PHI_FLOOR)
    assert strict.considered - len(strict.q) > 600       # it has folds ...
    assert np.array_equal(strict.t, loose.t) and np.array_equal(strict.q, loose.q)   # ... all kept


@SETTINGS
@given(nv=st.integers(2, 40), k=st.integers(0, 120), feature=st.integers(1, 12), seed=st.integers(0, 10_000))
def test_noise_folds_match_a_plain_component_search(nv, k, feature, seed):
    # folds.noise_folds finds connected fold sets by union-find; check it against a BFS.
    from freecad.quadpatch.core import folds
    rng = np.random.default_rng(seed)
    a = rng.integers(0, nv, size=k)
    b = rng.integers(0, nv, size=k)
    sharp = rng.random(k) < 0.7
    got = folds.noise_folds(a, b, sharp, feature_folds=feature)
    idx = np.flatnonzero(sharp)
    adj = {}
    for i in idx:
        adj.setdefault(int(a[i]), []).append(int(b[i]))
        adj.setdefault(int(b[i]), []).append(int(a[i]))
    comp = {}
    for v0 in adj:
        if v0 in comp:
            continue
        comp[v0] = v0
        stack = [v0]
        while stack:
            x = stack.pop()
            for y in adj[x]:
                if y not in comp:
                    comp[y] = v0
                    stack.append(y)
    want = []
    for i in idx:
        c = comp[int(a[i])]
        size = sum(1 for j in idx if comp[int(a[j])] == c)
        touched = sum(1 for v in comp if comp[v] == c)
        if not (size >= feature and size <= folds.LINE_RATIO * touched):
            want.append(int(i))
    assert got.tolist() == want


def test_patches_own_their_arrays():
    v, t = meshgen.grid(12, 12, seed=5)
    dec = decompose_next(v, t)
    assert len(dec.patches) >= 1
    for p in dec.patches:
        assert p.grid.base is None and p.triangles.base is None

