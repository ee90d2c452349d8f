# Run inside the FreeCAD GUI by tests/test_gui.py (freecad under xvfb-run):
# drives the workbench like a user would and writes what it saw to
# $QUADPATCH_GUI_OUT/result.json for the test to judge.  It never decides
# pass/fail itself; anything unexpected is recorded as "error".
#   QUADPATCH_GUI_MODE=full          the whole session (default)
#   QUADPATCH_GUI_MODE=registration  only: is the workbench there once, does it work
#   QUADPATCH_GUI_MODE=cancel        only: Esc and the Cancel button during long work
import json
import os
import sys
import time
import traceback

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

OUT = os.environ["QUADPATCH_GUI_OUT"]
MODE = os.environ.get("QUADPATCH_GUI_MODE", "full")
HERE = os.environ["QUADPATCH_GUI_MACROS"]
sys.path.insert(0, HERE)
result = {"mode": MODE, "steps": []}


def note(step, **values):
    result["steps"].append(step)
    result[step] = values


def faces_and_colours(obj):
    from freecad.quadpatch.gui import colours
    vobj = obj.ViewObject
    return {"faces": len(obj.Shape.Faces), "face_patch": list(obj.FacePatch),
            "colours": [list(c) for c in colours.shown_colours(vobj)], "status": obj.Status}


def touching_faces(shape):
    """Pairs (i, j), i < j, of face indices (from 0) that share an edge."""
    import Part
    faces = shape.Faces
    pairs = set()
    for edge in shape.Edges:
        near = [k for k, f in enumerate(faces) for a in shape.ancestorsOfType(edge, Part.Face) if a.isSame(f)]
        pairs |= {(a, b) for a in near for b in near if a < b}
    return sorted(pairs)


DIALOGS = []   # every message box shown during the session, in order


def close_message_boxes():
    """Accept any message box (and record its text): the test's stand-in for a user clicking OK."""
    for widget in QtGui.QApplication.topLevelWidgets():
        if isinstance(widget, QtGui.QMessageBox) and widget.isVisible():
            DIALOGS.append({"step": result["steps"][-1] if result["steps"] else None,
                            "title": widget.windowTitle(), "text": widget.text()})
            widget.done(0)


def press(name):
    """Click a button of the open task dialog, as a user would."""
    which = getattr(QtGui.QDialogButtonBox.StandardButton, name)
    for box in FreeCADGui.getMainWindow().findChildren(QtGui.QDialogButtonBox):
        button = box.button(which)
        if button is not None and button.isVisible():
            button.click()
            FreeCADGui.updateGui()
            return
    raise RuntimeError(f"no visible {name} button in a task dialog")


def registration():
    import freecad.quadpatch.init_gui as init_gui
    names = [w for w in FreeCADGui.listWorkbenches() if "QuadPatch" in w]
    FreeCADGui.activateWorkbench("QuadPatchWorkbench")
    toolbars = [t.windowTitle() for t in FreeCADGui.getMainWindow().findChildren(QtGui.QToolBar)
                if t.isVisible()]
    note("registration", workbenches=names, active=FreeCADGui.activeWorkbench().name(),
         register_again=init_gui.register(),
         init_gui_file=init_gui.__file__,
         modules=sorted(m for m in sys.modules if m.startswith("freecad.quadpatch.init_gui")),
         commands=sorted(c for c in FreeCADGui.listCommands() if c.startswith("QuadPatch")),
         toolbar="QuadPatch" in toolbars)


def make_grid_mesh(doc, name):
    import standin
    v, t = standin.folded_mesh()
    obj = doc.addObject("Mesh::Feature", name)
    obj.Mesh = standin.make_mesh(v, t)
    return obj


