"""Where the GUI plugs into the App-side feature, so that the feature never imports the GUI.

Why: the feature must work in freecadcmd, where there is no GUI to import
(FreeCAD's Draft keeps its proxies GUI-free the same way).  The GUI fills
these in when the workbench registers (``gui.install``, called by
``init_gui.register``); without it they stay empty and the feature works
alone.  Pure Python: setting them imports neither FreeCAD's Part nor numpy.
"""

#: runner(compute, bar) -> compute(progress)'s result, or None to run on this
#: thread.  The GUI's runs the work on a worker thread so the window stays
#: live, and raises :class:`Cancelled` as soon as the user cancels.
runner = None

#: Callables(obj) run after a QuadPatch feature was restored from a file: the
#: GUI's gives it our view provider (a document saved by freecadcmd has none).
on_restored = []


class Cancelled(Exception):
    """The user cancelled the work (Esc or the Cancel button): nothing it would have built is kept."""

