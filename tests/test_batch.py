"""Batch conversion: ``python3 -m freecad.quadpatch batch`` in a subprocess, the macro call, a Dask cluster.

One mixed folder (a torus as OBJ, a wavy sheet as binary STL, one file that
is not a mesh) goes through every route; each route must give the rows of
the plain one-process run, a bad file must stop only itself, and no route
may leave a partial or temporary file.
"""
import csv
import importlib.util
import io
import json
import os
import shutil
import signal
import subprocess
import sys

import pytest

import meshgen
from freecad.quadpatch.core.model import MeshError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HAVE_DISTRIBUTED = importlib.util.find_spec("distributed") is not None
COLUMNS = ["file", "triangles", "patches", "coverage", "faces", "closed", "valid", "seconds", "status", "message"]
GOOD = ("sheet", "torus")


def run(*args, pythonpath=(), timeout=300):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([*map(str, pythonpath), ROOT])
    return subprocess.run([sys.executable, "-m", "freecad.quadpatch", "batch", *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def summary(folder):
    """(header, rows as dicts) of folder/summary.csv."""
    with open(os.path.join(folder, "summary.csv"), newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        return reader.fieldnames, list(reader)


def without(rows, *keys):
    return [{k: v for k, v in r.items() if k not in keys} for r in rows]


def typed(row):
    """A CSV row as the macro call returns it (ints, floats, booleans, None for an empty cell)."""
    kinds = {"triangles": int, "patches": int, "faces": int, "coverage": float, "seconds": float,
             "closed": lambda s: {"true": True, "false": False}[s], "valid": lambda s: {"true": True, "false": False}[s]}
    return {k: (None if v == "" and k in kinds else kinds.get(k, str)(v)) for k, v in row.items()}


def temporaries(folder):
    return [n for n in os.listdir(folder) if n.startswith(".quadpatch-")]


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mixed")
    meshgen.write_obj(str(folder / "torus.obj"), *meshgen.torus(12, 8, seed=1))
    (folder / "sheet.stl").write_bytes(meshgen.stl_binary(*meshgen.curved_grid(6, 7, kind="wave", seed=2)))
    (folder / "bad.obj").write_text("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n")
    (folder / "notes.txt").write_text("not a mesh: a folder contributes only its mesh files\n")
    return folder


@pytest.fixture(scope="module")
def first_run(mixed, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "batch"      # created by the batch
    return run(mixed, "--out-dir", out, "--jobs", "1"), out


def test_a_bad_file_stops_only_itself_and_is_named(first_run, mixed):
    res, out = first_run
    assert res.returncode == 1, res.stderr
    error = res.stderr.strip().splitlines()[-1]
    assert error.startswith("quadpatch: error: 1 of 3 files failed") and "bad.obj" in error
    assert "torus" not in error and "sheet" not in error
    assert sorted(os.listdir(out)) == ["sheet.json", "sheet.step", "summary.csv", "torus.json", "torus.step"]
    assert "\r" not in res.stderr             # not a terminal: plain lines, one per finished file
    assert sum("] " in line and ": converted" in line for line in res.stderr.splitlines()) == 2


def test_the_outputs_are_valid_and_the_summary_agrees_with_them(first_run, mixed):
    from freecad.quadpatch.fcenv import load_part
    Part = load_part()
    res, out = first_run
    header, rows = summary(out)
    assert header == COLUMNS
    assert [r["file"] for r in rows] == [str(mixed / n) for n in ("bad.obj", "sheet.stl", "torus.obj")]
    for row, name in zip(rows[1:], GOOD):
        report = json.loads((out / f"{name}.json").read_text())
        shape = Part.read(str(out / f"{name}.step"))
        assert shape.isValid() and len(shape.Faces) == report["faces"]
        assert report["mesh"] == os.path.abspath(row["file"]) and report["valid"] is True
        assert row["status"] == "converted" and float(row["seconds"]) > 0
        assert typed(row)["triangles"] == report["triangles"] == {"sheet": 84, "torus": 192}[name]
        for key in ("patches", "faces", "coverage", "closed", "valid"):
            assert typed(row)[key] == report[key], key
    assert [typed(r)["closed"] for r in rows[1:]] == [False, True]     # a sheet has a border, a torus none
    bad = rows[0]
    assert bad["status"] == "failed" and "bad.obj" in bad["message"] and "line 2" in bad["message"]
    assert all(bad[k] == "" for k in ("triangles", "patches", "coverage", "faces", "closed", "valid"))


def test_each_json_is_the_report_convert_writes(first_run, mixed, tmp_path):
    _, out = first_run
    env = dict(os.environ, PYTHONPATH=ROOT)
    res = subprocess.run([sys.executable, "-m", "freecad.quadpatch", "convert", str(mixed / "torus.obj"),
                          "-o", str(tmp_path / "torus.step"), "--json", str(tmp_path / "torus.json")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    alone, batched = (json.loads(p.read_text()) for p in (tmp_path / "torus.json", out / "torus.json"))
    assert alone.pop("step") != batched.pop("step")
    assert alone == batched


def test_skip_existing_resumes_an_interrupted_batch(first_run, mixed, tmp_path):
    _, out = first_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)                          # copy2: the modification times are kept
    os.remove(copy / "torus.json")                      # as if the batch had stopped before the torus
    os.remove(copy / "summary.csv")
    before = {n: os.stat(copy / n).st_mtime_ns for n in ("sheet.json", "sheet.step")}
    res = run(mixed, "--out-dir", copy, "--skip-existing")
    assert res.returncode == 1, res.stderr
    assert {n: os.stat(copy / n).st_mtime_ns for n in before} == before
    assert "sheet.stl: skipped" in res.stderr and "torus.obj: converted" in res.stderr
    rows = summary(copy)[1]
    assert [r["status"] for r in rows] == ["failed", "skipped", "converted"]
    assert without(rows, "seconds", "status") == without(summary(out)[1], "seconds", "status")
    assert json.loads((copy / "torus.json").read_text())["triangles"] == 192


def test_two_processes_give_the_rows_of_one(first_run, mixed, tmp_path):
    _, out = first_run
    res = run(mixed, "--out-dir", tmp_path, "--jobs", "2")
    assert res.returncode == 1, res.stderr
    assert without(summary(tmp_path)[1], "seconds") == without(summary(out)[1], "seconds")
    for name in GOOD:
        assert (tmp_path / f"{name}.json").read_bytes().replace(str(tmp_path).encode(), b"") == \
            (out / f"{name}.json").read_bytes().replace(str(out).encode(), b"")
    assert temporaries(tmp_path) == []


def test_the_macro_call_returns_the_summary_rows(first_run, mixed, tmp_path):
    import freecad.quadpatch
    import freecad.quadpatch.batch            # the module's name: still callable as the function
    _, out = first_run
    rows = freecad.quadpatch.batch(str(mixed), tmp_path / "m", jobs=1)
    assert without(rows, "seconds") == without([typed(r) for r in summary(out)[1]], "seconds")
    assert without(rows, "seconds") == without([typed(r) for r in summary(tmp_path / "m")[1]], "seconds")
    rows = freecad.quadpatch.batch([mixed / "torus.obj"], tmp_path / "p", method="paper", degree=1, iges=True)
    assert [r["status"] for r in rows] == ["converted"]
    report = json.loads((tmp_path / "p" / "torus.json").read_text())
    assert report["params"]["method"] == "paper" and report["degree"] == 1 and report["iges_bytes"] > 0
    with pytest.raises(MeshError, match="unknown batch option 'q_maks'"):
        freecad.quadpatch.batch(str(mixed), tmp_path / "never", q_maks=1.0)
    assert not (tmp_path / "never").exists()


@pytest.mark.skipif(not HAVE_DISTRIBUTED, reason="Dask's distributed is not installed (Debian: python3-distributed)")
@pytest.mark.filterwarnings("ignore::DeprecationWarning")      # tornado's, inside distributed
def test_a_dask_cluster_gives_the_rows_of_one_process(first_run, mixed, tmp_path):
    import distributed
    _, out = first_run
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        res = run(mixed, "--out-dir", tmp_path, "--scheduler", cluster.scheduler_address)
    assert res.returncode == 1, res.stderr
    assert "bad.obj" in res.stderr.strip().splitlines()[-1]
    assert without(summary(tmp_path)[1], "seconds") == without(summary(out)[1], "seconds")
    assert sorted(os.listdir(tmp_path)) == sorted(os.listdir(out))


def test_without_distributed_the_scheduler_is_refused_in_one_line(mixed, tmp_path):
    hidden = tmp_path / "hide" / "distributed"
    hidden.mkdir(parents=True)
    (hidden / "__init__.py").write_text("raise ImportError('hidden by the test')\n")
    res = run(mixed, "--out-dir", tmp_path / "out", "--scheduler", "tcp://127.0.0.1:1", pythonpath=[hidden.parent])
    assert res.returncode == 2
    assert res.stderr.splitlines() == [res.stderr.strip()] and "python3-distributed" in res.stderr
    assert not (tmp_path / "out").exists()


def test_two_inputs_of_one_name_are_refused_before_any_work(mixed, tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(mixed / "torus.obj", other / "torus.ply")
    res = run(mixed, other / "torus.ply", "--out-dir", tmp_path / "out")
    assert res.returncode == 2
    assert res.stderr.splitlines() == [res.stderr.strip()] and "torus.step" in res.stderr
    assert not (tmp_path / "out").exists()


def test_ctrl_c_keeps_what_finished_and_leaves_no_partial_file(mixed, tmp_path):
    shutil.copy(mixed / "torus.obj", tmp_path / "a_torus.obj")
    shutil.copy(os.path.join(ROOT, "tests", "data", "fandisk.obj"), tmp_path / "b_fandisk.obj")   # seconds of work
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=ROOT)
    proc = subprocess.Popen([sys.executable, "-m", "freecad.quadpatch", "batch", str(tmp_path), "--out-dir", str(out),
                             "--jobs", "1"], cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if "b_fandisk.obj ..." in line:              # the torus is done, the fandisk being converted
            proc.send_signal(signal.SIGINT)
            break
    seen.append(proc.stderr.read())
    assert proc.wait(timeout=120) == 130, "".join(seen)
    assert "interrupted: 1 of 2 files finished" in seen[-1]
    assert sorted(os.listdir(out)) == ["a_torus.json", "a_torus.step", "summary.csv"]
    assert [r["file"] for r in summary(out)[1]] == [str(tmp_path / "a_torus.obj")]


def worker_processes(parent):
    """The pids of ``parent``'s worker processes (multiprocessing's spawned children, not its resource tracker)."""
    found = []
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/stat") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{entry}/cmdline", "rb") as fh:
                command = fh.read()
        except (OSError, ValueError, IndexError):
            continue
        if ppid == parent and b"spawn_main" in command and b"resource_tracker" not in command:
            found.append(int(entry))
    return found


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs Linux's /proc to find the worker process")
def test_a_worker_that_dies_fails_only_its_own_file(mixed, tmp_path):
    shutil.copy(mixed / "torus.obj", tmp_path / "a_torus.obj")
    shutil.copy(os.path.join(ROOT, "tests", "data", "fandisk.obj"), tmp_path / "b_fandisk.obj")
    shutil.copy(mixed / "sheet.stl", tmp_path / "c_sheet.stl")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "freecad.quadpatch", "batch", str(tmp_path), "--out-dir", str(out),
                             "--jobs", "1"], cwd=ROOT, env=dict(os.environ, PYTHONPATH=ROOT),
                            stderr=subprocess.PIPE, text=True)
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if "b_fandisk.obj ..." in line:              # as a crash in OpenCASCADE, or the out-of-memory killer
            for pid in worker_processes(proc.pid):
                os.kill(pid, signal.SIGKILL)
            break
    seen.append(proc.stderr.read())
    assert proc.wait(timeout=120) == 1, "".join(seen)
    rows = summary(out)[1]
    assert [r["status"] for r in rows] == ["converted", "failed", "converted"], rows
    assert "died" in rows[1]["message"] and "b_fandisk.obj" in seen[-1].splitlines()[-1]
    assert sorted(os.listdir(out)) == ["a_torus.json", "a_torus.step", "c_sheet.json", "c_sheet.step", "summary.csv"]


def test_the_bar_on_a_terminal_is_one_line_redrawn():
    from freecad.quadpatch.batch import Progress
    stream = io.StringIO()
    bar = Progress(stream, tty=True)
    bar.begin([{"index": 0, "file": "d/a.obj"}, {"index": 1, "file": "d/b.obj"}])
    bar.started(0)
    bar.stage(0, "decompose topology", 0.15)
    bar.finished(0, {"status": "converted", "seconds": 0.5, "message": ""})
    bar.close()
    text = stream.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")      # one line, redrawn with carriage returns
    assert "a.obj: decompose topology 15%" in text and text.split("\r")[-1].startswith("\x1b[Kquadpatch: [")
    assert "1/2 files" in text.split("\r")[-1]


def test_the_package_exports_batch_in_a_fresh_interpreter():
    # `from freecad.quadpatch import batch` before anything imported the module: the lazy export
    code = ("from freecad.quadpatch import batch; import freecad.quadpatch as q; "
            "print(callable(batch), batch is q.batch, 'paths' in batch.batch.__code__.co_varnames)")
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=dict(os.environ, PYTHONPATH=ROOT),
                         capture_output=True, text=True, timeout=60)
    # (Debian 13's freecad package may print a PATH_TO_FREECAD_LIBDIR line first: the last line is ours)
    assert res.stdout.strip().splitlines()[-1].split() == ["True", "True", "True"], res.stderr
