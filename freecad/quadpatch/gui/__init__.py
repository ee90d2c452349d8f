"""The QuadPatch workbench's GUI side: commands, task panel, view provider, preferences.

Only imported with FreeCAD's GUI up; the feature itself lives in
``freecad.quadpatch.feature`` and works without it.  The feature never
imports this package: :func:`install` plugs the GUI in through
:mod:`freecad.quadpatch.hooks` (recomputes on a worker thread while the
window stays live; restored features get their view provider).
"""
import os

RESOURCES = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "resources"))


def icon(name):
    """Path of one of the workbench's SVG icons (resources/icons/<name>.svg)."""
    return os.path.join(RESOURCES, "icons", name + ".svg")


def install():
    """Plug the GUI into the feature (idempotent): background recomputes, view providers on restore.

    Called when the workbench registers (init_gui.register), so before any
    document is opened; imports neither the feature nor Part.
    """
    from .. import hooks
    from .background import run_in_background
    hooks.runner = run_in_background
    if _attach_view_provider not in hooks.on_restored:
        hooks.on_restored.append(_attach_view_provider)
    from .patch_inspector import watch_selection
    watch_selection()


def _attach_view_provider(obj):
    from .view_provider import ensure_view_provider_later
    ensure_view_provider_later(obj)
