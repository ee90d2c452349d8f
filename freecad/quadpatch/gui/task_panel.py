"""Task panel editing a QuadPatch feature: parameters, Apply with live results, OK/Cancel.

The whole edit is one transaction: OK commits it, Cancel aborts it and puts
the parameters the feature had when the panel opened back.
"""
import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

from .. import feature
from ..core.parameters import BY_PROPERTY, PARAMETERS
from . import icon
from .editors import editor_value, label, make_editor, set_editor_value

tr = FreeCAD.Qt.translate


def _buttons(*names):
    value = 0
    for name in names:
        flag = getattr(QtGui.QDialogButtonBox.StandardButton, name)   # scoped: PySide2 and PySide6 alike
        value |= int(getattr(flag, "value", flag))   # PySide6 enums carry .value
    return value


class QuadPatchTaskPanel:
    def __init__(self, obj):
        self.obj = obj
        self.doc = obj.Document
        self.saved = feature.parameters(obj)
        self.doc.openTransaction(tr("QuadPatch", "Edit QuadPatch parameters"))
        self.form = QtGui.QWidget()
        self.form.setWindowTitle(tr("QuadPatch", "QuadPatch parameters"))
        self.form.setWindowIcon(QtGui.QIcon(icon("QuadPatchFeature")))
        layout = QtGui.QFormLayout(self.form)
        self.widgets = {}
        for p in PARAMETERS:
            self.widgets[p.prop] = make_editor(p)
            layout.addRow(label(p), self.widgets[p.prop])
        self.results = QtGui.QLabel()
        self.results.setWordWrap(True)     # the combo view is narrow: the numbers must not be cut off
        self.results.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        layout.addRow(self.results)
        self.show_parameters(self.saved)
        self.show_results()

    def show_parameters(self, values):
        for name, value in values.items():
            set_editor_value(self.widgets[name], value)

    def values(self):
        return {name: editor_value(BY_PROPERTY[name], widget) for name, widget in self.widgets.items()}

    def show_results(self):
        o = self.obj
        if o.Status != "OK":
            text = tr("QuadPatch", "Error: {}").format(o.Status) if o.Status else ""
        else:
            text = tr("QuadPatch", "{} patches, {} quads, {:.2f} % of the triangles covered, {} left over\n"
                                   "{} faces, closed: {}, valid: {}, max gap {:.3g} mm").format(
                o.Patches, o.Quads, o.Coverage, o.LeftoverTriangles, o.Faces,
                tr("QuadPatch", "yes") if o.Closed else tr("QuadPatch", "no"),
                tr("QuadPatch", "yes") if o.Valid else tr("QuadPatch", "no"), o.MaxGap)
        self.results.setText(text)

    def apply(self):
        """Write the panel's values and recompute, so the result numbers are live."""
        current = feature.parameters(self.obj)
        changed = {k: v for k, v in self.values().items() if self._differs(k, v, current[k])}
        if changed or self.obj.Status != "OK":
            # Through doCommand so that macro recording has the edit too.
            doc = f"App.getDocument({self.doc.Name!r})"
            ref = f"{doc}.getObject({self.obj.Name!r})"
            for name, value in changed.items():
                FreeCADGui.doCommand(f"{ref}.{name} = {value!r}")
            if not changed:
                FreeCADGui.doCommand(f"{ref}.touch()")    # retry after an error
            FreeCADGui.doCommand(f"{doc}.recompute()")
            FreeCADGui.updateGui()
        self.show_results()

    def _differs(self, name, shown, value):
        # A spin box rounds to its decimals: that alone is no change.
        if isinstance(self.widgets[name], QtGui.QDoubleSpinBox):
            return abs(shown - value) > 0.5 * 10 ** -self.widgets[name].decimals()
        return shown != value

    # Task dialog interface -------------------------------------------------
    def getStandardButtons(self):
        return _buttons("Ok", "Apply", "Cancel")

    def clicked(self, button):
        if button == _buttons("Apply"):
            self.apply()

    def accept(self):
        self.apply()
        self.doc.commitTransaction()
        self._close()
        return True

    def reject(self):
        self.doc.abortTransaction()
        if feature.parameters(self.obj) != self.saved:   # nothing to abort when undo is off
            feature.set_parameters(self.obj, self.saved)
        if "Touched" in self.obj.State:
            self.doc.recompute([self.obj])
        self._close()
        return True

    def _close(self):
        FreeCADGui.Control.closeDialog()
        if FreeCADGui.ActiveDocument is not None:
            FreeCADGui.ActiveDocument.resetEdit()
