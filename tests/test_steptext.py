"""The numpy STEP writer (cad/steptext.py) against OpenCASCADE's own STEP translator.

Both files are read back by FreeCAD's STEP reader; everything a user measures
must agree: faces, shells, solids, validity, closedness, area, volume, and
every original vertex on the surface.  Our file's numbers are exact (repr), so
its vertices sit where the BRep's do.
"""
import numpy as np
import pytest

import cad_helpers as H
import meshgen

try:
    from freecad.quadpatch.fcenv import load_part
    Part = load_part()
    import FreeCAD
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch.cad import build_shape  # noqa: E402
from freecad.quadpatch.cad import breptext, steptext  # noqa: E402
from freecad.quadpatch.core import decompose  # noqa: E402


def _built(dec, monkeypatch):
    """(BuildResult, STEP text of ours) for a decomposition."""
    seen = {}
    text = breptext.BrepText.text

    def capture(self, root):
        seen["bt"], seen["root"] = self, root
        return text(self, root)

    monkeypatch.setattr(breptext.BrepText, "text", capture)
    res = build_shape(dec, check=False)
    marker = getattr(seen["bt"], "marker_curve", 0)
    return res, steptext.step_text(seen["bt"], seen["root"], name="test", marker_curve=marker)


def _torus_mesh():
    V, F = meshgen.torus(24, 36)
    return decompose(V, F)


MAKERS = {"cube": H.cube, "torus-patches": H.torus, "sheet": H.sheet, "two": H.two_components,
          "torus-mesh": _torus_mesh, "sphere": lambda: H.cube(sphere=True)}


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_our_step_reads_back_as_opencascade_s_own(tmp_path, monkeypatch, name):
    res, text = _built(MAKERS[name](), monkeypatch)
    ours, theirs = tmp_path / "ours.step", tmp_path / "occ.step"
    ours.write_text(text)
    res.shape.exportStep(str(theirs))
    a, b = Part.read(str(ours)), Part.read(str(theirs))
    assert a.isValid()
    assert (len(a.Faces), len(a.Shells), len(a.Solids)) == (len(b.Faces), len(b.Shells), len(b.Solids))
    assert [s.isClosed() for s in a.Shells] == [s.isClosed() for s in b.Shells]
    assert a.Area == pytest.approx(b.Area, rel=1e-6)
    if b.Solids:
        assert a.Volume == pytest.approx(b.Volume, rel=1e-6)
        assert a.Volume > 0


@pytest.mark.parametrize("maker", [lambda: H.cube(k=3, sphere=True), lambda: H.torus(halves=True), _torus_mesh],
                         ids=["sphere", "torus-halves", "torus-mesh"])
def test_every_original_vertex_is_on_the_read_back_surface(tmp_path, monkeypatch, maker):
    dec = maker()
    _, text = _built(dec, monkeypatch)
    path = tmp_path / "ours.step"
    path.write_text(text)
    shape = Part.read(str(path))
    diag = shape.BoundBox.DiagonalLength
    worst = max(shape.distToShape(Part.Vertex(FreeCAD.Vector(*map(float, p))))[0] for p in dec.vertices)
    assert worst <= 1e-9 * diag


def test_numbers_are_step_reals_that_read_back_exactly():
    for x in (0.0, 1.0, -2.5, 1e-300, 123456789.0, 0.1 + 0.2, -3e21, 5e-324):
        text = steptext._real(x)
        assert "." in text and "e" not in text
        assert float(text.replace("E", "e")) == x


def test_a_periodic_direction_becomes_the_same_non_periodic_surface():
    # the unclamped knot sequence continues the periodic one: spacing and period kept
    flat = steptext._unperiodic([0.0, 1.0, 2.0, 3.0, 4.0], [1, 1, 2, 1, 1], 3)
    assert np.all(np.diff(flat) >= 0)
    assert flat[3] == 0.0 and flat[-4] == 4.0
    assert len(flat) == 5 + 2 * 3 + 1      # poles (one period) + degree repeated + degree + 1
