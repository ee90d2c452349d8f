"""The parametric QuadPatch document object (``Part::FeaturePython``): App side only.

The feature keeps nothing but its properties: every recompute rebuilds the
decomposition and the B-spline shape from the linked mesh, so a saved document
holds only the source mesh, the parameters and the last results, and the proxy
itself has no state worth saving (see ``dumps``).

Why no GUI here: this module must work in freecadcmd, so it imports nothing
from ``gui`` (as FreeCAD's Draft keeps its proxies GUI-free).  The GUI side
joins in through :mod:`freecad.quadpatch.hooks`, which the workbench's
registration fills in (the background runner, the view provider of restored
features), and :func:`freecad.quadpatch.make.make_patches` attaches the view
provider of a new feature.

The parameter properties, their defaults, the macro keywords and the
preferences keys all come from :mod:`freecad.quadpatch.core.parameters`.
"""
import math

from . import hooks
from .fcenv import load_freecad
from .core.model import MeshError, Params, plain_flag, plain_number, shown
from .core.parameters import BY_PROPERTY, CAD, CORE, DEGREES, METHODS, PREFERENCES, PARAMETERS as DECLARED

FreeCAD = load_freecad()
import Part  # noqa: E402  (must follow FreeCAD)

QT_TRANSLATE_NOOP = FreeCAD.Qt.QT_TRANSLATE_NOOP

TYPE = "QuadPatch"          # proxy Type, used to recognise our features
PROXY_VERSION = 1

# Property flags (App::PropertyType): results are read-only in the editor and
# are outputs, so writing them does not mark the feature for recompute.
_READ_ONLY, _HIDDEN, _OUTPUT = 1, 4, 8

#: (property, type, group, tooltip, default) per declared parameter.  Angles
#: are degrees in the document (FreeCAD's unit for App::PropertyAngle) and
#: radians in the core.
PARAMETERS = tuple((p.prop, p.property_type, p.property_group, QT_TRANSLATE_NOOP("App::Property", p.tooltip),
                    p.to_property(p.default)) for p in DECLARED)
PARAMETER_NAMES = tuple(p.prop for p in DECLARED)
ANGLE_NAMES = tuple(p.prop for p in DECLARED if p.kind == "angle")   # degrees here, radians in the core
__all__ = ["DEGREES", "METHODS", "PREFERENCES", "MeshError", "Params", "QuadPatchError", "QuadPatchFeature", "build",
           "is_quadpatch", "parameters", "preference_defaults", "set_parameters", "set_runner"]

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
    """Default parameters: the user's preferences (Preferences -> QuadPatch) over the built-in ones.

    The keys are the property names; a word choice (Method) is stored as its
    index, as the preferences page's combo box always stored it.
    """
    grp = FreeCAD.ParamGet(PREFERENCES)
    return {p.prop: _preference(grp, p, p.to_property(p.default)) for p in DECLARED}


def _preference(grp, p, default):
    if p.stored_as_index:
        index = grp.GetInt(p.prop, p.choices.index(default))
        return p.choices[index] if 0 <= index < len(p.choices) else default
    if p.kind in ("angle", "float"):
        return grp.GetFloat(p.prop, default)
    if p.kind == "bool":
        return grp.GetBool(p.prop, default)
    return grp.GetInt(p.prop, default)


def _value(prop):
    # App::PropertyAngle reads back as a Quantity on some versions, a float on others.
    return getattr(prop, "Value", prop)


def parameters(obj):
    """The feature's parameters as a plain dict (property name -> value)."""
    return {name: _value(getattr(obj, name)) for name in PARAMETER_NAMES}


#: make_patches keyword -> property; angles given as keywords are radians like the core's Params.
_KEYWORDS = {p.name: p.prop for p in DECLARED}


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
        plain = _plain_property_value(key, BY_PROPERTY[name], value)
        try:
            setattr(obj, name, plain)
        except (TypeError, ValueError) as exc:
            raise QuadPatchError(f"parameter {key}={shown(value)} is refused: {exc}") from None


def _plain_kind(p, value):
    """(value as a plain Python value of the property's kind or None, the kind in words)."""
    ptype = p.property_type
    if ptype == "App::PropertyBool":
        return plain_flag(value), "True or False"
    if ptype == "App::PropertyEnumeration":
        return (str(value) if isinstance(value, str) else None), f"one of {', '.join(p.choices)}"
    whole = ptype == "App::PropertyInteger"
    return plain_number(value, whole=whole), ("a whole number" if whole else "a finite number")


def _plain_property_value(key, p, value):
    """value for property ``p.prop`` as FreeCAD wants it (degrees for a radian keyword), or QuadPatchError."""
    plain, kind = _plain_kind(p, value)
    if plain is None:
        raise QuadPatchError(f"parameter {key}={shown(value)} is refused: it must be {kind}")
    if p.kind == "angle" and key != p.prop:
        plain = math.degrees(plain)   # keyword arguments follow the core: radians
    if p.kind == "angle" and abs(plain) > 360:
        # App::PropertyAngle would clamp it to 360 degrees without a word.
        raise QuadPatchError(f"parameter {key}={shown(value)} is refused: it must be within 360 degrees (2*pi)")
    return plain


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
                setattr(obj, name, list(BY_PROPERTY[name].choices))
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
        for hook in hooks.on_restored:     # the GUI's, if it is up: our view provider
            hook(obj)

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


def _on_this_thread(compute, bar):
    return compute(bar.show)


def set_runner(runner=None):
    """Run every recompute's work through ``runner(compute, bar)`` from now on (None: on this thread)."""
    hooks.runner = runner


def _run(compute, label):
    """compute(progress) with a progress bar, through the GUI's runner if it set one (see hooks)."""
    bar = StageProgress(label)
    try:
        return (hooks.runner or _on_this_thread)(compute, bar)
    finally:
        bar.close()


def build(obj):
    """Run the core and CAD layers on the linked mesh: (shape, result values, face_patch).

    Raises MeshError (one sentence) for anything the user can fix.
    """
    from .core import decompose
    from .cad import build_shape, check_cad_memory

    source = _checked_source(obj.Source)
    params, cad = _layer_arguments(parameters(obj))
    vertices, triangles = source_arrays(source)
    check_cad_memory(len(triangles))     # before the work, as run_convert does

    def compute(progress):
        # Only numpy and new Part shapes in here: it may run on a worker thread.
        dec = decompose(vertices, triangles, params=params, progress=progress)
        return dec, build_shape(dec, **cad, progress=progress, memory_guard=False)

    dec, res = _run(compute, obj.Label)
    res.shape.Placement = source.Placement    # built in the mesh's own coordinates
    return res.shape, _results(dec, res.report), res.face_patch


def _checked_source(source):
    if source is None:
        raise MeshError("no source mesh is linked (property Source is empty)")
    if not source.isDerivedFrom("Mesh::Feature"):
        raise MeshError(f"the source {source.Label!r} is not a mesh object")
    return source


def _layer_arguments(values):
    """(validated Params, build_shape keywords) from the properties' values."""
    for p in DECLARED:
        if p.property_type == "App::PropertyEnumeration" and values[p.prop] not in p.choices:
            raise MeshError(f"parameter {p.prop} must be one of {', '.join(p.choices)}")
    params = Params(**{p.name: p.from_property(values[p.prop]) for p in CORE}).validated()
    return params, {p.name: p.from_property(values[p.prop]) for p in CAD}


def _results(dec, report):
    """The Result properties' values of a decomposition and its shape's report."""
    total = len(dec.triangles)
    covered = total - len(dec.leftover_triangles)
    return {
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
