"""The zebra picture (convert --zebra): grey, lit, with reflected stripes, beside the per-patch picture."""
import os

import numpy as np
import pytest

import meshgen
from test_cad_export import _read_png

try:
    from freecad.quadpatch.fcenv import load_part
    load_part()
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch import cli  # noqa: E402
from freecad.quadpatch.cad.render import render_png  # noqa: E402


def _torus(tmp_path):
    path = tmp_path / "torus.obj"
    meshgen.write_obj(str(path), *meshgen.torus(24, 36))
    return path


def test_zebra_is_grey_with_both_stripes_and_leaves_the_patch_picture_alone(tmp_path):
    mesh = _torus(tmp_path)
    assert cli.main(["convert", str(mesh), "-o", str(tmp_path / "a.step"), "--png", str(tmp_path / "a.png"),
                     "--zebra", str(tmp_path / "z.png")]) == 0
    assert cli.main(["convert", str(mesh), "-o", str(tmp_path / "b.step"), "--png", str(tmp_path / "b.png")]) == 0
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    z = _read_png(tmp_path / "z.png").astype(int)
    drawn = np.any(z != 255, axis=2)
    assert drawn.mean() > 0.1
    pixels = z[drawn]
    assert np.all(np.ptp(pixels, axis=1) <= 1)          # grey: r = g = b
    grey = pixels[:, 0]
    assert (grey > 150).mean() > 0.1 and (grey < 60).mean() > 0.1      # light and dark stripes
    patches = _read_png(tmp_path / "a.png").astype(int)[drawn]
    assert np.mean(np.ptp(patches, axis=1) > 10) > 0.5  # while the patch picture is in colour


def test_an_unknown_style_is_refused(tmp_path):
    with pytest.raises(ValueError, match="style must be one of"):
        render_png(None, [], str(tmp_path / "x.png"), style="stripes")
    assert not os.listdir(tmp_path)
