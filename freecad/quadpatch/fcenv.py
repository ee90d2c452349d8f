"""Find and import FreeCAD from a plain Python interpreter.

FreeCAD's modules live outside Python's path (Debian: /usr/lib/freecad-python3/lib)
and must be imported in a fixed order (FreeCAD before Part, or the process
segfaults).  Every FreeCAD-using module outside the GUI goes through here.
"""
import os
import sys

CANDIDATES = (
    "/usr/lib/freecad-python3/lib",
    "/usr/lib/freecad/lib",
    "/usr/local/lib/freecad/lib",
    "/usr/lib/freecad-daily-python3/lib",
    "/usr/local/lib",
)


class FreeCADNotFound(ImportError):
    pass


def load_freecad():
    """Import and return the FreeCAD module, extending sys.path if needed."""
    if "FreeCAD" in sys.modules:
        return sys.modules["FreeCAD"]
    dirs = []
    env = os.environ.get("FREECAD_LIB")
    if env:
        dirs.append(env)
    dirs.extend(CANDIDATES)
    try:
        import FreeCAD  # noqa: F401  (already on the path, e.g. inside freecadcmd)
        return FreeCAD
    except ImportError:
        pass
    for d in dirs:
        if os.path.exists(os.path.join(d, "FreeCAD.so")) or os.path.exists(os.path.join(d, "FreeCAD.pyd")):
            if d not in sys.path:
                sys.path.append(d)
            try:
                import FreeCAD
                return FreeCAD
            except ImportError:
                continue
    raise FreeCADNotFound(
        "FreeCAD's Python library was not found; install FreeCAD (Debian: apt-get install freecad-python3) "
        "or set FREECAD_LIB to the folder holding FreeCAD.so"
    )


def load_part():
    load_freecad()
    import Part
    return Part


def load_mesh():
    load_freecad()
    import Mesh
    return Mesh
