"""Looking at one patch: what a picked face is, isolating it, and its grid lines.

Why: each patch is one B-spline face, and a face alone says only "FaceN".
Picking a face of a QuadPatch feature shows, in a status-bar field, which
patch it is, its quad rows and columns and the mesh triangles it covers (a
selection observer), until the selection changes.  **Inspect patch** fades every other face and draws the
patch's grid lines (the surface's knot lines, which pass through the mesh
vertices of the grid) as an overlay in the 3D view; **Show all patches**
takes that back.  Neither changes the document: the overlay is no document
object and the faded colours are view properties.
"""
import FreeCAD
import FreeCADGui
from PySide import QtGui

from .. import feature
from . import icon

QT_TRANSLATE_NOOP = FreeCAD.Qt.QT_TRANSLATE_NOOP
tr = FreeCAD.Qt.translate
GRID_COLOUR = (0.05, 0.05, 0.05)
SAMPLES_PER_CELL = 4          # points per grid cell along a grid line
_SHOWN_TRIANGLES = 8          # mesh triangle numbers listed in the description


def picked_face(sel=None):
    """(feature, face index from 0) of the first selected face of a QuadPatch feature, or (None, None)."""
    for item in sel if sel is not None else FreeCADGui.Selection.getSelectionEx():
        if feature.is_quadpatch(item.Object):
            for name in item.SubElementNames:
                if name.startswith("Face") and name[4:].isdigit():
                    return item.Object, int(name[4:]) - 1
    return None, None


def patch_facts(obj, face):
    """What face ``face`` (from 0) of ``obj`` is: a dict with patch, rows, columns, quads, triangles.

    ``patch`` is -1 for a leftover triangle; ``triangles`` are the mesh
    triangle indices (from 0) the face covers.
    """
    face_patch = list(obj.FacePatch)
    k = face_patch[face] if 0 <= face < len(face_patch) else None
    if k is None:
        return None
    if k < 0:
        face_triangle = list(obj.FaceTriangle)
        tri = face_triangle[face] if face < len(face_triangle) else -1
        return {"patch": -1, "face": face, "triangles": [tri] if tri >= 0 else []}
    triangle_patch = list(obj.TrianglePatch)
    grid = list(obj.PatchGrid)
    rows, columns = (grid[2 * k], grid[2 * k + 1]) if len(grid) >= 2 * k + 2 else (0, 0)
    return {"patch": k, "face": face, "rows": rows, "columns": columns, "quads": rows * columns,
            "triangles": [t for t, p in enumerate(triangle_patch) if p == k]}


def describe(obj, face):
    """One line about face ``face`` of ``obj`` for the status bar."""
    facts = patch_facts(obj, face)
    if facts is None:
        return ""
    tris = facts["triangles"]
    listed = ", ".join(f"#{t}" for t in tris[:_SHOWN_TRIANGLES]) + (", ..." if len(tris) > _SHOWN_TRIANGLES else "")
    if facts["patch"] < 0:
        return tr("QuadPatch", "{} Face{}: leftover triangle {} of the mesh (a planar face)").format(
            obj.Label, face + 1, listed)
    return tr("QuadPatch", "{} Face{}: patch {}, {} x {} quads ({} quads), covers {} mesh triangles: {}").format(
        obj.Label, face + 1, facts["patch"], facts["rows"], facts["columns"], facts["quads"], len(tris), listed)


class _SelectionWatcher:
    """Says in the status bar what a picked QuadPatch face is, in a field of its own that stays until the
    selection changes (FreeCAD's preselection messages would soon overwrite a plain message)."""

    last = ""

    @staticmethod
    def field():
        status = FreeCADGui.getMainWindow().statusBar()
        label = status.findChild(QtGui.QLabel, "QuadPatchPatchInfo")
        if label is None:
            label = QtGui.QLabel(status)
            label.setObjectName("QuadPatchPatchInfo")
            status.addWidget(label, 1)
        return label

    def show(self, text):
        _SelectionWatcher.last = text
        label = self.field()
        label.setText(text)
        label.setVisible(bool(text))

    def addSelection(self, doc, name, sub, point):
        obj = FreeCAD.getDocument(doc).getObject(name) if doc in FreeCAD.listDocuments() else None
        if obj is None or not feature.is_quadpatch(obj) or not (sub or "").startswith("Face"):
            return
        if sub[4:].isdigit():
            self.show(describe(obj, int(sub[4:]) - 1))

    def removeSelection(self, doc, name, sub):
        if _SelectionWatcher.last:
            self.show("")

    def clearSelection(self, doc):
        if _SelectionWatcher.last:
            self.show("")


_WATCHER = []


def watch_selection():
    """Install the selection observer once."""
    if not _WATCHER:
        _WATCHER.append(_SelectionWatcher())
        FreeCADGui.Selection.addObserver(_WATCHER[0])


