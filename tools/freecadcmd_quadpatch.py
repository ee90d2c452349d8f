"""QuadPatch's command line inside FreeCAD's own interpreter.

    freecadcmd tools/freecadcmd_quadpatch.py -- convert MESH -o OUT.step [options]

Everything after ``--`` is passed to ``python3 -m freecad.quadpatch``'s
parser.  The process exits here with QuadPatch's status, so freecadcmd never
tries to open those arguments as documents.
"""
import os
import sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if root not in sys.path:
    sys.path.insert(0, root)
# Inside FreeCAD, its own `freecad` package was imported (and its path
# extended) before this file ran: add our folder to it.
import freecad  # noqa: E402

if os.path.join(root, "freecad") not in list(freecad.__path__):
    freecad.__path__.append(os.path.join(root, "freecad"))

from freecad.quadpatch.cli import main  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
code = main(args)
sys.stdout.flush()
sys.stderr.flush()
os._exit(code or 0)
