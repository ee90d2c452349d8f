"""All-or-nothing file writing, shared by every writer (CLI reports, STEP, IGES, JSON, PNG).

A run's outputs form one :class:`Outputs` transaction: each is written to a
temporary file beside its target, and only when every one of them has been
written are they all renamed into place (:meth:`Outputs.commit`).  On any
failure or interruption the temporaries are removed and every existing file
is left as it was, so a failed run never leaves a partial file and never
destroys the previous run's results.

An output that already exists and is not a regular file (``/dev/null``, a
FIFO, a terminal) is opened and written into instead: renaming over it would
replace the device with a regular file.

``tempfile.mkstemp`` creates the temporary file with mode 0600; it is given
the mode an ordinary ``open(path, "w")`` would have (the existing file's, or
0666 minus the umask) before the rename, so that outputs are readable by
whoever could read any other file the user writes.

:func:`check_outputs` refuses, before any work, an output that would
overwrite an input or another output, or that cannot be written at all.
:func:`signals_as_exceptions` turns SIGINT and SIGTERM into exceptions so
that an interrupted run removes its temporaries too.
"""
from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import stat
import tempfile
import threading

from .core.model import MeshError

#: Below this much free space in an output's file system, a writer that fails
#: without saying why (OpenCASCADE: "Writing of STEP failed") is taken to have
#: found the disk full.
FULL_DISK_BYTES = 1 << 20


