"""File > Open / Import for meshes far from the origin, as FreeCAD's importers do it (``open``, ``insert``).

FreeCAD's own mesh import keeps single-precision points, which destroys a
part far from the origin (see ``exactmesh``).  This importer reads the file
with QuadPatch's own double-precision reader (``meshio.read_mesh``) and makes
a Mesh::Feature that keeps every digit: local float32 points, the offset in
its Placement and the file's vertices in hidden properties, which the
QuadPatch feature uses.  The workbench's "Import mesh (exact coordinates)"
command calls ``insert``; ``register`` adds ``FILTER`` to File > Import for a
user who wants it there (a macro or user script).  Nothing registers it at
start-up: FreeCAD asks which module to use for every file whose extension two
importers claim, and STL would then ask on every open.

Importing this module is cheap (no numpy, no Mesh module).
"""
import os

from .fcenv import load_freecad

FreeCAD = load_freecad()

FILTER = "Mesh for QuadPatch, exact coordinates (*.obj *.stl *.ply *.off)"
MODULE = __name__


def register():
    """Add the import type unless this session already has it (FreeCAD would list it twice)."""
    for modules in FreeCAD.getImportType().values():
        if MODULE in ([modules] if isinstance(modules, str) else modules):
            return False
    FreeCAD.addImportType(FILTER, MODULE)
    return True


def open(filename):  # noqa: A001  (the name FreeCAD calls)
    """File > Open: a new document, named after the file, holding the mesh."""
    vertices, triangles = _read(filename)
    doc = FreeCAD.newDocument(_object_name(filename))
    doc.Label = _label(filename)
    return _add(doc, filename, vertices, triangles)


def insert(filename, docname):
    """File > Import: the mesh added to document ``docname`` (made if there is none); returns the new object."""
    vertices, triangles = _read(filename)
    doc = FreeCAD.listDocuments().get(docname) or FreeCAD.newDocument(docname)
    return _add(doc, filename, vertices, triangles)


def _read(filename):
    from .meshio import read_mesh
    return read_mesh(filename)


def _add(doc, filename, vertices, triangles):
    from .exactmesh import add_exact_mesh
    obj = add_exact_mesh(doc, _object_name(filename), vertices, triangles)
    obj.Label = _label(filename)
    doc.recompute([obj])
    return obj


def _label(filename):
    return os.path.splitext(os.path.basename(os.fspath(filename)))[0]


def _object_name(filename):
    """An object (and document) name from the file's: ASCII letters, digits and underscores, not starting with a digit."""
    name = "".join(c if c.isascii() and (c.isalnum() or c == "_") else "_" for c in _label(filename))
    return name if name and not name[0].isdigit() else "Mesh_" + name
