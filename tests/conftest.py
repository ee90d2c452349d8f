"""Test setup shared by every suite: the repository and tests/ on sys.path.

Tests run with Debian's /usr/bin/python3 (which owns FreeCAD's modules) from a
plain clone, with no install step.
"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for path in (ROOT, HERE):
    if path not in sys.path:
        sys.path.insert(0, path)
