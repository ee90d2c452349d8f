"""One editor widget per declared parameter, shared by the task panel and the preferences page.

Why shared: both used to list the parameters, their ranges and their tooltips
by hand, and drifted apart (Degree was a number field on one, a 1/3 choice on
the other).  Everything comes from :mod:`freecad.quadpatch.core.parameters`;
values are in the document's units (degrees for angles).
"""
import FreeCAD
from PySide import QtGui

tr = FreeCAD.Qt.translate
DEGREE_SIGN = " \u00b0"


def make_editor(p):
    """A combo box, check box or spin box for parameter ``p``, with its range, choices and tooltip."""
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
        widget.setSuffix(DEGREE_SIGN if p.kind == "angle" else "")
    widget.setObjectName(p.prop)
    widget.setToolTip(tr("App::Property", p.tooltip))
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
    return tr("QuadPatch", p.label)