def grid_lines(face, samples=SAMPLES_PER_CELL):
    """The patch's grid lines as point lists (global coordinates): the face's knot lines in u and in v."""
    surface = face.Surface
    u0, u1, v0, v1 = face.ParameterRange
    us = [u for u in surface.getUKnots() if u0 - 1e-12 <= u <= u1 + 1e-12]
    vs = [v for v in surface.getVKnots() if v0 - 1e-12 <= v <= v1 + 1e-12]

    def along(knots, count):
        return [a + (b - a) * i / samples for a, b in zip(knots, knots[1:]) for i in range(samples)] + knots[-1:]
    lines = [[face.valueAt(u, v) for v in along(vs, samples)] for u in us]
    lines += [[face.valueAt(u, v) for u in along(us, samples)] for v in vs]
    return lines


class _Overlay:
    """The grid lines drawn over the 3D view (no document object)."""

    node = None
    view = None

    @classmethod
    def show(cls, lines):
        from pivy import coin
        cls.clear()
        view = FreeCADGui.ActiveDocument.ActiveView
        root = coin.SoSeparator()
        root.setName("QuadPatchGrid")
        style = coin.SoDrawStyle()
        style.lineWidth = 2
        colour = coin.SoBaseColor()
        colour.rgb.setValue(*GRID_COLOUR)
        points = [p for line in lines for p in line]
        coords = coin.SoCoordinate3()
        coords.point.setValues(0, len(points), [(p.x, p.y, p.z) for p in points])
        strips = coin.SoLineSet()
        strips.numVertices.setValues(0, len(lines), [len(line) for line in lines])
        for node in (style, colour, coords, strips):
            root.addChild(node)
        view.getSceneGraph().addChild(root)
        cls.node, cls.view = root, view

    @classmethod
    def clear(cls):
        if cls.node is not None:
            try:
                cls.view.getSceneGraph().removeChild(cls.node)
            except Exception:         # the view was closed meanwhile
                pass
        cls.node = cls.view = None


_ISOLATED = []     # the features whose other faces are faded


def inspect_patch(obj, face):
    """Fade all faces of obj but ``face`` (from 0), draw its grid lines, say what it is; returns the facts."""
    show_all()
    faces = obj.Shape.Faces
    from .view_provider import ViewProviderQuadPatch
    ViewProviderQuadPatch.colour(obj, faded=[i for i in range(len(faces)) if i != face])
    _ISOLATED.append(obj)
    facts = patch_facts(obj, face)
    lines = grid_lines(faces[face]) if facts and facts["patch"] >= 0 else []
    if lines:
        _Overlay.show(lines)
    FreeCAD.Console.PrintMessage(f"QuadPatch: {describe(obj, face)}\n")
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj, f"Face{face + 1}")      # the status bar field says what it is
    return dict(facts or {}, grid_lines=len(lines))


def show_all():
    """Undo inspect_patch: every face in its colour again, no grid lines."""
    _Overlay.clear()
    from .view_provider import ViewProviderQuadPatch
    while _ISOLATED:
        obj = _ISOLATED.pop()
        try:
            ViewProviderQuadPatch.colour(obj)
        except ReferenceError:        # deleted meanwhile
            pass


def patch_face(obj, patch):
    """The face index (from 0) of patch number ``patch``, or None."""
    face_patch = list(obj.FacePatch)
    return face_patch.index(patch) if patch in face_patch else None


class InspectPatchCommand:
    def GetResources(self):
        return {
            "Pixmap": icon("QuadPatch_Inspect"),
            "MenuText": QT_TRANSLATE_NOOP("QuadPatch_InspectPatch", "Inspect patch..."),
            "ToolTip": QT_TRANSLATE_NOOP("QuadPatch_InspectPatch",
                                         "Isolate the selected face's patch (or one chosen by number): the other "
                                         "faces fade, its grid lines are drawn and the status bar says its rows, "
                                         "columns and mesh triangles"),
        }

    def IsActive(self):
        return any(feature.is_quadpatch(o) for o in FreeCADGui.Selection.getSelection())

    def Activated(self):
        obj, face = picked_face()
        if obj is None:
            obj = [o for o in FreeCADGui.Selection.getSelection() if feature.is_quadpatch(o)][0]
            if obj.Patches < 1:
                FreeCAD.Console.PrintWarning(f"QuadPatch {obj.Label}: no patches to inspect\n")
                return
            patch, ok = QtGui.QInputDialog.getInt(FreeCADGui.getMainWindow(), tr("QuadPatch", "Inspect patch"),
                                                  tr("QuadPatch", "Patch number:"), 0, 0, obj.Patches - 1)
            face = patch_face(obj, patch) if ok else None
            if face is None:
                return
        inspect_patch(obj, face)


class ShowAllCommand:
    def GetResources(self):
        return {
            "Pixmap": icon("QuadPatchFeature"),
            "MenuText": QT_TRANSLATE_NOOP("QuadPatch_ShowAllPatches", "Show all patches"),
            "ToolTip": QT_TRANSLATE_NOOP("QuadPatch_ShowAllPatches",
                                         "End the inspection of a patch: every face in its colour, no grid lines"),
        }

    def IsActive(self):
        return bool(_ISOLATED) or _Overlay.node is not None

    def Activated(self):
        show_all()
