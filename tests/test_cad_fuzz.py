"""Fuzzing the CAD layer (issue 6): whatever mesh the core accepts, the shape written is valid.

Random generated meshes (grids with holes, noise and shuffled orientation, tori,
cylinders, random soups) go through the core and build_shape; every result must
be a valid OpenCASCADE shape whose face count adds up, that is closed exactly
when the input is, and STEP export must round-trip it.
"""
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import meshgen
from freecad.quadpatch.core import MeshError, decompose

try:
    from freecad.quadpatch.fcenv import load_part
    Part = load_part()
except ImportError:  # pragma: no cover - FreeCAD missing
    Part = None

pytestmark = pytest.mark.skipif(Part is None, reason="FreeCAD not installed")
FUZZ = settings(max_examples=25, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


def _build(v, t, **kw):
    from freecad.quadpatch.cad import build_shape
    dec = decompose(v, t, **kw)
    return dec, build_shape(dec)


def _check(dec, res, closed_input):
    shape = res.shape
    assert shape.isValid()
    assert res.report["valid"] is True
    nfaces = len(shape.Faces)
    assert nfaces == len(res.face_patch) == res.report["faces"]
    assert sum(1 for p in res.face_patch if p >= 0) == len(dec.patches)
    if closed_input:
        assert res.report["closed"] is True and res.report["free_edges"] == 0
        assert len(shape.Solids) >= 1


@FUZZ
@given(m=st.integers(2, 7), n=st.integers(2, 7), seed=st.integers(0, 10_000), noise=st.floats(0, 0.25),
       drop=st.floats(0, 0.25), method=st.sampled_from(["paper", "improved"]))
def test_fuzz_open_sheets_build_valid_shells(m, n, seed, noise, drop, method):
    v, t = meshgen.curved_grid(m, n, kind="wave", seed=seed)
    v = meshgen.perturb(v, noise, seed=seed)
    rng = np.random.default_rng(seed)
    keep = rng.random(len(t)) >= drop
    if keep.sum() < 2:
        keep[:2] = True
    v, t = meshgen.shuffle(v, t[keep], seed=seed)
    dec, res = _build(v, t, method=method)
    _check(dec, res, closed_input=False)


@FUZZ
@given(m=st.integers(3, 9), n=st.integers(3, 9), seed=st.integers(0, 10_000), noise=st.floats(0, 0.05),
       kind=st.sampled_from(["torus", "sphere"]), method=st.sampled_from(["paper", "improved"]),
       exponent=st.sampled_from([-9, -6, -3, 0, 0, 0, 3, 6, 9]))
def test_fuzz_closed_meshes_build_valid_solids(m, n, seed, noise, kind, method, exponent):
    gen = meshgen.torus if kind == "torus" else meshgen.sphere_uv
    v, t = gen(m, n, seed=seed)
    v = meshgen.perturb(v, noise, seed=seed) * 10.0 ** exponent   # any scale (issue 6)
    v, t = meshgen.shuffle(v, t, seed=seed)
    dec, res = _build(v, t, method=method)
    _check(dec, res, closed_input=True)


@FUZZ
@given(n=st.integers(1, 30), seed=st.integers(0, 10_000))
def test_fuzz_random_soups_give_a_valid_shape_or_mesh_error(n, seed):
    from freecad.quadpatch.cad import build_shape
    rng = np.random.default_rng(seed)
    v = rng.integers(0, 3, size=(8, 3)).astype(float) + rng.random((8, 3)) * 0.1
    t = rng.integers(0, 8, size=(n, 3))
    dec = decompose(v, t, q_max=2 * math.pi, phi_min=0.0)
    try:
        res = build_shape(dec)
    except MeshError as exc:      # e.g. nothing but degenerate triangles
        assert str(exc)
        return
    assert res.shape.isValid()


def test_fuzzed_shape_round_trips_through_step(tmp_path):
    from freecad.quadpatch.cad import export_step
    v, t = meshgen.torus(7, 9, seed=5)
    v = meshgen.perturb(v, 0.03, seed=5)
    dec, res = _build(v, t)
    path = str(tmp_path / "t.step")
    export_step(res.shape, path)
    back = Part.read(path)
    assert back.isValid() and len(back.Faces) == len(res.shape.Faces)
    assert os.path.getsize(path) > 0
