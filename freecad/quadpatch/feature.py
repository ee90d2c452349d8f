"""The parametric QuadPatch document object (``Part::FeaturePython``).

The feature keeps nothing but its properties: every recompute rebuilds the
decomposition and the B-spline shape from the linked mesh, so a saved document
holds only the source mesh, the parameters and the last results, and the proxy
itself has no state worth saving (see ``dumps``).  This module never imports
FreeCADGui; the view provider is attached only when the GUI is up.
"""
import math

from .fcenv import load_freecad
from .core.model import METHODS, MeshError, Params, plain_flag, plain_number, shown

FreeCAD = load_freecad()
import Part  # noqa: E402  (must follow FreeCAD)

QT_TRANSLATE_NOOP = FreeCAD.Qt.QT_TRANSLATE_NOOP

TYPE = "QuadPatch"          # proxy Type, used to recognise our features
PROXY_VERSION = 1
PREFERENCES = "User parameter:BaseApp/Preferences/Mod/QuadPatch"

# Property flags (App::PropertyType): results are read-only in the editor and
# are outputs, so writing them does not mark the feature for recompute.
_READ_ONLY, _HIDDEN, _OUTPUT = 1, 4, 8

# name, type, group, tooltip, default.  Angles are degrees in the document
# (FreeCAD's unit for App::PropertyAngle) and radians in the core.  The
# decomposition's defaults are the core's own (Params()).
_CORE = Params()


def _degrees(radians):
    # Rounded so that 2*pi/3 shows as 120 (not 119.99999999999999); radians()
    # of the rounded value gives the core's default back exactly.
    return round(math.degrees(radians), 9)


PARAMETERS = (
    ("Qmax", "App::PropertyAngle", "Decomposition",
     QT_TRANSLATE_NOOP("App::Property", "Largest quad quality Q (Eq. 1 of the paper) that may be formed; "
                       "the paper uses 90 degrees. Larger values form more, less regular quads."),
     _degrees(_CORE.q_max)),
    ("PhiMin", "App::PropertyAngle", "Decomposition",
     QT_TRANSLATE_NOOP("App::Property", "Smallest dihedral angle between the two triangles of a quad; "
                       "sharper folds are never merged. The paper uses 150 degrees."), _degrees(_CORE.phi_min)),
    ("Method", "App::PropertyEnumeration", "Decomposition",
     QT_TRANSLATE_NOOP("App::Property", "'paper' reproduces the published method, "
                       "'improved' is QuadPatch's own refinement."), _CORE.method),
    ("LeftoverPrice", "App::PropertyFloat", "Decomposition",
     QT_TRANSLATE_NOOP("App::Property", "Improved method: what one leftover triangle costs, in patches, when "
                       "small patches are re-packed. 0.4 gives the fewest patches, 1 the fewest CAD faces."),
     _CORE.leftover_price),
    ("PhiFloor", "App::PropertyAngle", "Decomposition",
     QT_TRANSLATE_NOOP("App::Property", "Improved method: isolated folds (noise, not part of a crease) may be "
                       "merged down to this dihedral angle instead of PhiMin; PhiMin or more turns it off."),
     _degrees(_CORE.phi_floor)),
    ("MinPolygonQuads", "App::PropertyInteger", "Decomposition",
     QT_TRANSLATE_NOOP("App::Property", "Quad regions with fewer quads are dropped and their "
                       "triangles left over."), _CORE.min_polygon_quads),
    ("MinPatchQuads", "App::PropertyInteger", "Decomposition",
     QT_TRANSLATE_NOOP("App::Property", "Patches with fewer quads are dissolved into leftover triangles "
                       "(1 keeps every patch)."), _CORE.min_patch_quads),
    ("Periodic", "App::PropertyBool", "Decomposition",
     QT_TRANSLATE_NOOP("App::Property", "Allow patches that close on themselves (tubes, tori)."), _CORE.periodic),
    ("Degree", "App::PropertyInteger", "Surface",
     QT_TRANSLATE_NOOP("App::Property", "Degree of each patch's B-spline surface: 1 (bilinear) "
                       "or 3 (bicubic)."), 3),
    ("KeepTriangles", "App::PropertyBool", "Surface",
     QT_TRANSLATE_NOOP("App::Property", "Keep the leftover triangles as planar faces so that the "
                       "shape stays closed."), True),
)
PARAMETER_NAMES = tuple(p[0] for p in PARAMETERS)
ANGLE_NAMES = tuple(p[0] for p in PARAMETERS if p[1] == "App::PropertyAngle")   # degrees here, radians in the core
DEGREES = (1, 3)   # what cad.build_shape builds: bilinear or bicubic faces

