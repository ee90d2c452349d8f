"""A mesh's double-precision vertices, kept on its FreeCAD Mesh::Feature.

FreeCAD's meshes hold single-precision (float32) points, 24 bits: a part a
few units across placed a billion units from the origin, where float32 points
lie 64 units apart, is destroyed the moment FreeCAD reads it.  The QuadPatch
importer (``importer.py``) therefore stores a far-away mesh in its own
coordinates: the points are ``float32(vertex - origin)`` around a round
``origin`` near its centre, and the object's ``Placement.Base`` is that origin,
in double precision.  The file's vertices themselves are kept, in double
precision and unchanged, in two hidden properties of the mesh object, which
the QuadPatch feature uses (see ``local_arrays``) for as long as they still
match the mesh's points, i.e. until the mesh is edited.

Why two properties, a float list and a vector: App::PropertyFloatList is
saved in the .FCStd as a binary file of doubles (lossless, 24 bytes a vertex,
outside Document.xml, which stays small and quick to parse), and
App::PropertyVector holds doubles too.  A string of packed bytes would be
lossless as well but would sit, base64-encoded, inside Document.xml.
"""
import math

import numpy as np

from .core.model import MeshError
from .fcenv import load_freecad, load_mesh

FreeCAD = load_freecad()

VERTICES = "QuadPatchExactVertices"   # x0 y0 z0 x1 y1 z1 ...: the file's coordinates, as read (double)
ORIGIN = "QuadPatchExactOrigin"       # what was subtracted: points = float32(vertices - origin)
GROUP = "QuadPatch"
_READ_ONLY_HIDDEN = 1 | 4             # App::PropertyType: Prop_ReadOnly | Prop_Hidden

# Along an axis where a part is no farther from the origin than this many
# times its own size, the origin stays (a part near the origin gets an
# identity Placement, as FreeCAD's own import gives): its float32 points are
# then no coarser there than any FreeCAD mesh's.
NEAR = 16

FLOAT32_MAX = float(np.finfo(np.float32).max)


def local_origin(vertices):
    """The origin to subtract: per axis 0 where the part is near the origin, else its box centre rounded.

    Rounded to a multiple of a power of two about the part's size, so that it
    reads as a round number in the Placement and, along an axis where the
    part is far from the origin, ``vertex - origin`` has no rounding error.
    """
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    size = float((hi - lo).max())
    far = np.abs(vertices).max(axis=0) > NEAR * size
    if size == 0:
        return np.where(far, lo, 0.0)        # every vertex at one point
    step = 2.0 ** math.floor(math.log2(size))
    return np.where(far, np.round((lo / 2 + hi / 2) / step) * step, 0.0)


def weld_equal(vertices, triangles):
    """One vertex per position (exactly equal coordinates), first occurrences kept in their order.

    Why: an STL file repeats every corner once per triangle; FreeCAD's own
    import merges them, and its mesh tools (and shading) need shared points.
    """
    _, first, group = np.unique(vertices, axis=0, return_index=True, return_inverse=True)
    if len(first) == len(vertices):
        return vertices, triangles
    order = np.argsort(first)
    rank = np.empty(len(first), dtype=np.int64)
    rank[order] = np.arange(len(first))
    return vertices[first[order]], rank[group.ravel()][triangles]


