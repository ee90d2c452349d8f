"""Issue 14 (points 1, 4, 7): the command line never destroys a user's file, evaluates nothing,
says every error in one line and guards memory by what the process can really have.

The CLI runs as a user runs it (a subprocess of Debian's python3), as in test_cli.py.
"""
import array
import errno
import fcntl
import os
import re
import resource
import shutil
import signal
import stat
import subprocess
import sys
import time

import pytest

import meshgen
from freecad.quadpatch import atomic, meshio
from freecad.quadpatch.core import MeshError, pipeline
from test_cli import needs_freecad

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT
    env.pop("QUADPATCH_DEBUG", None)
    return env


#: Debian 13's own /usr/lib/python3/dist-packages/freecad/__init__.py prints this line to standard output
#: whenever it has to find FreeCAD itself, i.e. each time ``python3 -m freecad.quadpatch`` starts, before any
#: of our code runs.  It is not ours and nothing in the package can stop it; PATH_TO_FREECAD_LIBDIR (set to
#: that folder) silences it (README).  It is the only thing the tests ignore, and only as the first line.
DEBIAN13_NOTICE = re.compile(r"PATH_TO_FREECAD_LIBDIR not specified, using default FreeCAD version in \S+\n")
FREECAD_LIBDIR = "/usr/lib/freecad-python3/lib"      # Debian's, and the default of that notice


def our_stdout(res):
    """The run's standard output without Debian 13's notice (see DEBIAN13_NOTICE)."""
    notice = DEBIAN13_NOTICE.match(res.stdout)
    return res.stdout[notice.end():] if notice else res.stdout


def run(*args, cwd=None, timeout=300, **kw):
    return subprocess.run([sys.executable, "-m", "freecad.quadpatch", *map(str, args)], cwd=cwd or ROOT,
                          env=_env(), capture_output=True, text=True, timeout=timeout, **kw)


def error_lines(res):
    return [ln for ln in res.stderr.splitlines() if ln.startswith("quadpatch: error")]


def one_error(res, status=2):
    """The run's single error line, after checking the status and that no traceback was shown."""
    assert res.returncode == status, res.stdout + res.stderr
    assert "Traceback" not in res.stderr and "Exception ignored" not in res.stderr, res.stderr
    lines = error_lines(res)
    assert len(lines) == 1, res.stderr
    return lines[0]


def temporaries(folder):
    return [p for p in os.listdir(folder) if p.startswith(".quadpatch-")]


@pytest.fixture
def torus_obj(tmp_path):
    path = tmp_path / "torus.obj"
    meshgen.write_obj(str(path), *meshgen.torus(20, 16, seed=1))
    return path


@pytest.fixture
def torus_stl(tmp_path):
    path = tmp_path / "torus.stl"
    path.write_bytes(meshgen.stl_binary(*meshgen.torus(8, 10, seed=4)))
    return path


# --- 1. an output that is the input, or another output ---------------------------------------------

def _spellings(tmp_path, mesh):
    """Other names of the file ``mesh``: dir/./../dir/X, a hard link, a symbolic link."""
    hard, soft = tmp_path / ("hard" + mesh.suffix), tmp_path / ("soft" + mesh.suffix)
    os.link(mesh, hard)
    os.symlink(mesh.name, soft)
    return {"itself": str(mesh), "dotted": f"{tmp_path}/./../{tmp_path.name}/{mesh.name}",
            "hard-link": str(hard), "symlink": str(soft)}


@pytest.mark.parametrize("spelling", ["itself", "dotted", "hard-link", "symlink"])
@pytest.mark.parametrize("command", [("decompose", "--json"), ("convert", "-o"), ("convert", "--iges"),
                                     ("convert", "--png"), ("convert", "--json")], ids=" ".join)
def test_an_output_that_is_the_input_is_refused_before_any_work(tmp_path, torus_stl, command, spelling):
    before = torus_stl.read_bytes()
    out = _spellings(tmp_path, torus_stl)[spelling]
    name, flag = command
    args = [name, torus_stl, flag, out]
    if name == "convert" and flag != "-o":
        args += ["-o", tmp_path / "out.step"]
    res = run(*args)
    line = one_error(res)
    assert f"{flag} {out}" in line and str(torus_stl) in line and "same file" in line, line
    assert "quadpatch: read" not in res.stderr, "refused only after reading"
    assert torus_stl.read_bytes() == before and os.path.islink(tmp_path / "soft.stl")
    assert not (tmp_path / "out.step").exists() and not temporaries(tmp_path)


