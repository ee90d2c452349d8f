"""Registers the QuadPatch workbench with FreeCAD's GUI, exactly once.

FreeCAD imports this module itself when it finds ``freecad/quadpatch`` as a
``freecad.*`` namespace package; the repository's root ``InitGui.py`` (used
when the repository sits in FreeCAD's ``Mod/`` folder) imports it too.  Both
can happen in one session, and a module body runs once per interpreter, but
a second copy of the package elsewhere on the path would be a different
file: hence the explicit check on the workbench list as well.

Registering also adds the preferences page (built from the parameter
declaration) and plugs the GUI into the feature (gui.install).
"""
import FreeCAD
import FreeCADGui

from .gui import RESOURCES, icon, install

QT_TRANSLATE_NOOP = FreeCAD.Qt.QT_TRANSLATE_NOOP
WORKBENCH = "QuadPatchWorkbench"


class QuadPatchWorkbench(FreeCADGui.Workbench):
    MenuText = QT_TRANSLATE_NOOP("Workbench", "QuadPatch")
    ToolTip = QT_TRANSLATE_NOOP("Workbench", "Triangle mesh -> quadrangulated patches -> B-spline CAD surfaces")
    Icon = icon("QuadPatch")

    def Initialize(self):
        from .gui import commands
        commands.register()
        self.appendToolbar(QT_TRANSLATE_NOOP("Workbench", "QuadPatch"), commands.COMMANDS)
        self.appendMenu(QT_TRANSLATE_NOOP("Workbench", "&QuadPatch"), commands.COMMANDS + ["Separator"] + commands.HELP)

    def Activated(self):
        pass

    def Deactivated(self):
        pass

    def GetClassName(self):
        return "Gui::PythonWorkbench"


def register():
    """Add the workbench and its preference page unless this session already has them."""
    if WORKBENCH in FreeCADGui.listWorkbenches():
        return False
    from .gui.preferences import QuadPatchPreferences
    FreeCADGui.addIconPath(RESOURCES + "/icons")
    FreeCADGui.addPreferencePage(QuadPatchPreferences, "QuadPatch")
    install()     # background recomputes; restored features get their view provider
    FreeCADGui.addWorkbench(QuadPatchWorkbench())
    return True


register()