RESULTS = (
    ("Patches", "App::PropertyInteger", QT_TRANSLATE_NOOP("App::Property", "Number of quadrangulated patches.")),
    ("Quads", "App::PropertyInteger", QT_TRANSLATE_NOOP("App::Property", "Number of quads in all patches.")),
    ("Coverage", "App::PropertyFloat",
     QT_TRANSLATE_NOOP("App::Property", "Share of the mesh triangles covered by patches, in percent.")),
    ("LeftoverTriangles", "App::PropertyInteger",
     QT_TRANSLATE_NOOP("App::Property", "Mesh triangles not covered by any patch.")),
    ("Faces", "App::PropertyInteger", QT_TRANSLATE_NOOP("App::Property", "Faces of the resulting shape.")),
    ("Closed", "App::PropertyBool", QT_TRANSLATE_NOOP("App::Property", "The shape is closed (no free edges).")),
    ("Valid", "App::PropertyBool", QT_TRANSLATE_NOOP("App::Property", "OpenCASCADE considers the shape valid.")),
    ("MaxGap", "App::PropertyFloat",
     QT_TRANSLATE_NOOP("App::Property", "Largest gap between neighbouring faces, in mm.")),
    ("MaxDeviation", "App::PropertyFloat",
     QT_TRANSLATE_NOOP("App::Property", "Largest distance from a mesh vertex to the surface, in mm.")),
    ("Status", "App::PropertyString",
     QT_TRANSLATE_NOOP("App::Property", "'OK', or why the last recompute produced no shape.")),
)
RESULT_NAMES = tuple(r[0] for r in RESULTS)


# What a recompute reports in Status instead of raising: bad input (MeshError
# is a ValueError), a parameter the CAD layer refuses (ValueError) and the user
# pressing Esc on the progress bar (FreeCADAbort).
_USER_ERRORS = (ValueError,) + ((FreeCAD.Base.FreeCADAbort,) if hasattr(FreeCAD.Base, "FreeCADAbort") else ())


class QuadPatchError(MeshError):
    """make_patches could not build the feature; the message says why in one sentence."""


def preference_defaults():
    """Default parameters: the user's preferences (Preferences -> QuadPatch) over the built-in ones."""
    grp = FreeCAD.ParamGet(PREFERENCES)
    values = {}
    for name, ptype, _group, _tip, default in PARAMETERS:
        if ptype in ("App::PropertyAngle", "App::PropertyFloat"):
            values[name] = grp.GetFloat(name, default)
        elif ptype == "App::PropertyEnumeration":
            index = grp.GetInt(name, METHODS.index(default))
            values[name] = METHODS[index] if 0 <= index < len(METHODS) else default
        elif ptype == "App::PropertyBool":
            values[name] = grp.GetBool(name, default)
        else:
            values[name] = grp.GetInt(name, default)
    return values


def _value(prop):
    # App::PropertyAngle reads back as a Quantity on some versions, a float on others.
    return getattr(prop, "Value", prop)


def parameters(obj):
    """The feature's parameters as a plain dict (property name -> value)."""
    return {name: _value(getattr(obj, name)) for name in PARAMETER_NAMES}


