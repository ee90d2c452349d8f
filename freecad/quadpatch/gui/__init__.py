"""The QuadPatch workbench's GUI side: commands, task panel, view provider, preferences.

Only imported with FreeCAD's GUI up; the feature itself lives in
``freecad.quadpatch.feature`` and works without it.
"""
import os

RESOURCES = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "resources"))


def icon(name):
    """Path of one of the workbench's SVG icons (resources/icons/<name>.svg)."""
    return os.path.join(RESOURCES, "icons", name + ".svg")
