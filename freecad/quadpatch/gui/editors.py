"""The parameter editors, grouped, shared by the task panel and the preferences page.

Why shared: both used to list the parameters, their ranges and their tooltips
by hand, and drifted apart (Degree was a number field on one, a 1/3 choice on
the other).  Everything comes from :mod:`freecad.quadpatch.core.parameters`:
the label with the paper's symbol in brackets, the unit, the valid range or
the choices, the group, and which method a parameter applies to -- an
improved-method parameter is greyed out while Method is "paper".  Values are
in the document's units (degrees for angles).
"""
import FreeCAD
from PySide import QtGui

from ..core.parameters import GROUP_TITLES, GROUPS, PARAMETERS

tr = FreeCAD.Qt.translate


def make_editor(p):
    """A combo box, check box or spin box for parameter ``p``, with its range, choices, unit and tooltip."""
    if p.kind == "choice":
        widget = QtGui.QComboBox()
        widget.addItems([str(c) for c in p.choices])
    elif p.kind == "bool":
        widget = QtGui.QCheckBox()
    else:
        low, high, step = p.editor_range()
        widget = QtGui.QSpinBox() if p.kind == "int" else QtGui.QDoubleSpinBox()
        if p.kind != "int":
            widget.setDecimals(p.decimals)
        widget.setRange(low, high)
        widget.setSingleStep(step)
        unit = tr("QuadPatch", p.gui_unit)
        widget.setSuffix(unit if unit in ("", "\u00b0") else " " + unit)
    widget.setObjectName(p.prop)
    widget.setToolTip(tr("App::Property", p.gui_tooltip()))
    return widget


def set_editor_value(widget, value):
    if isinstance(widget, QtGui.QComboBox):
        widget.setCurrentIndex(max(0, widget.findText(str(value))))
    elif isinstance(widget, QtGui.QCheckBox):
        widget.setChecked(bool(value))
    else:
        widget.setValue(value)


def editor_value(p, widget):
    """The widget's value as the property holds it (a choice in its declared type: Degree is an int)."""
    if isinstance(widget, QtGui.QComboBox):
        return type(p.default)(widget.currentText())
    if isinstance(widget, QtGui.QCheckBox):
        return widget.isChecked()
    return widget.value()


def label(p):
    return tr("QuadPatch", p.gui_label)


class ParameterForm:
    """Every declared parameter's editor, in one group box per group; ``widget`` holds them all.

    ``widgets`` and ``labels`` map property names to the editors and their
    labels.  Choosing Method "paper" disables the improved-only parameters.
    """

    def __init__(self, parent=None):
        self.widget = QtGui.QWidget(parent)
        outer = QtGui.QVBoxLayout(self.widget)
        outer.setContentsMargins(0, 0, 0, 0)
        self.widgets, self.labels, self.boxes = {}, {}, {}
        for group in GROUPS:
            box = QtGui.QGroupBox(tr("QuadPatch", GROUP_TITLES[group]), self.widget)
            box.setObjectName("QuadPatchGroup_" + group.replace(" ", "_"))
            layout = QtGui.QFormLayout(box)
            for p in PARAMETERS:
                if p.group == group:
                    editor = make_editor(p)
                    text = QtGui.QLabel(label(p))
                    text.setBuddy(editor)
                    text.setToolTip(editor.toolTip())
                    layout.addRow(text, editor)
                    self.widgets[p.prop], self.labels[p.prop] = editor, text
            self.boxes[group] = box
            outer.addWidget(box)
        method = self.widgets.get("Method")
        if method is not None:
            method.currentIndexChanged.connect(lambda *_: self.follow_method())

    def set_values(self, values):
        for name, value in values.items():
            if name in self.widgets:
                set_editor_value(self.widgets[name], value)
        self.follow_method()

    def values(self):
        return {p.prop: editor_value(p, self.widgets[p.prop]) for p in PARAMETERS}

    def follow_method(self):
        """Enable the parameters that apply to the chosen method, disable the others."""
        method = self.widgets["Method"].currentText() if "Method" in self.widgets else "improved"
        for p in PARAMETERS:
            applies = p.method == "both" or p.method == method
            self.widgets[p.prop].setEnabled(applies)
            self.labels[p.prop].setEnabled(applies)
        box = self.boxes.get("improved method")
        if box is not None:
            box.setEnabled(method == "improved")
