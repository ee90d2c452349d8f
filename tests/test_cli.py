"""The command line as a user runs it: a subprocess of Debian's python3."""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import meshgen
from invariants import check_decomposition

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(*args, cwd=None):
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT
    return subprocess.run([sys.executable, "-m", "freecad.quadpatch", *args], cwd=cwd or ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture
def torus_obj(tmp_path):
    path = tmp_path / "torus.obj"
    meshgen.write_obj(str(path), *meshgen.torus(20, 16, seed=1))
    return path


def test_decompose_writes_documented_report(tmp_path, torus_obj):
    out = tmp_path / "r.json"
    res = run("decompose", str(torus_obj), "--json", str(out))
    assert res.returncode == 0, res.stderr
    assert "1 patches" in res.stdout and "coverage 100.00 %" in res.stdout
    rep = json.loads(out.read_text())
    for key in ("vertices", "triangles", "params", "patches", "leftover_triangles", "stats"):
        assert key in rep
    assert rep["stats"]["patches"] == len(rep["patches"]) == 1
    assert rep["patches"][0]["periodic"] == [True, True]
    grid = np.array(rep["patches"][0]["grid"])
    assert np.array_equal(grid[0], grid[-1]) and np.array_equal(grid[:, 0], grid[:, -1])
    assert rep["stats"]["coverage"] == 1.0
    assert rep["params"]["q_max"] == pytest.approx(np.pi / 2)


def test_decompose_report_is_a_valid_decomposition(tmp_path):
    path = tmp_path / "g.obj"
    meshgen.write_obj(str(path), *meshgen.curved_grid(8, 9, kind="wave", seed=2))
    out = tmp_path / "r.json"
    assert run("decompose", str(path), "--json", str(out), "--q-max", "pi/3").returncode == 0
    rep = json.loads(out.read_text())
    v, t = np.array(rep["vertices"]), np.array(rep["triangles"])

    class Dec:
        patches = [type("P", (), {"grid": np.array(p["grid"]), "triangles": np.array(p["triangles"]),
                                  "periodic": tuple(p["periodic"]),
                                  "quads": (len(p["grid"]) - 1) * (len(p["grid"][0]) - 1)})
                   for p in rep["patches"]]
        leftover_triangles = np.array(rep["leftover_triangles"], dtype=np.int64)
        stats = rep["stats"]
    check_decomposition(v, t, Dec)
    assert rep["params"]["q_max"] == pytest.approx(np.pi / 3)


def test_reports_are_byte_identical_across_runs(tmp_path, torus_obj):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert run("decompose", str(torus_obj), "--json", str(a)).returncode == 0
    assert run("decompose", str(torus_obj), "--json", str(b)).returncode == 0
    assert a.read_bytes() == b.read_bytes()
    assert "seconds" not in json.loads(a.read_text())["stats"]
    # --timings adds the wall-clock figures (and gives up byte identity)
    assert run("decompose", str(torus_obj), "--json", str(b), "--timings").returncode == 0
    stats = json.loads(b.read_text())["stats"]
    assert set(stats["seconds"]) >= {"topology", "quality"} and stats["seconds_total"] > 0


V, T = meshgen.torus(8, 10, seed=4)
GOOD_BIN = meshgen.stl_binary(V, T)
GOOD_ASCII = meshgen.stl_ascii(V, T)
PLY_HEAD = (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            b"element face 1\nproperty list uchar int vertex_indices\nend_header\n")
HOSTILE = {
    "missing.stl": (None, "no such file"),
    "empty.stl": (b"", "empty"),
    "text.stl": (b"this is not a mesh\n", "too short"),
    "noise.stl": (bytes(range(256)) * 8, "not a complete binary STL"),
    "truncated-binary.stl": (GOOD_BIN[: len(GOOD_BIN) // 2], "not a complete binary STL"),
    "header-only.stl": (GOOD_BIN[:84], "not a complete binary STL"),
    "lying-count.stl": (meshgen.stl_binary(V, T, count=10**9), "announces 1000000000 triangles"),
    "truncated-ascii.stl": (GOOD_ASCII[: len(GOOD_ASCII) // 2], "truncated"),
    "unfinished-ascii.stl": (b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n", "truncated"),
    "truncated.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1", "line 3: a vertex needs 3 coordinates"),
    "nan.obj": (b"v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n", "line 2: 'nan' is not a finite number"),
    "truncated.ply": (PLY_HEAD + b"0 0 0\n1 0 0\n", "the PLY header announces 3 'vertex' records but the file holds 2"),
    "notes.txt": (b"hello", "File extension not supported"),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_files_give_one_line_and_status_2(tmp_path, name):
    content, words = HOSTILE[name]
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    out = tmp_path / "r.json"
    res = run("decompose", str(path), "--json", str(out))
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("quadpatch: error")]
    assert len(lines) == 1 and words in lines[0], res.stderr
    assert str(path) in lines[0]
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".quadpatch-")]
    if content is not None:
        assert path.read_bytes() == content


@pytest.mark.parametrize("name, data", [("binary.stl", GOOD_BIN), ("ascii.stl", GOOD_ASCII)], ids=["binary", "ascii"])
def test_good_stl_files_read(tmp_path, name, data):
    path = tmp_path / name
    path.write_bytes(data)
    out = tmp_path / "r.json"
    res = run("decompose", str(path), "--json", str(out))
    assert res.returncode == 0, res.stderr
    rep = json.loads(out.read_text())
    assert rep["stats"]["triangles"] == len(T) and rep["stats"]["coverage"] == 1.0


def test_bad_arguments(tmp_path, torus_obj):
    res = run("decompose", str(torus_obj), "--q-max", "banana")
    assert res.returncode == 2 and "not an angle" in res.stderr
    res = run("decompose", str(torus_obj), "--json", str(tmp_path / "missing" / "r.json"))
    assert res.returncode == 2 and "does not exist" in res.stderr
    res = run("decompose", str(torus_obj), "--q-max", "-1")
    assert res.returncode == 2 and "q_max" in res.stderr
    res = run()
    assert res.returncode == 2


def test_input_file_is_not_modified(tmp_path, torus_obj):
    before = torus_obj.read_bytes()
    assert run("decompose", str(torus_obj), "--json", str(tmp_path / "r.json")).returncode == 0
    assert torus_obj.read_bytes() == before


def test_runs_from_another_folder(tmp_path, torus_obj):
    res = run("decompose", str(torus_obj), cwd=str(tmp_path))
    assert res.returncode == 0, res.stderr


@pytest.mark.skipif(not shutil.which("freecadcmd"), reason="freecadcmd not installed")
def test_same_command_line_inside_freecadcmd(tmp_path, torus_obj):
    script = os.path.join(ROOT, "tools", "freecadcmd_quadpatch.py")
    out = tmp_path / "r.json"
    res = subprocess.run(["freecadcmd", script, "--", "decompose", str(torus_obj), "--json", str(out)],
                         capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    assert res.returncode == 0, res.stdout + res.stderr
    assert json.loads(out.read_text())["stats"]["coverage"] == 1.0
    bad = subprocess.run(["freecadcmd", script, "--", "decompose", str(tmp_path / "none.stl")],
                         capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    assert bad.returncode == 2 and "quadpatch: error" in bad.stdout + bad.stderr


def _have_freecad():
    try:
        from freecad.quadpatch.fcenv import load_part
        load_part()
        return True
    except ImportError:
        return False


needs_freecad = pytest.mark.skipif(not _have_freecad(), reason="FreeCAD is not available")


@needs_freecad
def test_outputs_get_the_usual_file_mode(tmp_path, torus_obj):
    old = os.umask(0o022)          # inherited by the subprocess
    try:
        dec = run("decompose", str(torus_obj), "--json", str(tmp_path / "d.json"))
        conv = run("convert", str(torus_obj), "-o", str(tmp_path / "c.step"), "--iges", str(tmp_path / "c.igs"),
                   "--json", str(tmp_path / "c.json"))
    finally:
        os.umask(old)
    assert dec.returncode == 0, dec.stderr
    assert conv.returncode == 0, conv.stderr
    for name in ("d.json", "c.step", "c.igs", "c.json"):
        assert os.stat(tmp_path / name).st_mode & 0o777 == 0o644, name    # not mkstemp's 0600
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".quadpatch-")]


def run_with_memory(free, *args):
    """The CLI in a subprocess that believes only ``free`` bytes of memory are available."""
    code = ("import sys\n"
            "from freecad.quadpatch.core import pipeline\n"
            f"pipeline.available_memory = lambda: {free}\n"
            "from freecad.quadpatch.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT
    return subprocess.run([sys.executable, "-c", code, *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


@needs_freecad
def test_convert_refuses_a_mesh_too_big_for_memory(tmp_path, torus_obj):
    ntri = 2 * 20 * 16
    free = int(ntri * 2400 / 0.8)  # enough to decompose (2000 B/triangle), not to convert (4000)
    out = tmp_path / "out.step"
    res = run_with_memory(free, "convert", str(torus_obj), "-o", str(out), "--json", str(tmp_path / "r.json"))
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("quadpatch: error")]
    assert len(lines) == 1 and "memory" in lines[0] and f"{ntri:,} triangles" in lines[0], res.stderr
    assert "decompose" not in res.stderr, "refused only after the decomposition"
    assert sorted(os.listdir(tmp_path)) == ["torus.obj"]
    ok = run_with_memory(free, "decompose", str(torus_obj))
    assert ok.returncode == 0, ok.stderr


def test_an_unexpected_failure_is_one_line_not_a_traceback(monkeypatch, capsys, torus_obj):
    from freecad.quadpatch import cli

    def boom(args):
        raise RuntimeError("OpenCASCADE wrote nothing for x.step")
    monkeypatch.setattr(cli, "cmd_decompose", boom)
    monkeypatch.delenv("QUADPATCH_DEBUG", raising=False)
    assert cli.main(["decompose", str(torus_obj)]) == cli.EXIT_FAILED
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "OpenCASCADE wrote nothing" in err
    monkeypatch.setenv("QUADPATCH_DEBUG", "1")
    with pytest.raises(RuntimeError):
        cli.main(["decompose", str(torus_obj)])


@needs_freecad
def test_five_million_triangles_decompose_or_are_refused_up_front(tmp_path):
    """Issue 6: the 5,000,000-triangle file through the real CLI: a summary, or one line saying memory is short.

    Takes about two minutes and up to ~6 GB where the machine has room (24 GiB here)."""
    v, t = meshgen.big_grid(5_000_000)
    path = tmp_path / "five-million.stl"
    path.write_bytes(meshgen.stl_binary(v, t))
    del v, t
    before = path.stat().st_mtime_ns, path.stat().st_size
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT
    res = subprocess.run([sys.executable, "-m", "freecad.quadpatch", "decompose", str(path)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=900)
    assert "Traceback" not in res.stderr
    if res.returncode == 2:
        errors = [ln for ln in res.stderr.splitlines() if ln.startswith("quadpatch: error")]
        assert len(errors) == 1 and "memory" in errors[0], res.stderr
    else:
        assert res.returncode == 0, res.stderr
        assert "5000000 triangles" in res.stdout and "coverage 100.00 %" in res.stdout, res.stdout
    assert (path.stat().st_mtime_ns, path.stat().st_size) == before, "the input file was touched"


HOSTILE_DATA = os.path.join(ROOT, "tests", "data", "hostile")
HOSTILE_EXPECTED = {          # file -> words of the one error line, or a check of the converted report
    "bow-tie.obj": lambda r: r["triangle_faces"] == 4 and r["shells"] == 2,
    "three-triangles-on-one-edge.obj": lambda r: r["triangle_faces"] == 4 and r["nonmanifold_edges"] >= 1,
    "flipped-orientation.obj": lambda r: r["patches"] == 1 and r["coverage"] == 1.0,
    "degenerate-and-duplicates.obj": "all 4 triangles of the mesh are degenerate",
    "truncated.obj": "line 3: a vertex needs 3 coordinates",
    "truncated.ply": "the PLY header announces 3 'vertex' records but the file holds 2",
    "truncated-binary.stl": "not a complete binary STL",
    "unfinished-ascii.stl": "truncated",
    "not-a-mesh.stl": "too short to be an STL file",
    # issue 14: read exactly as written (FreeCAD's reader dropped or shifted these), or refused with the line
    "bom-indent-crlf.obj": lambda r: (r["triangles"], r["vertices"], r["patches"], r["coverage"]) == (4, 6, 1, 1.0),
    "pentagon-and-quad.obj": lambda r: (r["triangles"], r["vertices"], r["patches"]) == (5, 7, 1),
    "homogeneous-w.obj": lambda r: (r["triangles"], r["vertices"]) == (2, 4),
    "relative-and-slashes.obj": lambda r: (r["triangles"], r["vertices"]) == (2, 4),
    "binary-solid-header.stl": lambda r: (r["triangles"], r["triangle_faces"]) == (2, 2),
    "nul-padded-ascii.stl": lambda r: (r["triangles"], r["triangle_faces"]) == (2, 2),
    "text-after-endsolid.stl": lambda r: (r["triangles"], r["triangle_faces"]) == (2, 2),
    "one-facet-ascii.stl": lambda r: (r["triangles"], r["triangle_faces"]) == (1, 1),
    "quads-and-triangles.ply": lambda r: (r["triangles"], r["vertices"], r["patches"]) == (5, 7, 1),
    "tristrips-binary.ply": lambda r: (r["triangles"], r["vertices"], r["patches"], r["coverage"]) == (6, 8, 1, 1.0),
    "big-endian-quads.ply": lambda r: (r["triangles"], r["vertices"], r["patches"], r["coverage"]) == (4, 6, 1, 1.0),
    "index-zero.obj": "line 5: vertex index 0 (OBJ counts vertices from 1)",
    "index-out-of-range.obj": "line 5: vertex index 9 is out of range",
    "word-coordinate.obj": "line 2: 'abc' is not a number",
    "nonmanifold-two-tetrahedra-on-one-edge.obj": lambda r: (r["triangle_faces"] == 8 and r["nonmanifold_edges"] == 1
                                                            and r["shells"] == r["solids"] == 2 and r["closed"]
                                                            and any("non-manifold" in w for w in r["warnings"])),
    "inf-coordinate.obj": "line 3: 'inf' is not a finite number",
    "nan-coordinate.stl": "line 5: 'nan' is not a finite number",
    "comma-decimal.stl": "line 5: '0,5' is not a number (the decimal separator must be '.')",
    "four-vertex-facet.stl": "line 2: the facet has 4 vertex lines",
    "binary-longer-than-announced.stl": "its header announces 2 triangles (184 bytes) but the file has 194 bytes",
    "binary-nan.stl": "triangle record 2 of 2: a coordinate is NaN or infinite",
    "record-mismatch.ply": "line 16: the 'face' record holds 5 numbers but the header's layout takes 4",
}


def test_every_hostile_data_file_has_an_expectation():
    on_disk = {f for f in os.listdir(HOSTILE_DATA) if f != "README.md"}
    assert on_disk == set(HOSTILE_EXPECTED)


@needs_freecad
@pytest.mark.parametrize("name", sorted(HOSTILE_EXPECTED))
def test_hostile_data_files(tmp_path, name):
    src = os.path.join(HOSTILE_DATA, name)
    before = open(src, "rb").read()
    step, report = tmp_path / "out.step", tmp_path / "out.json"
    res = run("convert", src, "-o", str(step), "--json", str(report))
    assert "Traceback" not in res.stderr
    expected = HOSTILE_EXPECTED[name]
    if isinstance(expected, str):
        assert res.returncode == 2, res.stdout + res.stderr
        lines = [ln for ln in res.stderr.splitlines() if ln.startswith("quadpatch: error")]
        assert len(lines) == 1 and expected in lines[0] and name in lines[0], res.stderr
        assert os.listdir(tmp_path) == []
    else:
        assert res.returncode == 0, res.stderr
        r = json.loads(report.read_text())
        assert r["valid"] is True and r["faces"] >= 1 and expected(r), r
        assert step.stat().st_size > 0
    assert open(src, "rb").read() == before, "the input file was modified"


def test_convert_warns_on_stderr_about_a_part_too_small_for_step(tmp_path):
    v, t = meshgen.torus(8, 10, seed=4)
    tiny = tmp_path / "tiny.obj"
    meshgen.write_obj(str(tiny), v * 1e-7, t)
    res = run("convert", str(tiny), "-o", str(tmp_path / "tiny.step"))
    assert res.returncode == 0, res.stderr
    assert "quadpatch: warning:" in res.stderr and "scale the mesh up" in res.stderr
    assert os.path.getsize(tmp_path / "tiny.step") > 0
