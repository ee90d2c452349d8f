"""The QuadPatch preferences page, built from the parameter declaration.

Why in Python rather than a .ui file: the page lists every declared
parameter with its own range, choices and tooltip, so a new parameter
appears here without anyone editing XML.  The values are stored where the
.ui page stored them (``User parameter:BaseApp/Preferences/Mod/QuadPatch``,
one key per property name, a word choice as its index), so preferences saved
before still apply; :func:`freecad.quadpatch.feature.preference_defaults`
reads them back.
"""
import FreeCAD
from PySide import QtGui

from ..core.parameters import GROUPS, PARAMETERS, PREFERENCES
from .editors import editor_value, label, make_editor, set_editor_value

tr = FreeCAD.Qt.translate


class QuadPatchPreferences:
    """A page for FreeCADGui.addPreferencePage: ``form`` plus loadSettings/saveSettings."""

    def __init__(self, parent=None):
        self.form = QtGui.QWidget(parent)
        self.form.setObjectName("QuadPatchPreferences")
        self.form.setWindowTitle("QuadPatch")
        outer = QtGui.QVBoxLayout(self.form)
        self.widgets = {}
        for group in GROUPS:
            outer.addWidget(self._group_box(group))
        outer.addStretch(1)

    def _group_box(self, group):
        box = QtGui.QGroupBox(tr("QuadPatch", "Default parameters of new QuadPatch features: {}").format(group))
        layout = QtGui.QFormLayout(box)
        for p in PARAMETERS:
            if p.group == group:
                self.widgets[p.prop] = make_editor(p)
                layout.addRow(label(p), self.widgets[p.prop])
        return box

    def loadSettings(self):
        from ..feature import preference_defaults
        values = preference_defaults()
        for p in PARAMETERS:
            set_editor_value(self.widgets[p.prop], values[p.prop])

    def saveSettings(self):
        grp = FreeCAD.ParamGet(PREFERENCES)
        for p in PARAMETERS:
            value = editor_value(p, self.widgets[p.prop])
            if p.stored_as_index:
                grp.SetInt(p.prop, p.choices.index(value))
            elif p.kind in ("angle", "float"):
                grp.SetFloat(p.prop, float(value))
            elif p.kind == "bool":
                grp.SetBool(p.prop, bool(value))
            else:
                grp.SetInt(p.prop, int(value))
