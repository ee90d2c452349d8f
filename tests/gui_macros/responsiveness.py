# Measurement, not a test: how long does the GUI go without processing events
# while the Decompose command runs on a large mesh?  Run it with
#   QUADPATCH_GUI_OUT=DIR QUADPATCH_MESH=path/to/mesh.obj xvfb-run -a freecad responsiveness.py
# and read DIR/responsiveness.json: total seconds, the longest stretch without
# a 50 ms timer tick (the window was frozen that long), status bar messages seen.
import json
import os
import time

import FreeCAD
import FreeCADGui
import Mesh
from PySide import QtCore, QtGui

OUT = os.environ["QUADPATCH_GUI_OUT"]
ticks, messages = [], []
bar = FreeCADGui.getMainWindow().statusBar()


def tick():
    ticks.append(time.time())
    ours = bar.findChild(QtGui.QWidget, "QuadPatchProgress")      # the workbench's progress field, while up
    labels = ours.findChildren(QtGui.QLabel) if ours is not None and ours.isVisible() else []
    text = labels[0].text() if labels else bar.currentMessage()
    if text and (not messages or messages[-1][1] != text):
        messages.append((round(ticks[-1] - start, 2), text))


FreeCADGui.activateWorkbench("QuadPatchWorkbench")
doc = FreeCAD.newDocument("Big")
mesh = doc.addObject("Mesh::Feature", "Big")
mesh.Mesh = Mesh.Mesh(os.environ["QUADPATCH_MESH"])
doc.recompute()
FreeCADGui.Selection.addSelection(mesh)
timer = QtCore.QTimer()
timer.timeout.connect(tick)
start = time.time()
timer.start(50)
ticks.append(start)
FreeCADGui.runCommand("QuadPatch_Decompose")
end = time.time()
ticks.append(end)
timer.stop()
obj = [o for o in doc.Objects if o.TypeId == "Part::FeaturePython"]
gaps = [b - a for a, b in zip(ticks, ticks[1:])]
worst = max(range(len(gaps)), key=gaps.__getitem__)
result = {"triangles": mesh.Mesh.CountFacets, "seconds": round(end - start, 2),
          "longest_frozen_seconds": round(max(gaps), 2),
          "longest_frozen_from": round(ticks[worst] - start, 2), "ticks": len(ticks) - 2,
          "status_messages": messages, "status": obj[0].Status if obj else None,
          "faces": obj[0].Faces if obj else None}
with open(os.path.join(OUT, "responsiveness.json"), "w") as f:
    json.dump(result, f, indent=1)
FreeCAD.closeDocument(doc.Name)
QtCore.QTimer.singleShot(0, FreeCADGui.getMainWindow().close)
