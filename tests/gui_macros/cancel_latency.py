# Measurement, not a test: how soon does Esc stop the Decompose command on a real mesh?  Run it with
#   QUADPATCH_GUI_OUT=DIR QUADPATCH_MESH=path/to/mesh.obj QUADPATCH_PRESS="0.9 3 6" xvfb-run -a freecad cancel_latency.py
# and read DIR/cancel_latency.json: per press time (seconds after the command started), the stage the bar
# showed, the seconds from the key press to the command's return, and whether the document was as before.
# QUADPATCH_PRESS_STAGE="checking the shape" presses once the bar has shown that stage for the press time.
import json
import os
import time

import FreeCAD
import FreeCADGui
import Mesh
from PySide import QtCore, QtGui

OUT = os.environ["QUADPATCH_GUI_OUT"]
FreeCADGui.activateWorkbench("QuadPatchWorkbench")
doc = FreeCAD.newDocument("Big")
mesh = doc.addObject("Mesh::Feature", "Big")
mesh.Mesh = Mesh.Mesh(os.environ["QUADPATCH_MESH"])
doc.recompute()
runs = []


def stage_shown():
    bar = FreeCADGui.getMainWindow().findChild(QtGui.QProgressBar, "QuadPatchProgressBar")
    box = bar.parentWidget() if bar is not None else None
    return (box.findChildren(QtGui.QLabel)[0].text(), bar.value()) if box is not None else (None, None)


for when in [float(x) for x in os.environ.get("QUADPATCH_PRESS", "0.9 2.5").split()]:
    pressed = {}

    def press():
        pressed["at"] = time.monotonic()
        pressed["stage"], pressed["bar"] = stage_shown()
        target = QtGui.QApplication.focusWidget() or FreeCADGui.getMainWindow()
        QtGui.QApplication.postEvent(target, QtGui.QKeyEvent(QtCore.QEvent.Type.KeyPress, QtCore.Qt.Key.Key_Escape,
                                                             QtCore.Qt.KeyboardModifier.NoModifier))
    before = ([o.Name for o in doc.Objects], list(doc.UndoNames), mesh.ViewObject.Visibility)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mesh)
    wanted = os.environ.get("QUADPATCH_PRESS_STAGE")
    poll = QtCore.QTimer()
    if wanted:
        def look():
            if "at" not in pressed and wanted in (stage_shown()[0] or ""):
                pressed.setdefault("seen", time.monotonic())
                if time.monotonic() - pressed["seen"] >= when:
                    press()
        poll.timeout.connect(look)
        poll.start(20)
    else:
        QtCore.QTimer.singleShot(int(when * 1000), press)
    start = time.monotonic()
    FreeCADGui.runCommand("QuadPatch_Decompose")
    back = time.monotonic()
    poll.stop()
    after = ([o.Name for o in doc.Objects], list(doc.UndoNames), mesh.ViewObject.Visibility)
    runs.append({"press_after": when, "stage": pressed.get("stage"), "bar": pressed.get("bar"),
                 "seconds_from_press": round(back - pressed["at"], 2) if "at" in pressed else None,
                 "command_seconds": round(back - start, 2), "same_document": before == after})
    for o in list(doc.Objects):        # start the next run from the mesh alone
        if o is not mesh:
            doc.removeObject(o.Name)
    mesh.ViewObject.Visibility = True
    FreeCADGui.updateGui()
    time.sleep(1.0)
with open(os.path.join(OUT, "cancel_latency.json"), "w") as f:
    json.dump({"triangles": mesh.Mesh.CountFacets, "runs": runs}, f, indent=1)
FreeCAD.closeDocument(doc.Name)
QtCore.QTimer.singleShot(0, FreeCADGui.getMainWindow().close)
