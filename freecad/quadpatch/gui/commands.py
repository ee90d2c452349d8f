"""The workbench's commands.  Each runs as one undoable transaction and is
recorded in macros as the equivalent Python (the lines given to doCommand)."""
import os

import FreeCAD
import FreeCADGui
from PySide import QtGui

from .. import feature, importer
from . import icon

QT_TRANSLATE_NOOP = FreeCAD.Qt.QT_TRANSLATE_NOOP
tr = FreeCAD.Qt.translate


def selected_meshes():
    return [o for o in FreeCADGui.Selection.getSelection() if o.isDerivedFrom("Mesh::Feature")]


def selected_features():
    return [o for o in FreeCADGui.Selection.getSelection() if feature.is_quadpatch(o)]


def report_error(title, message):
    """Report view line plus a dialog: the way a command tells the user it could not do something."""
    FreeCAD.Console.PrintError(f"{title}: {message}\n")
    QtGui.QMessageBox.critical(FreeCADGui.getMainWindow(), title, message)


def _status(text):
    FreeCADGui.getMainWindow().statusBar().showMessage(text)
    FreeCADGui.updateGui()


class DecomposeCommand:
    def GetResources(self):
        return {
            "Pixmap": icon("QuadPatch_Decompose"),
            "MenuText": QT_TRANSLATE_NOOP("QuadPatch_Decompose", "Decompose mesh into patches"),
            "ToolTip": QT_TRANSLATE_NOOP("QuadPatch_Decompose",
                                         "Create a parametric QuadPatch feature for each selected mesh: "
                                         "quadrangulated patches turned into B-spline faces"),
        }

    def IsActive(self):
        return bool(selected_meshes())

    def Activated(self):
        """One feature per selected mesh, all in one transaction; a mesh that fails is reported, the others kept."""
        meshes = selected_meshes()
        doc = meshes[0].Document
        title = tr("QuadPatch", "Decompose mesh into patches")
        doc.openTransaction(title)
        made, failed = [], []
        try:
            FreeCADGui.doCommand("from freecad.quadpatch import make_patches")
            for mesh in meshes:
                _status(tr("QuadPatch", "QuadPatch: decomposing {} ...").format(mesh.Label))
                try:
                    # doCommand records the line in macros and re-raises the
                    # line's own exception, so a bad mesh arrives as MeshError
                    # (make_patches has already taken its feature out again).
                    FreeCADGui.doCommand(f"make_patches(App.getDocument({doc.Name!r}).getObject({mesh.Name!r}))")
                    made.append(mesh.Label)
                except feature.MeshError as err:
                    failed.append(str(err))
        except Exception:
            doc.abortTransaction()
            _status("")
            raise
        if made:
            doc.commitTransaction()
        else:
            doc.abortTransaction()
        _status(tr("QuadPatch", "QuadPatch: {} feature(s) created").format(len(made)))
        if failed:
            report_error(title, "\n".join(failed))


class ExportCommand:
    FILTER = "STEP (*.step *.stp);;IGES (*.iges *.igs)"

    def GetResources(self):
        return {
            "Pixmap": icon("QuadPatch_Export"),
            "MenuText": QT_TRANSLATE_NOOP("QuadPatch_Export", "Export STEP/IGES..."),
            "ToolTip": QT_TRANSLATE_NOOP("QuadPatch_Export",
                                         "Write the selected QuadPatch features' surfaces to a STEP or IGES file "
                                         "(the same as File > Export)"),
        }

    def IsActive(self):
        return bool(selected_features())

    def Activated(self):
        objs = selected_features()
        start = os.path.join(os.path.dirname(objs[0].Document.FileName or ""), objs[0].Label + ".step")
        path, _ = QtGui.QFileDialog.getSaveFileName(FreeCADGui.getMainWindow(),
                                                    tr("QuadPatch", "Export QuadPatch surfaces"), start, self.FILTER)
        if path:
            export(objs, path)


def export(objs, path):
    """Write objs' shapes to path (STEP or IGES by extension) through FreeCAD's own exporter."""
    title = tr("QuadPatch", "Export STEP/IGES")
    if os.path.splitext(path)[1].lower() not in (".step", ".stp", ".iges", ".igs"):
        report_error(title, tr("QuadPatch", "the file name must end in .step, .stp, .iges or .igs"))
        return False
    empty = [o.Label for o in objs if o.Shape.isNull() or not o.Shape.Faces]
    if empty:
        report_error(title, tr("QuadPatch", "{} has no surfaces to export; fix its error and recompute first")
                     .format(", ".join(empty)))
        return False
    names = ", ".join(f"App.getDocument({o.Document.Name!r}).getObject({o.Name!r})" for o in objs)
    FreeCADGui.doCommand("import Import")
    FreeCADGui.doCommand(f"Import.export([{names}], {path!r})")
    _status(tr("QuadPatch", "QuadPatch: wrote {}").format(path))
    return True


class ImportExactCommand:
    """A mesh file read in double precision: FreeCAD's own import ruins parts far from the origin."""

    def GetResources(self):
        return {
            "Pixmap": icon("QuadPatch_Import"),
            "MenuText": QT_TRANSLATE_NOOP("QuadPatch_ImportExact", "Import mesh (exact coordinates)..."),
            "ToolTip": QT_TRANSLATE_NOOP("QuadPatch_ImportExact",
                                         "Read an OBJ, STL, PLY or OFF mesh keeping every digit of its coordinates, "
                                         "for parts far from the origin that FreeCAD's own mesh import would "
                                         "round to single precision"),
        }

    def IsActive(self):
        return True

    def Activated(self):
        doc = FreeCAD.ActiveDocument
        start = os.path.dirname(doc.FileName) if doc is not None and doc.FileName else ""
        path, _ = QtGui.QFileDialog.getOpenFileName(FreeCADGui.getMainWindow(),
                                                    tr("QuadPatch", "Import mesh (exact coordinates)"), start,
                                                    importer.FILTER)
        if path:
            import_exact(path, doc)


def import_exact(path, doc=None):
    """Add the mesh in ``path`` to ``doc`` (a new document if None) as one undoable step; False if it failed."""
    title = tr("QuadPatch", "Import mesh (exact coordinates)")
    made = doc is None
    if made:
        doc = FreeCAD.newDocument()
    doc.openTransaction(title)
    try:
        FreeCADGui.doCommand("from freecad.quadpatch import importer")
        FreeCADGui.doCommand(f"importer.insert({path!r}, {doc.Name!r})")
    except Exception as err:
        doc.abortTransaction()
        if made:
            FreeCAD.closeDocument(doc.Name)
        if not isinstance(err, feature.MeshError):
            raise
        report_error(title, str(err))
        return False
    doc.commitTransaction()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    _status(tr("QuadPatch", "QuadPatch: imported {}").format(path))
    return True


def register():
    from . import install
    install()          # the commands' recomputes run in the background
    FreeCADGui.addCommand("QuadPatch_Decompose", DecomposeCommand())
    FreeCADGui.addCommand("QuadPatch_Export", ExportCommand())
    FreeCADGui.addCommand("QuadPatch_ImportExact", ImportExactCommand())


COMMANDS = ["QuadPatch_ImportExact", "QuadPatch_Decompose", "QuadPatch_Export"]
