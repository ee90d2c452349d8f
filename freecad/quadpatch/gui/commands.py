"""The workbench's commands.  Each runs as one undoable transaction and is
recorded in macros as the equivalent Python (the lines given to doCommand)."""
import os

import FreeCAD
import FreeCADGui
from PySide import QtCore, QtGui

from .. import feature, importer
from ..colours import LEGEND
from . import RESOURCES, icon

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


def existing_feature(mesh):
    """The QuadPatch feature already decomposing ``mesh`` in its document, or None."""
    for obj in mesh.Document.Objects:
        if feature.is_quadpatch(obj) and obj.Source is mesh:
            return obj
    return None


class DecomposeCommand:
    def GetResources(self):
        return {
            "Pixmap": icon("QuadPatch_Decompose"),
            "MenuText": QT_TRANSLATE_NOOP("QuadPatch_Decompose", "Decompose mesh into patches"),
            "ToolTip": QT_TRANSLATE_NOOP("QuadPatch_Decompose",
                                         "Create a parametric QuadPatch feature for each selected mesh: "
                                         "quadrangulated patches turned into B-spline faces. Esc cancels."),
        }

    def IsActive(self):
        return bool(selected_meshes())

    def Activated(self):
        """One feature per selected mesh, all in one transaction; a mesh that fails is reported, the others kept.

        A mesh that already has a QuadPatch feature gets no second one: its
        feature is selected instead and the report view says so.  Cancel
        (Esc) takes everything back: no feature, no undo step.
        """
        meshes = selected_meshes()
        doc = meshes[0].Document
        title = tr("QuadPatch", "Decompose mesh into patches")
        existing = [f for f in map(existing_feature, meshes) if f is not None]
        todo = [m for m in meshes if existing_feature(m) is None]
        for obj in existing:
            FreeCAD.Console.PrintMessage(tr("QuadPatch", "QuadPatch: {} already has the feature {!r} (selected): "
                                            "edit it (double-click) or delete it to decompose again\n")
                                         .format(obj.Source.Label, obj.Label))
        if not todo:
            _select(existing)
            _status(tr("QuadPatch", "QuadPatch: already decomposed; the existing feature is selected"))
            return
        visible = {m.Name: m.ViewObject.Visibility for m in todo}
        made, failed, cancelled = self._make(doc, todo, title)
        if made and not cancelled:
            doc.commitTransaction()
        else:
            doc.abortTransaction()
        if cancelled:
            for mesh in todo:                  # the view's visibility is no part of the transaction
                mesh.ViewObject.Visibility = visible[mesh.Name]
            FreeCAD.Console.PrintMessage(tr("QuadPatch", "QuadPatch: decomposing cancelled; "
                                                         "the document is as it was\n"))
            _status(tr("QuadPatch", "QuadPatch: cancelled; nothing was changed"))
            return
        _status(tr("QuadPatch", "QuadPatch: {} feature(s) created. {}").format(len(made), tr("QuadPatch", LEGEND)))
        if failed:
            report_error(title, "\n".join(failed))

    @staticmethod
    def _make(doc, meshes, title):
        """(labels made, failure messages, cancelled) with the transaction open."""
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
                except feature.QuadPatchCancelled:
                    return made, failed, True
                except feature.MeshError as err:
                    failed.append(str(err))
        except Exception:
            doc.abortTransaction()
            _status("")
            raise
        return made, failed, False


def _select(objs):
    FreeCADGui.Selection.clearSelection()
    for obj in objs:
        if obj is not None:
            FreeCADGui.Selection.addSelection(obj)


#: The export filters and the extension each adds to a name without one.
EXPORT_FILTERS = (("STEP (*.step *.stp)", ".step"), ("IGES (*.iges *.igs)", ".iges"))
EXPORT_EXTENSIONS = (".step", ".stp", ".iges", ".igs")


def with_extension(path, name_filter):
    """``path``, with the chosen filter's extension added if it has none of the exportable ones."""
    if os.path.splitext(path)[1].lower() in EXPORT_EXTENSIONS:
        return path
    extension = dict(EXPORT_FILTERS).get(name_filter, ".step")
    return path + extension


def without_surfaces(objs):
    return [o.Label for o in objs if o.Shape.isNull() or not o.Shape.Faces]


