"""Non-manifold meshes (issue 14, point 6): the STEP file reads back as the report says.

A shell holding an edge of three or more faces is valid in memory, but
OpenCASCADE's STEP reader splits it into manifold shells of its own choosing
(three sheets on one line came back as 3 shells against the report's 1, a fin
on fandisk as one shell of 10 of its 253 faces).  The shells are now split at
such edges before they are written (cad.topology._split_nonmanifold); these
tests convert generated non-manifold meshes and read the STEP file back.
"""
import math
import os

import numpy as np
import pytest

import cad_helpers as H
import meshgen

try:
    from freecad.quadpatch.fcenv import load_part
    Part = load_part()
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch.cad import build_shape  # noqa: E402
from freecad.quadpatch.cad import topology  # noqa: E402
from freecad.quadpatch.cad.convert import run_convert  # noqa: E402
from freecad.quadpatch.core import decompose  # noqa: E402

HOSTILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "hostile")


# --------------------------------------------------------------------------- meshes

def _weld(parts):
    """Concatenate (V, T) parts and merge vertices at the same position (how the pieces get to share edges)."""
    V = np.concatenate([v for v, _ in parts])
    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    T = np.concatenate([t + o for (_, t), o in zip(parts, offsets)])
    uniq, inv = np.unique(np.round(V, 9), axis=0, return_inverse=True)
    return uniq.astype(float), inv.ravel()[T]


def _sheet(origin, du, dv, k, l):
    """k x l quads at origin + (i/k) du + (j/l) dv, triangles wound along du x dv."""
    i, j = np.meshgrid(np.arange(k + 1), np.arange(l + 1), indexing="ij")
    V = (np.asarray(origin, float) + (i[..., None] / k) * np.asarray(du, float)
         + (j[..., None] / l) * np.asarray(dv, float))
    return V.reshape(-1, 3), H._cells_to_triangles(np.arange((k + 1) * (l + 1)).reshape(k + 1, l + 1).T)


def _box(lo, hi, k=4, skip=()):
    """The sides of an axis-parallel box, wound outwards (those named in skip left out)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    ex, ey, ez = np.diag(hi - lo)
    sides = {"-z": (lo, ey, ex), "+z": (lo + ez, ex, ey), "-y": (lo, ex, ez),
             "+y": (lo + ey, ez, ex), "-x": (lo, ez, ey), "+x": (lo + ex, ey, ez)}
    return [_sheet(o, a, b, k, k) for name, (o, a, b) in sides.items() if name not in skip]


def _ring_fin(V, ring, centre_of, width=0.6, steps=2):
    """An annulus standing out from a closed ring of mesh vertices, away from centre_of(point)."""
    P = V[ring]
    out = P - np.array([centre_of(p) for p in P])
    out /= np.linalg.norm(out, axis=1)[:, None]
    W = np.concatenate([P + (s * width / steps) * out for s in range(steps + 1)])
    n = len(ring)
    return W, H._cells_to_triangles((np.arange(steps + 1)[:, None] * n + (np.arange(n + 1) % n)[None, :]).T)


def boxes_sharing_an_edge():
    return _weld(_box((0, 0, 0), (1, 1, 1)) + _box((1, 1, 0), (2, 2, 1)))


def boxes_sharing_a_wall():
    """Two boxes with their common wall once: the wall's rim edges are on three sides each."""
    return _weld(_box((0, 0, 0), (1, 1, 1)) + _box((1, 0, 0), (2, 1, 1), skip=("-x",)))


def fin_on_a_box():
    return _weld(_box((0, 0, 0), (1, 1, 1)) + [_sheet((0, 0.5, 1), (1, 0, 0), (0, 0, 0.75), 4, 3)])


def three_sheets_on_one_line():
    return _weld([_sheet((0, 0, 0), (0, 0, 1), (math.cos(a), math.sin(a), 0), 4, 3)
                  for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)])


def torus_with_fins(m=24, n=12):
    """A closed torus with fins around the tube at three meridians (one on the patch seam)."""
    V, T = meshgen.torus(m, n, diagonals="random", seed=3)
    parts = [(V, T)]
    for j in (0, 3, 9):
        u = 2 * math.pi * j / m
        parts.append(_ring_fin(V, np.arange(n) * m + j, lambda p, u=u: (3 * math.cos(u), 3 * math.sin(u), 0)))
    return _weld(parts)


def cube_block():
    """2 x 2 cubes with their inner walls: the walls meet on the middle line, four at a time."""
    parts = []
    for x in (0, 1):
        for y in (0, 1):
            parts += _box((x, y, 0), (x + 1, y + 1, 1), k=3, skip=(("-x",) if x else ()) + (("-y",) if y else ()))
    return _weld(parts)


def _hostile(name):
    return lambda: meshgen.read_obj(os.path.join(HOSTILE, name))


# name -> (mesh, shells, solids): what the split makes of it
CASES = {
    "boxes-sharing-an-edge": (boxes_sharing_an_edge, 2, 2),
    "boxes-sharing-a-wall": (boxes_sharing_a_wall, 2, 1),         # the outer body and the wall
    "fin-on-a-box": (fin_on_a_box, 2, 1),
    "three-sheets-on-one-line": (three_sheets_on_one_line, 3, 0),
    "torus-with-fins": (torus_with_fins, 4, 1),
    "cube-block": (cube_block, 3, 1),                               # the outside and two crossing walls
    "three-triangles-on-one-edge": (_hostile("three-triangles-on-one-edge.obj"), 2, 0),
    "two-tetrahedra-on-one-edge": (_hostile("nonmanifold-two-tetrahedra-on-one-edge.obj"), 2, 2),
    "bow-tie": (_hostile("bow-tie.obj"), 2, 0),                    # non-manifold at a vertex only
}


