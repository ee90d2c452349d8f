"""Test meshes whose right decomposition is known in advance, plus a tiny OBJ reader.

Every generator returns ``(vertices float64 (N,3), triangles int64 (M,3))`` and
is deterministic for a given seed, so a failing property test can be replayed.
numpy only: the core's tests and benchmarks must run without FreeCAD.

Grid convention shared by every structured generator (grid, curved_grid,
cylinder, torus, sphere_uv, big_grid, fig6): the mesh is built from quads, and
triangles ``2k`` and ``2k+1`` are the two halves of quad ``k`` (quads in
row-major order; in sphere_uv the pole fans follow the quads).  Tests can
therefore say exactly which quads and patches a correct decomposition should
find.  Triangles are consistently oriented (normals outward on closed meshes,
+z on height fields) until :func:`shuffle` scrambles them.

``diagonals`` picks the diagonal that splits each quad (i, j):
``"same"`` always corner (i, j)-(i+1, j+1), ``"alternate"`` a checkerboard,
``"random"`` a coin flip per quad drawn from ``seed``.
"""
from __future__ import annotations

import math
import os

import numpy as np

DIAGONALS = ("random", "same", "alternate")


# --------------------------------------------------------------------------- quads -> triangles

def _diagonal_flags(rows, cols, diagonals, seed):
    """True where quad (i, j) is split along its (i, j+1)-(i+1, j) diagonal."""
    if diagonals == "same":
        return np.zeros((rows, cols), dtype=bool)
    if diagonals == "alternate":
        return (np.add.outer(np.arange(rows), np.arange(cols)) % 2).astype(bool)
    if diagonals == "random":
        return np.random.default_rng(seed).random((rows, cols)) < 0.5
    raise ValueError(f"diagonals must be one of {', '.join(DIAGONALS)}, got {diagonals!r}")


def _split_quads(index, diagonals, seed):
    """Two triangles per cell of the vertex-index grid ``index`` ((R+1, C+1)).

    Cell (i, j) is a=index[i, j], b=index[i, j+1], c=index[i+1, j+1],
    d=index[i+1, j]; its triangles are (a, b, c), (a, c, d) or (a, b, d),
    (b, c, d), counter-clockwise when rows go along +y and columns along +x.
    Written to fill one preallocated array so that big grids need no
    per-triangle temporaries.
    """
    rows, cols = index.shape[0] - 1, index.shape[1] - 1
    flip = _diagonal_flags(rows, cols, diagonals, seed)
    a, b = index[:-1, :-1], index[:-1, 1:]
    c, d = index[1:, 1:], index[1:, :-1]
    tri = np.empty((rows, cols, 2, 3), dtype=np.int64)
    tri[:, :, 0, 0] = a
    tri[:, :, 0, 1] = b
    tri[:, :, 0, 2] = np.where(flip, d, c)
    tri[:, :, 1, 0] = np.where(flip, b, a)
    tri[:, :, 1, 1] = c
    tri[:, :, 1, 2] = d
    return tri.reshape(-1, 3)


def _check_counts(**counts):
    for name, value in counts.items():
        if int(value) != value or value < 1:
            raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")


# --------------------------------------------------------------------------- open sheets

def grid(m, n, diagonals="random", seed=0, height=None, spacing=(1.0, 1.0)):
    """Height-field sheet of m rows by n columns of quads.

    Vertex (i, j) has index ``i*(n+1) + j`` and sits at x = j*spacing[0],
    y = i*spacing[1], z = height(x, y) (numpy arrays in, array out) or 0.
    Planar with unit spacing, every quad is a unit square, so the whole sheet
    is one patch with any choice of diagonals.
    """
    _check_counts(m=m, n=n)
    index = np.arange((m + 1) * (n + 1), dtype=np.int64).reshape(m + 1, n + 1)
    vertices = np.zeros(((m + 1) * (n + 1), 3), dtype=np.float64)
    xy = vertices[:, :2].reshape(m + 1, n + 1, 2)
    xy[:, :, 0] = np.arange(n + 1, dtype=np.float64)[None, :] * spacing[0]
    xy[:, :, 1] = np.arange(m + 1, dtype=np.float64)[:, None] * spacing[1]
    if height is not None:
        vertices[:, 2] = np.asarray(height(vertices[:, 0], vertices[:, 1]), dtype=np.float64)
    return vertices, _split_quads(index, diagonals, seed)


