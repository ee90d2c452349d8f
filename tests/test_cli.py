"""The command line as a user runs it: a subprocess of Debian's python3."""
import json
import os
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
    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
    for j in (ja, jb):
        j["stats"].pop("seconds"), j["stats"].pop("seconds_total")
    assert ja == jb


@pytest.mark.parametrize("content, words", [
    (None, "no such file"),
    (b"", "empty"),
    (b"this is not a mesh\n", "no triangles could be read"),
    (b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n", "no triangles"),
])
def test_bad_files_give_one_line_and_status_2(tmp_path, content, words):
    path = tmp_path / "bad.stl"
    if content is not None:
        path.write_bytes(content)
    out = tmp_path / "r.json"
    res = run("decompose", str(path), "--json", str(out))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("quadpatch: error")]
    assert len(lines) == 1 and words in lines[0], res.stderr
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".quadpatch-")]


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
