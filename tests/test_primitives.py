"""The primitive segmentation (core/primitives) on exact samples of analytic surfaces and on noise."""
import numpy as np
import pytest

from freecad.quadpatch.core.primitives import segment, tolerance
from freecad.quadpatch.core.primitives.fitting import fit_cone, fit_cylinder, fit_sphere, fit_torus
from freecad.quadpatch.core.primitives.surfaces import Primitive

import meshgen


def _kinds(seg):
    return sorted(p.kind for p in seg.primitives)


def test_tolerance_is_relative_to_the_largest_coordinate():
    V = np.array([[0.0, 0, 0], [1000.0, 0, 0], [0, 1, 0]])
    assert tolerance(V) == pytest.approx(1e-3)
    # a float32 coordinate is within 2**-24 of its magnitude: well inside
    assert np.abs(V.astype(np.float32).astype(np.float64) - V).max() < tolerance(V) / 10


@pytest.mark.parametrize("fit,prim", [
    (fit_cylinder, Primitive("cylinder", np.array([1.0, 2, 3]), np.array([0.6, 0.8, 0]), radius=2.5)),
    (fit_sphere, Primitive("sphere", np.array([1.0, -2, 3]), np.array([0.0, 0, 1]), radius=4.0)),
    (fit_cone, Primitive("cone", np.array([1.0, 2, 3]), np.array([0.0, 0.6, 0.8]), half_angle=0.4)),
    (fit_torus, Primitive("torus", np.array([-1.0, 2, 0.5]), np.array([0.0, 0.6, 0.8]), radius=5.0, minor=1.5)),
])
def test_fits_recover_parameters_from_exact_samples(fit, prim):
    rng = np.random.default_rng(1)
    P = rng.normal(size=(80, 3)) * 3 + prim.origin
    for _ in range(30):                      # project onto the surface (distance along the normal)
        P = P - prim.distance(P)[:, None] * prim.normal(P)
    if prim.kind == "cone":
        P = P[(P - prim.origin) @ prim.axis > 0.5]
    N = prim.normal(P)
    got = fit(P, N, P)
    assert got is not None and got.kind == prim.kind
    assert np.abs(got.distance(P)).max() < 1e-9
    assert abs(abs(got.axis @ prim.axis) - 1) < 1e-9 or prim.kind == "sphere"
    assert got.radius == pytest.approx(prim.radius, abs=1e-9)
    assert got.minor == pytest.approx(prim.minor, abs=1e-9)
    assert got.half_angle == pytest.approx(prim.half_angle, abs=1e-9)


def test_an_exact_torus_mesh_is_one_torus():
    V, T = meshgen.torus(32, 16, R=3.0, r=1.0)[:2]
    seg = segment(V, T)
    assert _kinds(seg) == ["torus"] and (seg.region == 0).all()
    p = seg.primitives[0]
    assert p.radius == pytest.approx(3.0, abs=1e-9) and p.minor == pytest.approx(1.0, abs=1e-9)


def test_an_exact_open_tube_is_one_cylinder():
    V, T = meshgen.cylinder(24, 8, radius=2.0, length=5.0)[:2]
    seg = segment(V, T)
    assert _kinds(seg) == ["cylinder"] and (seg.region == 0).all()
    assert seg.primitives[0].radius == pytest.approx(2.0, abs=1e-9)
    assert seg.max_distance[0] <= seg.tol


def test_a_flat_grid_is_one_plane():
    V, T = meshgen.grid(6, 7, height=None)[:2]
    seg = segment(V, T)
    assert _kinds(seg) == ["plane"] and (seg.region == 0).all()


def test_noise_hides_every_surface():
    V, T = meshgen.torus(32, 16, R=3.0, r=1.0)[:2]
    Vn = meshgen.perturb(V, 1e-3, seed=3)
    seg = segment(Vn, T)
    assert seg.count == 0 and (seg.region == -1).all()


def test_deterministic_and_input_untouched():
    V, T = meshgen.cylinder(24, 8, radius=2.0, length=5.0)[:2]
    V0, T0 = V.copy(), T.copy()
    a, b = segment(V, T), segment(V, T)
    assert np.array_equal(a.region, b.region)
    assert np.array_equal(a.origins, b.origins) and np.array_equal(a.radii, b.radii)
    assert np.array_equal(V, V0) and np.array_equal(T, T0)


# ---- tolerance from the file's rounding ---------------------------------------------------------------
def test_tolerance_follows_printed_digits():
    from freecad.quadpatch.core.primitives import coordinate_rounding
    rng = np.random.default_rng(2)
    V = rng.uniform(-20, 20, size=(300, 3))
    assert coordinate_rounding(V) == 0.0                      # full doubles: nothing to widen
    assert coordinate_rounding(V.astype(np.float32)) == 0.0   # float32: the relative floor covers it
    printed = np.round(V, 3)                                  # "%.3f": off by up to 5e-4
    assert coordinate_rounding(printed) == pytest.approx(5e-4)
    assert tolerance(printed) >= 4 * 5e-4 > np.abs(printed - V).max()


# ---- planes out of slivers ----------------------------------------------------------------------------
def _fan(n=40, radius=50.0, z=0.0):
    """A disc fanned from one rim vertex into n long thin triangles, in float32 coordinates."""
    t = np.linspace(0, 2 * np.pi, n + 2)[:-1]
    rim = np.column_stack([radius * np.cos(t), radius * np.sin(t), np.full_like(t, z)])
    T = np.array([[0, i, i + 1] for i in range(1, len(rim) - 1)])
    return rim, T


def test_float32_sliver_fan_is_one_plane():
    rim, T = _fan()
    tilt = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    V = (rim @ tilt.T + [1000.0, -20.0, 7.0]).astype(np.float32).astype(np.float64)
    seg = segment(V, T)
    assert _kinds(seg) == ["plane"] and (seg.region == 0).all()
    assert abs(seg.primitives[0].axis @ (tilt @ [0, 0, 1.0])) == pytest.approx(1.0, abs=1e-7)


def test_planar_strips_of_a_freeform_extrusion_are_not_planes():
    # an extruded profile y = x^2 / 4 tessellated along its generators: every strip is exactly planar,
    # neighbouring strips meet at a few degrees -- facets of one smooth surface, not faces
    x = np.linspace(-2, 2, 41)
    prof = np.column_stack([x, x * x / 4])
    V = np.array([[px, py, z] for z in (0.0, 1.0, 2.0, 3.0) for px, py in prof])
    n = len(prof)
    T = []
    for k in range(3):
        for i in range(n - 1):
            a, b, c, d = k * n + i, k * n + i + 1, (k + 1) * n + i, (k + 1) * n + i + 1
            T += [[a, b, d], [a, d, c]]
    seg = segment(V, np.array(T))
    assert seg.count == 0


# ---- scans --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["stanford-bunny", "spot", "cow"])
def test_scans_and_organic_meshes_have_no_regions(name):
    import os
    path = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "meshes", f"{name}.obj")
    if not os.path.exists(path):
        pytest.skip("shared meshes are not beside the tree")
    V, T = meshgen.read_obj(path)[:2]
    seg = segment(V, T)
    assert seg.count == 0 and (seg.region == -1).all()