def decompose_step():
    """A new document, a mesh, the Decompose command: (doc, mesh, feature)."""
    from freecad.quadpatch import feature
    from freecad.quadpatch.gui import colours
    doc = FreeCAD.newDocument("QuadPatchGui")
    mesh = make_grid_mesh(doc, "Grid")
    doc.recompute()
    points_before = [tuple(p) for p in mesh.Mesh.Topology[0]]

    FreeCADGui.Selection.clearSelection()
    inactive = FreeCADGui.isCommandActive("QuadPatch_Decompose")
    FreeCADGui.Selection.addSelection(mesh)
    active = FreeCADGui.isCommandActive("QuadPatch_Decompose")
    undo_before = list(doc.UndoNames)
    FreeCADGui.runCommand("QuadPatch_Decompose")
    FreeCADGui.updateGui()
    status_after = FreeCADGui.getMainWindow().statusBar().currentMessage()
    feats = [o for o in doc.Objects if feature.is_quadpatch(o)]
    obj = feats[0]
    note("decompose", features=len(feats), command_inactive_without_mesh=not inactive,
         command_active_with_mesh=active, new_undo=list(doc.UndoNames)[:len(doc.UndoNames) - len(undo_before)],
         patches=obj.Patches, leftover=obj.LeftoverTriangles, source_hidden=not mesh.ViewObject.Visibility,
         mesh_unchanged=[tuple(p) for p in mesh.Mesh.Topology[0]] == points_before,
         expected_colours=[list(c) for c in colours.face_colours(obj.FacePatch, list(obj.PatchColour))],
         patch_colour=list(obj.PatchColour), touching=touching_faces(obj.Shape), legend=status_after,
         icon=obj.ViewObject.Proxy.getIcon(), icon_exists=os.path.isfile(obj.ViewObject.Proxy.getIcon()),
         children=[c.Name for c in obj.ViewObject.Proxy.claimChildren()],
         **faces_and_colours(obj))

    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewIsometric()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    FreeCADGui.updateGui()
    png = os.path.join(OUT, "view.png")
    view.saveImage(png, 400, 300, "White")
    note("image", path=png)
    return doc, mesh, obj


def task_panel_step(doc, obj):
    from freecad.quadpatch import feature
    # Task panel: Apply shows live numbers, Cancel restores, OK keeps.
    vp = obj.ViewObject.Proxy
    vp.doubleClicked(obj.ViewObject)
    FreeCADGui.updateGui()
    panel = vp.panel
    opened = FreeCADGui.Control.activeDialog()
    before = feature.parameters(obj)
    shown = {name: editor_facts(w) for name, w in panel.widgets.items()}
    panel.widgets["KeepTriangles"].setChecked(False)
    panel.widgets["Qmax"].setValue(60.0)
    press("Apply")
    applied = {"faces": obj.Faces, "qmax": obj.Qmax.Value, "text": panel.results.text(),
               "wraps": panel.results.wordWrap()}
    press("Cancel")
    FreeCADGui.updateGui()
    cancelled = {"params_restored": feature.parameters(obj) == before, "faces": obj.Faces,
                 "dialog_closed": not FreeCADGui.Control.activeDialog()}
    FreeCADGui.ActiveDocument.setEdit(obj.Name, 0)
    FreeCADGui.updateGui()
    vp.panel.widgets["Degree"].setCurrentText("1")
    press("Ok")
    FreeCADGui.updateGui()
    note("task_panel", opened=opened, applied=applied, cancelled=cancelled, shown=shown,
         accepted={"degree": obj.Degree, "status": obj.Status,
                   "dialog_closed": not FreeCADGui.Control.activeDialog()},
         undo_after_ok=list(doc.UndoNames)[:1])


