"""The QuadPatch preferences page, built from the parameter declaration.

Why in Python rather than a .ui file: the page lists every declared
parameter with its own range, choices and tooltip (the same grouped editors
as the task panel, :class:`freecad.quadpatch.gui.editors.ParameterForm`), so
a new parameter appears here without anyone editing XML.  The values are
stored where the .ui page stored them
(``User parameter:BaseApp/Preferences/Mod/QuadPatch``, one key per property
name, a word choice as its index), so preferences saved before still apply;
:func:`freecad.quadpatch.feature.preference_defaults` reads them back.
"""
import FreeCAD
from PySide import QtGui

from ..colours import LEGEND
from ..core.parameters import PARAMETERS, PREFERENCES
from .editors import ParameterForm

tr = FreeCAD.Qt.translate


class QuadPatchPreferences:
    """A page for FreeCADGui.addPreferencePage: ``form`` plus loadSettings/saveSettings."""

    def __init__(self, parent=None):
        self.form = QtGui.QWidget(parent)
        self.form.setObjectName("QuadPatchPreferences")
        self.form.setWindowTitle("QuadPatch")
        outer = QtGui.QVBoxLayout(self.form)
        intro = QtGui.QLabel(tr("QuadPatch", "Default parameters of new QuadPatch features (a feature's own are "
                                              "edited in its task panel: double-click it)."))
        intro.setWordWrap(True)
        outer.addWidget(intro)
        self.parameters = ParameterForm(self.form)
        self.widgets = self.parameters.widgets
        outer.addWidget(self.parameters.widget)
        legend = QtGui.QLabel(tr("QuadPatch", LEGEND))
        legend.setWordWrap(True)
        outer.addWidget(legend)
        outer.addStretch(1)

    def loadSettings(self):
        from ..feature import preference_defaults
        self.parameters.set_values(preference_defaults())

    def saveSettings(self):
        grp = FreeCAD.ParamGet(PREFERENCES)
        values = self.parameters.values()
        for p in PARAMETERS:
            value = values[p.prop]
            if p.stored_as_index:
                grp.SetInt(p.prop, p.choices.index(value))
            elif p.kind in ("angle", "float"):
                grp.SetFloat(p.prop, float(value))
            elif p.kind == "bool":
                grp.SetBool(p.prop, bool(value))
            else:
                grp.SetInt(p.prop, int(value))
