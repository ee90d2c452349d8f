"""The tree passes pyflakes: no unused imports or names, no undefined names, no shadowed imports.

Why a test: a name left over from a refactor, or one a closure uses before
it exists, is found here rather than by a user.  Init.py and InitGui.py are
left out: FreeCAD runs them with exec() and globals of its own (``FreeCAD``),
which pyflakes cannot know.
"""
import importlib.util
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHECKED = ("freecad", "tests", "benchmarks", "tools")

HAVE_PYFLAKES = importlib.util.find_spec("pyflakes") is not None


@pytest.mark.skipif(not HAVE_PYFLAKES, reason="pyflakes is not installed (Debian: python3-pyflakes)")
def test_pyflakes_finds_nothing():
    res = subprocess.run([sys.executable, "-m", "pyflakes", *CHECKED], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0 and not res.stdout.strip(), res.stdout + res.stderr
