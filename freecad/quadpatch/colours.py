"""The one patch colour scheme, shared by the 3D view and the PNG picture.

Why one module: the view and the picture used to compute their colours each
their own way, so the same patch looked different in each.  Like the paper's
figures: every patch its own blue, leftover triangles green.  Pure Python (no
FreeCAD, no numpy) so that both the GUI and the headless renderer can use it;
the PNG's bytes depend on these exact values.
"""

#: Colour of a leftover triangle (r, g, b in 0..1).
LEFTOVER_GREEN = (0.30, 0.72, 0.30)

_GOLDEN = 0.6180339887498949       # golden-ratio steps: neighbouring indices differ visibly
_PLASTIC = 0.7548776662466927
_THIRD = 0.5698402909980532


def hsv_to_rgb(h, s, v):
    """(r, g, b) of a hue, saturation and value in 0..1 (the renderer's own arithmetic, kept bit for bit)."""
    i = int(h * 6) % 6
    f = h * 6 - int(h * 6)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    return [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]


def patch_colour(index):
    """A blue for patch ``index`` (cyan-blue .. violet-blue), always the same for an index."""
    f = (index * _GOLDEN) % 1.0
    g = (index * _PLASTIC) % 1.0
    hue = 0.53 + 0.14 * f
    saturation = 0.45 + 0.45 * g
    value = 0.62 + 0.36 * ((index * _THIRD) % 1.0)
    return hsv_to_rgb(hue, saturation, value)


def face_rgb(face_patch):
    """(r, g, b) per face whose patch indices are ``face_patch`` (-1 = leftover triangle)."""
    return [LEFTOVER_GREEN if k < 0 else patch_colour(int(k)) for k in face_patch]
