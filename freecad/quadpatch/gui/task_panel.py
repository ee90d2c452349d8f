"""Task panel editing a QuadPatch feature: parameters, Apply with live results, OK/Cancel.

The whole edit is one transaction: OK commits it, Cancel aborts it and puts
the parameters the feature had when the panel opened back.
"""
import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

from .. import feature
from ..colours import LEGEND
from . import icon
from .editors import ParameterForm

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
        layout = QtGui.QVBoxLayout(self.form)
        self.parameters = ParameterForm(self.form)
        self.widgets = self.parameters.widgets
        layout.addWidget(self.parameters.widget)
        self.results = QtGui.QLabel()
        self.results.setObjectName("QuadPatchResults")
        self.results.setWordWrap(True)     # the combo view is narrow: the numbers must not be cut off
        self.results.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        layout.addWidget(self.results)
        self.legend = QtGui.QLabel(tr("QuadPatch", LEGEND) + "\n" +
                                   tr("QuadPatch", "Esc, or Cancel beside the progress bar, stops Apply."))
        self.legend.setWordWrap(True)
        layout.addWidget(self.legend)
        self.show_parameters(self.saved)
        self.show_results()

    def show_parameters(self, values):
        self.parameters.set_values(values)

    def values(self):
        return self.parameters.values()

    def show_results(self):
        o = self.obj
        if o.Status != "OK":
            text = tr("QuadPatch", "Failed: {}").format(o.Status) if o.Status else ""
        else:
            text = tr("QuadPatch", "Result: {}").format(feature.summary(o))
        self.results.setText(text)

    def apply(self):
        """Write the panel's values and recompute, so the result numbers are live."""
        current = feature.parameters(self.obj)
        changed = {k: v for k, v in self.values().items() if self._differs(k, v, current[k])}
        if changed or self.obj.Status != "OK":
            # Through doCommand so that macro recording has the edit too.
            doc = f"App.getDocument({self.doc.Name!r})"
            ref = f"{doc}.getObject({self.obj.Name!r})"
            with feature.quiet_failures(self.obj, failures=False):
                for name, value in changed.items():
                    FreeCADGui.doCommand(f"{ref}.{name} = {value!r}")
                if not changed:
                    FreeCADGui.doCommand(f"{ref}.touch()")    # retry after an error
                FreeCADGui.doCommand(f"{doc}.recompute()")
            if feature.take_cancelled(self.obj):
                self._undo_cancelled_apply(current)
                return
            FreeCADGui.updateGui()
        self.show_results()

    def _undo_cancelled_apply(self, before):
        """Cancel (Esc) during Apply: the feature's parameters as before it, its shape never changed."""
        feature.set_parameters(self.obj, before)
        self.obj.purgeTouched()
        FreeCAD.Console.PrintMessage(tr("QuadPatch", "QuadPatch {}: Apply cancelled; the feature is as it was\n")
                                     .format(self.obj.Label))
        self.results.setText(tr("QuadPatch", "Apply cancelled: the feature is unchanged; Apply again to retry."))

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
        if feature.parameters(self.obj) == self.saved and self.obj.Status == "OK":
            self.doc.abortTransaction()      # nothing changed (a cancelled Apply, say): no undo step
            self.obj.purgeTouched()          # its shape is that of these parameters
        else:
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
