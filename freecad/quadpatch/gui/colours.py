"""Face colours in the 3D view: the scheme of :mod:`freecad.quadpatch.colours`, the PNG's too.

How a per-face colour reaches the 3D view differs between FreeCAD versions:

* 0.20 and 0.21: ``ViewObject.DiffuseColor``, one (r, g, b, t) per face,
  whose 4th component is the face's *transparency* (0 = opaque).
* 1.0 and later: ``ViewObject.ShapeAppearance``, one ``App.Material`` per
  face.  ``DiffuseColor`` survives only as a compatibility attribute whose
  4th component is a transparency in 1.0.0 but an alpha (1 = opaque) from
  1.0.1/1.1 on, so no single value is opaque on every 1.x release; the
  materials are written instead, with an explicit ``Transparency`` of 0.

:func:`apply_face_colours` picks the way by feature test, not by version.
"""
import FreeCAD

from ..colours import face_rgb

_OPAQUE = 0.0      # a transparency, as DiffuseColor holds it up to 0.21


#: Transparency of the faces around an isolated patch (see patch_inspector.py).
FADED = 0.85


def face_colours(face_patch, colour_of_patch=None, faded=()):
    """(r, g, b, transparency) per face: the 0.20/0.21 DiffuseColor list; opaque but for the ``faded`` faces."""
    faded = set(faded)
    return [(*rgb, FADED if i in faded else _OPAQUE)
            for i, rgb in enumerate(face_rgb(face_patch, colour_of_patch))]


def _uses_appearance(vobj):
    return hasattr(vobj, "ShapeAppearance")


def apply_face_colours(vobj, face_patch, colour_of_patch=None, faded=()):
    """Colour ``vobj``'s faces by patch on FreeCAD 0.20 to 1.x: opaque, but for the ``faded`` face indices."""
    colours = face_colours(face_patch, colour_of_patch, faded)
    if not _uses_appearance(vobj):
        vobj.DiffuseColor = colours
        return
    # Keep the object's own lighting (ambient, specular, emissive, shininess);
    # only the diffuse colour differs from face to face.
    current = list(vobj.ShapeAppearance)
    base = current[0] if current else None
    keep = {name: getattr(base, name) for name in ("AmbientColor", "SpecularColor", "EmissiveColor", "Shininess")
            if base is not None and hasattr(base, name)}
    vobj.ShapeAppearance = [FreeCAD.Material(DiffuseColor=tuple(c[:3]), Transparency=c[3], **keep)
                            for c in colours]


def shown_colours(vobj):
    """The faces' colours as the view object holds them, as (r, g, b, transparency) on every version."""
    if not _uses_appearance(vobj):
        return [tuple(c) for c in vobj.DiffuseColor]
    return [(*tuple(m.DiffuseColor)[:3], float(m.Transparency)) for m in vobj.ShapeAppearance]
