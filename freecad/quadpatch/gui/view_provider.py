"""View provider of the QuadPatch feature: face colours, icon, double-click to edit."""
import FreeCAD
import FreeCADGui
from PySide import QtCore

from . import icon
from .colours import apply_face_colours


class ViewProviderQuadPatch:
    def __init__(self, vobj):
        vobj.Proxy = self

    def attach(self, vobj):
        self.Object = vobj.Object

    def getIcon(self):
        return icon("QuadPatchFeature")

    def updateData(self, obj, prop):
        if prop == "FacePatch":
            self.colour(obj)

    @staticmethod
    def colour(obj):
        """Colour every face by its patch; skipped while FacePatch and Shape disagree (mid-recompute)."""
        vobj = obj.ViewObject
        faces = len(obj.Shape.Faces) if not obj.Shape.isNull() else 0
        if vobj is None or len(obj.FacePatch) != faces or faces == 0:
            return
        apply_face_colours(vobj, obj.FacePatch)

    def claimChildren(self):
        source = getattr(self, "Object", None) and self.Object.Source
        return [source] if source is not None else []

    def doubleClicked(self, vobj):
        FreeCADGui.ActiveDocument.setEdit(vobj.Object.Name, 0)
        return True

    def setupContextMenu(self, vobj, menu):
        action = menu.addAction(FreeCAD.Qt.translate("QuadPatch", "Edit QuadPatch parameters"))
        action.triggered.connect(lambda: FreeCADGui.ActiveDocument.setEdit(vobj.Object.Name, 0))

    def setEdit(self, vobj, mode=0):
        if mode != 0:
            return None          # let FreeCAD handle Transform etc.
        from .task_panel import QuadPatchTaskPanel
        self.panel = QuadPatchTaskPanel(vobj.Object)   # kept so macros and tests can reach it
        FreeCADGui.Control.showDialog(self.panel)
        return True

    def unsetEdit(self, vobj, mode=0):
        if mode != 0:
            return None
        FreeCADGui.Control.closeDialog()
        self.panel = None
        return True

    def onDelete(self, vobj, subelements):
        # Deleting the patches brings the mesh they hid back into view.
        source = vobj.Object.Source
        if source is not None and source.ViewObject is not None:
            source.ViewObject.Visibility = True
        return True

    def dumps(self):
        return None

    def loads(self, state):
        return None

    __getstate__ = dumps
    __setstate__ = loads


def ensure_view_provider(obj):
    """Give obj our view provider if it has none (a document saved without the GUI, e.g. by freecadcmd)."""
    try:
        vobj = obj.ViewObject
    except ReferenceError:          # deleted meanwhile
        return False
    if vobj is None or isinstance(getattr(vobj, "Proxy", None), ViewProviderQuadPatch):
        return False
    ViewProviderQuadPatch(vobj)
    ViewProviderQuadPatch.colour(obj)
    return True


def ensure_view_provider_later(obj):
    # On restore the GUI side of the document is read after the objects, so
    # look once it is done, from the event loop.
    QtCore.QTimer.singleShot(0, lambda: ensure_view_provider(obj))
