"""Test doubles for the layers under the feature, and a height-field test mesh.

The feature's own behaviour (properties, recompute, undo, save/reopen, errors)
is tested against these in tests/test_feature.py so that those tests do not
depend on how well the core decomposes; `install()` swaps them in for
meshio.mesh_to_arrays, core.decompose and cad.build_shape.  The stand-in
decomposition cuts the height-field grid into rectangular patches and leaves
the last column of cells over as triangles.  The GUI and freecadcmd sessions
use the real layers, on `folded_mesh()`.
"""
import sys
import types

import numpy as np

from freecad.quadpatch.core.model import Decomposition, MeshError, Params, Patch

CALLS = []   # (vertices, triangles, params) per decompose call, to check what the feature passed


def height_field(nx=6, ny=4, amplitude=0.3):
    """A smooth open height-field mesh: ((nx+1)*(ny+1), 3) vertices, 2*nx*ny triangles."""
    xs, ys = np.meshgrid(np.arange(nx + 1, dtype=float), np.arange(ny + 1, dtype=float))
    zs = amplitude * np.sin(xs / nx * np.pi) * np.cos(ys / ny * np.pi)
    vertices = np.column_stack([xs.ravel(), ys.ravel(), zs.ravel()])
    tris = []
    for j in range(ny):
        for i in range(nx):
            a, b = j * (nx + 1) + i, j * (nx + 1) + i + 1
            c, d = a + nx + 1, b + nx + 1
            tris += [(a, b, d), (a, d, c)]
    return vertices, np.array(tris, dtype=np.int64)


def make_mesh(vertices, triangles):
    """A Mesh.Mesh of the arrays (FreeCAD must be loaded)."""
    import FreeCAD
    import Mesh
    mesh = Mesh.Mesh()
    V = FreeCAD.Vector
    mesh.addFacets([[V(*vertices[k]) for k in tri] for tri in triangles])
    return mesh


def mesh_to_arrays(mesh):
    points, facets = mesh.Topology
    if not facets:
        raise MeshError("the mesh has no triangles")
    return (np.array([(p.x, p.y, p.z) for p in points], dtype=np.float64),
            np.array(facets, dtype=np.int64))


