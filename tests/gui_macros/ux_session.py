"""The usability part of the full GUI session, run inside FreeCAD by gui_session.py.

Each function drives one thing a user does (a feature failing and mending,
decomposing a mesh twice, exporting without an extension, the zebra view,
inspecting a patch, the parameter editors, help) and records what FreeCAD
showed: document state, report-view lines, status-bar text, pixels.
"""
import os

import FreeCADGui
from PySide import QtCore, QtGui

OUT = os.environ["QUADPATCH_GUI_OUT"]


class Lines:
    """The report-view lines written since it was made."""

    def __init__(self, report_view_text):
        self.read = report_view_text
        self.start = len(report_view_text().splitlines())

    def new(self):
        return self.read().splitlines()[self.start:]


def status_text():
    return FreeCADGui.getMainWindow().statusBar().currentMessage()


def patch_info():
    """The status-bar field the patch inspector writes to ("" if hidden)."""
    label = FreeCADGui.getMainWindow().statusBar().findChild(QtGui.QLabel, "QuadPatchPatchInfo")
    return label.text() if label is not None and label.isVisible() else ""


def failing_and_mending(doc, mesh, report_view_text):
    """A parameter the core refuses: FreeCAD's error mark, the reason in Status, one line; then mended."""
    from freecad.quadpatch import make_patches
    obj = make_patches(mesh)
    lines = Lines(report_view_text)
    obj.MinPolygonQuads = 0
    doc.recompute()
    FreeCADGui.updateGui()
    failed = {"state": list(obj.State), "valid": obj.isValid(), "status": obj.Status,
              "status_string": obj.getStatusString(), "null_shape": obj.Shape.isNull(),
              "source_visible": bool(mesh.ViewObject.Visibility), "lines": lines.new()}
    lines = Lines(report_view_text)
    obj.MinPolygonQuads = 2
    doc.recompute()
    FreeCADGui.updateGui()
    mended = {"state": list(obj.State), "status": obj.Status, "source_visible": bool(mesh.ViewObject.Visibility),
              "lines": lines.new()}
    return obj, {"failed": failed, "mended": mended}


def decompose_twice(doc, obj, report_view_text):
    """Decompose a mesh that already has a feature: no second feature, the first one selected."""
    names = [o.Name for o in doc.Objects]
    undo = list(doc.UndoNames)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj.Source)
    lines = Lines(report_view_text)
    FreeCADGui.runCommand("QuadPatch_Decompose")
    FreeCADGui.updateGui()
    return {"same_objects": [o.Name for o in doc.Objects] == names, "same_undo": list(doc.UndoNames) == undo,
            "selected": [o.Name for o in FreeCADGui.Selection.getSelection()], "feature": obj.Name,
            "lines": lines.new(), "status": status_text()}


def decompose_new(doc, report_view_text):
    import gui_session
    mesh = gui_session.make_grid_mesh(doc, "Grid5")
    doc.recompute()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mesh)
    lines = Lines(report_view_text)
    FreeCADGui.runCommand("QuadPatch_Decompose")
    FreeCADGui.updateGui()
    return {"lines": lines.new(), "status": status_text()}


class DialogWatch:
    """Records the file dialogs that open; fills in one like a user (filter, name, Save) if asked to."""

    def __init__(self, name_filter=None, file_name=None):
        self.seen, self.name_filter, self.file_name = [], name_filter, file_name
        self.timer = QtCore.QTimer()
        self.timer.timeout.connect(self.look)
        self.timer.start(100)

    def look(self):
        for w in QtGui.QApplication.topLevelWidgets():
            if isinstance(w, QtGui.QFileDialog) and w.isVisible():
                self.seen.append(w.objectName())
                if self.file_name:       # as a user: pick the filter, type a name without extension, Save
                    w.selectNameFilter(self.name_filter)
                    w.setDirectory(os.path.dirname(self.file_name))
                    edit = [e for e in w.findChildren(QtGui.QLineEdit) if e.isVisible()][0]
                    edit.setText(os.path.basename(self.file_name))
                    w.accept()
                else:
                    w.reject()

    def stop(self):
        self.timer.stop()
        return self.seen


def exporting(doc, good, bad, dialogs):
    """Export: refused before the file dialog for a feature without surfaces; the filter's extension added."""
    seen = len(dialogs)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(bad)
    watch = DialogWatch()
    FreeCADGui.runCommand("QuadPatch_Export")
    FreeCADGui.updateGui()
    refused = {"file_dialogs": watch.stop(), "messages": [d["text"] for d in dialogs[seen:]]}
    target = os.path.join(OUT, "no-extension")
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(good)
    watch = DialogWatch("IGES (*.iges *.igs)", target)
    FreeCADGui.runCommand("QuadPatch_Export")
    FreeCADGui.updateGui()
    written = {"file_dialogs": watch.stop(), "iges": os.path.isfile(target + ".iges"),
               "bare": os.path.exists(target), "step": os.path.exists(target + ".step")}
    return {"refused": refused, "written": written}


def view_pixels(name):
    """The 3D view as an (h, w, 3) list of rows, read back from a PNG saved by FreeCAD."""
    path = os.path.join(OUT, name)
    FreeCADGui.Selection.clearSelection()       # FreeCAD's selection colour would hide the faces' own
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewIsometric()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    FreeCADGui.updateGui()
    view.saveImage(path, 400, 300, "White")
    return path


