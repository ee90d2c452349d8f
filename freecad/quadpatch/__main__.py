"""``python3 -m freecad.quadpatch``: see :mod:`freecad.quadpatch.cli`."""
import sys

from .cli import main

sys.exit(main())