def decompose(vertices, triangles, params=None, progress=None, **overrides):
    params = (params or Params()).validated()
    CALLS.append((vertices.copy(), triangles.copy(), params))
    # Recover the grid whatever order the mesh stored the vertices in.
    xs, ys = np.unique(vertices[:, 0].round(6)), np.unique(vertices[:, 1].round(6))
    index = -np.ones((len(ys), len(xs)), dtype=np.int64)
    index[np.searchsorted(ys, vertices[:, 1].round(6)), np.searchsorted(xs, vertices[:, 0].round(6))] = \
        np.arange(len(vertices))
    tri_of = {frozenset(t): k for k, t in enumerate(triangles.tolist())}
    ny, nx = len(ys) - 1, len(xs) - 1
    half = max(1, ny // 2)
    patches = []
    for rows in ((0, half), (half, ny)):
        if rows[1] <= rows[0] or nx < 3:
            continue
        grid = index[rows[0]:rows[1] + 1, 0:nx]          # last column of cells left over
        cells = []
        for j in range(grid.shape[0] - 1):
            for i in range(grid.shape[1] - 1):
                a, b, c, d = grid[j, i], grid[j, i + 1], grid[j + 1, i], grid[j + 1, i + 1]
                quad = {a, b, c, d}
                cells += [k for t, k in tri_of.items() if t <= quad]
        patches.append(Patch(grid=grid.copy(), triangles=np.array(sorted(cells), dtype=np.int64)))
    covered = set(np.concatenate([p.triangles for p in patches]).tolist()) if patches else set()
    leftover = np.array([k for k in range(len(triangles)) if k not in covered], dtype=np.int64)
    if progress:
        for f in (0.0, 0.5, 1.0):
            progress("decompose", f)
    return Decomposition(vertices=vertices.copy(), triangles=triangles.copy(), params=params, patches=patches,
                         leftover_triangles=leftover, degenerate_triangles=np.zeros(0, dtype=np.int64),
                         stats={"patches": len(patches)})


def build_shape(dec, degree=3, keep_triangles=True, progress=None, memory_guard=True, tangent_seams=True,
                analytic=False):
    import FreeCAD
    import Part
    if not 1 <= int(degree) <= 5:
        raise ValueError(f"degree must be between 1 and 5, got {degree}")
    V = FreeCAD.Vector
    faces, face_patch, face_triangle = [], [], []
    for k, patch in enumerate(dec.patches):
        pts = [[V(*dec.vertices[i]) for i in row] for row in patch.grid]
        surface = Part.BSplineSurface()
        surface.interpolate(pts)
        faces.append(surface.toShape())
        face_patch.append(k)
        face_triangle.append(-1)
    if keep_triangles:
        for t in dec.leftover_triangles:
            a, b, c = (V(*dec.vertices[i]) for i in dec.triangles[t])
            faces.append(Part.Face(Part.makePolygon([a, b, c, a])))
            face_patch.append(-1)
            face_triangle.append(int(t))
    if progress:
        progress("surfaces", 1.0)
    shape = Part.Compound(faces)   # Part.makeCompound segfaults in Debian 13's FreeCAD 1.0
    report = {"faces": len(faces), "patches": len(dec.patches), "triangle_faces": face_patch.count(-1),
              "shells": 0, "free_edges": 0, "closed": False, "valid": shape.isValid(),
              "max_vertex_distance": 0.0, "max_gap": 0.0, "volume": 0.0}
    return types.SimpleNamespace(shape=shape, face_patch=face_patch, report=report, face_triangle=face_triangle)


def install(monkeypatch):
    """Put the stand-ins where the feature imports the layers from (undone with the monkeypatch)."""
    import freecad.quadpatch as pkg
    import freecad.quadpatch.core as core
    meshio = types.ModuleType("freecad.quadpatch.meshio")
    meshio.mesh_to_arrays, meshio.MeshError = mesh_to_arrays, MeshError
    cad = types.ModuleType("freecad.quadpatch.cad")
    from freecad.quadpatch.cad.build import check_cad_memory   # the real check: it needs no FreeCAD
    cad.build_shape, cad.check_cad_memory = build_shape, check_cad_memory
    for name, module in (("freecad.quadpatch.meshio", meshio), ("freecad.quadpatch.cad", cad)):
        monkeypatch.setitem(sys.modules, name, module)
        monkeypatch.setattr(pkg, name.rsplit(".", 1)[1], module, raising=False)
    monkeypatch.setattr(core, "decompose", decompose)


def folded_mesh(nx=8, ny=6, slope=0.8):
    """A height field folded sharply along x = nx/2, with one cell split into a 4-triangle fan.

    For the real layers: the fold (dihedral angle about 103 degrees, below
    the paper's 150) splits it into patches on either side, and the fan's
    triangles cannot be paired into the grid, so some are left over.
    """
    v, t = height_field(nx, ny, amplitude=0.0)
    v[:, 2] = slope * np.abs(v[:, 0] - nx / 2)
    # Cell (1, 1): replace its two triangles by four around the cell centre.
    a = 1 * (nx + 1) + 1
    b, c, d = a + 1, a + nx + 1, a + nx + 2
    cell = [k for k, tri in enumerate(t.tolist()) if set(tri) <= {a, b, c, d}]
    centre = len(v)
    v = np.vstack([v, v[[a, b, c, d]].mean(axis=0)])
    keep = np.delete(t, cell, axis=0)
    fan = np.array([(a, b, centre), (b, d, centre), (d, c, centre), (c, a, centre)], dtype=np.int64)
    return v, np.vstack([keep, fan])