@pytest.mark.parametrize("flags", [("-o", "--iges"), ("-o", "--json"), ("--iges", "--png"), ("--png", "--json")],
                         ids=" ".join)
def test_two_outputs_on_one_path_are_refused(tmp_path, torus_obj, flags):
    shared = tmp_path / "shared.out"
    spelled = {flags[0]: str(shared), flags[1]: f"{tmp_path}/./{shared.name}"}
    spelled.setdefault("-o", str(tmp_path / "out.step"))
    res = run("convert", torus_obj, *[x for kv in spelled.items() for x in kv])
    line = one_error(res)
    assert f"{flags[1]} {spelled[flags[1]]}" in line and f"{flags[0]} {shared}" in line, line
    assert sorted(os.listdir(tmp_path)) == ["torus.obj"]


FS_IMMUTABLE_FL = 0x10


def _immutable(path, on):
    """chattr +i / -i: with chattr where it is installed, else its ioctl (a minimal root, e.g. the Debian 13
    chroot of tools/run test-freecad1, has no e2fsprogs).  False where the file system refuses."""
    if shutil.which("chattr"):
        return subprocess.run(["chattr", "+i" if on else "-i", str(path)], capture_output=True).returncode == 0
    size = array.array("l").itemsize                      # FS_IOC_GETFLAGS = _IOR('f', 1, long), SETFLAGS _IOW 2
    get_flags = (2 << 30) | (size << 16) | (ord("f") << 8) | 1
    set_flags = (1 << 30) | (size << 16) | (ord("f") << 8) | 2
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        flags = array.array("i", [0])                     # the kernel reads and writes an int
        fcntl.ioctl(fd, get_flags, flags, True)
        flags[0] = flags[0] | FS_IMMUTABLE_FL if on else flags[0] & ~FS_IMMUTABLE_FL
        fcntl.ioctl(fd, set_flags, flags, True)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


@pytest.fixture
def unwritable_folder(tmp_path):
    """A folder nobody can create files in: mode 0555, or (as root, who ignores modes) immutable."""
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    if not _immutable(folder, True):
        pytest.skip("running as root and this file system has no immutable flag: no folder is unwritable")
    try:
        yield folder
    finally:
        _immutable(folder, False)


@needs_freecad
def test_an_unwritable_or_missing_folder_is_refused_before_any_work_and_keeps_old_files(
        tmp_path, torus_obj, unwritable_folder):
    step = tmp_path / "out.step"
    step.write_text("the previous run's STEP\n")
    res = run("convert", torus_obj, "-o", step, "--iges", unwritable_folder / "x.igs")
    line = one_error(res)
    assert f"--iges {unwritable_folder / 'x.igs'}" in line and "cannot create files" in line, line
    assert "quadpatch: read" not in res.stderr
    assert step.read_text() == "the previous run's STEP\n"
    res = run("convert", torus_obj, "-o", step, "--png", tmp_path / "missing" / "p.png")
    assert "does not exist" in one_error(res)
    assert step.read_text() == "the previous run's STEP\n" and not temporaries(tmp_path)


def test_a_folder_as_output_is_refused(tmp_path, torus_stl):
    (tmp_path / "sub").mkdir()
    line = one_error(run("decompose", torus_stl, "--json", tmp_path / "sub"))
    assert "is a folder" in line and str(tmp_path / "sub") in line


# --- 2. all outputs or none, devices, OS errors, signals ---------------------------------------------

@pytest.fixture
def devices(tmp_path):
    """(null, full): character devices to write to.

    As root these are private nodes (the same devices): a regression that
    renames over its output would otherwise replace the machine's own
    /dev/null with a regular file, as the old code did.
    """
    if os.geteuid() != 0:
        return "/dev/null", "/dev/full"
    folder = tmp_path / "dev"
    folder.mkdir()
    try:
        os.mknod(folder / "null", stat.S_IFCHR | 0o666, os.makedev(1, 3))
        os.mknod(folder / "full", stat.S_IFCHR | 0o666, os.makedev(1, 7))
    except OSError as exc:
        pytest.skip(f"cannot make private device nodes as root ({exc}); /dev/null itself is not risked")
    return str(folder / "null"), str(folder / "full")


