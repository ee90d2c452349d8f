"""decompose(): the checks the paper omits, then the paper's or the improved
method (core/paper, core/improved) on the shared mesh stages (topology,
quality), timed, and the result with its statistics."""
from __future__ import annotations

import gc
import os
import time
from collections.abc import Mapping
from contextlib import contextmanager
from typing import Callable, Optional

import numpy as np

from .improved import improved_patches
from .model import PARAM_NAMES, Decomposition, MeshError, Params, shown
from .paper import paper_patches
from .quality import candidate_quads
from .topology import build_topology, check_input

Progress = Optional[Callable[[str, float], None]]


def make_params(params=None, **overrides) -> Params:
    """Checked Params from a Params, a dict or None, with keyword overrides on top.

    Anything wrong -- an unknown name, a value of the wrong kind or out of
    range -- raises MeshError naming the parameter, never TypeError, so that
    a caller catches one exception for every bad input.
    """
    if params is None:
        values = {}
    elif isinstance(params, Params):
        values = params.to_dict()
    elif isinstance(params, Mapping):
        values = dict(params)
    else:
        raise MeshError(f"params must be a Params or a dict, got {type(params).__name__}")
    values.update(overrides)
    unknown = [key for key in values if key not in PARAM_NAMES]
    if unknown:
        raise MeshError(f"unknown parameter {shown(unknown[0])}; the parameters are {', '.join(PARAM_NAMES)}")
    return Params(**values).validated()


# Peak memory of the core per input triangle, with its margin: measured by the
# benchmark at 1.3 kB (1,000,000 triangles: 1.3 GB).  The guard compares this
# budget directly with the available memory (no further factor), so that its
# message adds up.
BYTES_PER_TRIANGLE = 2000

#: A cgroup limit at or above this is no limit (cgroup v1 writes 2**63 - 4096).
_NO_LIMIT = 1 << 60


def _read_text(path):
    """A /proc or /sys file's text, or "" where it is absent (another system, no cgroup, no permission)."""
    try:
        with open(path) as f:
            return f.read()
    except OSError:
        return ""


def _limit(value):
    """``value``, or None where it means "no limit"."""
    return value if value is not None and value < _NO_LIMIT else None


def _field_bytes(path, key, scale=1):
    """The number after ``key`` in a ``key value`` file (/proc/meminfo, memory.stat) times ``scale``, or None."""
    for line in _read_text(path).splitlines():
        parts = line.replace(":", " ").split()
        if len(parts) >= 2 and parts[0] == key and parts[1].isdigit():
            return int(parts[1]) * scale
    return None


def _file_bytes(path):
    """The number in a one-number file (memory.max, memory.limit_in_bytes), or None ('max', absent, no limit)."""
    text = _read_text(path).strip()
    return _limit(int(text)) if text.isdigit() else None


def _least(values):
    """The least of the values that are known (not None), or None."""
    known = [v for v in values if v is not None]
    return min(known) if known else None


def _cgroup_folders():
    """(version, folder, mount point) of this process's memory cgroups (v2 and v1) as mounted here.

    /proc/self/cgroup gives the path from the hierarchy's root; a container
    that mounts only its own cgroup shows it at the mount point itself.
    """
    paths = {}
    for line in _read_text("/proc/self/cgroup").splitlines():
        hid, controllers, path = (line.split(":", 2) + ["", ""])[:3]
        if hid == "0":
            paths[2] = path
        elif "memory" in controllers.split(","):
            paths[1] = path
    found = []
    for line in _read_text("/proc/self/mountinfo").splitlines():
        parts = line.split()
        rest = parts[parts.index("-") + 1:] if "-" in parts else [""]
        version = {"cgroup2": 2, "cgroup": 1 if "memory" in rest[-1].split(",") else 0}.get(rest[0], 0)
        if version in paths:
            root, mount = parts[3], parts[4]
            rel = os.path.relpath(paths[version], root) if paths[version].startswith(root) else "."
            folder = os.path.normpath(os.path.join(mount, rel))
            found.append((version, folder if os.path.isdir(folder) else mount, mount))
    return found