def _umask():
    """The process's umask, read without changing it where Linux reports it."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    # Elsewhere the only way is to set it and put it back (briefly racy with threads).
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode():
    """The mode a newly created regular file gets: 0666 & ~umask."""
    return 0o666 & ~_umask()


# --- signals -------------------------------------------------------------------------------------

class Terminated(SystemExit):
    """SIGTERM (what ``kill`` and ``timeout`` send) as an exception, so that cleanup code runs.

    A SystemExit with status 143 (128 + SIGTERM), so that even a caller that
    does not catch it exits as a process killed by SIGTERM would.
    """

    def __init__(self):
        super().__init__(128 + signal.SIGTERM)


class _Deferral(threading.local):
    """The state of _uninterrupted() blocks: how deep, and which signal waits."""

    depth = 0        # > 0: inside _uninterrupted(); a signal waits until it ends
    pending = None   # the signal number that arrived meanwhile


_deferral = _Deferral()


def _raise_for(signum):
    """The exception that stands for signal ``signum`` (KeyboardInterrupt as Python's own SIGINT handler)."""
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated()


def _on_signal(signum, frame):
    """Raise the signal's exception, unless a temporary file is being created, renamed or removed."""
    if _deferral.depth:
        _deferral.pending = signum
        return
    _raise_for(signum)


@contextlib.contextmanager
def _uninterrupted():
    """A block that a signal does not cut short: its exception is raised when the block ends.

    Keeps the list of temporaries true: a temporary is never created without
    being recorded, and the renames of a commit happen all or not at all as
    far as the user's Ctrl-C is concerned.
    """
    _deferral.depth += 1
    try:
        yield
    finally:
        _deferral.depth -= 1
        if _deferral.depth == 0 and _deferral.pending is not None:
            signum, _deferral.pending = _deferral.pending, None
            _raise_for(signum)


@contextlib.contextmanager
def signals_as_exceptions():
    """During the block, SIGINT raises KeyboardInterrupt and SIGTERM raises :class:`Terminated`.

    Python's default SIGTERM kills the process on the spot, leaving its
    temporaries behind; as an exception it unwinds through
    :class:`Outputs`, which removes them.  Only the main thread can set
    handlers (elsewhere this does nothing), and a signal the caller ignores
    (``nohup``, a background job's SIGINT) stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(signum) is not signal.SIG_IGN:
            old[signum] = signal.signal(signum, _on_signal)
    try:
        yield
    finally:
        for signum, handler in old.items():
            signal.signal(signum, handler)


# --- the transaction -----------------------------------------------------------------------------

def _is_special(path):
    """True when ``path`` exists and is neither a regular file nor a folder (a device, a FIFO, a socket)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def _named(exc, path):
    """``exc`` as an OSError that names the user's file (not the temporary) and says it was being written.

    Errors raised by ``write()`` calls carry no file name (ENOSPC from a
    flush), or the temporary's name, which means nothing to the user.
    """
    reason = exc.strerror or str(exc)
    return OSError(exc.errno, f"cannot write this file ({reason})", path)


def _disk_full(folder):
    """True when the file system holding ``folder`` has (almost) no space left."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return False
    return min(st.f_bavail, st.f_bfree) * st.f_frsize < FULL_DISK_BYTES


def _size(path):
    """The size of a written temporary; 0 if the writer removed it (then it wrote nothing)."""
    try:
        return os.path.getsize(path)
    except OSError:
        return 0


def _mode_for(target):
    """The existing file's permission bits (as ``open(path, "w")`` keeps them), else the usual new-file mode."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        return file_mode()


def write_text(path, text):
    """Write ``text`` (UTF-8) to ``path`` as it is (no temporary): the writer the transaction wraps."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


class Outputs:
    """The output files of one run, written all or nothing.

    ``with Outputs() as out: out.write(...); ...``: the block's end renames
    every temporary into place; an exception (KeyboardInterrupt and
    :class:`Terminated` included) removes them all instead, leaving existing
    files untouched.
    """

    def __init__(self):
        self._staged = []     # (temporary, target real path), in writing order

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.commit()
        else:
            self.abort()
        return False

    def write(self, path, write, suffix=".tmp", empty_message=None):
        """Stage one output: ``write(file_path)`` writes it; returns its size in bytes (None: not a regular file).

        ``empty_message``: if given, an empty result raises
        ``RuntimeError(empty_message)`` (writers such as OpenCASCADE's report
        some failures only by writing nothing).  OS errors come out naming
        ``path``; a failure that leaves the disk full comes out as ENOSPC.
        """
        path = os.fspath(path)
        if _is_special(path):
            self._write_into(path, write, suffix)
            return None
        tmp = self._temporary(path, suffix)
        try:
            write(tmp)
        except OSError as exc:
            raise _named(exc, path) from None
        except Exception:
            if _disk_full(os.path.dirname(tmp)):
                raise _named(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), path) from None
            raise
        size = _size(tmp)
        if empty_message is not None and size == 0:
            raise RuntimeError(empty_message)
        return size

    def write_text(self, path, text, suffix=".tmp"):
        """Stage ``text`` (UTF-8) as the output ``path``; returns its size in bytes (None: not a regular file)."""
        return self.write(path, lambda p: write_text(p, text), suffix)

    def _temporary(self, path, suffix):
        """A new empty temporary beside ``path``'s real target (through symbolic links), recorded for commit/abort."""
        target = os.path.realpath(path)
        folder = os.path.dirname(target)
        if not os.path.isdir(folder):
            raise FileNotFoundError(errno.ENOENT, f"the output folder {folder} does not exist", path)
        try:
            with _uninterrupted():
                fd, tmp = tempfile.mkstemp(prefix=".quadpatch-", suffix=suffix, dir=folder)
                os.close(fd)
                self._staged.append((tmp, target))
        except OSError as exc:
            raise _named(exc, path) from None
        return tmp

    @staticmethod
    def _write_into(path, write, suffix):
        """Write a device or FIFO output: produced in a private temporary, then copied into it (no rename).

        The writer never sees the device: OpenCASCADE reports a full
        ``/dev/full`` only as "Writing of STEP failed", Python's copy says ENOSPC.
        """
        with tempfile.TemporaryDirectory(prefix="quadpatch-") as folder:
            tmp = os.path.join(folder, "output" + suffix)
            write(tmp)
            try:
                with open(tmp, "rb") as src, open(path, "wb") as dst:
                    shutil.copyfileobj(src, dst)
            except OSError as exc:
                raise _named(exc, path) from None

    def commit(self):
        """Rename every staged temporary over its target (each keeps the mode an ordinary write would give)."""
        with _uninterrupted():
            for tmp, target in self._staged:
                os.chmod(tmp, _mode_for(target))
            while self._staged:
                tmp, target = self._staged[0]
                os.replace(tmp, target)
                self._staged.pop(0)

    def abort(self):
        """Remove every staged temporary; the targets stay as they were."""
        with _uninterrupted():
            for tmp, _ in self._staged:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
            self._staged = []


def atomic_write(path, write, suffix=".tmp", empty_message=None):
    """Write one output all or nothing (a transaction of one, see :class:`Outputs`); returns ``path``."""
    with Outputs() as out:
        out.write(path, write, suffix, empty_message)
    return path


def write_text_atomic(path, text, suffix=".tmp"):
    """Write ``text`` (UTF-8) to ``path`` all or nothing; returns ``path``."""
    return atomic_write(path, lambda p: write_text(p, text), suffix)


# --- checks before the work ----------------------------------------------------------------------

def same_file(a, b):
    """True when paths ``a`` and ``b`` name one file, by whatever spelling.

    Both existing: the same device and inode (hard and symbolic links,
    ``dir/./../dir/x``).  Otherwise: the same real path (symbolic links
    resolved), which is where a new file would be created.
    """
    try:
        sa, sb = os.stat(a), os.stat(b)
    except OSError:
        return os.path.normcase(os.path.realpath(a)) == os.path.normcase(os.path.realpath(b))
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _is_char_device(path):
    """True for /dev/null and its kind, where two outputs may go without harm."""
    try:
        return stat.S_ISCHR(os.stat(path).st_mode)
    except OSError:
        return False


def _probe(folder):
    """None if a file can be created in ``folder`` (tried: access() is not the whole truth), else why not."""
    with _uninterrupted():       # a Ctrl-C between create and remove would leave the probe behind
        try:
            fd, tmp = tempfile.mkstemp(prefix=".quadpatch-probe-", dir=folder)
        except OSError as exc:
            return exc.strerror or str(exc)
        os.close(fd)
        os.unlink(tmp)
    return None


def _check_writable(label, path):
    """MeshError unless ``path`` can be written.

    That is: an existing writable file or device, or a new file in a folder
    where files can be created (checked before the work, not found out after it).
    """
    try:
        st = os.stat(path)
    except OSError:
        st = None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise MeshError(f"{label} {path}: is a folder")
    if st is not None and not os.access(path, os.W_OK):
        raise MeshError(f"{label} {path}: no permission to write this file")
    if st is not None and not stat.S_ISREG(st.st_mode):
        return                                  # a device or FIFO: written into, its folder does not matter
    folder = os.path.dirname(os.path.realpath(path))
    if not os.path.isdir(folder):
        raise MeshError(f"{label} {path}: the folder {folder} does not exist")
    why = None if os.access(folder, os.W_OK | os.X_OK) else os.strerror(errno.EACCES)
    why = why or _probe(folder)
    if why:
        raise MeshError(f"{label} {path}: cannot create files in the folder {folder} ({why})")


def check_outputs(inputs, outputs):
    """Refuse (MeshError, one line) before any work an output that would destroy an input or another output.

    ``inputs``, ``outputs``: (label, path) pairs, the label naming the path
    in the message (``"--json"``, ``"the input mesh"``); outputs whose path is
    None are absent.  Also refused: an output that cannot be written (a
    folder, a missing or read-only folder).  Two outputs on one character
    device (``-o /dev/null --json /dev/null``) are allowed: it is a sink.
    """
    seen = []
    for label, path in outputs:
        if path is None:
            continue
        path = os.fspath(path)
        for other_label, other in inputs:
            if same_file(path, os.fspath(other)):
                raise MeshError(f"{label} {path} is the same file as {other_label} {os.fspath(other)}; "
                                "refusing to overwrite it")
        for other_label, other in seen:
            if same_file(path, other) and not _is_char_device(path):
                raise MeshError(f"{label} {path} is the same file as {other_label} {other}; "
                                "give each output its own file")
        _check_writable(label, path)
        seen.append((label, path))