CURVED_KINDS = ("saddle", "paraboloid", "wave")


def curved_grid(m, n, kind="saddle", bend=0.3, diagonals="random", seed=0):
    """A unit-spaced :func:`grid` lifted onto a curved sheet whose steepest slope is ``bend``.

    With X, Y measured from the sheet's centre and L = max(m, n):
    saddle z = bend/L*(X^2 - Y^2), paraboloid z = bend/L*(X^2 + Y^2),
    wave z = bend*L/(2*pi)*sin(2*pi*X/L)*cos(2*pi*Y/L) (one wave across;
    its slope reaches ``bend`` along the axes).  The sheet's curvature
    shrinks as it gets finer, so every quad stays close to a rectangle
    (corner angles within about atan(bend) of 90 degrees) and neighbours stay
    nearly coplanar: with the default bend a correct decomposition is one
    patch at any resolution.
    """
    if kind not in CURVED_KINDS:
        raise ValueError(f"kind must be one of {', '.join(CURVED_KINDS)}, got {kind!r}")
    _check_counts(m=m, n=n)
    size = float(max(m, n))

    def height(x, y):
        X = x - n / 2.0
        Y = y - m / 2.0
        if kind == "saddle":
            return bend / size * (X * X - Y * Y)
        if kind == "paraboloid":
            return bend / size * (X * X + Y * Y)
        w = 2 * math.pi / size
        return bend / w * np.sin(w * X) * np.cos(w * Y)

    return grid(m, n, diagonals=diagonals, seed=seed, height=height)


# --------------------------------------------------------------------------- closed and periodic surfaces

def cylinder(m, n, radius=1.0, length=None, diagonals="random", seed=0):
    """Open tube: m quads around, n quads along the z axis, no caps.

    Vertex (ring i, column j) has index ``i*m + j``; quads are row-major over
    (ring, column), so quad k is ring k // m.  ``length`` defaults to the
    length that makes the quads square.  Its two boundary loops have m edges
    each; a correct decomposition gives one patch periodic around the axis.
    """
    _check_counts(m=m, n=n)
    if m < 3:
        raise ValueError(f"a tube needs m >= 3 quads around, got {m}")
    if length is None:
        length = n * 2 * math.pi * radius / m
    theta = 2 * math.pi * np.arange(m) / m
    z = length * np.arange(n + 1) / n
    vertices = np.empty(((n + 1) * m, 3), dtype=np.float64)
    vertices[:, 0] = np.tile(radius * np.cos(theta), n + 1)
    vertices[:, 1] = np.tile(radius * np.sin(theta), n + 1)
    vertices[:, 2] = np.repeat(z, m)
    index = np.arange(n + 1)[:, None] * m + (np.arange(m + 1) % m)[None, :]
    return vertices, _split_quads(index, diagonals, seed)


def torus(m, n, R=3.0, r=1.0, diagonals="random", seed=0):
    """Closed torus of m quads around the big circle and n around the tube.

    Quads run row-major over (tube step i, big-circle step j); vertex (i, j)
    has index ``i*m + j``.  ``torus(68, 69)`` is the paper's Table 1 torus
    (9,384 triangles), which the paper decomposes into one patch covering
    100 %; here that patch is periodic in both directions.
    """
    _check_counts(m=m, n=n)
    if m < 3 or n < 3:
        raise ValueError(f"a torus needs at least 3 quads each way, got {m} x {n}")
    if not 0 < r < R:
        raise ValueError(f"a torus needs 0 < r < R, got R={R}, r={r}")
    u = 2 * math.pi * np.arange(m) / m          # around the big circle
    v = 2 * math.pi * np.arange(n) / n          # around the tube
    ring = R + r * np.cos(v)
    vertices = np.empty((n * m, 3), dtype=np.float64)
    vertices[:, 0] = (ring[:, None] * np.cos(u)[None, :]).ravel()
    vertices[:, 1] = (ring[:, None] * np.sin(u)[None, :]).ravel()
    vertices[:, 2] = np.repeat(r * np.sin(v), m)
    index = (np.arange(n + 1) % n)[:, None] * m + (np.arange(m + 1) % m)[None, :]
    return vertices, _split_quads(index, diagonals, seed)