@needs_freecad
@pytest.mark.parametrize("late", ["--json", "--png"])
def test_a_run_that_fails_late_leaves_every_existing_output_as_it_was(tmp_path, torus_obj, late, devices):
    full = devices[1]
    step, iges = tmp_path / "out.step", tmp_path / "out.igs"
    step.write_text("old step\n")
    iges.write_text("old iges\n")
    res = run("convert", torus_obj, "-o", step, "--iges", iges, late, full)
    line = one_error(res, status=1)
    assert full in line and "No space left" in line, line
    assert step.read_text() == "old step\n" and iges.read_text() == "old iges\n"
    assert not temporaries(tmp_path)
    assert stat.S_ISCHR(os.stat(full).st_mode)


@needs_freecad
def test_dev_null_is_a_sink_and_stays_a_device(tmp_path, torus_obj, torus_stl, devices):
    null = devices[0]
    res = run("convert", torus_obj, "-o", null, "--iges", null, "--json", null, "--png", null)
    assert res.returncode == 0, res.stderr
    assert "STEP" not in res.stdout.split("; ")[-2]         # no size for a device
    assert run("decompose", torus_stl, "--json", null).returncode == 0
    assert stat.S_ISCHR(os.stat(null).st_mode)
    with open(null) as f:
        assert f.read() == ""
    assert not temporaries(os.path.dirname(null)) and not temporaries(tmp_path)


@needs_freecad
def test_outputs_through_a_symbolic_link_replace_its_target_and_keep_the_link(tmp_path, torus_obj):
    real = tmp_path / "real.json"
    real.write_text("old")
    real.chmod(0o640)
    (tmp_path / "link.json").symlink_to("real.json")
    res = run("convert", torus_obj, "-o", tmp_path / "out.step", "--json", tmp_path / "link.json")
    assert res.returncode == 0, res.stderr
    assert os.path.islink(tmp_path / "link.json") and real.read_text().startswith("{")
    assert stat.S_IMODE(real.stat().st_mode) == 0o640          # as open(path, "w") would keep it


@pytest.fixture
def tiny_disk(tmp_path):
    """A 40 kB file system (tmpfs): a STEP of the torus does not fit."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=40k", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (not root)")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


@needs_freecad
def test_a_full_disk_is_one_line_naming_the_file_and_status_1(tmp_path, torus_obj, tiny_disk):
    (tiny_disk / "out.step").write_text("old\n")
    res = run("convert", torus_obj, "-o", tiny_disk / "out.step", "--json", tmp_path / "r.json")
    line = one_error(res, status=1)
    assert str(tiny_disk / "out.step") in line and "No space left" in line, line
    assert (tiny_disk / "out.step").read_text() == "old\n"
    assert not temporaries(tiny_disk) and not (tmp_path / "r.json").exists()


def test_stdout_on_a_full_disk_is_one_line_and_status_1(torus_stl):
    # without PATH_TO_FREECAD_LIBDIR, Debian 13's freecad/__init__.py dies printing its notice (DEBIAN13_NOTICE)
    # into the full stdout, before any of our code runs: set, as the README advises there
    env = dict(_env(), PATH_TO_FREECAD_LIBDIR=FREECAD_LIBDIR)
    with open("/dev/full", "w") as full:
        res = subprocess.run([sys.executable, "-m", "freecad.quadpatch", "decompose", str(torus_stl)], cwd=ROOT,
                             env=env, stdout=full, stderr=subprocess.PIPE, text=True, timeout=300)
    line = one_error(res, status=1)
    assert "standard output" in line and "No space left" in line, line


def test_a_write_error_names_the_target_not_the_temporary(tmp_path):
    target = tmp_path / "r.json"
    target.write_text("old")

    def full(path):
        with open(path, "w") as fh:
            fh.write("partial")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))       # as a flush says it: no file name
    with pytest.raises(OSError) as info:
        with atomic.Outputs() as out:
            out.write_text(tmp_path / "a.json", "new a")
            out.write(target, full)
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(target)
    assert target.read_text() == "old" and sorted(os.listdir(tmp_path)) == ["r.json"]


def test_outputs_are_renamed_only_when_all_were_written(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    with atomic.Outputs() as out:
        assert out.write_text(a, "new a") == 5
        assert not a.exists() and len(temporaries(tmp_path)) == 1
        out.write_text(b, "new b")
    assert a.read_text() == "new a" and b.read_text() == "new b" and not temporaries(tmp_path)


def test_a_signal_during_a_rename_or_cleanup_waits_for_it(tmp_path):
    done = []
    with atomic.signals_as_exceptions():
        with pytest.raises(KeyboardInterrupt):
            with atomic._uninterrupted():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
                done.append(1)
        with pytest.raises(atomic.Terminated) as info:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
    assert done == [1] and info.value.code == 143
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


#: The real CLI, with one output's writer pausing (its temporary written, not yet renamed).
PAUSED = """
import sys, time
from freecad.quadpatch import atomic
pause_suffix = sys.argv[1]
write = atomic.Outputs.write

