"""Parameters through the API (issue 14, point 5): one exception for every bad value, numpy scalars welcome.

Every bad parameter -- an unknown name, a value of the wrong kind, NaN or
infinity, a bool where a number is due, out of range -- must raise MeshError
itself (a ValueError subclass, so ``pytest.raises(MeshError)`` would not tell
it from a bare ValueError, and a TypeError slipping through would be caught by
nobody who reads the documentation), with one sentence naming the parameter.
numpy scalars must give exactly what the same Python values give.
"""
import json
import math
from decimal import Decimal

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import meshgen
from freecad.quadpatch.core import MeshError, Params, decompose
from freecad.quadpatch.core.model import PARAM_NAMES, without_timings

REAL = ("q_max", "phi_min", "leftover_price", "phi_floor")
WHOLE = ("min_polygon_quads", "min_patch_quads")

NOT_NUMBERS = [math.nan, math.inf, -math.inf, np.float32("nan"), np.float64("inf"), True, False, np.bool_(True),
               "1.0", "", None, [1.0], (1.0,), {}, 1j, np.complex128(1), b"1", Decimal("1.5"),
               np.array([1.0, 2.0]), np.ones((30, 30)), object()]
OUT_OF_RANGE = {"q_max": [-1, -1e-300, np.float32(-0.5), 10 ** 400],   # no float holds 10**400 "phi_min": [-0.1, 7.0, np.float64(6.3)],
                "phi_floor": [-1, 2 * math.pi + 1e-9], "leftover_price": [0, 0.0, -1.0, np.float32(0)],
                "min_polygon_quads": [0, -3, 1.5, np.float64(2.5), np.int64(0)],
                "min_patch_quads": [0, 0.999, np.float32(1.5), np.uint8(0)]}
NOT_FLAGS = [1, 0, 1.0, np.int64(1), "yes", "False", "", None, [True], math.nan]
NOT_METHODS = ["magic", "", "Paper", " paper", None, 1, b"paper", ["paper"], np.array(["paper"]), True]

BAD = ([(name, value) for name in REAL + WHOLE for value in NOT_NUMBERS]
       + [(name, value) for name, values in OUT_OF_RANGE.items() for value in values]
       + [("periodic", value) for value in NOT_FLAGS] + [("method", value) for value in NOT_METHODS])


@pytest.fixture(scope="module")
def small():
    return meshgen.grid(2, 3)


def refused(call, name):
    """call() must raise MeshError itself, in one line naming ``name``."""
    with pytest.raises(Exception) as info:
        call()
    assert type(info.value) is MeshError, f"{type(info.value).__name__}: {info.value}"
    message = str(info.value)
    assert name in message and "\n" not in message, message
    return message


@pytest.mark.parametrize("how", ["keyword", "dict", "Params"])
@pytest.mark.parametrize("name, value", BAD, ids=[f"{n}={type(v).__name__}:{str(v)[:12]}" for n, v in BAD])
def test_every_bad_value_raises_mesh_error_naming_the_parameter(small, name, value, how):
    v, t = small
    if how == "keyword":
        refused(lambda: decompose(v, t, **{name: value}), name)
    elif how == "dict":
        refused(lambda: decompose(v, t, params={name: value}), name)
    else:
        refused(lambda: decompose(v, t, params=Params(**{name: value})), name)


@pytest.mark.parametrize("key", ["bogus", "qmax", "Q_max", "q_max ", "", "degree", 1, None, ("q_max",)])
def test_unknown_names_raise_mesh_error_naming_them(small, key):
    v, t = small
    message = refused(lambda: decompose(v, t, params={key: 1.0}), repr(key))
    assert "unknown parameter" in message and "q_max" in message
    if isinstance(key, str):
        refused(lambda: decompose(v, t, **{key: 1.0}), repr(key))
        refused(lambda: decompose(v, t, params=Params(), **{key: 1.0}), repr(key))


@pytest.mark.parametrize("params", [5, "q_max=1", [("q_max", 1.0)], Params])
def test_params_of_the_wrong_kind_raise_mesh_error(small, params):
    v, t = small
    refused(lambda: decompose(v, t, params=params), "params")


