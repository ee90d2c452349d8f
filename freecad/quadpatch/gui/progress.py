"""The status-bar progress of long work: stage words, a bar filling within each stage, a Cancel button.

Why not FreeCAD's own progress bar (Base.ProgressIndicator): it appears only
after two seconds, moves only when the work reports (the layers report a
stage's end, not its way there), and its Esc asks "Do you really want to
abort?" only at its next step, which can be the end of the work.  This one is
shown at once, fills each stage by the time the stage is expected to take
(learnt from the stages already run in this session), and cancels at once:
Esc anywhere, or the Cancel button beside the bar.

While it runs, an application event filter keeps other input out (as
FreeCAD's sequencer does), so nothing can change the document meanwhile.
FreeCAD's own recompute bar, which runs around a recompute and would show an
empty field, is squeezed to nothing meanwhile.  Everything here runs on the
GUI thread.
"""
import math
import time

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

tr = FreeCAD.Qt.translate

#: What a stage report means for the stage that runs next.  The core reports
#: a stage when it ends; the CAD layer reports (stage, 0) at a start and
#: (stage, 1) at an end.
CORE_NEXT = {"topology": "quality", "quality": "patches", "areas": "labelling", "labelling": "patches",
             "patches": "geometry"}
CAD_NEXT = {"geometry": "brep", "brep": "check", "check": "finishing"}
#: The user's words for each running stage.
WORDS = {
    "topology": "reading the mesh's topology",
    "quality": "rating candidate quads",
    "patches": "gathering quads into patches",
    "labelling": "gathering quads into patches",
    "geometry": "fitting B-spline surfaces",
    "brep": "joining the faces into a shape",
    "check": "checking the shape",
    "finishing": "finishing",
}
#: Expected seconds per 1000 mesh triangles of each stage, updated from the
#: stages this session has run (the bar's estimate of how far a stage is).
SECONDS_PER_1000 = {"topology": 0.004, "quality": 0.005, "patches": 0.04, "labelling": 0.01, "geometry": 0.2,
                    "brep": 0.01, "check": 0.05, "finishing": 0.01}

#: Input events the filter keeps from the rest of the window while work runs.
_BLOCKED = tuple(getattr(QtCore.QEvent.Type, name) for name in (
    "KeyPress", "KeyRelease", "ShortcutOverride", "Shortcut", "MouseButtonPress", "MouseButtonRelease",
    "MouseButtonDblClick", "Wheel", "ContextMenu", "Close", "DragEnter", "Drop"))


def running_stage(reported, fraction, current):
    """The stage running after the report (reported, fraction); ``current`` if the report says nothing new."""
    if reported in CAD_NEXT:
        return reported if fraction < 1.0 else CAD_NEXT[reported]
    return CORE_NEXT.get(reported, reported or current)


def estimated_fill(elapsed, expected):
    """Share of a stage done after ``elapsed`` of ``expected`` seconds: rises at once, never reaches 1."""
    return 1.0 - math.exp(-elapsed / max(expected, 0.05))


class _InputFilter(QtCore.QObject):
    """Swallows user input while work runs; Esc (and clicks on the Cancel button) cancel it."""

    def __init__(self, owner):
        super().__init__()
        self.owner = owner

    def eventFilter(self, target, event):
        kind = event.type()
        if kind not in _BLOCKED:
            return False
        if kind == QtCore.QEvent.Type.KeyPress and event.key() == QtCore.Qt.Key.Key_Escape:
            self.owner.cancel()
            return True
        button = self.owner.button
        if button is not None and isinstance(target, QtGui.QWidget) and \
                (target is button or button.isAncestorOf(target)):
            return False
        return True


