# FreeCAD runs this file (exec, not import) when the repository is in its Mod/
# folder.  All the work is in freecad.quadpatch.init_gui, which FreeCAD would
# also import on its own; see Init.py for why the namespace path may need us.
import freecad.quadpatch.init_gui  # noqa: E402,F401  (registers the workbench once)