def set_parameters(obj, values):
    """Write parameters (property names or core names such as q_max) without recomputing.

    Each value is checked for its kind first (QuadPatchError, never
    TypeError) and handed to FreeCAD as a plain Python value, so numpy
    scalars work and a bool or a string is refused where a number is due.
    Ranges are the core's to judge, at recompute (Status).
    """
    for key, value in values.items():
        name = _KEYWORDS.get(key, key)
        if name not in PARAMETER_NAMES:
            raise QuadPatchError(f"unknown QuadPatch parameter {shown(key)}; known: "
                                 f"{', '.join(sorted(set(_KEYWORDS) | set(PARAMETER_NAMES)))}")
        plain = _plain_property_value(key, name, value)
        try:
            setattr(obj, name, plain)
        except (TypeError, ValueError) as exc:
            raise QuadPatchError(f"parameter {key}={shown(value)} is refused: {exc}") from None


_PROPERTY_TYPES = {p[0]: p[1] for p in PARAMETERS}


def _plain_property_value(key, name, value):
    """value for property ``name`` as FreeCAD wants it (degrees for a radian keyword), or QuadPatchError."""
    ptype = _PROPERTY_TYPES[name]
    if ptype == "App::PropertyBool":
        plain, kind = plain_flag(value), "True or False"
    elif ptype == "App::PropertyEnumeration":
        plain, kind = (str(value) if isinstance(value, str) else None), f"one of {', '.join(METHODS)}"
    else:
        plain = plain_number(value, whole=ptype == "App::PropertyInteger")
        kind = "a whole number" if ptype == "App::PropertyInteger" else "a finite number"
    if plain is None:
        raise QuadPatchError(f"parameter {key}={shown(value)} is refused: it must be {kind}")
    if name in ANGLE_NAMES and key != name:
        plain = math.degrees(plain)   # keyword arguments follow the core: radians
    if name in ANGLE_NAMES and abs(plain) > 360:
        # App::PropertyAngle would clamp it to 360 degrees without a word.
        raise QuadPatchError(f"parameter {key}={shown(value)} is refused: it must be within 360 degrees (2*pi)")
    return plain


# make_patches keyword -> property; angles given as keywords are radians like the core's Params.
_KEYWORDS = {"q_max": "Qmax", "phi_min": "PhiMin", "method": "Method", "min_polygon_quads": "MinPolygonQuads",
             "min_patch_quads": "MinPatchQuads", "leftover_price": "LeftoverPrice", "phi_floor": "PhiFloor",
             "periodic": "Periodic", "degree": "Degree", "keep_triangles": "KeepTriangles"}


def is_quadpatch(obj):
    return getattr(getattr(obj, "Proxy", None), "Type", None) == TYPE


class QuadPatchFeature:
    """Proxy of a QuadPatch feature: the properties and ``execute``."""

    Type = TYPE

    def __init__(self, obj):
        obj.Proxy = self
        self.ensure_properties(obj)

    @staticmethod
    def ensure_properties(obj):
        """Add missing properties; also run on restore so older documents gain new ones."""
        present = set(obj.PropertiesList)
        obj.setEditorMode("Placement", _READ_ONLY)    # it follows the source mesh's (see execute)
        if "Source" not in present:
            obj.addProperty("App::PropertyLink", "Source", "Base",
                            QT_TRANSLATE_NOOP("App::Property", "The mesh to decompose; it is never modified."))
        for name, ptype, group, tip, default in PARAMETERS:
            if name in present:
                continue
            obj.addProperty(ptype, name, group, tip)
            if ptype == "App::PropertyEnumeration":
                setattr(obj, name, list(METHODS))
            setattr(obj, name, default)
        for name, ptype, tip in RESULTS:
            if name not in present:
                obj.addProperty(ptype, name, "Result", tip, _READ_ONLY | _OUTPUT)
        if "FacePatch" not in present:
            obj.addProperty("App::PropertyIntegerList", "FacePatch", "Result",
                            QT_TRANSLATE_NOOP("App::Property", "Per face of Shape: its patch index, "
                                              "or -1 for a leftover triangle."),
                            _READ_ONLY | _HIDDEN | _OUTPUT)

    def execute(self, obj):
        try:
            shape, results, face_patch = build(obj)
        except _USER_ERRORS as err:
            # An expected failure (bad mesh or parameter): no traceback, an
            # empty shape and the reason in Status and in the report view.
            message = str(err) if isinstance(err, ValueError) else "cancelled by the user"
            _store(obj, Part.Shape(), {**dict.fromkeys(RESULT_NAMES, 0), "Closed": False, "Valid": False,
                                       "Coverage": 0.0, "MaxGap": 0.0, "MaxDeviation": 0.0, "Status": message}, [])
            FreeCAD.Console.PrintError(f"QuadPatch {obj.Label}: {message}\n")
            return
        # The feature sits where its mesh is: while recomputing, FreeCAD gives
        # the stored shape the feature's own Placement.
        obj.Placement = shape.Placement
        _store(obj, shape, results, face_patch)

    def onDocumentRestored(self, obj):
        self.ensure_properties(obj)
        if FreeCAD.GuiUp:
            from .gui.view_provider import ensure_view_provider_later
            ensure_view_provider_later(obj)

    # Only JSON-safe state: FreeCAD 0.20 calls __getstate__/__setstate__,
    # 0.21 and later dumps/loads.
    def dumps(self):
        return {"type": TYPE, "version": PROXY_VERSION}

    def loads(self, state):
        return None      # nothing to restore: the properties are the state

    __getstate__ = dumps
    __setstate__ = loads