@settings(max_examples=200, deadline=None)
@given(name=st.sampled_from(REAL + WHOLE + ("periodic", "method")),
       value=st.one_of(st.none(), st.text(max_size=5), st.binary(max_size=3), st.complex_numbers(),
                       st.lists(st.floats(), max_size=2), st.dictionaries(st.text(max_size=2), st.integers()),
                       st.sampled_from([math.nan, math.inf, -math.inf])))
def test_no_bad_value_gets_through_as_another_exception(name, value):
    v, t = meshgen.grid(2, 2)
    if name == "method" and value in ("paper", "improved"):
        return
    refused(lambda: decompose(v, t, **{name: value}), name)


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(REAL), value=st.floats(-1e6, 1e6))
def test_finite_numbers_are_refused_only_for_their_range(name, value):
    v, t = meshgen.grid(2, 2)
    allowed = {"q_max": value >= 0, "leftover_price": value > 0}.get(name, 0 <= value <= 2 * math.pi)
    if allowed:
        assert decompose(v, t, **{name: np.float64(value)}).params.to_dict()[name] == value
    else:
        refused(lambda: decompose(v, t, **{name: value}), name)


GOOD = [  # (numpy, Python): exactly equal values
    ({"q_max": np.float32(1.5), "phi_min": np.float64(2.5), "leftover_price": np.float32(0.75),
      "phi_floor": np.float64(2.0), "min_patch_quads": np.int64(2), "periodic": np.bool_(False)},
     {"q_max": 1.5, "phi_min": 2.5, "leftover_price": 0.75, "phi_floor": 2.0, "min_patch_quads": 2,
      "periodic": False}),
    ({"method": np.str_("paper"), "min_polygon_quads": np.int32(3), "q_max": np.int64(2), "periodic": np.bool_(True)},
     {"method": "paper", "min_polygon_quads": 3, "q_max": 2.0, "periodic": True}),
    ({"min_polygon_quads": 3.0, "min_patch_quads": np.float64(1.0), "q_max": 1, "method": "paper"},
     {"min_polygon_quads": 3, "min_patch_quads": 1, "q_max": 1.0, "method": "paper"}),
]


def report(dec):
    return json.dumps(without_timings(dec.to_dict()))


@pytest.mark.parametrize("numpy_values, python_values", GOOD)
def test_numpy_scalars_give_the_same_report_byte_for_byte(numpy_values, python_values):
    v, t = meshgen.fandisk()
    with_numpy = decompose(v, t, **numpy_values)
    plain = decompose(v, t, **python_values)
    assert report(with_numpy) == report(plain)
    assert with_numpy.params == plain.params
    assert decompose(v, t, params=numpy_values).params == plain.params
    kinds = {name: type(value) for name, value in with_numpy.params.to_dict().items()}
    assert kinds == {**dict.fromkeys(REAL, float), **dict.fromkeys(WHOLE, int), "periodic": bool, "method": str}


def test_validated_returns_plain_python_values():
    p = Params(q_max=np.float32(1.25), min_patch_quads=np.uint16(4), periodic=np.bool_(False)).validated()
    assert p == Params(q_max=1.25, min_patch_quads=4, periodic=False)
    assert [type(getattr(p, name)) for name in PARAM_NAMES] == \
        [type(getattr(Params(), name)) for name in PARAM_NAMES]
    assert Params().validated() == Params()


# --- the CAD layer and the document feature ---------------------------------------------------

from freecad.quadpatch import fcenv  # noqa: E402

try:
    fcenv.load_freecad()
    HAVE_FREECAD = True
except fcenv.FreeCADNotFound:
    HAVE_FREECAD = False
needs_freecad = pytest.mark.skipif(not HAVE_FREECAD, reason="FreeCAD is not installed")

BAD_DEGREES = [2, 0, -1, 4, "3", None, math.nan, math.inf, [3], 2.5]
# Flags and arrays: once refused with another exception (RuntimeError, a bare
# ValueError) or taken as another degree (np.array([3])).
BAD_DEGREE_LOOKALIKES = [True, np.bool_(True), np.array([1, 3]), np.array([3])]