def paused(self, path, writer, suffix=".tmp", empty_message=None):
    def slow(p):
        writer(p)
        if suffix == pause_suffix:
            print("test: paused in " + suffix, file=sys.stderr, flush=True)
            time.sleep(120)
    return write(self, path, slow, suffix, empty_message)
atomic.Outputs.write = paused
from freecad.quadpatch.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _interrupt(tmp_path, torus_obj, suffix, signum):
    step = tmp_path / "out.step"
    step.write_text("old step\n")
    args = ["convert", str(torus_obj), "-o", str(step), "--iges", str(tmp_path / "out.igs"),
            "--json", str(tmp_path / "r.json")]
    proc = subprocess.Popen([sys.executable, "-c", PAUSED, suffix, *args], cwd=ROOT, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if line.startswith("test: paused"):
            assert temporaries(tmp_path), "the output being written has no temporary"
            proc.send_signal(signum)
            break
    rest = proc.communicate(timeout=60)[1]
    assert "Traceback" not in rest, "".join(seen) + rest
    assert step.read_text() == "old step\n"
    assert sorted(os.listdir(tmp_path)) == ["out.step", "torus.obj"]
    return proc.returncode, rest


@needs_freecad
def test_ctrl_c_during_the_iges_stage_keeps_old_files_and_removes_temporaries(tmp_path, torus_obj):
    status, err = _interrupt(tmp_path, torus_obj, ".igs", signal.SIGINT)
    assert status == 130 and "quadpatch: interrupted" in err


@needs_freecad
def test_sigterm_during_the_step_write_removes_its_temporary(tmp_path, torus_obj):
    status, err = _interrupt(tmp_path, torus_obj, ".step", signal.SIGTERM)
    assert status == 143 and "quadpatch: terminated" in err


# --- 3. angles: a grammar, no eval --------------------------------------------------------------------

@pytest.mark.parametrize("text, value", [
    ("pi/2", 1.5707963267948966), ("5pi/6", 5 * 3.141592653589793 / 6), ("2pi/3", 2 * 3.141592653589793 / 3),
    ("2*pi/3", 2 * 3.141592653589793 / 3), ("-pi/4", -0.7853981633974483), ("pi", 3.141592653589793),
    ("150deg", 2.6179938779914944), ("150°", 2.6179938779914944), ("1.2", 1.2), ("-1", -1.0), (".5e1", 5.0)])
def test_documented_angle_forms_parse(text, value):
    from freecad.quadpatch.cli import _angle
    assert _angle(text) == pytest.approx(value, rel=1e-15)


def test_the_readme_angle_examples_parse():
    from freecad.quadpatch.cli import _angle, parser
    readme = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    helps = parser().format_help() + " ".join(a.help or "" for a in parser()._actions)
    examples = set(re.findall(r"`(\d*\*?pi/\d+|\d+deg)`", readme)) | set(re.findall(r"\b(\d*pi/\d+)", helps))
    assert {"pi/2", "150deg"} <= examples
    for text in examples:
        assert _angle(text) > 0


@pytest.mark.parametrize("text", ["9**9**9", "2**10", "__import__('os')", "pi*2", "1e999", "nan", "inf", "pi/0",
                                  "(pi)", "pi/2/3", "1,5", "deg", ""])
def test_anything_else_is_refused_at_once_in_one_line(torus_stl, text):
    t0 = time.monotonic()
    res = run("decompose", torus_stl, f"--q-max={text}", timeout=60)
    line = one_error(res)
    assert "argument --q-max: not an angle" in line and time.monotonic() - t0 < 30
    assert "quadpatch: read" not in res.stderr


# --- 4. one-line argument errors -------------------------------------------------------------------

@pytest.mark.parametrize("args", [[], ["frob"], ["decompose"], ["convert", "m.obj"], ["decompose", "m", "--bogus"],
                                  ["decompose", "m", "--method", "xx"], ["convert", "m", "-o", "x", "--degree", "2"],
                                  ["decompose", "m", "--min-patch-quads", "many"]], ids=" ".join)
def test_argument_errors_are_one_line(args):
    res = run(*args)
    line = one_error(res)
    assert res.stderr.splitlines() == [line] and our_stdout(res) == ""
    assert "usage:" not in res.stderr


def test_help_still_shows_the_usage():
    for args in (["--help"], ["convert", "--help"]):
        res = run(*args)
        assert res.returncode == 0 and our_stdout(res).startswith("usage: python3 -m freecad.quadpatch")
    assert "--iges OUT.igs" in res.stdout


def test_path_to_freecad_libdir_leaves_only_our_output():
    """The README's advice for Debian 13: with the variable set, standard output is ours alone."""
    res = subprocess.run([sys.executable, "-m", "freecad.quadpatch", "--help"], cwd=ROOT, capture_output=True,
                         env=dict(_env(), PATH_TO_FREECAD_LIBDIR=FREECAD_LIBDIR), text=True, timeout=300)
    assert res.returncode == 0 and res.stdout.startswith("usage: python3 -m freecad.quadpatch"), res.stdout


# --- 5. the memory guard -------------------------------------------------------------------------

def _gib_figures(message):
    """The two sizes of a memory message, in bytes: (needed, available)."""
    units = {"GiB": 2**30, "MB": 2**20, "kB": 2**10}
    found = re.findall(r"([\d.]+) (GiB|MB|kB)", message)
    assert len(found) == 2, message
    return [float(v) * units[u] for v, u in found]


def test_the_memory_message_adds_up(monkeypatch):
    free = int(22.3 * 2**30)
    monkeypatch.setattr(pipeline, "available_memory", lambda: free)
    pipeline.check_memory(int(20.0 * 2**30) // pipeline.BYTES_PER_TRIANGLE)      # 20 GiB of 22.3: goes ahead
    with pytest.raises(MeshError) as info:
        pipeline.check_memory(free // pipeline.BYTES_PER_TRIANGLE + 2**20)
    need, have = _gib_figures(str(info.value))
    assert need > have and "22.3 GiB is available" in str(info.value), info.value


def _fake_system(monkeypatch, tmp_path, files, proc):
    """available_memory() on a made-up machine: ``proc`` replaces /proc files, ``files`` are cgroup files."""
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    real = pipeline._read_text
    monkeypatch.setattr(pipeline, "_read_text",
                        lambda path: proc.get(path, "").replace("{T}", str(tmp_path)) if path.startswith("/proc")
                        else real(path))
    return pipeline.available_memory()


GiB = 2**30
MEMINFO = {"/proc/meminfo": f"MemTotal: {64 * GiB // 1024} kB\nMemAvailable: {16 * GiB // 1024} kB\n"}


def test_available_memory_is_memavailable_without_limits(monkeypatch, tmp_path):
    monkeypatch.setattr(resource, "getrlimit", lambda which: (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    assert _fake_system(monkeypatch, tmp_path, {}, MEMINFO) == 16 * GiB


def test_available_memory_takes_a_cgroup_v2_limit_of_an_ancestor(monkeypatch, tmp_path):
    monkeypatch.setattr(resource, "getrlimit", lambda which: (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    files = {"cg2/user.slice/app/memory.max": "max\n", "cg2/user.slice/app/memory.current": "4096\n",
             "cg2/user.slice/memory.max": f"{3 * GiB}\n", "cg2/user.slice/memory.current": f"{GiB}\n",
             "cg2/user.slice/memory.stat": f"anon 1\ninactive_file {GiB // 2}\n"}
    proc = dict(MEMINFO, **{"/proc/self/cgroup": "0::/user.slice/app\n",
                            "/proc/self/mountinfo": "42 32 0:39 / {T}/cg2 rw,relatime - cgroup2 cgroup2 rw\n"})
    assert _fake_system(monkeypatch, tmp_path, files, proc) == 3 * GiB - GiB // 2


def test_available_memory_takes_a_cgroup_v1_limit(monkeypatch, tmp_path):
    monkeypatch.setattr(resource, "getrlimit", lambda which: (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    files = {"cg1/docker/abc/memory.limit_in_bytes": f"{GiB}\n",
             "cg1/docker/abc/memory.usage_in_bytes": f"{GiB // 4}\n",
             "cg1/docker/abc/memory.stat": "total_inactive_file 0\nhierarchical_memory_limit 9223372036854771712\n"}
    proc = dict(MEMINFO, **{"/proc/self/cgroup": "4:memory:/docker/abc\n0::/\n",
                            "/proc/self/mountinfo": "36 32 0:33 / {T}/cg1 rw,relatime - cgroup cgroup rw,memory\n"})
    assert _fake_system(monkeypatch, tmp_path, files, proc) == GiB - GiB // 4


def test_available_memory_takes_the_address_space_ulimit(monkeypatch, tmp_path):
    monkeypatch.setattr(resource, "getrlimit", lambda which: (4 * GiB, resource.RLIM_INFINITY)
                        if which == resource.RLIMIT_AS else (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    proc = dict(MEMINFO, **{"/proc/self/status": f"VmSize:\t{GiB // 1024} kB\nVmData:\t 1000 kB\n"})
    assert _fake_system(monkeypatch, tmp_path, {}, proc) == 3 * GiB


def test_a_ulimit_is_seen_by_a_real_process():
    limit = 3 * GiB
    code = "from freecad.quadpatch.core import pipeline; print(pipeline.available_memory())"
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=_env(), capture_output=True, text=True,
                         timeout=120, preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)))
    assert res.returncode == 0, res.stderr
    assert 0 < int(our_stdout(res)) < limit


def _lying_header_file(tmp_path, announced):
    """A sparse binary STL whose header announces ``announced`` triangles (and whose size agrees)."""
    path = tmp_path / "huge.stl"
    with open(path, "wb") as f:
        f.write(b"binary".ljust(80, b" ") + announced.to_bytes(4, "little"))
        f.truncate(84 + 50 * announced)
    return path


def test_a_header_count_is_refused_before_reading(monkeypatch, tmp_path, capsys):
    from freecad.quadpatch import cli
    path = _lying_header_file(tmp_path, 3_000_000)
    monkeypatch.setattr(meshio, "announced_triangles", lambda p: 3_000_000)
    monkeypatch.setattr(meshio, "read_mesh", lambda p: pytest.fail("the file was read"))
    monkeypatch.setattr(pipeline, "available_memory", lambda: 2 * GiB)
    assert cli.main(["decompose", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("quadpatch: error") == 1 and "3,000,000 triangles" in err and "memory" in err
    assert str(path) in err and "quadpatch: read" not in err
    assert cli.main(["convert", str(path), "-o", str(tmp_path / "o.step")]) == 2
    err = capsys.readouterr().err
    assert "converting it to CAD surfaces" in err and "quadpatch: read" not in err
    assert sorted(os.listdir(tmp_path)) == ["huge.stl"]


def test_a_header_count_larger_than_the_file_is_left_to_the_reader(monkeypatch, tmp_path):
    from freecad.quadpatch.cad.convert import check_announced_memory
    path = tmp_path / "small.stl"
    path.write_bytes(b"x" * 4000)
    monkeypatch.setattr(meshio, "announced_triangles", lambda p: 10**9)
    counts = []
    check_announced_memory(str(path), lambda n, counted: counts.append((n, counted)))
    assert counts == [(1000, "the file's header announces")]


@needs_freecad
def test_a_huge_announced_stl_under_a_ulimit_is_refused_from_its_header(tmp_path):
    limit = 2 * GiB            # room for Python, numpy and FreeCAD, not for 4,000,000 triangles
    path = _lying_header_file(tmp_path, 4_000_000)
    env = dict(_env(), OPENBLAS_NUM_THREADS="1")
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, "-m", "freecad.quadpatch", "decompose", str(path)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300,
                         preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)))
    line = one_error(res)
    assert "4,000,000 triangles" in line and "memory" in line and str(path) in line, line
    need, have = _gib_figures(line)
    assert need > have and have < limit
    assert "quadpatch: read" not in res.stderr and time.monotonic() - t0 < 60


# --- 6. a truthful summary -------------------------------------------------------------------------

@needs_freecad
def test_the_summary_gives_each_file_its_own_size(tmp_path, torus_obj):
    from freecad.quadpatch.cli import _file_size
    step, iges = tmp_path / "a.step", tmp_path / "a.igs"
    res = run("convert", torus_obj, "-o", step, "--iges", iges)
    assert res.returncode == 0, res.stderr
    assert f"; STEP {_file_size(step.stat().st_size)}; IGES {_file_size(iges.stat().st_size)};" in res.stdout
    assert step.read_bytes().startswith(b"ISO-10303-21") and not iges.read_bytes().startswith(b"ISO-10303-21")
