"""The core on the bad-mesh corpus of issue 6: a valid result or MeshError, never anything else."""
import numpy as np
import pytest

import meshgen
from invariants import check_decomposition
from freecad.quadpatch.core import MeshError, decompose


def _with(v, t, extra_v=(), extra_t=()):
    v2 = np.vstack([v] + ([np.asarray(extra_v, float)] if len(extra_v) else []))
    t2 = np.vstack([t] + ([np.asarray(extra_t, int)] if len(extra_t) else []))
    return v2, t2


def corpus():
    v, t = meshgen.grid(6, 6, seed=1)
    n = len(v)
    yield "one triangle", np.eye(3), [[0, 1, 2]]
    yield "only degenerate", [[0, 0, 0], [1, 1, 1], [2, 2, 2], [0, 0, 1]], [[0, 1, 2], [0, 0, 3], [3, 3, 3]]
    yield "duplicate triangles", v, np.vstack([t, t[:10]])
    yield "reversed duplicates", v, np.vstack([t, t[:10, ::-1]])
    yield "edge of three", *_with(v, t, [[0.5, -1, 1]], [[0, 1, n]])
    yield "edge of four", *_with(v, t, [[0.5, -1, 1], [0.5, -1, -1]], [[0, 1, n], [1, 0, n + 1]])
    # Bow-tie: a second fan sharing only vertex 0.
    yield "bow-tie vertex", *_with(v, t, [[-1, -1, 0], [-1, -0.2, 0], [-0.2, -1, 0]], [[0, n, n + 1], [0, n + 2, n]])
    flipped = t.copy()
    flipped[::3] = flipped[::3, ::-1]
    yield "inconsistent orientation", v, flipped
    yield "holes", v, np.delete(t, [5, 6, 17, 30, 31, 44], axis=0)
    parts_v, parts_t = [], []
    for k in range(300):
        parts_v.append(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]) + [3 * k, 0, 0])
        parts_t.append(np.array([[0, 1, 2], [0, 2, 3]]) + 4 * k)
    yield "hundreds of tiny components", np.vstack(parts_v), np.vstack(parts_t)
    yield "unreferenced vertices", np.vstack([v, np.random.default_rng(0).random((50, 3)) + 100]), t
    yield "scale 1e-9", v * 1e-9, t
    yield "scale 1e9", v * 1e9 + 3e9, t
    yield "collinear sliver", [[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]], [[0, 1, 2], [0, 2, 3]]


CASES = list(corpus())


@pytest.mark.parametrize("method", ["paper", "improved"])
@pytest.mark.parametrize("name, vertices, triangles", CASES, ids=[c[0] for c in CASES])
def test_corpus_gives_a_valid_decomposition(name, vertices, triangles, method):
    v = np.asarray(vertices, dtype=float)
    t = np.asarray(triangles, dtype=int)
    before = (v.copy(), t.copy())
    dec = decompose(v, t, method=method)
    check_decomposition(v, t, dec)
    assert np.array_equal(v, before[0]) and np.array_equal(t, before[1])


def test_tiny_components_each_become_a_patch():
    name, v, t = next(c for c in CASES if c[0] == "hundreds of tiny components")
    dec = decompose(v, t, leftover_price=1.0)
    assert dec.stats["patches"] == 300 and dec.stats["coverage"] == 1.0
    # Below a price of 1/2 a lone 1x1 patch is not worth its face.
    dec = decompose(v, t, leftover_price=0.4)
    assert dec.stats["patches"] == 0 and dec.stats["cad_faces"] == 600


def test_only_degenerate_triangles():
    name, v, t = next(c for c in CASES if c[0] == "only degenerate")
    dec = decompose(v, t)
    assert dec.stats["degenerate_triangles"] == 3 and dec.stats["patches"] == 0
    assert dec.stats["cad_faces"] == 0


@pytest.mark.parametrize("scale", [1e-9, 1e-6, 1.0, 1e6, 1e9])
def test_same_decomposition_at_any_scale(scale):
    v, t = meshgen.perturb(meshgen.curved_grid(9, 8, seed=3)[0], 0.05, seed=2), meshgen.curved_grid(9, 8, seed=3)[1]
    ref = [p.grid.tolist() for p in decompose(v, t).patches]
    assert [p.grid.tolist() for p in decompose(v * scale, t).patches] == ref


def test_non_array_garbage_raises_mesh_error():
    for v, t in ((None, None), ([[0, 0, "x"]], [[0, 0, 0]]), (np.zeros((3, 3)), [["a", "b", "c"]])):
        with pytest.raises(MeshError):
            decompose(v, t)
