"""The cancel part of the GUI session (QUADPATCH_GUI_MODE=cancel), run inside FreeCAD by gui_session.py.

The layers are slowed down on purpose: the decomposition first waits in
one long step without any progress report (as a long OpenCASCADE call
does), so a cancel that waited for the work would come only at its end.
Esc is posted as a real key event from a timer while the command runs;
what the document held before and after is recorded for the test to compare.
"""
import time

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

SLOW_SECONDS = 6.0        # how long the slowed decomposition waits before the real one runs


class Slowed:
    """core.decompose made slow (and counted), for the length of a with-block."""

    def __init__(self):
        import freecad.quadpatch.core as core
        self.core, self.real, self.finished = core, core.decompose, []

    def __enter__(self):
        def slow(vertices, triangles, params=None, progress=None, **kw):
            if progress:
                progress("topology", 0.15)
            time.sleep(SLOW_SECONDS)           # one long step, no report (the Python lock is free meanwhile)
            result = self.real(vertices, triangles, params=params, progress=progress, **kw)
            self.finished.append(time.monotonic())
            return result
        self.core.decompose = slow
        return self

    def __exit__(self, *exc):
        self.core.decompose = self.real
        return False


def snapshot(doc):
    """What the document holds: objects, undo steps, each object's visibility and touched state."""
    return {"objects": [o.Name for o in doc.Objects], "undo": list(doc.UndoNames),
            "visible": {o.Name: bool(o.ViewObject.Visibility) for o in doc.Objects},
            "touched": sorted(o.Name for o in doc.Objects if "Touched" in o.State),
            "invalid": sorted(o.Name for o in doc.Objects if not o.isValid())}


class Watch:
    """Samples the status bar while work runs (our bar's values, FreeCAD's own bars' widths) and, once our
    bar has been up for a while, presses Esc or clicks Cancel: the press never comes before the work."""

    def __init__(self):
        self.samples, self.pressed, self.seen, self.action = [], None, None, None
        self.timer = QtCore.QTimer()
        self.timer.timeout.connect(self.sample)
        self.timer.start(40)

    def sample(self):
        bar = FreeCADGui.getMainWindow().findChild(QtGui.QProgressBar, "QuadPatchProgressBar")
        if bar is None or not bar.isVisible():
            return
        now = time.monotonic()
        box = bar.parentWidget()
        label = box.findChildren(QtGui.QLabel)[0].text() if box is not None else ""
        others = [b.width() for b in FreeCADGui.getMainWindow().statusBar().findChildren(QtGui.QProgressBar)
                  if b is not bar and b.isVisible()]
        self.samples.append({"t": now, "value": bar.value(), "label": label, "other_widths": others})
        self.seen = self.seen or now
        if self.action is not None and self.pressed is None and now - self.seen >= self.action[1]:
            self.pressed = time.monotonic()
            self.action[0]()

    def press_escape_after(self, ms):
        def press():
            target = QtGui.QApplication.focusWidget() or FreeCADGui.getMainWindow()
            for kind in (QtCore.QEvent.Type.KeyPress, QtCore.QEvent.Type.KeyRelease):
                QtGui.QApplication.postEvent(target, QtGui.QKeyEvent(kind, QtCore.Qt.Key.Key_Escape,
                                                                     QtCore.Qt.KeyboardModifier.NoModifier))
        self.action = (press, ms / 1000.0)

    def click_cancel_after(self, ms):
        def click():
            button = FreeCADGui.getMainWindow().findChild(QtGui.QPushButton, "QuadPatchCancel")
            if button is not None:
                button.click()
        self.action = (click, ms / 1000.0)

    def stop(self):
        self.timer.stop()


def timed(watch, slowed, action):
    """Run action with the layers slowed; facts about how the cancel went."""
    action()
    back = time.monotonic()
    watch.stop()
    return {"pressed": watch.pressed is not None,
            "seconds_from_press": None if watch.pressed is None else round(back - watch.pressed, 3),
            "work_finished_before_return": bool(slowed.finished and slowed.finished[0] <= back),
            "bar_samples": len(watch.samples),
            "bar_values": [s["value"] for s in watch.samples],
            "bar_stages": [s["label"] for s in watch.samples],
            "bar_label": watch.samples[-1]["label"] if watch.samples else "",
            "first_bar_after": round(watch.samples[0]["t"] - (watch.pressed or back), 3) if watch.samples else None,
            "freecad_bar_widths": sorted({w for s in watch.samples for w in s["other_widths"]})}


