"""Long computations off the GUI thread, with FreeCAD's progress bar kept moving.

A recompute runs on the GUI thread, and the core and CAD layers report
progress only now and then (the bunny's B-spline stage is one report ~7 s
long).  Running them on a worker thread while this thread waits in short
slices lets the window repaint and the status bar show the stage throughout;
FreeCAD's progress bar, while it runs, filters user input (only Esc gets
through, to cancel), so nothing can change the document meanwhile.  The
worker creates only numpy arrays and new Part shapes; everything touching
the document stays on the GUI thread.
"""
import threading

import FreeCAD
import FreeCADGui

_ABORT = (FreeCAD.Base.FreeCADAbort,) if hasattr(FreeCAD.Base, "FreeCADAbort") else ()


class Cancelled(Exception):
    """Raised inside the worker's progress callback once the user cancelled."""


def _message(text):
    FreeCADGui.getMainWindow().statusBar().showMessage(text)


def run_in_background(compute, bar, slice_seconds=0.05):
    """compute(progress) on a worker thread; bar.show(stage, fraction) and GUI events on this one.

    Returns compute's result or raises its exception; if the user cancels
    (Esc on the progress bar), waits for the worker to stop at its next
    progress report and raises FreeCAD's abort exception.
    """
    # A bar from the start: it is what keeps user input out while we process events.
    state = {"stage": "starting", "fraction": 0.0, "cancel": False, "result": None, "error": None}

    def progress(stage, fraction):
        if state["cancel"]:
            raise Cancelled()
        state["stage"], state["fraction"] = stage, fraction

    def work():
        try:
            state["result"] = compute(progress)
        except BaseException as exc:     # handed to the GUI thread, raised there
            state["error"] = exc

    worker = threading.Thread(target=work, name="QuadPatch", daemon=True)
    worker.start()
    aborted, shown = None, None
    while worker.is_alive():
        worker.join(slice_seconds)
        if aborted is None:
            try:
                bar.show(state["stage"], state["fraction"])
            except _ABORT as exc:
                aborted, state["cancel"] = exc, True
            if state["stage"] != shown:
                shown = state["stage"]
                _message(f"QuadPatch {bar.label}: {shown}...")
        FreeCADGui.updateGui()
    # Drawing the new faces happens on this thread once the shape is stored:
    # say so before the window is busy with it.
    _message(f"QuadPatch {bar.label}: displaying the result...")
    FreeCADGui.updateGui()
    error = aborted if aborted is not None else state["error"]
    result, aborted = state["result"], None
    state.clear()
    if error is None:
        return result
    try:
        raise error
    finally:
        # No frame -> exception -> traceback -> frame cycle: it would keep the
        # caller's progress bar alive (and FreeCAD's main window refusing to
        # close) until the garbage collector happens to run.
        del error
