"""All-or-nothing file writing, shared by every writer (CLI reports, STEP, IGES, JSON, PNG).

The data goes to a temporary file in the target's folder, which is renamed
over the target only when complete, so a failure never leaves a partial file.
``tempfile.mkstemp`` creates the temporary file with mode 0600; it is given
the mode an ordinary ``open(path, "w")`` would have (0666 minus the umask)
before the rename, so that outputs are readable by whoever could read any
other file the user writes.
"""
from __future__ import annotations

import os
import tempfile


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


def atomic_write(path, write, suffix=".tmp", empty_message=None):
    """Call ``write(tmp_path)``, give tmp_path the usual mode and rename it to ``path``.

    ``empty_message``: if given, a missing or empty temporary file after
    ``write`` raises ``RuntimeError(empty_message)`` (writers such as
    OpenCASCADE's report failure only by writing nothing).  The temporary file
    is removed on any failure.  Returns ``path``.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"the output folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=".quadpatch-", suffix=suffix, dir=folder)
    os.close(fd)
    try:
        write(tmp)
        if empty_message is not None and (not os.path.exists(tmp) or os.path.getsize(tmp) == 0):
            raise RuntimeError(empty_message)
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_text_atomic(path, text, suffix=".tmp"):
    """Write ``text`` (UTF-8) to ``path`` all or nothing; returns ``path``."""
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    return atomic_write(path, write, suffix)
