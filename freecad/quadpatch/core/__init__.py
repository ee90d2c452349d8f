"""QuadPatch core: triangle mesh -> quadrangulated patches, numpy only.

Never imports FreeCAD, so it is testable and usable anywhere numpy is.
"""
from .model import MeshError, Params, Patch, Decomposition, METHODS
from .pipeline import decompose

__all__ = ["decompose", "MeshError", "Params", "Patch", "Decomposition", "METHODS"]
