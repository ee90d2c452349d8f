"""Real meshes beyond ../shared/meshes for the benchmark: mechanical parts and scans from CGAL's data.

Why these: the benchmark must show numbers on meshes nobody tuned for.  Debian
ships CGAL's test and demo data (package ``libcgal-demo``, a tarball of OFF
meshes: machined parts, laser scans, a dense CAD fan), so they come from the
same package registry as everything else this project installs, at a fixed
version, with no other network access.

    /usr/bin/python3 benchmarks/realmeshes.py [--dir DIR]     # fetch and list them

``real_meshes()`` returns ``[(name, path)]``, fetching the package once into
``benchmarks/data/`` (git-ignored) with ``apt-get download`` and unpacking only
the meshes listed in :data:`CHOSEN`.  ``subdivided(path, times)`` gives a
bigger mesh from a real one (each triangle split in four at its edge midpoints,
the new vertices pushed onto the smooth surface through the vertex normals), for
the million-triangle rows.
"""
import argparse
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")
PACKAGE = "libcgal-demo"
TARBALL = "usr/share/doc/libcgal-dev/data.tar.gz"

#: name -> (path inside CGAL's data tarball, kind).  Triangle counts are in the benchmark's tables.
CHOSEN = {
    "cgal-mech-holes-shark": ("data/meshes/mech-holes-shark.off", "mechanical part"),
    "cgal-turbine": ("data/meshes/turbine.off", "mechanical part"),
    "cgal-blade": ("data/meshes/blade.off", "mechanical part (scan)"),
    "cgal-fandisk-large": ("data/meshes/fandisk_large.off", "CAD part, finer tessellation"),
    "cgal-armadillo": ("data/meshes/armadillo.off", "scan"),
    "cgal-bunny00": ("data/meshes/bunny00.off", "scan"),
    "cgal-refined-elephant": ("data/meshes/refined_elephant.off", "scan, ~100k triangles"),
}


class Unavailable(RuntimeError):
    """The package could not be fetched here (no apt, no registry); the rows are left out, saying why."""


def _download(folder):
    """Path of the package's .deb, downloaded into folder by apt-get (no root needed)."""
    if shutil.which("apt-get") is None:
        raise Unavailable("apt-get is not available to fetch " + PACKAGE)
    proc = subprocess.run(["apt-get", "download", PACKAGE], cwd=folder, capture_output=True, text=True)
    debs = [f for f in os.listdir(folder) if f.startswith(PACKAGE) and f.endswith(".deb")]
    if not debs:
        raise Unavailable(f"apt-get download {PACKAGE} failed: {(proc.stderr or proc.stdout).strip()[-200:]}")
    return os.path.join(folder, debs[0])


def _unpack(deb, folder):
    """Extract the chosen meshes from the .deb's data tarball into folder."""
    work = tempfile.mkdtemp(dir=folder)
    try:
        subprocess.run(["dpkg-deb", "-x", deb, work], check=True, capture_output=True)
        with tarfile.open(os.path.join(work, TARBALL)) as tar:
            members = {m.name.split("/", 1)[-1] if m.name.startswith("data/data/") else m.name: m
                       for m in tar.getmembers()}
            for name, (inner, _kind) in CHOSEN.items():
                member = members.get(inner) or members.get("data/" + inner)
                if member is None:
                    raise Unavailable(f"{inner} is not in {os.path.basename(deb)}")
                source = tar.extractfile(member)
                with open(os.path.join(folder, name + ".off"), "wb") as out:
                    shutil.copyfileobj(source, out)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def real_meshes(folder=DATA):
    """[(name, path)] of the chosen real meshes, fetched on first use; Unavailable if they cannot be."""
    paths = [(name, os.path.join(folder, name + ".off")) for name in CHOSEN]
    if not all(os.path.isfile(p) for _, p in paths):
        os.makedirs(folder, exist_ok=True)
        deb = _download(folder)
        try:
            _unpack(deb, folder)
        finally:
            os.remove(deb)
    return paths


def _vertex_normals(V, F):
    """(n, 3) unit area-weighted vertex normals of a triangle mesh V (n, 3), F (m, 3)."""
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    vn = np.zeros_like(V)
    for k in range(3):
        np.add.at(vn, F[:, k], fn)
    return vn / np.maximum(np.linalg.norm(vn, axis=1), 1e-300)[:, None]


def subdivide(V, F):
    """One 1-to-4 split: (V', F') with a new vertex per edge on the cubic Hermite curve of its two ends.

    The midpoint is moved by an eighth of the end normals' disagreement along
    the edge, so a smooth surface gets rounder rather than faceted; a crease
    edge (normals far apart) stays straight.
    """
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    keys, inverse = np.unique(e, axis=0, return_inverse=True)
    N = _vertex_normals(V, F)
    a, b = keys[:, 0], keys[:, 1]
    d = V[b] - V[a]
    bend = np.einsum("ij,ij->i", N[a], N[b])
    lift = (np.einsum("ij,ij->i", N[a], d)[:, None] * N[a] - np.einsum("ij,ij->i", N[b], d)[:, None] * N[b]) / 8
    mid = (V[a] + V[b]) / 2 - np.where((bend > 0.7)[:, None], lift, 0.0)
    m = len(F)
    ab, bc, ca = (len(V) + inverse[k * m:(k + 1) * m] for k in range(3))
    f0, f1, f2 = F[:, 0], F[:, 1], F[:, 2]
    F2 = np.concatenate([np.stack([f0, ab, ca], 1), np.stack([ab, f1, bc], 1),
                         np.stack([ca, bc, f2], 1), np.stack([ab, bc, ca], 1)])
    return np.concatenate([V, mid]), F2


def read_off(path):
    """(V (n, 3) float64, F (m, 3) int64) of a triangle OFF file, through the project's own reader."""
    sys.path.insert(0, os.path.dirname(HERE))
    from freecad.quadpatch.meshio import read_mesh
    V, F = read_mesh(path)[:2]
    return np.asarray(V, dtype=float), np.asarray(F, dtype=np.int64)


def write_obj(path, V, F):
    """A plain OBJ (17 significant digits, 1-based faces)."""
    with open(path, "w") as f:
        f.write("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in V.tolist()))
        f.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F.tolist()))


def subdivided(path, times, folder=DATA):
    """Path of an OBJ: the mesh in path split 1-to-4 ``times`` times (made once, then kept)."""
    out = os.path.join(folder, f"{os.path.splitext(os.path.basename(path))[0]}-x{4 ** times}.obj")
    if not os.path.isfile(out):
        V, F = read_off(path)
        for _ in range(times):
            V, F = subdivide(V, F)
        write_obj(out + ".tmp", V, F)
        os.replace(out + ".tmp", out)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default=DATA)
    args = ap.parse_args(argv)
    try:
        for name, path in real_meshes(args.dir):
            print(f"{name}\t{CHOSEN[name][1]}\t{path}")
    except Unavailable as exc:
        print(f"real meshes unavailable: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