def decompose_cancelled(doc, mesh, how, report_view_text):
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mesh)
    before = snapshot(doc)
    lines_before = len(report_view_text().splitlines())
    watch = Watch()
    getattr(watch, how)(800)
    with Slowed() as slowed:
        facts = timed(watch, slowed, lambda: FreeCADGui.runCommand("QuadPatch_Decompose"))
    after = snapshot(doc)
    new_lines = report_view_text().splitlines()[lines_before:]
    return dict(facts, same_document=before == after, before=before, after=after, report_lines=new_lines)


def apply_cancelled(doc, mesh, press, report_view_text):
    from freecad.quadpatch import feature, make_patches
    obj = make_patches(mesh)
    doc.recompute()
    before = snapshot(doc)
    vp = obj.ViewObject.Proxy
    vp.doubleClicked(obj.ViewObject)
    FreeCADGui.updateGui()
    panel = vp.panel
    params, faces = feature.parameters(obj), obj.Faces
    lines_before = len(report_view_text().splitlines())
    panel.widgets["Qmax"].setValue(60.0)
    watch = Watch()
    watch.press_escape_after(500)
    with Slowed() as slowed:
        facts = timed(watch, slowed, lambda: press("Apply"))
    during = snapshot(doc)
    result = dict(facts, params_restored=feature.parameters(obj) == params, faces=obj.Faces, faces_before=faces,
                  status=obj.Status, panel_open=bool(FreeCADGui.Control.activeDialog()),
                  editor_qmax=panel.widgets["Qmax"].value(), panel_text=panel.results.text(),
                  report_lines=report_view_text().splitlines()[lines_before:])
    panel.widgets["Qmax"].setValue(params["Qmax"])
    press("Ok")           # OK after a cancelled Apply, the edit taken back: no undo step either
    FreeCADGui.updateGui()
    after = snapshot(doc)
    return dict(result, same_while_open={k: during[k] == before[k] for k in before},
                same_document=before == after, before=before, after=after)


def recompute_cancelled(doc, report_view_text):
    """A plain recompute (a property changed in the property editor, then Ctrl+R) cancelled with Esc."""
    from freecad.quadpatch import feature
    obj = [o for o in doc.Objects if feature.is_quadpatch(o)][0]
    faces, patches = obj.Faces, obj.Patches
    lines_before = len(report_view_text().splitlines())
    obj.Qmax = 50.0
    watch = Watch()
    watch.press_escape_after(500)
    with Slowed() as slowed:
        facts = timed(watch, slowed, doc.recompute)
    FreeCADGui.updateGui()
    touched, invalid, status = "Touched" in obj.State, not obj.isValid(), obj.getStatusString()
    with Slowed() as again:
        again.finished.clear()
    doc.recompute()            # touched again: it rebuilds
    return dict(facts, faces_unchanged=(obj.Faces, obj.Patches) == (faces, patches), touched_after=touched, invalid_after=invalid, error=status,
                rebuilt_status=obj.Status, qmax=obj.Qmax.Value,
                report_lines=report_view_text().splitlines()[lines_before:])


def run(note, report_view_text, press):
    import gui_session
    doc = FreeCAD.newDocument("QuadPatchCancel")
    mesh = gui_session.make_grid_mesh(doc, "Grid")
    doc.recompute()
    FreeCADGui.updateGui()
    # The bar estimates a stage's length from the mesh size: as if this small mesh were a big one.
    from freecad.quadpatch.gui import progress
    progress.SECONDS_PER_1000["quality"] = 20.0
    escape = decompose_cancelled(doc, mesh, "press_escape_after", report_view_text)
    note("cancel_escape", **escape)
    words = progress.WORDS["quality"]
    note("cancel_fill", values=[v for v, label in zip(escape["bar_values"], escape["bar_stages"]) if words in label])
    note("cancel_button", **decompose_cancelled(doc, mesh, "click_cancel_after", report_view_text))
    note("cancel_apply", **apply_cancelled(doc, mesh, press, report_view_text))
    note("cancel_recompute", **recompute_cancelled(doc, report_view_text))
    FreeCAD.closeDocument(doc.Name)
