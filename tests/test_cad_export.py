"""STEP / IGES round trips, the PNG picture, and run_convert end to end."""
import json
import os
import zlib

import numpy as np
import pytest

import cad_helpers as H
import meshgen

try:
    from freecad.quadpatch.fcenv import load_part
    Part = load_part()
except ImportError:  # pragma: no cover - FreeCAD missing
    pytest.skip("FreeCAD is not available", allow_module_level=True)

from freecad.quadpatch.cad import build_shape, export_iges, export_step, render_png  # noqa: E402
from freecad.quadpatch.cad.convert import run_convert  # noqa: E402
from freecad.quadpatch.core.model import MeshError  # noqa: E402


def _read_png(path):
    """RGB pixels of a PNG written by render_png (8-bit RGB, filter 0 rows)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w, h = 8, b"", None, None
    while pos < len(data):
        n = int.from_bytes(data[pos:pos + 4], "big")
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h = int.from_bytes(body[:4], "big"), int.from_bytes(body[4:8], "big")
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 3 * w)
    assert np.all(raw[:, 0] == 0)
    return raw[:, 1:].reshape(h, w, 3)


@pytest.mark.parametrize("maker", [H.cube, H.torus, H.sheet, H.two_components], ids=["cube", "torus", "sheet", "two"])
def test_step_round_trip_keeps_a_valid_shape_with_the_same_faces(tmp_path, maker):
    res = build_shape(maker())
    path = tmp_path / "out.step"
    assert export_step(res.shape, str(path)) == str(path)
    back = Part.read(str(path))
    assert back.isValid()
    assert len(back.Faces) == len(res.shape.Faces)
    assert len(back.Solids) == len(res.shape.Solids)
    if res.shape.Solids:
        assert back.isClosed() or all(s.isClosed() for s in back.Solids)
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".quadpatch-")]


def test_iges_round_trip_keeps_the_faces(tmp_path):
    res = build_shape(H.cube())
    path = tmp_path / "out.igs"
    export_iges(res.shape, str(path))
    back = Part.read(str(path))
    assert len(back.Faces) == len(res.shape.Faces)
    assert back.isValid()


def test_export_into_a_missing_folder_fails_without_leaving_files(tmp_path):
    res = build_shape(H.cube())
    with pytest.raises(FileNotFoundError):
        export_step(res.shape, str(tmp_path / "nope" / "out.step"))
    assert os.listdir(tmp_path) == []


def test_png_is_a_real_picture_with_coloured_patches_and_grey_triangles(tmp_path):
    # The scheme of freecad.quadpatch.colours: patches from a saturated palette (no green, FreeCAD's
    # selection colour), leftover triangles light grey.
    dec = H.sheet()
    res = build_shape(dec)
    path = tmp_path / "pic.png"
    render_png(res.shape, res.face_patch, str(path), size=(320, 240))
    img = _read_png(path).astype(int)
    assert img.shape == (240, 320, 3)
    ink = np.any(img < 250, axis=2)
    assert 0.15 < ink.mean() < 0.95                      # the object fills a good part of the view
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    spread = img.max(axis=2) - img.min(axis=2)
    assert np.count_nonzero(ink & (spread > 60)) > 500                 # coloured patches
    assert np.count_nonzero(ink & (spread < 12) & (img.min(axis=2) > 100)) > 100   # grey leftover triangles
    assert np.count_nonzero(ink & (g > r + 40) & (g > b + 40)) == 0     # nothing in selection green
    shades = {tuple(c) for c in img[ink & (spread > 60)].tolist()}
    assert len(shades) > 20                               # shaded, several patch colours
    with pytest.raises(ValueError):
        render_png(res.shape, res.face_patch[:-1], str(tmp_path / "bad.png"))


def _write_torus_obj(path):
    V, T = meshgen.torus(96, 48)
    meshgen.write_obj(str(path), V, T)


def test_run_convert_writes_every_output_and_an_honest_report(tmp_path):
    mesh = tmp_path / "torus.obj"
    _write_torus_obj(mesh)
    out = {k: str(tmp_path / f"t.{k}") for k in ("step", "igs", "json", "png")}
    stages = []
    rep = run_convert(str(mesh), out["step"], iges_path=out["igs"], json_path=out["json"], png_path=out["png"],
                      progress=lambda s, f: stages.append((s, f)))
    for p in out.values():
        assert os.path.getsize(p) > 0
    on_disk = json.load(open(out["json"]))
    assert on_disk["faces"] == rep["faces"] and on_disk["closed"] is True and on_disk["valid"] is True
    assert rep["solids"] == 1 and rep["free_edges"] == 0
    assert rep["volume_error"] < 0.005
    assert rep["step_bytes"] == os.path.getsize(out["step"])
    assert {"read", "step", "iges", "png"} <= {s for s, _ in stages}
    assert all(0.0 <= f <= 1.0 for _, f in stages)
    back = Part.read(out["step"])
    assert back.isValid() and len(back.Faces) == rep["faces"]


def test_run_convert_json_is_byte_identical_across_runs_unless_timings_are_asked(tmp_path):
    mesh = tmp_path / "torus.obj"
    _write_torus_obj(mesh)
    step = str(tmp_path / "t.step")
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    rep = run_convert(str(mesh), step, json_path=str(a))
    run_convert(str(mesh), step, json_path=str(b))
    assert a.read_bytes() == b.read_bytes()
    assert "seconds" in rep and "seconds" not in json.loads(a.read_text())
    run_convert(str(mesh), step, json_path=str(b), timings=True)
    assert json.loads(b.read_text())["seconds"]["step"] > 0


def test_run_convert_bad_mesh_raises_and_leaves_nothing(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("this is not a mesh\n")
    step = tmp_path / "out.step"
    with pytest.raises(MeshError):
        run_convert(str(bad), str(step), json_path=str(tmp_path / "r.json"))
    assert sorted(os.listdir(tmp_path)) == ["bad.obj"]
    with pytest.raises(MeshError):
        run_convert(str(bad), str(tmp_path / "missing" / "out.step"))


def _refuse_memory(monkeypatch, free):
    """Pretend the machine has only ``free`` bytes available (check_memory looks the function up at call time)."""
    from freecad.quadpatch.core import pipeline
    monkeypatch.setattr(pipeline, "available_memory", lambda: free)


def test_run_convert_refuses_a_mesh_too_big_for_memory_before_any_work(tmp_path, monkeypatch):
    from freecad.quadpatch.cad.build import CAD_BYTES_PER_TRIANGLE
    from freecad.quadpatch.core import pipeline
    mesh = tmp_path / "torus.obj"
    V, T = meshgen.torus(20, 16, seed=1)
    meshgen.write_obj(str(mesh), V, T)
    # Enough for the core (1600 B/triangle) but not for the CAD layer: the
    # CAD check must be the one that refuses, and before decompose runs.
    free = int(len(T) * (pipeline.BYTES_PER_TRIANGLE + CAD_BYTES_PER_TRIANGLE) / 2 / 0.8)
    _refuse_memory(monkeypatch, free)
    pipeline.check_memory(len(T))       # the core alone would go ahead
    stages = []
    with pytest.raises(MeshError, match="memory") as err:
        run_convert(str(mesh), str(tmp_path / "out.step"), iges_path=str(tmp_path / "out.igs"),
                    json_path=str(tmp_path / "r.json"), png_path=str(tmp_path / "p.png"),
                    progress=lambda s, f: stages.append(s))
    message = str(err.value)
    assert "converting it to CAD surfaces" in message and f"{len(T):,} triangles" in message
    assert "\n" not in message
    assert not any(s.startswith("decompose") for s in stages), "refused after the decomposition"
    assert sorted(os.listdir(tmp_path)) == ["torus.obj"]


def test_run_convert_checks_memory_once_before_the_work(tmp_path, monkeypatch):
    """Checked again after decomposing, the decomposition's own memory would count against the mesh."""
    from freecad.quadpatch.cad.build import CAD_BYTES_PER_TRIANGLE
    from freecad.quadpatch.core import pipeline
    mesh = tmp_path / "torus.obj"
    _write_torus_obj(mesh)
    ntri = len(meshgen.read_obj(str(mesh))[1])
    calls = []

    def free():   # plenty at the start, then (the decomposition holding memory) too little for another CAD check
        calls.append(1)
        return int(ntri * CAD_BYTES_PER_TRIANGLE / 0.8) + 1 if len(calls) == 1 else int(ntri * 2400 / 0.8)
    monkeypatch.setattr(pipeline, "available_memory", free)
    rep = run_convert(str(mesh), str(tmp_path / "t.step"))
    assert rep["valid"] is True and len(calls) == 2   # the CAD check, then the core's own