def sphere_uv(m, n, radius=1.0, diagonals="random", seed=0):
    """Closed UV sphere: m quads around, n latitude bands (the two polar bands are fans).

    Vertex 0 is the south pole, then n-1 rings of m vertices, then the north
    pole.  The 2*m*(n-2) quad halves come first (quad convention), then the m
    south-fan and m north-fan triangles.  The fans around the two poles
    (valence m) cannot continue the bands' grid, so unlike the torus a sphere
    is never one patch.
    """
    _check_counts(m=m, n=n)
    if m < 3 or n < 2:
        raise ValueError(f"a UV sphere needs m >= 3 and n >= 2, got {m} x {n}")
    lat = -math.pi / 2 + math.pi * np.arange(1, n) / n
    lon = 2 * math.pi * np.arange(m) / m
    vertices = np.empty((2 + (n - 1) * m, 3), dtype=np.float64)
    vertices[0] = (0.0, 0.0, -radius)
    vertices[-1] = (0.0, 0.0, radius)
    body = vertices[1:-1].reshape(n - 1, m, 3)
    body[:, :, 0] = radius * np.cos(lat)[:, None] * np.cos(lon)[None, :]
    body[:, :, 1] = radius * np.cos(lat)[:, None] * np.sin(lon)[None, :]
    body[:, :, 2] = radius * np.sin(lat)[:, None]
    index = 1 + np.arange(n - 1)[:, None] * m + (np.arange(m + 1) % m)[None, :]
    quads = _split_quads(index, diagonals, seed) if n > 2 else np.zeros((0, 3), dtype=np.int64)
    j = np.arange(m)
    south = np.stack([np.zeros(m, dtype=np.int64), 1 + (j + 1) % m, 1 + j], axis=1)
    top = 1 + (n - 2) * m
    north = np.stack([np.full(m, len(vertices) - 1, dtype=np.int64), top + j, top + (j + 1) % m], axis=1)
    return vertices, np.concatenate([quads, south, north]).astype(np.int64)


# --------------------------------------------------------------------------- the paper's Fig. 6

