"""View provider of the QuadPatch feature: face colours, the zebra view, icon, double-click to edit.

A failed recompute shows the source mesh again (the feature then has no
faces to show, and FreeCAD marks it failed in the tree); the next good one
hides it again.  The ``Zebra`` view property (Display Options) shows the
surfaces neutral grey and lit, with stripes mirrored from an environment
map, so that kinks and wobbles in the surfaces show up.
"""
import FreeCAD
import FreeCADGui
from PySide import QtCore

from . import icon
from .colours import apply_face_colours

QT_TRANSLATE_NOOP = FreeCAD.Qt.QT_TRANSLATE_NOOP
ZEBRA_GREY = (0.75, 0.75, 0.75)
STRIPES = 8                 # black and white stripe pairs across the environment map


def zebra_node():
    """Coin nodes that make what follows them grey, lit and striped: (SoGroup, not a separator)."""
    from pivy import coin
    group = coin.SoGroup()
    group.setName("QuadPatchZebra")
    binding = coin.SoMaterialBinding()
    binding.value = coin.SoMaterialBinding.OVERALL
    binding.setOverride(True)
    material = coin.SoMaterial()
    material.diffuseColor.setValue(*ZEBRA_GREY)
    material.specularColor.setValue(0.4, 0.4, 0.4)
    material.shininess.setValue(0.5)
    material.setOverride(True)
    texture = coin.SoTexture2()
    width, height = 4, 16 * STRIPES
    rows = [(255 if (y * STRIPES * 2 // height) % 2 else 40) for y in range(height)]
    texture.image.setValue(coin.SbVec2s(width, height), 1, bytes(v for v in rows for _ in range(width)))
    texture.model = coin.SoTexture2.MODULATE
    for node in (binding, material, coin.SoTextureCoordinateEnvironment(), texture):
        group.addChild(node)
    return group


class ViewProviderQuadPatch:
    def __init__(self, vobj):
        vobj.Proxy = self
        self.ensure_properties(vobj)

    @staticmethod
    def ensure_properties(vobj):
        if "Zebra" not in vobj.PropertiesList:
            vobj.addProperty("App::PropertyBool", "Zebra", "Display Options",
                             QT_TRANSLATE_NOOP("App::Property", "Show the surfaces grey with zebra stripes, "
                                               "to judge their smoothness"))

    def attach(self, vobj):
        self.Object = vobj.Object
        self.zebra = None

    def getIcon(self):
        return icon("QuadPatchFeature")

    def updateData(self, obj, prop):
        if prop == "FacePatch":
            self.colour(obj)
        elif prop == "Status":
            self.show_source_on_failure(obj)

    @staticmethod
    def show_source_on_failure(obj):
        source = obj.Source
        if source is None or source.ViewObject is None or obj.ViewObject is None:
            return
        if obj.Status not in ("OK", ""):
            source.ViewObject.Visibility = True
        elif obj.ViewObject.Visibility:
            source.ViewObject.Visibility = False

    def onChanged(self, vobj, prop):
        if prop == "Zebra" and (vobj.Zebra or getattr(self, "zebra", None) is not None):
            self.show_zebra(vobj, bool(vobj.Zebra))

    def show_zebra(self, vobj, on):
        # The nodes first: making them loads pivy, which reading RootNode needs.
        node = zebra_node() if on else None
        root = vobj.RootNode
        zebra = getattr(self, "zebra", None)
        if zebra is not None and root.findChild(zebra) >= 0:
            root.removeChild(zebra)
        self.zebra = node
        if node is not None:
            root.insertChild(node, 0)

    @staticmethod
    def colour(obj, faded=()):
        """Colour every face by its patch; skipped while FacePatch and Shape disagree (mid-recompute)."""
        vobj = obj.ViewObject
        faces = len(obj.Shape.Faces) if not obj.Shape.isNull() else 0
        if vobj is None or len(obj.FacePatch) != faces or faces == 0:
            return
        scheme = list(getattr(obj, "PatchColour", []))
        apply_face_colours(vobj, obj.FacePatch, scheme if len(scheme) == obj.Patches else None, faded)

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


def restored_view_provider(obj):
    """A restored feature's view provider gets the view properties added since its file was written."""
    try:
        vobj = obj.ViewObject
    except ReferenceError:
        return
    if vobj is not None and isinstance(getattr(vobj, "Proxy", None), ViewProviderQuadPatch):
        ViewProviderQuadPatch.ensure_properties(vobj)


def ensure_view_provider_later(obj):
    # On restore the GUI side of the document is read after the objects, so
    # look once it is done, from the event loop.
    QtCore.QTimer.singleShot(0, lambda: ensure_view_provider(obj) or restored_view_provider(obj))