@needs_freecad
@pytest.mark.parametrize("degree", BAD_DEGREES + BAD_DEGREE_LOOKALIKES)
def test_build_shape_refuses_a_bad_degree_with_mesh_error(small, degree):
    from freecad.quadpatch.cad import build_shape
    dec = decompose(*small)
    refused(lambda: build_shape(dec, degree=degree), "degree")


@needs_freecad
@pytest.mark.parametrize("degree", [1, 3, np.int64(3), np.int32(1)])
def test_build_shape_takes_numpy_degrees(small, degree):
    from freecad.quadpatch.cad import build_shape
    result = build_shape(decompose(*small), degree=degree)
    assert result.report["faces"] == 1 and result.report["valid"]


@pytest.fixture
def doc():
    import FreeCAD
    d = FreeCAD.newDocument("QuadPatchParams")
    yield d
    FreeCAD.closeDocument(d.Name)


def add_mesh(doc, name="Grid"):
    import Mesh
    v, t = meshgen.curved_grid(6, 4, seed=1)
    obj = doc.addObject("Mesh::Feature", name)
    obj.Mesh = Mesh.Mesh([[tuple(v[k]) for k in tri] for tri in t.tolist()])
    return obj


KEYWORD_BAD = ([(key, value) for key in ("q_max", "phi_min", "leftover_price", "phi_floor", "Qmax", "LeftoverPrice")
                for value in ("1.0", None, True, math.nan, [1.0], 1j, np.array([1.0, 2.0]))]
               + [(key, value) for key in ("min_polygon_quads", "min_patch_quads", "degree", "MinPatchQuads",
                                           "Degree") for value in (1.5, "3", None, True, math.inf, [3])]
               + [(key, value) for key in ("periodic", "keep_triangles", "Periodic")
                  for value in (1, "False", None, 0.0)]
               + [(key, value) for key in ("method", "Method") for value in (1, None, "fast", ["paper"], b"paper")]
               + [("qmax", 1.0), ("Q_max", 1.0), ("bogus", None)])


@needs_freecad
@pytest.mark.parametrize("key, value", KEYWORD_BAD, ids=[f"{k}={type(v).__name__}" for k, v in KEYWORD_BAD])
def test_make_patches_refuses_bad_keywords_and_leaves_the_document_alone(doc, key, value):
    from freecad.quadpatch import feature, make_patches
    mesh = add_mesh(doc)
    names = [o.Name for o in doc.Objects]
    with pytest.raises(Exception) as info:
        make_patches(mesh, **{key: value})
    assert type(info.value) is feature.QuadPatchError, f"{type(info.value).__name__}: {info.value}"
    assert key in str(info.value) and "\n" not in str(info.value)
    assert [o.Name for o in doc.Objects] == names


@needs_freecad
@pytest.mark.parametrize("key, value", [("leftover_price", 0.0), ("q_max", -1.0), ("min_patch_quads", 0),
                                        ("phi_min", 7.0), ("phi_floor", -0.5), ("Qmax", 361.0), ("degree", 2)])
def test_make_patches_refuses_values_out_of_range_in_one_sentence(doc, key, value):
    from freecad.quadpatch import feature, make_patches
    with pytest.raises(feature.QuadPatchError, match=key) as info:
        make_patches(add_mesh(doc), **{key: value})
    assert "\n" not in str(info.value)


@needs_freecad
def test_make_patches_takes_numpy_scalars_as_python_values(doc):
    from freecad.quadpatch import feature, make_patches
    with_numpy = make_patches(add_mesh(doc, "A"), q_max=np.float32(1.5), phi_min=np.float64(2.5),
                              min_patch_quads=np.int64(1), min_polygon_quads=np.int32(2),
                              leftover_price=np.float32(0.5), periodic=np.bool_(False), degree=np.int64(1),
                              keep_triangles=np.bool_(True), method=np.str_("paper"))
    plain = make_patches(add_mesh(doc, "B"), q_max=1.5, phi_min=2.5, min_patch_quads=1, min_polygon_quads=2,
                         leftover_price=0.5, periodic=False, degree=1, keep_triangles=True, method="paper")
    assert feature.parameters(with_numpy) == feature.parameters(plain)
    assert with_numpy.Status == plain.Status == "OK"
    assert (with_numpy.Patches, with_numpy.Faces) == (plain.Patches, plain.Faces)