class ExportCommand:
    FILTER = ";;".join(f for f, _ in EXPORT_FILTERS)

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
        title = tr("QuadPatch", "Export STEP/IGES")
        empty = without_surfaces(objs)
        if empty:      # before the file dialog, not after a name was chosen
            report_error(title, tr("QuadPatch", "{} has no surfaces to export; fix its error and recompute first")
                         .format(", ".join(empty)))
            return
        path = ask_export_path(objs)
        if path:
            export(objs, path)


def ask_export_path(objs):
    """The file name the user chose, with the chosen filter's extension added if it has none; "" if cancelled.

    As FreeCAD's File > Export does: a name without an extension gets the
    chosen filter's; if that adds an extension to a name of an existing
    file, the user is asked before it is overwritten.
    """
    start = os.path.join(os.path.dirname(objs[0].Document.FileName or ""), objs[0].Label + ".step")
    dialog = QtGui.QFileDialog(FreeCADGui.getMainWindow(), tr("QuadPatch", "Export QuadPatch surfaces"), start,
                               ExportCommand.FILTER)
    dialog.setObjectName("QuadPatchExportDialog")
    dialog.setAcceptMode(QtGui.QFileDialog.AcceptMode.AcceptSave)
    native = not FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Dialog").GetBool("DontUseNativeDialog", True)
    dialog.setOption(QtGui.QFileDialog.Option.DontUseNativeDialog, not native)
    if not dialog.exec_() or not dialog.selectedFiles():
        return ""
    chosen = dialog.selectedFiles()[0]
    path = with_extension(chosen, dialog.selectedNameFilter())
    if path != chosen and os.path.exists(path):
        answer = QtGui.QMessageBox.question(FreeCADGui.getMainWindow(), tr("QuadPatch", "Export STEP/IGES"),
                                            tr("QuadPatch", "{} already exists. Replace it?").format(path))
        if answer != QtGui.QMessageBox.StandardButton.Yes:
            return ""
    return path


def export(objs, path):
    """Write objs' shapes to path (STEP or IGES by extension) through FreeCAD's own exporter."""
    title = tr("QuadPatch", "Export STEP/IGES")
    if os.path.splitext(path)[1].lower() not in EXPORT_EXTENSIONS:
        report_error(title, tr("QuadPatch", "the file name must end in .step, .stp, .iges or .igs"))
        return False
    empty = without_surfaces(objs)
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


REPOSITORY = os.path.dirname(RESOURCES)


def help_target():
    """What Help opens: the workbench documentation on disk, else the repository's address in package.xml."""
    for name in (os.path.join("docs", "reference.md"), "README.md"):
        path = os.path.join(REPOSITORY, name)
        if os.path.isfile(path):
            return QtCore.QUrl.fromLocalFile(path)
    try:
        urls = FreeCAD.Metadata(os.path.join(REPOSITORY, "package.xml")).Urls
    except Exception:          # no package.xml beside the package: nothing else to offer
        urls = []
    for url in urls:
        if url.get("location"):
            return QtCore.QUrl(url["location"])
    return None


class HelpCommand:
    def GetResources(self):
        return {
            "Pixmap": icon("QuadPatch_Help"),
            "MenuText": QT_TRANSLATE_NOOP("QuadPatch_Help", "QuadPatch help"),
            "ToolTip": QT_TRANSLATE_NOOP("QuadPatch_Help", "Open the QuadPatch documentation: the workbench, its "
                                         "parameters and the paper it implements"),
        }

    def IsActive(self):
        return True

    def Activated(self):
        target = help_target()
        if target is None or not QtGui.QDesktopServices.openUrl(target):
            report_error(tr("QuadPatch", "QuadPatch help"),
                         tr("QuadPatch", "no documentation found beside the workbench"))


def register():
    from . import install
    from .patch_inspector import InspectPatchCommand, ShowAllCommand
    install()          # the commands' recomputes run in the background
    FreeCADGui.addCommand("QuadPatch_Decompose", DecomposeCommand())
    FreeCADGui.addCommand("QuadPatch_Export", ExportCommand())
    FreeCADGui.addCommand("QuadPatch_ImportExact", ImportExactCommand())
    FreeCADGui.addCommand("QuadPatch_InspectPatch", InspectPatchCommand())
    FreeCADGui.addCommand("QuadPatch_ShowAllPatches", ShowAllCommand())
    FreeCADGui.addCommand("QuadPatch_Help", HelpCommand())


COMMANDS = ["QuadPatch_ImportExact", "QuadPatch_Decompose", "QuadPatch_Export", "QuadPatch_InspectPatch",
            "QuadPatch_ShowAllPatches"]
HELP = ["QuadPatch_Help"]
