# FreeCAD runs this file (exec, not import) at start-up, GUI or not, when the
# repository is in its Mod/ folder.  Nothing is registered here; it only makes
# sure "freecad.quadpatch" can be imported (by InitGui.py, by documents that
# hold a QuadPatch feature, by macros).  FreeCAD puts this folder on sys.path
# before importing its "freecad" namespace package, but if something imported
# that package earlier its __path__ misses our freecad/ folder: add it then.
# (Top-level code only: exec() gives functions defined here the wrong globals.)
import os as _qp_os
import sys as _qp_sys

if "freecad" in _qp_sys.modules:
    for _qp_entry in list(_qp_sys.path) + list(getattr(FreeCAD, "__ModDirs__", [])):
        _qp_folder = _qp_os.path.join(_qp_entry, "freecad")
        if _qp_os.path.isfile(_qp_os.path.join(_qp_folder, "quadpatch", "init_gui.py")):
            if _qp_folder not in list(_qp_sys.modules["freecad"].__path__):
                _qp_sys.modules["freecad"].__path__.append(_qp_folder)
            break