def full_session():
    from freecad.quadpatch import feature
    doc, mesh, obj = decompose_step()
    # A parameter change is one undoable step; undo restores shape and colours.
    doc.openTransaction("Keep no triangles")
    obj.KeepTriangles = False
    doc.recompute()
    doc.commitTransaction()
    changed = faces_and_colours(obj)
    doc.undo()
    FreeCADGui.updateGui()
    undone = faces_and_colours(obj)
    doc.undo()                     # the command itself
    FreeCADGui.updateGui()
    after_undo_all = [o.Name for o in doc.Objects]
    mesh_visible_after_undo = mesh.ViewObject.Visibility
    doc.redo()
    FreeCADGui.updateGui()
    obj = doc.getObject(obj.Name)
    note("undo", changed=changed, undone=undone, undone_keep=obj is not None and obj.KeepTriangles,
         after_undo_all=after_undo_all, mesh_visible_after_undo=mesh_visible_after_undo,
         mesh_hidden_after_redo=not mesh.ViewObject.Visibility, redone=obj is not None and feature.is_quadpatch(obj),
         redone_faces=obj.Faces if obj is not None else None)

    task_panel_step(doc, obj)

    # Save, close, reopen: the proxies come back and recompute still works.
    path = os.path.join(OUT, "session.FCStd")
    doc.saveAs(path)
    name = obj.Name
    FreeCAD.closeDocument(doc.Name)
    doc = FreeCAD.openDocument(path)
    obj = doc.getObject(name)
    reopened = faces_and_colours(obj)
    obj.KeepTriangles = False
    doc.recompute()
    FreeCADGui.updateGui()
    note("reopen", proxy=type(obj.Proxy).__name__, view_proxy=type(obj.ViewObject.Proxy).__name__,
         degree=obj.Degree, recomputed=faces_and_colours(obj), **reopened)

    # A document written by freecadcmd (no view provider saved) gets ours on opening.
    app_doc = os.environ.get("QUADPATCH_APP_DOC")
    if app_doc:
        other = FreeCAD.openDocument(app_doc)
        FreeCADGui.updateGui()
        made = [o for o in other.Objects if feature.is_quadpatch(o)][0]
        note("app_document", view_proxy=type(made.ViewObject.Proxy).__name__,
             **faces_and_colours(made))
        FreeCAD.closeDocument(other.Name)
        FreeCAD.setActiveDocument(doc.Name)

    export_and_bad_meshes(doc, obj)
    background()
    import ux_session
    ux_session.run(note, doc, obj, report_view_text, press, DIALOGS)

    preferences(doc)
    FreeCAD.closeDocument(doc.Name)

def export_and_bad_meshes(doc, obj):
    from freecad.quadpatch import feature
    from freecad.quadpatch.gui import commands
    # Export through the command's own function (the file dialog is Qt's).
    step = os.path.join(OUT, "patches.step")
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj)
    export_active = FreeCADGui.isCommandActive("QuadPatch_Export")
    ok = commands.export([obj], step)
    note("export", active=export_active, ok=ok, size=os.path.getsize(step) if os.path.exists(step) else 0)

    # A mesh without triangles: a dialog (closed here as a user would), no crash, no new object.
    empty = doc.addObject("Mesh::Feature", "Empty")
    doc.recompute()
    names = [o.Name for o in doc.Objects]
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(empty)
    seen = len(DIALOGS)
    FreeCADGui.runCommand("QuadPatch_Decompose")
    note("bad_mesh", dialogs=DIALOGS[seen:], objects_unchanged=[o.Name for o in doc.Objects] == names,
         empty_visible=empty.ViewObject.Visibility)

    # A good and a bad mesh selected together: the good one gets its feature.
    good = make_grid_mesh(doc, "Grid2")
    doc.recompute()
    before = {o.Name for o in doc.Objects}
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(empty)
    FreeCADGui.Selection.addSelection(good)
    seen = len(DIALOGS)
    FreeCADGui.runCommand("QuadPatch_Decompose")
    new = sorted({o.Name for o in doc.Objects} - before)
    sources = [doc.getObject(n).Source.Name for n in new if feature.is_quadpatch(doc.getObject(n))]
    note("mixed", dialogs=DIALOGS[seen:], sources=sources, undo=list(doc.UndoNames)[:1])


def background():
    from freecad.quadpatch import feature
    # Long work runs off the GUI thread: events are processed meanwhile, the
    # result and the worker's exceptions come back to this thread.
    from freecad.quadpatch.feature import StageProgress
    from freecad.quadpatch.gui.background import run_in_background
    ticks = []
    tick_timer = QtCore.QTimer()
    tick_timer.timeout.connect(lambda: ticks.append(1))
    tick_timer.start(10)

    def slow(progress):
        for k in range(10):
            progress("waiting", k / 10)
            time.sleep(0.05)
        return 42

    def failing(progress):
        progress("failing", 0.0)
        raise feature.MeshError("bad on purpose")

    def run(compute, bar):
        """As the feature runs its work: the bar is closed whatever happens (a bar left
        running makes FreeCAD refuse to close its main window)."""
        try:
            return run_in_background(compute, bar)
        finally:
            bar.close()

    value = run(slow, StageProgress("test"))
    tick_timer.stop()
    try:
        run(failing, StageProgress("test"))
        raised = None
    except feature.MeshError as exc:
        raised = str(exc)

    note("background", value=value, ticks_while_working=len(ticks), raised=raised)