def _cgroup_left(limit, used, cache):
    """What a cgroup limit leaves: the limit minus the usage, less the page cache the kernel can drop."""
    if limit is None:
        return None
    return limit - max(0, (used or 0) - (cache or 0))


def _cgroup_v2_left(folder, mount):
    """The least that this cgroup v2 or any of its ancestors up to the mount leaves (each limit binds)."""
    lefts = []
    while True:
        lefts.append(_cgroup_left(_file_bytes(os.path.join(folder, "memory.max")),
                                  _file_bytes(os.path.join(folder, "memory.current")),
                                  _field_bytes(os.path.join(folder, "memory.stat"), "inactive_file")))
        if len(folder) <= len(mount):
            return _least(lefts)
        folder = os.path.dirname(folder)


def _cgroup_v1_left(folder):
    """What a cgroup v1 memory limit leaves (its memory.stat gives the ancestors' least limit too)."""
    stat_file = os.path.join(folder, "memory.stat")
    limit = _least([_file_bytes(os.path.join(folder, "memory.limit_in_bytes")),
                    _limit(_field_bytes(stat_file, "hierarchical_memory_limit"))])
    return _cgroup_left(limit, _file_bytes(os.path.join(folder, "memory.usage_in_bytes")),
                        _field_bytes(stat_file, "total_inactive_file"))


def _rlimit_left():
    """What the ulimits leave: RLIMIT_AS minus the address space in use, RLIMIT_DATA minus the data segment."""
    try:
        import resource
    except ImportError:        # not on Windows
        return None
    lefts = []
    for which, key in ((resource.RLIMIT_AS, "VmSize"), (resource.RLIMIT_DATA, "VmData")):
        soft = resource.getrlimit(which)[0]
        if soft != resource.RLIM_INFINITY and soft >= 0:
            lefts.append(soft - (_field_bytes("/proc/self/status", key, 1024) or 0))
    return _least(lefts)


def available_memory():
    """Bytes this process can still get, or None if nothing is known.

    The least of the machine's MemAvailable, what the process's cgroup
    limits leave (v2 memory.max and its ancestors', v1 limit_in_bytes) and
    what its ulimits leave (``ulimit -v``, ``ulimit -d``): in a container or
    under a ulimit, MemAvailable alone would promise memory the process
    cannot have, and the kernel would kill it hours into the work.
    """
    lefts = [_field_bytes("/proc/meminfo", "MemAvailable", 1024), _rlimit_left()]
    for version, folder, mount in _cgroup_folders():
        lefts.append(_cgroup_v2_left(folder, mount) if version == 2 else _cgroup_v1_left(folder))
    left = _least(lefts)
    return None if left is None else max(0, left)


def _size(nbytes):
    """A byte count for a message: GiB, MiB or kB with enough digits to tell two figures apart."""
    if nbytes >= 2**30:
        return f"{nbytes / 2**30:.1f} GiB"
    if nbytes >= 2**20:
        return f"{nbytes / 2**20:.0f} MB"
    return f"{nbytes / 2**10:.0f} kB"


def check_memory(ntri, bytes_per_triangle=BYTES_PER_TRIANGLE, what="decomposing it", counted="the mesh has"):
    """Refuse up front (MeshError) a mesh that would exhaust the memory this process can have.

    ``bytes_per_triangle`` is the whole budget, margin included, compared
    directly with :func:`available_memory`: the message's two figures are
    the two compared.  ``counted`` says where ``ntri`` comes from (a file's
    header, before the file is read: "the file announces").
    """
    free = available_memory()
    need = ntri * bytes_per_triangle
    if free is not None and need > free:
        raise MeshError(f"{counted} {ntri:,} triangles; {what} needs about {_size(need)} of memory; "
                        f"only {_size(free)} is available")


