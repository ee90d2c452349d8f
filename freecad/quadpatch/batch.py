"""Batch conversion: many mesh files -> one output folder, on local processes or a Dask cluster.

``python3 -m freecad.quadpatch batch INPUT... --out-dir DIR`` and the macro
call ``freecad.quadpatch.batch(paths, out_dir, ...)`` both land in
:func:`run_batch`.  Each file is converted by the single-file conversion
(:func:`freecad.quadpatch.cad.convert.run_convert`, all or nothing) in a
worker process, so a bad file, or even a crashing one, stops only itself.
Per file the folder gets ``NAME.step`` and ``NAME.json`` (the report
``convert --json`` writes), and for the whole batch ``summary.csv``, one row
per file in sorted input order (:data:`COLUMNS`).

Where the work runs:

* locally: ``concurrent.futures.ProcessPoolExecutor`` with the *spawn*
  start method (FreeCAD is imported in each worker, never in the parent);
  the workers report the stage of their file through a queue for the
  progress bar.  A worker that dies (a crash, the out-of-memory killer)
  breaks the pool: the files it may have held are run again one at a time,
  so that only the file that crashes is marked failed.
* on a Dask cluster (``--scheduler tcp://HOST:PORT``): one task per file
  submitted to ``distributed.Client``, results gathered as they complete;
  the scheduling is Dask's.  Workers must see the same paths (a shared file
  system) and import this package.

Why the module is callable: ``freecad.quadpatch.batch`` names this module as
soon as anything imports it, so the module itself is made callable as
:func:`batch` and the macro spelling works either way.

Ctrl-C (or SIGTERM) stops the running conversions, which remove their
temporary files, writes ``summary.csv`` with the files that finished, and
re-raises; ``--skip-existing`` then resumes the batch.
"""
from __future__ import annotations

import concurrent.futures
import contextlib
import csv
import io
import json
import multiprocessing
import os
import shutil
import signal
import sys
import threading
import time
import types
from concurrent.futures.process import BrokenProcessPool

from .atomic import Terminated, check_outputs, signals_as_exceptions, write_text_atomic
from .core.model import MeshError, Params
from .core.parameters import BY_NAME, DEGREES, cli_help
from .meshfiles import READERS

#: What a folder given as input contributes (case-insensitive, not recursive):
#: the formats of our own readers plus those FreeCAD's Mesh module reads.
MESH_SUFFIXES = tuple(sorted(set(READERS) | {".amf", ".bms", ".smf"}))
SUMMARY_NAME = "summary.csv"
COLUMNS = ("file", "triangles", "patches", "coverage", "faces", "closed", "valid", "seconds", "status", "message")
CONVERTED, SKIPPED, FAILED = "converted", "skipped", "failed"
#: Options of the batch beyond the declared parameters: also write NAME.igs / NAME.png, timings in the JSON.
EXTRA_OPTIONS = ("iges", "png", "timings")
#: How long to wait for a Dask scheduler to answer before giving up.
DASK_CONNECT_SECONDS = 10
#: How often the parent looks at the workers' stage messages while it waits.
POLL_SECONDS = 0.1
FORMAT = "quadpatch-convert/1"


class BatchError(MeshError):
    """The batch cannot start (a missing input, two files of one name, a bad option): one sentence."""


# --------------------------------------------------------------------------- inputs and outputs