def local_points(vertices, origin):
    """The vertices in the mesh's own coordinates (float64); MeshError if float32 cannot hold them."""
    local = np.asarray(vertices, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    if np.abs(local).max() > FLOAT32_MAX:
        raise MeshError("the mesh is too large for a FreeCAD mesh (single precision)")
    return local


def make_mesh(points, triangles, placement):
    """A Mesh.Mesh holding exactly these points and triangles, in this order, with ``placement``.

    FreeCAD's other ways to build a mesh merge points, drop unused ones,
    drop degenerate triangles or, with its manifold check, every triangle:
    any of those would break the one-to-one match with the exact vertices.
    """
    Mesh = load_mesh()
    V = FreeCAD.Vector
    mesh = Mesh.Mesh()
    mesh.addFacets(([V(*p) for p in np.asarray(points, dtype=np.float64).tolist()],
                    [tuple(t) for t in np.asarray(triangles, dtype=np.int64).tolist()]), False)
    if mesh.CountPoints != len(points) or mesh.CountFacets != len(triangles):
        raise MeshError(f"FreeCAD kept {mesh.CountPoints} of {len(points)} points and {mesh.CountFacets} "
                        f"of {len(triangles)} triangles of the mesh")
    mesh.Placement = placement   # before the mesh goes to a Mesh::Feature, which takes its Placement from it
    return mesh


def add_exact_mesh(doc, name, vertices, triangles):
    """A new Mesh::Feature in ``doc`` for float64 ``vertices``: local float32 points, a placed origin, exact vertices kept."""
    vertices = np.asarray(vertices, dtype=np.float64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0 or len(triangles) == 0:
        raise MeshError("the mesh has no triangles")
    if not np.all(np.isfinite(vertices)):
        raise MeshError("the mesh has a vertex coordinate that is NaN or infinite")
    vertices, triangles = weld_equal(vertices, np.asarray(triangles, dtype=np.int64))
    origin = local_origin(vertices)
    local = local_points(vertices, origin)
    placement = FreeCAD.Placement(FreeCAD.Vector(*origin.tolist()), FreeCAD.Rotation())
    mesh = make_mesh(local.astype(np.float32), triangles, placement)
    obj = doc.addObject("Mesh::Feature", name)
    obj.Mesh = mesh
    keep_exact_vertices(obj, vertices, origin)
    return obj


def keep_exact_vertices(obj, vertices, origin):
    """Store ``vertices`` (the file's, float64) and the ``origin`` subtracted from them on the mesh object."""
    if VERTICES not in obj.PropertiesList:
        obj.addProperty("App::PropertyFloatList", VERTICES, GROUP,
                        "The mesh file's vertices in double precision (x, y, z, x, y, z, ...), "
                        "used by QuadPatch while they match the mesh's points", _READ_ONLY_HIDDEN)
    if ORIGIN not in obj.PropertiesList:
        obj.addProperty("App::PropertyVector", ORIGIN, GROUP,
                        "What was subtracted from the exact vertices to give the mesh's points", _READ_ONLY_HIDDEN)
    setattr(obj, ORIGIN, FreeCAD.Vector(*np.asarray(origin, dtype=np.float64).tolist()))
    setattr(obj, VERTICES, np.asarray(vertices, dtype=np.float64).ravel().tolist())


def local_mesh(source):
    """The Mesh.Mesh of a Mesh::Feature in its own coordinates (its Placement not applied).

    Why: ``Mesh.Topology`` applies the placement; the mesh's own float32
    points are what the exact vertices are checked against, and what the
    decomposition uses when there are no exact vertices (the shape is then
    given the mesh's Placement, so it lands where the mesh is).
    """
    mesh = source.Mesh
    if mesh.Placement.isIdentity():
        return mesh
    mesh = mesh.copy()
    mesh.Placement = FreeCAD.Placement()
    return mesh


def exact_local_vertices(source, points):
    """The exact vertices of ``source`` in its own coordinates (float64), or None.

    None when the mesh has none (not imported by QuadPatch) or when they no
    longer match ``points`` (the mesh's own points, float64 of float32):
    the mesh was edited after the import, and its points are all there is.
    """
    if VERTICES not in source.PropertiesList or ORIGIN not in source.PropertiesList:
        return None
    exact = np.array(getattr(source, VERTICES), dtype=np.float64)
    origin = getattr(source, ORIGIN)
    points = np.asarray(points, dtype=np.float64)
    if exact.size != points.size:
        return _stale(source)
    local = exact.reshape(-1, 3) - np.array([origin.x, origin.y, origin.z])
    with np.errstate(over="ignore"):
        matches = np.array_equal(local.astype(np.float32).astype(np.float64), points)
    return local if matches else _stale(source)


def _stale(source):
    FreeCAD.Console.PrintWarning(f"QuadPatch: {source.Label} was changed after its exact import; "
                                 f"its single-precision points are used\n")
    return None