@contextmanager
def gc_paused():
    """Python's cyclic garbage collector paused for the block, for the whole
    process, and restored as it was (also on an exception).

    The core makes millions of small lists and tuples but no reference
    cycles, so the collector's passes over them find nothing and only cost
    time (a measurable share of the improved method's on the bunny).  That holds
    only while the core makes no cycles: a recursive closure, or an object
    holding its own bound method, would stay in memory until the collector
    runs again.  A test checks that decompose() leaves nothing for it.
    """
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


def decompose(vertices, triangles, params=None, progress: Progress = None, **overrides) -> Decomposition:
    """Decompose a triangle mesh into quadrangulated patches.

    vertices: (N, 3) numbers; triangles: (M, 3) vertex indices.  ``params``
    (a :class:`Params` or a dict) and keyword overrides such as ``q_max=...``
    select the method; no parameters means the paper's defaults.  The
    caller's arrays are never modified; the result's indices refer to them.
    ``progress(stage, fraction)`` is called as stages finish.

    Raises :class:`MeshError` (a ``ValueError``) for input it cannot use.

    Runs under :func:`gc_paused`: the whole process (the GUI's other threads
    too) goes without cyclic garbage collection for the second or so this
    takes, which the core can afford because it makes no reference cycles.
    """
    with gc_paused():
        return _decompose(vertices, triangles, params, progress, overrides)


def _decompose(vertices, triangles, params, progress, overrides):
    p = make_params(params, **overrides)
    seconds = {}
    clock = time.perf_counter()

    def lap(stage, fraction):
        nonlocal clock
        now = time.perf_counter()
        seconds[stage] = round(now - clock, 6)
        clock = now
        if progress is not None:
            progress(stage, fraction)

    v, t = check_input(vertices, triangles)
    check_memory(len(t))
    topo = build_topology(v, t)
    lap("topology", 0.15)

    improved = p.method == "improved"
    cand = candidate_quads(topo, p.q_max, p.phi_min, p.phi_floor if improved else None)
    lap("quality", 0.25)

    method_patches = improved_patches if improved else paper_patches
    patches, extra = method_patches(topo, cand, p, lap)
    if p.min_patch_quads > 1:
        patches = [q for q in patches if q.quads >= p.min_patch_quads]
    return _result(v, t, p, topo, cand, patches, extra, seconds)


def _result(v, t, p, topo, cand, patches, extra, seconds):
    # Largest first, then by first covered triangle: a stable, documented order.
    patches.sort(key=lambda q: (-q.quads, int(q.triangles.min())))
    m = len(t)
    covered = np.zeros(m, dtype=bool)
    for q in patches:
        covered[q.triangles] = True
    leftover = np.flatnonzero(~covered)
    degenerate = np.flatnonzero(~topo.valid)
    ncov = int(covered.sum())
    stats = {
        "triangles": int(m),
        "vertices": int(len(v)),
        "welded_vertices": int(len(topo.rep)),
        "degenerate_triangles": int(len(degenerate)),
        "candidate_pairs": int(cand.considered),
        "candidate_quads": int(len(cand.q)),
        "quads_formed": int(sum(q.quads for q in patches)),
        "patches": int(len(patches)),
        "patches_ge2_quads": int(sum(1 for q in patches if q.quads >= 2)),
        "patches_1x1": int(sum(1 for q in patches if q.quads == 1)),
        "periodic_patches": int(sum(1 for q in patches if any(q.periodic))),
        "covered_triangles": ncov,
        "leftover_triangles": int(len(leftover)),
        "coverage": ncov / m,
        "largest_patch": [int(x) for x in max((q.shape for q in patches), key=lambda s: s[0] * s[1], default=(0, 0))],
        "cad_faces": int(len(patches) + len(leftover) - len(degenerate)),
        **extra,
        "seconds": seconds,
        "seconds_total": round(sum(seconds.values()), 6),
    }
    # Triangles as used: each corner is the representative input vertex of its
    # position, so that patch grids and triangles speak of the same vertices
    # even where the input has duplicate points (seams of OBJ/STL files).
    used = topo.rep[topo.given]
    return Decomposition(vertices=v, triangles=used, params=p, patches=patches,
                         leftover_triangles=leftover, degenerate_triangles=degenerate, stats=stats)