def mesh_files(inputs):
    """The files a batch converts: [path as given (joined to its folder)], sorted, each file once.

    A file is taken whatever its extension (the conversion decides); a folder
    contributes its mesh files (:data:`MESH_SUFFIXES`, no subfolders, no
    hidden files).  BatchError for a missing input or when nothing is found.
    """
    found = []
    for given in inputs:
        given = os.fspath(given)
        if os.path.isdir(given):
            found += [os.path.join(given, entry) for entry in sorted(os.listdir(given))
                      if not entry.startswith(".") and entry.lower().endswith(MESH_SUFFIXES)
                      and os.path.isfile(os.path.join(given, entry))]
        elif os.path.exists(given):
            found.append(given)
        else:
            raise BatchError(f"{given}: no such file or folder")
    seen, files = set(), []
    for path in sorted(found):
        real = os.path.realpath(path)
        if real not in seen:
            seen.add(real)
            files.append(path)
    if not files:
        raise BatchError(f"no mesh files ({' '.join(MESH_SUFFIXES)}) in {', '.join(map(os.fspath, inputs))}")
    return files


def output_names(files):
    """Each file's output name (its stem); BatchError when two files would write the same outputs."""
    names, owner = [], {}
    for path in files:
        name = os.path.splitext(os.path.basename(path))[0]
        key = name.casefold()
        if key in owner:
            raise BatchError(f"{owner[key]} and {path} would both write {name}.step and {name}.json; "
                             "rename one, or convert them in separate runs")
        owner[key] = path
        names.append(name)
    return names


def output_paths(out_dir, name, options):
    """{"step", "json", "iges", "png"} paths of one file's outputs (None: not asked for)."""
    base = os.path.join(out_dir, name)
    return {"step": base + ".step", "json": base + ".json",
            "iges": base + ".igs" if options.get("iges") else None,
            "png": base + ".png" if options.get("png") else None}


def _prepared_out_dir(out_dir, files):
    """The output folder as an absolute path, created if missing; BatchError if it cannot hold the outputs."""
    out_dir = os.path.abspath(os.fspath(out_dir))
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise BatchError(f"--out-dir {out_dir}: is a file, not a folder")
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise BatchError(f"--out-dir {out_dir}: cannot create it ({exc.strerror or exc})") from None
    check_outputs([("the input", f) for f in files], [("the summary", os.path.join(out_dir, SUMMARY_NAME))])
    return out_dir


def convert_options(params=None, **values):
    """The per-file options of a batch as a plain dict (it travels to Dask workers), each value checked.

    ``params``: a Params (else built from the core keywords in ``values``);
    other keywords: ``degree`` (1 or 3), ``keep_triangles``, and the booleans
    of :data:`EXTRA_OPTIONS`.  BatchError naming an unknown or bad keyword.
    """
    core = {k: values.pop(k) for k in list(values) if k in BY_NAME and BY_NAME[k].layer == "core"}
    known = set(BY_NAME) | set(EXTRA_OPTIONS)
    unknown = sorted(set(values) - known)
    if unknown:
        raise BatchError(f"unknown batch option {unknown[0]!r}; known: {', '.join(sorted(known))}")
    if params is None:
        params = Params(**core)
    elif core:
        raise BatchError("give either params or the parameters as keywords, not both")
    options = {"params": params.validated().to_dict(), "degree": values.get("degree", BY_NAME["degree"].default),
               "keep_triangles": values.get("keep_triangles", BY_NAME["keep_triangles"].default)}
    if options["degree"] not in DEGREES or isinstance(options["degree"], bool):
        raise BatchError(f"degree must be one of {', '.join(map(str, DEGREES))}, got {options['degree']!r}")
    for key in ("keep_triangles",) + EXTRA_OPTIONS:
        value = options.get(key, values.get(key, False))
        if not isinstance(value, bool):
            raise BatchError(f"{key} must be True or False, got {value!r}")
        options[key] = value
    return options


# --------------------------------------------------------------------------- rows and the summary

def row_from_report(file, report, status, seconds):
    """A summary row (dict of :data:`COLUMNS`) from a conversion report; ``message`` holds its warnings."""
    return {"file": file, "triangles": report.get("triangles"), "patches": report.get("patches"),
            "coverage": report.get("coverage"), "faces": report.get("faces"), "closed": report.get("closed"),
            "valid": report.get("valid"), "seconds": None if seconds is None else round(seconds, 3),
            "status": status, "message": " ".join("; ".join(report.get("warnings") or []).split())}