def _store(obj, shape, results, face_patch):
    for name in RESULT_NAMES:
        setattr(obj, name, results[name])
    # FacePatch after Shape: the view provider colours the faces when FacePatch
    # changes, by then the view shows the new shape's faces (colours set
    # earlier would be dropped for not matching the old face count).
    obj.Shape = shape
    obj.FacePatch = [int(i) for i in face_patch]


class StageProgress:
    """FreeCAD's progress bar for the layers' progress(stage, fraction) reports.

    Each stage gets its own indicator, so the status bar names what is being
    done.  Must be driven from the main thread; ``show`` raises FreeCADAbort
    when the user pressed Esc and confirmed.
    """

    STEPS = 100

    def __init__(self, label):
        self.label = label
        self.stage, self.done, self.bar = None, 0, None

    def show(self, stage, fraction):
        if stage is None:
            return
        if stage != self.stage:
            self.close()
            self.stage, self.done = stage, 0
            self.bar = FreeCAD.Base.ProgressIndicator()
            self.bar.start(f"QuadPatch {self.label}: {stage}...", self.STEPS)
        target = min(self.STEPS, max(0, int(float(fraction) * self.STEPS)))
        while self.done < target:
            self.bar.next(True)
            self.done += 1

    def close(self):
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def _run(compute, label):
    """compute(progress) with a progress bar; in the GUI on a worker thread so the window stays live."""
    bar = StageProgress(label)
    try:
        if FreeCAD.GuiUp:
            from .gui.background import run_in_background
            return run_in_background(compute, bar)
        return compute(bar.show)
    finally:
        bar.close()