def fig6():
    """Flat quad mesh with one interior valence-3 and one interior valence-5 vertex.

    Like the paper's Fig. 6 the irregular pair makes position labelling
    ambiguous: the sheet is a topological rectangle whose bottom side has 4
    quad edges and whose top side has 6 (a lattice dislocation), so no single
    grid can hold all 15 quads.  Rows of vertices (bottom to top) have 5, 5, 7
    and 7 vertices; the middle band holds the extra quad whose three top
    corners make the valence-3 vertex ``FIG6_VALENCE3`` above the valence-5
    vertex ``FIG6_VALENCE5``.  Every other interior vertex has valence 4.
    Positions are a Tutte embedding (each interior vertex at the mean of its
    quad neighbours) of a 6 x 3 rectangle, so every quad is convex.
    """
    rows = [5, 5, 7, 7]
    start = np.cumsum([0] + rows[:-1])
    r = [list(range(s, s + k)) for s, k in zip(start, rows)]
    quads = []
    for i in range(4):                                   # band 0-1: 4 quads
        quads.append((r[0][i], r[0][i + 1], r[1][i + 1], r[1][i]))
    for i in range(2):                                   # band 1-2: 2 + 1 + 2 quads
        quads.append((r[1][i], r[1][i + 1], r[2][i + 1], r[2][i]))
    quads.append((r[1][2], r[2][4], r[2][3], r[2][2]))   # the dislocation quad
    for i in range(2, 4):
        quads.append((r[1][i], r[1][i + 1], r[2][i + 3], r[2][i + 2]))
    for i in range(6):                                   # band 2-3: 6 quads
        quads.append((r[2][i], r[2][i + 1], r[3][i + 1], r[3][i]))
    quads = np.array(quads, dtype=np.int64)

    count = sum(rows)
    width, depth = 6.0, 3.0
    xy = np.zeros((count, 2))
    fixed = np.zeros(count, dtype=bool)
    for level, row in enumerate(r):
        ends = (row[0], row[-1])
        for v in ends:
            fixed[v] = True
            xy[v] = (0.0 if v == row[0] else width, depth * level / 3)
        if level in (0, 3):
            fixed[row] = True
            xy[row, 0] = width * np.arange(len(row)) / (len(row) - 1)
            xy[row, 1] = depth * level / 3
    adjacency = np.zeros((count, count))
    for q in quads:
        for k in range(4):
            a, b = q[k], q[(k + 1) % 4]
            adjacency[a, b] = adjacency[b, a] = 1.0
    free = ~fixed
    laplacian = np.diag(adjacency.sum(axis=1)) - adjacency
    rhs = -laplacian[np.ix_(free, fixed)] @ xy[fixed]
    xy[free] = np.linalg.solve(laplacian[np.ix_(free, free)], rhs)
    vertices = np.zeros((count, 3))
    vertices[:, :2] = xy
    # split each quad along its shorter diagonal: the better-shaped triangles
    a, b, c, d = quads.T
    ac = np.linalg.norm(xy[a] - xy[c], axis=1)
    bd = np.linalg.norm(xy[b] - xy[d], axis=1)
    use_bd = bd < ac
    tri = np.empty((len(quads), 2, 3), dtype=np.int64)
    tri[:, 0] = np.where(use_bd[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    tri[:, 1] = np.where(use_bd[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return vertices, tri.reshape(-1, 3)


FIG6_VALENCE3 = 13      # row 2, vertex 3
FIG6_VALENCE5 = 7       # row 1, vertex 2


# --------------------------------------------------------------------------- transformations

def perturb(vertices, amount, seed=0):
    """Copy of ``vertices`` moved by independent uniform noise in [-amount, amount] per coordinate.

    ``amount`` is in the mesh's units; unit-spaced grids stay one patch up to
    about 0.05.  The input is not modified.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    rng = np.random.default_rng(seed)
    return vertices + rng.uniform(-amount, amount, size=vertices.shape)


def shuffle(vertices, triangles, seed=0, flip=True, return_maps=False):
    """The same surface with vertices and triangles in random order, corners rotated, orientation flipped.

    A decomposition must not depend on any of these.  With ``return_maps``
    also returns ``(vertex_of_new, triangle_of_new)``: new vertex i is old
    vertex ``vertex_of_new[i]``, new triangle k is old triangle
    ``triangle_of_new[k]``.  ``flip=False`` keeps each triangle's
    orientation (only rotates its corners).  Inputs are not modified.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    rng = np.random.default_rng(seed)
    vertex_of_new = rng.permutation(len(vertices))
    new_of_vertex = np.empty_like(vertex_of_new)
    new_of_vertex[vertex_of_new] = np.arange(len(vertices))
    triangle_of_new = rng.permutation(len(triangles))
    tri = new_of_vertex[triangles[triangle_of_new]]
    rotation = rng.integers(0, 3, size=len(tri))
    columns = (np.arange(3)[None, :] + rotation[:, None]) % 3
    tri = np.take_along_axis(tri, columns, axis=1)
    if flip:
        flipped = rng.random(len(tri)) < 0.5
        tri[flipped] = tri[flipped][:, ::-1]
    out = (vertices[vertex_of_new].copy(), np.ascontiguousarray(tri, dtype=np.int64))
    if return_maps:
        return out + (vertex_of_new, triangle_of_new)
    return out


def big_grid(n_triangles, diagonals="random", seed=0, bend=0.3):
    """A gently waved unit-spaced sheet of about ``n_triangles`` triangles for scale tests.

    Picks m x n quads with 2*m*n == n_triangles and an aspect ratio of at most
    4 when n_triangles/2 has such a factorisation (1,000,000 -> 625 x 800,
    5,000,000 -> 1250 x 2000), otherwise a nearly square grid with at most
    one row of quads more than asked for.  Memory: 72 bytes per triangle
    (vertices plus triangles) with only per-quad temporaries while building.
    """
    _check_counts(n_triangles=n_triangles)
    quads = -(-int(n_triangles) // 2)
    root = math.isqrt(quads)
    m = next((k for k in range(root, 0, -1) if quads % k == 0 and quads // k <= 4 * k), 0)
    if m and 2 * quads == n_triangles:
        n = quads // m
    else:
        m = max(root, 1)
        n = -(-quads // m)
    return curved_grid(m, n, kind="wave", bend=bend, diagonals=diagonals, seed=seed)


# --------------------------------------------------------------------------- OBJ files

def read_obj(path):
    """Vertices and triangles of a Wavefront OBJ file, without FreeCAD.

    Reads ``v`` lines and ``f`` lines whose tokens may be ``v``, ``v/vt``,
    ``v//vn`` or ``v/vt/vn`` (1-based; negative counts back from the last vertex read so far);
    polygons are fan-split from their first corner.  Other lines are
    ignored.  Raises ValueError naming the file and line when it is not a
    usable OBJ.
    """
    path = os.fspath(path)
    coords = []
    faces = []
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            if line.startswith("v "):
                parts = line.split()
                if len(parts) < 4:
                    raise ValueError(f"{path}:{lineno}: vertex line needs 3 coordinates")
                try:
                    coords.append((float(parts[1]), float(parts[2]), float(parts[3])))
                except ValueError:
                    raise ValueError(f"{path}:{lineno}: vertex coordinates are not numbers") from None
            elif line.startswith("f "):
                parts = line.split()[1:]
                if len(parts) < 3:
                    raise ValueError(f"{path}:{lineno}: a face needs at least 3 corners")
                try:
                    corners = [int(token.split("/", 1)[0]) for token in parts]
                except ValueError:
                    raise ValueError(f"{path}:{lineno}: face corners are not vertex numbers") from None
                count = len(coords)
                resolved = [c - 1 if c > 0 else count + c if c < 0 else -(1 << 62) for c in corners]
                for k in range(1, len(resolved) - 1):
                    faces.append((resolved[0], resolved[k], resolved[k + 1], lineno))
    if not faces:
        raise ValueError(f"{path}: no faces found (not an OBJ mesh?)")
    vertices = np.array(coords, dtype=np.float64).reshape(-1, 3)
    table = np.array(faces, dtype=np.int64)
    bad = ((table[:, :3] < 0) | (table[:, :3] >= len(vertices))).any(axis=1)
    if bad.any():
        raise ValueError(f"{path}:{table[bad][0, 3]}: face refers to a vertex that does not exist "
                         f"(the file defines {len(vertices)} vertices)")
    return vertices, np.ascontiguousarray(table[:, :3])


def write_obj(path, vertices, triangles, header=""):
    """Write a triangle mesh as OBJ (used to hand generated meshes to FreeCAD); header
    goes first, as it is (comment lines, or odd lines for a reader to survive)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    with open(path, "w", encoding="ascii") as fh:
        fh.write(header)
        np.savetxt(fh, vertices, fmt="v %.17g %.17g %.17g")
        np.savetxt(fh, triangles + 1, fmt="f %d %d %d")


def stl_binary(vertices, triangles, count=None):
    """Binary STL bytes (zero normals, a header that starts with "solid" as many real ones
    do); ``count`` overrides the header's triangle count."""
    import struct
    rec = np.zeros(len(triangles), dtype=[("n", "<f4", 3), ("p", "<f4", (3, 3)), ("a", "<u2")])
    rec["p"] = np.asarray(vertices)[np.asarray(triangles)]
    head = b"solid but really binary".ljust(80, b" ") + struct.pack("<I", len(triangles) if count is None else count)
    return head + rec.tobytes()


def stl_ascii(vertices, triangles):
    """ASCII STL bytes, coordinates written with every digit (repr)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    facets = "".join("facet normal 0 0 0\n outer loop\n"
                     + "".join(" vertex %r %r %r\n" % tuple(vertices[i].tolist()) for i in tri)
                     + " endloop\nendfacet\n" for tri in triangles)
    return ("solid t\n" + facets + "endsolid t\n").encode()


def fandisk():
    """tests/data/fandisk.obj (the real CAD mesh the tests share; see tests/data/README.md)."""
    return read_obj(os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "fandisk.obj"))
