"""Recognition of planes, cylinders, cones, spheres and tori in triangle meshes (numpy only).

``segment(V, T)`` returns a :class:`Segmentation`: the region of each
triangle (-1 for none) and one :class:`Primitive` per region.  See
segmentation.py for how, surfaces.py for what the parameters mean.
"""
from .segmentation import Segmentation, segment
from .tolerance import RELATIVE_TOLERANCE, coordinate_rounding, tolerance
from .surfaces import FREEDOM, KINDS, Primitive

__all__ = ["segment", "tolerance", "coordinate_rounding", "Segmentation", "Primitive", "KINDS", "FREEDOM",
           "RELATIVE_TOLERANCE"]