class WorkProgress:
    """One piece of work's progress in the status bar, from ``start`` to ``stop`` (always call stop)."""

    def __init__(self, label, size=0):
        self.label = label
        self.size = max(int(size or 0), 1)
        self.stage = "topology"
        self.stage_started = self.started = time.monotonic()
        self.cancelled = False
        self.values = []            # (stage, bar value) as shown: what a test or a log can read back
        self.box = self.bar = self.button = self.text = self.filter = None
        self.squeezed = []

    def start(self):
        status = FreeCADGui.getMainWindow().statusBar()
        self.box = QtGui.QWidget(status)
        self.box.setObjectName("QuadPatchProgress")
        layout = QtGui.QHBoxLayout(self.box)
        layout.setContentsMargins(0, 0, 0, 0)
        self.text = QtGui.QLabel(self.box)
        self.bar = QtGui.QProgressBar(self.box)
        self.bar.setObjectName("QuadPatchProgressBar")
        self.bar.setRange(0, 100)
        self.bar.setMinimumWidth(160)
        self.bar.setTextVisible(True)
        self.button = QtGui.QPushButton(tr("QuadPatch", "Cancel"), self.box)
        self.button.setObjectName("QuadPatchCancel")
        self.button.setToolTip(tr("QuadPatch", "Stop the work (or press Esc); the document stays as it was"))
        self.button.clicked.connect(self.cancel)
        for widget in (self.text, self.bar, self.button):
            layout.addWidget(widget)
        status.addPermanentWidget(self.box)
        self._squeeze_other_bars(status)
        self.box.show()
        self.filter = _InputFilter(self)
        QtGui.QApplication.instance().installEventFilter(self.filter)
        self.update(None, 0.0)

    def _squeeze_other_bars(self, status):
        # FreeCAD's recompute bar runs around every recompute and would show
        # as an empty field beside ours: no width while ours is up.
        known = [b for b, _ in self.squeezed]
        for other in status.findChildren(QtGui.QProgressBar):
            if other is self.bar:
                continue
            if other not in known:
                self.squeezed.append((other, other.maximumWidth()))
            if other.maximumWidth() != 0:       # FreeCAD may have sized it again meanwhile
                other.setMaximumWidth(0)

    def cancel(self):
        self.cancelled = True

    def update(self, reported, fraction):
        """Show the stage running after the last report (None: no news) and how far it has come."""
        now = time.monotonic()
        stage = running_stage(reported, fraction, self.stage) if reported is not None else self.stage
        if stage != self.stage:
            self._learn(self.stage, now - self.stage_started)
            self.stage, self.stage_started = stage, now
        expected = SECONDS_PER_1000.get(self.stage, 0.05) * self.size / 1000.0
        value = min(99, int(100 * estimated_fill(now - self.stage_started, expected)))
        words = tr("QuadPatch", WORDS.get(self.stage, self.stage))
        if self.bar is not None:
            text = tr("QuadPatch", "QuadPatch {}: {}").format(self.label, words)
            if self.bar.value() != value:
                self.bar.setValue(value)
                self.bar.setFormat(f"{value} %")
            if self.text.text() != text:
                self.text.setText(text)
            self._squeeze_other_bars(self.box.parentWidget())
        self.values.append((self.stage, value))

    def _learn(self, stage, seconds):
        if stage in SECONDS_PER_1000 and self.size > 1000:
            SECONDS_PER_1000[stage] = 0.5 * SECONDS_PER_1000[stage] + 0.5 * seconds * 1000.0 / self.size

    def stop(self):
        """Take the bar and the input filter away (safe to call twice)."""
        if self.filter is not None:
            QtGui.QApplication.instance().removeEventFilter(self.filter)
            self.filter = None
        for other, width in self.squeezed:
            try:
                other.setMaximumWidth(width)
            except RuntimeError:       # deleted meanwhile
                pass
        self.squeezed = []
        if self.box is not None:
            FreeCADGui.getMainWindow().statusBar().removeWidget(self.box)
            self.box.hide()
            self.box.setParent(None)      # out of the window now; deleted once Python drops it
            self.box.deleteLater()
            self.box = self.bar = self.button = self.text = None