# --------------------------------------------------------------------------- helpers

def _read_back(path):
    s = Part.Shape()
    s.read(str(path))
    return s


def _summary(shape):
    shells = shape.Shells
    return {"shells": len(shells), "solids": len(shape.Solids), "faces": len(shape.Faces),
            "valid": bool(shape.isValid()), "closed": bool(shells) and all(x.isClosed() for x in shells)}


def _most_faces_on_an_edge(shell):
    uses = {}
    for fi, f in enumerate(shell.Faces):
        for e in f.Edges:
            uses.setdefault(e.hashCode(), set()).add(fi)
    return max((len(u) for u in uses.values()), default=0)


def _convert(tmp_path, V, T):
    obj, step = tmp_path / "mesh.obj", tmp_path / "out.step"
    meshgen.write_obj(obj, V, T)
    return run_convert(str(obj), str(step)), step


# --------------------------------------------------------------------------- tests

@pytest.mark.parametrize("name", sorted(CASES))
def test_the_step_file_reads_back_as_the_report_says(tmp_path, name):
    """Without the split every case but the bow-tie read back as more shells than reported (and closed ones
    where the report said open)."""
    make, shells, solids = CASES[name]
    report, step = _convert(tmp_path, *make())
    back = _read_back(step)
    assert _summary(back) == {k: report[k] for k in ("shells", "solids", "faces", "valid", "closed")}
    assert report["valid"] is True
    assert (report["shells"], report["solids"]) == (shells, solids)
    for shell in back.Shells:          # every shell manifold: no edge of three or more of its faces
        assert _most_faces_on_an_edge(shell) <= 2


@pytest.mark.parametrize("seed", range(9))
def test_random_non_manifold_additions_read_back_as_reported(tmp_path, seed):
    """Closed meshes with random extra triangles on their vertices and edges (fins, folds, doubled sides)."""
    rng = np.random.default_rng(seed)
    if seed % 2:
        V, T = _weld(_box((0, 0, 0), (1, 1, 1), k=2))
        T = np.concatenate([T, rng.integers(0, len(V), size=(int(rng.integers(2, 8)), 3))])
    else:
        V, T = meshgen.torus(8, 6, seed=seed)
        E = T[rng.integers(0, len(T), 6)][:, :2]
        V = np.concatenate([V, V[E[:, 0]] * 1.3])
        T = np.concatenate([T, np.c_[E, len(V) - 6 + np.arange(6)]])
    report, step = _convert(tmp_path, V, T)
    assert report["nonmanifold_edges"] >= 1
    assert _summary(_read_back(step)) == {k: report[k] for k in ("shells", "solids", "faces", "valid", "closed")}


def test_the_report_says_where_and_how_the_mesh_was_split():
    V, T = boxes_sharing_an_edge()
    r = build_shape(decompose(V, T)).report
    assert r["nonmanifold_edges"] == 1 and r["nonmanifold_mesh_edges"] == 4      # one segment of 4 mesh edges
    assert r["closed"] and r["solids"] == 2 and r["free_edges"] == 0
    assert r["volume"] == pytest.approx(2.0, rel=1e-9)
    assert r["warnings"] == ["the mesh has 4 edges shared by more than two faces (non-manifold); written as 2 "
                             "separate shells, split along them"]


def test_a_fin_leaves_the_body_a_solid_and_is_a_sheet_of_its_own():
    V, T = fin_on_a_box()
    res = build_shape(decompose(V, T))
    (solid,) = res.shape.Solids
    assert solid.isClosed() and res.report["volume"] == pytest.approx(1.0, rel=1e-9)
    sheets = [s for s in res.shape.Shells if not s.isClosed()]
    assert len(sheets) == 1 and sheets[0].Area == pytest.approx(0.75, rel=1e-6)
    # the fin's foot is a free edge of the sheet, on the same curve as the box's edge there
    assert res.report["free_edges"] == len(sheets[0].getFreeEdges().Edges)


@pytest.mark.parametrize("angles, pairs", [
    ((0, 120, 240), []),                       # three sheets: no face continues another
    ((0, 90, 180, 270), [(0, 2), (1, 3)]),     # two crossing walls
    ((0, 165, 260), [(0, 1)]),                 # a surface bending past a fin
    ((0, 170, 181), []),                       # two continuations, neither clearly the flatter
])
def test_flattest_pairs(angles, pairs):
    dirs = np.array([(math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0) for a in angles])
    assert topology._flattest_pairs(dirs) == pairs


@pytest.mark.parametrize("mesh", ["fandisk", "torus"])
def test_manifold_meshes_are_written_as_before(mesh, monkeypatch):
    """A manifold mesh has nothing to split: the same BRep text with the split switched off, no warning."""
    V, T = meshgen.fandisk() if mesh == "fandisk" else meshgen.torus(24, 12)
    dec = decompose(V, T)
    text = topology.assemble(dec).text
    monkeypatch.setattr(topology, "_split_nonmanifold", lambda *a: {})
    assert topology.assemble(dec).text == text
    monkeypatch.undo()
    r = build_shape(dec).report
    assert r["nonmanifold_edges"] == 0 and r["warnings"] == [] and r["shells"] == r["solids"] == 1