def preferences(doc):
    from freecad.quadpatch import feature
    # The preferences page is in FreeCAD's Preferences dialog, and what it
    # saves becomes the default of the next feature.
    seen = {}

    def edit_preferences():
        for w in QtGui.QApplication.topLevelWidgets():
            if isinstance(w, QtGui.QDialog) and w.isVisible() and not isinstance(w, QtGui.QMessageBox):
                try:
                    seen["groups"] = item_texts(w)
                    page = w.findChild(QtGui.QWidget, "QuadPatchPreferences")
                    widgets = {x.objectName(): x for x in (page.findChildren(QtGui.QWidget) if page else [])
                               if isinstance(x, EDITORS) and x.isVisible()}
                    seen["widgets"] = sorted(widgets)
                    seen["editors"] = {name: editor_facts(x) for name, x in widgets.items()}
                    widgets["Qmax"].setValue(70.0)
                except Exception:          # recorded, and the dialog closed all the same
                    seen["error"] = traceback.format_exc()
                w.accept()

    prefs_timer = QtCore.QTimer()
    prefs_timer.timeout.connect(edit_preferences)
    prefs_timer.start(100)
    FreeCADGui.showPreferences("QuadPatch", 0)
    prefs_timer.stop()
    saved = FreeCAD.ParamGet(feature.PREFERENCES).GetFloat("Qmax", -1.0)
    from freecad.quadpatch import make_patches
    made = make_patches(make_grid_mesh(doc, "Grid3"))
    note("preferences", saved_qmax=saved, new_feature_qmax=made.Qmax.Value, **seen)


EDITORS = (QtGui.QAbstractSpinBox, QtGui.QComboBox, QtGui.QCheckBox)


def editor_facts(w):
    """What a parameter's editor offers: its kind, value, range or choices, and whether it has a tooltip."""
    facts = {"tooltip": bool(w.toolTip()), "type": w.metaObject().className(),
             "value": w.value() if hasattr(w, "value") else None,
             "minimum": w.minimum() if hasattr(w, "minimum") else None,
             "maximum": w.maximum() if hasattr(w, "maximum") else None}
    if isinstance(w, QtGui.QComboBox):
        facts["choices"] = [w.itemText(i) for i in range(w.count())]
        facts["value"] = w.currentText()
    elif isinstance(w, QtGui.QCheckBox):
        facts["value"] = w.isChecked()
    return facts


def item_texts(widget):
    """Every item's text in the item views below widget, trees walked whole
    (FreeCAD 0.20 lists the preference groups in a QListWidget, 1.0 in a tree)."""
    texts = []
    for view in widget.findChildren(QtGui.QAbstractItemView):
        model = view.model()
        if model is None:
            continue
        todo = [QtCore.QModelIndex()]
        while todo:
            parent = todo.pop()
            for row in range(model.rowCount(parent)):
                index = model.index(row, 0, parent)
                text = model.data(index)
                if text:
                    texts.append(str(text))
                todo.append(index)
    return texts


def report_view_text():
    dock = FreeCADGui.getMainWindow().findChild(QtGui.QDockWidget, "Report view")
    widget = dock.widget() if dock else None
    return widget.toPlainText() if hasattr(widget, "toPlainText") else ""


def main():
    started = time.time()
    timer = QtCore.QTimer()
    timer.timeout.connect(close_message_boxes)
    timer.start(100)
    try:
        registration()
        if MODE == "full":
            full_session()
        elif MODE == "cancel":
            import cancel_session
            cancel_session.run(note, report_view_text, press)
    except Exception:
        result["error"] = traceback.format_exc()
    for name in list(FreeCAD.listDocuments()):
        FreeCAD.closeDocument(name)
    FreeCADGui.updateGui()
    timer.stop()
    result["dialogs"] = DIALOGS
    result["report_view"] = report_view_text()
    result["seconds"] = round(time.time() - started, 2)
    with open(os.path.join(OUT, "result.json"), "w") as f:
        json.dump(result, f, indent=1, default=str)
    QtCore.QTimer.singleShot(0, FreeCADGui.getMainWindow().close)


main()