def failed_row(file, message, seconds):
    """The summary row of a file that did not convert: ``message`` is the one-line reason."""
    row = row_from_report(file, {}, FAILED, seconds)
    row["message"] = " ".join(str(message).split()) or "unknown error"
    return row


def existing_row(task):
    """The row of a file whose outputs all exist (rebuilt from its JSON report), else None: convert it."""
    paths = output_paths(task["out_dir"], task["name"], task["options"])
    if not all(os.path.isfile(p) for p in paths.values() if p):
        return None
    try:
        with open(paths["json"], encoding="utf-8") as fh:
            report = json.load(fh)
    except (OSError, ValueError):
        return None
    if not isinstance(report, dict) or report.get("format") != FORMAT:
        return None
    return row_from_report(task["file"], report, SKIPPED, report.get("seconds_total"))


def _cell(value):
    """A row's value as the CSV holds it: JSON's spelling for booleans, repr for floats, '' for none."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def write_summary(out_dir, rows):
    """Write ``out_dir/summary.csv`` (header :data:`COLUMNS`, one line per row) all or nothing; returns its path."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in COLUMNS])
    return write_text_atomic(os.path.join(out_dir, SUMMARY_NAME), text.getvalue(), ".csv")


# --------------------------------------------------------------------------- the work of one file

#: One conversion at a time per process (a Dask worker may run several tasks in threads; FreeCAD is not
#: made for that).
_CONVERSION_LOCK = threading.Lock()
#: In a local worker process: the queue of messages to the parent ((kind, ...) tuples); None elsewhere.
_messages = None
#: In a local worker process: True once a conversion was interrupted (the batch is stopping).
_stopping = False


def _send(*message):
    if _messages is not None:
        _messages.put(message)


def _failure_message(exc):
    """Why a file failed, in one line, as the convert command would say it."""
    if isinstance(exc, MeshError):
        return str(exc)
    if isinstance(exc, MemoryError):
        return "out of memory; the mesh is too large for this machine"
    if isinstance(exc, ImportError):
        return str(exc)
    if isinstance(exc, OSError):
        text = exc.strerror or str(exc)
        return f"{exc.filename}: {text}" if exc.filename else text
    return f"{type(exc).__name__}: {exc} (a bug or an OpenCASCADE failure)"


def _convert(task):
    """run_convert() on one task, FreeCAD imported here (in the worker) first; returns the report."""
    from .fcenv import load_freecad
    load_freecad()                      # FreeCAD before Part, in this process
    from .cad.convert import run_convert
    paths = output_paths(task["out_dir"], task["name"], task["options"])
    options = task["options"]
    index = task["index"]
    return run_convert(task["mesh"], paths["step"], iges_path=paths["iges"], json_path=paths["json"],
                       png_path=paths["png"], params=Params(**options["params"]).validated(),
                       degree=options["degree"], keep_triangles=options["keep_triangles"],
                       progress=lambda stage, fraction: _send("stage", index, stage, fraction),
                       timings=options["timings"])


def convert_one(task):
    """Convert one file of a batch (in a worker process or a Dask worker); returns its summary row.

    ``task``: {"index", "file" (as the user gave it), "mesh" (absolute),
    "name", "out_dir" (absolute), "options" (:func:`convert_options`)}.
    A file that cannot be converted gives a failed row, never an exception;
    an interruption (KeyboardInterrupt, Terminated) propagates after the
    conversion has removed its temporaries.
    """
    global _stopping
    with _CONVERSION_LOCK, signals_as_exceptions():
        if _stopping:                 # interrupted before: take no more work (the executor queues some ahead)
            raise KeyboardInterrupt
        _send("start", task["index"], os.getpid())
        t0 = time.perf_counter()
        try:
            report = _convert(task)
        except (KeyboardInterrupt, Terminated):
            _stopping = _messages is not None
            raise
        except Exception as exc:      # a bad file stops only itself
            message = _failure_message(exc).replace(task["mesh"], task["file"])
            return failed_row(task["file"], message, time.perf_counter() - t0)
        return row_from_report(task["file"], report, CONVERTED, report.get("seconds_total"))


