"""QuadPatch CAD layer: patches -> exact B-spline faces -> watertight shell/solid -> STEP/IGES/PNG.

FreeCAD is imported only when a function that needs it is called, so this
package can be imported (and its numpy parts tested) without FreeCAD.
"""

__all__ = ["build_shape", "BuildResult", "check_cad_memory", "export_step", "export_iges", "render_png", "run_convert"]


def __getattr__(name):
    if name in ("build_shape", "BuildResult", "check_cad_memory"):
        from . import build
        return getattr(build, name)
    if name in ("export_step", "export_iges"):
        from . import export
        return getattr(export, name)
    if name == "render_png":
        from .render import render_png
        return render_png
    if name == "run_convert":
        from .convert import run_convert
        return run_convert
    raise AttributeError(name)