def zebra(doc, obj):
    """The zebra display option: grey and striped while on, the patch colours back when off."""
    for other in doc.Objects:
        other.ViewObject.Visibility = other is obj
    obj.ViewObject.Zebra = True
    FreeCADGui.updateGui()
    on = view_pixels("zebra.png")
    nodes = obj.ViewObject.RootNode.getNumChildren()
    obj.ViewObject.Zebra = False
    FreeCADGui.updateGui()
    off = view_pixels("zebra-off.png")
    return {"on": on, "off": off, "property": "Zebra" in obj.ViewObject.PropertiesList,
            "children_on": nodes, "children_off": obj.ViewObject.RootNode.getNumChildren()}


def inspecting(obj):
    """Picking faces tells their patch; Inspect patch fades the rest and draws its grid; Show all undoes it."""
    from freecad.quadpatch.gui import colours, patch_inspector
    obj.KeepTriangles = True          # leftover triangles as faces, to pick one
    obj.Document.recompute([obj])
    face_patch = list(obj.FacePatch)
    patch_face = face_patch.index(0) + 1
    left_face = face_patch.index(-1) + 1 if -1 in face_patch else None
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj, f"Face{left_face}")
    FreeCADGui.updateGui()
    leftover_text = patch_info()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj, f"Face{patch_face}")
    FreeCADGui.updateGui()
    patch_text = patch_info()
    active = FreeCADGui.isCommandActive("QuadPatch_InspectPatch")
    FreeCADGui.runCommand("QuadPatch_InspectPatch")
    FreeCADGui.updateGui()
    shown = colours.shown_colours(obj.ViewObject)
    overlay = patch_inspector._Overlay.node
    lines = overlay.getChild(3).numVertices.getNum() if overlay is not None else 0
    inspected = {"opaque": [i + 1 for i, c in enumerate(shown) if c[3] == 0.0],
                 "faded": sum(1 for c in shown if c[3] > 0.5), "grid_lines": lines,
                 "in_scene": overlay is not None and
                 FreeCADGui.ActiveDocument.ActiveView.getSceneGraph().findChild(overlay) >= 0}
    FreeCADGui.runCommand("QuadPatch_ShowAllPatches")
    FreeCADGui.updateGui()
    FreeCADGui.Selection.clearSelection()
    cleared = patch_info()
    shown = colours.shown_colours(obj.ViewObject)
    return {"patch_face": patch_face, "patch_text": patch_text, "leftover_text": leftover_text,
            "grid": list(obj.PatchGrid)[:2], "cleared": cleared, "command_active": active, "inspected": inspected,
            "after_show_all": {"faded": sum(1 for c in shown if c[3] > 0.0),
                               "overlay": patch_inspector._Overlay.node is not None}}


def parameter_editors(obj, press):
    """The task panel's editors: labels with symbols, groups, units, tooltips, improved-only ones greyed out."""
    vp = obj.ViewObject.Proxy
    vp.doubleClicked(obj.ViewObject)
    FreeCADGui.updateGui()
    form = vp.panel.parameters
    facts = {"labels": {k: w.text() for k, w in form.labels.items()},
             "groups": [b.title() for b in form.boxes.values()],
             "suffixes": {k: w.suffix() for k, w in form.widgets.items() if hasattr(w, "suffix")},
             "tooltips": {k: w.toolTip() for k, w in form.widgets.items()}}
    method = form.widgets["Method"]
    method.setCurrentText("paper")
    FreeCADGui.updateGui()
    facts["enabled_paper"] = {k: w.isEnabled() for k, w in form.widgets.items()}
    method.setCurrentText("improved")
    FreeCADGui.updateGui()
    facts["enabled_improved"] = {k: w.isEnabled() for k, w in form.widgets.items()}
    facts["results"] = vp.panel.results.text()
    facts["legend"] = vp.panel.legend.text()
    press("Cancel")
    FreeCADGui.updateGui()
    return facts


def help_entry():
    from freecad.quadpatch.gui import commands
    target = commands.help_target()
    menu = [a.text() for m in FreeCADGui.getMainWindow().menuBar().findChildren(QtGui.QMenu)
            if "QuadPatch" in m.title() for a in m.actions()]
    return {"target": target.toLocalFile() if target is not None else None,
            "exists": target is not None and os.path.isfile(target.toLocalFile()), "menu": menu}


def run(note, doc, obj, report_view_text, press, dialogs):
    import gui_session
    from freecad.quadpatch.colours import PALETTE
    mesh = gui_session.make_grid_mesh(doc, "Grid4")
    doc.recompute()
    failing, facts = failing_and_mending(doc, mesh, report_view_text)
    note("failure", **facts)
    note("decompose_twice", **decompose_twice(doc, obj, report_view_text))
    note("decompose_new", **decompose_new(doc, report_view_text))
    failing.MinPolygonQuads = 0
    doc.recompute()
    note("export_ux", **exporting(doc, obj, failing, dialogs))
    note("zebra", **zebra(doc, obj))
    note("inspect", **inspecting(obj))
    note("editors", **parameter_editors(obj, press))
    note("help", **help_entry())
    note("palette", palette=[list(c) for c in PALETTE])
