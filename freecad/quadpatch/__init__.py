"""QuadPatch: triangle mesh -> quadrangulated patches -> B-spline CAD surfaces.

Layers, data flowing one way: ``core`` (numpy only) -> ``cad`` (FreeCAD Part)
-> feature / GUI / CLI.  Importing this package imports neither FreeCAD nor
numpy-heavy work; it only exposes the names below lazily.
"""
__version__ = "0.1.0"


def __getattr__(name):
    # Lazy so that `import freecad.quadpatch` stays cheap and FreeCAD-free.
    if name == "decompose":
        from .core import decompose
        return decompose
    if name == "batch":
        # the module freecad/quadpatch/batch.py, callable as its batch() function
        import importlib
        return importlib.import_module(".batch", __name__)
    if name == "make_patches":
        from .make import make_patches
        return make_patches
    raise AttributeError(name)
