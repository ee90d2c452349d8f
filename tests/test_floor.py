"""The improved method's coverage floor: never fewer triangles covered than the paper method."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import meshgen
from invariants import check_decomposition
from freecad.quadpatch.core import decompose
from freecad.quadpatch.core.improved.floor import paper_leftover
from freecad.quadpatch.core.model import Params
from freecad.quadpatch.core.quality import candidate_quads
from freecad.quadpatch.core.topology import build_topology, check_input

SETTINGS = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _noisy_wave(seed=2):
    v, t = meshgen.curved_grid(14, 16, kind="wave", bend=1.0, seed=seed)
    return meshgen.perturb(v, 0.35, seed=seed), t


def _setup(v, t, **kw):
    p = Params(**kw).validated()
    v, t = check_input(v, t)
    topo = build_topology(v, t)
    return p, topo, candidate_quads(topo, p.q_max, p.phi_min, p.phi_floor)


def _free_candidate_left(v, t, dec):
    """Is there still a candidate quad both of whose triangles are left over?"""
    p, topo, cand = _setup(v, t)
    left = np.zeros(len(t), bool)
    left[dec.leftover_triangles] = True
    return bool(np.any(left[cand.t[:, 0]] & left[cand.t[:, 1]]))


def test_unrelaxed_candidates_are_the_papers():
    v, t = _noisy_wave()
    p, topo, cand = _setup(v, t)
    assert cand.relaxed.any(), "the mesh must have relaxed folds for this test to mean anything"
    mine, paper = cand.unrelaxed(), candidate_quads(topo, p.q_max, p.phi_min)
    for name in ("t", "corners", "q", "k"):
        assert np.array_equal(getattr(mine, name), getattr(paper, name)), name


@pytest.mark.parametrize("mesh", ["fandisk", "noisy wave", "holed torus", "noisy wave, q_max 2pi"])
def test_paper_leftover_is_what_the_paper_method_leaves(mesh):
    # (at q_max >= 2*pi the paper takes folds too, at Q = 2*pi: its candidates are made anew)
    kw = {"q_max": 2 * np.pi} if "2pi" in mesh else {}
    if mesh == "fandisk":
        v, t = meshgen.fandisk()
    elif mesh.startswith("noisy wave"):
        v, t = _noisy_wave()
    else:
        v, t = meshgen.torus(20, 24, seed=3)
        t = t[np.random.default_rng(3).random(len(t)) > 0.1]
    p, topo, cand = _setup(v, t, **kw)
    m = len(t)
    paper = decompose(v, t, method="paper", **kw)
    assert paper_leftover(topo, cand, p, at_most=m + 1) == paper.stats["leftover_triangles"]
    # Asked about a leftover its areas alone already leave: settled without the labelling.
    unpaired = m - 2 * paper.stats["quads_formed"]
    assert paper_leftover(topo, cand, p, at_most=unpaired) is None
    assert paper_leftover(topo, cand, p, at_most=unpaired + 1) == paper.stats["leftover_triangles"]


def test_fandisk_meets_the_paper_coverage_with_few_patches():
    v, t = meshgen.fandisk()
    paper = decompose(v, t, method="paper")
    dec = decompose(v, t)
    check_decomposition(v, t, dec)
    s = dec.stats
    assert s["leftover_triangles"] <= paper.stats["leftover_triangles"]
    assert s["paper_leftover"] == paper.stats["leftover_triangles"]
    assert s["floor_patches"] > 0 and s["patches"] <= 150
    assert s["cad_faces"] < paper.stats["cad_faces"] / 2
    # Without the floor's 1x1 patches (dissolved by min_patch_quads), the re-packing alone covers less.
    bare = decompose(v, t, min_patch_quads=2)
    assert bare.stats["floor_patches"] == 0 and bare.stats["paper_leftover"] is None
    assert bare.stats["leftover_triangles"] > paper.stats["leftover_triangles"]


@SETTINGS
@given(kind=st.sampled_from(["grid", "wave", "torus", "torus"]), seed=st.integers(0, 10_000),
       noise=st.sampled_from([0.0, 0.0, 0.05, 0.2, 0.4]), price=st.sampled_from([0.3, 0.4, 1.0]))
def test_property_never_below_the_paper_while_quads_are_free(kind, seed, noise, price):
    if kind == "grid":
        v, t = meshgen.grid(9, 11, seed=seed)
    elif kind == "wave":
        v, t = meshgen.curved_grid(9, 11, kind="wave", bend=1.0, seed=seed)
    else:
        v, t = meshgen.torus(10, 12, seed=seed)
        t = t[np.random.default_rng(seed).random(len(t)) > 0.15]
    v = meshgen.perturb(v, noise, seed=seed)
    paper = decompose(v, t, method="paper")
    dec = decompose(v, t, leftover_price=price)
    check_decomposition(v, t, dec)
    # The floor is met, or no free candidate quad is left to meet it with.
    assert dec.stats["leftover_triangles"] <= paper.stats["leftover_triangles"] or not _free_candidate_left(v, t, dec)


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_holed_tori_where_the_floor_binds(seed):
    # Regular tori with holes: the paper's pairing is good there and the
    # re-packing alone would leave more triangles than the paper method.
    v, t = meshgen.torus(10, 12, seed=seed)
    t = t[np.random.default_rng(seed).random(len(t)) > 0.15]
    paper = decompose(v, t, method="paper")
    dec = decompose(v, t)
    check_decomposition(v, t, dec)
    assert dec.stats["floor_patches"] > 0
    # Met, or (seed 4) every free candidate quad used up on the way: 1x1
    # patches are the floor's only means.
    assert dec.stats["leftover_triangles"] <= paper.stats["leftover_triangles"] or not _free_candidate_left(v, t, dec)
    assert dec.stats["cad_faces"] <= paper.stats["cad_faces"]