def build(obj):
    """Run the core and CAD layers on the linked mesh: (shape, result values, face_patch).

    Raises MeshError (one sentence) for anything the user can fix.
    """
    from .core import decompose
    from .cad import build_shape, check_cad_memory

    source = obj.Source
    if source is None:
        raise MeshError("no source mesh is linked (property Source is empty)")
    if not source.isDerivedFrom("Mesh::Feature"):
        raise MeshError(f"the source {source.Label!r} is not a mesh object")
    values = parameters(obj)
    if values["Method"] not in METHODS:
        raise MeshError(f"parameter Method must be one of {', '.join(METHODS)}")
    params = Params(q_max=math.radians(values["Qmax"]), phi_min=math.radians(values["PhiMin"]),
                    min_polygon_quads=int(values["MinPolygonQuads"]), min_patch_quads=int(values["MinPatchQuads"]),
                    leftover_price=float(values["LeftoverPrice"]), phi_floor=math.radians(values["PhiFloor"]),
                    periodic=bool(values["Periodic"]),
                    method=str(values["Method"])).validated()
    vertices, triangles = source_arrays(source)
    degree, keep = int(values["Degree"]), bool(values["KeepTriangles"])
    check_cad_memory(len(triangles))     # before the work, as run_convert does

    def compute(progress):
        # Only numpy and new Part shapes in here: it may run on a worker thread.
        dec = decompose(vertices, triangles, params=params, progress=progress)
        return dec, build_shape(dec, degree=degree, keep_triangles=keep, progress=progress, memory_guard=False)

    dec, res = _run(compute, obj.Label)
    report = res.report
    total = len(dec.triangles)
    covered = total - len(dec.leftover_triangles)
    results = {
        "Patches": len(dec.patches),
        "Quads": sum(p.quads for p in dec.patches),
        "Coverage": round(100.0 * covered / total, 2) if total else 0.0,
        "LeftoverTriangles": len(dec.leftover_triangles),
        "Faces": int(report["faces"]),
        "Closed": bool(report["closed"]),
        "Valid": bool(report["valid"]),
        "MaxGap": float(report["max_gap"]),
        "MaxDeviation": float(report["max_vertex_distance"]),
        "Status": "OK",
    }
    res.shape.Placement = source.Placement    # built in the mesh's own coordinates
    return res.shape, results, res.face_patch


def source_arrays(source):
    """(vertices, triangles) of a Mesh::Feature in its own coordinates, its Placement not applied.

    The vertices are the exact ones the QuadPatch importer kept (float64)
    while they still match the mesh, else the mesh's float32 points.  Why
    its own coordinates: far from the origin only they carry every digit
    (the Placement holds the offset in double precision), and the shape,
    given the mesh's Placement, lands exactly where the mesh is.
    """
    from .meshio import mesh_to_arrays
    from .exactmesh import exact_local_vertices, local_mesh
    vertices, triangles = mesh_to_arrays(local_mesh(source))
    exact = exact_local_vertices(source, vertices)
    return (vertices if exact is None else exact), triangles


def make_patches(mesh_obj, name="QuadPatch", recompute=True, **params):
    """Create a QuadPatch feature decomposing ``mesh_obj`` (a Mesh::Feature) and return it.

    Keyword parameters follow the core and CAD layers (q_max, phi_min and
    phi_floor in radians, method, leftover_price, min_polygon_quads,
    min_patch_quads, periodic, degree, keep_triangles) or use the property
    names (Qmax, PhiMin and PhiFloor in degrees); missing ones come
    from the preferences.  The mesh is hidden in the GUI, never modified.
    With recompute=True a mesh that cannot be processed raises QuadPatchError
    (a MeshError) and leaves the document as it was.
    """
    if mesh_obj is None or not hasattr(mesh_obj, "isDerivedFrom") or not mesh_obj.isDerivedFrom("Mesh::Feature"):
        raise QuadPatchError(f"make_patches needs a Mesh object, got {mesh_obj!r}")
    doc = mesh_obj.Document
    obj = doc.addObject("Part::FeaturePython", name)
    try:
        QuadPatchFeature(obj)
        obj.Label = f"{mesh_obj.Label} patches"
        set_parameters(obj, preference_defaults())
        set_parameters(obj, params)
        obj.Source = mesh_obj
        if FreeCAD.GuiUp:
            from .gui.view_provider import ViewProviderQuadPatch
            ViewProviderQuadPatch(obj.ViewObject)
            mesh_obj.ViewObject.Visibility = False
        if recompute:
            doc.recompute([obj])       # obj.recompute() would leave it touched: built twice
            if not obj.isValid():      # an unexpected exception, already reported by FreeCAD
                raise QuadPatchError(f"{mesh_obj.Label}: {obj.getStatusString()}")
            if obj.Status != "OK":
                raise QuadPatchError(f"{mesh_obj.Label}: {obj.Status}")
    except Exception:
        if FreeCAD.GuiUp and mesh_obj.ViewObject is not None:
            mesh_obj.ViewObject.Visibility = True
        doc.removeObject(obj.Name)
        raise
    return obj