def test_build_shape_checks_memory_too(monkeypatch):
    dec = H.sheet()
    _refuse_memory(monkeypatch, 1000)
    with pytest.raises(MeshError, match="converting it to CAD surfaces needs about .* of memory"):
        build_shape(dec)
    _refuse_memory(monkeypatch, None)    # MemAvailable unknown: no check
    assert build_shape(dec).report["faces"] > 0


def test_outputs_get_the_usual_file_mode(tmp_path):
    old = os.umask(0o027)
    try:
        mesh = tmp_path / "torus.obj"
        meshgen.write_obj(str(mesh), *meshgen.torus(20, 16, seed=1))
        out = {k: str(tmp_path / f"t.{k}") for k in ("step", "igs", "json", "png")}
        run_convert(str(mesh), out["step"], iges_path=out["igs"], json_path=out["json"], png_path=out["png"])
    finally:
        os.umask(old)
    for p in out.values():
        assert os.stat(p).st_mode & 0o777 == 0o640, p     # 0666 & ~umask, not mkstemp's 0600
    assert sorted(os.listdir(tmp_path)) == sorted(["torus.obj"] + [os.path.basename(p) for p in out.values()])


def test_a_part_too_small_for_step_converts_with_a_warning(tmp_path):
    """A valid shape at any scale, but STEP readers work to about 1e-7: the report (and the CLI) says so."""
    import meshgen
    v, t = meshgen.torus(8, 10, seed=4)
    tiny, normal = tmp_path / "tiny.obj", tmp_path / "normal.obj"
    meshgen.write_obj(str(tiny), v * 1e-7, t)
    meshgen.write_obj(str(normal), v, t)
    rep = run_convert(str(tiny), str(tmp_path / "tiny.step"))
    assert rep["valid"] is True and len(rep["warnings"]) == 1 and "scale the mesh up" in rep["warnings"][0]
    assert run_convert(str(normal), str(tmp_path / "normal.step"))["warnings"] == []