def _exit_quietly(signum, frame):
    """An idle worker's Ctrl-C: leave at once (it holds no temporary), without a traceback."""
    os._exit(128 + signum)


def _start_worker(messages):
    """Initializer of a local worker process: keep the parent's queue, say which process this is."""
    global _messages
    _messages = messages
    signal.signal(signal.SIGINT, _exit_quietly)
    _send("pid", os.getpid())


# --------------------------------------------------------------------------- progress

class Progress:
    """A batch's progress on a stream (stderr): a one-line bar redrawn in place on a terminal, else plain lines.

    The bar shows files done of all, failures, and the stage of each file
    being converted; plain lines say when a file starts and how it ended.
    """

    def __init__(self, stream=None, tty=None):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.names, self.running = {}, {}
        self.total = self.done = self.failed = 0

    def begin(self, tasks):
        self.names = {t["index"]: os.path.basename(t["file"]) for t in tasks}
        self.total = len(tasks)
        self._draw()

    def started(self, index):
        self.running[index] = "starting"
        if not self.tty:
            self._line(f"quadpatch: {self.names[index]} ...")
        self._draw()

    def note(self, text):
        self._line(f"quadpatch: {text}")
        self._draw()

    def stage(self, index, stage, fraction):
        self.running[index] = stage if fraction <= 0 else f"{stage} {fraction:.0%}"
        self._draw()

    def finished(self, index, row):
        self.running.pop(index, None)
        self.done += 1
        self.failed += row["status"] == FAILED
        how = {CONVERTED: f"converted ({row['seconds']} s)", SKIPPED: "skipped (its outputs exist)"}
        text = how.get(row["status"], f"failed: {row['message']}")
        if not self.tty or row["status"] == FAILED:
            self._line(f"quadpatch: [{self.done}/{self.total}] {self.names[index]}: {text}")
        self._draw()

    def close(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()

    def _line(self, text):
        self.stream.write(("\r\x1b[K" if self.tty else "") + text + "\n")
        self.stream.flush()

    def _draw(self):
        if not self.tty:
            return
        width = 20
        filled = width * self.done // max(self.total, 1)
        text = f"quadpatch: [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} files"
        text += f", {self.failed} failed" if self.failed else ""
        text += "".join(f" | {self.names[i]}: {s}" for i, s in sorted(self.running.items()))
        columns = shutil.get_terminal_size((100, 20)).columns
        self.stream.write("\r\x1b[K" + text[:max(columns - 1, 20)])
        self.stream.flush()


class Silent(Progress):
    """No progress shown (the macro call's default)."""

    def __init__(self):
        super().__init__(stream=io.StringIO(), tty=False)


# --------------------------------------------------------------------------- local processes

def _worker_python():
    """The interpreter for spawned workers: this one, unless this process is FreeCAD itself (its GUI)."""
    if os.path.basename(sys.executable).startswith("python"):
        return None
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    candidate = os.path.join(sys.exec_prefix, "bin", version)
    found = candidate if os.path.isfile(candidate) else shutil.which(version)
    if not found:
        raise BatchError(f"cannot find {version} to run the worker processes (this is {sys.executable})")
    return found


@contextlib.contextmanager
def _interrupts_ignored():
    """A block that a second Ctrl-C does not cut short (the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


class _Round:
    """One ProcessPoolExecutor over some tasks: runs them, records rows, returns those a dying worker lost."""

    def __init__(self, context, messages, tasks, width, display, record):
        self.context, self.messages, self.tasks, self.width = context, messages, tasks, width
        self.display, self.record = display, record
        self.started, self.pids, self.lost = set(), set(), []
        self.taken = set()              # the futures whose rows are recorded

    def run(self):
        """Convert the tasks; returns (lost tasks, indices of the tasks that had started)."""
        pool = concurrent.futures.ProcessPoolExecutor(max_workers=self.width, mp_context=self.context,
                                                      initializer=_start_worker, initargs=(self.messages,))
        futures = {}
        try:
            futures = {pool.submit(convert_one, t): t for t in self.tasks}
            pending = set(futures)
            while pending:
                done, pending = concurrent.futures.wait(pending, POLL_SECONDS, concurrent.futures.FIRST_COMPLETED)
                self._take(done, futures)
            pool.shutdown(wait=True)
        except BaseException as exc:     # Ctrl-C, SIGTERM: stop the workers, keep what finished
            with _interrupts_ignored():
                self._stop(pool, futures, exc)
            raise
        return self.lost, self.started

    def _read_messages(self, show=True):
        while not self.messages.empty():
            kind, *rest = self.messages.get()
            if kind == "pid":
                self.pids.add(rest[0])
            elif kind == "start":
                self.started.add(rest[0])
                if show:
                    self.display.started(rest[0])
            elif show and rest[0] in self.started:
                self.display.stage(*rest)

    def _take(self, done, futures, show=True):
        self._read_messages(show)
        for future in sorted(done - self.taken, key=lambda f: futures[f]["index"]):
            task = futures[future]
            self.taken.add(future)
            try:
                row = future.result()
            except BrokenProcessPool:
                self.lost.append(task)
                continue
            except Exception as exc:
                row = failed_row(task["file"], f"{type(exc).__name__}: {exc}", None)
            self.record(task, row)

    def _stop(self, pool, futures, exc):
        """Pass the interruption on to the workers, wait for them, record the files that finished meanwhile."""
        self._read_messages(show=False)
        signum = signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT
        for pid in self.pids:
            with contextlib.suppress(OSError):
                os.kill(pid, signum)
        pool.shutdown(wait=False, cancel_futures=True)
        pending = set(futures)
        while pending:
            done, pending = concurrent.futures.wait(pending, POLL_SECONDS)
            self._read_messages(show=False)
        for future in sorted(set(futures) - self.taken, key=lambda f: futures[f]["index"]):
            if not future.cancelled() and future.exception() is None:
                self.taken.add(future)
                self.record(futures[future], future.result())
        pool.shutdown(wait=True)


def run_locally(tasks, jobs, display, record):
    """Convert ``tasks`` on ``jobs`` local worker processes; ``record(task, row)`` takes each file's row.

    When a worker dies, every file it may have been converting is run again
    alone; a file whose worker dies while it runs alone is marked failed.
    """
    context = multiprocessing.get_context("spawn")
    python = _worker_python()
    if python:
        context.set_executable(python)
    messages = context.SimpleQueue()
    wide, alone = list(tasks), []
    while wide or alone:
        if alone:
            group, width, alone = alone, 1, []
        else:
            group, width, wide = wide, max(1, min(jobs, len(wide))), []
        lost, started = _Round(context, messages, group, width, display, record).run()
        crashed = [t for t in lost if t["index"] in started]
        waiting = [t for t in lost if t["index"] not in started]
        if not crashed:
            for task in lost:
                record(task, failed_row(task["file"], "the worker process could not start", None))
        elif width == 1:
            for task in crashed:
                record(task, failed_row(task["file"], "the process converting it died (a crash, or the "
                                        "system ran out of memory)", None))
            alone = waiting
        else:
            alone, wide = crashed, waiting


# --------------------------------------------------------------------------- Dask

def dask_client(address):
    """A ``distributed.Client`` of the scheduler at ``address``; BatchError without distributed,
    ConnectionError (one line) when the scheduler does not answer."""
    try:
        import distributed
    except ImportError:
        raise BatchError("--scheduler needs Dask's distributed package (Debian: apt-get install "
                         "python3-distributed)") from None
    try:
        return distributed.Client(address, timeout=DASK_CONNECT_SECONDS)
    except (OSError, ValueError, TypeError) as exc:
        raise ConnectionError(f"cannot reach the Dask scheduler at {address} ({' '.join(str(exc).split())})") \
            from None


def run_on_dask(tasks, client, record):
    """Convert ``tasks`` on the Dask cluster of ``client``: one task per file, rows recorded as they complete.

    The paths are absolute, so the workers must see the same files (a shared
    file system).  A task that fails on the cluster (a worker killed) gives
    a failed row.  Interrupted, the tasks are released: those not started
    are dropped, those running end on their own (Dask cannot stop them; their
    outputs still appear whole or not at all).
    """
    import distributed
    futures = {}
    try:
        futures = {client.submit(convert_one, task, pure=False): task for task in tasks}
        for future in distributed.as_completed(list(futures)):
            task = futures[future]
            try:
                row = future.result()
            except Exception as exc:
                row = failed_row(task["file"], f"the Dask task failed: {type(exc).__name__}: {exc}", None)
            record(task, row)
    finally:
        futures.clear()        # released: the scheduler drops the tasks that no one waits for any more


# --------------------------------------------------------------------------- the batch

def default_jobs():
    """The number of processors this process may use (os.sched_getaffinity where there is one)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def run_batch(paths, out_dir, options, jobs=None, scheduler=None, skip_existing=False, display=None):
    """Convert every mesh file of ``paths`` (files or folders) into ``out_dir``; returns the summary rows.

    ``options``: :func:`convert_options`.  ``jobs``: local processes
    (default: every processor this process may use); ``scheduler``: a Dask
    scheduler's address instead.  ``summary.csv`` is written at the end, and
    also when the run is interrupted (with the files that finished) before
    the KeyboardInterrupt or Terminated goes on.  BatchError (before any
    work) for a missing input, two inputs of one name, or a bad output folder.
    """
    files = mesh_files(paths)
    names = output_names(files)
    client = dask_client(scheduler) if scheduler else None
    try:
        return _run_tasks(files, names, out_dir, options, jobs, client, skip_existing, display)
    finally:
        if client is not None:
            client.close()


def _run_tasks(files, names, out_dir, options, jobs, client, skip_existing, display):
    """run_batch() once the inputs are known and the cluster (if any) reached."""
    out_dir = _prepared_out_dir(out_dir, files)
    tasks = [{"index": i, "file": f, "mesh": os.path.abspath(f), "name": n, "out_dir": out_dir, "options": options}
             for i, (f, n) in enumerate(zip(files, names))]
    display = display if display is not None else Silent()
    rows = {}

    def record(task, row):
        rows[task["index"]] = row
        display.finished(task["index"], row)

    display.begin(tasks)
    todo = []
    for task in tasks:
        row = existing_row(task) if skip_existing else None
        if row:
            record(task, row)
        else:
            todo.append(task)
    try:
        if todo and client is not None:
            display.note(f"{len(todo)} files sent to the Dask scheduler at {client.scheduler.address}")
            run_on_dask(todo, client, record)
        elif todo:
            run_locally(todo, jobs or default_jobs(), display, record)
    finally:
        display.close()
        write_summary(out_dir, [rows[i] for i in sorted(rows)])
    return [rows[i] for i in sorted(rows)]


def batch(paths, out_dir, jobs=None, scheduler=None, skip_existing=False, progress=False, **convert_params):
    """Convert many mesh files into ``out_dir`` (the macro call); returns the summary rows (dicts).

    ``paths``: a file or folder, or a list of them (a folder: its mesh files,
    not its subfolders).  ``convert_params``: the parameters (``q_max``,
    ``method``, ..., ``degree``, ``keep_triangles``) and ``iges``, ``png``,
    ``timings`` (booleans).  ``progress=True`` shows progress on stderr.
    Each row has the keys of :data:`COLUMNS`; a file that failed has status
    "failed" and its reason in "message".  BatchError (a MeshError) before
    any work for bad arguments.
    """
    if isinstance(paths, (str, bytes, os.PathLike)):
        paths = [paths]
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise BatchError(f"jobs must be a whole number >= 1, got {jobs!r}")
    options = convert_options(**convert_params)
    return run_batch(list(paths), out_dir, options, jobs=jobs, scheduler=scheduler, skip_existing=skip_existing,
                     display=Progress() if progress else None)


class _CallableModule(types.ModuleType):
    """This module, callable as :func:`batch` (see the module's docstring)."""

    def __call__(self, *args, **kwargs):
        return batch(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule


# --------------------------------------------------------------------------- the command line

def _jobs(text):
    """--jobs N: a whole number >= 1."""
    import argparse
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}")
    return value


def add_arguments(p):
    """The batch subcommand's own options (the core options are the caller's to add)."""
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help=f"mesh files, or folders whose mesh files ({' '.join(MESH_SUFFIXES)}; not subfolders) "
                        "are converted; all are done in sorted order")
    p.add_argument("--out-dir", required=True, metavar="DIR",
                   help="folder for NAME.step, NAME.json and summary.csv (created if missing); two inputs of "
                        "one NAME are refused")
    p.add_argument("--jobs", type=_jobs, default=None, metavar="N",
                   help=f"local worker processes (default: every processor, here {default_jobs()})")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on the Dask cluster of this scheduler (tcp://HOST:PORT) instead")
    p.add_argument("--skip-existing", action="store_true",
                   help="skip a file whose outputs exist (its row comes from its JSON): resumes a batch")
    p.add_argument("--iges", action="store_true", help="also write NAME.igs")
    p.add_argument("--png", action="store_true", help="also draw NAME.png")
    p.add_argument("--degree", type=int, choices=DEGREES, default=BY_NAME["degree"].default,
                   help=cli_help(BY_NAME["degree"]))
    p.add_argument("--no-triangles", action="store_true", help=cli_help(BY_NAME["keep_triangles"]))


def run_command(args, params):
    """The batch subcommand: exit 0 when every file converted (or was skipped), 1 naming those that failed.

    Ctrl-C: 130, SIGTERM: 143, after summary.csv lists the files that finished.
    """
    if args.jobs and args.scheduler:
        raise BatchError("--jobs and --scheduler exclude each other (the cluster has its own workers)")
    options = convert_options(params, degree=args.degree, keep_triangles=not args.no_triangles,
                              iges=args.iges, png=args.png, timings=args.timings)
    display = Progress()
    summary = os.path.join(os.path.abspath(args.out_dir), SUMMARY_NAME)
    try:
        rows = run_batch(args.inputs, args.out_dir, options, jobs=args.jobs, scheduler=args.scheduler,
                         skip_existing=args.skip_existing, display=display)
    except (KeyboardInterrupt, Terminated) as exc:
        print(f"quadpatch: {'terminated' if isinstance(exc, Terminated) else 'interrupted'}: {display.done} of "
              f"{display.total} files finished, listed in {summary}; run again with --skip-existing to resume",
              file=sys.stderr)
        return 128 + (signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)
    counts = {s: sum(r["status"] == s for r in rows) for s in (CONVERTED, SKIPPED, FAILED)}
    print(f"batch: {len(rows)} files: {counts[CONVERTED]} converted, {counts[SKIPPED]} skipped, "
          f"{counts[FAILED]} failed; summary in {summary}", flush=True)
    failed = [r["file"] for r in rows if r["status"] == FAILED]
    if failed:
        print(f"quadpatch: error: {len(failed)} of {len(rows)} files failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
