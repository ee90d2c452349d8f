"""Face colours like the paper's figures: each patch its own blue, leftover triangles green."""
import colorsys

import FreeCAD

TRIANGLE_GREEN = (0.30, 0.75, 0.30)
_GOLDEN = 0.6180339887498949

# The 4th component of a face colour is a transparency up to 0.21 and an
# alpha from 0.22 (1.0) on; either way the faces must be opaque.
_OPAQUE = 1.0 if tuple(int(x) for x in FreeCAD.Version()[:2]) >= (0, 22) else 0.0


def patch_colour(index):
    """A blue shade for patch ``index``; neighbouring indices differ visibly, always the same for an index."""
    t = (index * _GOLDEN) % 1.0
    hue = 0.55 + 0.12 * t                       # cyan-blue .. blue
    saturation = 0.45 + 0.45 * ((index * 0.37) % 1.0)
    value = 0.60 + 0.40 * ((index * _GOLDEN * 2.0) % 1.0)
    return colorsys.hsv_to_rgb(hue, saturation, value)


def face_colours(face_patch):
    """DiffuseColor list for faces whose patch indices are ``face_patch`` (-1 = leftover triangle)."""
    return [(*(TRIANGLE_GREEN if k < 0 else patch_colour(k)), _OPAQUE) for k in face_patch]
