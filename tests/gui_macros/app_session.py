# Run by tests/test_gui.py under freecadcmd (no GUI) with QuadPatch installed
# the way a user would (copied into Mod/, or on the path as freecad.quadpatch):
# checks that the package imports there, builds a feature, saves and reopens
# it.  Writes what it saw to $QUADPATCH_GUI_OUT/app.json.
import json
import os
import sys
import traceback

import FreeCAD

OUT = os.environ["QUADPATCH_GUI_OUT"]
sys.path.insert(0, os.environ["QUADPATCH_GUI_MACROS"])
result = {}
try:
    import standin
    import freecad.quadpatch
    from freecad.quadpatch import make_patches
    result["package_file"] = freecad.quadpatch.__file__
    result["gui_up"] = bool(FreeCAD.GuiUp)
    result["gui_modules"] = sorted(m for m in sys.modules if m.startswith("freecad.quadpatch.gui")
                                   or m == "freecad.quadpatch.init_gui")
    doc = FreeCAD.newDocument("QuadPatchApp")
    v, t = standin.folded_mesh()
    mesh = doc.addObject("Mesh::Feature", "Grid")
    mesh.Mesh = standin.make_mesh(v, t)
    obj = make_patches(mesh, degree=1)
    result["created"] = {"status": obj.Status, "faces": obj.Faces, "shape_faces": len(obj.Shape.Faces)}
    path = os.path.join(OUT, "app.FCStd")
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    doc = FreeCAD.openDocument(path)
    obj = doc.getObject("QuadPatch")
    obj.KeepTriangles = False
    doc.recompute()
    result["reopened"] = {"proxy": type(obj.Proxy).__name__, "degree": obj.Degree, "status": obj.Status,
                          "faces": obj.Faces, "patches": obj.Patches, "valid": obj.isValid()}
    FreeCAD.closeDocument(doc.Name)
except Exception:
    result["error"] = traceback.format_exc()
with open(os.path.join(OUT, "app.json"), "w") as f:
    json.dump(result, f, indent=1)
