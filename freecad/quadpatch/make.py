"""make_patches(): the one function that creates a QuadPatch feature, App and GUI side.

Why its own module: as in FreeCAD's Draft (draftmake/make_*.py), the proxy
(:mod:`freecad.quadpatch.feature`) stays free of the GUI, and the GUI side of
a new feature -- its view provider, hiding the mesh, the background runner --
is attached here and only ``if FreeCAD.GuiUp``.
"""
from .feature import (FreeCAD, QuadPatchCancelled, QuadPatchError, QuadPatchFeature, preference_defaults,
                      quiet_failures, set_parameters, take_cancelled)


def make_patches(mesh_obj, name="QuadPatch", recompute=True, **params):
    """Create a QuadPatch feature decomposing ``mesh_obj`` (a Mesh::Feature) and return it.

    Keyword parameters follow the core and CAD layers (q_max, phi_min and
    phi_floor in radians, method, leftover_price, min_polygon_quads,
    min_patch_quads, periodic, degree, keep_triangles: see
    freecad.quadpatch.core.parameters) or use the property names (Qmax,
    PhiMin and PhiFloor in degrees); missing ones come from the preferences.
    The mesh is hidden in the GUI, never modified.  With recompute=True a
    mesh that cannot be processed raises QuadPatchError (a MeshError), and
    the user cancelling the work raises QuadPatchCancelled; both leave the
    document as it was.  The caller reports those (nothing is printed for
    them); a success prints its one-line summary.
    """
    if mesh_obj is None or not hasattr(mesh_obj, "isDerivedFrom") or not mesh_obj.isDerivedFrom("Mesh::Feature"):
        raise QuadPatchError(f"make_patches needs a Mesh object, got {mesh_obj!r}")
    doc = mesh_obj.Document
    obj = doc.addObject("Part::FeaturePython", name)
    try:
        QuadPatchFeature(obj)
        obj.Label = f"{mesh_obj.Label} patches"
        set_parameters(obj, preference_defaults())
        set_parameters(obj, params)
        obj.Source = mesh_obj
        if FreeCAD.GuiUp:
            _attach_gui(obj, mesh_obj)
        if recompute:
            _recompute(doc, obj, mesh_obj)
    except Exception:
        if FreeCAD.GuiUp and mesh_obj.ViewObject is not None:
            mesh_obj.ViewObject.Visibility = True
        doc.removeObject(obj.Name)
        raise
    return obj


def _attach_gui(obj, mesh_obj):
    """The GUI side of a new feature: our view provider and runner; the mesh hidden behind the patches."""
    from .gui import install
    from .gui.view_provider import ViewProviderQuadPatch
    install()
    ViewProviderQuadPatch(obj.ViewObject)
    mesh_obj.ViewObject.Visibility = False


def _recompute(doc, obj, mesh_obj):
    """Build obj now; QuadPatchError (one sentence) if it could not be built, QuadPatchCancelled if cancelled."""
    with quiet_failures(obj):
        doc.recompute([obj])       # obj.recompute() would leave it touched: built twice
    if take_cancelled(obj):
        raise QuadPatchCancelled(f"{mesh_obj.Label}: cancelled")
    if obj.Status not in ("OK", ""):   # an expected failure: execute left the reason in Status
        raise QuadPatchError(f"{mesh_obj.Label}: {obj.Status}")
    if not obj.isValid():      # an unexpected exception, already reported by FreeCAD
        raise QuadPatchError(f"{mesh_obj.Label}: {obj.getStatusString()}")
