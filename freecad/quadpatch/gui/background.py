"""Long computations off the GUI thread, with a progress bar that fills and a cancel that works at once.

A recompute runs on the GUI thread, and the core and CAD layers report
progress only between stages (the bunny's surface stage is one report
several seconds long).  Running them on a worker thread while this thread
waits in short slices lets the window repaint, the bar fill and Esc (or the
Cancel button) be seen throughout; the bar's input filter keeps everything
else out meanwhile, so nothing can change the document.

Cancel does not wait for the worker: it is told to stop at its next progress
report and its late result is dropped, while this thread raises
:class:`freecad.quadpatch.hooks.Cancelled` at once so that the caller can put
the document back as it was.  That is safe because the worker creates only
numpy arrays and new Part shapes; everything touching the document stays on
this thread.  (A worker inside one long OpenCASCADE call holds Python's lock
until the call returns: the window, Esc included, answers when it does.)
"""
import queue
import threading

import FreeCAD
import FreeCADGui

from ..hooks import Cancelled
from .progress import WorkProgress

#: Workers told to stop whose last report has not come yet (they end on their own).
abandoned = []


def _message(text):
    FreeCADGui.getMainWindow().statusBar().showMessage(text)


def run_in_background(compute, bar, slice_seconds=0.05):
    """compute(progress) on a worker thread while this one shows its progress and handles events.

    ``bar`` names the work (``bar.label``) and may say its size
    (``bar.size``, mesh triangles) for the bar's estimate.  Returns
    compute's result or raises its exception; raises Cancelled as soon as
    the user cancels.
    """
    state = {"reports": queue.SimpleQueue(), "cancel": False, "result": None, "error": None}   # this run's, shared with its worker

    def progress(stage, fraction):
        if state["cancel"]:
            raise Cancelled()
        state["reports"].put((stage, float(fraction)))

    def work():
        try:
            state["result"] = compute(progress)
        except BaseException as exc:     # handed to the GUI thread, raised there
            state["error"] = exc

    shown = WorkProgress(bar.label, getattr(bar, "size", 0))
    worker = threading.Thread(target=work, name="QuadPatch", daemon=True)
    try:
        shown.start()
        FreeCADGui.updateGui()
        worker.start()
        while worker.is_alive() and not shown.cancelled:
            worker.join(slice_seconds)
            _show_reports(shown, state)
            FreeCADGui.updateGui()
        # Input that queued up while the window was busy (Esc included)
        # meets the filter, not the window, before the filter goes.
        FreeCADGui.updateGui()
    finally:
        if worker.is_alive():             # cancelled, or this thread failed: the worker stops at its next report
            state["cancel"] = True
            abandoned[:] = [w for w in abandoned if w.is_alive()] + [worker]
        shown.stop()
    if shown.cancelled:
        state["cancel"] = True
        _message(FreeCAD.Qt.translate("QuadPatch", "QuadPatch {}: cancelled").format(bar.label))
        raise Cancelled()
    # Drawing the new faces happens on this thread once the shape is stored:
    # say so before the window is busy with it.
    _message(FreeCAD.Qt.translate("QuadPatch", "QuadPatch {}: displaying the result...").format(bar.label))
    FreeCADGui.updateGui()
    error, result = state["error"], state["result"]
    state.clear()
    if error is None:
        return result
    try:
        raise error
    finally:
        # No frame -> exception -> traceback -> frame cycle: it would keep the
        # caller's objects alive until the garbage collector happens to run.
        del error


def _show_reports(shown, state):
    news = state["reports"]
    if news.empty():
        shown.update(None, 0.0)
    while not news.empty():
        shown.update(*news.get())
